"""Replay buffer: FIFO order, and samples usable by autograd after insertion under inference mode."""

from __future__ import annotations

import pytest
import torch

from newton_skate.amp.discriminator import Discriminator
from newton_skate.amp.replay_buffer import AMPReplayBuffer


def rows(*values: float) -> torch.Tensor:
    """Windows [n, 2] whose two entries both equal the given values."""
    return torch.tensor(values, dtype=torch.float32).unsqueeze(-1).repeat(1, 2)


def test_circular_insert_overwrites_oldest():
    buffer = AMPReplayBuffer(5, 2)
    buffer.insert(rows(1, 2, 3))
    assert len(buffer) == 3
    torch.testing.assert_close(buffer.latest(2), rows(2, 3))
    buffer.insert(rows(4, 5, 6, 7))
    # 1 and 2 were overwritten by 6 and 7: storage is [6, 7, 3, 4, 5]
    assert len(buffer) == 5
    torch.testing.assert_close(buffer.storage, rows(6, 7, 3, 4, 5))
    torch.testing.assert_close(buffer.latest(10), rows(3, 4, 5, 6, 7))
    # An insert larger than the capacity keeps only its newest rows
    buffer.insert(rows(*range(10, 22)))
    torch.testing.assert_close(buffer.latest(5), rows(17, 18, 19, 20, 21))


def test_sample_draws_only_stored_windows():
    buffer = AMPReplayBuffer(100, 2)
    buffer.insert(rows(1, 2, 3))
    samples = buffer.sample(1000)
    assert samples.shape == (1000, 2)
    assert set(samples[:, 0].tolist()) == {1.0, 2.0, 3.0}


def test_empty_and_misshapen_inputs_fail_clearly():
    buffer = AMPReplayBuffer(4, 3)
    with pytest.raises(RuntimeError, match="empty"):
        buffer.sample(1)
    with pytest.raises(ValueError, match=r"\[n, 3\]"):
        buffer.insert(torch.zeros(2, 4))


def test_windows_inserted_under_inference_mode_train_the_discriminator():
    disc = Discriminator(6, hidden_dims=[8], eta=0.4, lambda_gp=10.0, c_amp=2.0)
    buffer = AMPReplayBuffer(64, 6)
    with torch.inference_mode():  # as in OnPolicyRunner's rollout
        buffer.insert(torch.randn(32, 6))
    assert not buffer.storage.is_inference()
    z_pi = buffer.sample(16)
    assert not z_pi.is_inference()
    # The full loss, including the double backward of the gradient penalty, goes through
    disc.compute_loss(torch.randn(16, 6), z_pi).loss.backward()
    assert all(p.grad is not None and torch.isfinite(p.grad).all() for p in disc.parameters())


def test_storage_made_under_inference_mode_would_break_training():
    # The property the buffer protects: a tensor born under inference mode cannot enter autograd ...
    disc = Discriminator(6, hidden_dims=[8], eta=0.4, lambda_gp=10.0, c_amp=2.0)
    with torch.inference_mode():
        inference_storage = torch.randn(32, 6)
    with pytest.raises(RuntimeError, match="Inference tensors cannot be saved for backward"):
        disc.mlp(inference_storage[:16]).sum().backward()
    # ... nor be written outside inference mode
    with pytest.raises(RuntimeError, match="Inplace update to inference tensor"):
        inference_storage[0] = 1.0
    # ... which is why the buffer refuses to be allocated there
    with torch.inference_mode(), pytest.raises(RuntimeError, match="outside torch.inference_mode"):
        AMPReplayBuffer(8, 6)


def test_masked_insert_keeps_only_the_kept_rows_in_order():
    buffer = AMPReplayBuffer(4, 2)
    keep = torch.tensor([True, False, True, False, True])
    buffer.insert(rows(1, 2, 3, 4, 5), keep=keep)
    assert len(buffer) == 3
    torch.testing.assert_close(buffer.latest(3), rows(1, 3, 5))
    # nothing kept: nothing changes
    buffer.insert(rows(8, 9), keep=torch.tensor([False, False]))
    assert len(buffer) == 3
    torch.testing.assert_close(buffer.latest(3), rows(1, 3, 5))
    # more kept rows than capacity: only the newest kept ones survive, wrapping around the ring
    buffer.insert(rows(10, 11, 12, 13, 14, 15), keep=torch.tensor([True, True, False, True, True, True]))
    assert len(buffer) == 4
    torch.testing.assert_close(buffer.latest(4), rows(11, 13, 14, 15))
    assert set(buffer.sample(200)[:, 0].tolist()) == {11.0, 13.0, 14.0, 15.0}
    with pytest.raises(ValueError, match=r"keep mask must have shape \(2,\)"):
        buffer.insert(rows(1, 2), keep=torch.tensor([True]))


def test_all_dropped_buffer_is_empty():
    buffer = AMPReplayBuffer(4, 2)
    buffer.insert(rows(1, 2), keep=torch.tensor([False, False]))
    assert len(buffer) == 0
    with pytest.raises(RuntimeError, match="empty"):
        buffer.sample(1)
