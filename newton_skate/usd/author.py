"""Author the T1-on-skates articulation as a UsdPhysics stage from the facts tables.

The stage is a flat list of rigid bodies under ``/T1Skate`` (Isaac Lab style) with joints in
``/T1Skate/Joints``. Conventions and the Newton unit traps this module handles:

- UsdPhysics angular quantities are per *degree*: joint limits [deg], ``DriveAPI:angular`` stiffness
  [N·m/deg] and damping [N·m·s/deg], ``newton:damping`` [N·m·s/deg], ``newton:velocityLimit`` [deg/s].
  We convert from the SI facts with ``DEG_PER_RAD``; ``newton:armature`` is not angular-scaled [kg·m²].
- Newton reads only a drive named ``angular`` on revolute joints.
- The 23 body joints carry ``DriveAPI:angular`` (force drive, target = default pose); the 8 wheel joints
  carry no drive at all (passive), only ``newton:damping`` and ``newton:armature``.
- ``ArticulationRootAPI`` (+ ``NewtonArticulationRootAPI`` with self-collision off) sits on the Trunk body.
- Every collision shape has ``newton:contactGap = 0`` and ``newton:contactMargin = 0``.
- The wheel collision model is the variant set ``wheelModel`` on ``/T1Skate`` (default ``slices_9``);
  the visual wheel mesh is outside the variant and never collides. The ``barrel`` variant stores a
  cylinder whose barrel radius is the custom attribute ``newtonSkate:barrelRadius`` (UsdGeom has no crowned
  cylinder); ``newton_skate.sim.model`` applies it to Newton's ``shape_scale[2]`` after import.

Bodies are placed at the zero pose (all joint angles 0) with the wheels touching z = 0; the simulator sets
the skating crouch at reset.
"""

from __future__ import annotations

import math
from pathlib import Path

import newton_usd_schemas  # noqa: F401  registers the Newton API schemas, so authored attributes are typed
import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdPhysics, UsdShade

from newton_skate.robot import t1
from newton_skate.robot.asset import BARREL_RADIUS_ATTR, ROOT_PATH, VARIANT_SET, WHEEL_SHAPE_PREFIX
from newton_skate.robot.skate import (
    DEFAULT_WHEEL_MODEL,
    STANDARD_WHEEL_MODELS,
    SkateParams,
    WheelModel,
    WheelModelKind,
    skate_frame_name,
    wheel_joint_names,
    wheel_mesh,
    wheel_names,
)

DEG_PER_RAD = 180.0 / math.pi
JOINTS_PATH = f"{ROOT_PATH}/Joints"
MATERIALS_PATH = f"{ROOT_PATH}/Materials"
WHEEL_MATERIAL = f"{MATERIALS_PATH}/WheelUrethane"
BODY_MATERIAL = f"{MATERIALS_PATH}/RobotShell"
BODY_FRICTION = 0.6
"""Friction of robot links against the ground (only touch on a fall)."""
SIDES = (("Left", "left_foot_link"), ("Right", "right_foot_link"))


# --------------------------------------------------------------------------- zero-pose kinematics


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of wxyz quaternions."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def _quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vector ``v`` by the wxyz quaternion ``q``."""
    qv = np.concatenate([[0.0], v])
    conj = q * np.array([1.0, -1.0, -1.0, -1.0])
    return _quat_mul(_quat_mul(q, qv), conj)[1:]


def zero_pose_link_frames(trunk_height: float) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """World (position, wxyz quaternion) of every T1 link with all joints at 0 and the Trunk at ``trunk_height``."""
    frames = {t1.ROOT_LINK: (np.array([0.0, 0.0, trunk_height]), np.array([1.0, 0.0, 0.0, 0.0]))}
    for joint in t1.JOINTS:  # table order is parent-before-child
        parent_pos, parent_rot = frames[joint.parent]
        pos = parent_pos + _quat_rotate(parent_rot, np.asarray(joint.origin_pos))
        rot = _quat_mul(parent_rot, np.asarray(joint.origin_quat_wxyz))
        frames[joint.child] = (pos, rot / np.linalg.norm(rot))
    return frames


def standing_trunk_height(params: SkateParams) -> float:
    """Trunk height [m] at the zero pose with the wheels' lowest points on z = 0."""
    frames = zero_pose_link_frames(0.0)
    foot_z = frames["left_foot_link"][0][2]
    return -(foot_z + params.axle_z - params.wheel_radius)


