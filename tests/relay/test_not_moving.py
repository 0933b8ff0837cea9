"""A policy that does not move is flagged by the hand-over evaluation (completion and e_v alone would pass it)."""

from __future__ import annotations

import math

import pytest
import torch

from newton_skate.eval.protocols import is_moving
from newton_skate.relay.evaluation import evaluation_columns, handover_evaluation


def test_moving_means_half_the_command_or_more():
    assert is_moving(0.16, 0.3) and not is_moving(0.14, 0.3)
    assert not is_moving(None, 0.3) and not is_moving(math.nan, 0.3) and not is_moving(0.5, 0.0)


@pytest.mark.slow
@pytest.mark.parametrize("gait", ["pump", "push"])
def test_a_zero_action_policy_is_flagged_as_not_moving(gait):
    from newton_skate.eval.newton_engine import NewtonEngine

    engine = NewtonEngine(gait, checkpoint=None, device="cpu", record_dir=None, progress=False)
    engine.policy = lambda obs: torch.zeros(obs["policy"].shape[0], 21)  # the PD targets sit at the action centre
    evaluation = handover_evaluation(gait, None, trials=2, time_scale=0.3, engine=engine)
    assert evaluation["not_moving"]
    per_command = evaluation["per_command"]
    assert all(not c["moving"] for c in per_command.values())
    assert all(abs(c["mean_speed"]) < 0.05 for c in per_command.values())
    row = evaluation_columns(gait, evaluation)
    assert row["eval_not_moving"] == 1 and row["eval_moving_commands"] == 0
    assert "eval_speed_0.30" in row and "eval_distance_m_0.30" in row
    assert row["eval_coasting_commands"] == 0 and math.isfinite(row["eval_speed_trend_0.30"])
    # a robot standing on both skates: no single support at any command, double support nearly throughout
    assert all(row[f"eval_single_support_{key}"] == 0.0 for key in per_command)
    assert all(row[f"eval_double_support_{key}"] > 0.9 for key in per_command)


@pytest.mark.parametrize("engine_name, rises", [("SyntheticEngine", 1), ("ReversedEngine", 0)])
def test_the_progress_row_says_whether_the_speed_rises_with_the_command(engine_name, rises):
    from tests.eval import test_protocols

    engine = getattr(test_protocols, engine_name)()
    evaluation = handover_evaluation("push", None, trials=1, time_scale=0.5, engine=engine)
    row = evaluation_columns("push", evaluation)
    assert row["eval_speed_rises"] == rises
    assert list(evaluation["per_command"]) == ["0.10", "0.20", "0.30", "0.40", "0.50"]  # the paper's five
    assert len(evaluation["speed_order_breaks"]) == (0 if rises else 4)  # each command below the one before
