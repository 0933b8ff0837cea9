"""The whole env step replayed as one CUDA graph gives the same rollout as launching it step by step (GPU).

GPU float atomics (the contact-force sums) add in a different order from run to run, so two GPU rollouts, graph or
not, differ in the last bits; a world that is falling amplifies that (the H100 run of 2026-12-15 saw 57 of 192,000
AMP values of the first 10 steps differ by up to 6.1e-3). The comparison is therefore: the first step tightly (both
start from the same reset), the next steps value by value with a bound scaled to each feature's magnitude plus a
bound on the fraction of values outside the tight tolerance, and the whole rollout through its done flags. A real
graph bug (a buffer not refreshed, a reset not replayed, a stale launch argument) moves many values far, and fails.
"""

from __future__ import annotations

import pytest
import torch
import warp as wp

TIGHT_RTOL, TIGHT_ATOL = 1e-3, 1e-4
MAX_LOOSE_FRACTION = 1e-3
"""Share of values allowed outside the tight tolerance after the first step (the H100 saw 3e-4)."""
SCALED_TOLERANCE = 2e-2
"""Any value may differ by at most this × its feature's magnitude (max |value| over worlds and steps, ≥ 1)."""


def assert_rollouts_match(actual: torch.Tensor, expected: torch.Tensor, name: str) -> None:
    """Compare ``[steps, worlds, features...]`` rollouts: step 0 tightly, later steps as the module docstring says."""
    assert actual.shape == expected.shape, (name, actual.shape, expected.shape)
    torch.testing.assert_close(actual[:1], expected[:1], rtol=TIGHT_RTOL, atol=TIGHT_ATOL, msg=f"{name}, step 0")
    later_a, later_e = actual[1:].double(), expected[1:].double()
    diff = (later_a - later_e).abs()
    tight = diff <= TIGHT_ATOL + TIGHT_RTOL * later_e.abs()
    loose_fraction = 1.0 - tight.double().mean().item()
    assert loose_fraction <= MAX_LOOSE_FRACTION, f"{name}: {loose_fraction:.2e} of values outside the tight tolerance"
    scale = later_e.abs().flatten(0, 1).amax(dim=0).clamp_min(1.0)  # per feature
    worst = (diff / scale).max().item()
    assert worst <= SCALED_TOLERANCE, f"{name}: a value differs by {worst:.3g} of its feature's magnitude"


def test_rollout_comparison_tolerates_atomic_noise_and_catches_real_differences():
    generator = torch.Generator().manual_seed(0)
    expected = torch.randn((10, 64, 300), generator=generator) * 3.0
    noisy = expected.clone()
    flat = noisy[1:].view(-1)
    picked = torch.randperm(flat.numel(), generator=generator)[:57]  # the H100's case: 57 values, up to 6.1e-3
    flat[picked] += 6.1e-3 * (2 * torch.rand(57, generator=generator) - 1)
    assert_rollouts_match(noisy, expected, "atomic noise")

    stale = expected.clone()
    stale[5:, :8] = expected[4:5, :8]  # 8 worlds stop updating after step 4, as with a buffer not refreshed
    with pytest.raises(AssertionError):
        assert_rollouts_match(stale, expected, "stale worlds")
    shifted = expected.clone()
    shifted[0] += 1e-2  # the first step must match tightly
    with pytest.raises(AssertionError):
        assert_rollouts_match(shifted, expected, "first step")
    one_far = expected.clone()
    one_far[3, 0, 0] += 0.5 * expected[1:, :, 0].abs().max().clamp_min(1.0)  # one value far off its feature's scale
    with pytest.raises(AssertionError):
        assert_rollouts_match(one_far, expected, "one far value")


def _rollout(use_graph: bool, steps: int = 60):
    from newton_skate.env.skate_env import SkateEnv
    from newton_skate.motion.dataset import MotionDataset, default_dataset_path
    from newton_skate.tasks import GAITS

    device = "cuda:0"
    dataset = MotionDataset(default_dataset_path("push"), device=device, seed=0)
    env = SkateEnv(GAITS["push"](), num_envs=64, device=device, seed=5, motion=dataset)
    env.use_cuda_graph = use_graph
    generator = torch.Generator(device=device).manual_seed(0)
    dones, rewards, amp, policy, logs = [], [], [], [], []
    for _ in range(steps):
        actions = torch.rand((64, 21), generator=generator, device=device) * 2.0 - 1.0
        obs, reward, done, extras = env.step(actions)
        dones.append(done.clone())
        rewards.append(reward.clone())
        amp.append(extras["terminal_amp_obs"].clone())
        policy.append(obs["policy"].clone())
        logs.append(torch.stack(list(extras["log"].values())))
    wp.synchronize()
    graph_used = env._graph is not None
    return {"done": torch.stack(dones), "reward": torch.stack(rewards), "amp": torch.stack(amp),
            "policy": torch.stack(policy), "log": torch.stack(logs), "graph_used": graph_used}


@pytest.mark.gpu
def test_graph_replay_matches_eager_steps():
    eager = _rollout(False)
    graph = _rollout(True)
    assert graph["graph_used"] and not eager["graph_used"]
    # random actions make worlds fall and reset within 60 steps: resets, reference sampling and logging all ran
    assert eager["done"].sum() > 0
    for name in ("reward", "amp"):
        assert_rollouts_match(graph[name][:10], eager[name][:10], name)
    # whole rollout: the same worlds end their episodes at (nearly) the same steps
    assert (graph["done"] == eager["done"]).float().mean() > 0.95
    assert torch.isfinite(graph["log"]).all() and torch.isfinite(graph["reward"]).all()
