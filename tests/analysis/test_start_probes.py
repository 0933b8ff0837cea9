"""A fresh policy can live: its mean action holds the reference starts, and the starts are states the physics can
hold (issue 20). Before 2026-12-16: Push zero-action starts fell in 75 % of worlds, open-loop tracking of the Push
reference stayed up 1.12 s of 3 s."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from newton_skate.analysis.start_probes import (
    make_probe_env,
    probe_open_loop,
    probe_zero_action,
    trackable_windows,
)
from newton_skate.tasks import GAITS


@pytest.mark.slow
@pytest.mark.parametrize("gait", ["pump", "push"])
def test_zero_action_reference_starts_stand_for_two_seconds(gait):
    result = probe_zero_action(gait, num_envs=32, seconds=2.0)
    assert result.fell <= 0.10, result


@pytest.mark.slow
@pytest.mark.parametrize("gait", ["pump", "push"])
def test_open_loop_tracking_of_the_trackable_starts_holds(gait):
    # the windows the dataset marks as trackable (Push; Pump marks none: all of its windows held) hold open loop;
    # the moving Push frames do not (0.9-1.6 s, docs/decisions.md), which is why training starts need the policy
    cfg = GAITS[gait]()
    if gait == "push":
        cfg.reset.start_windows = "trackable"
    result = probe_open_loop(gait, num_envs=32, seconds=3.0, cfg=cfg)
    assert result.mean_up_seconds >= 2.5, result


def test_trackable_reference_starts_only_use_the_datasets_start_windows():
    cfg = GAITS["push"]()
    cfg.reset.start_windows = "trackable"
    env = make_probe_env("push", num_envs=64, seed=3, reference_fraction=1.0, cfg=cfg)
    starts = set(env.motion.start_windows.tolist())
    drawn = env._reference_window.numpy()
    env.close()
    assert len(starts) < env.motion.num_windows  # the committed Push dataset marks a subset
    assert set(drawn.tolist()) <= starts


class _Motion:
    """Two segments of 10 frames, one window per frame from frame 4 on (the layout of MotionDataset's arrays)."""

    window_end = torch.tensor([4, 5, 6, 7, 8, 9, 14, 15, 16, 17, 18, 19])
    segment_ids = torch.tensor([0] * 10 + [1] * 10)


def test_a_window_is_a_start_only_if_every_probe_near_it_held():
    probes = [(np.array([0, 5, 11]), np.array([3.0, 3.0, 1.0])),  # windows 0, 5 held; 11 fell
              (np.array([1]), np.array([3.0]))]
    keep = trackable_windows(_Motion(), probes, seconds=3.0, max_gap=2).tolist()
    assert keep == [0, 1, 2, 3, 4, 5]  # 0-3 near probes 0/1, 4-5 near probe 5; segment 1 only has the fall
    assert trackable_windows(_Motion(), probes, seconds=3.0, max_gap=0).tolist() == [0, 1, 5]
