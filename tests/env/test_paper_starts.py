"""The paper's starts: "80% of environments are initialized from random frames of the corresponding reference
motion" — random frames at their own speeds, asked to keep them (tasks/common.py ``ResetCfg``)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from newton_skate.env.skate_env import SkateEnv
from newton_skate.motion.dataset import MotionDataset, default_dataset_path
from newton_skate.tasks import GAITS

P90_START_SPEED = {"pump": 0.4, "push": 1.0}
"""[m/s] the 90th percentile of the reference starts' forward speed must reach this (the references span Pump
0-0.7 m/s, Push 0-2 m/s); the speed-matched, trackable starts before 2026-12-18 reached 0.05 / 0.26 m/s."""


def _reference_start_env(gait: str, num_envs: int, seed: int = 11) -> tuple[SkateEnv, MotionDataset]:
    cfg = GAITS[gait]()
    cfg.reset.reference_fraction = 1.0
    dataset = MotionDataset(default_dataset_path(gait), device="cpu", seed=seed)
    return SkateEnv(cfg, num_envs=num_envs, device="cpu", seed=seed, motion=dataset), dataset


@pytest.mark.parametrize("gait", ["pump", "push"])
def test_reference_starts_span_the_reference_speeds_and_keep_them_as_the_first_command(gait):
    env, dataset = _reference_start_env(gait, num_envs=96)
    windows = env._reference_window.numpy()
    assert np.all(windows >= 0)
    speed = dataset.window_forward_speed.numpy()[windows]
    assert np.percentile(speed, 90) >= P90_START_SPEED[gait], np.percentile(speed, 90)
    assert len(set(windows.tolist())) > 0.8 * len(windows)  # random frames, not a few speed-matched ones
    c = env.cfg.commands
    command = env.buf.command.numpy()
    np.testing.assert_allclose(command[:, 0], np.clip(speed, *c.lin_vel_x), atol=2e-3)
    time = env.buf.episode_time.numpy()
    if gait == "pump":  # the clock starts at the move phase: a moving start is not told to stand
        np.testing.assert_allclose(time, c.start_hold)
        assert np.all(command[:, 0] >= c.lin_vel_x[0])
    else:
        np.testing.assert_allclose(time, 0.0)
    env.close()


def test_default_starts_keep_the_standing_hold():
    cfg = GAITS["pump"]()
    cfg.reset.reference_fraction = 0.0
    env = SkateEnv(cfg, num_envs=4, device="cpu", seed=2,
                   motion=MotionDataset(default_dataset_path("pump"), device="cpu"))
    np.testing.assert_allclose(env.buf.episode_time.numpy(), 0.0)
    np.testing.assert_allclose(env.buf.command.numpy(), 0.0)
    assert np.all(env._reference_window.numpy() == -1)
    env.close()


@pytest.mark.slow
@pytest.mark.parametrize("gait", ["pump", "push"])
def test_at_most_a_quarter_of_the_reference_starts_fall_within_2_s_under_zero_actions(gait):
    env, dataset = _reference_start_env(gait, num_envs=32, seed=4)
    # the starts measured are the paper's moving ones: standing starts would pass the fall rate trivially
    speed = dataset.window_forward_speed.numpy()[env._reference_window.numpy()]
    assert np.percentile(speed, 90) >= P90_START_SPEED[gait], np.percentile(speed, 90)
    alive = np.ones(env.num_envs, dtype=bool)
    zeros = torch.zeros(env.num_envs, env.num_actions)
    for _ in range(int(round(2.0 / env.dt))):
        _, _, done, _ = env.step(zeros)
        alive &= ~done.numpy().astype(bool)
    env.close()
    assert 1.0 - alive.mean() <= 0.25, f"{gait}: {1.0 - alive.mean():.0%} fell"
