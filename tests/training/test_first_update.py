"""Iteration 0 learns on fitted normalizers: the first update moves the mean action by little (rsl-rl alone runs it
on identity normalizers and then fits them, a jump of 0.6-1.3 sigma on 64 CPU worlds, 2026-12-18)."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from newton_skate.training.train import TrainArgs, build_run


def _first_update_shift(tmp_path: Path, gait: str, overrides: tuple[str, ...]) -> float:
    """Mean over the rollout's observations and the actions of |mu_after - mu_before| / sigma for iteration 0."""
    args = TrainArgs(gait=gait, num_envs=16, max_iterations=1, device="cpu", log_root=tmp_path, run_name="shift",
                     seed=3, overrides=overrides)
    env, runner, _, _, learner = build_run(args)
    alg = runner.alg
    update = alg.update
    measured = {}

    def measured_update():
        obs = alg.storage.observations.flatten(0, 1)
        with torch.no_grad():
            before = alg.actor(obs, stochastic_output=False)
            sigma = alg.actor.distribution.std_param.clamp(*alg.actor.distribution.std_range)
        losses = update()
        with torch.no_grad():
            after = alg.actor(obs, stochastic_output=False)
        measured["shift"] = float(((after - before).abs() / sigma).mean())
        return losses

    alg.update = measured_update
    runner.learn(learner.max_iterations)
    env.close()
    return measured["shift"]


@pytest.mark.slow
@pytest.mark.parametrize("gait", ["pump", "push"])
def test_iteration_0_moves_the_mean_action_by_at_most_a_fifth_of_sigma(tmp_path, gait):
    shift = _first_update_shift(tmp_path, gait, ())
    assert shift <= 0.2, shift


@pytest.mark.slow
def test_without_the_warm_up_the_first_update_jumps(tmp_path):
    # the control: the same run with rsl-rl's order shows the jump this guards against
    shift = _first_update_shift(tmp_path, "push", ("normalizer_warmup=false",))
    assert shift > 0.2, shift