def principal_inertia(inertia: t1.Inertia) -> tuple[np.ndarray, np.ndarray]:
    """Diagonalise a link inertia tensor: (principal moments, wxyz rotation from principal to link axes)."""
    moments, axes = np.linalg.eigh(np.asarray(inertia.matrix(), dtype=np.float64))
    if np.linalg.det(axes) < 0.0:  # keep a proper rotation
        axes[:, 2] = -axes[:, 2]
    rot = Gf.Matrix3d(*axes.T.flatten().tolist())  # Gf matrices are row-vector: rows = principal axes
    quat = rot.ExtractRotation().GetQuat()
    return moments, np.array([quat.GetReal(), *quat.GetImaginary()])


# --------------------------------------------------------------------------- stage helpers


def _gf_quatf(wxyz) -> Gf.Quatf:
    return Gf.Quatf(float(wxyz[0]), Gf.Vec3f(*(float(x) for x in wxyz[1:])))


def _set_pose(prim: Usd.Prim, pos, wxyz=(1.0, 0.0, 0.0, 0.0)) -> None:
    xform = UsdGeom.Xformable(prim)
    xform.ClearXformOpOrder()
    xform.AddTranslateOp(UsdGeom.XformOp.PrecisionDouble).Set(Gf.Vec3d(*(float(x) for x in pos)))
    xform.AddOrientOp(UsdGeom.XformOp.PrecisionDouble).Set(
        Gf.Quatd(float(wxyz[0]), Gf.Vec3d(*(float(x) for x in wxyz[1:])))
    )


def _make_material(stage: Usd.Stage, path: str, friction: float, *, rolling: float, torsional: float) -> None:
    material = UsdShade.Material.Define(stage, path)
    physics = UsdPhysics.MaterialAPI.Apply(material.GetPrim())
    physics.CreateStaticFrictionAttr(friction)
    physics.CreateDynamicFrictionAttr(friction)
    physics.CreateRestitutionAttr(0.0)
    prim = material.GetPrim()
    prim.AddAppliedSchema("NewtonMaterialAPI")
    prim.CreateAttribute("newton:rollingFriction", Sdf.ValueTypeNames.Float).Set(rolling)
    prim.CreateAttribute("newton:torsionalFriction", Sdf.ValueTypeNames.Float).Set(torsional)


def _make_collider(prim: Usd.Prim, material_path: str) -> None:
    UsdPhysics.CollisionAPI.Apply(prim)
    prim.AddAppliedSchema("NewtonCollisionAPI")
    prim.CreateAttribute("newton:contactGap", Sdf.ValueTypeNames.Float).Set(0.0)
    prim.CreateAttribute("newton:contactMargin", Sdf.ValueTypeNames.Float).Set(0.0)
    binding = UsdShade.MaterialBindingAPI.Apply(prim)
    binding.Bind(
        UsdShade.Material.Get(prim.GetStage(), material_path),
        bindingStrength=UsdShade.Tokens.weakerThanDescendants,
        materialPurpose="physics",
    )


_AXIS_ROT = {  # rotation taking a shape's +z axis onto the requested link axis
    "z": (1.0, 0.0, 0.0, 0.0),
    "y": (math.cos(-math.pi / 4), math.sin(-math.pi / 4), 0.0, 0.0),
    "x": (math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0),
}


def _add_primitive(stage: Usd.Stage, path: str, shape: t1.CollisionPrimitive, material: str) -> None:
    if shape.kind == "box":
        geom = UsdGeom.Cube.Define(stage, path)
        geom.CreateSizeAttr(2.0)
        _set_pose(geom.GetPrim(), shape.pos)
        UsdGeom.Xformable(geom).AddScaleOp().Set(Gf.Vec3f(*shape.half_extents))
    elif shape.kind == "sphere":
        geom = UsdGeom.Sphere.Define(stage, path)
        geom.CreateRadiusAttr(shape.radius)
        _set_pose(geom.GetPrim(), shape.pos)
    elif shape.kind == "cylinder":
        geom = UsdGeom.Cylinder.Define(stage, path)
        geom.CreateRadiusAttr(shape.radius)
        geom.CreateHeightAttr(2.0 * shape.half_height)
        geom.CreateAxisAttr(shape.axis.upper())
        _set_pose(geom.GetPrim(), shape.pos)
    else:
        raise ValueError(f"{path}: unknown collision primitive kind {shape.kind!r}")
    _make_collider(geom.GetPrim(), material)


