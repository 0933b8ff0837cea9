"""``python -m newton_skate.usd author|inspect``: write the skater asset, or inspect/validate one."""

from __future__ import annotations

from pathlib import Path

import tyro

from newton_skate import USD_DIR
from newton_skate.cli import VERBOSE_HELP, CliError, one_line_parse_errors, run_main


def author(out_dir: Path = USD_DIR) -> None:
    """Write usd/t1_skate.usda (every wheel model as a variant) and usd/wheel.stl from the facts tables."""
    from newton_skate.usd.author import author as write_asset

    if out_dir.exists() and not out_dir.is_dir():
        raise CliError(f"--out-dir {out_dir} is a file, not a folder")
    for path in write_asset(out_dir):
        print(f"wrote {path}")


def inspect(path: Path = USD_DIR / "t1_skate.usda", variant: str | None = None, load: bool = False) -> None:
    """Print bodies, joints, shapes, materials and contact gap of an asset; exit 1 naming the problem if malformed.

    Args:
        path: The .usda/.usd file.
        variant: Wheel-model variant to select (``slices:9``, ``slices_9``, ``sphere``, ``barrel``, ``mesh``).
        load: Also import into Newton and print the model counts.
    """
    from newton_skate.usd.inspect import AssetError, UnknownVariantError, inspect_asset

    try:
        report = inspect_asset(path, variant, load=load)
    except UnknownVariantError as error:  # a bad wheel model is a bad argument (docs/cli.md: exit 2)
        raise CliError(str(error)) from None
    except AssetError as error:
        raise CliError(str(error), exit_code=1) from None
    print(report.format())


def main(argv: list[str] | None = None) -> None:
    """Dispatch the subcommands."""
    with one_line_parse_errors(flags=("--out-dir", "--path", "--variant", "--load")):  # a bare file: "--path"
        tyro.extras.subcommand_cli_from_dict({"author": author, "inspect": inspect}, args=argv,
                                             prog="python -m newton_skate.usd",
                                             description=f"The T1-on-skates USD asset. {VERBOSE_HELP}")


if __name__ == "__main__":
    run_main(main)
