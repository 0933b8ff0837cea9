"""Per-world inputs the env gathers each control step, grouped in Warp structs.

``RobotFrame`` holds references to the env's arrays (allocated once in ``env/buffers.py``); a struct is a
bundle of pointers, so filling it once and launching it every step is CUDA-graph safe as long as the arrays
are never reallocated. ``RobotConstants`` holds the per-joint constants and per-world physical parameters.

| field               | shape / dtype     | meaning                                                          | unit    |
|---------------------|-------------------|------------------------------------------------------------------|---------|
| root_pos_w          | [W] vec3          | trunk origin, world frame                                        | m       |
| root_quat_w         | [W] quat (xyzw)   | trunk orientation                                                 | -      |
| root_lin_vel_w      | [W] vec3          | trunk origin linear velocity, world frame                        | m/s     |
| root_ang_vel_w      | [W] vec3          | trunk angular velocity, world frame                               | rad/s  |
| joint_pos           | [W, 21] float     | controlled joint positions (absolute)                             | rad    |
| joint_vel           | [W, 21] float     | controlled joint velocities                                       | rad/s  |
| joint_torque        | [W, 21] float     | applied PD torques                                                | N·m    |
| wheel_vel           | [W, 8] float      | wheel spin rates about their axles                                | rad/s  |
| wheel_contact       | [W, 8] float      | 1 where the wheel touches the ground, else 0                      | -      |
| wheel_normal_force  | [W, 8] float      | ground normal force on each wheel                                 | N      |
| foot_pos_w          | [W, 2] vec3       | foot link origins (0 = left, 1 = right)                           | m      |
| foot_quat_w         | [W, 2] quat       | foot link orientations                                            | -      |
| key_points_w        | [W, 4] vec3       | L hand, R hand, L foot, R foot key points (kernels/math.py)      | m       |
| fall_contact        | [W] float         | fall bodies touching the ground (TerminationCfg)                  | -      |
| undesired_contact   | [W] float         | other non-wheel bodies touching it (thighs, shins, feet, hands)   | -      |
| actions             | [W, 21] float     | policy action applied this step                                   | -      |
| prev_actions        | [W, 21] float     | policy action of the step before                                  | -      |
| prev_joint_vel      | [W, 21] float     | joint velocities one control step earlier                         | rad/s  |
| command             | [W] vec3          | (v_x, v_y, omega_z) command, yaw-aligned base frame           | m/s, rad/s |
| episode_time        | [W] float         | time since the world's last reset                                 | s      |

``RobotConstants``: ``default_joint_pos``, ``joint_lower``, ``joint_upper`` ([21] float, rad), ``friction``
([W] float, the world's randomized wheel-ground friction coefficient), ``wheel_damping`` ([W] float, the
world's randomized wheel bearing damping d_w [N·m·s/rad]), ``wheel_radius`` [m] and ``wheel_inertia`` (I_w,
spin-axis inertia plus armature [kg·m²]) as scalars.
"""

from __future__ import annotations

import warp as wp

from newton_skate.kernels.math import NUM_CONTROLLED_JOINTS, NUM_FEET, NUM_KEY_POINTS, NUM_WHEELS


@wp.struct
class RobotFrame:
    """References to the env's per-world state arrays of one control step (module docstring table)."""

    root_pos_w: wp.array[wp.vec3]
    root_quat_w: wp.array[wp.quat]
    root_lin_vel_w: wp.array[wp.vec3]
    root_ang_vel_w: wp.array[wp.vec3]
    joint_pos: wp.array2d[float]
    joint_vel: wp.array2d[float]
    joint_torque: wp.array2d[float]
    wheel_vel: wp.array2d[float]
    wheel_contact: wp.array2d[float]
    wheel_normal_force: wp.array2d[float]
    foot_pos_w: wp.array2d[wp.vec3]
    foot_quat_w: wp.array2d[wp.quat]
    key_points_w: wp.array2d[wp.vec3]
    fall_contact: wp.array[float]
    undesired_contact: wp.array[float]
    actions: wp.array2d[float]
    prev_actions: wp.array2d[float]
    prev_joint_vel: wp.array2d[float]
    command: wp.array[wp.vec3]
    episode_time: wp.array[float]


@wp.struct
class RobotConstants:
    """Joint constants and per-world physical parameters (module docstring)."""

    default_joint_pos: wp.array[float]
    joint_lower: wp.array[float]
    joint_upper: wp.array[float]
    friction: wp.array[float]
    wheel_damping: wp.array[float]
    wheel_radius: float
    wheel_inertia: float
    control_dt: float
    """Control period [s]: the env's ``SimConfig.control_dt`` (physics_dt x decimation), the step the reward
    state, the reward sum and the time-out integrate over."""


