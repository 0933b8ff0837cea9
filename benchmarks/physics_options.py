"""Effect of simulator options on the physics tests: the same glides as ``tests/sim/test_physics.py``, per option set.

    python -m benchmarks.physics_options                                      # every set of OPTION_SETS, CPU
    python -m benchmarks.physics_options --sets "solver_iterations=5 ls_iterations=10" --device cpu

For each option set (``SimConfig`` fields as ``name=value``; ``defaults`` = none) it runs, on the CPU by default:
the pushed glide (2 worlds at 1.0 / 1.25 m/s, 5 s), the PD crouch at rest (1 world, 5 s) and the sideways kick
(1 world, 0.1 m/s sideways, 1 s), and reports the numbers the physics tests bound, with the tests' thresholds:

| metric | test bound |
|---|---|
| rolling error max |ωR − v| / v | < 0.01 (``rolling_tolerance``) |
| glide lateral drift [m] | < 0.02 |
| speed loss per metre / bearing prediction 8d/(mR²) | within ±15 % |
| crouch: lowest trunk height [m], drift [m], max speed of the last second [m/s] | > 0.65, < 0.01, < 0.02 |
| kick: skate slide [m], fewest wheels in contact | < 0.01, 8 |

Writes ``<out-dir>/<tag>_physics_options.csv`` and prints a markdown table (``benchmarks/README.md`` keeps it).
"""

from __future__ import annotations

import csv
import logging
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tyro
import warp as wp

from newton_skate.sim.config import parse_sim_options

OPTION_SETS = (
    "defaults",
    "solver_iterations=10 ls_iterations=20",
    "solver_iterations=3 ls_iterations=5",
    "tolerance=1e-5",
    "cone=elliptic",
    "warm_start=false",
    "solver=cg",
    "nconmax=80 njmax=320",
    "ground_contacts=wheels",
    "contact_solimp_dmin=0.95 contact_solimp_dmax=0.99",
    "physics_dt=0.006666666666666667 decimation=3",
    "physics_dt=0.01 decimation=2",
)
"""The simulator option sets of the GPU suite's variants (``benchmarks/gpu_suite.sh``), plus the CG solver and
fewer physics steps per 0.02 s control step (3 of 1/150 s passes; 2 of 1/100 s lifts a kicked skate's wheels)."""

BOUNDS = {
    "rolling_error": (None, 0.01),
    "glide_drift_m": (None, 0.02),
    "speed_loss_ratio": (0.85, 1.15),
    "crouch_min_height_m": (0.65, None),
    "crouch_drift_m": (None, 0.01),
    "crouch_final_speed": (None, 0.02),
    "kick_slide_m": (None, 0.01),
    "kick_min_wheels": (8, None),
}
"""Metric → (lower, upper) bound of ``tests/sim/test_physics.py`` (None: unbounded side)."""


