"""First-order velocity filters used by the command-tracking rewards (paper: filtered base velocities).

Per world, every control step (``alpha = 0.1`` in the paper):

    v_f <- (1 - alpha) v_f + alpha v_yaw      v_yaw = root linear velocity in the yaw-aligned base frame [m/s]
    w_f <- (1 - alpha) w_f + alpha w_world    w_world = root angular velocity in the world frame [rad/s]

Reset choice (the paper is silent): a reset sets the state to the current raw value (``v_f = v_yaw``,
``w_f = w_world``), not to zero, so a world that is reset already moving (or standing) does not see a 10-step
transient that the tracking rewards would punish for something the policy did not do.

State: ``VelocityFilterState`` with ``lin_vel_yaw [W] vec3`` and ``ang_vel_world [W] vec3``. The critic
observation reads both (6 values, kernels/observations.py).

Public API: ``VelocityFilterState.allocate(num_worlds, device)``, ``launch_update_velocity_filters(frame,
state, reset_mask, alpha, device)`` (masked worlds take the raw value, others the recurrence),
``launch_reset_velocity_filters(frame, state, reset_mask, device)`` (masked worlds only, others untouched).
"""

from __future__ import annotations

from dataclasses import dataclass

import warp as wp

from newton_skate.kernels.frame import RobotFrame
from newton_skate.kernels.layout import FILTER_ALPHA as FILTER_ALPHA
from newton_skate.kernels.math import rotate_into_yaw_frame


@dataclass
class VelocityFilterState:
    """Filtered velocities per world."""

    lin_vel_yaw: wp.array
    """Filtered root linear velocity in the yaw-aligned base frame [m/s], shape ``[W]`` vec3."""
    ang_vel_world: wp.array
    """Filtered root angular velocity in the world frame [rad/s], shape ``[W]`` vec3."""

    @staticmethod
    def allocate(num_worlds: int, device: wp.context.Devicelike = None) -> VelocityFilterState:
        """Allocate zeroed filter state for ``num_worlds`` worlds."""
        return VelocityFilterState(
            lin_vel_yaw=wp.zeros(num_worlds, dtype=wp.vec3, device=device),
            ang_vel_world=wp.zeros(num_worlds, dtype=wp.vec3, device=device),
        )


@wp.kernel
def update_velocity_filters_kernel(
    frame: RobotFrame,
    reset_mask: wp.array[wp.int32],
    alpha: float,
    # output (read-modify-write)
    lin_vel_yaw: wp.array[wp.vec3],
    ang_vel_world: wp.array[wp.vec3],
):
    """Advance the filters one step; worlds in ``reset_mask`` take the raw value."""
    world = wp.tid()
    v_yaw = rotate_into_yaw_frame(frame.root_quat_w[world], frame.root_lin_vel_w[world])
    w_world = frame.root_ang_vel_w[world]
    if reset_mask[world] != 0:
        lin_vel_yaw[world] = v_yaw
        ang_vel_world[world] = w_world
    else:
        lin_vel_yaw[world] = (1.0 - alpha) * lin_vel_yaw[world] + alpha * v_yaw
        ang_vel_world[world] = (1.0 - alpha) * ang_vel_world[world] + alpha * w_world


@wp.kernel
def reset_velocity_filters_kernel(
    frame: RobotFrame,
    reset_mask: wp.array[wp.int32],
    # output
    lin_vel_yaw: wp.array[wp.vec3],
    ang_vel_world: wp.array[wp.vec3],
):
    """Set the filters of worlds in ``reset_mask`` to the current raw velocities."""
    world = wp.tid()
    if reset_mask[world] != 0:
        lin_vel_yaw[world] = rotate_into_yaw_frame(frame.root_quat_w[world], frame.root_lin_vel_w[world])
        ang_vel_world[world] = frame.root_ang_vel_w[world]


def launch_update_velocity_filters(
    frame: RobotFrame,
    state: VelocityFilterState,
    reset_mask: wp.array,
    alpha: float = FILTER_ALPHA,
    device: wp.context.Devicelike = None,
) -> None:
    """Advance the velocity filters by one control step (``reset_mask [W]`` int32: nonzero = take raw)."""
    wp.launch(
        update_velocity_filters_kernel,
        dim=state.lin_vel_yaw.shape[0],
        inputs=[frame, reset_mask, float(alpha)],
        outputs=[state.lin_vel_yaw, state.ang_vel_world],
        device=device,
    )


def launch_reset_velocity_filters(
    frame: RobotFrame, state: VelocityFilterState, reset_mask: wp.array, device: wp.context.Devicelike = None
) -> None:
    """Reset the filters of the masked worlds to the raw velocities of ``frame``."""
    wp.launch(
        reset_velocity_filters_kernel,
        dim=state.lin_vel_yaw.shape[0],
        inputs=[frame, reset_mask],
        outputs=[state.lin_vel_yaw, state.ang_vel_world],
        device=device,
    )
