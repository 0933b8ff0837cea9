"""The skating simulator: Newton model + SolverMuJoCo, one control step = ``decimation`` physics steps.

Data flow per control step (all on the device, CUDA-graph captured on GPU):
``joint_target [W,23]`` (our joint order) → scatter into ``control.joint_target_q`` → ``decimation`` ×
``SolverMuJoCo.step`` (contact forces exported on the last substep) → gather kernels write per-world
arrays in our order (``SimBuffers``) that the env kernels read and torch views alias.

Choices (measured on CPU, see the issue note and ``benchmarks/``):
- 200 Hz physics, decimation 4 → 50 Hz control (the paper's rate).
- MuJoCo Warp, Newton solver, pyramidal cone, implicitfast, 10 iterations / 20 line-search iterations
  (mjlab's locomotion settings); the wheels' rolling tests pass with these.
- Contact buffer ``nconmax`` per world = measured maximum for the wheel model × 1.5 + a fallen robot's links
  (``MEASURED_MAX_CONTACTS``); constraint rows ``njmax`` = 5 × nconmax + joint-limit rows. Overflow is never silent: the
  ``OVERFLOW`` observable bitmask is kept per world, ``check_overflow()`` raises, and ``overflow_flags``
  is a device array the env logs without a host sync.
- The ``barrel`` model needs Newton's collision pipeline (``use_mujoco_contacts=False``).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from pathlib import Path

import newton
import numpy as np
import warp as wp

from newton_skate.robot import t1
from newton_skate.robot.skate import SkateParams, WheelModel, WheelModelKind
from newton_skate.sim.model import DEFAULT_USD_PATH, GROUND_FRICTION, RobotLayout, build_model

NUM_BODY_JOINTS = len(t1.JOINT_NAMES)
NUM_WHEELS = 8
WHEEL_CONTACT_FORCE_THRESHOLD = 0.5
"""A wheel is "in contact" when its ground normal force exceeds this [N] (≈ 1.5 % of the robot's weight)."""

MEASURED_MAX_CONTACTS = {
    "sphere": 8,
    "slices:1": 16,
    "slices:3": 48,
    "slices:9": 80,
    "slices:15": 120,
    "barrel": 32,
    "mesh": 16,
}
"""Most ground contacts seen in one world during the settle-and-glide of ``python -m newton_skate.sim contacts``
(CPU, 1 world, nconmax 400). MuJoCo puts two points on each touching slice (its rim circles); right after a
reset up to five slices per wheel touch while the contact settles, then three (6 points per wheel)."""
FALLEN_ROBOT_CONTACTS = 24
"""Head, trunk, arms, shins and foot boxes lying on the floor."""
GROUND_CONTACTS = ("all", "wheels")
"""``SimConfig.ground_contacts`` choices."""
GROUND_PROBE_HEIGHT = 0.0
"""[m] A non-wheel shape whose lowest point is below this height touches the ground (``ground_contacts="wheels"``);
0 is the plane itself, as a solver contact with zero margin."""


class GroundContactClass(enum.IntEnum):
    """What a non-wheel body's ground touch means (``SkateSimulator.set_ground_contact_bodies``)."""

    IGNORED = 0
    """Not counted (the wheels, whose contact is ``wheel_contact``; bodies without collision shapes)."""
    UNDESIRED = 1
    """Counted in ``buffers.undesired_contact`` (the undesired_contacts penalty)."""
    FALL = 2
    """Counted in ``buffers.fall_contact`` (ends the episode)."""


def contact_capacity(model: WheelModel, *, wheels_only: bool = False) -> int:
    """``nconmax`` per world: measured maximum × 1.5, plus a fallen robot's link contacts unless only the wheels
    collide with the ground."""
    key = str(model)
    if key in MEASURED_MAX_CONTACTS:
        measured = MEASURED_MAX_CONTACTS[key]
    elif model.kind is WheelModelKind.SLICES:  # unmeasured N: up to five touching slices, two points each
        measured = NUM_WHEELS * 2 * min(model.slices, 5)
    else:
        raise ValueError(f"no contact measurement for wheel model {model}")
    return int(1.5 * measured) + (0 if wheels_only else FALLEN_ROBOT_CONTACTS)


@dataclass(kw_only=True)
class SimConfig:
    """Simulation settings; defaults are the training settings."""

    num_worlds: int = 1
    wheel_model: str = "slices:9"
    """``slices:N``, ``sphere``, ``barrel`` or ``mesh``."""
    device: str | None = None
    """Warp device; ``None`` picks CUDA when available."""
    usd_path: Path = DEFAULT_USD_PATH
    physics_dt: float = 0.005
    """[s] 200 Hz."""
    decimation: int = 4
    """Physics steps per control step (50 Hz control)."""
    solver_iterations: int = 5
    """MuJoCo solver iterations (upper bound: the solver stops earlier once ``tolerance`` is met). 5, not mjlab's
    10: the physics tests' numbers are identical (benchmarks/README.md) and the env step is 1.23× faster on an H200
    (a standing or gliding robot converges in < 3 iterations; the cap binds only in falls)."""
    ls_iterations: int = 10
    """Line-search iterations per solver iteration (upper bound; 10, not 20, with ``solver_iterations``)."""
    cone: str = "pyramidal"
    """Friction cone, ``pyramidal`` or ``elliptic``."""
    solver: str = "newton"
    """MuJoCo constraint solver, ``newton`` or ``cg``."""
    tolerance: float | None = None
    """Solver convergence tolerance; ``None`` keeps MuJoCo's default (1e-8)."""
    ls_tolerance: float | None = None
    """Line-search tolerance; ``None`` keeps MuJoCo's default (0.01)."""
    warm_start: bool = True
    """Start each solve from the previous step's accelerations (MuJoCo's ``warmstart`` flag)."""
    ground_contacts: str = "all"
    """Which shapes the solver collides with the ground: ``all`` collision shapes, or only the ``wheels``; then
    the other shapes' ground touch (``buffers.nonwheel_contact``) is a height test of their geometry
    (``probe_ground_touch_kernel``) and they pass through the floor, which is fine for bodies whose touch ends
    the episode or is penalized, and saves the solver their contacts."""
    nconmax: int | None = None
    """Contacts per world; ``None`` uses ``contact_capacity(wheel_model)``."""
    njmax: int | None = None
    """Constraint rows per world; ``None`` sizes from nconmax."""
    ground_friction: float = GROUND_FRICTION
    use_cuda_graph: bool = True
    skate: SkateParams = field(default_factory=SkateParams)

    @property
    def control_dt(self) -> float:
        """[s] policy period."""
        return self.physics_dt * self.decimation


class ContactOverflowError(RuntimeError):
    """The solver dropped contacts or constraint rows; raise the buffer sizes."""


# --------------------------------------------------------------------------- kernels


@wp.kernel
def scatter_joint_targets_kernel(
    joint_target: wp.array2d[float],
    body_joint_coord: wp.array[wp.int32],
    coords_per_world: int,
    # output
    joint_target_q: wp.array[float],
):
    world, j = wp.tid()
    # Newton's joint_target_q follows the coordinate layout of joint_q (the free joint has 7 coordinates).
    joint_target_q[world * coords_per_world + body_joint_coord[j]] = joint_target[world, j]


@wp.kernel
def gather_robot_state_kernel(
    joint_q: wp.array[float],
    joint_qd: wp.array[float],
    body_q: wp.array[wp.transform],
    body_qd: wp.array[wp.spatial_vector],
    body_com: wp.array[wp.vec3],
    joint_target_q: wp.array[float],
    joint_target_ke: wp.array[float],
    joint_target_kd: wp.array[float],
    joint_effort_limit: wp.array[float],
    body_joint_coord: wp.array[wp.int32],
    body_joint_dof: wp.array[wp.int32],
    wheel_dof: wp.array[wp.int32],
    trunk_body: int,
    coords_per_world: int,
    dofs_per_world: int,
    bodies_per_world: int,
    # outputs
    joint_pos: wp.array2d[float],
    joint_vel: wp.array2d[float],
    joint_torque: wp.array2d[float],
    wheel_vel: wp.array2d[float],
    root_pos_w: wp.array[wp.vec3],
    root_quat_w: wp.array[wp.quat],
    root_lin_vel_w: wp.array[wp.vec3],
    root_ang_vel_w: wp.array[wp.vec3],
):
    world = wp.tid()
    for j in range(NUM_BODY_JOINTS):
        coord = world * coords_per_world + body_joint_coord[j]
        q = joint_q[coord]
        dof = world * dofs_per_world + body_joint_dof[j]
        qd = joint_qd[dof]
        joint_pos[world, j] = q
        joint_vel[world, j] = qd
        # The PD law MuJoCo's position actuator applies, clipped to the actuator force range.
        tau = joint_target_ke[dof] * (joint_target_q[coord] - q) - joint_target_kd[dof] * qd
        limit = joint_effort_limit[dof]
        joint_torque[world, j] = wp.clamp(tau, -limit, limit)
    for k in range(NUM_WHEELS):
        wheel_vel[world, k] = joint_qd[world * dofs_per_world + wheel_dof[k]]
    body = world * bodies_per_world + trunk_body
    pose = body_q[body]
    twist = body_qd[body]
    omega = wp.spatial_bottom(twist)
    # Newton body twists are (v_com, omega); the trunk origin moves with v_com + omega x (origin - com).
    com_offset = wp.quat_rotate(wp.transform_get_rotation(pose), body_com[body])
    root_pos_w[world] = wp.transform_get_translation(pose)
    root_quat_w[world] = wp.transform_get_rotation(pose)
    root_lin_vel_w[world] = wp.spatial_top(twist) - wp.cross(omega, com_offset)
    root_ang_vel_w[world] = omega


@wp.kernel
def gather_body_frames_kernel(
    body_q: wp.array[wp.transform],
    foot_bodies: wp.array[wp.int32],
    key_point_bodies: wp.array[wp.int32],
    key_point_offsets: wp.array[wp.vec3],
    bodies_per_world: int,
    # outputs
    foot_pos_w: wp.array2d[wp.vec3],
    foot_quat_w: wp.array2d[wp.quat],
    key_points_w: wp.array2d[wp.vec3],
):
    world = wp.tid()
    for side in range(2):
        pose = body_q[world * bodies_per_world + foot_bodies[side]]
        foot_pos_w[world, side] = wp.transform_get_translation(pose)
        foot_quat_w[world, side] = wp.transform_get_rotation(pose)
    for k in range(4):
        pose = body_q[world * bodies_per_world + key_point_bodies[k]]
        key_points_w[world, k] = wp.transform_point(pose, key_point_offsets[k])


@wp.kernel
def clear_contact_sums_kernel(
    # outputs
    wheel_normal_force: wp.array2d[float],
    nonwheel_contact: wp.array[float],
    contact_count: wp.array[wp.int32],
    body_ground_touch: wp.array2d[wp.int32],
):
    world = wp.tid()
    for k in range(NUM_WHEELS):
        wheel_normal_force[world, k] = 0.0
    nonwheel_contact[world] = 0.0
    contact_count[world] = 0
    for body in range(body_ground_touch.shape[1]):
        body_ground_touch[world, body] = 0


@wp.kernel
def accumulate_ground_contacts_kernel(
    rigid_contact_count: wp.array[wp.int32],
    contact_shape0: wp.array[wp.int32],
    contact_shape1: wp.array[wp.int32],
    contact_normal: wp.array[wp.vec3],
    contact_f: wp.array[wp.spatial_vector],
    shape_body: wp.array[wp.int32],
    shape_wheel: wp.array[wp.int32],
    shapes_per_world: int,
    bodies_per_world: int,
    robot_shape_count: int,
    # outputs
    wheel_normal_force: wp.array2d[float],
    nonwheel_contact: wp.array[float],
    contact_count: wp.array[wp.int32],
    body_ground_touch: wp.array2d[wp.int32],
):
    contact = wp.tid()
    if contact >= rigid_contact_count[0]:
        return
    shape0 = contact_shape0[contact]
    shape1 = contact_shape1[contact]
    if shape0 < 0 or shape1 < 0:
        return
    # Ground contacts pair one robot shape with the static ground (body -1).
    robot_shape = shape0
    if shape_body[shape0] < 0:
        robot_shape = shape1
    elif shape_body[shape1] >= 0:
        return  # robot-robot contact (self-collision is off; defensive)
    if robot_shape >= robot_shape_count:
        return
    world = robot_shape / shapes_per_world
    wp.atomic_add(contact_count, world, 1)
    slot = shape_wheel[robot_shape % shapes_per_world]
    normal_force = wp.abs(wp.dot(wp.spatial_top(contact_f[contact]), wp.normalize(contact_normal[contact])))
    if slot >= 0:
        wp.atomic_add(wheel_normal_force, world, slot, normal_force)
    else:
        wp.atomic_add(nonwheel_contact, world, 1.0)
        body_ground_touch[world, shape_body[robot_shape] - world * bodies_per_world] = 1  # same value from all


@wp.func
def shape_lowest_z(geo_type: int, scale: wp.vec3, pose: wp.transform) -> float:
    """Lowest world z [m] of a sphere, box, capsule or cylinder (Newton: axis local z, scale = radius, half height)."""
    p = wp.transform_get_translation(pose)
    rotation = wp.transform_get_rotation(pose)
    ex = wp.quat_rotate(rotation, wp.vec3(1.0, 0.0, 0.0))
    ey = wp.quat_rotate(rotation, wp.vec3(0.0, 1.0, 0.0))
    ez = wp.quat_rotate(rotation, wp.vec3(0.0, 0.0, 1.0))
    drop = scale[0]  # sphere
    if geo_type == int(newton.GeoType.BOX):
        drop = wp.abs(ex[2]) * scale[0] + wp.abs(ey[2]) * scale[1] + wp.abs(ez[2]) * scale[2]
    elif geo_type == int(newton.GeoType.CAPSULE):
        drop = wp.abs(ez[2]) * scale[1] + scale[0]
    elif geo_type == int(newton.GeoType.CYLINDER):
        drop = wp.abs(ez[2]) * scale[1] + scale[0] * wp.sqrt(wp.max(1.0 - ez[2] * ez[2], 0.0))
    return p[2] - drop


@wp.kernel
def probe_ground_touch_kernel(
    body_q: wp.array[wp.transform],
    shape_body: wp.array[wp.int32],
    shape_transform: wp.array[wp.transform],
    shape_type: wp.array[wp.int32],
    shape_scale: wp.array[wp.vec3],
    probe_shapes: wp.array[wp.int32],
    shapes_per_world: int,
    bodies_per_world: int,
    ground_height: float,
    # outputs
    nonwheel_contact: wp.array[float],
    body_ground_touch: wp.array2d[wp.int32],
):
    """Count the probe shapes of each world whose lowest point is below ``ground_height`` (ground touch)."""
    world, k = wp.tid()
    shape = world * shapes_per_world + probe_shapes[k]
    pose = wp.transform_multiply(body_q[shape_body[shape]], shape_transform[shape])
    if shape_lowest_z(shape_type[shape], shape_scale[shape], pose) < ground_height:
        wp.atomic_add(nonwheel_contact, world, 1.0)
        body_ground_touch[world, shape_body[shape] - world * bodies_per_world] = 1


@wp.kernel
def count_ground_touch_kernel(
    body_ground_touch: wp.array2d[wp.int32],
    body_contact_class: wp.array[wp.int32],
    # outputs
    fall_contact: wp.array[float],
    undesired_contact: wp.array[float],
):
    """Count each world's bodies touching the ground per ``GroundContactClass`` (a body counts once)."""
    world = wp.tid()
    falls = float(0.0)
    undesired = float(0.0)
    for body in range(body_contact_class.shape[0]):
        if body_ground_touch[world, body] != 0:
            kind = body_contact_class[body]
            if kind == 2:
                falls += 1.0
            elif kind == 1:
                undesired += 1.0
    fall_contact[world] = falls
    undesired_contact[world] = undesired


@wp.kernel
def threshold_wheel_contacts_kernel(
    wheel_normal_force: wp.array2d[float],
    threshold: float,
    # output
    wheel_contact: wp.array2d[float],
):
    world, k = wp.tid()
    wheel_contact[world, k] = wp.where(wheel_normal_force[world, k] > threshold, 1.0, 0.0)


@wp.kernel
def reset_joint_state_kernel(
    world_mask: wp.array[wp.bool],
    root_pos: wp.array[wp.vec3],
    root_quat: wp.array[wp.quat],
    root_lin_vel: wp.array[wp.vec3],
    root_ang_vel: wp.array[wp.vec3],
    joint_pos: wp.array2d[float],
    joint_vel: wp.array2d[float],
    wheel_vel: wp.array2d[float],
    body_joint_coord: wp.array[wp.int32],
    body_joint_dof: wp.array[wp.int32],
    wheel_coord: wp.array[wp.int32],
    wheel_dof: wp.array[wp.int32],
    body_com: wp.array[wp.vec3],
    trunk_body: int,
    coords_per_world: int,
    dofs_per_world: int,
    bodies_per_world: int,
    # outputs
    joint_q: wp.array[float],
    joint_qd: wp.array[float],
    joint_target_q: wp.array[float],
):
    """Write the masked worlds' reset state into Newton's joint coordinates.

    ``root_lin_vel`` is the trunk-origin velocity and ``root_ang_vel`` the angular velocity, both world frame
    (what ``gather_robot_state_kernel`` reads back). Newton 1.8's free-joint ``joint_qd`` is ``(v, omega)``,
    linear first, with ``v`` the velocity of the child body's COM, both in the joint's parent frame, which for
    our root joint is the world (``joint_X_p`` = identity, tests/sim/test_reset_state.py).
    """
    world = wp.tid()
    if not world_mask[world]:
        return
    q0 = world * coords_per_world
    qd0 = world * dofs_per_world
    p = root_pos[world]
    r = wp.normalize(root_quat[world])
    for i in range(3):
        joint_q[q0 + i] = p[i]
    for i in range(4):
        joint_q[q0 + 3 + i] = r[i]
    w = root_ang_vel[world]
    # origin → COM velocity: v_com = v_origin + omega x (R com), with this world's (possibly randomized) COM
    v = root_lin_vel[world] + wp.cross(w, wp.quat_rotate(r, body_com[world * bodies_per_world + trunk_body]))
    for i in range(3):
        joint_qd[qd0 + i] = v[i]
        joint_qd[qd0 + 3 + i] = w[i]
    for j in range(NUM_BODY_JOINTS):
        joint_q[q0 + body_joint_coord[j]] = joint_pos[world, j]
        joint_qd[qd0 + body_joint_dof[j]] = joint_vel[world, j]
        joint_target_q[q0 + body_joint_coord[j]] = joint_pos[world, j]
    for k in range(NUM_WHEELS):
        joint_q[q0 + wheel_coord[k]] = 0.0
        joint_qd[qd0 + wheel_dof[k]] = wheel_vel[world, k]


# --------------------------------------------------------------------------- buffers + simulator


class SimBuffers:
    """Per-world arrays in our joint order, allocated once; the env kernels read them."""

    def __init__(self, num_worlds: int, device, *, bodies_per_world: int = 1):
        w = num_worlds
        self.joint_target = wp.zeros((w, NUM_BODY_JOINTS), dtype=float, device=device)
        """PD position targets [rad], ``[world, 23]``."""
        self.joint_pos = wp.zeros((w, NUM_BODY_JOINTS), dtype=float, device=device)
        self.joint_vel = wp.zeros((w, NUM_BODY_JOINTS), dtype=float, device=device)
        self.joint_torque = wp.zeros((w, NUM_BODY_JOINTS), dtype=float, device=device)
        """Applied PD torque [N·m]."""
        self.wheel_vel = wp.zeros((w, NUM_WHEELS), dtype=float, device=device)
        """Wheel spin rates [rad/s] about the foot's +y axis, left rear→front then right."""
        self.wheel_normal_force = wp.zeros((w, NUM_WHEELS), dtype=float, device=device)
        """Ground normal force on each wheel [N] (last physics substep)."""
        self.wheel_contact = wp.zeros((w, NUM_WHEELS), dtype=float, device=device)
        self.nonwheel_contact = wp.zeros(w, dtype=float, device=device)
        """Ground contacts of non-wheel shapes (count)."""
        self.body_ground_touch = wp.zeros((w, bodies_per_world), dtype=wp.int32, device=device)
        """1 where a body's non-wheel shape touches the ground, ``[world, bodies_per_world]``."""
        self.fall_contact = wp.zeros(w, dtype=float, device=device)
        """Bodies of class ``GroundContactClass.FALL`` touching the ground (count)."""
        self.undesired_contact = wp.zeros(w, dtype=float, device=device)
        """Bodies of class ``GroundContactClass.UNDESIRED`` touching the ground (count)."""
        self.contact_count = wp.zeros(w, dtype=wp.int32, device=device)
        """Ground contacts per world (count)."""
        self.root_pos_w = wp.zeros(w, dtype=wp.vec3, device=device)
        self.root_quat_w = wp.zeros(w, dtype=wp.quat, device=device)
        self.root_lin_vel_w = wp.zeros(w, dtype=wp.vec3, device=device)
        """Trunk-origin velocity [m/s], world frame."""
        self.root_ang_vel_w = wp.zeros(w, dtype=wp.vec3, device=device)
        self.foot_pos_w = wp.zeros((w, 2), dtype=wp.vec3, device=device)
        self.foot_quat_w = wp.zeros((w, 2), dtype=wp.quat, device=device)
        self.key_points_w = wp.zeros((w, 4), dtype=wp.vec3, device=device)
        # reset inputs (rows of worlds being reset are filled by the caller)
        self.reset_mask = wp.zeros(w, dtype=wp.bool, device=device)
        self.reset_root_pos = wp.zeros(w, dtype=wp.vec3, device=device)
        self.reset_root_quat = wp.zeros(w, dtype=wp.quat, device=device)
        self.reset_root_lin_vel = wp.zeros(w, dtype=wp.vec3, device=device)
        """Trunk-origin velocity [m/s], world frame (``reset_joint_state_kernel`` turns it into Newton's)."""
        self.reset_root_ang_vel = wp.zeros(w, dtype=wp.vec3, device=device)
        """Trunk angular velocity [rad/s], world frame."""
        self.reset_joint_pos = wp.zeros((w, NUM_BODY_JOINTS), dtype=float, device=device)
        self.reset_joint_vel = wp.zeros((w, NUM_BODY_JOINTS), dtype=float, device=device)
        self.reset_wheel_vel = wp.zeros((w, NUM_WHEELS), dtype=float, device=device)


class SkateSimulator:
    """N worlds of the T1 on skates, stepped at the control rate."""

    def __init__(self, cfg: SimConfig):
        self.cfg = cfg
        self.wheel_model = WheelModel.parse(cfg.wheel_model)
        if cfg.decimation < 1:
            raise ValueError(f"decimation must be >= 1, got {cfg.decimation}")
        _check_solver_options(cfg)
        self.model, self.layout = build_model(
            cfg.num_worlds,
            self.wheel_model,
            device=cfg.device,
            usd_path=cfg.usd_path,
            ground_friction=cfg.ground_friction,
            wheels_only=cfg.ground_contacts == "wheels",
        )
        self.device = self.model.device
        self.num_worlds = cfg.num_worlds
        self.use_newton_contacts = self.wheel_model.kind is WheelModelKind.BARREL
        self.ground_probe = cfg.ground_contacts == "wheels"
        """Non-wheel ground touch by height test instead of solver contacts."""
        self.nconmax = cfg.nconmax or contact_capacity(self.wheel_model, wheels_only=self.ground_probe)
        # Rows per contact: normal + 2 × 2 pyramidal friction edges; plus joint limits of 23 joints.
        self.njmax = cfg.njmax or (5 * self.nconmax + 2 * NUM_BODY_JOINTS)
        self.solver = newton.solvers.SolverMuJoCo(
            self.model,
            nconmax=self.nconmax,
            njmax=self.njmax,
            iterations=cfg.solver_iterations,
            ls_iterations=cfg.ls_iterations,
            cone=cfg.cone,
            solver=cfg.solver,
            tolerance=cfg.tolerance,
            ls_tolerance=cfg.ls_tolerance,
            integrator="implicitfast",
            use_mujoco_contacts=not self.use_newton_contacts,
        )
        self._silence_convergence_warnings()
        if not cfg.warm_start:
            self._disable_warm_start()
        rigid_contact_max = self.solver.get_max_contact_count()
        self.collision_pipeline = newton.CollisionPipeline(
            self.model, rigid_contact_max=rigid_contact_max, soft_contact_max=0
        )
        self.contacts = self.collision_pipeline.contacts()
        kinds = {self.solver.ObservableKind.CONTACT_F, self.solver.ObservableKind.OVERFLOW}
        self.observables = self.solver.observables(kinds, contacts=self.contacts)
        self.state_0 = self.model.state()
        self.state_1 = self.model.state()
        self.control = self.model.control()
        self.buffers = SimBuffers(cfg.num_worlds, self.device, bodies_per_world=self.layout.bodies_per_world)
        self._upload_layout()
        self.overflow_flags = wp.zeros(cfg.num_worlds, dtype=wp.int32, device=self.device)
        """OR of the solver's buffer-overflow bits (``capacity_overflow_mask``) over the last control step."""
        self.graph = None
        self._set_initial_state()

    # ------------------------------------------------------------------ setup

    def _silence_convergence_warnings(self) -> None:
        """Keep MuJoCo Warp's overflow prints, drop its per-step "iteration limit reached" prints.

        With 10 solver iterations (a throughput choice) hitting the limit is normal during falls; buffer
        overflows are still printed and, separately, raised by ``check_overflow``.
        """
        import mujoco_warp as mjw

        opt = self.solver.mjw_model.opt
        opt.warn_overflow = (
            int(opt.warn_overflow) & ~int(mjw.OverflowType.ITERATIONS) & ~int(mjw.OverflowType.LS_ITERATIONS)
        )

    def _disable_warm_start(self) -> None:
        """Set MuJoCo's ``warmstart`` disable bit (read at launch time, so before any graph capture)."""
        import mujoco_warp as mjw

        opt = self.solver.mjw_model.opt
        opt.disableflags = int(opt.disableflags) | int(mjw.DisableBit.WARMSTART)

    def _upload_layout(self) -> None:
        layout: RobotLayout = self.layout
        dev = self.device
        self._body_joint_coord = wp.array(layout.body_joint_coord, dtype=wp.int32, device=dev)
        self._body_joint_dof = wp.array(layout.body_joint_dof, dtype=wp.int32, device=dev)
        self._wheel_coord = wp.array(layout.wheel_coord, dtype=wp.int32, device=dev)
        self._wheel_dof = wp.array(layout.wheel_dof, dtype=wp.int32, device=dev)
        self._foot_bodies = wp.array(layout.foot_bodies, dtype=wp.int32, device=dev)
        self._key_point_bodies = wp.array(layout.key_point_bodies, dtype=wp.int32, device=dev)
        self._key_point_offsets = wp.array(np.asarray(t1.KEY_POINT_OFFSETS), dtype=wp.vec3, device=dev)
        self._shape_wheel = wp.array(layout.shape_wheel, dtype=wp.int32, device=dev)
        self._robot_shape_count = layout.shapes_per_world * self.num_worlds
        probes = np.flatnonzero(layout.shape_is_collider & (layout.shape_wheel < 0)).astype(np.int32)
        self._probe_shapes = wp.array(probes, dtype=wp.int32, device=dev)
        """Shapes (index in a world) whose ground touch is a height test when ``ground_probe``."""
        colliding = self._colliding_nonwheel_bodies()
        self._body_contact_class = wp.array(
            np.where(np.isin(np.arange(layout.bodies_per_world), colliding), GroundContactClass.UNDESIRED, 0).astype(
                np.int32
            ),
            dtype=wp.int32,
            device=dev,
        )
        """``GroundContactClass`` of each body; until ``set_ground_contact_bodies``: every colliding one UNDESIRED."""

    def _colliding_nonwheel_bodies(self) -> np.ndarray:
        lay = self.layout
        shape_body = self.model.shape_body.numpy()[: lay.shapes_per_world]
        return np.unique(shape_body[lay.shape_is_collider & (lay.shape_wheel < 0)])

    def set_ground_contact_bodies(self, *, fall: tuple[str, ...], undesired: tuple[str, ...]) -> None:
        """Classify the non-wheel bodies' ground touch: ``fall`` bodies count in ``buffers.fall_contact``,
        ``undesired`` ones in ``buffers.undesired_contact``; every colliding non-wheel body must be in one set.

        Raises:
            ValueError: an unknown or wheel body, a body in both sets, or a colliding body in neither.
        """
        names = self.layout.body_names
        unknown = [n for n in (*fall, *undesired) if n not in names]
        if unknown:
            raise ValueError(f"ground-contact bodies {unknown} are not bodies of the model; bodies: {list(names)}")
        both = sorted(set(fall) & set(undesired))
        if both:
            raise ValueError(f"bodies {both} are both fall and undesired ground-contact bodies")
        wheels = sorted({names[b] for b in self.layout.wheel_bodies} & {*fall, *undesired})
        if wheels:
            raise ValueError(f"wheel bodies {wheels} cannot be fall or undesired ground-contact bodies")
        classes = np.zeros(self.layout.bodies_per_world, dtype=np.int32)
        classes[[names.index(n) for n in undesired]] = GroundContactClass.UNDESIRED
        classes[[names.index(n) for n in fall]] = GroundContactClass.FALL
        missing = [names[b] for b in self._colliding_nonwheel_bodies() if classes[b] == 0]
        if missing:
            raise ValueError(f"colliding bodies {missing} are neither fall nor undesired ground-contact bodies")
        self._body_contact_class.assign(classes)

    def default_joint_pos(self) -> np.ndarray:
        """Default skating crouch [23] in our joint order [rad]."""
        pose = t1.default_joint_pos()
        return np.array([pose[n] for n in t1.JOINT_NAMES], dtype=np.float32)

    def default_root_height(self) -> float:
        """Trunk height [m] that puts the wheels on the ground in the default crouch (from FK)."""
        q = self.model.joint_q.numpy()[: self.layout.coords_per_world].copy()
        q[self.layout.body_joint_coord] = self.default_joint_pos()
        q[2] = 0.0
        body_q = _fk_one_world(self.model, q, self.layout)
        wheel_z = body_q[self.layout.wheel_bodies, 2]
        return float(-(wheel_z.min() - self.cfg.skate.wheel_radius))

    def _set_initial_state(self) -> None:
        w = self.num_worlds
        height = self.default_root_height()
        pose = np.tile(self.default_joint_pos(), (w, 1))
        self.reset(
            np.ones(w, dtype=bool),
            root_pos=np.tile([0.0, 0.0, height], (w, 1)),
            root_quat=np.tile([0.0, 0.0, 0.0, 1.0], (w, 1)),
            joint_pos=pose,
        )
        wp.copy(self.buffers.joint_target, self.buffers.reset_joint_pos)

    # ------------------------------------------------------------------ reset

    def reset(
        self,
        world_mask: np.ndarray,
        *,
        root_pos: np.ndarray,
        root_quat: np.ndarray,
        joint_pos: np.ndarray,
        root_lin_vel: np.ndarray | None = None,
        root_ang_vel: np.ndarray | None = None,
        joint_vel: np.ndarray | None = None,
        wheel_vel: np.ndarray | None = None,
    ) -> None:
        """Reset the worlds in ``world_mask`` [W] to the given full-size [W, ...] states (host arrays).

        ``root_lin_vel`` is the trunk-origin velocity [m/s] and ``root_ang_vel`` [rad/s] the angular velocity, both
        world frame: the values ``buffers.root_lin_vel_w`` / ``root_ang_vel_w`` read back.

        Convenience path for tests, the demo and evaluation; the env writes ``buffers.reset_*`` on the
        device and calls ``apply_reset()`` directly.
        """
        w = self.num_worlds
        b = self.buffers
        zeros3 = np.zeros((w, 3), dtype=np.float32)
        _check_shape("world_mask", world_mask, (w,))
        for name, value, shape in (
            ("root_pos", root_pos, (w, 3)),
            ("root_quat", root_quat, (w, 4)),
            ("joint_pos", joint_pos, (w, NUM_BODY_JOINTS)),
        ):
            _check_shape(name, value, shape)
        b.reset_mask.assign(np.asarray(world_mask, dtype=bool))
        b.reset_root_pos.assign(np.asarray(root_pos, dtype=np.float32))
        b.reset_root_quat.assign(np.asarray(root_quat, dtype=np.float32))
        b.reset_root_lin_vel.assign(zeros3 if root_lin_vel is None else np.asarray(root_lin_vel, np.float32))
        b.reset_root_ang_vel.assign(zeros3 if root_ang_vel is None else np.asarray(root_ang_vel, np.float32))
        b.reset_joint_pos.assign(np.asarray(joint_pos, dtype=np.float32))
        b.reset_joint_vel.assign(
            np.zeros((w, NUM_BODY_JOINTS), np.float32) if joint_vel is None else np.asarray(joint_vel, np.float32)
        )
        b.reset_wheel_vel.assign(
            np.zeros((w, NUM_WHEELS), np.float32) if wheel_vel is None else np.asarray(wheel_vel, np.float32)
        )
        self.apply_reset()
        # keep the policy-side targets consistent with the new pose
        target = b.joint_target.numpy()
        target[np.asarray(world_mask, dtype=bool)] = np.asarray(joint_pos, np.float32)[np.asarray(world_mask, bool)]
        b.joint_target.assign(target)

    def apply_reset(self) -> None:
        """Write ``buffers.reset_*`` into the masked worlds' joint state, then refresh FK and gathers."""
        b = self.buffers
        lay = self.layout
        wp.launch(
            reset_joint_state_kernel,
            dim=self.num_worlds,
            inputs=[
                b.reset_mask,
                b.reset_root_pos,
                b.reset_root_quat,
                b.reset_root_lin_vel,
                b.reset_root_ang_vel,
                b.reset_joint_pos,
                b.reset_joint_vel,
                b.reset_wheel_vel,
                self._body_joint_coord,
                self._body_joint_dof,
                self._wheel_coord,
                self._wheel_dof,
                self.model.body_com,
                lay.trunk_body,
                lay.coords_per_world,
                lay.dofs_per_world,
                lay.bodies_per_world,
            ],
            outputs=[self.state_0.joint_q, self.state_0.joint_qd, self.control.joint_target_q],
            device=self.device,
        )
        # only the reset worlds' bodies move; one articulation per world, so the world mask is the articulation mask
        newton.eval_fk(
            self.model, self.state_0.joint_q, self.state_0.joint_qd, self.state_0, mask=self.buffers.reset_mask
        )
        self._gather()

    # ------------------------------------------------------------------ stepping

    def simulate(self) -> None:
        """One control step without a graph of its own (``step`` captures it; the env captures it inside its
        whole-step graph)."""
        b = self.buffers
        lay = self.layout
        wp.launch(
            scatter_joint_targets_kernel,
            dim=(self.num_worlds, NUM_BODY_JOINTS),
            inputs=[b.joint_target, self._body_joint_coord, lay.coords_per_world],
            outputs=[self.control.joint_target_q],
            device=self.device,
        )
        self.overflow_flags.zero_()
        for _ in range(self.cfg.decimation):
            if self.use_newton_contacts:
                self.collision_pipeline.collide(self.state_0, self.contacts)
            self.solver.step(
                self.state_0,
                self.state_1,
                self.control,
                self.contacts,
                self.cfg.physics_dt,
                observables=self.observables,
            )
            _or_into(self.overflow_flags, self.observables.overflow, self.device)
            self.state_0, self.state_1 = self.state_1, self.state_0
        if self.cfg.decimation % 2 == 1:
            # keep state_0 the same object across control steps so a captured graph replays correctly
            self.state_1.assign(self.state_0)
            self.state_0, self.state_1 = self.state_1, self.state_0
        self._gather()

    def _gather(self) -> None:
        b = self.buffers
        lay = self.layout
        s = self.state_0
        wp.launch(
            gather_robot_state_kernel,
            dim=self.num_worlds,
            inputs=[
                s.joint_q,
                s.joint_qd,
                s.body_q,
                s.body_qd,
                self.model.body_com,
                self.control.joint_target_q,
                self.model.joint_target_ke,
                self.model.joint_target_kd,
                self.model.joint_effort_limit,
                self._body_joint_coord,
                self._body_joint_dof,
                self._wheel_dof,
                lay.trunk_body,
                lay.coords_per_world,
                lay.dofs_per_world,
                lay.bodies_per_world,
            ],
            outputs=[
                b.joint_pos,
                b.joint_vel,
                b.joint_torque,
                b.wheel_vel,
                b.root_pos_w,
                b.root_quat_w,
                b.root_lin_vel_w,
                b.root_ang_vel_w,
            ],
            device=self.device,
        )
        wp.launch(
            gather_body_frames_kernel,
            dim=self.num_worlds,
            inputs=[s.body_q, self._foot_bodies, self._key_point_bodies, self._key_point_offsets, lay.bodies_per_world],
            outputs=[b.foot_pos_w, b.foot_quat_w, b.key_points_w],
            device=self.device,
        )
        wp.launch(
            clear_contact_sums_kernel,
            dim=self.num_worlds,
            outputs=[b.wheel_normal_force, b.nonwheel_contact, b.contact_count, b.body_ground_touch],
            device=self.device,
        )
        c = self.contacts
        wp.launch(
            accumulate_ground_contacts_kernel,
            dim=c.rigid_contact_max,
            inputs=[
                c.rigid_contact_count,
                c.rigid_contact_shape0,
                c.rigid_contact_shape1,
                c.rigid_contact_normal,
                self.observables.contact_f,
                self.model.shape_body,
                self._shape_wheel,
                lay.shapes_per_world,
                lay.bodies_per_world,
                self._robot_shape_count,
            ],
            outputs=[b.wheel_normal_force, b.nonwheel_contact, b.contact_count, b.body_ground_touch],
            device=self.device,
        )
        if self.ground_probe and self._probe_shapes.shape[0] > 0:
            m = self.model
            wp.launch(
                probe_ground_touch_kernel,
                dim=(self.num_worlds, self._probe_shapes.shape[0]),
                inputs=[s.body_q, m.shape_body, m.shape_transform, m.shape_type, m.shape_scale, self._probe_shapes,
                        lay.shapes_per_world, lay.bodies_per_world, GROUND_PROBE_HEIGHT],
                outputs=[b.nonwheel_contact, b.body_ground_touch],
                device=self.device,
            )
        wp.launch(
            count_ground_touch_kernel,
            dim=self.num_worlds,
            inputs=[b.body_ground_touch, self._body_contact_class],
            outputs=[b.fall_contact, b.undesired_contact],
            device=self.device,
        )
        wp.launch(
            threshold_wheel_contacts_kernel,
            dim=(self.num_worlds, NUM_WHEELS),
            inputs=[b.wheel_normal_force, WHEEL_CONTACT_FORCE_THRESHOLD],
            outputs=[b.wheel_contact],
            device=self.device,
        )

    def step(self) -> None:
        """Advance one control step with the PD targets in ``buffers.joint_target``."""
        if self.device.is_cuda and self.cfg.use_cuda_graph:
            if self.graph is None:
                with wp.ScopedCapture(device=self.device) as capture:
                    self.simulate()
                self.graph = capture.graph
            wp.capture_launch(self.graph)
        else:
            self.simulate()

    def check_overflow(self) -> None:
        """Raise ``ContactOverflowError`` if any world overflowed a solver buffer in the last step (host sync)."""
        flags = self.overflow_flags.numpy()
        if np.any(flags):
            worlds = np.flatnonzero(flags)
            raise ContactOverflowError(
                f"solver buffers overflowed in {len(worlds)} world(s) (first: world {worlds[0]}, bits "
                f"{int(flags[worlds[0]]):#x}); nconmax={self.nconmax}, njmax={self.njmax} per world. "
                "Raise SimConfig.nconmax/njmax."
            )

    def notify_model_changed(self, flags: int) -> None:
        """Tell the solver which model arrays were edited (domain randomization)."""
        self.solver.notify_model_changed(flags)


@wp.kernel
def or_flags_kernel(
    source: wp.array[wp.int32],
    mask: int,
    # output
    target: wp.array[wp.int32],
):
    world = wp.tid()
    target[world] = target[world] | (source[world] & mask)


def capacity_overflow_mask() -> int:
    """Overflow bits that mean dropped contacts or constraint rows (not the solver's iteration limits).

    MuJoCo Warp also reports ITERATIONS / LS_ITERATIONS (convergence, normal during falls with 10
    iterations) and CCD/EPA limits through the same bitmask; those are not buffer overflows.
    """
    import mujoco_warp as mjw

    bits = mjw.OverflowType
    solver = newton.solvers.SolverMuJoCo.OverflowBits
    return int(
        bits.NEFC
        | bits.NJMAX_NNZ
        | bits.BROADPHASE
        | bits.NARROWPHASE
        | bits.NVMAX
        | solver.CONTACT_PIPELINE
        | solver.SOLVER_NCONMAX
    )


def _or_into(target: wp.array, source: wp.array, device) -> None:
    wp.launch(or_flags_kernel, dim=target.shape[0], inputs=[source, _CAPACITY_MASK[0]], outputs=[target], device=device)


_CAPACITY_MASK = [capacity_overflow_mask()]


def _check_solver_options(cfg: SimConfig) -> None:
    """Raise ``ValueError`` naming the first bad solver option of ``cfg``."""
    if cfg.cone not in ("pyramidal", "elliptic"):
        raise ValueError(f"SimConfig.cone must be 'pyramidal' or 'elliptic', got {cfg.cone!r}")
    if cfg.ground_contacts not in GROUND_CONTACTS:
        raise ValueError(f"SimConfig.ground_contacts must be one of {GROUND_CONTACTS}, got {cfg.ground_contacts!r}")
    if cfg.solver not in ("newton", "cg"):
        raise ValueError(f"SimConfig.solver must be 'newton' or 'cg', got {cfg.solver!r}")
    if cfg.solver_iterations < 1 or cfg.ls_iterations < 1:
        raise ValueError(f"SimConfig.solver_iterations and ls_iterations must be >= 1, got "
                         f"{cfg.solver_iterations} and {cfg.ls_iterations}")
    for name in ("tolerance", "ls_tolerance"):
        value = getattr(cfg, name)
        if value is not None and not value > 0.0:
            raise ValueError(f"SimConfig.{name} must be > 0 or None, got {value}")
    for name in ("nconmax", "njmax"):
        value = getattr(cfg, name)
        if value is not None and value < 1:
            raise ValueError(f"SimConfig.{name} must be >= 1 or None, got {value}")


def _check_shape(name: str, value, shape: tuple[int, ...]) -> None:
    actual = np.shape(value)
    if actual != shape:
        raise ValueError(f"{name} must have shape {shape}, got {actual}")
    if np.asarray(value).dtype != bool and not np.all(np.isfinite(value)):
        raise ValueError(f"{name} contains non-finite values")


def _fk_one_world(model: newton.Model, joint_q: np.ndarray, layout: RobotLayout) -> np.ndarray:
    """Body positions [bodies_per_world, 3] of world 0 for coordinates ``joint_q`` (CPU FK)."""
    q_all = model.joint_q.numpy()
    q_all[: layout.coords_per_world] = joint_q
    q = wp.array(q_all, dtype=float, device=model.device)
    qd = wp.zeros_like(model.joint_qd)
    state = model.state()
    newton.eval_fk(model, q, qd, state)
    return state.body_q.numpy()[: layout.bodies_per_world, :3]
