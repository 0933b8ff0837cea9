"""PPO's stored rollout matches the policy that produced it: before the first gradient step of an update, the
KL between the stored action distribution and the policy's own on the stored observations is zero.

On 2026-12-15 this was 0.54 (the env handed rsl-rl views of its buffers, so every stored observation was the next
one); the adaptive schedule then pinned the learning rate at 1e-5 from iteration 0 and no run learned anything.
"""

from __future__ import annotations

import pytest

from newton_skate.amp.training import TrainArgs, build_run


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
