"""kernels/episode.py: sanitized rewards and episode sums, the per-step log vector against NumPy."""

from __future__ import annotations

import numpy as np
import warp as wp

from newton_skate.kernels import episode


def _finish(device, values, reward, sums, only_positive):
    worlds, terms = values.shape
    terms_wp = wp.array(values, dtype=float, device=device)
    reward_wp = wp.array(reward, dtype=float, device=device)
    sums_wp = wp.array(sums, dtype=float, device=device)
    unclipped_wp = wp.zeros(worlds, dtype=float, device=device)
    wp.launch(episode.finish_rewards_kernel, dim=worlds, inputs=[terms, int(only_positive)],
              outputs=[terms_wp, reward_wp, sums_wp, unclipped_wp], device=device)
    return terms_wp.numpy(), reward_wp.numpy(), sums_wp.numpy(), unclipped_wp.numpy()


def test_finish_rewards_zeroes_nonfinite_and_accumulates(device, rng):
    worlds, terms = 6, 4
    values = rng.normal(size=(worlds, terms)).astype(np.float32)
    values[1, 2] = np.nan
    values[4, 0] = np.inf
    reward = values.sum(axis=1)
    reward[3] = -np.inf
    sums = rng.normal(size=(worlds, terms)).astype(np.float32)
    got_terms, got_reward, got_sums, got_unclipped = _finish(device, values, reward, sums, only_positive=False)
    clean = np.nan_to_num(values, nan=0.0, posinf=0.0, neginf=0.0)
    np.testing.assert_array_equal(got_terms, clean)
    np.testing.assert_array_equal(got_reward, np.nan_to_num(reward, nan=0.0, posinf=0.0, neginf=0.0))
    np.testing.assert_array_equal(got_unclipped, got_reward)
    np.testing.assert_allclose(got_sums, sums + clean, rtol=1e-6)


def test_only_positive_clips_the_total_but_not_the_terms(device, rng):
    values = rng.normal(size=(16, 5)).astype(np.float32)
    reward = values.sum(axis=1)
    assert (reward < 0).any() and (reward > 0).any()
    sums = np.zeros_like(values)
    got_terms, got_reward, got_sums, got_unclipped = _finish(device, values, reward, sums, only_positive=True)
    np.testing.assert_array_equal(got_reward, np.maximum(reward, 0.0))
    np.testing.assert_array_equal(got_unclipped, reward)
    np.testing.assert_array_equal(got_terms, values)  # per-term logs keep what each penalty really cost
    np.testing.assert_allclose(got_sums, values, rtol=1e-6)


def _log(device, done, sums, seconds, reason, scales, curriculum_terms, previous, num_reasons):
    log_values = wp.array(previous, dtype=float, device=device)
    scratch = wp.array(np.full(sums.shape[1] + num_reasons + 1, 5.0, np.float32), dtype=float, device=device)
    episode.launch_episode_log(
        wp.array(done, dtype=wp.int32, device=device), wp.array(sums, dtype=float, device=device),
        wp.array(seconds, dtype=float, device=device), wp.array(reason, dtype=wp.int32, device=device),
        wp.array(scales, dtype=float, device=device), wp.array(curriculum_terms, dtype=wp.int32, device=device),
        min_seconds=0.02, num_reasons=num_reasons, scratch=scratch, log_values=log_values, device=device,
    )
    return log_values.numpy()


def test_episode_log_matches_numpy(device, rng):
    worlds, terms, reasons = 64, 5, 3
    done = (rng.random(worlds) < 0.3).astype(np.int32)
    sums = rng.normal(size=(worlds, terms)).astype(np.float32)
    seconds = rng.uniform(0.0, 20.0, worlds).astype(np.float32)
    seconds[0] = 0.0  # a world that ends at its first step: divided by one control step, not by 0
    done[0] = 1
    reason = rng.integers(0, reasons + 1, worlds).astype(np.int32)
    scales = rng.uniform(0.0, 1.0, terms).astype(np.float32)
    curriculum_terms = np.array([3, 1], np.int32)
    previous = np.full(terms + reasons + 2, -9.0, np.float32)
    got = _log(device, done, sums, seconds, reason, scales, curriculum_terms, previous, reasons)

    ending = done.astype(bool)
    per_second = sums[ending] / np.maximum(seconds[ending], 0.02)[:, None]
    expected_terms = per_second.mean(axis=0)
    expected_reasons = [np.mean(reason[ending] == code) for code in range(1, reasons + 1)]
    np.testing.assert_allclose(got[:terms], expected_terms, rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(got[terms:terms + reasons], expected_reasons, rtol=1e-6)
    np.testing.assert_array_equal(got[terms + reasons:], scales[curriculum_terms])


def test_episode_log_keeps_previous_values_when_no_world_ends(device, rng):
    worlds, terms, reasons = 8, 3, 2
    previous = np.arange(terms + reasons + 1, dtype=np.float32)
    got = _log(device, np.zeros(worlds, np.int32), rng.normal(size=(worlds, terms)).astype(np.float32),
               np.ones(worlds, np.float32), np.ones(worlds, np.int32), np.array([0.25, 0.5, 0.75], np.float32),
               np.array([2], np.int32), previous, reasons)
    np.testing.assert_array_equal(got[: terms + reasons], previous[: terms + reasons])
    assert got[-1] == 0.75


def test_clear_episode_sums_only_for_done_worlds(device, rng):
    sums = rng.normal(size=(5, 3)).astype(np.float32)
    done = np.array([0, 1, 0, 0, 1], np.int32)
    sums_wp = wp.array(sums, dtype=float, device=device)
    wp.launch(episode.clear_episode_sums_kernel, dim=sums.shape, inputs=[wp.array(done, dtype=wp.int32,
              device=device)], outputs=[sums_wp], device=device)
    expected = sums.copy()
    expected[done.astype(bool)] = 0.0
    np.testing.assert_array_equal(sums_wp.numpy(), expected)