def _add_rigid_body(stage: Usd.Stage, name: str, pos, wxyz, mass: float, com, moments, principal_axes_wxyz) -> Usd.Prim:
    prim = UsdGeom.Xform.Define(stage, f"{ROOT_PATH}/{name}").GetPrim()
    _set_pose(prim, pos, wxyz)
    UsdPhysics.RigidBodyAPI.Apply(prim)
    mass_api = UsdPhysics.MassAPI.Apply(prim)
    mass_api.CreateMassAttr(float(mass))
    mass_api.CreateCenterOfMassAttr(Gf.Vec3f(*(float(x) for x in com)))
    mass_api.CreateDiagonalInertiaAttr(Gf.Vec3f(*(float(x) for x in moments)))
    mass_api.CreatePrincipalAxesAttr(_gf_quatf(principal_axes_wxyz))
    return prim


def _add_revolute(
    stage: Usd.Stage,
    name: str,
    parent: str,
    child: str,
    local_pos0,
    local_rot0_wxyz,
    axis: str,
    *,
    limits: tuple[float, float] | None,
) -> Usd.Prim:
    joint = UsdPhysics.RevoluteJoint.Define(stage, f"{JOINTS_PATH}/{name}")
    joint.CreateBody0Rel().SetTargets([f"{ROOT_PATH}/{parent}"])
    joint.CreateBody1Rel().SetTargets([f"{ROOT_PATH}/{child}"])
    joint.CreateLocalPos0Attr(Gf.Vec3f(*(float(x) for x in local_pos0)))
    joint.CreateLocalRot0Attr(_gf_quatf(local_rot0_wxyz))
    joint.CreateLocalPos1Attr(Gf.Vec3f(0.0, 0.0, 0.0))
    joint.CreateLocalRot1Attr(Gf.Quatf(1.0))
    joint.CreateAxisAttr(axis)
    if limits is not None:
        joint.CreateLowerLimitAttr(limits[0] * DEG_PER_RAD)
        joint.CreateUpperLimitAttr(limits[1] * DEG_PER_RAD)
    prim = joint.GetPrim()
    prim.AddAppliedSchema("NewtonJointAPI")
    return prim


def _axis_token(axis: tuple[float, float, float], joint_name: str) -> str:
    for token, unit in (("X", (1.0, 0.0, 0.0)), ("Y", (0.0, 1.0, 0.0)), ("Z", (0.0, 0.0, 1.0))):
        if tuple(float(a) for a in axis) == unit:
            return token
    raise ValueError(f"joint {joint_name}: axis {axis} is not a unit x/y/z axis; UsdPhysics revolute needs one")


# --------------------------------------------------------------------------- the asset


def _author_robot(stage: Usd.Stage, trunk_height: float) -> None:
    frames = zero_pose_link_frames(trunk_height)
    for link in t1.LINKS:
        pos, rot = frames[link.name]
        moments, axes = principal_inertia(link.inertia)
        prim = _add_rigid_body(stage, link.name, pos, rot, link.mass, link.com, moments, axes)
        for k, shape in enumerate(link.collisions):
            _add_primitive(stage, f"{prim.GetPath()}/collision_{k}", shape, BODY_MATERIAL)
    trunk = stage.GetPrimAtPath(f"{ROOT_PATH}/{t1.ROOT_LINK}")
    UsdPhysics.ArticulationRootAPI.Apply(trunk)
    trunk.AddAppliedSchema("NewtonArticulationRootAPI")
    trunk.CreateAttribute("newton:selfCollisionEnabled", Sdf.ValueTypeNames.Bool).Set(False)

    UsdGeom.Scope.Define(stage, JOINTS_PATH)
    defaults = t1.default_joint_pos()
    for joint in t1.JOINTS:
        prim = _add_revolute(
            stage,
            joint.name,
            joint.parent,
            joint.child,
            joint.origin_pos,
            joint.origin_quat_wxyz,
            _axis_token(joint.axis, joint.name),
            limits=(joint.lower, joint.upper),
        )
        drive = UsdPhysics.DriveAPI.Apply(prim, "angular")
        drive.CreateTypeAttr("force")
        drive.CreateStiffnessAttr(joint.stiffness / DEG_PER_RAD)  # N·m/deg
        drive.CreateDampingAttr(joint.damping / DEG_PER_RAD)  # N·m·s/deg
        drive.CreateMaxForceAttr(joint.effort)
        drive.CreateTargetPositionAttr(defaults[joint.name] * DEG_PER_RAD)
        prim.CreateAttribute("newton:armature", Sdf.ValueTypeNames.Float).Set(joint.armature)
        prim.CreateAttribute("newton:velocityLimit", Sdf.ValueTypeNames.Float).Set(joint.velocity * DEG_PER_RAD)


