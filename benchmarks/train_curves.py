"""Training curves from rsl-rl's console log: a CSV per run, one figure, and the key numbers at start and end.

    python -m benchmarks.train_curves --logs benchmarks/results/logs/h100_20261213_train_pump.log ... --out-dir DIR

rsl-rl prints one block per iteration (``Learning iteration i/N``, then ``key: value`` lines); this reads every
block into a row. The summary compares the mean of the first and the last ``--window`` iterations of: task reward,
r_amp, D(ref) − D(π), episode length and steps per second.
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tyro

ANSI = re.compile(r"\x1b\[[0-9;]*m")
ITERATION = re.compile(r"Learning iteration (\d+)/(\d+)")
FIELD = re.compile(r"^\s*([A-Za-z_/ .()-]+?):\s+(-?[0-9.]+(?:e[-+]?\d+)?)s?\s*$")
KEYS = {
    "task reward": "Reward/task_per_step",
    "r_amp": "AMP/style_reward_per_step",
    "D(ref)": "AMP/D_ref",
    "D(pi)": "AMP/D_policy",
    "episode length": "Mean episode length",
    "steps/s": "Steps per second",
    "total reward": "Mean reward",
}
"""Summary name → rsl-rl's console label."""
LEGACY_LABELS = {
    "Mean task_reward loss": "Reward/task_per_step",
    "Mean amp_reward loss": "AMP/style_reward_per_step",
    "Mean amp_d_ref loss": "AMP/D_ref",
    "Mean amp_d_pi loss": "AMP/D_policy",
}
"""Labels of logs written before the AMP statistics left rsl-rl's loss block → today's labels."""


@dataclass(kw_only=True)
class CurveArgs:
    """Parse rsl-rl console logs into curves."""

    logs: tuple[Path, ...]
    """rsl-rl console logs (one per run)."""
    out_dir: Path = Path("benchmarks/results")
    window: int = 10
    """Iterations averaged at the start and at the end for the summary."""


def parse_log(path: Path) -> list[dict[str, float]]:
    """Return one dict per logged iteration (``iteration`` plus every numeric ``label: value`` line)."""
    if not path.is_file():
        raise FileNotFoundError(f"training log {path} not found")
    rows: list[dict[str, float]] = []
    for line in ANSI.sub("", path.read_text(errors="replace")).splitlines():
        if match := ITERATION.search(line):
            rows.append({"iteration": float(match.group(1))})
        elif rows and (match := FIELD.match(line)):
            label = match.group(1).strip()
            rows[-1][LEGACY_LABELS.get(label, label)] = float(match.group(2))
    if not rows:
        raise ValueError(f"{path}: no 'Learning iteration' blocks (not an rsl-rl console log?)")
    return rows


def summarize(rows: list[dict[str, float]], window: int) -> dict[str, tuple[float, float]]:
    """Mean of the first and last ``window`` iterations for each summary key (D gap = D(ref) - D(pi))."""
    def mean(label: str, part: list[dict[str, float]]) -> float:
        values = [r[label] for r in part if label in r]
        return float(np.mean(values)) if values else float("nan")

    first, last = rows[:window], rows[-window:]
    out = {name: (mean(label, first), mean(label, last)) for name, label in KEYS.items()}
    out["D(ref) - D(pi)"] = (out["D(ref)"][0] - out["D(pi)"][0], out["D(ref)"][1] - out["D(pi)"][1])
    return out


def write_csv(rows: list[dict[str, float]], path: Path) -> None:
    """Write the rows with the union of their labels as columns."""
    columns = list(dict.fromkeys(key for row in rows for key in row))
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns)
        writer.writeheader()
        writer.writerows(rows)


def plot(runs: dict[str, list[dict[str, float]]], path: Path) -> None:
    """One panel per summary key, one line per run, against the iteration."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = ["task reward", "r_amp", "D(ref) - D(pi)", "episode length", "steps/s", "total reward"]
    fig, axes = plt.subplots(2, 3, figsize=(13, 6.5))
    for ax, name in zip(axes.flat, panels, strict=True):
        for run, rows in runs.items():
            it = [r["iteration"] for r in rows]
            if name == "D(ref) - D(pi)":
                values = [r.get(KEYS["D(ref)"], np.nan) - r.get(KEYS["D(pi)"], np.nan) for r in rows]
            else:
                values = [r.get(KEYS[name], np.nan) for r in rows]
            ax.plot(it, values, label=run)
        ax.set_title(name)
        ax.set_xlabel("iteration")
        ax.grid(alpha=0.3)
    axes.flat[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    """Parse every log, write CSVs and the figure, print the start → end summary."""
    args = tyro.cli(CurveArgs, args=argv, prog="python -m benchmarks.train_curves")
    args.out_dir.mkdir(parents=True, exist_ok=True)
    runs = {}
    for log in args.logs:
        rows = parse_log(log)
        runs[log.stem] = rows
        write_csv(rows, args.out_dir / f"{log.stem}_curves.csv")
        print(f"{log.stem}: {len(rows)} iterations")
        for name, (start, end) in summarize(rows, args.window).items():
            print(f"  {name:<16} {start:12.4g} -> {end:12.4g}")
    figure = args.out_dir / f"{'_'.join(runs)}_curves.png"
    plot(runs, figure)
    print(f"figure: {figure}")


if __name__ == "__main__":
    main()
