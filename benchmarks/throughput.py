"""Throughput sweep: wheel models × world counts → env-only and training env-steps/s, contacts, rows, memory.

    python -m benchmarks.throughput                                   # full sweep on the default device
    python -m benchmarks.throughput --device cpu --worlds 2 --env-steps 3 --warmup 1 --wheel-models sphere slices:1 \
        --train-iterations 1 --num-steps-per-env 2 --tag cpu_smoke   # CI-sized
    python -m benchmarks.throughput --from-csv benchmarks/results/<tag>_throughput.csv   # redraw figure + verdict
    python -m benchmarks.throughput --worlds 4096 --wheel-models slices:9 --solver-iterations 5 --append  # an option

``--ceiling`` adds, after each world count, the bare physics of each wheel model and MuJoCo Warp's humanoid
(``benchmarks/ceiling.py``) to the same CSV; the figure's bottom row then reads "ours / bare physics". Simulator
and learner options (``--solver-iterations``, ``--cone``, ``--num-mini-batches``, ``--fused-adam``, ...; see
``--help``) are recorded in the ``options`` column; ``--append`` lets several runs feed one CSV, and the summary
then compares every option row with the default row of the same wheel model and world count.

Writes ``<out-dir>/<tag>_throughput.csv`` (one row per configuration, appended as each finishes, so a killed sweep
keeps what it measured) and ``<tag>_throughput.png``, then prints a summary and the target verdict. The sweep runs
world counts in the order given (outer loop) and wheel models inside, so the world count listed first is complete
first. A wheel model that ran out of memory is not retried at larger world counts; with ``--max-minutes`` the
configurations not started in time are recorded as skipped.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass
from pathlib import Path

import tyro
import warp as wp

from benchmarks.ceiling import ceiling_rows
from benchmarks.common import BenchmarkRow, BenchmarkSettings, default_tag, new_row, resolve_device, slice_count
from benchmarks.measure import measure_config
from benchmarks.report import (
    append_csv_row,
    check_targets,
    format_ceiling,
    format_options,
    format_rows,
    format_verdict,
    plot_throughput,
    read_csv,
)

DEFAULT_WHEEL_MODELS = ("sphere", "slices:1", "slices:3", "slices:9", "slices:15", "barrel")
DEFAULT_WORLDS = (4096, 1024, 8192, 16384)
"""4096 first: the figure's world count is then complete even if the time budget cuts the sweep."""


@dataclass(kw_only=True)
class ThroughputArgs(BenchmarkSettings):
    """Throughput sweep over wheel models and world counts."""

    wheel_models: tuple[str, ...] = DEFAULT_WHEEL_MODELS
    """Wheel models to sweep (``sphere``, ``slices:N``, ``barrel``)."""
    worlds: tuple[int, ...] = DEFAULT_WORLDS
    """World counts to sweep, in this order."""
    out_dir: Path = Path("benchmarks/results")
    """Folder of the CSV and PNG."""
    tag: str | None = None
    """File-name prefix and CSV column; None: ``<device name>_<UTC date>``."""
    figure_worlds: int = 4096
    """World count of the figure's curves and of the cost-ratio check."""
    max_minutes: float | None = None
    """Start no new configuration after this many minutes (they are recorded as skipped)."""
    from_csv: Path | None = None
    """Measure nothing: redraw the figure and verdict from this CSV."""
    ceiling: bool = False
    """Also measure the bare physics of each configuration (its own simulator without the env, right after its
    env-only steps) and, once per world count, MuJoCo Warp's humanoid (``benchmarks/ceiling.py``), into the same CSV."""
    other_worlds_wheel_models: tuple[str, ...] | None = None
    """Wheel models measured at world counts other than ``figure_worlds``; None: all of ``wheel_models``."""
    variants: tuple[str, ...] = ()
    """Option sets measured at ``figure_worlds`` for ``variant_wheel_model`` only, right after its default row (each
    is compared with it) and before the next world count; the figure's other wheel models then come last. Each one
    string of ``name=value`` flags of this CLI (underscores or dashes), e.g. ``"solver_iterations=5 ls_iterations=10"``
    or ``"fused_adam=true mixed_precision=true"``."""
    variant_wheel_model: str = "slices:9"
    """Wheel model of the ``variants`` rows."""
    variants_max_minutes: float | None = None
    """Start no new variant after this many minutes of variants (they are recorded as skipped)."""
    append: bool = False
    """Append to an existing CSV (several runs with different options feeding one file) instead of starting anew."""


