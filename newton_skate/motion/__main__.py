"""Motion CLI: ``python -m newton_skate.motion synth|import|build|stats|view``."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import tyro

from newton_skate.motion.build import build_dataset
from newton_skate.motion.gmr import load_motion, write_gmr_pickle, write_motion_npz
from newton_skate.motion.process import ProcessSettings, format_report, process_clip
from newton_skate.motion.stats import write_stats
from newton_skate.motion.synth import SYNTHESIZERS
from newton_skate.motion.view import load_any_clip, record_clip
from newton_skate.tasks import Gait


def synth(gait: Gait, out: Path) -> None:
    """Synthesize a gait's reference clip and write it as a GMR .pkl (or .npz by extension)."""
    clip = SYNTHESIZERS[gait]()
    path = write_motion_npz(clip, out) if out.suffix == ".npz" else write_gmr_pickle(clip, out)
    print(f"wrote {path}: {clip.num_frames} frames at {clip.fps:g} Hz ({clip.duration:.1f} s); "
          f"IK max error {clip.meta['ik_max_position_error_m']} m")


def import_(file: tyro.conf.Positional[Path], drop_joints: tuple[str, ...] = (),
            fill_missing: tuple[str, ...] = ()) -> None:
    """Check a GMR .pkl/.npz: load it, remap joints by name, process it and print the report (writes nothing)."""
    clip = load_motion(file, drop_joints=drop_joints, fill_missing=fill_missing)
    print(f"loaded {file}: {clip.num_frames} frames at {clip.fps:g} Hz ({clip.duration:.1f} s)")
    print(format_report(process_clip(clip)[1]))


@dataclass(kw_only=True)
class BuildArgs:
    """Synthesize (or import --source) → process → write the gait's AMP dataset (+ its stats report); print it."""

    gait: Gait
    source: tuple[Path, ...] = ()
    """GMR .pkl/.npz file(s) to import instead of synthesizing."""
    with_synth: bool = False
    """With --source: mix the imported clips with the synthesized sessions in one dataset."""
    out: Path | None = None
    """Dataset path; default the gait config's amp.motion_file."""
    drop_joints: tuple[str, ...] = ()
    """Joints of --source that are not T1 joints, to ignore."""
    fill_missing: tuple[str, ...] = ()
    """T1 joints that --source lacks, held at the default pose."""
    stats: bool = True
    """Also write the stats report and figure (motion_stats_<gait>.{json,md}, figures/motion_speed_<gait>.png)
    into --stats-dir, or into docs/ when the dataset goes to its default path (--out elsewhere without
    --stats-dir writes no report, so a trial build never overwrites the committed one)."""
    stats_dir: Path | None = None
    """Folder of the stats report."""
    rollout_steps: int = 150
    """Steps of the default-crouch rollout the stats compare against (0: skip that probe)."""
    push_driven_speed: bool = False
    """Push: each push carries the session's speed gain (``PushSessionParams.push_driven_speed``; docs/motion.md,
    "Does a reference propel?"). Writes a variant: give --out."""
    settings: ProcessSettings = field(default_factory=ProcessSettings)


def _check_rollout(steps: int, worlds: int) -> None:
    """Reject a crouch rollout that cannot fill an AMP window, before any work is done."""
    from newton_skate.cli import CliError

    if steps < 0 or 0 < steps <= 5 or (steps and worlds < 1):
        raise CliError(f"--rollout-steps must be 0 or more than 5 and --rollout-worlds at least 1, got "
                       f"{steps} steps, {worlds} worlds")


def run_build(args: BuildArgs) -> Path:
    """Build the dataset of ``args``, print the report and write the stats; return the dataset path."""
    from newton_skate.cli import check_input_file, check_output_file

    for source in args.source:
        check_input_file(source, flag="--source", suffixes=(".pkl", ".pickle", ".npz"))
    check_output_file(args.out, flag="--out", suffixes=(".npz",))
    _check_rollout(args.rollout_steps, 16)
    overrides = {}
    if args.push_driven_speed:
        from newton_skate.cli import CliError
        from newton_skate.tasks import push_glide

        if args.gait != push_glide.NAME or args.source:
            raise CliError("--push-driven-speed applies to the synthesized Push sessions only "
                           "(--gait push, no --source)")
        if args.out is None:
            raise CliError("--push-driven-speed writes a variant dataset: give --out (the committed one stays)")
        overrides["push_driven_speed"] = True
    path, _, text = build_dataset(args.gait, source=args.source or None, with_synth=args.with_synth, out=args.out,
                                  settings=args.settings, drop_joints=args.drop_joints,
                                  fill_missing=args.fill_missing, session_overrides=overrides or None)
    print(text)
    print(f"wrote {path} ({path.stat().st_size / 1e6:.2f} MB)")
    if args.stats and (args.out is None or args.stats_dir is not None):
        for written in write_stats(args.gait, dataset=path, out_dir=args.stats_dir,
                                   rollout_steps=args.rollout_steps):
            print(f"wrote {written}")
    return path


def stats(gait: Gait, dataset: Path | None = None, out_dir: Path | None = None, rollout_worlds: int = 16,
          rollout_steps: int = 150) -> None:
    """Measure a dataset (speed coverage vs the command, AMP feature stats, separability); write the report.

    Args:
        gait: Which gait's command distribution and env to compare against.
        dataset: Dataset file; default the gait config's amp.motion_file.
        out_dir: Folder of motion_stats_<gait>.{json,md} and figures/motion_speed_<gait>.png; default docs/.
        rollout_worlds: Worlds of the zero-action default-crouch rollout (CPU).
        rollout_steps: Its control steps (0 skips the crouch probe; otherwise more than 5).
    """
    from newton_skate.cli import check_input_file

    _check_rollout(rollout_steps, rollout_worlds)

    check_input_file(dataset, flag="--dataset", suffixes=(".npz",))
    for written in write_stats(gait, dataset=dataset, out_dir=out_dir, rollout_worlds=rollout_worlds,
                               rollout_steps=rollout_steps):
        print(f"wrote {written}")


def view(file: tyro.conf.Positional[Path], rrd: Path = Path("motion.rrd"), seconds: float | None = None,
         segment: int | None = None, stride: int = 1) -> None:
    """Replay a clip or dataset (all segments, or --segment K) on the T1 in rerun and save it as an .rrd file.

    --stride N records every N-th frame (smaller files; the replay keeps real time).
    """
    from newton_skate.cli import CliError

    if stride < 1:
        raise CliError(f"--stride must be a positive integer, got {stride}")
    path = record_clip(load_any_clip(file, segment=segment), rrd, max_seconds=seconds, stride=stride)
    print(f"wrote {path} ({path.stat().st_size / 1e6:.2f} MB)")


def main(argv: list[str] | None = None) -> None:
    """Dispatch the subcommands."""
    from newton_skate.cli import VERBOSE_HELP

    result = tyro.extras.subcommand_cli_from_dict(
        {"synth": synth, "import": import_, "build": BuildArgs, "stats": stats, "view": view}, args=argv,
        prog="python -m newton_skate.motion", description=f"Reference motions for AMP. {VERBOSE_HELP}")
    if isinstance(result, BuildArgs):
        run_build(result)


if __name__ == "__main__":
    from newton_skate.cli import run_main

    run_main(main)
