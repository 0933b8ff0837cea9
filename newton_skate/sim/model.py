"""USD asset → Newton ``ModelBuilder`` → N replicated worlds + ground → finalized ``Model``.

Also resolves every name the simulator needs into index tables (``RobotLayout``), so nothing downstream
uses literal indices: joint coordinates/DoFs of the 23 body joints and 8 wheels in *our* order (T1_serial,
then left wheels rear→front, right wheels rear→front), body indices of trunk/feet/hands/wheels, and the
shape → wheel map used by the contact kernel.

Choices:
- The ground has friction 0.1 and MuJoCo combines a geom pair's friction by the maximum, so the wheel's
  own material (0.8, randomised per world) sets the wheel–ground friction.
- ``barrel``: UsdGeom has no crowned cylinder, so the asset stores the barrel radius as
  ``newtonSkate:barrelRadius`` and we write it into ``shape_scale[2]`` here. Only Newton's collision
  pipeline honours it; MuJoCo's own collision converts the shape to a straight cylinder of the end
  radius (``SolverMuJoCo`` has no barrel geom), so the simulator switches to Newton contacts for it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import newton
import numpy as np
import warp as wp
from pxr import Usd

from newton_skate import USD_DIR
from newton_skate.robot import t1
from newton_skate.robot.asset import BARREL_RADIUS_ATTR, ROOT_PATH, VARIANT_SET, WHEEL_SHAPE_PREFIX
from newton_skate.robot.skate import GROUND_FRICTION, WheelModel, WheelModelKind, wheel_joint_names, wheel_names

DEFAULT_USD_PATH = USD_DIR / "t1_skate.usda"
WHEEL_BODIES: tuple[str, ...] = (*wheel_names("Left"), *wheel_names("Right"))
WHEEL_JOINTS: tuple[str, ...] = (*wheel_joint_names("Left"), *wheel_joint_names("Right"))


class AssetError(ValueError):
    """The USD asset is missing, malformed, or lacks what the simulator needs (message names the prim)."""


@dataclass(frozen=True)
class RobotLayout:
    """Per-world index tables into the Newton model (world 0; add ``world * stride`` for others)."""

    bodies_per_world: int
    shapes_per_world: int
    coords_per_world: int
    dofs_per_world: int
    body_joint_coord: np.ndarray
    """[23] joint_q index of each T1 joint (our order)."""
    body_joint_dof: np.ndarray
    """[23] joint_qd index of each T1 joint."""
    wheel_coord: np.ndarray
    """[8] joint_q index of each wheel joint."""
    wheel_dof: np.ndarray
    """[8] joint_qd index of each wheel joint."""
    trunk_body: int
    foot_bodies: np.ndarray
    """[2] left, right foot link."""
    key_point_bodies: np.ndarray
    """[4] bodies of t1.KEY_POINT_BODIES."""
    wheel_bodies: np.ndarray
    """[8] wheel bodies, left rear→front then right."""
    shape_wheel: np.ndarray
    """[shapes_per_world] wheel slot 0..7 of each shape, -1 for non-wheel shapes."""
    shape_is_collider: np.ndarray
    """[shapes_per_world] whether the asset authors the shape as a collider (``build_model(wheels_only=True)``
    turns the non-wheel ones off in the model; the simulator then height-tests them against the ground)."""
    body_names: tuple[str, ...]


def _short(label: str) -> str:
    return label.rsplit("/", 1)[-1]


def open_asset(usd_path: Path | str, wheel_model: WheelModel) -> Usd.Stage:
    """Open the asset and select the wheel-model variant; raise ``AssetError`` naming what is wrong."""
    usd_path = Path(usd_path)
    if not usd_path.exists():
        raise AssetError(f"USD asset {usd_path} does not exist; run `python -m newton_skate.usd author` first")
    stage = Usd.Stage.Open(str(usd_path))
    if stage is None:
        raise AssetError(f"USD asset {usd_path} could not be opened (not a valid USD layer)")
    root = stage.GetPrimAtPath(ROOT_PATH)
    if not root.IsValid():
        raise AssetError(f"{usd_path}: prim {ROOT_PATH} is missing; is this a newton-skate asset?")
    variant_set = root.GetVariantSets().GetVariantSet(VARIANT_SET)
    names = variant_set.GetVariantNames() if root.GetVariantSets().HasVariantSet(VARIANT_SET) else []
    if wheel_model.variant_name not in names:
        raise AssetError(
            f"{usd_path}: {ROOT_PATH} has no wheel-model variant {wheel_model.variant_name!r} "
            f"(variant set {VARIANT_SET!r} offers {list(names)})"
        )
    variant_set.SetVariantSelection(wheel_model.variant_name)
    return stage


def load_robot_builder(
    wheel_model: WheelModel, usd_path: Path | str = DEFAULT_USD_PATH
) -> tuple[newton.ModelBuilder, RobotLayout]:
    """Import one robot from the asset into a fresh builder and resolve its index tables."""
    stage = open_asset(usd_path, wheel_model)
    builder = newton.ModelBuilder()
    newton.solvers.SolverMuJoCo.register_custom_attributes(builder)
    builder.add_usd(stage, floating=True, enable_self_collisions=False)
    if wheel_model.kind is WheelModelKind.BARREL:
        _apply_barrel_radii(stage, builder)
    return builder, resolve_layout(builder)


def _apply_barrel_radii(stage: Usd.Stage, builder: newton.ModelBuilder) -> None:
    applied = 0
    for shape, label in enumerate(builder.shape_label):
        prim = stage.GetPrimAtPath(label)
        attr = prim.GetAttribute(BARREL_RADIUS_ATTR) if prim.IsValid() else None
        if attr and attr.HasAuthoredValue():
            radius, half_height, _ = builder.shape_scale[shape]
            builder.shape_scale[shape] = (radius, half_height, float(attr.Get()))
            applied += 1
    if applied != len(WHEEL_BODIES):
        raise AssetError(f"barrel variant: expected {len(WHEEL_BODIES)} barrel wheel shapes, found {applied}")


def resolve_layout(builder: newton.ModelBuilder) -> RobotLayout:
    """Map names to indices in a single-robot builder; raise ``AssetError`` for anything missing."""
    body_index = {_short(label): i for i, label in enumerate(builder.body_label)}
    joint_index = {_short(label): i for i, label in enumerate(builder.joint_label)}

    def body(name: str) -> int:
        if name not in body_index:
            raise AssetError(f"body {ROOT_PATH}/{name} is missing from the imported articulation")
        return body_index[name]

    def joint(name: str) -> int:
        if name not in joint_index:
            raise AssetError(f"joint {ROOT_PATH}/Joints/{name} is missing from the imported articulation")
        return joint_index[name]

    def coords(names):
        return np.array([builder.joint_q_start[joint(n)] for n in names], dtype=np.int32)

    def dofs(names):
        return np.array([builder.joint_qd_start[joint(n)] for n in names], dtype=np.int32)

    for name in t1.JOINT_NAMES:
        dof = builder.joint_qd_start[joint(name)]
        if builder.joint_target_ke[dof] <= 0.0:
            raise AssetError(f"joint {ROOT_PATH}/Joints/{name}: no angular drive was read (stiffness 0)")
    for name in WHEEL_JOINTS:
        dof = builder.joint_qd_start[joint(name)]
        if builder.joint_target_ke[dof] != 0.0 or builder.joint_target_kd[dof] != 0.0:
            raise AssetError(f"wheel joint {ROOT_PATH}/Joints/{name} must be passive but has a drive")

    wheel_body_ids = np.array([body(n) for n in WHEEL_BODIES], dtype=np.int32)
    shape_wheel = np.full(builder.shape_count, -1, dtype=np.int32)
    collider_flag = int(newton.ShapeFlags.COLLIDE_SHAPES)
    shape_is_collider = np.array([bool(f & collider_flag) for f in builder.shape_flags])
    for shape, owner in enumerate(builder.shape_body):
        if owner in wheel_body_ids and WHEEL_SHAPE_PREFIX in builder.shape_label[shape]:
            shape_wheel[shape] = int(np.flatnonzero(wheel_body_ids == owner)[0])
    for slot, name in enumerate(WHEEL_BODIES):
        if not np.any(shape_wheel == slot):
            raise AssetError(f"wheel {ROOT_PATH}/{name} has no collision shape in the selected variant")

    return RobotLayout(
        bodies_per_world=builder.body_count,
        shapes_per_world=builder.shape_count,
        coords_per_world=builder.joint_coord_count,
        dofs_per_world=builder.joint_dof_count,
        body_joint_coord=coords(t1.JOINT_NAMES),
        body_joint_dof=dofs(t1.JOINT_NAMES),
        wheel_coord=coords(WHEEL_JOINTS),
        wheel_dof=dofs(WHEEL_JOINTS),
        trunk_body=body(t1.ROOT_LINK),
        foot_bodies=np.array([body(n) for n in t1.FOOT_LINKS], dtype=np.int32),
        key_point_bodies=np.array([body(n) for n in t1.KEY_POINT_BODIES], dtype=np.int32),
        wheel_bodies=wheel_body_ids,
        shape_wheel=shape_wheel,
        shape_is_collider=shape_is_collider,
        body_names=tuple(_short(label) for label in builder.body_label),
    )


def build_model(
    num_worlds: int,
    wheel_model: WheelModel,
    *,
    device: str | None = None,
    usd_path: Path | str = DEFAULT_USD_PATH,
    ground_friction: float = GROUND_FRICTION,
    wheels_only: bool = False,
) -> tuple[newton.Model, RobotLayout]:
    """Replicate the robot into ``num_worlds`` separate worlds, add the ground, finalize on ``device``.

    ``wheels_only``: only the wheel shapes collide (with the ground; self-collision is off anyway)."""
    if num_worlds < 1:
        raise ValueError(f"num_worlds must be >= 1, got {num_worlds}")
    robot, layout = load_robot_builder(wheel_model, usd_path)
    if wheels_only:
        collide = int(newton.ShapeFlags.COLLIDE_SHAPES)
        for shape in np.flatnonzero(layout.shape_is_collider & (layout.shape_wheel < 0)):
            robot.shape_flags[shape] = int(robot.shape_flags[shape]) & ~collide
    scene = newton.ModelBuilder()
    newton.solvers.SolverMuJoCo.register_custom_attributes(scene)
    scene.replicate(robot, num_worlds)
    # The ground goes in through replicate (one copy, global world) rather than scene.add_ground_plane: adding a
    # shape after replicate turns the replicated per-shape arrays back into Python lists that finalize then
    # converts again (seconds at 8192 worlds). Same shape at the same index either way.
    ground = newton.ModelBuilder()
    newton.solvers.SolverMuJoCo.register_custom_attributes(ground)
    ground.add_ground_plane(cfg=newton.ModelBuilder.ShapeConfig(mu=ground_friction, gap=0.0, margin=0.0))
    scene.replicate(ground, 1, separate_worlds=False)
    model = scene.finalize(device=device or wp.get_preferred_device())
    return model, layout
