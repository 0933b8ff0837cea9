"""Can a fresh policy live? Three CPU probes of a gait's start states: ``python -m newton_skate.analysis.start_probes``.

Reference starts draw from the dataset's ``start_windows`` when it has them: the windows from which open-loop
tracking held the probe's 3 s in a physics pass (``--mark-start-windows``, ``mark_start_windows``), the way motion
libraries clean mocap with a tracker. The AMP windows (the style) keep every frame.

- ``zero_action``: every world starts from the gait's reference motion (as 80 % of training resets do) and gets a
  zero action, i.e. what a fresh actor's mean commands: the PD targets sit at the action centre. Reported: the
  fraction of worlds that fell within ``seconds``.
- ``open_loop``: the same reference starts, each step commanding the next reference frame's joint positions
  (perfect feed-forward, no feedback): can the physics hold what the dataset shows? Reported: the mean time up,
  capped at ``seconds``, and the fraction that stayed up the whole time.
- ``noise``: reset as in training (80 % reference starts), actions ~ N(0, std²) as the initial policy explores.
  Reported: the mean length of the first episode of each world (capped at ``seconds``).

Training's domain randomization and observation noise are on, as in a rollout. A world "falls" when its episode
ends before ``seconds`` (the episodes are 12 s / 20 s long, so every early end is a termination).
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import torch

from newton_skate import REPO_ROOT


@dataclass(frozen=True)
class StartProbe:
    """One probe's result (module docstring)."""

    gait: str
    probe: str
    worlds: int
    seconds: float
    fell: float
    """Fraction of worlds whose first episode ended before ``seconds``."""
    mean_up_seconds: float
    """Mean first-episode length, capped at ``seconds`` [s]."""


def make_probe_env(gait: str, *, num_envs: int, seed: int, reference_fraction: float, cfg=None,
                   all_windows: bool = False):
    """A ``SkateEnv`` of ``gait`` on the CPU with its motion dataset, its resets as ``cfg.reset`` (default: the
    gait's training config) except for ``reference_fraction`` (``all_windows``: uniform starts over every window at
    any speed, whatever ``cfg.reset`` says)."""
    from newton_skate.env.skate_env import SkateEnv
    from newton_skate.motion.dataset import MotionDataset
    from newton_skate.tasks import GAITS

    cfg = copy.deepcopy(cfg) if cfg is not None else GAITS[gait]()
    cfg.reset.reference_fraction = reference_fraction
    if all_windows:
        cfg.reset.start_windows = "all"
        cfg.reset.speed_tolerance = math.inf
    motion = MotionDataset(REPO_ROOT / cfg.amp.motion_file, device="cpu", seed=seed)
    return SkateEnv(cfg, num_envs=num_envs, device="cpu", seed=seed, motion=motion)


def action_for_targets(env, joint_pos23: torch.Tensor) -> torch.Tensor:
    """The action whose PD targets are ``joint_pos23`` [W, 23] (T1 order) on the controlled joints."""
    from newton_skate.env.skate_env import CONTROLLED_INDEX

    centre = torch.as_tensor(env.action_centre[CONTROLLED_INDEX], dtype=torch.float32)
    scale = torch.as_tensor(np.asarray(env.cfg.actions.action_scale), dtype=torch.float32)
    return (joint_pos23[:, CONTROLLED_INDEX] - centre) / scale


def _first_episode_seconds(env, steps: int, action_fn) -> np.ndarray:
    """Step ``steps`` times with ``action_fn(step)``; the first-episode length of each world, capped [s]."""
    up = np.full(env.num_envs, steps, dtype=np.int64)
    alive = np.ones(env.num_envs, dtype=bool)
    for k in range(steps):
        _, _, done, _ = env.step(action_fn(k))
        ended = done.cpu().numpy().astype(bool) & alive
        up[ended] = k + 1
        alive &= ~ended
        if not alive.any():
            break
    return up * env.dt


def probe_zero_action(gait: str, *, num_envs: int = 32, seconds: float = 2.0, seed: int = 0, cfg=None) -> StartProbe:
    """Reference starts under zero actions (module docstring)."""
    env = make_probe_env(gait, num_envs=num_envs, seed=seed, reference_fraction=1.0, cfg=cfg)
    steps = int(round(seconds / env.dt))
    zeros = torch.zeros(num_envs, env.num_actions)
    up = _first_episode_seconds(env, steps, lambda k: zeros)
    env.close()
    return StartProbe(gait, "zero_action", num_envs, seconds, float(np.mean(up < seconds - 1e-6)), float(up.mean()))