def physics_metrics(options: dict, *, device: str = "cpu") -> dict[str, float]:
    """Run the three glides with ``options`` and return the metrics of ``BOUNDS`` (module docstring)."""
    from newton_skate.robot import t1
    from newton_skate.robot.skate import SkateParams
    from newton_skate.sim.demo import run_glide

    glide = run_glide(worlds=2, seconds=5.0, wheel_model="slices:9", device=device, sim_options=options)
    params = SkateParams()
    mass = t1.TOTAL_MASS + 2 * params.skate_mass
    predicted = 8 * params.wheel_damping / (mass * params.wheel_radius**2)
    start, stop = 25, len(glide.root_lin_vel) - 1
    ratios = []
    for world in range(2):
        v, x = glide.root_lin_vel[:, world, 0], glide.root_pos[:, world, 0]
        ratios.append((v[start] - v[stop]) / (x[stop] - x[start]) / predicted)
    crouch = run_glide(worlds=1, seconds=5.0, push_speed=0.0, device=device, sim_options=options)
    kick = run_glide(worlds=1, seconds=1.0, push_speed=0.0, lateral_speed=0.1, device=device, sim_options=options)
    return {
        "rolling_error": glide.rolling_error(min(len(glide.root_pos) // 5, 25)),
        "glide_drift_m": float(np.abs(glide.root_pos[:, :, 1] - glide.root_pos[:1, :, 1]).max()),
        "speed_loss_ratio": float(ratios[np.argmax(np.abs(np.asarray(ratios) - 1.0))]),  # the worse world
        "crouch_min_height_m": float(crouch.root_pos[:, :, 2].min()),
        "crouch_drift_m": float(np.abs(crouch.root_pos[:, :, 1] - crouch.root_pos[:1, :, 1]).max()),
        "crouch_final_speed": float(np.abs(crouch.root_lin_vel[-50:]).max()),
        "kick_slide_m": float(np.abs(kick.foot_pos[:, 0, :, 1] - kick.foot_pos[0, 0, :, 1]).max()),
        "kick_min_wheels": float(kick.wheel_contact.sum(axis=-1).min()),
        "overflow": float(np.any(glide.overflow) or np.any(crouch.overflow) or np.any(kick.overflow)),
        "glide_steps_per_s": glide.steps_per_second,
    }


def failed_checks(metrics: dict[str, float]) -> list[str]:
    """Names of the metrics outside their test bounds (and ``overflow`` if a buffer overflowed)."""
    failed = [name for name, (low, high) in BOUNDS.items()
              if not np.isfinite(metrics[name]) or (low is not None and metrics[name] < low)
              or (high is not None and metrics[name] > high)]
    return failed + (["overflow"] if metrics["overflow"] else [])


@dataclass(kw_only=True)
class PhysicsOptionsArgs:
    """Run the physics-test glides for each option set."""

    sets: tuple[str, ...] = OPTION_SETS
    """Option sets, each ``"name=value ..."`` of SimConfig fields, or ``defaults``."""
    device: str = "cpu"
    out_dir: Path = Path("benchmarks/results")
    tag: str = "cpu"


def run_physics_options(args: PhysicsOptionsArgs) -> tuple[list[dict], Path]:
    """Measure every option set (a failing build is recorded, not raised); write the CSV; return rows and path."""
    parsed = [(text, parse_sim_options(text)) for text in args.sets]  # bad text fails before anything runs
    rows = []
    args.out_dir.mkdir(parents=True, exist_ok=True)
    path = args.out_dir / f"{args.tag}_physics_options.csv"
    for text, options in parsed:
        start = time.perf_counter()
        try:
            metrics = physics_metrics(options, device=args.device)
            row = {"options": text, **metrics, "failed": " ".join(failed_checks(metrics)) or "none"}
        except Exception as error:  # noqa: BLE001 -- one bad option set must not end the table
            row = {"options": text, "failed": f"error: {type(error).__name__}: {error}"[:200]}
        row["seconds"] = time.perf_counter() - start
        rows.append(row)
        print(format_table([row]).splitlines()[-1], flush=True)
        columns = ["options", *BOUNDS, "overflow", "glide_steps_per_s", "failed", "seconds"]
        with path.open("w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=columns, restval="")
            writer.writeheader()
            writer.writerows(rows)
    return rows, path


def format_table(rows: list[dict]) -> str:
    """Markdown table of the metrics, one row per option set."""
    header = "| options | ωR−v / v | drift m | loss / pred | crouch min z | crouch drift | crouch v | kick slide " \
             "| kick wheels | failed |"
    lines = [header, "|" + "---|" * 10]
    for r in rows:
        values = [f"{r[k]:.4g}" if k in r else "–" for k in BOUNDS]
        lines.append(f"| {r['options']} | " + " | ".join(values) + f" | {r['failed']} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    """Parse flags, run every option set, print the table."""
    wp.config.log_level = logging.WARNING
    args = tyro.cli(PhysicsOptionsArgs, args=argv, prog="python -m benchmarks.physics_options")
    rows, path = run_physics_options(args)
    print()
    print(format_table(rows))
    print(f"\nCSV: {path}")


if __name__ == "__main__":
    main()
