"""A policy that pushes off once and then glides is told from one that holds its speed: the window's speed trend
(metrics.masked_slope) and the ``coasting`` flag (protocols.is_coasting), shown by the report."""

from __future__ import annotations

import numpy as np
import pytest

from newton_skate.eval import metrics, protocols
from newton_skate.eval.protocols import COASTING_DECELERATION, ProtocolOptions
from newton_skate.eval.report import write_outputs
from tests.eval.test_protocols import DT, SyntheticEngine

GLIDE_LOSS = 0.013
"""[m/s²] the passive wheels' deceleration the Push policy of 2026-12-24 coasted at."""


class CoastingEngine(SyntheticEngine):
    """Reaches 1.2x its command + 0.2 m/s 2 s after onset, then glides down at ``GLIDE_LOSS`` with its feet still
    (still moving at the horizon)."""

    def run(self, plan):
        """The synthetic traces with the forward speed of one push and a glide."""
        traces = super().run(plan)
        t = (np.arange(traces.num_steps) + 1) * DT
        onset = protocols.STABILISE_TIME * (plan.duration / 20.0)
        peak = 1.2 * traces.command[..., 0].max(axis=1, keepdims=True) + 0.2
        ramp = np.clip((t - onset) / 2.0, 0.0, 1.0)[None, :]
        glide = np.clip(t - onset - 2.0, 0.0, None)[None, :]
        traces.root_lin_vel[..., 0] = np.maximum(peak * ramp - GLIDE_LOSS * glide, 0.0)
        traces.foot_pos[:, :, 0, 1] = 0.25
        return traces


def test_the_slope_of_a_line_is_exact_and_rows_without_two_samples_are_nan():
    t = np.arange(100) * DT
    values = np.stack([0.3 - 0.013 * t, 0.2 + 0.0 * t, 0.1 + 0.05 * t])
    mask = np.ones_like(values, dtype=bool)
    mask[2, :] = False
    mask[2, 7] = True  # one sample: no slope
    slope = metrics.masked_slope(values, mask, DT)
    assert slope[0] == pytest.approx(-0.013, abs=1e-12) and slope[1] == pytest.approx(0.0, abs=1e-12)
    assert np.isnan(slope[2])


def test_a_gait_that_holds_its_speed_does_not_coast():
    m = protocols.push_velocity(SyntheticEngine(), ProtocolOptions(trials=2))
    for c in m["per_command"].values():
        assert c["moving"] and not c["coasting"]
        assert abs(c["speed_trend"]["mean"]) < 1e-6  # the synthetic robot tracks each command + SPEED_OFFSET
    assert m["coasting_commands"] == 0


def test_one_push_and_a_glide_is_flagged_and_the_report_says_so(tmp_path):
    m = protocols.push_velocity(CoastingEngine(), ProtocolOptions(trials=2))
    for key, c in m["per_command"].items():
        assert c["speed_trend"]["mean"] == pytest.approx(-GLIDE_LOSS, abs=1e-3), key
        assert c["moving"] and c["coasting"], key
    assert m["coasting_commands"] == 5
    meta = {"gait": "push", "checkpoint": "untrained", "wheel_model": "slices:9", "device": "cpu", "seed": 0,
            "time_scale": 1.0, "dt": DT}
    write_outputs({"meta": meta, "engines": {"newton": {"push-velocity": m}}}, tmp_path)
    text = (tmp_path / "report.md").read_text()
    assert "**The policy coasts** (newton at" in text and "| **coasts** |" in text
    assert "speed trend [m/s²]" in text


@pytest.mark.parametrize("moving, trend, coasting", [
    (True, -COASTING_DECELERATION * 1.01, True), (True, -COASTING_DECELERATION * 0.99, False),
    (False, -0.1, False), (True, float("nan"), False), (True, None, False), (True, 0.02, False),
])
def test_the_coasting_bar(moving, trend, coasting):
    assert protocols.is_coasting(moving, trend) is coasting

