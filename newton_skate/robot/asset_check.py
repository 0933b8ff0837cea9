"""The check of a ``--wheel-model`` flag against the wheel-model variants the USD asset holds (every entry point
that simulates calls it before building anything)."""

from __future__ import annotations

from pathlib import Path

from newton_skate.cli import CliError, pxr_error_summary
from newton_skate.robot.asset import ROOT_PATH, VARIANT_SET


def authored_wheel_models(usd_path: Path | None = None) -> list[str]:
    """The wheel models the USD asset has variants for (``slices:9`` form), read from the asset."""
    from pxr import Usd

    if usd_path is None:
        from newton_skate import USD_DIR

        usd_path = USD_DIR / "t1_skate.usda"
    if not Path(usd_path).is_file():
        raise CliError(f"USD asset {usd_path} does not exist; run `python -m newton_skate.usd author` first",
                       exit_code=1)
    try:
        stage = Usd.Stage.Open(str(usd_path))
    except Exception as error:  # pxr's Tf.ErrorException: the parser's message sits in a long C++ trace
        raise CliError(f"USD asset {usd_path} is not a readable USD layer ({pxr_error_summary(str(error))}); rerun "
                       "`python -m newton_skate.usd author`", exit_code=1) from None
    root = stage.GetPrimAtPath(ROOT_PATH) if stage is not None else None
    if root is None or not root.IsValid() or not root.GetVariantSets().HasVariantSet(VARIANT_SET):
        raise CliError(f"USD asset {usd_path} is not a newton-skate asset (no {ROOT_PATH} wheel-model variants); "
                       "rerun `python -m newton_skate.usd author`", exit_code=1)
    names = [name.replace("_", ":") for name in root.GetVariantSets().GetVariantSet(VARIANT_SET).GetVariantNames()]
    slices = sorted((n for n in names if n.startswith("slices:")), key=lambda n: int(n.partition(":")[2] or 0))
    return slices + sorted(n for n in names if not n.startswith("slices:"))


def check_wheel_model(text: str, *, flag: str = "--wheel-model", simulated: bool = True) -> str:
    """Parse ``text`` (``slices:N``, ``sphere``, ``barrel``, ``mesh``); for a ``simulated`` model also check the
    asset has it. Return the canonical name."""
    from newton_skate.robot.skate import WheelModel

    try:
        model = WheelModel.parse(text)
    except ValueError as error:
        raise CliError(f"{flag}: {error}") from None
    if simulated:
        authored = authored_wheel_models()
        if str(model) not in authored:
            raise CliError(
                f"{flag} {text}: the robot asset has no such wheel model; choose one of {', '.join(authored)} "
                "(more slice counts: add them to SUPPORTED_SLICE_COUNTS_HINT in newton_skate/robot/skate.py and "
                "rerun `python -m newton_skate.usd author`)")
    return str(model)
