"""newton_skate.analysis.speed_readout: a linear read of the policy input against the true forward speed."""

from __future__ import annotations

import numpy as np
import pytest

from newton_skate.analysis.speed_readout import glide_samples, probe_speed_readout, ridge_readout


def test_the_readout_scores_a_linear_signal_high_and_noise_low():
    rng = np.random.default_rng(0)
    speed, test_speed = rng.uniform(0, 1.5, 400), rng.uniform(0, 1.5, 400)
    noise, test_noise = rng.normal(size=(400, 20)), rng.normal(size=(400, 20))
    signal = np.hstack([noise, speed[:, None] * 0.01])  # a faint but clean channel is enough once standardised
    r2, error = ridge_readout(signal, speed, np.hstack([test_noise, test_speed[:, None] * 0.01]), test_speed)
    assert r2 > 0.99 and error < 0.02
    r2, error = ridge_readout(noise, speed, test_noise, test_speed)
    assert r2 < 0.1 and error > 0.3  # nothing to read: about the spread of a uniform on [0, 1.5]


def test_the_glide_must_be_sampled_after_its_settling():
    with pytest.raises(ValueError, match="settle_steps"):
        glide_samples("push", history_length=5, evaluation=True, num_envs=2, seed=0, settle_steps=10, steps=10)


@pytest.mark.slow
def test_without_noise_and_randomization_the_glide_speed_is_readable():
    (result,) = probe_speed_readout("push", history_lengths=(5,), evaluation=True, num_envs=24)
    assert result.speed_max - result.speed_min > 1.0  # the kicks spread the speeds
    # wheel drag bends the crouch in proportion to speed: the noise-free joint states carry it (24 worlds are few
    # for 144 features, so a few held-out worlds miss: the mean error is the robust reading)
    assert result.held_out_mean_abs_error < 0.1 and result.held_out_r2 > 0.5, result
