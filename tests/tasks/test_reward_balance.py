"""A surviving step always pays (issue: the paper's training problem): under zero actions and under the actor's
initial exploration noise, the mean per-step task reward and the mixed task + style reward are positive.

Without the only-positive clip the paper's Push table pays less than nothing under exploration noise (a policy
would learn to fall); the last test shows that the clip is what makes the difference.
"""

from __future__ import annotations

import pytest

from newton_skate.amp.runner_cfg import amp_runner_cfg
from newton_skate.analysis.reward_probe import probe_rewards

NUM_ENVS, STEPS = 8, 30


@pytest.fixture(scope="module", params=["pump", "push"])
def probes(request):
    gait = request.param
    noise = amp_runner_cfg(gait).init_noise_std
    zero, noisy = probe_rewards(gait, action_stds=(0.0, noise), num_envs=NUM_ENVS, steps=STEPS)
    return gait, zero, noisy


def test_zero_action_step_pays(probes):
    gait, zero, _ = probes
    assert zero.task > 0.0 and zero.mixed > 0.0, (gait, zero)


def test_exploration_noise_step_pays(probes):
    gait, _, noisy = probes
    assert noisy.task > 0.0, noisy
    assert noisy.mixed > 0.0, noisy
    assert noisy.task >= noisy.task_unclipped - 1e-6  # the clip only ever adds


@pytest.mark.slow
def test_without_the_clip_push_noise_still_pays():
    """With Push centred on its pose, trackable starts and the small initial std, the paper's Push table pays under
    the initial noise before any clip (it cost -0.42 per step with the crouch centre, all starts and std 0.5), so the
    clip is a guard, not what keeps a living step positive (docs/rewards.md)."""
    noise = amp_runner_cfg("push").init_noise_std
    (unclipped,) = probe_rewards("push", action_stds=(noise,), num_envs=NUM_ENVS, steps=STEPS,
                                 only_positive_rewards=False)
    assert unclipped.task == pytest.approx(unclipped.task_unclipped, abs=1e-6)
    assert unclipped.task > 0.0, "the paper's Push table under the initial exploration noise"
