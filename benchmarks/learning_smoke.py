"""Learning gate on the CPU: does the policy learn, or does a filling episode buffer only look like it?

    python -m benchmarks.learning_smoke --gaits pump push --minutes 6

Per gait, two ``train.py`` processes side by side with the same seed and worlds (64, ``--max-minutes``): the
**trained** run and a **frozen** control whose policy never changes (``ppo.learning_rate=0``, fixed schedule; the
env, resets, discriminator and normalizers run as in training). rsl-rl's episode-length buffer fills over the first
~15 iterations in both (``init_at_random_ep_len``), so a first-vs-last comparison reads the fill as learning (the
2026-12-16 smoke did). The verdict compares the two runs over the same late iterations and judges the slope after
the fill: per run the mean of iterations ``settle``..``settle + window - 1`` and of the last ``window``; the trained
run *learns* when its last-window episode length exceeds the frozen run's by ``margin`` (relative) while the frozen
run stays within it of its own settled value, and the report lists the motion signals beside it (move-phase
forward speed and tracking, forward distance per episode: a standing robot lives long but does not move). The
untrained baseline, the first-episode length under the initial noise (``analysis.start_probes --probe noise``), is
printed beside them when ``--baseline`` is on.

Writes ``<gait>_trained.csv``, ``<gait>_frozen.csv``, ``learning_smoke.png`` and ``summary.json``. A benchmark, not
a test: a few CPU minutes are far too few steps to train a skater; what they can show is which run is which.
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import tyro

from newton_skate import REPO_ROOT
from newton_skate.tasks import GAIT_NAMES

COLUMNS = {
    "iteration": lambda it: it["iteration"],
    "env_steps": None,  # cumulative, filled in below
    "elapsed_s": lambda it: it.get("elapsed_s"),
    "episode_length_s": lambda it: it.get("mean_episode_length_steps"),  # × dt below
    "task_reward_per_step": lambda it: it.get("episode", {}).get("Reward/task_per_step"),
    "task_unclipped_per_step": lambda it: it.get("episode", {}).get("Reward/task_unclipped_per_step"),
    "style_reward_per_step": lambda it: it.get("episode", {}).get("AMP/style_reward_per_step"),
    "d_gap": lambda it: it.get("episode", {}).get("AMP/D_gap"),
    "kl_first": lambda it: it.get("episode", {}).get("PPO/kl_first"),
    "kl_last": lambda it: it.get("episode", {}).get("PPO/kl_last"),
    "lr_min": lambda it: it.get("episode", {}).get("PPO/lr_min"),
    "lr_max": lambda it: it.get("episode", {}).get("PPO/lr_max"),
    "action_std": lambda it: it.get("action_std"),
    "value_loss": lambda it: it.get("losses", {}).get("value"),
    "move_forward_speed": lambda it: it.get("episode", {}).get("Motion/move_forward_speed"),
    "move_speed_ratio": lambda it: it.get("episode", {}).get("Motion/move_speed_ratio"),
    "move_tracking": lambda it: it.get("episode", {}).get("Motion/move_tracking"),
    "episode_forward_distance": lambda it: it.get("episode", {}).get("Motion/episode_forward_distance"),
    "rest_start_move_speed_ratio": lambda it: it.get("episode", {}).get("Motion/rest_start_move_speed_ratio"),
    "rest_start_episode_forward_distance":
        lambda it: it.get("episode", {}).get("Motion/rest_start_episode_forward_distance"),
    "move_speed_command_slope": lambda it: it.get("episode", {}).get("Motion/move_speed_command_slope"),
    "low_command_speed_ratio": lambda it: it.get("episode", {}).get("Motion/low_command_speed_ratio"),
}
"""CSV column → how to read it from one ``iterations.jsonl`` line."""


FROZEN_ARGS = ("--set", "ppo.learning_rate=0", "--set", "ppo.schedule=fixed")
"""train.py arguments of the frozen control: Adam steps of size 0, no adaptive schedule to raise them."""
SIGNALS = ("episode_length_s", "move_forward_speed", "move_speed_ratio", "move_tracking", "episode_forward_distance",
           "rest_start_move_speed_ratio", "rest_start_episode_forward_distance",
           "move_speed_command_slope", "low_command_speed_ratio", "task_reward_per_step", "style_reward_per_step",
           "value_loss", "kl_last")
"""Columns the summary averages over the settled and the last window."""


@dataclass
class Args:
    """CPU learning gate (module docstring)."""

    gaits: tuple[str, ...] = GAIT_NAMES
    """Gaits to train (default: every registered one)."""
    minutes: float = 6.0
    """Training wall clock per run (train.py --max-minutes; start-up comes on top). Both runs of a gait share the
    machine, so they see the same load."""
    num_envs: int = 64
    seed: int = 1
    settle: int = 15
    """First iteration after the episode-length fill transient."""
    window: int = 10
    """Iterations averaged from ``settle`` and at the end."""
    margin: float = 0.1
    """Relative lead (and extra growth since the settled window) of the trained run's episode length over the
    frozen run's that reads as learning."""
    baseline: bool = False
    """Also run the untrained-baseline noise probe (32 worlds, 3 s) per gait."""
    report_only: bool = False
    """Train nothing: re-read ``<out-dir>/<gait>_{trained,frozen}.csv`` and rewrite the summary and the figure."""
    out_dir: Path = REPO_ROOT / "benchmarks" / "results" / "learning_smoke"
    train_args: tuple[str, ...] = field(default_factory=tuple)
    """Extra train.py arguments for both runs (e.g. ``--set ppo.learning_rate=3e-4``)."""


