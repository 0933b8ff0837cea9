"""Benchmark output: CSV rows, the figure next to the paper's Isaac Lab numbers, and the target verdict.

The paper reports Isaac Lab training throughput for 1, 3, 9 and 15 wheel slices (``PAPER_STEPS_PER_S``); it does
not say at how many worlds, so our curve is drawn at one chosen world count (``--figure-worlds``, 4096 by default).
Relative cost vs 1 slice is ``rate(1 slice) / rate(N slices)`` at that world count.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

from benchmarks.common import COLUMNS, BenchmarkRow, is_finite_rate

PAPER_STEPS_PER_S = {1: 2.91e4, 3: 1.49e4, 9: 7.13e3, 15: 3.97e3}
"""Isaac Lab env-steps/s of the paper, by slices per wheel."""

TARGET_TRAIN_STEPS_PER_S = 500_000.0
"""Training env-steps/s at 9 slices (issue 28 target; issue 15's was 250k)."""
TARGET_BARE_STEPS_PER_S = 900_000.0
"""Bare physics of the skater, env-steps/s at 9 slices (issue 28 target, at 16384 worlds)."""
TARGET_ENV_OVER_BARE = 0.85
"""Env-only rate / bare-physics rate at 9 slices, same world count (issue 28 target; issue 15 asked 500k env-only)."""
TARGET_COST_RATIO = 1.5
"""Upper bound on cost(15 slices) / cost(1 slice) (issue target)."""


def append_csv_row(row: BenchmarkRow, path: Path) -> None:
    """Append one row to ``path``, writing the header first when the file is new (a killed sweep keeps its rows)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    new = not path.exists() or path.stat().st_size == 0
    with path.open("a", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=COLUMNS)
        if new:
            writer.writeheader()
        writer.writerow(dataclasses.asdict(row))


def read_csv(path: Path) -> list[BenchmarkRow]:
    """Read rows written by ``append_csv_row``."""
    types = {f.name: f.type for f in dataclasses.fields(BenchmarkRow)}
    with path.open(newline="") as handle:
        rows = []
        for record in csv.DictReader(handle):
            values = {}
            for key, text in record.items():
                kind = types[key]
                values[key] = float(text) if kind == "float" else int(text) if kind == "int" else text
            rows.append(BenchmarkRow(**values))
    return rows


def _ok(rows: list[BenchmarkRow]) -> list[BenchmarkRow]:
    return [r for r in rows if r.status == "ok"]


def _env_defaults(rows: list[BenchmarkRow]) -> list[BenchmarkRow]:
    """Our env's rows with the default options: the ones the figure's top row and the verdict read."""
    return [r for r in _ok(rows) if r.kind == "env" and not r.options]


def pick_worlds(rows: list[BenchmarkRow], preferred: int) -> int | None:
    """Return ``preferred`` if some ``slices:N`` row succeeded there, else the largest such world count."""
    counts = sorted({r.num_worlds for r in _env_defaults(rows) if math.isfinite(r.slices)})
    if not counts:
        return None
    return preferred if preferred in counts else counts[-1]


def _rates_by_slices(rows: list[BenchmarkRow], num_worlds: int, field: str) -> dict[int, float]:
    """``{slices: rate}`` for ``slices:N`` rows at ``num_worlds`` with a finite ``field``."""
    return {
        int(r.slices): getattr(r, field) for r in _env_defaults(rows)
        if r.num_worlds == num_worlds and math.isfinite(r.slices) and is_finite_rate(getattr(r, field))
    }


def plot_throughput(rows: list[BenchmarkRow], path: Path, *, num_worlds: int) -> Path | None:
    """Save the two-panel PNG (rate vs slices, log y; relative cost vs 1 slice); None when nothing to plot."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    worlds = pick_worlds(rows, num_worlds)
    if worlds is None:
        return None
    series = {
        f"ours, env only ({worlds} worlds)": ("env_steps_per_s", "o-", "tab:blue"),
        f"ours, training ({worlds} worlds)": ("train_env_steps_per_s", "s-", "tab:orange"),
    }
    # bottom row (rate and "ours / bare physics" against world count) when there is more than one world count
    # or a ceiling row
    bottom = any(r.kind != "env" for r in _ok(rows)) or len({r.num_worlds for r in _env_defaults(rows)}) > 1
    fig, axes = plt.subplots(2 if bottom else 1, 2, figsize=(11, 8.4 if bottom else 4.2), squeeze=False)
    ax_rate, ax_cost = axes[0]
    paper_x = sorted(PAPER_STEPS_PER_S)
    for ax, relative in ((ax_rate, False), (ax_cost, True)):
        for label, (field, style, color) in series.items():
            rates = _rates_by_slices(rows, worlds, field)
            if not rates:
                continue
            x = sorted(rates)
            y = [rates[n] for n in x]
            if relative:
                if 1 not in rates:
                    continue
                y = [rates[1] / v for v in y]
            ax.plot(x, y, style, color=color, label=label)
            if not relative:
                _draw_other_wheels(ax, rows, worlds, field, color)
        paper = [PAPER_STEPS_PER_S[n] for n in paper_x]
        if relative:
            paper = [PAPER_STEPS_PER_S[1] / v for v in paper]
        ax.plot(paper_x, paper, "^--", color="tab:gray", label="paper, Isaac Lab")
        ax.set_xlabel("slices per wheel")
        ax.set_xticks([1, 3, 5, 9, 15])
        ax.grid(True, which="both", alpha=0.3)
    ax_rate.set_yscale("log")
    ax_rate.set_ylabel("env-steps / s")
    ax_rate.set_title("Throughput vs wheel slices")
    ax_cost.axhline(TARGET_COST_RATIO, color="tab:red", lw=0.8, ls=":", label=f"target ≤ {TARGET_COST_RATIO}")
    ax_cost.set_ylabel("cost relative to 1 slice")
    ax_cost.set_title("Relative cost (rate(1) / rate(N))")
    for ax in (ax_rate, ax_cost):
        ax.legend(fontsize=7)
    if bottom:
        _plot_against_worlds(axes[1][0], axes[1][1], rows)
    device = next((r.device_name for r in rows), "")
    fig.suptitle(f"newton-skate throughput, {device}", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _plot_against_worlds(ax_rate, ax_ratio, rows: list[BenchmarkRow]) -> None:
    """Rates of slices:9 (ours, bare physics, humanoid) and "ours / bare physics" of every wheel model vs worlds."""
    base = [r for r in _ok(rows) if not r.options]

    def series(kind: str, wheel: str | None, field: str) -> dict[int, float]:
        return {r.num_worlds: getattr(r, field) for r in base
                if r.kind == kind and (wheel is None or r.wheel_model == wheel) and is_finite_rate(getattr(r, field))}

    for (kind, wheel, field), (label, style, color) in {
        ("env", "slices:9", "env_steps_per_s"): ("ours slices:9, env only", "o-", "tab:blue"),
        ("env", "slices:9", "train_env_steps_per_s"): ("ours slices:9, training", "s-", "tab:orange"),
        ("bare", "slices:9", "env_steps_per_s"): ("bare physics slices:9", "d--", "tab:green"),
        ("humanoid", None, "env_steps_per_s"): ("MuJoCo Warp humanoid", "v--", "tab:purple"),
    }.items():
        rates = series(kind, wheel, field)
        if rates:
            x = sorted(rates)
            ax_rate.plot(x, [rates[n] for n in x], style, color=color, label=label)
    for target in (TARGET_TRAIN_STEPS_PER_S, TARGET_BARE_STEPS_PER_S):
        ax_rate.axhline(target, color="tab:red", lw=0.8, ls=":")
    ax_rate.set_xscale("log", base=2)
    ax_rate.set_yscale("log")
    ax_rate.set_xlabel("worlds")
    ax_rate.set_ylabel("env-steps / s (4 physics steps each)")
    ax_rate.set_title("Throughput vs worlds (targets dotted)")
    wheels = sorted({r.wheel_model for r in base if r.kind == "bare"})
    for wheel in wheels:
        bare = series("bare", wheel, "env_steps_per_s")
        for field, style, name in (("env_steps_per_s", "o-", "env only"), ("train_env_steps_per_s", "s--",
                                                                             "training")):
            ours = series("env", wheel, field)
            x = sorted(set(ours) & set(bare))
            if x:
                ax_ratio.plot(x, [ours[n] / bare[n] for n in x], style, label=f"{wheel}, {name}")
    ax_ratio.axhline(1.0, color="tab:gray", lw=0.8)
    ax_ratio.set_xscale("log", base=2)
    ax_ratio.set_ylim(0.0, 1.1)
    ax_ratio.set_xlabel("worlds")
    ax_ratio.set_ylabel("ours / bare physics")
    ax_ratio.set_title("Share of the bare-physics rate we keep")
    for ax in (ax_rate, ax_ratio):
        ax.grid(True, which="both", alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)


def _draw_other_wheels(ax, rows: list[BenchmarkRow], worlds: int, field: str, color: str) -> None:
    """Draw sphere / barrel rates as labelled horizontal lines (they have no slice count)."""
    for r in _env_defaults(rows):
        if r.num_worlds == worlds and not math.isfinite(r.slices) and is_finite_rate(getattr(r, field)):
            ax.axhline(getattr(r, field), color=color, lw=0.7, ls=":" if r.wheel_model == "sphere" else "-.")
            ax.annotate(r.wheel_model, (15.3, getattr(r, field)), fontsize=6, color=color, va="center")


@dataclass(kw_only=True)
class TargetCheck:
    """One line of the verdict table."""

    target: str
    value: float
    threshold: float
    where: str
    passed: bool | None
    """None when the needed rows are missing."""


def check_targets(rows: list[BenchmarkRow], *, num_worlds: int) -> list[TargetCheck]:
    """Check issue 28's targets: training and bare-physics rates at 9 slices (best world count), env-only / bare at
    9 slices (best world count with both), cost(15)/cost(1) at ``num_worlds``."""
    checks = []
    bare_rows = [r for r in _ok(rows) if r.kind == "bare" and not r.options and r.wheel_model == "slices:9"]
    for field, threshold, name, pool in (
        ("train_env_steps_per_s", TARGET_TRAIN_STEPS_PER_S, "training env-steps/s at 9 slices", _env_defaults(rows)),
        ("env_steps_per_s", TARGET_BARE_STEPS_PER_S, "bare physics env-steps/s at 9 slices", bare_rows),
    ):
        candidates = [r for r in pool if r.wheel_model == "slices:9" and is_finite_rate(getattr(r, field))]
        best = max(candidates, key=lambda r: getattr(r, field), default=None)
        value = getattr(best, field) if best else math.nan
        checks.append(TargetCheck(target=f"{name} >= {threshold:,.0f}", value=value, threshold=threshold,
                                  where=f"{best.num_worlds} worlds" if best else "no data",
                                  passed=None if best is None else value >= threshold))
    bare = {r.num_worlds: r.env_steps_per_s for r in bare_rows if is_finite_rate(r.env_steps_per_s)}
    ratios = {r.num_worlds: r.env_steps_per_s / bare[r.num_worlds] for r in _env_defaults(rows)
              if r.wheel_model == "slices:9" and r.num_worlds in bare and is_finite_rate(r.env_steps_per_s)}
    best_worlds = max(ratios, key=ratios.get, default=None)
    ratio = ratios[best_worlds] if best_worlds is not None else math.nan
    checks.append(TargetCheck(target=f"env-only / bare physics at 9 slices >= {TARGET_ENV_OVER_BARE}", value=ratio,
                              threshold=TARGET_ENV_OVER_BARE,
                              where=f"{best_worlds} worlds" if best_worlds is not None else "no data",
                              passed=None if best_worlds is None else ratio >= TARGET_ENV_OVER_BARE))
    worlds = pick_worlds(rows, num_worlds)
    for field, label in (("env_steps_per_s", "env only"), ("train_env_steps_per_s", "training")):
        rates = _rates_by_slices(rows, worlds, field) if worlds is not None else {}
        ratio = rates[1] / rates[15] if 1 in rates and 15 in rates else math.nan
        checks.append(TargetCheck(target=f"cost(15)/cost(1), {label} <= {TARGET_COST_RATIO}", value=ratio,
                                  threshold=TARGET_COST_RATIO,
                                  where=f"{worlds} worlds" if math.isfinite(ratio) else "no data",
                                  passed=None if not math.isfinite(ratio) else ratio <= TARGET_COST_RATIO))
    return checks


def format_verdict(checks: list[TargetCheck]) -> str:
    """Return the verdict table as text."""
    lines = [f"{'target':<48} {'measured':>14} {'where':>14}  verdict", "-" * 88]
    for c in checks:
        verdict = "n/a" if c.passed is None else "PASS" if c.passed else "FAIL"
        value = f"{c.value:,.2f}" if c.value < 100 else f"{c.value:,.0f}"
        lines.append(f"{c.target:<48} {value:>14} {c.where:>14}  {verdict}")
    return "\n".join(lines)


def format_rows(rows: list[BenchmarkRow]) -> str:
    """Return a compact summary table of the sweep (kind, options, rates, contacts, rows, memory, status)."""
    lines = [f"{'kind':<8} {'wheel':<10} {'worlds':>6} {'env/s':>11} {'train/s':>11} {'contacts':>12} {'rows':>12} "
             f"{'GiB':>6}  status / options", "-" * 100]
    for r in rows:
        extra = f"  [{r.options}]" if r.options else ""
        lines.append(
            f"{r.kind:<8} {r.wheel_model:<10} {r.num_worlds:>6} {r.env_steps_per_s:>11,.0f} "
            f"{r.train_env_steps_per_s:>11,.0f} {r.contacts_mean:>6.1f}/{r.contacts_max:<5.0f} "
            f"{r.constraint_rows_mean:>6.1f}/{r.constraint_rows_max:<5.0f}"
            f" {r.gpu_mem_gib:>6.2f}  {r.status[:40]}{extra}"
        )
    return "\n".join(lines)


def format_ceiling(rows: list[BenchmarkRow]) -> str:
    """Return "ours / bare physics" per (wheel model, worlds) with default options, and the humanoid's rate."""
    base = [r for r in _ok(rows) if not r.options]
    bare = {(r.wheel_model, r.num_worlds): r.env_steps_per_s for r in base if r.kind == "bare"}
    humanoid = {r.num_worlds: r.env_steps_per_s for r in _ok(rows) if r.kind == "humanoid"}
    lines = [f"{'wheel':<10} {'worlds':>6} {'bare/s':>11} {'env/bare':>9} {'train/bare':>10} {'humanoid/s':>11}",
             "-" * 64]
    for r in base:
        if r.kind != "env" or (r.wheel_model, r.num_worlds) not in bare:
            continue
        b = bare[(r.wheel_model, r.num_worlds)]
        lines.append(f"{r.wheel_model:<10} {r.num_worlds:>6} {b:>11,.0f} {r.env_steps_per_s / b:>9.2f} "
                     f"{r.train_env_steps_per_s / b:>10.2f} {humanoid.get(r.num_worlds, math.nan):>11,.0f}")
    return "\n".join(lines)


def format_options(rows: list[BenchmarkRow]) -> str:
    """Return each option row against the default-options row of the same wheel model and world count."""
    base = {(r.wheel_model, r.num_worlds): r for r in _ok(rows) if r.kind == "env" and not r.options}
    lines = [f"{'options':<44} {'wheel':<9} {'worlds':>6} {'env/s':>10} {'x':>5} {'train/s':>10} {'x':>5} "
             f"{'rows':>6} {'ppo µs':>7} {'D µs':>6}", "-" * 118]
    for r in rows:
        if r.kind != "env" or not r.options:
            continue
        ref = base.get((r.wheel_model, r.num_worlds))
        env_x = r.env_steps_per_s / ref.env_steps_per_s if ref else math.nan
        train_x = r.train_env_steps_per_s / ref.train_env_steps_per_s if ref else math.nan
        status = "" if r.status == "ok" else f"  {r.status[:60]}"
        lines.append(f"{r.options[:44]:<44} {r.wheel_model:<9} {r.num_worlds:>6} {r.env_steps_per_s:>10,.0f} "
                     f"{env_x:>5.2f} {r.train_env_steps_per_s:>10,.0f} {train_x:>5.2f} {r.constraint_rows_mean:>6.1f} "
                     f"{r.ppo_update_us_per_sample:>7.2f} {r.disc_update_us_per_sample:>6.2f}{status}")
    return "\n".join(lines)
