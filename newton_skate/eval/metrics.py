"""Evaluation metrics as pure NumPy functions of recorded time series (paper Sec. V, evaluation tables).

Every function takes arrays sampled at the control rate (``dt`` [s], 50 Hz) with time as the *last* axis
(``[trial, T]``, or ``[T]`` for one trial) and an ``alive [trial, T]`` mask that is True up to each trial's first
termination; samples after it belong to an automatically reset world and are ignored. Both engines (Newton
and the MuJoCo sim2sim runner) record the same raw series and go through these functions, so their numbers are
comparable by construction.

Choices where the paper is silent:
- Travel distance = path length of the trunk's ground-plane trajectory, ``sum |v_xy| dt`` while alive.
- Foot separation = left minus right foot-link origin in the trunk's yaw-aligned frame (lateral: y, fore-aft: x).
- Period of an oscillation = mean spacing of its upward mean-crossings (linearly interpolated), amplitude =
  ``sqrt(2) * std`` (exact for a sinusoid sampled over whole periods); NaN when fewer than two crossings.
- The filtered forward speed is the paper's ``v^f <- 0.9 v^f + 0.1 v^yaw``, started at the first raw sample
  (the env's reset convention, kernels/filters.py).
- Speed trend = least-squares slope of a trial's filtered forward speed over the statistics window [m/s²]: ~0 for a
  gait that holds its speed, about minus the glide loss for one that pushed once and coasts.
"""

from __future__ import annotations

import numpy as np

FILTER_ALPHA = 0.1
"""Weight of the new sample in v^f = 0.9 v^f + 0.1 v^yaw (paper)."""


# --------------------------------------------------------------------------- frames (quaternions are xyzw)


