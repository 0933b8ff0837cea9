"""Env-only throughput: env-steps/s with random actions, one wheel model (slices:9), CUDA graph on.

    python -m benchmarks.env_step                                    # 1024, 4096, 8192 worlds on the GPU
    python -m benchmarks.env_step --no-cuda-graph                    # the same without the graph, to compare
    python -m benchmarks.env_step --device cpu --worlds 2 --env-steps 3 --warmup 1 --tag cpu_smoke

Writes ``<out-dir>/<tag>_env_step.csv`` (same columns as ``benchmarks.throughput``; training columns NaN) and prints
env-steps/s, contacts and constraint rows per world, and GPU memory per world count.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import tyro
import warp as wp

from benchmarks.common import BenchmarkRow, BenchmarkSettings, default_tag, resolve_device
from benchmarks.measure import measure_config
from benchmarks.report import append_csv_row, format_rows


@dataclass(kw_only=True)
class EnvStepArgs(BenchmarkSettings):
    """Env-only env-steps/s for a few world counts."""

    train_iterations: int = 0
    """Kept at 0 here: this benchmark never trains (use ``benchmarks.throughput``)."""
    wheel_model: str = "slices:9"
    """Wheel model (``sphere``, ``slices:N``, ``barrel``)."""
    worlds: tuple[int, ...] = (1024, 4096, 8192)
    """World counts, in this order."""
    out_dir: Path = Path("benchmarks/results")
    """Folder of the CSV."""
    tag: str | None = None
    """File-name prefix and CSV column; None: ``<device name>_<UTC date>``."""


def run_env_step(args: EnvStepArgs) -> tuple[list[BenchmarkRow], Path]:
    """Measure every world count; write and return the rows and the CSV path."""
    tag = args.tag or default_tag(resolve_device(args.device))
    csv_path = args.out_dir / f"{tag}_env_step.csv"
    csv_path.unlink(missing_ok=True)
    rows = []
    for num_worlds in args.worlds:
        row = measure_config(args.wheel_model, num_worlds, args, tag=tag)
        append_csv_row(row, csv_path)
        rows.append(row)
        print(f"{args.wheel_model} × {num_worlds}: {row.env_steps_per_s:,.0f} env-steps/s ({row.status[:200]})",
              flush=True)
    return rows, csv_path


def main(argv: list[str] | None = None) -> None:
    """Parse flags, measure, print the summary table."""
    wp.config.log_level = logging.WARNING  # one line per configuration, not one per loaded kernel module
    args = tyro.cli(EnvStepArgs, args=argv, prog="python -m benchmarks.env_step")
    rows, csv_path = run_env_step(args)
    print(format_rows(rows))
    print(f"\nCSV: {csv_path}")


if __name__ == "__main__":
    main()
