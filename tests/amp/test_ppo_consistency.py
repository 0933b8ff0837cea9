"""PPO's stored rollout matches the policy that produced it: before the first gradient step of an update, the
KL between the stored action distribution and the policy's own on the stored observations is zero.

On 2026-12-15 this was 0.54 (the env handed rsl-rl views of its buffers, so every stored observation was the next
one); the adaptive schedule then pinned the learning rate at 1e-5 from iteration 0 and no run learned anything.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from newton_skate.training.train import TrainArgs, build_run


@pytest.mark.slow
def test_first_minibatch_kl_is_zero(tmp_path):
    args = TrainArgs(gait="pump", num_envs=16, max_iterations=1, device="cpu", log_root=tmp_path, run_name="kl")
    env, runner, _, _, _ = build_run(args)
    actor = runner.alg.actor
    kls = []
    kl_of = actor.get_kl_divergence

    def recording(old, new):
        kl = kl_of(old, new)
        kls.append(float(kl.mean()))
        return kl

    actor.get_kl_divergence = recording
    runner.learn(1)
    env.close()
    epochs, minibatches = runner.alg.num_learning_epochs, runner.alg.num_mini_batches
    assert len(kls) == epochs * minibatches
    assert kls[0] < 1e-6, f"stored rollout does not match the acting policy: first-minibatch KL {kls[0]:.3g}"


@pytest.mark.slow
def test_kl_and_learning_rate_range_are_logged_per_iteration(tmp_path):
    """The KL, not the learning rate left after the last mini-batch, says whether an update was healthy: it is in
    iterations.jsonl (hence TensorBoard and progress.csv) for every iteration."""
    import json

    from newton_skate.amp.iteration_log import ITERATIONS_FILENAME
    from newton_skate.relay.handover import training_columns

    args = TrainArgs(gait="pump", num_envs=16, max_iterations=2, device="cpu", log_root=tmp_path, run_name="kl_log",
                     num_steps_per_env=8)
    env, runner, _, log_dir, _ = build_run(args)
    log_dir = Path(log_dir)
    runner.learn(2)
    env.close()
    lines = [json.loads(line) for line in (log_dir / ITERATIONS_FILENAME).read_text().splitlines()]
    assert len(lines) == 2
    for line in lines:
        episode = line["episode"]
        assert episode["PPO/kl_first"] < 1e-6  # the stored rollout matches the acting policy
        assert episode["PPO/kl_last"] > episode["PPO/kl_first"]  # the update moved the policy
        assert 0.99e-5 <= episode["PPO/lr_min"] <= episode["PPO/lr_max"] <= 1e-2
    columns = training_columns(lines, control_dt=env.dt)
    assert columns["kl_first"] < 1e-6 and columns["kl_last"] > 0.0
    assert columns["lr_min"] <= columns["lr_max"]
