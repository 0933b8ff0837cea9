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
commits come within seconds. ``snap_<run>.tar`` (a poll's snapshot of a run still training) is named, not unpacked:
the arm's own tar supersedes it (``tar -xf`` it by hand when the arm's tar never came).
"""

from __future__ import annotations

import argparse
import gzip
import re
import subprocess
import sys
import tarfile
from pathlib import Path, PurePosixPath

from benchmarks import ab_report
from benchmarks.branch_points import BranchPointError, keep

AB_FOLDER = re.compile(r"^benchmarks/results/[A-Za-z0-9_.-]+_ab$")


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


def _git(repo: Path, *args: str) -> str:
    done = subprocess.run(["git", "-C", str(repo), *args], capture_output=True, text=True)
    if done.returncode != 0:
        raise LandingError(f"git {' '.join(args)} failed: {done.stderr.strip()}")
    return done.stdout


def land(files_at: list[Path], repo: Path, *, commit: bool = True) -> list[Path]:
    """Land the A/B tars and cache parts of ``files_at`` into ``repo``; returns the A/B folders landed."""
    from newton_skate.relay.warp_cache import PART_PREFIX, install_parts

    missing = [str(path) for path in files_at if not path.is_dir()]
    if missing:
        raise LandingError(f"no such folder: {', '.join(missing)}")
    tars = sorted({path.name: path for folder in files_at for path in folder.rglob("ab_*.tar")}.values())
    parts = sorted({path.name: path for folder in files_at for path in folder.rglob(f"{PART_PREFIX}*")}.values())
    snapshots = sorted(path.name for folder in files_at for path in folder.rglob("snap_*.tar"))
    if not tars:
        raise LandingError(f"no ab_<arm>.tar in {', '.join(map(str, files_at))}")
    if _git(repo, "diff", "--cached", "--name-only").strip():
        raise LandingError("the index holds staged changes: commit or unstage them first (the branch-point commits "
                           "must hold only the kept files); nothing was unpacked")
    folders = sorted({folder for path in tars for folder in ab_folders_of(path)})
    for path in tars:
        with tarfile.open(path) as tar:
            tar.extractall(repo, filter="data")
    print(f"unpacked {len(tars)} arm(s) into {', '.join(folders)}")
    if snapshots:
        print(f"left packed (the arms' own tars supersede them): {', '.join(snapshots)}")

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
        _git(repo, "add", "--", *folders)
        arms = sorted({path.stem.removeprefix("ab_") for path in tars})
        _git(repo, "commit", "-q", "-m", f"A/B landed: {', '.join(folders)} ({len(arms)} arms: {', '.join(arms)})")
        print(f"committed {_git(repo, 'rev-parse', '--short', 'HEAD').strip()}")
    return [repo / folder for folder in folders]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.land_ab", description=__doc__.split("\n")[0])
    parser.add_argument("files_at", nargs="+", type=Path, help="the calls' files_at folders")
    parser.add_argument("--repo", type=Path, default=Path.cwd(), help="the checkout to land in (default: here)")
    parser.add_argument("--no-commit", action="store_true", help="leave the A/B folders uncommitted")
    args = parser.parse_args(argv)
    try:
        land(args.files_at, args.repo.resolve(), commit=not args.no_commit)
    except (LandingError, tarfile.TarError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