def _author_skates(stage: Usd.Stage, params: SkateParams, trunk_height: float) -> None:
    frames = zero_pose_link_frames(trunk_height)
    wheel_moments = params.wheel_inertia()
    mesh = wheel_mesh(params)
    for side, foot in SIDES:
        foot_pos, foot_rot = frames[foot]
        frame_name = skate_frame_name(side)
        frame_origin = np.asarray(params.frame_center)
        hx, hy, hz = params.frame_half_extents
        frame_prim = _add_rigid_body(
            stage,
            frame_name,
            foot_pos + _quat_rotate(foot_rot, frame_origin),
            foot_rot,
            params.frame_mass,
            (0.0, 0.0, -hz),
            params.frame_inertia(),
            (1.0, 0.0, 0.0, 0.0),
        )
        # Visual only: the frame never collides (its underside is above the wheel tops).
        visual = UsdGeom.Cube.Define(stage, f"{frame_prim.GetPath()}/visual")
        visual.CreateSizeAttr(2.0)
        visual.CreateDisplayColorAttr([Gf.Vec3f(0.15, 0.15, 0.18)])
        _set_pose(visual.GetPrim(), (0.0, 0.0, -hz))
        UsdGeom.Xformable(visual).AddScaleOp().Set(Gf.Vec3f(hx, hy, hz))

        mount = UsdPhysics.FixedJoint.Define(stage, f"{JOINTS_PATH}/{side}_Skate_Mount")
        mount.CreateBody0Rel().SetTargets([f"{ROOT_PATH}/{foot}"])
        mount.CreateBody1Rel().SetTargets([str(frame_prim.GetPath())])
        mount.CreateLocalPos0Attr(Gf.Vec3f(*(float(x) for x in frame_origin)))
        mount.CreateLocalRot0Attr(Gf.Quatf(1.0))
        mount.CreateLocalPos1Attr(Gf.Vec3f(0.0, 0.0, 0.0))
        mount.CreateLocalRot1Attr(Gf.Quatf(1.0))

        for wheel, spin, axle_x in zip(wheel_names(side), wheel_joint_names(side), params.axle_x, strict=True):
            axle_in_frame = np.array([axle_x - frame_origin[0], 0.0, params.axle_z - frame_origin[2]])
            wheel_pos = foot_pos + _quat_rotate(foot_rot, frame_origin + axle_in_frame)
            prim = _add_rigid_body(
                stage, wheel, wheel_pos, foot_rot, params.wheel_mass, (0.0, 0.0, 0.0), wheel_moments, (1, 0, 0, 0)
            )
            wheel_visual = UsdGeom.Mesh.Define(stage, f"{prim.GetPath()}/visual")
            wheel_visual.CreatePointsAttr([Gf.Vec3f(*map(float, v)) for v in mesh.vertices])
            wheel_visual.CreateFaceVertexCountsAttr([3] * len(mesh.faces))
            wheel_visual.CreateFaceVertexIndicesAttr([int(i) for i in mesh.faces.flatten()])
            wheel_visual.CreateSubdivisionSchemeAttr("none")
            wheel_visual.CreateDisplayColorAttr([Gf.Vec3f(0.85, 0.55, 0.1)])
            joint = _add_revolute(stage, spin, frame_name, wheel, axle_in_frame, (1, 0, 0, 0), "Y", limits=None)
            joint.CreateAttribute("newton:damping", Sdf.ValueTypeNames.Float).Set(params.wheel_damping / DEG_PER_RAD)
            joint.CreateAttribute("newton:armature", Sdf.ValueTypeNames.Float).Set(params.wheel_armature)