def probe_open_loop(gait: str, *, num_envs: int = 32, seconds: float = 3.0, seed: int = 0, cfg=None) -> StartProbe:
    """Reference starts tracking the reference frame by frame, open loop (module docstring)."""
    env = make_probe_env(gait, num_envs=num_envs, seed=seed, reference_fraction=1.0, cfg=cfg)
    up = _open_loop_seconds(env, seconds)
    env.close()
    return StartProbe(gait, "open_loop", num_envs, seconds, float(np.mean(up < seconds - 1e-6)), float(up.mean()))


def reference_start_frames(env) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """For a freshly reset env whose worlds all start from reference frames: each world's start frame [W], the last
    frame of its segment [W], and the dataset's joint positions [T, 23], for open-loop feed-forward."""
    motion = env.motion
    if abs(motion.fps * env.dt - 1.0) > 1e-6:
        raise ValueError(f"open-loop probe needs one reference frame per control step, got {motion.fps} fps")
    windows = torch.as_tensor(env._reference_window.numpy().astype(np.int64))
    start = motion.window_end.cpu()[windows]
    segments = motion.segment_ids.cpu()
    last = torch.tensor([int(torch.nonzero(segments == segments[f]).max()) for f in start.tolist()])
    return start, last, motion.states["joint_pos"].cpu()


def _open_loop_seconds(env, seconds: float) -> np.ndarray:
    """First-episode length [s] of each world of a freshly reset env tracking its reference start open loop."""
    start, last, joint_pos = reference_start_frames(env)

    def feed_forward(k: int) -> torch.Tensor:
        return action_for_targets(env, joint_pos[torch.minimum(start + k + 1, last)])

    return _first_episode_seconds(env, int(round(seconds / env.dt)), feed_forward)


def probe_noise(gait: str, *, action_std, num_envs: int = 32, seconds: float = 3.0, seed: int = 0,
                cfg=None, label: str | None = None) -> StartProbe:
    """Training resets under Gaussian exploration noise of ``action_std`` (a scalar or one value per action, in
    action units; module docstring)."""
    env = make_probe_env(gait, num_envs=num_envs, seed=seed, reference_fraction=0.8, cfg=cfg)
    generator = torch.Generator().manual_seed(seed)
    steps = int(round(seconds / env.dt))
    std = torch.as_tensor(action_std, dtype=torch.float32)
    up = _first_episode_seconds(
        env, steps, lambda k: std * torch.randn(num_envs, env.num_actions, generator=generator))
    env.close()
    label = label or (f"noise_{float(action_std):g}" if std.ndim == 0 else "noise_per_joint")
    return StartProbe(gait, label, num_envs, seconds, float(np.mean(up < seconds - 1e-6)), float(up.mean()))


