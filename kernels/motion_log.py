"""Is it skating? Per-step log of the forward motion of the living worlds in the move phase, on the device.

A standing robot lives long and, in the 2 s hold and 3 s stop of the Pump profile, tracks its zero command
perfectly: episode length and reward cannot tell it from a skater. These entries can (``MOTION_LOG_KEYS``):

- ``Motion/move_forward_speed``: mean heading-frame forward speed [m/s] of the worlds whose command v_x exceeds
  ``move_threshold`` (the move phase), and ``Motion/move_command_speed`` their mean command;
- ``Motion/move_speed_ratio``: the ratio of the two sums (1: the command is met; a stander: 0);
- ``Motion/move_tracking``: their mean tracking factor phi of ``track_lin_vel_x_exp`` (term / (weight dt), in
  [0, 1]);
- ``Motion/move_fraction``: the share of worlds in the move phase;
- ``Motion/episode_forward_distance``: mean over the worlds that end this step of the distance [m] travelled
  forward in their episode (the integral of the heading-frame forward speed: rocking in place sums to ~0);
- ``Motion/move_speed_command_slope``: the least-squares slope of forward speed on command v_x over the move-phase
  worlds (1: the speed follows the command; a policy that skates one speed whatever the command: ~0). Push trains
  on commands in [0, 2] m/s and is judged at 0.1-0.5, where the paper's claim is that its speed rises with the
  command: the mean speed ratio cannot tell a command-blind skater from one that follows;
- ``Motion/low_command_forward_speed`` and ``Motion/low_command_speed_ratio``: the mean forward speed and the
  speed ratio of the move-phase worlds commanded at most ``low_command_max`` (the evaluations' 0.5 m/s).

A step without a world in the move phase (or without an ending episode) keeps the previous value, as
``kernels/episode.py`` does for its episode means.
"""

from __future__ import annotations

import warp as wp

from newton_skate.kernels.math import rotate_into_yaw_frame

MOTION_LOG_KEYS = (
    "Motion/move_forward_speed",
    "Motion/move_command_speed",
    "Motion/move_speed_ratio",
    "Motion/move_tracking",
    "Motion/move_fraction",
    "Motion/episode_forward_distance",
    "Motion/rest_start_fraction",
    "Motion/rest_start_move_forward_speed",
    "Motion/rest_start_move_speed_ratio",
    "Motion/rest_start_episode_forward_distance",
    "Motion/move_speed_command_slope",
    "Motion/low_command_forward_speed",
    "Motion/low_command_speed_ratio",
)
SCRATCH_SIZE = 18
"""speed sum, command sum, phi sum, move count, distance sum of ending worlds, ending count, world count; then for
the rest starts: speed sum, command sum, move count, distance sum of ending worlds, ending count, world count; then
the move phase's sums of command squared and of command times speed; then the low commands' speed sum, command sum
and count."""
LOW_COMMAND_MAX = 0.5
"""[m/s] The highest command of both gaits' evaluations (the paper's Pump sweep and Push response end at 0.5)."""
MIN_COMMAND_VARIANCE = 1e-4
"""[(m/s)^2] Below this spread of the move-phase commands (one command for all, as in an evaluation) the slope is
undefined and keeps its previous value."""
START_PENDING, START_AT_REST, START_MOVING = 0, 1, 2
"""Per-world start class: set on an episode's first step from its reset state's forward speed."""