def rows_from_iterations(lines: list[dict], control_dt: float) -> list[dict]:
    """One CSV row per ``iterations.jsonl`` line (``COLUMNS``); episode length in seconds, env steps cumulative."""
    rows, steps = [], 0
    for line in lines:
        steps += int(line["env_steps"])
        row = {name: (get(line) if get is not None else None) for name, get in COLUMNS.items()}
        row["env_steps"] = steps
        if row["episode_length_s"] is not None:
            row["episode_length_s"] *= control_dt
        rows.append(row)
    return rows


def window_means(rows: list[dict], start: int, stop: int | None) -> dict[str, float]:
    """Mean of each of ``SIGNALS`` over ``rows[start:stop]`` (NaN where none logged it)."""
    part = rows[start:stop]
    means = {}
    for key in SIGNALS:
        values = [r[key] for r in part if r.get(key) is not None and np.isfinite(r[key])]
        means[key] = float(np.mean(values)) if values else float("nan")
    return means


MIN_WINDOW = 5
"""A run shorter than ``settle + 2 * window`` is judged on windows of half what is left after ``settle``, down to
this many iterations."""


def summary(rows: list[dict], *, settle: int, window: int) -> dict:
    """The settled window (from ``settle``) and the last ``window`` iterations of one run (shorter windows for a
    short run, see ``MIN_WINDOW``)."""
    window = min(window, (len(rows) - settle) // 2)
    if window < MIN_WINDOW:
        return {"iterations": len(rows), "too_short": True}
    return {"iterations": len(rows), "env_steps": rows[-1]["env_steps"], "window": window,
            "settled": window_means(rows, settle, settle + window), "last": window_means(rows, -window, None)}


def verdict(trained: dict, frozen: dict, margin: float) -> str:
    """What the two runs' summaries say (module docstring): "learns" when the trained run's last-window episode
    length leads the frozen control's by ``margin`` and grew by ``margin`` more than the control's did since the
    settled window (the fill goes on in both); "does not learn" when the two end within ``margin`` of each other;
    else "undecided". A lead in episode length is survival; whether it moves is in the motion columns beside it."""
    if trained.get("too_short") or frozen.get("too_short"):
        return "too short"
    ours, control = trained["last"]["episode_length_s"], frozen["last"]["episode_length_s"]
    growth = ours / trained["settled"]["episode_length_s"] - control / frozen["settled"]["episode_length_s"]
    if ours >= (1.0 + margin) * control and growth >= margin:
        speed, speed_control = trained["last"]["move_forward_speed"], frozen["last"]["move_forward_speed"]
        moving = "and moves faster" if speed >= (1.0 + margin) * speed_control else "but does not move faster"
        return f"learns (lives {ours / control:.2f}x the frozen control's episodes, {moving}: " \
               f"{speed:.3f} vs {speed_control:.3f} m/s in the move phase)"
    if abs(ours / control - 1.0) < margin:
        return "does not learn (trained and frozen end within the margin)"
    return "undecided"


def train(gait: str, args: Args, log_root: Path, arm: str) -> subprocess.Popen:
    """Start one train.py process (``arm``: trained or frozen); return it (its run folder is
    ``log_root/<gait>/smoke_<gait>_<arm>``)."""
    run = f"smoke_{gait}_{arm}"
    cmd = [sys.executable, str(REPO_ROOT / "train.py"), "--gait", gait, "--num-envs", str(args.num_envs),
           "--seed", str(args.seed), "--max-iterations", "100000", "--max-minutes", str(args.minutes),
           "--run-name", run, "--log-root", str(log_root), "--save-interval", "100000", "--overwrite",
           *args.train_args, *(FROZEN_ARGS if arm == "frozen" else ())]
    print("[learning_smoke]", " ".join(cmd), flush=True)
    return subprocess.Popen(cmd, cwd=REPO_ROOT)


PANELS = (("episode_length_s", "mean episode length [s]"), ("move_forward_speed", "move-phase forward speed [m/s]"),
          ("rest_start_move_speed_ratio", "speed / command, rest starts"),
          ("move_tracking", "move-phase tracking phi"), ("style_reward_per_step", "style r_amp per step"))
"""(column, axis label) of the figure's rows."""
ARM_COLOURS = {"trained": "C0", "frozen": "C7"}


def write_figure(results: dict[str, dict[str, list[dict]]], path: Path, baselines: dict[str, float] | None = None,
                 panels: tuple[tuple[str, str], ...] = PANELS) -> None:
    """Curves against iterations, one column per gait, one line per run (``results[gait][run] = rows``): the
    trained run beside the frozen one here, the arms of an A/B in ``benchmarks.ab_report``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    baselines = baselines or {}
    fig, axes = plt.subplots(len(panels), len(results), figsize=(5.5 * len(results), 2.6 * len(panels)),
                             squeeze=False, sharex="col")
    for col, (gait, arms) in enumerate(results.items()):
        for arm, rows in arms.items():
            its = np.array([r["iteration"] for r in rows])
            for row_index, (key, label) in enumerate(panels):
                values = np.array([np.nan if r.get(key) is None else r[key] for r in rows], dtype=float)
                axes[row_index, col].plot(its, values, label=arm, color=ARM_COLOURS.get(arm))
                axes[row_index, col].set_ylabel(label)
        if gait in baselines:
            axes[0, col].axhline(baselines[gait], color="C3", ls="--", lw=1, label="untrained, first episode")
        axes[0, col].set_title(gait)
        axes[0, col].legend(fontsize=8)
        axes[-1, col].set_xlabel("iteration")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(args: Args) -> None:
    from newton_skate.amp.iteration_log import read_iterations

    args.out_dir.mkdir(parents=True, exist_ok=True)
    log_root = args.out_dir / "runs"
    results, summaries, baselines = {}, {}, {}
    previous = {}
    if args.report_only and (args.out_dir / "summary.json").is_file():
        previous = json.loads((args.out_dir / "summary.json").read_text())
    for gait in args.gaits:
        arms = ("trained", "frozen")
        if not args.report_only:
            processes = {arm: train(gait, args, log_root, arm) for arm in arms}
            for arm, process in processes.items():
                if process.wait() != 0:
                    raise SystemExit(f"[learning_smoke] the {gait} {arm} run failed (exit {process.returncode})")
        control_dt = _control_dt()
        results[gait], summaries[gait] = {}, {}
        for arm in arms:
            if args.report_only:
                rows = read_csv_rows(args.out_dir / f"{gait}_{arm}.csv")
            else:
                rows = rows_from_iterations(read_iterations(log_root / gait / f"smoke_{gait}_{arm}"), control_dt)
                with open(args.out_dir / f"{gait}_{arm}.csv", "w", newline="") as file:
                    writer = csv.DictWriter(file, fieldnames=list(COLUMNS))
                    writer.writeheader()
                    writer.writerows(rows)
            results[gait][arm] = rows
            summaries[gait][arm] = summary(rows, settle=args.settle, window=args.window)
        summaries[gait]["verdict"] = verdict(summaries[gait]["trained"], summaries[gait]["frozen"], args.margin)
        if "untrained_first_episode_s" in previous.get(gait, {}):
            baselines[gait] = summaries[gait]["untrained_first_episode_s"] = previous[gait]["untrained_first_episode_s"]
        if args.baseline and not args.report_only:
            from newton_skate.analysis.start_probes import noise_probe_std, probe_noise

            probe = probe_noise(gait, action_std=noise_probe_std(gait), num_envs=32)
            baselines[gait] = probe.mean_up_seconds
            summaries[gait]["untrained_first_episode_s"] = probe.mean_up_seconds
        print(format_summary(gait, summaries[gait], args), flush=True)
    write_figure(results, args.out_dir / "learning_smoke.png", baselines)
    (args.out_dir / "summary.json").write_text(json.dumps(summaries, indent=1))


def read_csv_rows(path: Path) -> list[dict]:
    """Rows written by ``main`` back as numbers (None where empty)."""
    with open(path, newline="") as file:
        return [{k: (None if v in ("", "None") else float(v)) for k, v in row.items()} for row in csv.DictReader(file)]


def _control_dt() -> float:
    from newton_skate.sim.config import SimConfig

    return SimConfig(num_worlds=1).control_dt


def format_summary(gait: str, result: dict, args: Args) -> str:
    """A few lines per gait: settled and last window of each run, and the verdict."""
    lines = [f"[learning_smoke] {gait}: {result['verdict']}"]
    for arm in ("trained", "frozen"):
        s = result[arm]
        if s.get("too_short"):
            lines.append(f"  {arm}: only {s['iterations']} iterations")
            continue
        parts = []
        for key, fmt in (("episode_length_s", "{:.2f} s"), ("move_forward_speed", "{:.3f} m/s"),
                         ("move_tracking", "phi {:.3f}"), ("episode_forward_distance", "{:.2f} m")):
            parts.append(f"{key} {fmt.format(s['settled'][key])} -> {fmt.format(s['last'][key])}")
        window = s["window"]
        lines.append(f"  {arm} ({s['iterations']} it., it. {args.settle}-{args.settle + window - 1} -> last "
                     f"{window}): " + "; ".join(parts))
    if "untrained_first_episode_s" in result:
        lines.append(f"  untrained policy, first episode under the initial noise: "
                     f"{result['untrained_first_episode_s']:.2f} s")
    return "\n".join(lines)


if __name__ == "__main__":
    main(tyro.cli(Args, prog="python -m benchmarks.learning_smoke"))
