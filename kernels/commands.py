"""Velocity commands (v_x, v_y, omega_z) per world: Pump Glide profile, Push Glide resampling, eval override.

Both gaits sample a command once per period of ``period`` seconds of episode time (period index
``n = floor(t / period)``; a new index, or a reset, draws a new sample uniformly from the ranges):

- Pump Glide (``CommandMode.PUMP_PROFILE``), a 12 s profile: within the period (``tau = t - n period``) the
  command is 0 for ``tau < start_hold`` (standing start, 2 s), the sample for ``start_hold <= tau <
  period - stop_hold``, and 0 again for the last ``stop_hold`` seconds (the stop, 3 s). Sample: v_x in
  [0.2, 0.7] m/s, v_y = omega_z = 0. Episodes longer than one period repeat the profile with a new speed.
- Push Glide (``CommandMode.PUSH_RESAMPLE``): the sample itself, redrawn every 12 s: v_x in [0, 2] m/s,
  v_y = 0, omega_z in [-0.2, 0.2] rad/s.

Evaluation override (shared by all worlds; device arrays, so switching needs no graph recapture):
``OVERRIDE_FIXED`` = one fixed command; ``OVERRIDE_PROFILE`` = a piecewise-linear profile of episode time
through up to ``MAX_PROFILE_KNOTS`` knots (times strictly increasing, held constant outside the first/last
knot). ``OVERRIDE_NONE`` = the gait's own sampling.

A reset world draws its new episode's first sample *at the reset* (``launch_draw_reset_commands``, period 0,
``command`` = its value at t = 0), before the env samples its initial state: reference-state initialisation
picks a reference frame whose forward speed agrees with that command (kernels/resets.py).

Random numbers: ``world_rng(seed, counter[0], world)``; the wrappers advance ``counter [1]`` on the device.

Public API: ``CommandMode``, ``CommandOverride``, ``CommandParams``/``make_command_params(...)``,
``CommandState.allocate(num_worlds, device)`` with ``set_fixed_override``, ``set_profile_override``,
``clear_override`` (its ``arrays``: the same arrays as one ``CommandArrays`` struct, the kernels' argument);
``launch_reset_commands(state, reset_mask, device)``; ``launch_draw_reset_commands(params, state, reset_mask, seed,
counter, command, device)``; ``launch_update_commands(params, state, episode_time, seed,
counter, command, device)``; ``command_profile_value(times, values, t)``
(NumPy reference of the profile override).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np
import warp as wp

from newton_skate.kernels.layout import CommandMode as CommandMode
from newton_skate.kernels.math import launch_advance_counter, world_rng

MAX_PROFILE_KNOTS = 64
"""Capacity of the profile override arrays."""


class CommandOverride(enum.IntEnum):
    """Evaluation override of the gait's command."""

    NONE = 0
    FIXED = 1
    PROFILE = 2


@wp.struct
class CommandParams:
    """Command generation constants of one gait (module docstring)."""

    mode: int
    period: float
    start_hold: float
    stop_hold: float
    lin_vel_x_min: float
    lin_vel_x_max: float
    lin_vel_y_min: float
    lin_vel_y_max: float
    ang_vel_z_min: float
    ang_vel_z_max: float


def make_command_params(*, mode: CommandMode, period: float, start_hold: float, stop_hold: float,
                        lin_vel_x: tuple[float, float], lin_vel_y: tuple[float, float],
                        ang_vel_z: tuple[float, float]) -> CommandParams:
    """Fill ``CommandParams``; ranges are (min, max) [m/s] or [rad/s]; raise ValueError for an empty phase."""
    if mode == CommandMode.PUMP_PROFILE and start_hold + stop_hold >= period:
        raise ValueError(f"pump profile: start_hold {start_hold} + stop_hold {stop_hold} leave no motion phase "
                         f"in a {period} s period")
    p = CommandParams()
    p.mode, p.period, p.start_hold, p.stop_hold = int(mode), float(period), float(start_hold), float(stop_hold)
    p.lin_vel_x_min, p.lin_vel_x_max = float(lin_vel_x[0]), float(lin_vel_x[1])
    p.lin_vel_y_min, p.lin_vel_y_max = float(lin_vel_y[0]), float(lin_vel_y[1])
    p.ang_vel_z_min, p.ang_vel_z_max = float(ang_vel_z[0]), float(ang_vel_z[1])
    return p


@wp.struct
class CommandArrays:
    """``CommandState``'s arrays as one kernel argument (the same arrays; fields documented there)."""

    sample: wp.array[wp.vec3]
    period_index: wp.array[wp.int32]
    override_mode: wp.array[wp.int32]
    override_fixed: wp.array[wp.vec3]
    profile_times: wp.array[float]
    profile_values: wp.array[wp.vec3]
    profile_count: wp.array[wp.int32]


