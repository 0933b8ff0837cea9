"""``python -m newton_skate.eval mjcf|report``: export the MuJoCo model, or redraw a report from metrics.json."""

from __future__ import annotations

import json
from pathlib import Path

import tyro


def mjcf(out: Path = Path("t1_skate.xml"), wheel_model: str = "slices:9") -> None:
    """Write the MJCF the MuJoCo sim2sim runner uses (open it with ``python -m mujoco.viewer --mjcf=<out>``).

    Args:
        out: Output .xml path.
        wheel_model: slices:N, sphere, barrel or mesh.
    """
    from newton_skate.cli import check_output_file
    from newton_skate.eval.mjcf import write_mjcf
    from newton_skate.robot.asset_check import check_wheel_model

    out = check_output_file(out, flag="--out", suffixes=(".xml",))
    print(f"wrote {write_mjcf(out, check_wheel_model(wheel_model))}")


def report(metrics: Path, out_dir: Path | None = None) -> None:
    """Rewrite report.md and the figures from a saved metrics.json (default: next to it).

    Args:
        metrics: An evaluation's metrics.json.
        out_dir: Where to write (default: the folder of ``metrics``).
    """
    from newton_skate.cli import CliError, check_input_file
    from newton_skate.eval.report import write_outputs

    check_input_file(metrics, flag="metrics", suffixes=(".json",))
    try:
        results = json.loads(metrics.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise CliError(f"{metrics}: not valid JSON ({error}); pass an evaluation's metrics.json", exit_code=1) from None
    if not isinstance(results, dict) or not {"meta", "engines"} <= set(results):
        raise CliError(f"{metrics}: not an evaluation's metrics.json (no 'meta' and 'engines')", exit_code=1)
    written = write_outputs(results, out_dir or metrics.parent)
    print(f"wrote {written['report']} and {len(written['figures'])} figures")


def main(argv: list[str] | None = None) -> None:
    """Dispatch the subcommands."""
    from newton_skate.cli import VERBOSE_HELP

    tyro.extras.subcommand_cli_from_dict({"mjcf": mjcf, "report": report}, args=argv,
                                         prog="python -m newton_skate.eval",
                                         description=f"MuJoCo model export and report redraw. {VERBOSE_HELP}")


if __name__ == "__main__":
    from newton_skate.cli import run_main

    run_main(main)