def _author_wheel_collision(stage: Usd.Stage, wheel_path: str, model: WheelModel, params: SkateParams) -> None:
    """Define one wheel's collision prims for ``model`` (called inside a variant edit context)."""
    prefix = f"{wheel_path}/{WHEEL_SHAPE_PREFIX}"
    if model.kind is WheelModelKind.SLICES:
        for i, piece in enumerate(params.wheel_slices(model.slices)):
            geom = UsdGeom.Cylinder.Define(stage, f"{prefix}_{i:02d}")
            geom.CreateRadiusAttr(piece.radius)
            geom.CreateHeightAttr(2.0 * piece.half_width)
            geom.CreateAxisAttr("Y")
            _set_pose(geom.GetPrim(), (0.0, piece.center_y, 0.0))
            geom.CreatePurposeAttr(UsdGeom.Tokens.guide)
            _make_collider(geom.GetPrim(), WHEEL_MATERIAL)
    elif model.kind is WheelModelKind.SPHERE:
        geom = UsdGeom.Sphere.Define(stage, f"{prefix}_00")
        geom.CreateRadiusAttr(params.wheel_radius)
        geom.CreatePurposeAttr(UsdGeom.Tokens.guide)
        _make_collider(geom.GetPrim(), WHEEL_MATERIAL)
    elif model.kind is WheelModelKind.BARREL:
        geom = UsdGeom.Cylinder.Define(stage, f"{prefix}_00")
        geom.CreateRadiusAttr(params.edge_radius)
        geom.CreateHeightAttr(params.wheel_width)
        geom.CreateAxisAttr("Y")
        geom.CreatePurposeAttr(UsdGeom.Tokens.guide)
        geom.GetPrim().CreateAttribute(BARREL_RADIUS_ATTR, Sdf.ValueTypeNames.Double).Set(params.wheel_radius)
        _make_collider(geom.GetPrim(), WHEEL_MATERIAL)
    elif model.kind is WheelModelKind.MESH:
        mesh = wheel_mesh(params)
        geom = UsdGeom.Mesh.Define(stage, f"{prefix}_00")
        geom.CreatePointsAttr([Gf.Vec3f(*map(float, v)) for v in mesh.vertices])
        geom.CreateFaceVertexCountsAttr([3] * len(mesh.faces))
        geom.CreateFaceVertexIndicesAttr([int(i) for i in mesh.faces.flatten()])
        geom.CreateSubdivisionSchemeAttr("none")
        geom.CreatePurposeAttr(UsdGeom.Tokens.guide)
        _make_collider(geom.GetPrim(), WHEEL_MATERIAL)
        UsdPhysics.MeshCollisionAPI.Apply(geom.GetPrim()).CreateApproximationAttr("convexHull")
    else:  # pragma: no cover - enum is closed
        raise ValueError(f"unhandled wheel model {model}")


def build_stage(
    params: SkateParams | None = None,
    *,
    wheel_models: tuple[WheelModel, ...] = STANDARD_WHEEL_MODELS,
    default_model: WheelModel = DEFAULT_WHEEL_MODEL,
    path: str | None = None,
) -> Usd.Stage:
    """Build the T1-on-skates stage in memory (or at ``path``) with one variant per wheel model."""
    params = params or SkateParams()
    if default_model not in wheel_models:
        raise ValueError(f"default wheel model {default_model} is not among the authored models {wheel_models}")
    stage = Usd.Stage.CreateNew(path) if path else Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdPhysics.SetStageKilogramsPerUnit(stage, 1.0)
    root = UsdGeom.Xform.Define(stage, ROOT_PATH).GetPrim()
    stage.SetDefaultPrim(root)
    root.SetDocumentation("Booster T1 on passive inline skates; authored by newton_skate.usd.author from the facts.")
    scene = UsdPhysics.Scene.Define(stage, f"{ROOT_PATH}/PhysicsScene")
    scene.CreateGravityDirectionAttr(Gf.Vec3f(0.0, 0.0, -1.0))
    scene.CreateGravityMagnitudeAttr(9.81)

    UsdGeom.Scope.Define(stage, MATERIALS_PATH)
    # Wheels: urethane on a smooth floor; rolling/torsional friction off so rolling losses are the bearings'.
    _make_material(stage, WHEEL_MATERIAL, params.friction, rolling=0.0, torsional=0.0)
    _make_material(stage, BODY_MATERIAL, BODY_FRICTION, rolling=0.0, torsional=0.005)

    trunk_height = standing_trunk_height(params)
    _author_robot(stage, trunk_height)
    _author_skates(stage, params, trunk_height)

    variants = root.GetVariantSets().AddVariantSet(VARIANT_SET)
    for model in wheel_models:
        variants.AddVariant(model.variant_name)
        variants.SetVariantSelection(model.variant_name)
        with variants.GetVariantEditContext():
            for side, _ in SIDES:
                for wheel in wheel_names(side, params.wheel_count):
                    _author_wheel_collision(stage, f"{ROOT_PATH}/{wheel}", model, params)
    variants.SetVariantSelection(default_model.variant_name)
    return stage


def author(out_dir: Path, params: SkateParams | None = None) -> list[Path]:
    """Write ``t1_skate.usda`` and the visual wheel ``wheel.stl`` into ``out_dir``; return the paths."""
    params = params or SkateParams()
    out_dir.mkdir(parents=True, exist_ok=True)
    usda = out_dir / "t1_skate.usda"
    stage = build_stage(params)
    text = stage.GetRootLayer().ExportToString()
    usda.write_text(text)
    stl = out_dir / "wheel.stl"
    wheel_mesh(params).export(stl)
    return [usda, stl]
