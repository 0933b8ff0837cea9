"""Initial states of the worlds that reset, drawn on the device (no torch, no host sync: CUDA-graph safe).

For each world in ``done`` (``wp.randf`` on ``world_rng(seed, counter, world)``, called inline so a captured
graph replays fresh draws):

- with probability ``reference_fraction`` (and a dataset present): reference-state initialisation from an AMP
  window of the gait's motion dataset. With ``speed_tolerance = inf`` (the paper's "random frames") the window is
  uniform over the start candidates; with a finite tolerance it is uniform among the windows whose newest frame's
  heading-frame forward speed lies within ``speed_tolerance`` of the target speed (the first period's sample when
  ``start_in_motion``, else the command at t = 0), else among those within ``speed_tolerance`` of the nearest
  speed there is. The world starts at that window's newest frame: root height, orientation and world velocities,
  23 joint positions/velocities, at x = y = 0; every wheel spins at the reference's forward speed over the wheel
  radius (the first contact must not skid). ``reference_window[world]`` keeps the window index so the env can
  prefill the AMP history with it (``copy_reference_windows_kernel``). With ``command_from_start`` the first
  period's sample v_x becomes the start's forward speed clamped to the command range (the start keeps its
  speed); with ``start_in_motion`` and the Pump profile the episode clock starts at ``start_hold``
  (``start_time [W]``), the beginning of the move phase.
- otherwise the default skating crouch: height ``default_height``, yaw U(±yaw_range/2), every joint
  U(±joint_noise/2) around the default pose, at rest (``reference_window = -1``).

The same kernel writes the reset masks Newton needs (``bool``, the solver's has one extra global-world slot that
stays false) and marks the world for the next batched domain randomization.
"""

from __future__ import annotations

import numpy as np
import warp as wp

from newton_skate.kernels.amp import AMP_FRAME_SIZE, AMP_WINDOW_LENGTH
from newton_skate.kernels.commands import CommandMode, CommandParams
from newton_skate.kernels.math import NUM_WHEELS, world_rng, yaw_from_quat

NUM_BODY_JOINTS = 23
PUMP_PROFILE_MODE = wp.constant(int(CommandMode.PUMP_PROFILE))


@wp.struct
class ReferenceMotion:
    """A gait's motion dataset on the device: frame states and AMP windows (``MotionDataset``'s arrays)."""

    root_pos: wp.array[wp.vec3]
    root_quat: wp.array[wp.quat]
    root_lin_vel: wp.array[wp.vec3]
    root_ang_vel: wp.array[wp.vec3]
    joint_pos: wp.array2d[float]
    joint_vel: wp.array2d[float]
    window_end: wp.array[wp.int32]
    """Frame index of each window's newest frame."""
    speed_order: wp.array[wp.int32]
    """Window indices sorted by ``sorted_speed`` (ascending)."""
    sorted_speed: wp.array[float]
    """[m/s] heading-frame forward speed of each window's newest frame, ascending (``speed_order`` order)."""
    amp_windows: wp.array3d[float]
    """[N, window length, frame size], oldest frame first."""
    num_windows: int
    """Number of start candidates (``speed_order``'s length); 0: no dataset (every reset uses the default crouch)."""


@wp.struct
class ResetParams:
    """How default and reference initial states are drawn."""

    default_height: float
    """[m] trunk height with the wheels on the ground in the default crouch."""
    yaw_range: float
    """[rad] width of the uniform initial-yaw interval around 0."""
    joint_noise: float
    """[rad] width of the uniform joint-position noise interval around the default pose."""
    reference_fraction: float
    """Probability that a resetting world starts from the motion dataset."""
    wheel_radius: float
    """[m]."""
    speed_tolerance: float
    """[m/s] reference frames within this of the target forward speed are candidates (inf: all)."""
    command_from_start: int
    """1: a reference start's first-period v_x command is its own forward speed (clamped to the range)."""
    start_in_motion: int
    """1: a reference start of the Pump profile begins at the move phase; the speed match targets the sample."""


