"""The paper's weights read per second (Isaac Lab) or per step (r_task = Σ w φ as the paper writes it)."""

from __future__ import annotations

import pytest
import torch

from newton_skate.env.skate_env import SkateEnv
from newton_skate.kernels.motion_log import MOTION_LOG_KEYS
from newton_skate.tasks import GAITS


def _rollout(unit: str, steps: int = 6, gain: float = 1.0):
    cfg = GAITS["push"](evaluation=True)
    cfg.reward_weight_unit = unit
    cfg.task_reward_gain = gain
    env = SkateEnv(cfg, num_envs=2, device="cpu", seed=3)
    env.set_command((0.3, 0.0, 0.0))
    zeros = torch.zeros(2, env.num_actions)
    rewards, logs = [], []
    for _ in range(steps):
        _, reward, _, extras = env.step(zeros)
        rewards.append(reward.clone())
        logs.append({k: float(extras["log"][k]) for k in MOTION_LOG_KEYS})
    dt = env.dt
    env.close()
    return torch.stack(rewards), logs, dt


def test_weights_per_step_scale_the_task_reward_by_one_over_dt_and_leave_the_motion_log_alone():
    per_second, log_s, dt = _rollout("second")
    per_step, log_p, _ = _rollout("step")
    assert float(per_second.abs().max()) > 0.0
    torch.testing.assert_close(per_step, per_second / dt, rtol=1e-4, atol=1e-6)
    # the motion log reads phi back from the weighted tracking term: the same in both units
    for a, b in zip(log_s, log_p, strict=True):
        assert a["Motion/move_tracking"] == pytest.approx(b["Motion/move_tracking"], rel=1e-4, abs=1e-6)


def test_an_unknown_weight_unit_is_named():
    cfg = GAITS["push"]()
    cfg.reward_weight_unit = "minute"
    with pytest.raises(ValueError, match="reward_weight_unit.*'minute'"):
        SkateEnv(cfg, num_envs=1, device="cpu")


def test_a_task_reward_gain_scales_every_term_on_top_of_the_unit():
    per_second, log_s, _ = _rollout("second")
    gained, log_g, _ = _rollout("second", gain=7.0)
    torch.testing.assert_close(gained, 7.0 * per_second, rtol=1e-4, atol=1e-6)
    for a, b in zip(log_s, log_g, strict=True):
        assert a["Motion/move_tracking"] == pytest.approx(b["Motion/move_tracking"], rel=1e-4, abs=1e-6)


@pytest.mark.parametrize("gain", [0.0, -1.0, float("nan"), float("inf")])
def test_a_gain_that_is_not_finite_and_positive_is_named(gain):
    cfg = GAITS["push"]()
    cfg.task_reward_gain = gain
    with pytest.raises(ValueError, match="task_reward_gain must be finite and > 0"):
        cfg.reward_weight_factor(0.02)
