"""Speed profiles and seeded variation for the skating sessions (``sessions.py``).

``SpeedProfile``: forward speed over time as plateaus ``(speed, hold)`` joined by minimum-jerk transitions of a
given peak acceleration. ``Variation``: the standard deviations of the smooth random processes that make every
cycle of a session a little different; ``smooth_noise`` draws one (a natural cubic spline through Gaussian
knots, so C² and jump-free). ``smoothstep`` and ``lookup`` are the ramps and speed tables the sessions use.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from newton_skate.motion.synth import _min_jerk


@dataclass(kw_only=True)
class SpeedProfile:
    """Forward speed over time: ``(speed [m/s], hold [s])`` plateaus joined by minimum-jerk transitions."""

    plateaus: tuple[tuple[float, float], ...]
    """Speed and how long it is held, in order; the first and last are usually (0, hold): stand still."""
    accel: float = 0.2
    """Peak acceleration of a transition [m/s²] (a min-jerk step of Δv takes 1.875 |Δv| / accel)."""
    min_transition: float = 1.0
    """Shortest transition [s]."""

    def __post_init__(self) -> None:
        if not self.plateaus:
            raise ValueError("SpeedProfile needs at least one plateau")
        for speed, hold in self.plateaus:
            if not (np.isfinite(speed) and speed >= 0.0 and np.isfinite(hold) and hold >= 0.0):
                raise ValueError(f"plateau (speed {speed}, hold {hold}) must be finite and >= 0")
        if self.accel <= 0.0:
            raise ValueError(f"accel must be > 0, got {self.accel}")

    def knots(self) -> list[tuple[float, float, float]]:
        """(start time [s], end time [s], speed at the end) of every hold and transition, in order."""
        pieces, time = [], 0.0
        previous = self.plateaus[0][0]
        for k, (speed, hold) in enumerate(self.plateaus):
            if k > 0:
                duration = max(self.min_transition, 1.875 * abs(speed - previous) / self.accel)
                pieces.append((time, time + duration, speed))
                time += duration
            pieces.append((time, time + hold, speed))
            time += hold
            previous = speed
        return pieces

    @property
    def duration(self) -> float:
        """Total length [s]."""
        return self.knots()[-1][1]

    def speed(self, time: np.ndarray) -> np.ndarray:
        """Speed [m/s] at ``time`` [s] (held constant outside the profile)."""
        v = np.full_like(time, self.plateaus[0][0], dtype=np.float64)
        start_speed = self.plateaus[0][0]
        for start, stop, end_speed in self.knots():
            inside = time >= start
            if stop > start:
                s = np.clip((time[inside] - start) / (stop - start), 0.0, 1.0)
                v[inside] = start_speed + (end_speed - start_speed) * _min_jerk(s)
            start_speed = end_speed
        return v


@dataclass(kw_only=True)
class Variation:
    """Seeded cycle-to-cycle variation: standard deviations of smooth random processes (module docstring)."""

    seed: int = 0
    """Seed of the session's ``numpy.random.default_rng``."""
    spacing: float = 1.5
    """Time between random knots [s] (about one cycle)."""
    period: float = 0.06
    """Relative period (phase-rate) variation."""
    amplitude: float = 0.10
    """Relative amplitude variation (pump yaw, push distances, lift, swing)."""
    stance_width: float = 0.015
    """Stance half-width variation per skate [m]."""
    fore_aft: float = 0.02
    """Fore-aft foot offset variation [m]."""
    pitch: float = 0.015
    """Trunk pitch variation [rad]."""
    roll_yaw: float = 0.01
    """Trunk roll and yaw variation [rad]."""
    height: float = 0.006
    """Trunk height variation [m]."""
    sway: float = 0.008
    """Trunk horizontal sway [m] (what standing still looks like)."""
    arm: float = 0.06
    """Arm joint variation [rad] (shoulder pitch/roll, elbow)."""


def smooth_noise(rng: np.random.Generator, time: np.ndarray, spacing: float, sigma: float) -> np.ndarray:
    """A C² random process [T]: natural cubic spline through N(0, sigma²) knots ``spacing`` apart."""
    knots = np.arange(-spacing, time[-1] + 2.0 * spacing, spacing)
    values = rng.normal(0.0, sigma, len(knots)) if sigma > 0.0 else np.zeros(len(knots))
    return CubicSpline(knots, values, bc_type="natural")(time)


def smoothstep(x: np.ndarray) -> np.ndarray:
    """3x² - 2x³ on [0, 1], clipped."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def lookup(v: np.ndarray, table: tuple[tuple[float, float], ...]) -> np.ndarray:
    """Piecewise-linear lookup of ``table`` ((speed, value), ...) at speeds ``v``."""
    xs, ys = zip(*table, strict=True)
    return np.interp(v, xs, ys)
