"""Protocol plans and reductions (newton_skate/eval/protocols.py) on hand-made traces with known answers.

``SyntheticEngine`` is a real ``Engine`` implementation (not a mock of Newton): it turns a plan into traces of
a robot that follows each command with a fixed offset, rolls 0.1 rad, yaws at a constant rate and swings its
feet sinusoidally, so every metric has a closed form.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from newton_skate.eval import protocols
from newton_skate.eval.protocols import ProtocolOptions
from newton_skate.eval.trials import Traces, TrialPlan

DT = 0.02
SPEED_OFFSET = 0.02
YAW_RATE = 0.05
ROLL = 0.1
PERIOD, AMPLITUDE, SEPARATION = 1.8, 0.04, 0.25  # the 9 s Push window holds 5 periods


class SyntheticEngine:
    """Traces with closed-form metrics; trial 1 terminates at step ``fall_step`` when given."""

    name = "synthetic"

    def __init__(self, fall_step: int | None = None):
        self.fall_step = fall_step
        self.plans: list[TrialPlan] = []

    def run(self, plan: TrialPlan) -> Traces:
        """Build the traces of ``plan``."""
        self.plans.append(plan)
        steps = int(round(plan.duration / DT))
        t = (np.arange(steps) + 1) * DT
        command = plan.commands_at(t)
        n = plan.num_trials
        quat = np.tile([math.sin(ROLL / 2), 0.0, 0.0, math.cos(ROLL / 2)], (n, steps, 1))
        lin_vel = np.zeros((n, steps, 3))
        lin_vel[..., 0] = command[..., 0] + SPEED_OFFSET
        ang_vel = np.zeros((n, steps, 3))
        ang_vel[..., 2] = YAW_RATE
        feet = np.zeros((n, steps, 2, 3))
        feet[:, :, 0, 1] = SEPARATION + AMPLITUDE * np.sin(2 * np.pi * t / PERIOD + 0.3)
        contact = np.zeros((n, steps, 8))
        contact[:, :, :4] = (np.sin(2 * np.pi * t / PERIOD) > 0)[None, :, None]
        contact[:, :, 4:] = (np.sin(2 * np.pi * t / PERIOD) <= 0)[None, :, None]
        first = np.full(n, -1)
        reason = np.zeros(n, dtype=int)
        if self.fall_step is not None:
            first[1], reason[1] = self.fall_step, 3
        return Traces(dt=DT, command=command, root_pos=np.zeros((n, steps, 3)), root_quat=quat,
                      root_lin_vel=lin_vel, root_ang_vel=ang_vel, foot_pos=feet, wheel_contact=contact,
                      first_termination=first, termination_reason=reason)


def test_sweep_plan_holds_zero_then_steps_to_each_command():
    plan = protocols.speed_step_plan("pump-sweep", protocols.SWEEP_COMMANDS, 2, ProtocolOptions())
    assert plan.num_trials == 18 and plan.duration == 20.0
    values = plan.commands_at(np.array([0.0, 2.9, 3.1, 19.9]))
    np.testing.assert_allclose(values[:, :2, 0], 0.0)
    np.testing.assert_allclose(values[:, 2:, 0], np.repeat(protocols.SWEEP_COMMANDS, 2)[:, None].repeat(2, axis=1))
    np.testing.assert_allclose(values[..., 1:], 0.0)
    assert protocols.SWEEP_COMMANDS == (0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5)


def test_long_horizon_profile_rises_to_0_4_and_returns_to_zero():
    plan = protocols.long_horizon_plan(1, ProtocolOptions())
    v = plan.commands_at(np.array([1.0, 3.1, 50.0, 60.0, 95.0, 99.0]))[0, :, 0]
    np.testing.assert_allclose(v, [0.0, 0.1, 0.4, 0.4, 0.0, 0.0], atol=2e-3)
    assert plan.duration == 100.0


def test_time_scale_shortens_every_duration():
    plan = protocols.robustness_plan(1, ProtocolOptions(time_scale=0.1))
    assert plan.duration == pytest.approx(2.0)
    assert [t for t, _ in plan.kicks] == pytest.approx([0.6, 1.0, 1.4])
    assert plan.num_trials == len(protocols.ROBUSTNESS_FRICTIONS) * len(protocols.ROBUSTNESS_PUSH_LEVELS)


def test_robustness_kicks_stay_within_their_level():
    plan = protocols.robustness_plan(4, ProtocolOptions(seed=3))
    level = np.repeat([lv for _ in protocols.ROBUSTNESS_FRICTIONS for lv in protocols.ROBUSTNESS_PUSH_LEVELS], 4)
    for _, delta in plan.kicks:
        assert np.all(np.abs(delta[:, :2]) <= level[:, None] + 1e-12) and np.all(delta[:, 2] == 0.0)
    assert np.all(np.abs(plan.kicks[0][1][level == 0.5, :2]).max() > 0.1)


def test_push_velocity_reduction_has_closed_form_metrics():
    m = protocols.push_velocity(SyntheticEngine(fall_step=100), ProtocolOptions(trials=2))
    assert m["window_start_s"] == pytest.approx(11.0)
    for key, c in m["per_command"].items():
        v = float(key)
        # window starts 8 s after onset: the filter lag 0.9^400 is far below the tolerance
        assert c["e_v"] == pytest.approx(SPEED_OFFSET, abs=1e-9)
        assert c["e_omega"] == pytest.approx(YAW_RATE, abs=1e-12)
        assert c["speed"]["mean"] == pytest.approx(v + SPEED_OFFSET, abs=1e-9)
        assert c["speed"]["std"] == pytest.approx(0.0, abs=1e-9)
        assert c["tilt_rms_deg"] == pytest.approx(math.degrees(ROLL), rel=1e-6)
        assert c["tilt_rms_rad"] == pytest.approx(ROLL, rel=1e-6)
    # trial 1 (the second trial of the first command) falls at step 100
    first = m["per_command"]["0.10"]
    assert first["completion_rate"] == 0.5
    assert first["duration"]["min"] == pytest.approx(101 * DT) and first["duration"]["max"] == pytest.approx(20.0)
    # trial 0 completes: its path length is the integral of the speed (0.02 for 3 s, then 0.12 to 20 s)
    assert first["travel_distance"]["max"] == pytest.approx(0.02 * 3.0 + 0.12 * 17.0, abs=0.01)
    assert first["foot_separation"]["period"]["mean"] == pytest.approx(PERIOD, abs=2e-3)
    assert first["foot_separation"]["mean"]["mean"] == pytest.approx(SEPARATION, abs=2e-3)
    assert m["per_command"]["0.50"]["completion_rate"] == 1.0
    assert first["termination_reasons"] == {"3": 1}
    # the synthetic skates alternate: single support throughout the window; the trial that fell before the window
    # is left out (counted as an empty series it would halve the mean)
    for c in m["per_command"].values():
        assert c["single_support_fraction"]["mean"] == 1.0 and c["double_support_fraction"]["mean"] == 0.0
        assert c["alternation"]["mean"] == 1.0


def _commands(speeds: dict) -> dict:
    return {key: {"speed": {"mean": value}} for key, value in speeds.items()}


def test_speed_order_names_every_command_where_the_speed_does_not_rise():
    # push_drv_lift_g3 on the paper's Push protocol (2026-12-24): it stalls at 0.2 and dips at 0.4
    breaks = protocols.speed_order_breaks(_commands({"0.30": 0.474, "0.10": 0.097, "0.50": 0.563, "0.20": 0.092,
                                                     "0.40": 0.425}))
    assert [(b["command"], b["lower_command"]) for b in breaks] == [(0.2, 0.1), (0.4, 0.3)]
    assert breaks[0]["speed"] == 0.092 and breaks[0]["lower_speed"] == 0.097
    assert protocols.speed_order_breaks(_commands({"0.10": 0.1, "0.20": 0.2, "0.30": 0.3})) == []
    # equal is not rising; a command where every trial fell before the window has no speed and breaks the order
    assert len(protocols.speed_order_breaks(_commands({"0.10": 0.2, "0.20": 0.2}))) == 1
    assert len(protocols.speed_order_breaks(_commands({"0.10": 0.1, "0.20": None, "0.30": 0.3}))) == 2
    assert len(protocols.speed_order_breaks(_commands({"0.10": 0.1, "0.20": math.nan}))) == 1


def test_velocity_protocols_report_the_speed_order():
    # the synthetic robot follows every command with the same offset: its speed rises through all of them
    assert protocols.push_velocity(SyntheticEngine(), ProtocolOptions(trials=1))["speed_order_breaks"] == []
    assert protocols.pump_sweep(SyntheticEngine(), ProtocolOptions(trials=1))["speed_order_breaks"] == []
    falling = protocols.push_velocity(ReversedEngine(), ProtocolOptions(trials=1))["speed_order_breaks"]
    assert [b["command"] for b in falling] == [0.2, 0.3, 0.4, 0.5]


class ReversedEngine(SyntheticEngine):
    """The synthetic robot, but the faster the command the slower it goes (0.6 − v_cmd once the command is on)."""

    def run(self, plan: TrialPlan) -> Traces:
        traces = super().run(plan)
        command = traces.command[..., 0]
        traces.root_lin_vel[..., 0] = np.where(command > 0, 0.6 - command, 0.0)
        return traces


def test_push_support_reduction_finds_alternating_single_support():
    m = protocols.push_support(SyntheticEngine(), ProtocolOptions(trials=2))
    assert m["alternation"]["mean"] == 1.0
    assert m["single_support_fraction"]["mean"] == 1.0 and m["double_support_fraction"]["mean"] == 0.0
    # half-period single-support phases (interior intervals are exactly 0.9 s, the cut ends shorter)
    assert 0.6 < m["single_support_duration"]["mean"] <= 0.9 + 1e-9
    assert m["roll_rms_deg"] == pytest.approx(math.degrees(ROLL), rel=1e-6)
    assert m["pitch_rms_deg"] == pytest.approx(0.0, abs=1e-9)
    assert m["left_ahead_fraction"]["mean"] == 0.0  # the synthetic feet stay side by side


def test_long_horizon_and_robustness_reductions():
    m = protocols.pump_long_horizon(SyntheticEngine(), ProtocolOptions(trials=2))
    assert m["completion_rate"] == 1.0 and m["horizon_s"] == 100.0
    assert m["foot_separation"]["period"] == pytest.approx(PERIOD, abs=2e-3)
    assert m["foot_separation"]["amplitude"] == pytest.approx(AMPLITUDE, rel=1e-3)
    r = protocols.robustness(SyntheticEngine(fall_step=10), ProtocolOptions(trials=2, time_scale=0.1))
    rates = [c["completion_rate"] for c in r["cells"]]
    assert rates[0] == 0.5 and rates[1:] == [1.0] * (len(rates) - 1)
