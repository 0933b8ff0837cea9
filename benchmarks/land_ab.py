"""Land a GPU window's A/B in one command: unpack, keep the branch points, report, commit.

    python -m benchmarks.land_ab FILES_AT [FILES_AT ...] [--no-commit]

Each ``FILES_AT`` is one call's ``files_at`` (the polls of one detached job come back in several). In order:

1. every ``ab_<arm>.tar`` is checked (its paths lie under ``benchmarks/results/<stamp>_ab/``) before any is unpacked;
2. the kernel cache's parts (``warp_cache.tgz.partNN``) go to ``.warp_cache_parts/``;
3. ``benchmarks.branch_points keep`` commits every arm's ignored ``relay/state.pt`` / ``policy.onnx`` and the cache
   parts into history, and takes them out of the tree again;
4. each arm's ``iterations.jsonl`` is gzipped (committed results travel with every GPU call);
5. ``benchmarks.ab_report`` writes ``ab_summary.csv`` and ``ab_curves.png`` per A/B folder;
6. the A/B folders are committed (unless ``--no-commit``).

A session can be cut off at any minute after a window; this is the order in which the least is lost, and the first
commits come within seconds. A machine taken back before the job's end leaves only the polls' snapshots
(``snap_<arm>.tar``: the run's newest checkpoint handed over without evaluation, with its iterations): an arm whose
own tar did not come lands from its newest snapshot (give the ``files_at`` folders in the order they came) as
``<stamp>_ab/<arm>/`` with ``relay/`` and an ``arm.txt`` that says so, into the A/B folder of the arms that did come
(or a new ``<now>_ab`` when none did). An arm whose tar came ignores its snapshots.
"""

from __future__ import annotations

import argparse
import gzip
import json
import re
import shutil
import sys
import tarfile
import tempfile
from datetime import UTC, datetime
from pathlib import Path, PurePosixPath

from benchmarks import ab_report
from benchmarks.branch_points import BranchPointError, git, keep

AB_FOLDER = re.compile(r"^benchmarks/results/[A-Za-z0-9_.-]+_ab$")
RUN_FILES = ("iterations.jsonl", "config.json", "relay_chunk.json")
"""A snapshot's files that an arm's folder holds (the rest is its relay folder)."""


class LandingError(RuntimeError):
    """A window's files that cannot be landed as they are (named tar, path or folder)."""


def ab_folders_of(tar_path: Path) -> set[str]:
    """The ``benchmarks/results/<stamp>_ab`` folders a tar writes; a ``LandingError`` names any path outside one."""
    folders = set()
    with tarfile.open(tar_path) as tar:
        for name in tar.getnames():
            path = PurePosixPath(name)
            top = "/".join(path.parts[:3])
            if path.is_absolute() or ".." in path.parts or not AB_FOLDER.match(top):
                raise LandingError(f"{tar_path.name}: {name!r} is not under benchmarks/results/<stamp>_ab/")
            folders.add(top)
    return folders


def snapshot_root(tar_path: Path, arm: str) -> str:
    """The folder a poll's snapshot tar holds (``snapshots/<arm>``); a ``LandingError`` names any other path."""
    root = f"snapshots/{arm}"
    with tarfile.open(tar_path) as tar:
        for name in tar.getnames():
            path = PurePosixPath(name)
            if path.is_absolute() or ".." in path.parts or not (name == root or name.startswith(root + "/")):
                raise LandingError(f"{tar_path.name}: {name!r} is not under {root}/")
    return root


def land_snapshot(tar_path: Path, root: str, arm_dir: Path) -> None:
    """Unpack a snapshot as an arm's folder: its run files in ``arm_dir``, its relay folder in ``arm_dir/relay``."""
    with tempfile.TemporaryDirectory() as scratch:
        with tarfile.open(tar_path) as tar:
            tar.extractall(scratch, filter="data")
        source = Path(scratch) / root
        if arm_dir.exists():
            shutil.rmtree(arm_dir)
        (arm_dir / "relay").mkdir(parents=True)
        for path in sorted(source.iterdir()):
            shutil.move(path, arm_dir / path.name if path.name in RUN_FILES else arm_dir / "relay" / path.name)
    config = arm_dir / "config.json"
    gait = json.loads(config.read_text())["args"]["gait"] if config.is_file() else "?"
    (arm_dir / "arm.txt").write_text(f"{arm_dir.name}:{gait} snapshot: {tar_path.name}, the newest a poll brought; "
                                     "the arm's own tar did not come back\n")


