"""Which motion does a discriminator prefer? ``python -m newton_skate.analysis.style --gait push --policies A B``.

Each relay folder (or run checkpoint) holds a policy and the discriminator trained beside it. This probe rolls out
every policy from rest at a fixed forward command (the default crouch: ``env.reset.reference_fraction = 0``, training
physics) and scores the AMP windows of the second part of each rollout with every discriminator, as the style reward
``r_amp = c_amp (1 + tanh(eta D))`` per step (0 to 4). It also scores reference windows, and reports each rollout's
forward speed and the task reward per step, so that the style and task differences between two motions read side by
side: after the paper's mixing (Push 0.45 / 0.55) a style difference counts 0.45 / 0.55 of a task difference.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from newton_skate import REPO_ROOT


@dataclass(frozen=True)
class StyleScores:
    """The probe's result: one row per policy, one column per discriminator."""

    gait: str
    names: tuple[str, ...]
    """Name of each policy / discriminator (``names``, else the path as given)."""
    style: np.ndarray
    """Mean r_amp per step [policies, discriminators] over the scored steps."""
    reference_style: np.ndarray
    """Mean r_amp of reference windows under each discriminator [discriminators]."""
    forward_speed: np.ndarray
    """Mean heading-frame forward speed of each rollout over the scored steps [policies], m/s."""
    task_reward: np.ndarray
    """Mean task reward per step of each rollout over the scored steps (weights × dt, before the mixing) [policies]."""
    term_keys: tuple[str, ...]
    """The gait's task reward keys, the columns of ``task_terms``."""
    task_terms: np.ndarray
    """Mean weighted value per step of each task term (before the clip) [policies, terms]: which terms pay a motion."""


def _build(gait: str, path: Path, *, num_envs: int, seed: int):
    """(env, runner) of ``path``'s policy and discriminator on a training-config env of ``gait`` whose worlds all
    start from the default crouch (the gait's own config: a branch's stored ``--set`` overrides are not applied, so
    the task reward is the default task's; the style scores do not depend on them)."""
    from newton_skate.amp.runner_cfg import amp_runner_cfg, build_train_cfg
    from newton_skate.checkpoints.runner import ResumableRunner
    from newton_skate.cli import library_output_hidden
    from newton_skate.env.contract import policy_contract
    from newton_skate.env.skate_env import SkateEnv
    from newton_skate.motion.dataset import MotionDataset
    from newton_skate.tasks import GAITS

    cfg = GAITS[gait]()
    cfg.reset.reference_fraction = 0.0
    motion = MotionDataset(REPO_ROOT / cfg.amp.motion_file, device="cpu", seed=seed)
    env = SkateEnv(cfg, num_envs=num_envs, device="cpu", seed=seed, motion=motion)
    torch.manual_seed(seed)
    with library_output_hidden():  # rsl-rl prints both networks when it builds them
        runner = ResumableRunner(env, build_train_cfg(amp_runner_cfg(gait)), log_dir=None, device="cpu",
                                 contract=policy_contract(env))
    runner.load_checked(Path(path))
    return env, runner