@dataclass
class CommandState:
    """Per-world samples and period indices, plus the override arrays (fixed commands are per world); ``arrays``
    bundles them for the kernels (built once: the arrays are written in place, never replaced)."""

    sample: wp.array
    """Command drawn for the current period, ``[W]`` vec3."""
    period_index: wp.array
    """Period the sample belongs to, ``[W]`` int32 (-1 = draw on the next update)."""
    override_mode: wp.array
    """``[1]`` int32, a ``CommandOverride``."""
    override_fixed: wp.array
    """``[W]`` vec3: each world's fixed command (evaluation trials run different commands side by side)."""
    profile_times: wp.array
    """``[MAX_PROFILE_KNOTS]`` float [s]."""
    profile_values: wp.array
    """``[MAX_PROFILE_KNOTS]`` vec3."""
    profile_count: wp.array
    """``[1]`` int32, knots in use."""
    arrays: CommandArrays = field(init=False, repr=False)
    """The fields above as one ``wp.struct`` (kernel argument)."""

    def __post_init__(self) -> None:
        self.arrays = CommandArrays()
        for name in CommandArrays.vars:
            setattr(self.arrays, name, getattr(self, name))

    @staticmethod
    def allocate(num_worlds: int, device: wp.context.Devicelike = None) -> CommandState:
        """Allocate the state; every world draws on its first update, no override."""
        return CommandState(
            sample=wp.zeros(num_worlds, dtype=wp.vec3, device=device),
            period_index=wp.full(num_worlds, -1, dtype=wp.int32, device=device),
            override_mode=wp.zeros(1, dtype=wp.int32, device=device),
            override_fixed=wp.zeros(num_worlds, dtype=wp.vec3, device=device),
            profile_times=wp.zeros(MAX_PROFILE_KNOTS, dtype=float, device=device),
            profile_values=wp.zeros(MAX_PROFILE_KNOTS, dtype=wp.vec3, device=device),
            profile_count=wp.zeros(1, dtype=wp.int32, device=device),
        )

    def set_fixed_override(self, command) -> None:
        """Use fixed (v_x, v_y, omega_z) commands: one triple for every world, or ``[W, 3]`` (host → device)."""
        num_worlds = self.override_fixed.shape[0]
        values = np.asarray(command, dtype=np.float32)
        if values.shape == (3,):
            values = np.broadcast_to(values, (num_worlds, 3))
        if values.shape != (num_worlds, 3) or not np.all(np.isfinite(values)):
            raise ValueError(f"fixed command override: need 3 or [{num_worlds}, 3] finite values, got "
                             f"shape {list(np.shape(command))}")
        self.override_fixed.assign(np.ascontiguousarray(values))
        self.override_mode.assign(np.array([CommandOverride.FIXED], dtype=np.int32))

    def set_profile_override(self, times: np.ndarray, values: np.ndarray) -> None:
        """Use a piecewise-linear profile: ``times [N]`` [s] strictly increasing, ``values [N, 3]``."""
        times = np.asarray(times, dtype=np.float32)
        values = np.asarray(values, dtype=np.float32)
        if times.ndim != 1 or values.shape != (times.shape[0], 3) or not 1 <= times.shape[0] <= MAX_PROFILE_KNOTS:
            raise ValueError(f"profile override: need times [N] and values [N, 3] with 1 <= N <= {MAX_PROFILE_KNOTS},"
                             f" got {list(times.shape)} and {list(values.shape)}")
        if np.any(np.diff(times) <= 0.0):
            raise ValueError("profile override: times must be strictly increasing")
        count = times.shape[0]
        padded_t = np.zeros(MAX_PROFILE_KNOTS, dtype=np.float32)
        padded_v = np.zeros((MAX_PROFILE_KNOTS, 3), dtype=np.float32)
        padded_t[:count], padded_v[:count] = times, values
        self.profile_times.assign(padded_t)
        self.profile_values.assign(padded_v)
        self.profile_count.assign(np.array([count], dtype=np.int32))
        self.override_mode.assign(np.array([CommandOverride.PROFILE], dtype=np.int32))

    def clear_override(self) -> None:
        """Go back to the gait's own sampling."""
        self.override_mode.assign(np.array([CommandOverride.NONE], dtype=np.int32))


def command_profile_value(times: np.ndarray, values: np.ndarray, t: float) -> np.ndarray:
    """NumPy reference of the profile override at episode time ``t`` [s]."""
    values = np.asarray(values, dtype=np.float64)
    return np.array([np.interp(t, times, values[:, c]) for c in range(3)])


@wp.func
def sample_command(params: CommandParams, rng: wp.uint32) -> wp.vec3:
    """Draw (v_x, v_y, omega_z) uniformly from the ranges."""
    vx = wp.randf(rng, params.lin_vel_x_min, params.lin_vel_x_max)
    vy = wp.randf(rng, params.lin_vel_y_min, params.lin_vel_y_max)
    wz = wp.randf(rng, params.ang_vel_z_min, params.ang_vel_z_max)
    return wp.vec3(vx, vy, wz)


