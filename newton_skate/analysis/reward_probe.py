"""Per-step reward of a gait under a fixed action law: ``python -m newton_skate.analysis.reward_probe --gait push``.

What a fresh training run pays per step before the policy has learned anything: worlds stepped with zero actions
(the PD crouch) or with Gaussian actions of the actor's initial noise std, reset as in training (80 % from the
reference motion). Reported per control step, averaged over every world and step (a world that falls is reset
and keeps counting, as in a rollout):

- ``task_unclipped``: Σ_k dt w_k term_k, what the paper's table pays;
- ``task``: the same after the env's only-positive clip (what PPO sees as the task part);
- ``style``: r_amp = c_amp (1 + tanh(η D)) of a freshly initialised discriminator (its normalizer fitted to the
  reference windows), i.e. the style reward at iteration 0;
- ``mixed``: w_task task + w_amp style, the PPO reward of the paper's mixing;
- ``episode_seconds``: mean length of the episodes that ended.

docs/rewards.md quotes the numbers of the shipped configs.
"""

from __future__ import annotations

import argparse
import dataclasses
from dataclasses import dataclass

import torch

from newton_skate import REPO_ROOT


@dataclass(frozen=True)
class RewardProbe:
    """Mean per-step rewards of one probe run (module docstring)."""

    gait: str
    action_std: float
    task_unclipped: float
    task: float
    style: float
    mixed: float
    episode_seconds: float


def probe_rewards(
    gait: str,
    *,
    action_stds: tuple[float, ...],
    num_envs: int = 16,
    steps: int = 50,
    seed: int = 0,
    device: str = "cpu",
    only_positive_rewards: bool | None = None,
) -> list[RewardProbe]:
    """For each std, step ``num_envs`` worlds of ``gait`` for ``steps`` control steps with a ~ N(0, std²) (0: zero
    action), from a fresh reset of one env. ``only_positive_rewards`` overrides the gait config's clip."""
    from newton_skate.amp.discriminator import Discriminator
    from newton_skate.env.skate_env import SkateEnv
    from newton_skate.motion.dataset import MotionDataset
    from newton_skate.tasks import GAITS

    cfg = GAITS[gait]()
    if only_positive_rewards is not None:
        cfg.only_positive_rewards = only_positive_rewards
    torch.manual_seed(seed)
    motion = MotionDataset(REPO_ROOT / cfg.amp.motion_file, device=device, seed=seed)
    env = SkateEnv(cfg, num_envs=num_envs, device=device, seed=seed, motion=motion)
    generator = torch.Generator(device=env.device).manual_seed(seed)
    disc = Discriminator(
        env.buf.amp_obs_t.shape[-1], eta=cfg.amp.eta, lambda_gp=cfg.amp.lambda_gp, c_amp=cfg.amp.c_amp
    ).to(env.device)
    disc.update_normalization(motion.amp_windows.to(env.device))
    disc.eval()

    results = [_probe(env, disc, cfg, std, steps, generator) for std in action_stds]
    env.close()
    return results


def _probe(env, disc, cfg, action_std: float, steps: int, generator: torch.Generator) -> RewardProbe:
    env.reset()
    num_envs = env.num_envs
    sums = dict(task_unclipped=0.0, task=0.0, style=0.0)
    ended_seconds, ended = 0.0, 0
    for _ in range(steps):
        length_before = env.episode_length_buf.clone()
        actions = action_std * torch.randn(num_envs, env.num_actions, generator=generator, device=env.device)
        _, reward, done, extras = env.step(actions)
        style = disc.reward(extras["terminal_amp_obs"].reshape(num_envs, -1))
        sums["task_unclipped"] += extras["task_reward_unclipped"].mean().item()
        sums["task"] += reward.mean().item()
        sums["style"] += style.mean().item()
        ending = done.bool()
        ended_seconds += float(((length_before[ending] + 1) * env.dt).sum().item())
        ended += int(ending.sum().item())
    means = {k: v / steps for k, v in sums.items()}
    mixed = cfg.amp.task_reward_weight * means["task"] + cfg.amp.amp_reward_weight * means["style"]
    seconds = ended_seconds / ended if ended else steps * env.dt  # nobody fell: at least the probe's length
    return RewardProbe(gait=cfg.gait, action_std=action_std, mixed=mixed, episode_seconds=seconds, **means)


def main(argv: list[str] | None = None) -> None:
    """Print the probe for zero actions and for the initial exploration noise."""
    from newton_skate.amp.runner_cfg import amp_runner_cfg
    from newton_skate.tasks import GAITS

    parser = argparse.ArgumentParser(prog="python -m newton_skate.analysis.reward_probe",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--gait", choices=tuple(GAITS), required=True)
    parser.add_argument("--num-envs", type=int, default=32)
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--action-std", type=float, nargs="*", default=None,
                        help="action noise stds to probe (default: 0 and the actor's initial std)")
    args = parser.parse_args(argv)
    stds = args.action_std if args.action_std else [0.0, amp_runner_cfg(args.gait).init_noise_std]
    for result in probe_rewards(args.gait, action_stds=tuple(stds), num_envs=args.num_envs, steps=args.steps):
        print(" ".join(f"{k}={v:.4f}" if isinstance(v, float) else f"{k}={v}"
                       for k, v in dataclasses.asdict(result).items()), flush=True)


if __name__ == "__main__":
    from newton_skate.cli import run_main

    run_main(main)  # quiet Warp start-up (Warp 1.19 logs its module loads at INFO), one-line errors
