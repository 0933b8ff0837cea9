"""Export the T1-on-skates as MJCF for the MuJoCo sim2sim check, from the same facts the USD asset is built from.

Mirrors ``newton_skate/usd/author.py`` body for body (names included): the 24 T1 links (``robot/t1.py``) nested
by their joints, one ``<skate frame>`` body welded under each foot, four wheels per frame on passive hinges
about the foot's +y axis. Same inertias (``principal_inertia``), joint limits, armature, effort limits, PD gains
(MuJoCo ``<position kp kv forcerange>``: tau = kp (target - q) - kv qd, clipped, as Newton's drive), wheel
damping/armature, and contact setup: robot links and wheels collide with the ground only (no self-collision),
ground friction 0.1, wheel 0.8 (MuJoCo takes the max of a pair), links 0.6, condim 3, no torsional/rolling
friction on the wheels; 200 Hz implicitfast, pyramidal cone, Newton solver with 10 / 20 (line-search)
iterations (the Newton env caps them at 3 / 5, ``SimConfig``; both stop once converged, which a standing or
gliding robot is within 3 iterations).

Wheel collision models: ``slices:N`` = N cylinders following the sphere band (``SkateParams.wheel_slices``),
``sphere`` = one sphere of radius R, ``mesh`` = the visual wheel mesh (the one written to ``usd/wheel.stl``,
inlined as vertices/faces so the MJCF is self-contained; MuJoCo collides with its convex hull, as Newton's
``convexHull`` approximation). ``barrel``: MuJoCo has no crowned cylinder, so it becomes a plain cylinder of the
crown radius R and the full width (same ride height, flat tread); Newton's barrel run is therefore not an
exact twin. Where MuJoCo and Newton differ by construction (contact solref/solimp defaults, no joint velocity
limits in MuJoCo), the MJCF keeps MuJoCo's defaults.

Imports no Newton or Warp (``usd/author`` needs only pxr).
"""

from __future__ import annotations

import math
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np

from newton_skate.robot import t1
from newton_skate.robot.skate import (
    GROUND_FRICTION,
    SkateParams,
    WheelModel,
    WheelModelKind,
    skate_frame_name,
    wheel_joint_names,
    wheel_mesh,
    wheel_names,
)
from newton_skate.usd.author import BODY_FRICTION, principal_inertia

PHYSICS_DT = 0.005
SOLVER_ITERATIONS = 10
LS_ITERATIONS = 20
ARENA_MEMORY = "4M"
SIDES = (("Left", "left_foot_link"), ("Right", "right_foot_link"))
_AXIS_QUAT = {  # wxyz rotation taking a geom's +z axis onto a link axis (as usd/author.py)
    "z": (1.0, 0.0, 0.0, 0.0),
    "y": (math.cos(-math.pi / 4), math.sin(-math.pi / 4), 0.0, 0.0),
    "x": (math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0),
}


def _v(values) -> str:
    return " ".join(f"{float(x):.9g}" for x in values)


def _inertial(body: ET.Element, mass: float, com, moments, quat_wxyz) -> None:
    ET.SubElement(body, "inertial", pos=_v(com), quat=_v(quat_wxyz), mass=f"{mass:.9g}", diaginertia=_v(moments))


def _link_geoms(body: ET.Element, link: t1.LinkFacts) -> None:
    for k, shape in enumerate(link.collisions):
        attrs = {"name": f"{link.name}_collision_{k}", "pos": _v(shape.pos), "class": "link"}
        if shape.kind == "box":
            attrs |= {"type": "box", "size": _v(shape.half_extents)}
        elif shape.kind == "sphere":
            attrs |= {"type": "sphere", "size": f"{shape.radius:.9g}"}
        elif shape.kind == "cylinder":
            attrs |= {"type": "cylinder", "size": _v((shape.radius, shape.half_height)),
                      "quat": _v(_AXIS_QUAT[shape.axis])}
        else:
            raise ValueError(f"link {link.name}: unknown collision primitive kind {shape.kind!r}")
        ET.SubElement(body, "geom", attrs)


def _wheel_geoms(body: ET.Element, wheel: str, model: WheelModel, params: SkateParams) -> None:
    prefix = f"{wheel}_collision"
    if model.kind is WheelModelKind.SLICES:
        for i, piece in enumerate(params.wheel_slices(model.slices)):
            ET.SubElement(body, "geom", {"name": f"{prefix}_{i:02d}", "class": "wheel", "type": "cylinder",
                                         "size": _v((piece.radius, piece.half_width)),
                                         "pos": _v((0.0, piece.center_y, 0.0)), "quat": _v(_AXIS_QUAT["y"])})
    elif model.kind is WheelModelKind.SPHERE:
        ET.SubElement(body, "geom", {"name": f"{prefix}_00", "class": "wheel", "type": "sphere",
                                     "size": f"{params.wheel_radius:.9g}"})
    elif model.kind is WheelModelKind.BARREL:  # module docstring: plain cylinder of the crown radius
        ET.SubElement(body, "geom", {"name": f"{prefix}_00", "class": "wheel", "type": "cylinder",
                                     "size": _v((params.wheel_radius, 0.5 * params.wheel_width)),
                                     "quat": _v(_AXIS_QUAT["y"])})
    elif model.kind is WheelModelKind.MESH:
        ET.SubElement(body, "geom", {"name": f"{prefix}_00", "class": "wheel", "type": "mesh", "mesh": "wheel"})
    else:  # pragma: no cover - closed enum
        raise ValueError(f"unhandled wheel model {model}")