def make_reset_params(
    *,
    default_height: float,
    yaw_range: float,
    joint_noise: float,
    reference_fraction: float,
    wheel_radius: float,
    speed_tolerance: float = float("inf"),
    command_from_start: bool = False,
    start_in_motion: bool = False,
) -> ResetParams:
    """Fill ``ResetParams``; the fraction must lie in [0, 1], the widths be >= 0 and the tolerance > 0 (inf: random
    frames)."""
    if not 0.0 <= reference_fraction <= 1.0:
        raise ValueError(f"reference_fraction must lie in [0, 1], got {reference_fraction}")
    if yaw_range < 0.0 or joint_noise < 0.0:
        raise ValueError(f"yaw_range and joint_noise must be >= 0, got {yaw_range}, {joint_noise}")
    if not speed_tolerance > 0.0:
        raise ValueError(f"speed_tolerance must be > 0 [m/s], got {speed_tolerance}")
    params = ResetParams()
    params.default_height = float(default_height)
    params.yaw_range = float(yaw_range)
    params.joint_noise = float(joint_noise)
    params.reference_fraction = float(reference_fraction)
    params.wheel_radius = float(wheel_radius)
    params.speed_tolerance = float(speed_tolerance)
    params.command_from_start = int(bool(command_from_start))
    params.start_in_motion = int(bool(start_in_motion))
    return params


def make_reference_motion(dataset, device, *, trackable_only: bool = False) -> ReferenceMotion:
    """Warp arrays over a ``MotionDataset``'s tensors (zero-copy on the same device), or an empty stand-in for
    ``None`` (one zero frame, ``num_windows = 0``). ``trackable_only``: start only from the dataset's
    ``start_windows`` (refused when it marks none)."""
    motion = ReferenceMotion()
    if dataset is None:
        motion.root_pos = wp.zeros(1, dtype=wp.vec3, device=device)
        motion.root_quat = wp.array(np.array([[0.0, 0.0, 0.0, 1.0]], np.float32), dtype=wp.quat, device=device)
        motion.root_lin_vel = wp.zeros(1, dtype=wp.vec3, device=device)
        motion.root_ang_vel = wp.zeros(1, dtype=wp.vec3, device=device)
        motion.joint_pos = wp.zeros((1, NUM_BODY_JOINTS), dtype=float, device=device)
        motion.joint_vel = wp.zeros((1, NUM_BODY_JOINTS), dtype=float, device=device)
        motion.window_end = wp.zeros(1, dtype=wp.int32, device=device)
        motion.speed_order = wp.zeros(1, dtype=wp.int32, device=device)
        motion.sorted_speed = wp.zeros(1, dtype=float, device=device)
        motion.amp_windows = wp.zeros((1, 1, 1), dtype=float, device=device)
        motion.num_windows = 0
        return motion
    states = dataset.states
    motion.root_pos = wp.from_torch(states["root_pos"].contiguous(), dtype=wp.vec3)
    motion.root_quat = wp.from_torch(states["root_quat_xyzw"].contiguous(), dtype=wp.quat)
    motion.root_lin_vel = wp.from_torch(states["root_lin_vel_w"].contiguous(), dtype=wp.vec3)
    motion.root_ang_vel = wp.from_torch(states["root_ang_vel_w"].contiguous(), dtype=wp.vec3)
    motion.joint_pos = wp.from_torch(states["joint_pos"].contiguous())
    motion.joint_vel = wp.from_torch(states["joint_vel"].contiguous())
    motion.window_end = wp.from_torch(dataset.window_end.int())  # the dataset keeps int64 indices: an int32 copy
    # built once, at env construction: windows sorted by the forward speed of their newest frame
    speed = dataset.window_forward_speed.detach().float().cpu().numpy()
    if not np.all(np.isfinite(speed)):
        raise ValueError(f"motion dataset {dataset.source!r}: non-finite forward speed in {np.sum(~np.isfinite(speed))}"
                         " windows")
    # every window, or only those the dataset marks as trackable (MotionDataset.start_windows)
    starts = getattr(dataset, "start_windows", None) if trackable_only else None
    if trackable_only and starts is None:
        raise ValueError(f"motion dataset {dataset.source!r} marks no start_windows, but reset.start_windows is "
                         "'trackable' (mark them with `python -m newton_skate.analysis.start_probes "
                         "--mark-start-windows`)")
    candidates = np.arange(len(speed)) if starts is None else starts.detach().cpu().numpy().astype(np.int64)
    if len(candidates) == 0 or candidates.min() < 0 or candidates.max() >= len(speed):
        raise ValueError(f"motion dataset {dataset.source!r}: start_windows must be non-empty indices into its "
                         f"{len(speed)} windows")
    order = candidates[np.argsort(speed[candidates], kind="stable")].astype(np.int32)
    motion.speed_order = wp.array(order, dtype=wp.int32, device=device)
    motion.sorted_speed = wp.array(speed[order], dtype=float, device=device)
    motion.amp_windows = wp.from_torch(dataset.amp_windows.view(-1, AMP_WINDOW_LENGTH, AMP_FRAME_SIZE).contiguous())
    motion.num_windows = len(order)
    return motion


