"""Dataset statistics: command distribution, coverage gaps, separability scores and the report, on CPU."""

import json

import numpy as np
import pytest

from newton_skate.motion.dataset import save_dataset
from newton_skate.motion.process import process_clip
from newton_skate.motion.profile import SpeedProfile
from newton_skate.motion.sessions import PumpSessionParams, synthesize_pump_session
from newton_skate.motion.stats import (
    ProbeSettings,
    _train_and_score,
    amp_feature_names,
    command_speed_distribution,
    crouch_separability,
    crouch_windows,
    foot_support,
    largest_speed_gap,
    self_separability,
    separation_scores,
    write_stats,
)

FAST_PROBE = ProbeSettings(hidden=32, steps=150, block_frames=25, repeats=2)


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory):
    profile = SpeedProfile(plateaus=((0.0, 1.0), (0.4, 1.0), (0.0, 1.0)), accel=0.5)
    motion, report = process_clip(synthesize_pump_session(PumpSessionParams(profile=profile)))
    return save_dataset(motion, tmp_path_factory.mktemp("stats") / "pump_glide.npz", gait="pump", report=report)


def test_foot_support_counts_lifted_feet_and_switches_per_segment():
    """100 frames at 50 Hz in two segments: the left foot lifted 2 cm in frames 10-19, the right in 30-39 (one
    switch), the left again in 60-69 of the second segment (no switch: a new segment), both lifted in 80-84;
    the first 50 frames move, the rest stand."""
    fps, n = 50.0, 100
    key_points = np.zeros((n, 4, 3))
    key_points[:, 2:, 2] = 0.03  # feet at wheel height; the hands' rows are not read
    key_points[10:20, 2, 2] += 0.02
    key_points[30:40, 3, 2] += 0.02
    key_points[60:70, 2, 2] += 0.02
    key_points[80:85, 2:, 2] += 0.02
    key_points[40:45, 3, 2] += 0.005  # below the clearance: still down
    speed = np.where(np.arange(n) < 50, 0.5, 0.0)
    segments = np.repeat([0, 1], 50)
    s = foot_support(key_points, speed, segments, fps)
    assert s["single_support_fraction"] == pytest.approx(0.30)
    assert s["flight_fraction"] == pytest.approx(0.05)
    assert s["double_support_fraction"] == pytest.approx(0.65)
    assert s["single_support_fraction_moving"] == pytest.approx(20 / 50)
    assert s["switches_per_minute"] == pytest.approx(1 / (n / fps / 60.0))


def test_command_distribution_matches_the_task_configs():
    edges = np.round(np.arange(-0.025, 2.1, 0.05), 6)
    pump = command_speed_distribution("pump", edges)
    assert pump.sum() == pytest.approx(1.0)
    assert pump[0] == pytest.approx(5.0 / 12.0)  # bin [-0.025, 0.025): the 2 s hold and the 3 s stop
    assert pump[1:3] == pytest.approx(0.0)  # nothing between 0 and 0.2 m/s
    assert pump[(edges[:-1] > 0.25) & (edges[1:] < 0.65)] == pytest.approx(7.0 / 12.0 * 0.05 / 0.5)
    push = command_speed_distribution("push", edges)
    assert push.sum() == pytest.approx(1.0)
    assert push[(edges[:-1] > 0.0) & (edges[1:] < 2.0)] == pytest.approx(0.05 / 2.0)  # U[0, 2]


def test_largest_gap_hand_checked():
    assert largest_speed_gap(np.array([0.1, 0.15, 0.5, 0.9]), 0.0, 0.7) == pytest.approx((0.35, 0.15))
    assert largest_speed_gap(np.array([0.3]), 0.0, 0.7) == pytest.approx((0.4, 0.3))  # up to the range's end


def test_separation_scores_hand_checked():
    # pytest.approx takes no nested containers (pytest >= 9.2): the window counts are compared exactly.
    scores = separation_scores(np.array([2.0, 3.0]), np.array([-1.0, -2.0]))
    assert scores.pop("test_windows") == [2, 2]
    assert scores == pytest.approx({"accuracy": 1.0, "auc": 1.0})
    assert separation_scores(np.array([-1.0, -2.0]), np.array([2.0, 3.0]))["auc"] == 0.0
    # a = (1, 3), b = (2, 4): pairs a > b are (3 > 2) only, 1 of 4
    assert separation_scores(np.array([1.0, 3.0]), np.array([2.0, 4.0]))["auc"] == pytest.approx(0.25)


def test_probe_separates_different_sets_and_not_equal_ones():
    rng = np.random.default_rng(0)
    a, b = rng.normal(0.0, 1.0, (600, 20)), rng.normal(0.0, 1.0, (600, 20))
    shifted = b + np.r_[1.0, np.zeros(19)]
    different = separation_scores(*np.split(_train_and_score(a[:400], shifted[:400],
                                                             np.concatenate([a[400:], shifted[400:]]), FAST_PROBE), 2))
    assert different["auc"] > 0.7
    same = separation_scores(*np.split(_train_and_score(a[:400], b[:400], np.concatenate([a[400:], b[400:]]),
                                                        FAST_PROBE), 2))
    assert abs(same["auc"] - 0.5) < 0.1


def test_self_split_is_by_blocks_and_near_chance(tiny_dataset):
    with np.load(tiny_dataset) as data:
        windows, ends, segments = data["amp_windows"], data["window_end"], data["segment_ids"]
    result = self_separability(windows, ends, segments, FAST_PROBE)
    assert result["blocks"] == pytest.approx(len(segments) / 25, abs=1)
    assert sum(result["test_windows"]) == len(ends)  # every window held out once
    assert abs(result["auc"] - 0.5) < 0.3


def test_write_stats_report_on_cpu(tiny_dataset, tmp_path):
    with np.load(tiny_dataset) as data:
        standing = np.repeat(data["amp_windows"][:1], 200, axis=0)  # a frozen pose: clearly not the clip
    paths = write_stats("pump", dataset=tiny_dataset, out_dir=tmp_path, rollout_steps=0, probe=FAST_PROBE)
    assert "## Stance" in paths[1].read_text()
    assert [p.name for p in paths] == ["motion_stats_pump.json", "motion_stats_pump.md", "motion_speed_pump.png"]
    report = json.loads(paths[0].read_text())
    assert list(report["features"]) == amp_feature_names() and len(report["features"]) == 60
    assert sum(report["speed"]["dataset_fraction"]) == pytest.approx(1.0)
    assert report["speed"]["largest_gap"] < 0.35  # the clip reaches 0.4 m/s of [0, 0.7]
    assert "## Separability" in paths[1].read_text() and paths[2].stat().st_size > 10_000
    with np.load(tiny_dataset) as data:
        crouch = crouch_separability(data["amp_windows"], standing, FAST_PROBE)
    assert crouch["auc"] > 0.9


@pytest.mark.slow
def test_crouch_rollout_windows_are_finite_and_separable(tiny_dataset):
    windows = crouch_windows("pump", num_worlds=2, steps=25)
    assert windows.shape == (2 * 20, 300) and np.isfinite(windows).all()
    with np.load(tiny_dataset) as data:
        assert crouch_separability(data["amp_windows"], windows, FAST_PROBE)["auc"] > 0.9
    with pytest.raises(ValueError, match="more than 5 steps"):
        crouch_windows("pump", num_worlds=2, steps=5)