def _add_skate(foot_body: ET.Element, side: str, model: WheelModel, params: SkateParams) -> None:
    origin = np.asarray(params.frame_center)
    hz = params.frame_half_extents[2]
    frame = ET.SubElement(foot_body, "body", name=skate_frame_name(side), pos=_v(origin))
    _inertial(frame, params.frame_mass, (0.0, 0.0, -hz), params.frame_inertia(), (1.0, 0.0, 0.0, 0.0))
    for wheel, spin, axle_x in zip(wheel_names(side), wheel_joint_names(side), params.axle_x, strict=True):
        pos = (axle_x - origin[0], 0.0, params.axle_z - origin[2])
        body = ET.SubElement(frame, "body", name=wheel, pos=_v(pos))
        _inertial(body, params.wheel_mass, (0.0, 0.0, 0.0), params.wheel_inertia(), (1.0, 0.0, 0.0, 0.0))
        ET.SubElement(body, "joint", name=spin, type="hinge", axis="0 1 0", limited="false",
                      damping=f"{params.wheel_damping:.9g}", armature=f"{params.wheel_armature:.9g}")
        _wheel_geoms(body, wheel, model, params)


def build_mjcf(wheel_model: str | WheelModel = "slices:9", params: SkateParams | None = None, *,
               wheel_friction: float | None = None, root_height: float = 0.8) -> str:
    """Return the MJCF text of the robot on skates over a ground plane.

    Args:
        wheel_model: ``slices:N``, ``sphere``, ``barrel`` or ``mesh``.
        params: Skate geometry (default ``SkateParams()``).
        wheel_friction: Wheel–ground friction (default ``params.friction``, 0.8).
        root_height: Initial trunk height [m] of the free joint (the runner places the robot itself).
    """
    model = WheelModel.parse(wheel_model) if isinstance(wheel_model, str) else wheel_model
    params = params or SkateParams()
    mu = params.friction if wheel_friction is None else float(wheel_friction)
    if not math.isfinite(mu) or mu < 0.0:
        raise ValueError(f"wheel_friction must be finite and >= 0, got {wheel_friction}")
    root = ET.Element("mujoco", model="t1_skate")
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    # 4 MB arena per MjData instead of MuJoCo's ~16 MB default: a fallen robot (40 contacts) peaks at 0.2 MB, and
    # the sim2sim runner holds one MjData per trial (576 for the full sweep)
    ET.SubElement(root, "size", memory=ARENA_MEMORY)
    ET.SubElement(root, "option", timestep=f"{PHYSICS_DT}", integrator="implicitfast", cone="pyramidal",
                  solver="Newton", iterations=str(SOLVER_ITERATIONS), ls_iterations=str(LS_ITERATIONS),
                  gravity="0 0 -9.81")
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "geom", condim="3", margin="0", gap="0")
    link_class = ET.SubElement(default, "default", {"class": "link"})
    ET.SubElement(link_class, "geom", contype="1", conaffinity="0", friction=f"{BODY_FRICTION} 0.005 0")
    wheel_class = ET.SubElement(default, "default", {"class": "wheel"})
    ET.SubElement(wheel_class, "geom", contype="1", conaffinity="0", friction=f"{mu:.9g} 0 0")
    if model.kind is WheelModelKind.MESH:
        mesh = wheel_mesh(params)
        asset = ET.SubElement(root, "asset")
        ET.SubElement(asset, "mesh", name="wheel", vertex=_v(np.asarray(mesh.vertices).ravel()),
                      face=" ".join(str(int(i)) for i in np.asarray(mesh.faces).ravel()))
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "geom", name="ground", type="plane", size="0 0 1", friction=f"{GROUND_FRICTION} 0 0",
                  contype="0", conaffinity="1", condim="3")

    bodies: dict[str, ET.Element] = {}
    trunk = ET.SubElement(world, "body", name=t1.ROOT_LINK, pos=_v((0.0, 0.0, root_height)))
    ET.SubElement(trunk, "freejoint", name="root")
    bodies[t1.ROOT_LINK] = trunk
    for joint in t1.JOINTS:  # table order is parent-before-child
        body = ET.SubElement(bodies[joint.parent], "body", name=joint.child, pos=_v(joint.origin_pos),
                             quat=_v(joint.origin_quat_wxyz))
        ET.SubElement(body, "joint", name=joint.name, type="hinge", axis=_v(joint.axis),
                      range=_v((joint.lower, joint.upper)), armature=f"{joint.armature:.9g}", damping="0")
        bodies[joint.child] = body
    for link in t1.LINKS:
        moments, axes = principal_inertia(link.inertia)
        body = bodies[link.name]
        inertial = ET.Element("inertial", pos=_v(link.com), quat=_v(axes), mass=f"{link.mass:.9g}",
                              diaginertia=_v(moments))
        body.insert(0, inertial)
        _link_geoms(body, link)
    for side, foot in SIDES:
        _add_skate(bodies[foot], side, model, params)

    actuator = ET.SubElement(root, "actuator")
    for joint in t1.JOINTS:
        ET.SubElement(actuator, "position", name=joint.name, joint=joint.name, kp=f"{joint.stiffness:.9g}",
                      kv=f"{joint.damping:.9g}", forcerange=_v((-joint.effort, joint.effort)))
    ET.indent(root)
    return ET.tostring(root, encoding="unicode")


def write_mjcf(path: Path, wheel_model: str | WheelModel = "slices:9", params: SkateParams | None = None) -> Path:
    """Write ``build_mjcf(...)`` to ``path`` and return it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(build_mjcf(wheel_model, params))
    return path