@wp.kernel
def accumulate_motion_log_kernel(
    done: wp.array[wp.int32],
    root_quat: wp.array[wp.quat],
    root_lin_vel: wp.array[wp.vec3],
    command: wp.array[wp.vec3],
    terms: wp.array2d[float],
    start_root_quat: wp.array[wp.quat],
    start_root_lin_vel: wp.array[wp.vec3],
    track_term: int,
    track_weight_dt: float,
    move_threshold: float,
    low_command_max: float,
    dt: float,
    # in/out
    distance: wp.array[float],
    start_class: wp.array[wp.int32],
    scratch: wp.array[float],
):
    world = wp.tid()
    forward = rotate_into_yaw_frame(root_quat[world], root_lin_vel[world])[0]
    if not wp.isfinite(forward):
        forward = 0.0  # a diverged world (it is reset this step) must not poison the means
    if start_class[world] == START_PENDING:
        start_forward = rotate_into_yaw_frame(start_root_quat[world], start_root_lin_vel[world])[0]
        start_class[world] = wp.where(wp.abs(start_forward) < move_threshold, START_AT_REST, START_MOVING)
    at_rest = start_class[world] == START_AT_REST
    travelled = distance[world] + forward * dt
    wp.atomic_add(scratch, 6, 1.0)
    if at_rest:
        wp.atomic_add(scratch, 12, 1.0)
    commanded = command[world][0]
    if commanded > move_threshold:
        wp.atomic_add(scratch, 0, forward)
        wp.atomic_add(scratch, 1, commanded)
        wp.atomic_add(scratch, 2, terms[world, track_term] / track_weight_dt)
        wp.atomic_add(scratch, 3, 1.0)
        wp.atomic_add(scratch, 13, commanded * commanded)
        wp.atomic_add(scratch, 14, commanded * forward)
        if commanded <= low_command_max:
            wp.atomic_add(scratch, 15, forward)
            wp.atomic_add(scratch, 16, commanded)
            wp.atomic_add(scratch, 17, 1.0)
        if at_rest:
            wp.atomic_add(scratch, 7, forward)
            wp.atomic_add(scratch, 8, commanded)
            wp.atomic_add(scratch, 9, 1.0)
    if done[world] != 0:
        wp.atomic_add(scratch, 4, travelled)
        wp.atomic_add(scratch, 5, 1.0)
        if at_rest:
            wp.atomic_add(scratch, 10, travelled)
            wp.atomic_add(scratch, 11, 1.0)
        travelled = 0.0
        start_class[world] = START_PENDING  # the world is reset after this step: classify its next episode
    distance[world] = travelled


@wp.kernel
def finish_motion_log_kernel(
    scratch: wp.array[float],
    offset: int,
    # in/out
    log_values: wp.array[float],
):
    moving = scratch[3]
    if moving > 0.0:
        log_values[offset + 0] = scratch[0] / moving
        log_values[offset + 1] = scratch[1] / moving
        log_values[offset + 2] = scratch[0] / wp.max(scratch[1], 1e-6)
        log_values[offset + 3] = scratch[2] / moving
        mean_command = scratch[1] / moving
        command_variance = scratch[13] / moving - mean_command * mean_command
        if command_variance > MIN_COMMAND_VARIANCE:
            covariance = scratch[14] / moving - mean_command * (scratch[0] / moving)
            log_values[offset + 10] = covariance / command_variance
    log_values[offset + 4] = moving / wp.max(scratch[6], 1.0)
    if scratch[5] > 0.0:
        log_values[offset + 5] = scratch[4] / scratch[5]
    log_values[offset + 6] = scratch[12] / wp.max(scratch[6], 1.0)
    if scratch[9] > 0.0:
        log_values[offset + 7] = scratch[7] / scratch[9]
        log_values[offset + 8] = scratch[7] / wp.max(scratch[8], 1e-6)
    if scratch[11] > 0.0:
        log_values[offset + 9] = scratch[10] / scratch[11]
    if scratch[17] > 0.0:
        log_values[offset + 11] = scratch[15] / scratch[17]
        log_values[offset + 12] = scratch[15] / wp.max(scratch[16], 1e-6)


def launch_motion_log(
    done: wp.array,
    root_quat: wp.array,
    root_lin_vel: wp.array,
    command: wp.array,
    terms: wp.array,
    start_root_quat: wp.array,
    start_root_lin_vel: wp.array,
    *,
    track_term: int,
    track_weight: float,
    move_threshold: float,
    dt: float,
    low_command_max: float = LOW_COMMAND_MAX,
    distance: wp.array,
    start_class: wp.array,
    scratch: wp.array,
    log_values: wp.array,
    offset: int,
    device=None,
) -> None:
    """Write the ``MOTION_LOG_KEYS`` entries at ``log_values[offset:]`` for this step (module docstring);
    ``start_root_*`` are the reset states the worlds' episodes started from; ``distance [W]`` carries each world's
    forward distance since its reset, ``start_class [W]`` (int32, zeros at construction) whether its episode
    started at rest; ``scratch`` is ``[SCRATCH_SIZE]``;
    ``track_weight`` must be nonzero (checked once, where the env is built)."""
    scratch.zero_()
    wp.launch(
        accumulate_motion_log_kernel,
        dim=done.shape[0],
        inputs=[done, root_quat, root_lin_vel, command, terms, start_root_quat, start_root_lin_vel, int(track_term),
                float(track_weight * dt), float(move_threshold), float(low_command_max), float(dt)],
        outputs=[distance, start_class, scratch],
        device=device,
    )
    wp.launch(finish_motion_log_kernel, dim=1, inputs=[scratch, int(offset)], outputs=[log_values], device=device)
