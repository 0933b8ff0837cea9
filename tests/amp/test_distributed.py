"""``train.py --distributed`` on CPU: 2 processes (gloo), each with its own worlds, stay bit-identical."""

from __future__ import annotations

import os
import socket
from pathlib import Path

import pytest
import torch
import torch.multiprocessing as mp


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _rank_main(rank: int, world_size: int, port: int, out: str) -> None:
    os.environ.update(
        WORLD_SIZE=str(world_size), RANK=str(rank), LOCAL_RANK=str(rank), MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port)
    )
    import warp as wp

    wp.config.quiet = True
    from newton_skate.training.train import TrainArgs, build_run

    args = TrainArgs(
        gait="pump",
        num_envs=4,
        max_iterations=2,
        num_steps_per_env=4,
        device="cpu",
        log_root=Path(out),
        run_name="dist",
        seed=3,
        distributed=True,
    )
    env, runner, _, _, learner = build_run(args)
    runner.learn(learner.max_iterations)
    alg = runner.alg
    state = {f"actor.{k}": v for k, v in alg.actor.state_dict().items()}
    state |= {f"critic.{k}": v for k, v in alg.critic.state_dict().items()}
    state |= {f"disc.{k}": v for k, v in alg.discriminator.state_dict().items()}
    state["env_first_obs"] = env.get_observations()["policy"][0].clone()
    torch.save(state, Path(out) / f"rank{rank}.pt")
    torch.distributed.destroy_process_group()


@pytest.mark.slow
def test_two_cpu_ranks_keep_actor_critic_and_discriminator_identical(tmp_path):
    mp.spawn(_rank_main, args=(2, _free_port(), str(tmp_path)), nprocs=2, join=True)
    rank0 = torch.load(tmp_path / "rank0.pt", weights_only=False)
    rank1 = torch.load(tmp_path / "rank1.pt", weights_only=False)
    # the ranks saw different worlds (seeds offset per rank) ...
    assert not torch.equal(rank0.pop("env_first_obs"), rank1.pop("env_first_obs"))
    # ... yet every parameter, normalizer statistic included, is identical after two updates
    assert rank0.keys() == rank1.keys() and any(k.startswith("disc.") for k in rank0)
    for key in rank0:
        torch.testing.assert_close(rank0[key], rank1[key], rtol=0, atol=0, msg=key)
    assert (tmp_path / "pump" / "dist" / "model_1.pt").exists()  # rank 0 alone writes checkpoints