@wp.func
def count_below(values: wp.array[float], count: int, x: float) -> int:
    """Number of entries of the ascending ``values[:count]`` that are < ``x`` (binary search)."""
    lo = int(0)
    hi = count
    while lo < hi:
        mid = (lo + hi) // 2
        if values[mid] < x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@wp.func
def draw_window_near_speed(motion: ReferenceMotion, speed: float, tolerance: float, rng: wp.uint32) -> int:
    """A uniform draw among the windows within ``tolerance`` of ``speed`` [m/s], else of the nearest speed."""
    n = motion.num_windows
    lo = count_below(motion.sorted_speed, n, speed - tolerance)
    hi = count_below(motion.sorted_speed, n, speed + tolerance)
    if hi <= lo:  # no window that close: centre the band on the nearest speed the dataset has
        above = wp.min(lo, n - 1)
        nearest = motion.sorted_speed[above]
        if above > 0 and speed - motion.sorted_speed[above - 1] < nearest - speed:
            nearest = motion.sorted_speed[above - 1]
        lo = count_below(motion.sorted_speed, n, nearest - tolerance)
        hi = wp.max(count_below(motion.sorted_speed, n, nearest + tolerance), lo + 1)
    return motion.speed_order[wp.randi(rng, lo, hi)]


@wp.kernel
def sample_reset_states_kernel(
    done: wp.array[wp.int32],
    command: wp.array[wp.vec3],
    params: ResetParams,
    command_params: CommandParams,
    motion: ReferenceMotion,
    default_joint_pos: wp.array[float],
    seed: int,
    counter: wp.array[wp.int32],
    mark_randomization: int,
    # outputs
    reset_mask: wp.array[wp.bool],
    solver_reset_mask: wp.array[wp.bool],
    randomization_pending: wp.array[wp.int32],
    root_pos: wp.array[wp.vec3],
    root_quat: wp.array[wp.quat],
    root_lin_vel: wp.array[wp.vec3],
    root_ang_vel: wp.array[wp.vec3],
    joint_pos: wp.array2d[float],
    joint_vel: wp.array2d[float],
    wheel_vel: wp.array2d[float],
    reference_window: wp.array[wp.int32],
    start_time: wp.array[float],
    # in/out: the first period's command sample
    sample: wp.array[wp.vec3],
):
    world = wp.tid()
    resetting = done[world] != 0
    reset_mask[world] = resetting
    solver_reset_mask[world] = resetting
    reference_window[world] = -1
    if not resetting:
        return
    if mark_randomization != 0:
        randomization_pending[world] = 1
    start_time[world] = 0.0
    rng = world_rng(seed, counter[0], world)
    use_reference = wp.randf(rng) < params.reference_fraction
    if motion.num_windows > 0 and use_reference:
        target = command[world][0]
        if params.start_in_motion != 0 and command_params.mode == PUMP_PROFILE_MODE:
            target = sample[world][0]  # the command at t = 0 is the hold's zero; match the move phase's speed
        window = draw_window_near_speed(motion, target, params.speed_tolerance, rng)
        frame = motion.window_end[window]
        q = motion.root_quat[frame]
        v = motion.root_lin_vel[frame]
        root_pos[world] = wp.vec3(0.0, 0.0, motion.root_pos[frame][2])  # keep the height, start at x = y = 0
        root_quat[world] = q
        root_lin_vel[world] = v
        root_ang_vel[world] = motion.root_ang_vel[frame]
        for j in range(NUM_BODY_JOINTS):
            joint_pos[world, j] = motion.joint_pos[frame, j]
            joint_vel[world, j] = motion.joint_vel[frame, j]
        yaw = yaw_from_quat(q)
        forward = v[0] * wp.cos(yaw) + v[1] * wp.sin(yaw)
        for k in range(NUM_WHEELS):
            wheel_vel[world, k] = forward / params.wheel_radius
        reference_window[world] = window
        if params.command_from_start != 0:
            first = sample[world]
            vx = wp.clamp(forward, command_params.lin_vel_x_min, command_params.lin_vel_x_max)
            sample[world] = wp.vec3(vx, first[1], first[2])
        if params.start_in_motion != 0 and command_params.mode == PUMP_PROFILE_MODE:
            start_time[world] = command_params.start_hold
    else:
        yaw = (wp.randf(rng) - 0.5) * params.yaw_range
        root_pos[world] = wp.vec3(0.0, 0.0, params.default_height)
        root_quat[world] = wp.quat(0.0, 0.0, wp.sin(0.5 * yaw), wp.cos(0.5 * yaw))
        root_lin_vel[world] = wp.vec3(0.0, 0.0, 0.0)
        root_ang_vel[world] = wp.vec3(0.0, 0.0, 0.0)
        for j in range(NUM_BODY_JOINTS):
            joint_pos[world, j] = default_joint_pos[j] + (wp.randf(rng) - 0.5) * params.joint_noise
            joint_vel[world, j] = 0.0
        for k in range(NUM_WHEELS):
            wheel_vel[world, k] = 0.0


