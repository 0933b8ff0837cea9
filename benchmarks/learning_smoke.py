"""Learning smoke run on the CPU: does a change help a fresh policy learn, before a GPU window is spent on it?

    python -m benchmarks.learning_smoke --gaits pump push --minutes 6 --out-dir benchmarks/results/learning_smoke

Trains each gait with ``train.py`` (64 worlds, fixed seed, ``--max-minutes``) and reads its ``iterations.jsonl``:
per iteration the mean episode length [s], task and style reward per step, the KL of the first and the last
mini-batch, the learning-rate range and the action std. Writes ``<gait>.csv`` and one figure ``learning_smoke.png``
and prints, per gait, the mean episode length of the first and the last ``--window`` iterations. A benchmark, not
a test: a few CPU minutes are far too few steps to call a policy trained, but enough to see episodes grow.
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
}
"""CSV column → how to read it from one ``iterations.jsonl`` line."""


@dataclass
class Args:
    """CPU learning smoke run (module docstring)."""

    gaits: tuple[str, ...] = ("pump", "push")
    minutes: float = 6.0
    """Training wall clock per gait (train.py --max-minutes; start-up comes on top)."""
    num_envs: int = 64
    seed: int = 1
    window: int = 10
    """Iterations averaged at the start and at the end of the summary."""
    out_dir: Path = REPO_ROOT / "benchmarks" / "results" / "learning_smoke"
    train_args: tuple[str, ...] = field(default_factory=tuple)
    """Extra train.py arguments (e.g. ``--disc-learning-rate 1e-5``)."""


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


def summary(rows: list[dict], window: int) -> dict:
    """Mean episode length [s] of the first and last ``window`` iterations that report one, and their ratio."""
    lengths = [r["episode_length_s"] for r in rows if r["episode_length_s"] is not None]
    if not lengths:
        return {"iterations": len(rows), "first_s": float("nan"), "last_s": float("nan"), "ratio": float("nan")}
    first, last = float(np.mean(lengths[:window])), float(np.mean(lengths[-window:]))
    kl_last = [r["kl_last"] for r in rows[-window:] if r["kl_last"] is not None]
    return {"iterations": len(rows), "env_steps": rows[-1]["env_steps"], "first_s": first, "last_s": last,
            "ratio": last / first if first > 0 else float("nan"),
            "kl_last": float(np.mean(kl_last)) if kl_last else float("nan")}


def train(gait: str, args: Args, log_root: Path) -> Path:
    """Run one train.py process; return its run folder."""
    run = f"smoke_{gait}"
    cmd = [sys.executable, str(REPO_ROOT / "train.py"), "--gait", gait, "--num-envs", str(args.num_envs),
           "--seed", str(args.seed), "--max-iterations", "100000", "--max-minutes", str(args.minutes),
           "--run-name", run, "--log-root", str(log_root), "--save-interval", "100000", *args.train_args]
    print("[learning_smoke]", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True, cwd=REPO_ROOT)
    return log_root / gait / run


def write_figure(results: dict[str, list[dict]], path: Path) -> None:
    """Episode length, task/style reward and KL against env steps, one column per gait."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, len(results), figsize=(5.5 * len(results), 8), squeeze=False, sharex="col")
    for col, (gait, rows) in enumerate(results.items()):
        steps = np.array([r["env_steps"] for r in rows]) / 1e3

        def series(key, rows=rows):
            return np.array([np.nan if r[key] is None else r[key] for r in rows], dtype=float)

        axes[0, col].plot(steps, series("episode_length_s"))
        axes[0, col].set_ylabel("mean episode length [s]")
        axes[0, col].set_title(gait)
        axes[1, col].plot(steps, series("task_reward_per_step"), label="task")
        axes[1, col].plot(steps, series("style_reward_per_step"), label="style r_amp")
        axes[1, col].set_ylabel("reward per step")
        axes[1, col].legend()
        axes[2, col].semilogy(steps, np.maximum(series("kl_last"), 1e-6), label="KL, last mini-batch")
        axes[2, col].semilogy(steps, np.maximum(series("kl_first"), 1e-6), label="KL, first mini-batch")
        axes[2, col].set_ylabel("KL")
        axes[2, col].set_xlabel("env steps [k]")
        axes[2, col].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(args: Args) -> None:
    from newton_skate.kernels.math import DT_CONTROL
    from newton_skate.relay.handover import read_iterations

    args.out_dir.mkdir(parents=True, exist_ok=True)
    log_root = args.out_dir / "runs"
    results = {}
    for gait in args.gaits:
        run_dir = train(gait, args, log_root)
        rows = rows_from_iterations(read_iterations(run_dir), DT_CONTROL)
        with open(args.out_dir / f"{gait}.csv", "w", newline="") as file:
            writer = csv.DictWriter(file, fieldnames=list(COLUMNS))
            writer.writeheader()
            writer.writerows(rows)
        results[gait] = rows
        s = summary(rows, args.window)
        print(f"[learning_smoke] {gait}: {s['iterations']} iterations, {s.get('env_steps', 0)} env steps; episode "
              f"length first {args.window} it. {s['first_s']:.2f} s -> last {s['last_s']:.2f} s (x{s['ratio']:.2f});"
              f" KL at the end of an update {s['kl_last']:.4f}", flush=True)
    write_figure(results, args.out_dir / "learning_smoke.png")
    (args.out_dir / "summary.json").write_text(json.dumps({g: summary(r, args.window) for g, r in results.items()},
                                                          indent=1))


if __name__ == "__main__":
    main(tyro.cli(Args, prog="python -m benchmarks.learning_smoke"))