_FRAME_SHAPES: dict[str, tuple[int | None, ...]] = {
    "root_pos_w": (None,),
    "root_quat_w": (None,),
    "root_lin_vel_w": (None,),
    "root_ang_vel_w": (None,),
    "joint_pos": (None, NUM_CONTROLLED_JOINTS),
    "joint_vel": (None, NUM_CONTROLLED_JOINTS),
    "joint_torque": (None, NUM_CONTROLLED_JOINTS),
    "wheel_vel": (None, NUM_WHEELS),
    "wheel_contact": (None, NUM_WHEELS),
    "wheel_normal_force": (None, NUM_WHEELS),
    "foot_pos_w": (None, NUM_FEET),
    "foot_quat_w": (None, NUM_FEET),
    "key_points_w": (None, NUM_KEY_POINTS),
    "fall_contact": (None,),
    "undesired_contact": (None,),
    "actions": (None, NUM_CONTROLLED_JOINTS),
    "prev_actions": (None, NUM_CONTROLLED_JOINTS),
    "prev_joint_vel": (None, NUM_CONTROLLED_JOINTS),
    "command": (None,),
    "episode_time": (None,),
}
FRAME_FIELDS: tuple[str, ...] = tuple(_FRAME_SHAPES)
"""Names of the ``RobotFrame`` fields, in declaration order."""


def _check_shape(owner: str, name: str, array: wp.array, expected: tuple[int | None, ...], num_worlds: int) -> None:
    want = tuple(num_worlds if s is None else s for s in expected)
    if tuple(array.shape) != want:
        raise ValueError(f"{owner}: {name} must have shape {list(want)}, got {list(array.shape)}")


def make_robot_frame(**arrays: wp.array) -> RobotFrame:
    """Fill a ``RobotFrame`` from the env's arrays, passed by field name; check every shape.

    Raises:
        ValueError: a field is missing or unknown, or an array has the wrong shape.
    """
    missing = [n for n in FRAME_FIELDS if n not in arrays]
    unknown = [n for n in arrays if n not in _FRAME_SHAPES]
    if missing or unknown:
        raise ValueError(f"make_robot_frame: missing fields {missing}, unknown fields {unknown}")
    num_worlds = arrays["root_pos_w"].shape[0]
    frame = RobotFrame()
    for name in FRAME_FIELDS:
        _check_shape("make_robot_frame", name, arrays[name], _FRAME_SHAPES[name], num_worlds)
        setattr(frame, name, arrays[name])
    return frame


def make_robot_constants(
    *,
    default_joint_pos: wp.array,
    joint_lower: wp.array,
    joint_upper: wp.array,
    friction: wp.array,
    wheel_damping: wp.array,
    wheel_radius: float,
    wheel_inertia: float,
    control_dt: float,
) -> RobotConstants:
    """Fill a ``RobotConstants``; ``friction`` and ``wheel_damping`` are per world ``[W]``, ``control_dt`` [s] > 0."""
    if not control_dt > 0.0:
        raise ValueError(f"make_robot_constants: control_dt must be > 0 [s], got {control_dt}")
    for name, array in (("default_joint_pos", default_joint_pos), ("joint_lower", joint_lower),
                        ("joint_upper", joint_upper)):
        _check_shape("make_robot_constants", name, array, (NUM_CONTROLLED_JOINTS,), 0)
    if friction.shape != wheel_damping.shape or len(friction.shape) != 1:
        raise ValueError(
            f"make_robot_constants: friction and wheel_damping must both be [W], got {list(friction.shape)} "
            f"and {list(wheel_damping.shape)}"
        )
    constants = RobotConstants()
    constants.default_joint_pos = default_joint_pos
    constants.joint_lower = joint_lower
    constants.joint_upper = joint_upper
    constants.friction = friction
    constants.wheel_damping = wheel_damping
    constants.wheel_radius = float(wheel_radius)
    constants.wheel_inertia = float(wheel_inertia)
    constants.control_dt = float(control_dt)
    return constants


def allocate_robot_frame(num_worlds: int, device: wp.context.Devicelike = None) -> RobotFrame:
    """Allocate zeroed arrays for every field and return the frame (tests, kinematic tools); quats = identity."""
    dtypes = {"root_pos_w": wp.vec3, "root_quat_w": wp.quat, "root_lin_vel_w": wp.vec3, "root_ang_vel_w": wp.vec3,
              "foot_pos_w": wp.vec3, "foot_quat_w": wp.quat, "key_points_w": wp.vec3, "command": wp.vec3}
    arrays = {}
    for name, shape in _FRAME_SHAPES.items():
        full = tuple(num_worlds if s is None else s for s in shape)
        arrays[name] = wp.zeros(full, dtype=dtypes.get(name, float), device=device)
    arrays["root_quat_w"].fill_(wp.quat_identity())
    arrays["foot_quat_w"].fill_(wp.quat_identity())
    return make_robot_frame(**arrays)
