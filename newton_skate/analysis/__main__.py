"""Analysis CLI: ``python -m newton_skate.analysis wheel --plot wheel.png --table wheel.md``."""

from __future__ import annotations

from pathlib import Path

import tyro

from newton_skate.analysis.wheel import ANALYSIS_WHEEL_MODELS, run_wheel_analysis
from newton_skate.cli import VERBOSE_HELP, CliError, check_output_file, run_main
from newton_skate.robot.asset_check import check_wheel_model


def wheel(
    plot: Path | None = None,
    table: Path | None = None,
    models: tuple[str, ...] = ANALYSIS_WHEEL_MODELS,
    max_roll_deg: float = 35.0,
) -> None:
    """Compare the wheel collision models with the true sphere band; print the table, optionally save it.

    Args:
        plot: PNG path for the support-height-error / lateral-offset figure (its full path is printed).
        table: Markdown path for the fidelity table.
        models: Wheel models to compare: slices:N (any N >= 1: this is geometry, not simulation), sphere, barrel,
            mesh.
        max_roll_deg: Largest wheel roll (lean) angle swept [deg], in (0, 90).
    """
    plot = check_output_file(plot, flag="--plot", suffixes=(".png",))
    table = check_output_file(table, flag="--table", suffixes=(".md", ".txt"))
    models = tuple(check_wheel_model(m, flag="--models", simulated=False) for m in models)
    if not 0.0 < max_roll_deg < 90.0:
        raise CliError(f"--max-roll-deg must be in (0, 90), got {max_roll_deg}")
    run_wheel_analysis(plot=plot, table=table, models=models, max_roll_deg=max_roll_deg)
    for path in (table, plot):
        if path is not None:
            print(f"wrote {path}")


def main(argv: list[str] | None = None) -> None:
    """Dispatch the analysis subcommands."""
    tyro.extras.subcommand_cli_from_dict({"wheel": wheel}, args=argv, prog="python -m newton_skate.analysis",
                                         description=f"Wheel-contact fidelity. {VERBOSE_HELP}")


if __name__ == "__main__":
    run_main(main)