def yaw_from_quat(quat_xyzw: np.ndarray) -> np.ndarray:
    """Heading [rad] of the trunk x axis about world z, shape ``quat.shape[:-1]``."""
    x, y, z, w = np.moveaxis(np.asarray(quat_xyzw, dtype=np.float64), -1, 0)
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def roll_pitch_from_quat(quat_xyzw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Roll and pitch [rad] (ZYX Euler: yaw, then pitch about y, then roll about x) of each quaternion."""
    x, y, z, w = np.moveaxis(np.asarray(quat_xyzw, dtype=np.float64), -1, 0)
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    return roll, pitch


def tilt_from_quat(quat_xyzw: np.ndarray) -> np.ndarray:
    """Angle [rad] between the trunk z axis and world up."""
    x, y, _, _ = np.moveaxis(np.asarray(quat_xyzw, dtype=np.float64), -1, 0)
    return np.arccos(np.clip(1.0 - 2.0 * (x * x + y * y), -1.0, 1.0))


def to_yaw_frame(vector_w: np.ndarray, quat_xyzw: np.ndarray) -> np.ndarray:
    """Rotate world vectors ``[..., 3]`` (or ``[..., 2]``) into the yaw-aligned trunk frame (x = heading)."""
    yaw = yaw_from_quat(quat_xyzw)
    c, s = np.cos(yaw), np.sin(yaw)
    v = np.asarray(vector_w, dtype=np.float64)
    out = v.copy()
    out[..., 0] = c * v[..., 0] + s * v[..., 1]
    out[..., 1] = -s * v[..., 0] + c * v[..., 1]
    return out


# --------------------------------------------------------------------------- series → per-trial numbers


def alive_mask(first_termination_step: np.ndarray, num_steps: int) -> np.ndarray:
    """``[trial, T]`` mask, True for steps strictly before each trial's first termination (-1 = never)."""
    first = np.asarray(first_termination_step)
    end = np.where(first < 0, num_steps, first)
    return np.arange(num_steps)[None, :] < end[:, None]


def completion_rate(first_termination_step: np.ndarray) -> float:
    """Fraction of trials that ran to the horizon without a termination (-1 = never terminated)."""
    return float(np.mean(np.asarray(first_termination_step) < 0))


def survival_time(first_termination_step: np.ndarray, num_steps: int, dt: float) -> np.ndarray:
    """Seconds each trial stayed alive ``[trial]``: horizon for completed trials, else the termination step."""
    first = np.asarray(first_termination_step)
    return np.where(first < 0, num_steps, first + 1) * dt


def filtered_speed(v_yaw: np.ndarray, alpha: float = FILTER_ALPHA) -> np.ndarray:
    """The paper's first-order filter over the last axis: v^f_t = (1 - alpha) v^f_{t-1} + alpha v_t, v^f_0 = v_0."""
    v = np.asarray(v_yaw, dtype=np.float64)
    out = np.empty_like(v)
    out[..., 0] = v[..., 0]
    for t in range(1, v.shape[-1]):
        out[..., t] = (1.0 - alpha) * out[..., t - 1] + alpha * v[..., t]
    return out


def masked_mean(values: np.ndarray, mask: np.ndarray) -> float:
    """Mean of ``values`` where ``mask``; NaN when the mask is empty."""
    mask = np.asarray(mask, dtype=bool)
    return float(np.asarray(values)[mask].mean()) if mask.any() else float("nan")


def masked_rms(values: np.ndarray, mask: np.ndarray) -> float:
    """Root mean square of ``values`` where ``mask``; NaN when the mask is empty."""
    mask = np.asarray(mask, dtype=bool)
    return float(np.sqrt(np.mean(np.square(np.asarray(values)[mask])))) if mask.any() else float("nan")


def masked_slope(values: np.ndarray, mask: np.ndarray, dt: float) -> np.ndarray:
    """Per-row least-squares slope of ``values [trial, T]`` against time over the samples where ``mask``, in units
    of ``values`` per second; NaN for a row with fewer than two such samples."""
    values = np.asarray(values, dtype=np.float64)
    mask = np.asarray(mask, dtype=bool)
    t = np.arange(values.shape[-1]) * dt
    out = np.full(values.shape[0], np.nan)
    for row in range(values.shape[0]):
        keep = mask[row]
        if keep.sum() >= 2:
            tk, vk = t[keep], values[row, keep]
            dt_k = tk - tk.mean()
            out[row] = float(np.sum(dt_k * (vk - vk.mean())) / np.sum(dt_k * dt_k))
    return out


def tracking_error(actual: np.ndarray, command: np.ndarray, mask: np.ndarray) -> float:
    """Mean absolute tracking error ``mean |actual - command|`` over the masked samples (e_v, e_omega)."""
    return masked_mean(np.abs(np.asarray(actual) - np.asarray(command)), mask)


def travel_distance(root_vel_xy: np.ndarray, alive: np.ndarray, dt: float) -> np.ndarray:
    """Ground-plane path length [m] per trial: ``sum |v_xy| dt`` over alive steps; ``root_vel_xy [trial, T, 2]``."""
    speed = np.linalg.norm(np.asarray(root_vel_xy)[..., :2], axis=-1)
    return (speed * np.asarray(alive)).sum(axis=-1) * dt


def oscillation(signal: np.ndarray, dt: float) -> dict[str, float]:
    """Period [s], amplitude and mean of one 1-D oscillation (module docstring for the definitions)."""
    x = np.asarray(signal, dtype=np.float64)
    if x.size < 3 or not np.all(np.isfinite(x)):
        return {"period": float("nan"), "amplitude": float("nan"), "mean": float("nan")}
    mean = float(x.mean())
    centred = x - mean
    amplitude = float(np.sqrt(2.0) * centred.std())
    # upward crossings of the mean: sample i < 0 <= sample i + 1, interpolated within the step
    idx = np.flatnonzero((centred[:-1] < 0.0) & (centred[1:] >= 0.0))
    if idx.size < 2:
        return {"period": float("nan"), "amplitude": amplitude, "mean": mean}
    frac = -centred[idx] / (centred[idx + 1] - centred[idx])
    times = (idx + frac) * dt
    return {"period": float(np.mean(np.diff(times))), "amplitude": amplitude, "mean": mean}


def contact_intervals(contact: np.ndarray, dt: float) -> list[tuple[float, float]]:
    """(start [s], duration [s]) of each run of True in a 1-D boolean series (runs cut by the ends included)."""
    c = np.asarray(contact, dtype=bool).astype(np.int8)
    edges = np.diff(np.concatenate([[0], c, [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [(float(s * dt), float((e - s) * dt)) for s, e in zip(starts, ends, strict=True)]


def single_support(left_contact: np.ndarray, right_contact: np.ndarray, dt: float) -> dict:
    """Single-support statistics of one trial: intervals with exactly one skate on the ground.

    Returns ``intervals`` (list of {side, start, duration}), ``mean_duration`` [s], ``fraction`` (time share in
    single support), ``alternation`` (share of consecutive single-support intervals that switch side; NaN with
    fewer than two intervals) and ``double_support_fraction``.
    """
    left = np.asarray(left_contact, dtype=bool)
    right = np.asarray(right_contact, dtype=bool)
    intervals = [{"side": "left", "start": s, "duration": d} for s, d in contact_intervals(left & ~right, dt)]
    intervals += [{"side": "right", "start": s, "duration": d} for s, d in contact_intervals(right & ~left, dt)]
    intervals.sort(key=lambda item: item["start"])
    sides = [item["side"] for item in intervals]
    switches = [a != b for a, b in zip(sides[:-1], sides[1:], strict=True)]
    n = max(left.size, 1)
    return {
        "intervals": intervals,
        "count": len(intervals),
        "mean_duration": float(np.mean([i["duration"] for i in intervals])) if intervals else float("nan"),
        "fraction": float(np.sum(left ^ right) / n),
        "double_support_fraction": float(np.sum(left & right) / n),
        "alternation": float(np.mean(switches)) if switches else float("nan"),
    }


def window_mask(num_steps: int, dt: float, start: float, end: float | None = None) -> np.ndarray:
    """``[T]`` mask of the samples whose time ``(t + 1) dt`` lies in ``[start, end)`` [s]."""
    t = (np.arange(num_steps) + 1) * dt
    mask = t >= start - 1e-9
    if end is not None:
        mask &= t < end - 1e-9
    return mask


def summary(values: np.ndarray) -> dict[str, float]:
    """Mean, std, min and max of a 1-D array (NaN entries ignored; all NaN when empty)."""
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"mean": float("nan"), "std": float("nan"), "min": float("nan"), "max": float("nan")}
    return {"mean": float(v.mean()), "std": float(v.std()), "min": float(v.min()), "max": float(v.max())}
