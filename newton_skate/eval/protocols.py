"""The paper's evaluation protocols (Sec. V) plus a robustness grid, as plain functions in one registry.

A protocol builds a ``TrialPlan`` (``eval/trials.py``; one world per trial: per-trial command profile, friction,
velocity kicks), hands it to an engine (``NewtonEngine`` or the MuJoCo sim2sim ``MujocoEngine``; both return the
same raw ``Traces``), and reduces the traces with ``eval/metrics.py`` into a JSON-ready metrics dict. The dict also
holds the (down-sampled) series the report draws, so figures can be redrawn from ``metrics.json`` alone.

Durations (the paper's where it gives them, ours otherwise), all multiplied by ``ProtocolOptions.time_scale``
(< 1 shortens every protocol for smoke tests):
- ``pump-sweep``: 3 s at zero, then v_x = 0.10, 0.15 … 0.50 m/s; 64 trials per command; horizon 20 s (ours: the
  paper does not state it). Tracking errors over the moving part (after the 3 s hold).
- ``pump-long-horizon``: 100 s: 3 s zero, 0.1 → 0.4 m/s by 50 s, hold to 70 s, back to 0 by 95 s, zero to 100 s.
- ``push-velocity``: 3 s at zero, then v_x = 0.1 … 0.5 m/s; 20 s; statistics over the stable window from
  8 s after the command onset (11 s … 20 s).
- ``push-support``: v_x = 0.3 m/s after 3 s, 20 s; contact timing over the same stable window.
- ``robustness`` (beyond the paper): v_x = 0.3 m/s after 3 s, 20 s; wheel–ground friction {0.3, 0.5, 0.8, 1.2}
  × push level {0, 0.25, 0.5} m/s; a push adds a uniform random xy velocity in [-level, level] to the trunk at
  6, 10 and 14 s.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

from newton_skate.eval import metrics
from newton_skate.eval.trials import Engine, Traces, TrialPlan

STABILISE_TIME = 3.0
"""Zero-command hold before every protocol's motion [s] (paper: 3 s)."""
SWEEP_COMMANDS = tuple(round(0.10 + 0.05 * i, 2) for i in range(9))
PUSH_COMMANDS = (0.1, 0.2, 0.3, 0.4, 0.5)
PUSH_STABLE_DELAY = 8.0
"""The Push Glide statistics start this long after the command onset [s] (paper)."""
ROBUSTNESS_FRICTIONS = (0.3, 0.5, 0.8, 1.2)
ROBUSTNESS_PUSH_LEVELS = (0.0, 0.25, 0.5)
ROBUSTNESS_PUSH_TIMES = (6.0, 10.0, 14.0)
ROBUSTNESS_SPEED = 0.3
SERIES_RATE = 10.0
"""Rate [Hz] of the series stored in metrics.json for figures (the metrics themselves use every sample)."""


@dataclass(kw_only=True)
class ProtocolOptions:
    """Knobs shared by every protocol."""

    trials: int | None = None
    """Trials per command / grid cell; None = each protocol's full-size default."""
    time_scale: float = 1.0
    """Multiplies every duration of every protocol (e.g. 0.05 for a smoke test)."""
    seed: int = 0
    """Seed of the random pushes (engines seed their own initial-state noise)."""
    record_worlds: int = 3
    """How many representative trials the engine records to rerun (0 = none)."""


# --------------------------------------------------------------------------- plans


