"""The propulsion probe tells strokes from coasting: Pump's open-loop strokes keep a speed its held posture loses,
and a held posture never speeds up (docs/dev/notes_issue27.md, "does the Push reference propel?")."""

from __future__ import annotations

import math

import pytest

from newton_skate.analysis.propulsion import probe_propulsion


@pytest.mark.slow
def test_pump_strokes_add_speed_to_coasting():
    result = probe_propulsion("pump", num_envs=32, seconds=1.5)
    assert result.accelerating_windows >= 3, result
    assert result.ref_gain > 0.1, result
    assert result.hold_gain < 0.0, result  # a held posture coasts: the wheels' bearings and the yawed skates brake
    assert result.thrust_gain > 0.03, result  # measured 0.088 (32 worlds)


def test_a_probe_without_accelerating_windows_reports_none():
    # 1 world for 2 steps: its reference cannot gain 0.1 m/s in 0.04 s at the datasets' accelerations (<= 0.6 m/s²)
    result = probe_propulsion("push", num_envs=1, seconds=0.04)
    assert result.accelerating_windows == 0
    assert math.isnan(result.ref_gain) and math.isnan(result.thrust_gain)