def land(files_at: list[Path], repo: Path, *, commit: bool = True) -> list[Path]:
    """Land the A/B tars and cache parts of ``files_at`` into ``repo``; returns the A/B folders landed."""
    from newton_skate.relay.warp_cache import PART_PREFIX, install_parts

    missing = [str(path) for path in files_at if not path.is_dir()]
    if missing:
        raise LandingError(f"no such folder: {', '.join(missing)}")
    tars = sorted({path.name: path for folder in files_at for path in folder.rglob("ab_*.tar")}.values())
    parts = sorted({path.name: path for folder in files_at for path in folder.rglob(f"{PART_PREFIX}*")}.values())
    # the last files_at given holds the newest snapshot of a run
    snapshots = {path.name.removeprefix("snap_").removesuffix(".tar"): path
                 for folder in files_at for path in sorted(folder.rglob("snap_*.tar"))}
    arms_with_tars = {path.stem.removeprefix("ab_") for path in tars}
    snapshots = {arm: path for arm, path in snapshots.items() if arm not in arms_with_tars}
    if not tars and not snapshots:
        raise LandingError(f"no ab_<arm>.tar and no snap_<arm>.tar in {', '.join(map(str, files_at))}")
    if git(repo, "diff", "--cached", "--name-only").strip():
        raise LandingError("the index holds staged changes: commit or unstage them first (the branch-point commits "
                           "must hold only the kept files); nothing was unpacked")
    folders = sorted({folder for path in tars for folder in ab_folders_of(path)})
    snapshot_members = {arm: snapshot_root(path, arm) for arm, path in snapshots.items()}  # checked before unpacking
    for path in tars:
        with tarfile.open(path) as tar:
            tar.extractall(repo, filter="data")
    if snapshots:
        if not folders:
            folders = [f"benchmarks/results/{datetime.now(UTC).strftime('%Y%m%d_%H%M')}_ab"]
        for arm, path in snapshots.items():
            land_snapshot(path, snapshot_members[arm], repo / folders[0] / arm)
    print(f"unpacked {len(tars)} arm(s) and {len(snapshots)} snapshot(s) into {', '.join(folders)}")

    kept = [relay for folder in folders for relay in sorted((repo / folder).glob("*/relay"))
            if (relay / "state.pt").is_file()]
    if parts:
        kept.append(install_parts(parts, repo))
    if kept:
        try:
            print(f"kept in history at {keep(kept, repo=repo)[:12]}: {len(kept)} folder(s)")
        except BranchPointError as error:
            raise LandingError(f"branch points not kept: {error}") from None

    for folder in folders:
        for raw in sorted((repo / folder).glob("*/iterations.jsonl")):
            (raw.parent / (raw.name + ".gz")).write_bytes(gzip.compress(raw.read_bytes()))
            raw.unlink()
        ab_report.main([str(repo / folder)])
    if commit:
        git(repo, "add", "--", *folders)
        arms = sorted(arms_with_tars | {f"{arm} (snapshot)" for arm in snapshots})
        git(repo, "commit", "-q", "-m", f"A/B landed: {', '.join(folders)} ({len(arms)} arms: {', '.join(arms)})")
        print(f"committed {git(repo, 'rev-parse', '--short', 'HEAD').strip()}")
    return [repo / folder for folder in folders]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.land_ab", description=__doc__.split("\n")[0])
    parser.add_argument("files_at", nargs="+", type=Path, help="the calls' files_at folders")
    parser.add_argument("--repo", type=Path, default=Path.cwd(), help="the checkout to land in (default: here)")
    parser.add_argument("--no-commit", action="store_true", help="leave the A/B folders uncommitted")
    args = parser.parse_args(argv)
    try:
        land(args.files_at, args.repo.resolve(), commit=not args.no_commit)
    except (LandingError, BranchPointError, tarfile.TarError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
