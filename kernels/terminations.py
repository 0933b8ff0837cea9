"""Episode terminations: non-finite state, fall (height, tilt, fall-body ground contact), time-out.

Checked once per control step after the physics substeps, in this priority order (the first that holds is
the reason):

| code | name                 | condition                                                                 | kind       |
|------|----------------------|---------------------------------------------------------------------------|------------|
| 0    | NONE                 | none of the below                                                          | -         |
| 1    | NON_FINITE           | any NaN/inf in root pose/twist, joint pos/vel or actions                  | terminated |
| 2    | BASE_TOO_LOW         | root height z < ``min_base_height``                                       | terminated |
| 3    | TILT                 | angle between trunk z and world up > ``max_tilt``                         | terminated |
| 4    | FALL_CONTACT         | ``fall_contact > 0`` and ``terminate_on_contact != 0``                    | terminated |
| 5    | TIME_OUT             | ``episode_time + dt/2 >= episode_length`` (dt/2 absorbs float summation)  | time_out   |

``terminated[w] = 1`` for codes 1-4 (a true MDP end: no bootstrapping), ``time_out[w] = 1`` for code 5 only
(rsl-rl ``extras["time_outs"]``: bootstrap), ``done[w] = terminated | time_out`` (the env's reset mask).
A time-out that coincides with a fall counts as the fall. The thresholds are ``TerminationParams`` struct
fields (constants of a gait, baked into a captured graph like any launch argument).

Ground contacts (the paper is silent; our choice, ``TerminationCfg``): ``fall_contact`` counts the bodies whose
touch means a fall (trunk with the pelvis, head, upper arms) and ends the episode; ``undesired_contact`` counts
the other non-wheel bodies (thighs, shins/knees, foot boxes, skate frames, forearms/hands) and only feeds the
undesired_contacts penalty (kernels/rewards.py), so a brush of a hand or a tipped skate costs instead of ending
the episode. A T1 whose knee reaches the floor has its trunk below ``min_base_height`` (kneeling: ≈ 0.37 m), so a
kneel still ends, as BASE_TOO_LOW.

Public API: ``TerminationReason`` (IntEnum), ``TerminationParams``/``make_termination_params(...)``,
``launch_check_terminations(frame, params, terminated, time_out, done, reason, device)``.
"""

from __future__ import annotations

import enum

import warp as wp

from newton_skate.kernels.frame import RobotFrame
from newton_skate.kernels.math import NUM_CONTROLLED_JOINTS, is_finite_quat, is_finite_vec3, tilt_angle


class TerminationReason(enum.IntEnum):
    """Reason codes written to ``reason [W]`` (module docstring table)."""

    NONE = 0
    NON_FINITE = 1
    BASE_TOO_LOW = 2
    TILT = 3
    FALL_CONTACT = 4
    TIME_OUT = 5


@wp.struct
class TerminationParams:
    """Termination thresholds."""

    min_base_height: float
    """[m]"""
    max_tilt: float
    """[rad]"""
    episode_length: float
    """[s]"""
    terminate_on_contact: int
    """Nonzero: a fall body's ground contact ends the episode."""
    control_dt: float
    """Control period [s] (``SimConfig.control_dt``): the episode times out within half a step of its length."""


def make_termination_params(
    *, min_base_height: float, max_tilt: float, episode_length: float, terminate_on_contact: bool, control_dt: float
) -> TerminationParams:
    """Fill ``TerminationParams``."""
    params = TerminationParams()
    params.min_base_height = float(min_base_height)
    params.max_tilt = float(max_tilt)
    params.episode_length = float(episode_length)
    params.terminate_on_contact = int(bool(terminate_on_contact))
    if not control_dt > 0.0:
        raise ValueError(f"make_termination_params: control_dt must be > 0 [s], got {control_dt}")
    params.control_dt = float(control_dt)
    return params


@wp.func
def state_is_finite(frame: RobotFrame, world: int) -> bool:
    """True when root pose/twist, joint positions/velocities and actions are all finite."""
    ok = is_finite_vec3(frame.root_pos_w[world]) and is_finite_quat(frame.root_quat_w[world])
    ok = ok and is_finite_vec3(frame.root_lin_vel_w[world]) and is_finite_vec3(frame.root_ang_vel_w[world])
    for j in range(wp.static(NUM_CONTROLLED_JOINTS)):
        ok = ok and wp.isfinite(frame.joint_pos[world, j]) and wp.isfinite(frame.joint_vel[world, j])
        ok = ok and wp.isfinite(frame.actions[world, j])
    return ok


@wp.kernel
def check_terminations_kernel(
    frame: RobotFrame,
    params: TerminationParams,
    # outputs
    terminated: wp.array[wp.int32],
    time_out: wp.array[wp.int32],
    done: wp.array[wp.int32],
    reason: wp.array[wp.int32],
):
    """Classify each world's state after the step (module docstring table, in priority order)."""
    world = wp.tid()
    code = int(0)
    if not state_is_finite(frame, world):
        code = 1
    elif frame.root_pos_w[world][2] < params.min_base_height:
        code = 2
    elif tilt_angle(frame.root_quat_w[world]) > params.max_tilt:
        code = 3
    elif params.terminate_on_contact != 0 and frame.fall_contact[world] > 0.0:
        code = 4
    elif frame.episode_time[world] + 0.5 * params.control_dt >= params.episode_length:
        code = 5
    is_terminated = wp.where(code >= 1 and code <= 4, 1, 0)
    is_time_out = wp.where(code == 5, 1, 0)
    terminated[world] = is_terminated
    time_out[world] = is_time_out
    done[world] = is_terminated | is_time_out
    reason[world] = code


def launch_check_terminations(
    frame: RobotFrame,
    params: TerminationParams,
    terminated: wp.array,
    time_out: wp.array,
    done: wp.array,
    reason: wp.array,
    device: wp.context.Devicelike = None,
) -> None:
    """Write ``terminated``, ``time_out``, ``done`` and ``reason`` (all ``[W]`` int32)."""
    wp.launch(check_terminations_kernel, dim=terminated.shape[0], inputs=[frame, params],
              outputs=[terminated, time_out, done, reason], device=device)