def _step_profile(speeds: np.ndarray, hold: float, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """Knots for 'zero until ``hold``, then v_x = speed' per trial (a 1-step ramp keeps times increasing)."""
    ramp = 0.02
    times = np.array([0.0, hold, hold + ramp, duration + 1.0])
    values = np.zeros((len(speeds), 4, 3))
    values[:, 2:, 0] = np.asarray(speeds)[:, None]
    return times, values


def _repeat(values: tuple[float, ...], trials: int) -> np.ndarray:
    return np.repeat(np.asarray(values, dtype=np.float64), trials)


def _record_indices(num_groups: int, trials: int, count: int) -> tuple[int, ...]:
    """First trial of ``count`` groups spread over the range (representative recordings)."""
    if count <= 0:
        return ()
    groups = np.unique(np.linspace(0, num_groups - 1, min(count, num_groups)).round().astype(int))
    return tuple(int(g * trials) for g in groups)


def speed_step_plan(name: str, speeds: tuple[float, ...], trials: int, options: ProtocolOptions,
                    duration: float = 20.0) -> TrialPlan:
    """``trials`` worlds per speed: zero for 3 s, then constant v_x."""
    s = options.time_scale
    times, values = _step_profile(_repeat(speeds, trials), STABILISE_TIME * s, duration * s)
    return TrialPlan(name=name, duration=duration * s, command_times=times, command_values=values,
                     record=_record_indices(len(speeds), trials, options.record_worlds))


def long_horizon_plan(trials: int, options: ProtocolOptions) -> TrialPlan:
    """The 100 s Pump Glide profile (module docstring)."""
    s = options.time_scale
    knots = [(0.0, 0.0), (STABILISE_TIME, 0.0), (STABILISE_TIME + 0.02, 0.1), (50.0, 0.4), (70.0, 0.4),
             (95.0, 0.0), (101.0, 0.0)]
    times = np.array([t * s for t, _ in knots])
    values = np.zeros((trials, len(knots), 3))
    values[:, :, 0] = [v for _, v in knots]
    return TrialPlan(name="pump-long-horizon", duration=100.0 * s, command_times=times, command_values=values,
                     record=tuple(range(min(options.record_worlds, trials, 1))))


def robustness_plan(trials: int, options: ProtocolOptions) -> TrialPlan:
    """Friction × push-level grid, ``trials`` worlds per cell (module docstring)."""
    s = options.time_scale
    cells = [(mu, level) for mu in ROBUSTNESS_FRICTIONS for level in ROBUSTNESS_PUSH_LEVELS]
    n = len(cells) * trials
    times, values = _step_profile(np.full(n, ROBUSTNESS_SPEED), STABILISE_TIME * s, 20.0 * s)
    friction = np.repeat([mu for mu, _ in cells], trials)
    level = np.repeat([lv for _, lv in cells], trials)
    rng = np.random.default_rng(options.seed)
    kicks = []
    for t in ROBUSTNESS_PUSH_TIMES:
        delta = np.zeros((n, 3))
        delta[:, :2] = rng.uniform(-1.0, 1.0, size=(n, 2)) * level[:, None]
        kicks.append((t * s, delta))
    return TrialPlan(name="robustness", duration=20.0 * s, command_times=times, command_values=values,
                     friction=friction, kicks=kicks, record=())


# --------------------------------------------------------------------------- reductions


def _series(values: np.ndarray, dt: float) -> list[float]:
    """Down-sample a 1-D series to ``SERIES_RATE`` for metrics.json (NaN → None happens in the JSON writer)."""
    stride = max(int(round(1.0 / (SERIES_RATE * dt))), 1)
    return [float(v) for v in np.asarray(values)[::stride]]


def _group_stats(traces: Traces, rows: np.ndarray, window: np.ndarray) -> dict:
    """Per-group numbers of the velocity protocols over the samples ``window [T]`` of trials ``rows``."""
    d = {k: v[rows] for k, v in traces.derived().items()}
    alive = traces.alive[rows]
    first = traces.first_termination[rows]
    mask = alive & window[None, :]
    cmd = traces.command[rows]
    distance = metrics.travel_distance(traces.root_lin_vel[rows, :, :2], alive, traces.dt)
    duration = metrics.survival_time(first, traces.num_steps, traces.dt)
    speed_per_trial = [metrics.masked_mean(d["v_filtered"][i], mask[i]) for i in range(len(rows))]
    lateral = [metrics.oscillation(d["foot_lateral"][i][mask[i]], traces.dt) for i in range(len(rows))]
    # a pump keeps both skates down, Push Glide switches between them: the window's stance shares tell them apart
    # (trials with no sample in the window leave them out: an empty series would read as 0 % single support)
    support = [metrics.single_support(d["left_contact"][i][mask[i]], d["right_contact"][i][mask[i]], traces.dt)
               for i in range(len(rows)) if mask[i].any()]
    return {
        "trials": int(len(rows)),
        # such a trial adds nothing to the window statistics below (NaN when no trial reached the window)
        "fell_before_window": _fell_before_window(first, mask),
        "completion_rate": metrics.completion_rate(first),
        "duration": metrics.summary(duration),
        "travel_distance": metrics.summary(distance),
        "tilt_rms_rad": float(metrics.masked_rms(d["tilt"], mask)),
        "tilt_rms_deg": float(np.degrees(metrics.masked_rms(d["tilt"], mask))),
        "speed": metrics.summary(d["v_filtered"][mask]) | {"trial_mean": metrics.summary(np.array(speed_per_trial))},
        "speed_trend": metrics.summary(metrics.masked_slope(d["v_filtered"], mask, traces.dt)),
        "e_v": metrics.tracking_error(d["v_filtered"], cmd[..., 0], mask),
        "e_omega": metrics.tracking_error(d["yaw_rate"], cmd[..., 2], mask),
        "foot_separation": {
            "period": metrics.summary(np.array([o["period"] for o in lateral])),
            "amplitude": metrics.summary(np.array([o["amplitude"] for o in lateral])),
            "mean": metrics.summary(np.array([o["mean"] for o in lateral])),
        },
        "single_support_fraction": metrics.summary(np.array([p["fraction"] for p in support])),
        "double_support_fraction": metrics.summary(np.array([p["double_support_fraction"] for p in support])),
        "alternation": metrics.summary(np.array([p["alternation"] for p in support])),
        "termination_reasons": {str(int(r)): int(np.sum(traces.termination_reason[rows] == r))
                                for r in np.unique(traces.termination_reason[rows]) if r != 0},
    }


def _fell_before_window(first_termination: np.ndarray, mask: np.ndarray) -> int:
    """Trials that terminated without one alive sample in the statistics window (``mask [trial, T]``)."""
    return int(np.sum((first_termination >= 0) & ~mask.any(axis=1)))


def _example_series(traces: Traces, row: int) -> dict:
    """The series of one trial the figures show (down-sampled), cut at its first termination."""
    d = traces.derived()
    end = int(traces.alive[row].sum())
    dt = traces.dt
    return {
        "trial": int(row),
        "time": _series(traces.times[:end], dt),
        "command_v_x": _series(traces.command[row, :end, 0], dt),
        "v_filtered": _series(d["v_filtered"][row, :end], dt),
        "foot_lateral": _series(d["foot_lateral"][row, :end], dt),
        "foot_fore_aft": _series(d["foot_fore_aft"][row, :end], dt),
        "tilt_deg": _series(np.degrees(d["tilt"][row, :end]), dt),
        "roll_deg": _series(np.degrees(d["roll"][row, :end]), dt),
        "pitch_deg": _series(np.degrees(d["pitch"][row, :end]), dt),
    }


MOVING_SPEED_FRACTION = 0.5
"""A command is *moved at* when the mean filtered forward speed over its window reaches this fraction of it (the
"it skates" milestone's bar): a standing robot completes Pump trials and keeps e_v = v_cmd below the paper's Push
errors, so completion and e_v are never read without it."""


COASTING_DECELERATION = 0.005
"""[m/s²] A moved-at command is *coasted* when its speed falls through the window faster than this on average
(``speed_trend``): the passive wheels' glide loss is ~0.013 m/s² (the Push policy of 2026-12-24 that pushed once and
coasted read -0.011 to -0.015), a gait that holds its speed ~0, and 0.005 m/s² over the Push window's 9 s is 0.045
m/s lost."""


def is_coasting(moving: bool, speed_trend: float | None) -> bool:
    """True if a command that is moved at loses speed through the window at more than ``COASTING_DECELERATION``."""
    return bool(moving and speed_trend is not None and np.isfinite(speed_trend)
                and speed_trend < -COASTING_DECELERATION)


def is_moving(mean_speed: float | None, command: float) -> bool:
    """True if ``mean_speed`` [m/s] reaches ``MOVING_SPEED_FRACTION`` of a forward ``command`` > 0."""
    if mean_speed is None or not np.isfinite(mean_speed) or command <= 0.0:
        return False
    return bool(mean_speed >= MOVING_SPEED_FRACTION * command)


def speed_order_breaks(per_command: dict) -> list[dict]:
    """Where the mean speed fails to rise with the command (the paper's Push claim): for each pair of neighbouring
    commands, the higher one whose mean speed is not above the lower one's. A command without a finite mean speed
    (every trial fell before the window) breaks the order. ``per_command`` is keyed by the command ("0.10": stats).
    Empty: the speed rises through every command."""
    ordered = sorted(((float(key), stats["speed"]["mean"]) for key, stats in per_command.items()), key=lambda c: c[0])
    breaks = []
    for (lower_command, low), (command, high) in itertools.pairwise(ordered):
        finite = low is not None and high is not None and np.isfinite(low) and np.isfinite(high)
        if not (finite and high > low):
            breaks.append({"command": command, "speed": high, "lower_command": lower_command, "lower_speed": low})
    return breaks


def _velocity_protocol(engine: Engine, plan: TrialPlan, speeds: tuple[float, ...], trials: int,
                       window_start: float, options: ProtocolOptions) -> dict:
    traces = engine.run(plan)
    window = metrics.window_mask(traces.num_steps, traces.dt, window_start)
    per_command = {}
    for k, speed in enumerate(speeds):
        rows = np.arange(k * trials, (k + 1) * trials)
        stats = _group_stats(traces, rows, window)
        stats["command"] = float(speed)
        stats["moving"] = is_moving(stats["speed"]["mean"], float(speed))
        stats["coasting"] = is_coasting(stats["moving"], stats["speed_trend"]["mean"])
        # a representative trial: the longest-surviving one of this command
        best = rows[int(np.argmax(traces.alive[rows].sum(axis=1)))]
        stats["example"] = _example_series(traces, best)
        per_command[f"{speed:.2f}"] = stats
    return {
        "protocol": plan.name,
        "engine": engine.name,
        "horizon_s": plan.duration,
        "stabilise_s": STABILISE_TIME * options.time_scale,
        "window_start_s": window_start,
        "dt": traces.dt,
        "trials_per_command": trials,
        "per_command": per_command,
        "moving_commands": int(sum(c["moving"] for c in per_command.values())),
        "not_moving": not any(c["moving"] for c in per_command.values()),
        "coasting_commands": int(sum(c["coasting"] for c in per_command.values())),
        "speed_order_breaks": speed_order_breaks(per_command),
    }


def pump_sweep(engine: Engine, options: ProtocolOptions) -> dict:
    """Pump Glide velocity sweep: completion, duration, distance, tilt, e_v, e_omega, foot separation per command."""
    trials = options.trials or 64
    plan = speed_step_plan("pump-sweep", SWEEP_COMMANDS, trials, options)
    return _velocity_protocol(engine, plan, SWEEP_COMMANDS, trials, STABILISE_TIME * options.time_scale, options)


def push_velocity(engine: Engine, options: ProtocolOptions) -> dict:
    """Push Glide forward velocity response: the paper's table over the window 8 s after command onset."""
    trials = options.trials or 64
    plan = speed_step_plan("push-velocity", PUSH_COMMANDS, trials, options)
    start = (STABILISE_TIME + PUSH_STABLE_DELAY) * options.time_scale
    return _velocity_protocol(engine, plan, PUSH_COMMANDS, trials, start, options)


def pump_long_horizon(engine: Engine, options: ProtocolOptions) -> dict:
    """Pump Glide 100 s profile: travel distance, tilt RMS, velocity vs command, foot separation over time."""
    trials = options.trials or 16
    plan = long_horizon_plan(trials, options)
    traces = engine.run(plan)
    d = traces.derived()
    alive = traces.alive
    distance = metrics.travel_distance(traces.root_lin_vel[..., :2], alive, traces.dt)
    best = int(np.argmax(alive.sum(axis=1)))
    return {
        "protocol": plan.name,
        "engine": engine.name,
        "horizon_s": plan.duration,
        "dt": traces.dt,
        "trials": trials,
        "completion_rate": metrics.completion_rate(traces.first_termination),
        "duration": metrics.summary(metrics.survival_time(traces.first_termination, traces.num_steps, traces.dt)),
        "travel_distance": metrics.summary(distance),
        "tilt_rms_rad": float(metrics.masked_rms(d["tilt"], alive)),
        "tilt_rms_deg": float(np.degrees(metrics.masked_rms(d["tilt"], alive))),
        "e_v": metrics.tracking_error(d["v_filtered"], traces.command[..., 0], alive),
        "e_omega": metrics.tracking_error(d["yaw_rate"], traces.command[..., 2], alive),
        "foot_separation": metrics.oscillation(d["foot_lateral"][best][alive[best]], traces.dt),
        "example": _example_series(traces, best),
    }


def push_support(engine: Engine, options: ProtocolOptions) -> dict:
    """Push Glide support-phase timing: contacts, single-support intervals, fore-aft phase, trunk roll/pitch."""
    trials = options.trials or 16
    plan = speed_step_plan("push-support", (ROBUSTNESS_SPEED,), trials, options)
    traces = engine.run(plan)
    d = traces.derived()
    window = metrics.window_mask(traces.num_steps, traces.dt, (STABILISE_TIME + PUSH_STABLE_DELAY) * options.time_scale)
    alive = traces.alive
    per_trial = []
    for i in range(trials):
        m = alive[i] & window
        support = metrics.single_support(d["left_contact"][i][m], d["right_contact"][i][m], traces.dt)
        fore_aft = metrics.oscillation(d["foot_fore_aft"][i][m], traces.dt)
        fore_aft["left_ahead_fraction"] = float(np.mean(d["foot_fore_aft"][i][m] > 0.0)) if m.any() else float("nan")
        per_trial.append({"support": support, "fore_aft": fore_aft})
    best = int(np.argmax(alive.sum(axis=1)))
    end = int(alive[best].sum())
    stride = max(int(round(1.0 / (SERIES_RATE * traces.dt))), 1)
    example = _example_series(traces, best)
    example["left_contact"] = [int(v) for v in d["left_contact"][best, :end]]
    example["right_contact"] = [int(v) for v in d["right_contact"][best, :end]]
    example["contact_dt"] = traces.dt
    example["series_stride"] = stride
    return {
        "protocol": plan.name,
        "engine": engine.name,
        "horizon_s": plan.duration,
        "dt": traces.dt,
        "command": ROBUSTNESS_SPEED,
        "trials": trials,
        "window_start_s": (STABILISE_TIME + PUSH_STABLE_DELAY) * options.time_scale,
        "fell_before_window": _fell_before_window(traces.first_termination, alive & window[None]),
        "completion_rate": metrics.completion_rate(traces.first_termination),
        "single_support_duration": metrics.summary(np.array([p["support"]["mean_duration"] for p in per_trial])),
        "single_support_fraction": metrics.summary(np.array([p["support"]["fraction"] for p in per_trial])),
        "double_support_fraction": metrics.summary(
            np.array([p["support"]["double_support_fraction"] for p in per_trial])),
        "alternation": metrics.summary(np.array([p["support"]["alternation"] for p in per_trial])),
        "fore_aft_period": metrics.summary(np.array([p["fore_aft"]["period"] for p in per_trial])),
        "fore_aft_amplitude": metrics.summary(np.array([p["fore_aft"]["amplitude"] for p in per_trial])),
        "left_ahead_fraction": metrics.summary(np.array([p["fore_aft"]["left_ahead_fraction"] for p in per_trial])),
        "roll_rms_deg": float(np.degrees(metrics.masked_rms(d["roll"], alive & window[None]))),
        "pitch_rms_deg": float(np.degrees(metrics.masked_rms(d["pitch"], alive & window[None]))),
        "example_intervals": per_trial[best]["support"]["intervals"],
        "example": example,
    }


def robustness(engine: Engine, options: ProtocolOptions) -> dict:
    """Completion over wheel–ground friction × random push level (beyond the paper)."""
    trials = options.trials or 16
    plan = robustness_plan(trials, options)
    traces = engine.run(plan)
    cells = []
    for c, (mu, level) in enumerate((mu, lv) for mu in ROBUSTNESS_FRICTIONS for lv in ROBUSTNESS_PUSH_LEVELS):
        rows = np.arange(c * trials, (c + 1) * trials)
        first = traces.first_termination[rows]
        cells.append({
            "friction": mu,
            "push_level": level,
            "completion_rate": metrics.completion_rate(first),
            "duration": metrics.summary(metrics.survival_time(first, traces.num_steps, traces.dt)),
        })
    return {
        "protocol": plan.name,
        "engine": engine.name,
        "horizon_s": plan.duration,
        "dt": traces.dt,
        "command": ROBUSTNESS_SPEED,
        "push_times_s": [t * options.time_scale for t in ROBUSTNESS_PUSH_TIMES],
        "trials_per_cell": trials,
        "frictions": list(ROBUSTNESS_FRICTIONS),
        "push_levels": list(ROBUSTNESS_PUSH_LEVELS),
        "cells": cells,
    }


ProtocolName = Literal["pump-sweep", "pump-long-horizon", "push-velocity", "push-support", "robustness"]
"""The names ``evaluate.py --protocols`` accepts (its help lists them; ``PROTOCOLS`` has the same keys)."""
PROTOCOLS: dict[ProtocolName, Callable[[Engine, ProtocolOptions], dict]] = {
    "pump-sweep": pump_sweep,
    "pump-long-horizon": pump_long_horizon,
    "push-velocity": push_velocity,
    "push-support": push_support,
    "robustness": robustness,
}
"""Protocol name → function(engine, options) → metrics dict."""
assert set(get_args(ProtocolName)) == set(PROTOCOLS), "ProtocolName and PROTOCOLS list different protocols"
