"""GPU only: the whole env step replayed as one CUDA graph gives the same rollout as launching it step by step."""

from __future__ import annotations

import pytest
import torch
import warp as wp

from newton_skate.env.skate_env import SkateEnv
from newton_skate.motion.dataset import MotionDataset, default_dataset_path
from newton_skate.tasks import GAITS

pytestmark = pytest.mark.gpu


def _rollout(use_graph: bool, steps: int = 60):
    device = "cuda:0"
    dataset = MotionDataset(default_dataset_path("push"), device=device, seed=0)
    env = SkateEnv(GAITS["push"](), num_envs=64, device=device, seed=5, motion=dataset)
    env.use_cuda_graph = use_graph
    generator = torch.Generator(device=device).manual_seed(0)
    dones, rewards, amp, logs = [], [], [], []
    for _ in range(steps):
        actions = torch.rand((64, 21), generator=generator, device=device) * 2.0 - 1.0
        obs, reward, done, extras = env.step(actions)
        dones.append(done.clone())
        rewards.append(reward.clone())
        amp.append(extras["terminal_amp_obs"].clone())
        logs.append(torch.stack(list(extras["log"].values())))
    wp.synchronize()
    graph_used = env._graph is not None
    return torch.stack(dones), torch.stack(rewards), torch.stack(amp), torch.stack(logs), graph_used


def test_graph_replay_matches_eager_steps():
    eager = _rollout(False)
    graph = _rollout(True)
    assert graph[4] and not eager[4]
    # random actions make worlds fall and reset within 60 steps: resets, reference sampling and logging all ran
    assert eager[0].sum() > 0
    # float atomics (contact sums) make GPU runs differ in the last bits; chaotic falls amplify that, so compare
    # the first steps tightly and the whole rollout loosely
    torch.testing.assert_close(graph[1][:10], eager[1][:10], rtol=1e-3, atol=1e-4)
    torch.testing.assert_close(graph[2][:10], eager[2][:10], rtol=1e-3, atol=1e-4)
    assert (graph[0] == eager[0]).float().mean() > 0.95
    assert torch.isfinite(graph[3]).all() and torch.isfinite(graph[1]).all()