@wp.func
def profile_value(times: wp.array[float], values: wp.array[wp.vec3], count: int, t: float) -> wp.vec3:
    """Piecewise-linear interpolation of the knots at ``t``, constant outside [times[0], times[count-1]]."""
    if t <= times[0] or count == 1:
        return values[0]
    for k in range(count - 1):
        if t < times[k + 1]:
            ratio = (t - times[k]) / (times[k + 1] - times[k])
            return values[k] + ratio * (values[k + 1] - values[k])
    return values[count - 1]


@wp.func
def command_value(
    params: CommandParams,
    sample: wp.vec3,
    t: float,
    index: int,
    override_mode: int,
    override_fixed: wp.vec3,
    profile_times: wp.array[float],
    profile_values: wp.array[wp.vec3],
    profile_count: int,
) -> wp.vec3:
    """The command at episode time ``t`` in period ``index`` with this period's ``sample`` (module docstring)."""
    value = sample
    if params.mode == 0:
        tau = t - float(index) * params.period
        if tau < params.start_hold or tau >= params.period - params.stop_hold:
            value = wp.vec3(0.0)
    if override_mode == 1:
        value = override_fixed
    elif override_mode == 2:
        value = profile_value(profile_times, profile_values, profile_count, t)
    return value


@wp.kernel
def update_commands_kernel(
    params: CommandParams,
    episode_time: wp.array[float],
    seed: int,
    counter: wp.array[wp.int32],
    # in/out: sample and period_index are written, the override read
    state: CommandArrays,
    # output
    command: wp.array[wp.vec3],
):
    """Draw a new sample when the period changes, then write the gait's (or the override's) command."""
    world = wp.tid()
    t = episode_time[world]
    index = wp.max(int(wp.floor(t / params.period)), 0)  # -1 is the reset marker
    if index != state.period_index[world]:
        state.sample[world] = sample_command(params, world_rng(seed, counter[0], world))
        state.period_index[world] = index
    command[world] = command_value(params, state.sample[world], t, index, state.override_mode[0],
                                   state.override_fixed[world], state.profile_times, state.profile_values,
                                   state.profile_count[0])


@wp.kernel
def draw_reset_commands_kernel(
    params: CommandParams,
    reset_mask: wp.array[wp.int32],
    seed: int,
    counter: wp.array[wp.int32],
    # in/out: sample and period_index are written, the override read
    state: CommandArrays,
    # output
    command: wp.array[wp.vec3],
):
    """Draw the masked worlds' first sample (period 0) and write their command at episode time 0."""
    world = wp.tid()
    if reset_mask[world] == 0:
        return
    first = sample_command(params, world_rng(seed, counter[0], world))
    state.sample[world] = first
    state.period_index[world] = 0
    command[world] = command_value(params, first, 0.0, 0, state.override_mode[0], state.override_fixed[world],
                                   state.profile_times, state.profile_values, state.profile_count[0])


@wp.kernel
def reset_commands_kernel(
    reset_mask: wp.array[wp.int32],
    # output
    period_index: wp.array[wp.int32],
):
    """Make the masked worlds draw a new sample on their next update."""
    world = wp.tid()
    if reset_mask[world] != 0:
        period_index[world] = -1


def launch_reset_commands(state: CommandState, reset_mask: wp.array, device: wp.context.Devicelike = None) -> None:
    """Mark the masked worlds (``reset_mask [W]`` int32) for a fresh sample."""
    wp.launch(reset_commands_kernel, dim=state.period_index.shape[0], inputs=[reset_mask],
              outputs=[state.period_index], device=device)


def launch_draw_reset_commands(
    params: CommandParams,
    state: CommandState,
    reset_mask: wp.array,
    seed: int,
    counter: wp.array,
    command: wp.array,
    device: wp.context.Devicelike = None,
) -> None:
    """Start the masked worlds' (``reset_mask [W]`` int32) new episode: draw its first sample and write
    ``command [W]`` at t = 0, so the reset can choose an initial state that agrees with it; advance ``counter``."""
    wp.launch(
        draw_reset_commands_kernel,
        dim=command.shape[0],
        inputs=[params, reset_mask, int(seed), counter, state.arrays],
        outputs=[command],
        device=device,
    )
    launch_advance_counter(counter, device=device)


def launch_update_commands(
    params: CommandParams,
    state: CommandState,
    episode_time: wp.array,
    seed: int,
    counter: wp.array,
    command: wp.array,
    device: wp.context.Devicelike = None,
) -> None:
    """Write ``command [W]`` vec3 for the current ``episode_time [W]`` [s]; then advance ``counter [1]``."""
    wp.launch(
        update_commands_kernel,
        dim=command.shape[0],
        inputs=[params, episode_time, int(seed), counter, state.arrays],
        outputs=[command],
        device=device,
    )
    launch_advance_counter(counter, device=device)