def open_loop_survival(gait: str, *, num_envs: int = 512, seconds: float = 3.0, seed: int = 0, cfg=None,
                       motion_file: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The physics pass over a dataset: (window index [num_envs], seconds up [num_envs]) of open-loop tracking from
    reference starts drawn uniformly over all windows (any speed), in nominal physics (no domain randomization)."""
    from newton_skate.tasks import GAITS

    cfg = cfg or GAITS[gait](evaluation=True)
    if motion_file is not None:
        cfg.amp.motion_file = motion_file
    env = make_probe_env(gait, num_envs=num_envs, seed=seed, reference_fraction=1.0, cfg=cfg, all_windows=True)
    windows = env._reference_window.numpy().astype(np.int64)
    up = _open_loop_seconds(env, seconds)
    env.close()
    return windows, up


def trackable_windows(motion, probes: list[tuple[np.ndarray, np.ndarray]], *, seconds: float,
                      max_gap: int = 6) -> np.ndarray:
    """Window indices whose open-loop probes all held ``seconds``: every window takes the verdict of the probed
    windows of its segment within ``max_gap`` frames (frames 0.02 s apart behave alike); none that close: dropped.
    ``probes``: (window [n], seconds up [n]) pairs from ``open_loop_survival``."""
    ends = motion.window_end.cpu().numpy()
    segments = motion.segment_ids.cpu().numpy()[ends]
    windows = np.concatenate([w for w, _ in probes])
    held = np.concatenate([up for _, up in probes]) >= seconds - 1e-6
    keep = []
    for window in range(len(ends)):
        near = (segments[windows] == segments[window]) & (np.abs(ends[windows] - ends[window]) <= max_gap)
        if near.any() and held[near].all():
            keep.append(window)
    return np.asarray(keep, dtype=np.int32)


def write_start_windows(path, start_windows: np.ndarray, report: dict) -> None:
    """Store ``start_windows`` (and how they were chosen, ``start_windows_json``) in a dataset ``.npz``."""
    import json

    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files if k not in ("start_windows", "start_windows_json")}
    np.savez_compressed(path, **arrays, start_windows=start_windows.astype(np.int32),
                        start_windows_json=np.array(json.dumps(report)))


def mark_start_windows(gait: str, *, num_envs: int = 512, passes: int = 2, seconds: float = 3.0,
                       motion_file: str | None = None) -> dict:
    """Run the physics pass (``passes`` × ``num_envs`` open-loop starts) and write the dataset's start windows."""
    from newton_skate.motion.dataset import MotionDataset
    from newton_skate.tasks import GAITS

    path = REPO_ROOT / (motion_file or GAITS[gait]().amp.motion_file)
    probes = [open_loop_survival(gait, num_envs=num_envs, seconds=seconds, seed=seed, motion_file=str(path))
              for seed in range(passes)]
    motion = MotionDataset(path)
    keep = trackable_windows(motion, probes, seconds=seconds)
    speed = motion.window_forward_speed.numpy()
    report = {"rule": f"open-loop PD tracking from the window's state held {seconds} s in nominal physics "
                      "(every probe within 6 frames of the window)",
              "probes": int(sum(len(w) for w, _ in probes)), "windows": motion.num_windows,
              "start_windows": int(len(keep)),
              "probe_mean_up_s": float(np.mean(np.concatenate([u for _, u in probes]))),
              "start_speed_max": float(speed[keep].max()) if len(keep) else None, "seeds": list(range(passes))}
    write_start_windows(path, keep, report)
    return report


def noise_probe_std(gait: str, *, action_std: float | None = None,
                    std_fraction: float | None = None) -> float | list[float]:
    """The noise probe's std: ``action_std``, else ``std_fraction`` of each joint's range, else the actor's own."""
    import dataclasses as dc

    from newton_skate.amp.runner_cfg import amp_runner_cfg, initial_action_std
    from newton_skate.tasks import GAITS

    if action_std is not None:
        return action_std
    learner = amp_runner_cfg(gait)
    if std_fraction is not None:
        learner = dc.replace(learner, init_noise_std_range_fraction=std_fraction)
    std = initial_action_std(learner, GAITS[gait]().actions.action_scale)
    return std[0] if learner.init_noise_std_range_fraction is None else std


def main(argv: list[str] | None = None) -> None:
    """Print the three probes of one or more gaits, one line each."""
    from newton_skate.tasks import GAITS

    parser = argparse.ArgumentParser(prog="python -m newton_skate.analysis.start_probes",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--gait", choices=tuple(GAITS), nargs="+", default=list(GAITS))
    parser.add_argument("--num-envs", type=int, default=32)
    parser.add_argument("--probe", choices=("zero_action", "open_loop", "noise"), nargs="+",
                        default=["zero_action", "open_loop", "noise"])
    parser.add_argument("--action-std", type=float, default=None, help="noise probe std (default: the actor's initial)")
    parser.add_argument("--std-fraction", type=float, default=None,
                        help="noise probe std per joint as this fraction of the joint's range [rad] "
                             "(AMPRunnerCfg.init_noise_std_range_fraction)")
    parser.add_argument("--mark-start-windows", action="store_true",
                        help="run the physics pass instead and write the trackable start windows into the gaits' "
                             "datasets (~5 min per 512 worlds on one CPU core)")
    parser.add_argument("--passes", type=int, default=2, help="--mark-start-windows: passes of --num-envs starts")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    if args.mark_start_windows:
        for gait in args.gait:
            print(gait, mark_start_windows(gait, num_envs=args.num_envs, passes=args.passes), flush=True)
        return
    for gait in args.gait:
        for name in args.probe:
            if name == "zero_action":
                result = probe_zero_action(gait, num_envs=args.num_envs)
            elif name == "open_loop":
                result = probe_open_loop(gait, num_envs=args.num_envs)
            else:
                result = probe_noise(gait, action_std=noise_probe_std(gait, action_std=args.action_std,
                                                                       std_fraction=args.std_fraction),
                                     num_envs=args.num_envs)
            print(" ".join(f"{k}={v:.3f}" if isinstance(v, float) else f"{k}={v}"
                           for k, v in dataclasses.asdict(result).items()), flush=True)


if __name__ == "__main__":
    from newton_skate.cli import run_main

    run_main(main)  # quiet Warp start-up (Warp 1.19 logs its module loads at INFO), one-line errors
