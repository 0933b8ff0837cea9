"""The AMP style controls: a floor under the normalizer's std and reference-side noise, per frame block."""

from __future__ import annotations

import pytest
import torch

from newton_skate.amp.amp_ppo import per_feature
from newton_skate.amp.discriminator import Discriminator
from newton_skate.amp.runner_cfg import DiscriminatorTrainingCfg
from newton_skate.kernels.amp import AMP_FRAME_SIZE, AMP_FRAME_TERMS, AMP_WINDOW_LENGTH

DIM = AMP_FRAME_SIZE * AMP_WINDOW_LENGTH
FLOORS = (0.0, 0.5, 0.0, 0.0, 0.3)


def test_per_feature_repeats_the_block_values_over_every_frame():
    values = per_feature(FLOORS, DIM)
    assert values.shape == (DIM,)
    frame = values[:AMP_FRAME_SIZE]
    start = 0
    for (_, size), value in zip(AMP_FRAME_TERMS, FLOORS, strict=True):
        assert torch.all(frame[start:start + size] == value)
        start += size
    assert torch.equal(values.view(AMP_WINDOW_LENGTH, AMP_FRAME_SIZE), frame.repeat(AMP_WINDOW_LENGTH, 1))
    assert per_feature((), DIM) is None


def test_the_floor_holds_the_std_of_nearly_constant_features_up():
    disc = Discriminator(DIM, (16,), "elu", eta=0.4, lambda_gp=10.0, c_amp=2.0)
    windows = 1e-3 * torch.randn(256, DIM)  # a reference that holds every feature nearly constant
    disc.update_normalization(windows)
    assert disc.normalizer._std.max() < 0.01  # without a floor every feature is magnified ~1000x
    floor = per_feature(FLOORS, DIM)
    disc.set_std_floor(floor)
    disc.update_normalization(windows)
    std = disc.normalizer._std.squeeze(0)
    assert torch.all(std >= floor - 1e-7)
    assert torch.all(std[floor == 0] < 0.01)


def test_config_refuses_a_floor_of_the_wrong_length():
    with pytest.raises(ValueError, match="one per AMP frame"):
        DiscriminatorTrainingCfg(amp_reward_weight=0.4, task_reward_weight=0.6, c_amp=2.0, eta=0.4, lambda_gp=10.0,
               normalizer_std_floor=(0.1, 0.2))


def test_reference_noise_reaches_the_reference_windows_only_in_its_blocks(tmp_path):
    from newton_skate.training.train import TrainArgs, build_run

    noise = (0.0, 0.7, 0.0, 0.0, 0.2)
    args = TrainArgs(gait="pump", num_envs=1, max_iterations=1, device="cpu", log_root=tmp_path, run_name="n",
                     overrides=("amp.reference_noise_std=" + ",".join(map(str, noise)),))
    env, runner, _, _, _ = build_run(args)
    alg = runner.alg
    torch.manual_seed(0)
    raw = alg.motion_reference.sample_amp_windows(4096)
    alg.motion_reference.sample_amp_windows = lambda n: raw[:n]
    delta = alg._sample_reference(4096) - raw
    spread = delta.std(dim=0)
    expected = per_feature(noise, raw.shape[1])
    assert torch.allclose(spread, expected, atol=0.05)
    env.close()