def run_throughput(args: ThroughputArgs) -> tuple[list[BenchmarkRow], Path, Path | None]:
    """Run the sweep (or read ``args.from_csv``); write CSV and PNG; return rows, CSV path and PNG path."""
    if args.from_csv is not None:
        csv_path = args.from_csv
        rows = read_csv(csv_path)
        png_path = csv_path.with_suffix(".png")
    else:
        tag = args.tag or default_tag(resolve_device(args.device))
        csv_path = args.out_dir / f"{tag}_throughput.csv"
        png_path = args.out_dir / f"{tag}_throughput.png"
        if not args.append:
            csv_path.unlink(missing_ok=True)
        earlier = read_csv(csv_path) if csv_path.exists() else []
        rows = earlier + sweep(args, tag=tag, csv_path=csv_path)
    return rows, csv_path, plot_throughput(rows, png_path, num_worlds=args.figure_worlds)


def sweep(args: ThroughputArgs, *, tag: str, csv_path: Path) -> list[BenchmarkRow]:
    """Measure every (world count, wheel model) pair (the variants after ``figure_worlds``); append each row to
    ``csv_path`` as it is done."""
    start = time.perf_counter()
    oom_at: dict[str, int] = {}
    variants = [parse_variant(text, args) for text in args.variants]  # bad flags fail before anything runs
    rows = []

    def record(row: BenchmarkRow) -> None:
        append_csv_row(row, csv_path)
        rows.append(row)

    def measure(wheel_model: str, num_worlds: int, settings: BenchmarkSettings, budget: float | None) -> None:
        elapsed_min = (time.perf_counter() - start) / 60.0
        label = settings.options_label()
        if budget is not None and elapsed_min > budget:
            row = _skipped(wheel_model, num_worlds, tag, f"skipped: time budget (minute {budget:.1f})", label)
        elif wheel_model in oom_at and num_worlds > oom_at[wheel_model]:
            row = _skipped(wheel_model, num_worlds, tag, f"skipped: oom at {oom_at[wheel_model]} worlds", label)
        else:
            print(f"[{elapsed_min:5.1f} min] {wheel_model} × {num_worlds} worlds {label}...", flush=True)
            bare = new_row(wheel_model, num_worlds, settings, tag=tag, kind="bare") if args.ceiling else None
            row = measure_config(wheel_model, num_worlds, settings, tag=tag, bare_row=bare)
            if row.status.startswith("oom") and not label:
                oom_at[wheel_model] = min(num_worlds, oom_at.get(wheel_model, num_worlds))
            print(f"    {row.status[:200]}: env {row.env_steps_per_s:,.0f}/s, "
                  f"train {row.train_env_steps_per_s:,.0f}/s"
                  + (f", bare physics {bare.env_steps_per_s:,.0f}/s" if bare is not None else ""), flush=True)
            record(row)
            if bare is not None:
                record(bare)
            return
        record(row)

    deferred = []  # with variants: the figure's other wheel models come after every world count
    for num_worlds in args.worlds:
        wheel_models = args.wheel_models
        if num_worlds != args.figure_worlds and args.other_worlds_wheel_models is not None:
            wheel_models = tuple(m for m in args.wheel_models if m in args.other_worlds_wheel_models)
        if num_worlds == args.figure_worlds and variants and args.variant_wheel_model in wheel_models:
            deferred = [(m, num_worlds) for m in wheel_models if m != args.variant_wheel_model]
            wheel_models = (args.variant_wheel_model,)
        for wheel_model in wheel_models:
            measure(wheel_model, num_worlds, args, budget=args.max_minutes)
        if args.ceiling and not _over_budget(args, start):
            for row in ceiling_rows(args, num_worlds, (), tag=tag, humanoid=True):
                record(row)
        if num_worlds == args.figure_worlds and variants:
            # the variants have their own budget, counted from their start
            offset = (time.perf_counter() - start) / 60.0
            deadline = None if args.variants_max_minutes is None else offset + args.variants_max_minutes
            for settings in variants:
                measure(args.variant_wheel_model, num_worlds, settings, budget=deadline)
    for wheel_model, num_worlds in deferred:
        measure(wheel_model, num_worlds, args, budget=args.max_minutes)
    return rows


