"""A resumed critic meets a changed reward: its output layer is refit so that its values are the least-squares fit of
the returns they bootstrap (newton_skate/amp/value_refit.py), once, on a resume whose ``env.`` overrides changed."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from newton_skate import REPO_ROOT
from newton_skate.amp.value_refit import output_layer, solve_fixed_point
from newton_skate.overrides import changed_env_overrides
from newton_skate.training.train import TrainArgs, build_run, check_train_args

GAMMA, LAM = 0.99, 0.95


def gae_returns(rewards, values, last_values, dones):
    """GAE(gamma, lambda) returns [T, N], written out here as the test's reference."""
    returns, advantage = np.zeros_like(rewards), 0.0
    for t in reversed(range(rewards.shape[0])):
        next_values = last_values if t == rewards.shape[0] - 1 else values[t + 1]
        alive = 1.0 - dones[t]
        delta = rewards[t] + alive * GAMMA * next_values - values[t]
        advantage = delta + alive * GAMMA * LAM * advantage
        returns[t] = advantage + values[t]
    return returns


def test_the_solved_scale_and_offset_are_a_fixed_point_of_the_fit():
    rng = np.random.default_rng(0)
    steps, worlds = 24, 256
    x = rng.uniform(0.5, 2.0, worlds)
    rewards = np.tile(50.0 * x, (steps, 1)) + rng.normal(0.0, 1.0, (steps, worlds))  # the new reward: 50x the old
    values = np.tile(x, (steps + 1, 1)) * 20.0 + rng.normal(0.0, 0.5, (steps + 1, worlds))  # the old critic
    dones = (rng.uniform(size=(steps, worlds)) < 0.01).astype(float)
    zeros = np.zeros_like(rewards)

    def returns(r, v):
        return gae_returns(r, v[:-1], v[-1], dones)

    parts = [returns(rewards, np.zeros_like(values)), returns(zeros, values), returns(zeros, np.ones_like(values))]
    a, b = solve_fixed_point(*(torch.from_numpy(t) for t in (values[:-1], *parts)))
    refit = a * values + b
    fitted = returns(rewards, refit)
    slope, intercept = np.polyfit(refit[:-1].ravel(), fitted.ravel(), 1)
    assert abs(slope - 1.0) < 1e-6 and abs(intercept) < 1e-6 * np.abs(fitted).mean(), (slope, intercept)
    assert a > 5.0, a  # the old critic's values were far below the new reward's returns


def test_values_of_no_spread_get_the_offset_alone():
    steps = 24
    rewards = torch.ones(steps, 8)
    values = torch.full((steps + 1, 8), 3.0)
    parts = [torch.from_numpy(gae_returns(r.numpy(), v[:-1].numpy(), v[-1].numpy(), np.zeros((steps, 8))))
             for r, v in ((rewards, torch.zeros_like(values)), (torch.zeros_like(rewards), values),
                          (torch.zeros_like(rewards), torch.ones_like(values)))]
    a, b = solve_fixed_point(values[:-1], *parts)
    assert a == 1.0
    fitted = gae_returns(rewards.numpy(), (values[:-1] + b).numpy(), (values[-1] + b).numpy(), np.zeros((steps, 8)))
    assert abs(fitted.mean() - (3.0 + b)) < 1e-6 * abs(fitted.mean())


def test_only_changed_env_overrides_ask_for_a_refit():
    stored = ["env.reward_weight_unit=second", "ppo.learning_rate=1e-4"]
    assert changed_env_overrides(stored, stored) == []
    assert changed_env_overrides(stored, ["env.reward_weight_unit=second", "learner.ppo.learning_rate=3e-4"]) == []
    assert changed_env_overrides(stored, ["env.reward_weight_unit=step", "ppo.learning_rate=1e-4"]) == [
        "env.reward_weight_unit=step"]
    assert changed_env_overrides([], ["env.reward_params.sigma_lin_vel=0.15"]) == [
        "env.reward_params.sigma_lin_vel=0.15"]


def test_a_critic_without_a_linear_output_is_refused():
    critic = torch.nn.Module()
    critic.mlp = torch.nn.Sequential(torch.nn.Linear(3, 4), torch.nn.Tanh())
    with pytest.raises(TypeError, match="not one linear unit"):
        output_layer(critic)


@pytest.mark.slow
def test_a_resume_that_reads_the_weights_per_step_refits_the_critic_once(tmp_path):
    args = TrainArgs(gait="pump", num_envs=4, max_iterations=1, num_steps_per_env=8, device="cpu", log_root=tmp_path,
                     run_name="per_step", seed=1, resume=REPO_ROOT / "policies" / "pump",
                     overrides=("env.reward_weight_unit=step",))
    check_train_args(args)
    env, runner, _, log_dir, learner = build_run(args)
    assert runner.alg.value_refit_pending
    runner.learn(learner.max_iterations)
    env.close()
    (line,) = (log_dir / "iterations.jsonl").read_text().splitlines()
    refit = json.loads(line)["value_refit"]
    # the task reward per step is 50x the relay's per-second one: the values rise to the returns
    assert refit["mean_value_after"] > 2.0 * refit["mean_value_before"], refit
    assert refit["value_error_after"] < 0.5 * refit["value_error_before"], refit
    assert not runner.alg.value_refit_pending and runner.alg.last_value_refit is None

    same = TrainArgs(gait="pump", num_envs=4, max_iterations=1, num_steps_per_env=8, device="cpu", log_root=tmp_path,
                     run_name="same", seed=1, resume=REPO_ROOT / "policies" / "pump")
    check_train_args(same)
    env, runner, *_ = build_run(same)
    assert not runner.alg.value_refit_pending  # a relay chunk resumes with its stored overrides: no refit
    env.close()
