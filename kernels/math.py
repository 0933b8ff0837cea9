"""Conventions and small math helpers shared by every kernel module.

Conventions (stated once, here):

- ``W`` = number of worlds; every per-world array is ``[world, ...]``.
- Quaternions are xyzw (``wp.quat(x, y, z, w)``), unit length, rotating body-frame vectors into the world frame.
- World frame: z up, gravity along -z.
- Robot base = the ``Trunk`` link. "Root" quantities are the trunk origin's pose and twist in the world frame.
- Base frame = the trunk frame. Yaw-aligned base frame (``yaw frame``) = the base frame rotated back to level:
  origin at the trunk, x = heading (the trunk x axis projected onto the ground plane), z = world up.
- Controlled joints = the 21 of ``newton_skate.robot.t1.CONTROLLED_JOINTS`` (T1_serial order without the two
  head joints).
- Wheels: 8, index 0..3 = left skate rear→front, 4..7 = right skate rear→front.
- Feet: index 0 = left, 1 = right.
- Key points: 4, index 0 = left hand, 1 = right hand, 2 = left foot (skate axle-row centre), 3 = right foot,
  world positions supplied by the env (``t1.KEY_POINT_BODIES`` / ``t1.KEY_POINT_OFFSETS``).
- The control period is not a constant here: kernels read the env's ``SimConfig.control_dt`` (``control_dt`` of
  ``RobotConstants`` / ``TerminationParams``), so an env with another decimation integrates at its own step.
- Masks (reset masks, termination flags) are ``wp.array[wp.int32]`` with nonzero = true.
"""

from __future__ import annotations

import warp as wp

from newton_skate.kernels.layout import KEY_POINT_LEFT_FOOT as KEY_POINT_LEFT_FOOT
from newton_skate.kernels.layout import KEY_POINT_RIGHT_FOOT as KEY_POINT_RIGHT_FOOT
from newton_skate.kernels.layout import NUM_CONTROLLED_JOINTS as NUM_CONTROLLED_JOINTS
from newton_skate.kernels.layout import NUM_FEET as NUM_FEET
from newton_skate.kernels.layout import NUM_KEY_POINTS as NUM_KEY_POINTS
from newton_skate.kernels.layout import NUM_WHEELS as NUM_WHEELS
from newton_skate.kernels.layout import WHEELS_PER_FOOT as WHEELS_PER_FOOT

vec6 = wp.types.vector(length=6, dtype=wp.float32)
"""Command-filter state (v_x, v_y, v_z, w_x, w_y, w_z)."""


@wp.func
def rotate_into_base(root_quat_w: wp.quat, v_w: wp.vec3) -> wp.vec3:
    """Express a world-frame vector in the base frame."""
    return wp.quat_rotate_inv(root_quat_w, v_w)


@wp.func
def yaw_from_quat(q: wp.quat) -> float:
    """Heading angle [rad] of the base x axis about world z, in (-pi, pi]."""
    x_axis = wp.quat_rotate(q, wp.vec3(1.0, 0.0, 0.0))
    return wp.atan2(x_axis[1], x_axis[0])


@wp.func
def yaw_quat(q: wp.quat) -> wp.quat:
    """Yaw-only rotation with the heading of ``q`` (the yaw-aligned base frame)."""
    return wp.quat_from_axis_angle(wp.vec3(0.0, 0.0, 1.0), yaw_from_quat(q))


@wp.func
def rotate_into_yaw_frame(root_quat_w: wp.quat, v_w: wp.vec3) -> wp.vec3:
    """Express a world-frame vector in the yaw-aligned base frame."""
    return wp.quat_rotate_inv(yaw_quat(root_quat_w), v_w)


@wp.func
def projected_gravity(root_quat_w: wp.quat) -> wp.vec3:
    """Unit gravity direction (0, 0, -1) expressed in the base frame; (0, 0, -1) when upright."""
    return wp.quat_rotate_inv(root_quat_w, wp.vec3(0.0, 0.0, -1.0))


@wp.func
def tilt_angle(root_quat_w: wp.quat) -> float:
    """Angle [rad] between the base z axis and world up, in [0, pi]."""
    up = wp.quat_rotate(root_quat_w, wp.vec3(0.0, 0.0, 1.0))
    return wp.acos(wp.clamp(up[2], -1.0, 1.0))


@wp.func
def phi_exp(e: float, sigma: float) -> float:
    """Gaussian tracking kernel exp(-e^2 / sigma^2), in (0, 1]."""
    return wp.exp(-(e * e) / (sigma * sigma))


@wp.func
def is_finite_vec3(v: wp.vec3) -> bool:
    """True when all three components are finite."""
    return wp.isfinite(v[0]) and wp.isfinite(v[1]) and wp.isfinite(v[2])


@wp.func
def is_finite_quat(q: wp.quat) -> bool:
    """True when all four components are finite."""
    return wp.isfinite(q[0]) and wp.isfinite(q[1]) and wp.isfinite(q[2]) and wp.isfinite(q[3])


@wp.func
def world_rng(seed: int, counter: int, world: int) -> wp.uint32:
    """RNG state for one world at one step: hash (seed, counter) into a step seed, then offset by world.

    Two-level so that ``counter * W + world`` never overflows int32 on long runs.
    """
    step_state = wp.rand_init(seed, counter)
    return wp.rand_init(wp.randi(step_state), world)


@wp.kernel
def advance_counter_kernel(
    # output (read-modify-write)
    counter: wp.array[wp.int32],
):
    """Increment a one-element device counter (random streams, curriculum step)."""
    counter[0] = counter[0] + 1


def launch_advance_counter(counter: wp.array, device: wp.context.Devicelike = None) -> None:
    """Add one to ``counter [1]`` on the device (no host sync, CUDA-graph safe)."""
    wp.launch(advance_counter_kernel, dim=1, inputs=[], outputs=[counter], device=device)