def parse_variant(text: str, args: ThroughputArgs) -> BenchmarkSettings:
    """Return ``args``'s benchmark settings with the ``name=value`` flags of ``text`` applied (ValueError if bad)."""
    fields = {f.name: f for f in dataclasses.fields(BenchmarkSettings)}
    base = {name: getattr(args, name) for name in fields}
    changes = {}
    for item in text.split():
        name, sep, value = item.partition("=")
        name = name.removeprefix("--").replace("-", "_")
        if not sep or name not in fields:
            raise ValueError(f"variant {text!r}: {item!r} is not name=value with a benchmark option name "
                             f"(one of {', '.join(sorted(fields))})")
        changes[name] = _parse_value(value, fields[name].type, f"variant {text!r}: {name}")
    if not changes:
        raise ValueError(f"variant {text!r} sets no option")
    return BenchmarkSettings(**{**base, **changes})


def _parse_value(value: str, annotation: str, where: str):
    """Convert ``value`` to the annotated type (``int``, ``float``, ``bool``, ``str``, or ``X | None``)."""
    kinds = [k.strip() for k in str(annotation).split("|")]
    if "None" in kinds and value.lower() == "none":
        return None
    kind = next(k for k in kinds if k != "None")
    try:
        if kind == "bool":
            if value.lower() not in ("true", "false", "1", "0"):
                raise ValueError(value)
            return value.lower() in ("true", "1")
        return {"int": int, "float": float, "str": str}[kind](value)
    except (KeyError, ValueError):
        raise ValueError(f"{where}: cannot read {value!r} as {annotation}") from None


def _over_budget(args: ThroughputArgs, start: float) -> bool:
    return args.max_minutes is not None and (time.perf_counter() - start) / 60.0 > args.max_minutes


def _skipped(wheel_model: str, num_worlds: int, tag: str, status: str, options: str = "") -> BenchmarkRow:
    """A row for a configuration that was not measured."""
    return BenchmarkRow(tag=tag, device_name="", date="", wheel_model=wheel_model, slices=slice_count(wheel_model),
                        num_worlds=num_worlds, status=status, options=options)


def main(argv: list[str] | None = None) -> None:
    """Parse flags, run the sweep, print the summary and the verdict."""
    wp.config.log_level = logging.WARNING  # one line per configuration, not one per loaded kernel module
    args = tyro.cli(ThroughputArgs, args=argv, prog="python -m benchmarks.throughput")
    rows, csv_path, png_path = run_throughput(args)
    print(format_rows(rows))
    print()
    if any(r.kind == "bare" for r in rows):
        print(format_ceiling(rows))
        print()
    if any(r.options and r.kind == "env" for r in rows):
        print(format_options(rows))
        print()
    print(format_verdict(check_targets(rows, num_worlds=args.figure_worlds)))
    print(f"\nCSV: {csv_path}\nPNG: {png_path}")


if __name__ == "__main__":
    main()
