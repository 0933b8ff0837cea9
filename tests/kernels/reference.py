"""NumPy reference math for the kernel tests, written from docs/rewards.md and kernels/math.py's conventions.

Quaternions are xyzw; scipy's ``Rotation`` uses the same order, so the references do not share code with Warp.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def random_quats(rng: np.random.Generator, n: int) -> np.ndarray:
    """Return ``n`` random unit quaternions xyzw, float32, shape [n, 4]."""
    q = rng.normal(size=(n, 4))
    return (q / np.linalg.norm(q, axis=1, keepdims=True)).astype(np.float32)


def rotate_inv(q_xyzw: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Express world vectors ``v [n, 3]`` in the frames ``q [n, 4]``."""
    return Rotation.from_quat(q_xyzw).inv().apply(v)


def yaw(q_xyzw: np.ndarray) -> np.ndarray:
    """Heading [rad] of each frame's x axis about world z."""
    x_axis = Rotation.from_quat(q_xyzw).apply(np.array([1.0, 0.0, 0.0]))
    x_axis = np.atleast_2d(x_axis)
    return np.arctan2(x_axis[:, 1], x_axis[:, 0])


def rotate_into_yaw(q_xyzw: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Express world vectors in the yaw-aligned base frame."""
    psi = yaw(q_xyzw)
    c, s = np.cos(psi), np.sin(psi)
    return np.stack([c * v[:, 0] + s * v[:, 1], -s * v[:, 0] + c * v[:, 1], v[:, 2]], axis=1)


def projected_gravity(q_xyzw: np.ndarray) -> np.ndarray:
    """Gravity direction (0, 0, -1) in the base frame."""
    n = q_xyzw.shape[0]
    return rotate_inv(q_xyzw, np.tile([0.0, 0.0, -1.0], (n, 1)))


def phi_exp(e: np.ndarray, sigma: float) -> np.ndarray:
    """exp(-e^2 / sigma^2)."""
    return np.exp(-(e**2) / sigma**2)


# ---------------------------------------------------------------- random env inputs

VEC3_FIELDS = ("root_pos_w", "root_lin_vel_w", "root_ang_vel_w", "command")


def random_wheel_contact(rng: np.random.Generator, num_worlds: int) -> np.ndarray:
    """[W, 8] 0/1: each foot touches with probability 1/2, then a random nonempty subset of its wheels."""
    foot = rng.uniform(size=(num_worlds, 2, 1)) < 0.5
    wheels = rng.integers(0, 2, size=(num_worlds, 2, 4)).astype(bool)
    wheels[:, :, 0] |= ~wheels.any(axis=2)
    return (foot & wheels).reshape(num_worlds, 8).astype(np.float32)


def random_frame_arrays(rng: np.random.Generator, num_worlds: int) -> dict[str, np.ndarray]:
    """Random values for every ``RobotFrame`` field (float32 NumPy), spanning the reward thresholds."""
    w = num_worlds
    a = {
        "root_pos_w": rng.normal(size=(w, 3)) * [1.0, 1.0, 0.2] + [0.0, 0.0, 0.6],
        "root_quat_w": random_quats(rng, w),
        "root_lin_vel_w": rng.normal(size=(w, 3)),
        "root_ang_vel_w": rng.normal(size=(w, 3)),
        "joint_pos": rng.uniform(-2.5, 2.5, size=(w, 21)),
        "joint_vel": rng.normal(size=(w, 21)) * 3.0,
        "joint_torque": rng.normal(size=(w, 21)) * 10.0,
        "wheel_vel": rng.normal(size=(w, 8)) * 30.0,
        "wheel_contact": random_wheel_contact(rng, w),
        "wheel_normal_force": rng.uniform(0.0, 80.0, size=(w, 8)),
        "foot_pos_w": rng.normal(size=(w, 2, 3)),
        "foot_quat_w": random_quats(rng, 2 * w).reshape(w, 2, 4),
        "key_points_w": rng.normal(size=(w, 4, 3)) * 0.3,
        "fall_contact": rng.integers(0, 3, size=w).astype(float),
        "undesired_contact": rng.integers(0, 3, size=w).astype(float),
        "actions": rng.normal(size=(w, 21)),
        "prev_actions": rng.normal(size=(w, 21)),
        "prev_joint_vel": rng.normal(size=(w, 21)) * 3.0,
        "command": rng.uniform(-1.0, 2.0, size=(w, 3)),
        "episode_time": rng.uniform(0.0, 20.0, size=w),
    }
    return {k: np.asarray(v, dtype=np.float32) for k, v in a.items()}


def frame_from_arrays(arrays: dict[str, np.ndarray], device: str):
    """Upload ``arrays`` and fill a ``RobotFrame``."""
    import warp as wp

    from newton_skate.kernels.frame import make_robot_frame

    dtypes = {"root_quat_w": wp.quat, "foot_quat_w": wp.quat, "foot_pos_w": wp.vec3, "key_points_w": wp.vec3}
    dtypes.update({k: wp.vec3 for k in VEC3_FIELDS})
    return make_robot_frame(**{k: wp.array(v, dtype=dtypes.get(k, float), device=device) for k, v in arrays.items()})


CONTROL_DT = 0.015
"""Control period [s] of the kernel tests: not the env's default 0.02 s, so a kernel that ignored the one it is given
(``RobotConstants.control_dt``) fails against the references."""


def constants_arrays(rng: np.random.Generator, num_worlds: int) -> dict[str, np.ndarray | float]:
    """T1 joint constants and random per-world friction and wheel damping."""
    from newton_skate.robot import t1

    default = t1.default_joint_pos()
    names = t1.CONTROLLED_JOINTS
    return {
        "default_joint_pos": np.array([default[n] for n in names], dtype=np.float32),
        "joint_lower": np.array([t1.joint(n).lower for n in names], dtype=np.float32),
        "joint_upper": np.array([t1.joint(n).upper for n in names], dtype=np.float32),
        "friction": rng.uniform(0.5, 1.2, size=num_worlds).astype(np.float32),
        "wheel_damping": rng.uniform(5e-5, 2e-4, size=num_worlds).astype(np.float32),
        "wheel_radius": 0.032,
        "wheel_inertia": 4.07e-5,
        "control_dt": CONTROL_DT,
    }


def constants_from_arrays(values: dict, device: str):
    """Upload ``values`` and fill a ``RobotConstants``."""
    import warp as wp

    from newton_skate.kernels.frame import make_robot_constants

    return make_robot_constants(**{
        k: (wp.array(v, dtype=float, device=device) if isinstance(v, np.ndarray) else v) for k, v in values.items()
    })


def foot_contact(wheel_contact: np.ndarray) -> np.ndarray:
    """[W, 2] bool: any wheel of the foot touching."""
    return (wheel_contact.reshape(-1, 2, 4) > 0.5).any(axis=2)