@wp.kernel
def copy_reference_windows_kernel(
    reference_window: wp.array[wp.int32],
    motion: ReferenceMotion,
    # output
    amp_window: wp.array3d[float],
):
    world, step, i = wp.tid()
    window = reference_window[world]
    if window < 0:
        return
    amp_window[world, step, i] = motion.amp_windows[window, step, i]


# ------------------------------------------------------------------ launches (the env's reset calls these)


def launch_sample_reset_states(
    done: wp.array,
    command: wp.array,
    params: ResetParams,
    command_params: CommandParams,
    motion: ReferenceMotion,
    default_joint_pos: wp.array,
    seed: int,
    counter: wp.array,
    mark_randomization: bool,
    *,
    reset_mask: wp.array,
    solver_reset_mask: wp.array,
    randomization_pending: wp.array,
    root_pos: wp.array,
    root_quat: wp.array,
    root_lin_vel: wp.array,
    root_ang_vel: wp.array,
    joint_pos: wp.array,
    joint_vel: wp.array,
    wheel_vel: wp.array,
    reference_window: wp.array,
    start_time: wp.array,
    sample: wp.array,
    device=None,
) -> None:
    """Draw the initial state of every world in ``done [W]`` (module docstring) into the reset buffers, write the
    reset masks and ``reference_window``/``start_time``, mark the worlds for randomization when
    ``mark_randomization``; ``sample`` (the first period's command sample) is read and may be rewritten."""
    wp.launch(
        sample_reset_states_kernel,
        dim=done.shape[0],
        inputs=[done, command, params, command_params, motion, default_joint_pos, int(seed), counter,
                int(bool(mark_randomization))],
        outputs=[reset_mask, solver_reset_mask, randomization_pending, root_pos, root_quat, root_lin_vel, root_ang_vel,
                 joint_pos, joint_vel, wheel_vel, reference_window, start_time, sample],
        device=device,
    )


def launch_copy_reference_windows(reference_window: wp.array, motion: ReferenceMotion, *, amp_window: wp.array,
                                  device=None) -> None:
    """Overwrite ``amp_window [W, length, frame]`` of the worlds with ``reference_window >= 0`` by that motion
    window (the AMP history that led to their reference start)."""
    wp.launch(copy_reference_windows_kernel, dim=amp_window.shape, inputs=[reference_window, motion],
              outputs=[amp_window], device=device)