def probe_style(gait: str, policies: list[str | Path], *, command: float = 0.5, seconds: float = 10.0,
                num_envs: int = 32, seed: int = 0, names: list[str] | None = None) -> StyleScores:
    """Roll out every policy of ``policies`` (relay folders or checkpoints of ``gait``) from rest at ``command`` m/s
    for ``seconds``; score the last two thirds of each rollout with every policy's discriminator (module docstring)."""
    if not policies:
        raise ValueError("probe_style needs at least one policy (a relay folder or a checkpoint)")
    from newton_skate.analysis.propulsion import forward_speed_w

    runs = [_build(gait, Path(p), num_envs=num_envs, seed=seed) for p in policies]
    discriminators = [runner.alg.discriminator.eval() for _, runner in runs]
    steps = max(int(round(seconds / runs[0][0].dt)), 3)
    style = np.zeros((len(runs), len(runs)))
    speed = np.zeros(len(runs))
    task = np.zeros(len(runs))
    keys = tuple(runs[0][0].term_keys)
    terms = np.zeros((len(runs), len(keys)))
    for row, (env, runner) in enumerate(runs):
        policy = runner.get_inference_policy(device="cpu")
        env.set_command((command, 0.0, 0.0))
        obs = env.reset()
        scores, speeds, rewards, term_rows = [[] for _ in discriminators], [], [], []
        for k in range(steps):
            with torch.inference_mode():
                obs, reward, _, _ = env.step(policy(obs))
            if k < steps // 3:  # the start from rest: the policy's motion, not its reset, is scored
                continue
            windows = obs["amp"].reshape(num_envs, -1).float()
            for column, discriminator in enumerate(discriminators):
                scores[column].append(discriminator.reward(windows).mean().item())
            speeds.append(float(forward_speed_w(env).mean()))
            rewards.append(float(reward.float().mean()))
            term_rows.append(env.buf.terms_out_t.mean(dim=0).cpu().numpy().copy())
        style[row] = [np.mean(v) for v in scores]
        speed[row], task[row] = np.mean(speeds), np.mean(rewards)
        terms[row] = np.mean(term_rows, axis=0)
    reference = runs[0][0].motion.sample_amp_windows(2048).float()
    reference_style = np.array([d.reward(reference).mean().item() for d in discriminators])
    for env, _ in runs:
        env.close()
    names = tuple(names) if names else tuple(str(p) for p in policies)
    return StyleScores(gait, names, style, reference_style, speed, task, keys, terms)


def format_scores(result: StyleScores) -> str:
    """A Markdown table: a row per policy (speed, task reward, r_amp under each discriminator), then the reference."""
    head = "| policy | forward speed [m/s] | task reward per step | " + " | ".join(
        f"r_amp under D of {n}" for n in result.names) + " |"
    rule = "|---" * (3 + len(result.names)) + "|"
    rows = [f"| {n} | {v:.3f} | {t:.4f} | " + " | ".join(f"{s:.3f}" for s in row) + " |"
            for n, v, t, row in zip(result.names, result.forward_speed, result.task_reward, result.style, strict=True)]
    rows.append("| reference windows | – | – | " + " | ".join(f"{s:.3f}" for s in result.reference_style) + " |")
    return "\n".join([head, rule, *rows])


def format_terms(result: StyleScores, min_abs: float = 1e-4) -> str:
    """A Markdown table of the task terms per step, a column per policy; terms below ``min_abs`` in every policy are
    left out."""
    head = "| task term per step | " + " | ".join(result.names) + " |"
    rule = "|---" * (1 + len(result.names)) + "|"
    rows = [f"| {key} | " + " | ".join(f"{v:+.4f}" for v in result.task_terms[:, k]) + " |"
            for k, key in enumerate(result.term_keys) if np.abs(result.task_terms[:, k]).max() >= min_abs]
    return "\n".join([head, rule, *rows])


def main(argv: list[str] | None = None) -> None:
    """Print the table for the given policies."""
    from newton_skate.tasks import GAITS

    parser = argparse.ArgumentParser(prog="python -m newton_skate.analysis.style", description=__doc__.split("\n")[0])
    parser.add_argument("--gait", choices=tuple(GAITS), required=True)
    parser.add_argument("--policies", nargs="+", required=True, help="relay folders or checkpoints of --gait")
    parser.add_argument("--names", nargs="+", default=None,
                        help="a short name per policy (default: the paths as given)")
    parser.add_argument("--command", type=float, default=0.5, help="forward command [m/s]")
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--num-envs", type=int, default=32)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--terms", action="store_true", help="also print each task term's value per step")
    args = parser.parse_args(argv)
    if args.names is not None and len(args.names) != len(args.policies):
        parser.error(f"--names gives {len(args.names)} names for {len(args.policies)} policies")
    torch.set_num_threads(1)
    result = probe_style(args.gait, args.policies, command=args.command, seconds=args.seconds,
                         num_envs=args.num_envs, seed=args.seed, names=args.names)
    print(format_scores(result), flush=True)
    if args.terms:
        print("\n" + format_terms(result), flush=True)


if __name__ == "__main__":
    from newton_skate.cli import run_main

    run_main(main)  # quiet Warp start-up (Warp 1.19 logs its module loads at INFO), one-line errors
