"""Keep an A/B arm's relay state (and the GPU kernel cache) in git history, out of the tree every GPU call carries.

    python -m benchmarks.branch_points keep benchmarks/results/<stamp>_ab/<arm>/relay [...]
    python -m benchmarks.branch_points keep .warp_cache_parts
    python -m benchmarks.branch_points restore benchmarks/results/<stamp>_ab/<arm>/relay [...]
    python -m benchmarks.branch_points list

An arm's ``relay/state.pt`` and ``policy.onnx`` (~7 MB) are git-ignored: every tracked byte travels with each
device call (64 MiB in all, the wheel parts and kernel cache included), so the tree cannot hold them. Ignored
files do not outlive the checkout, though: the twelfth session's branch point (``push_drv_lift_g3``) was lost
that way, and the next window's arms that resumed it had nothing to start from. The GPU kernel cache a window
brings back (``.warp_cache_parts/warp_cache.tgz.part*``, ~16 MiB, saves ~2 minutes of the next window's compile) is
ignored for the same reason and was lost the same way; a folder of cache parts is kept like a relay folder.

``keep`` makes two commits: one adds the files (``git add -f``), the next removes them from the index again and
appends their rows (path, sha256, bytes, the first commit) to ``benchmarks/results/branch_points.csv``. The files
stay on disk and in the history of main, which every later checkout has; ``restore`` writes them back from that
commit and checks their sha256.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import subprocess
import sys
from datetime import UTC, datetime
from pathlib import Path

KEPT_FILES = ("state.pt", "policy.onnx")
"""The git-ignored files of a relay folder; ``state.pt`` is required, the ONNX kept when present."""
CACHE_PARTS = "warp_cache.tgz.part*"
"""The files of a kernel-cache folder (``python -m newton_skate.relay pack-cache``'s parts)."""

LEDGER = Path("benchmarks/results/branch_points.csv")
LEDGER_FIELDS = ("path", "sha256", "bytes", "commit", "kept_at")


class BranchPointError(RuntimeError):
    """A keep or restore that cannot be done as asked (named file, folder or commit)."""


def git(repo: Path, *args: str, binary: bool = False) -> str | bytes:
    """Run ``git -C repo args``; its stdout, or a ``BranchPointError`` with git's message."""
    done = subprocess.run(["git", "-C", str(repo), *args], capture_output=True, text=not binary)
    if done.returncode != 0:
        error = done.stderr if not binary else done.stderr.decode(errors="replace")
        raise BranchPointError(f"git {' '.join(args)} failed: {error.strip()}")
    return done.stdout


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _repo_root(start: Path) -> Path:
    return Path(str(git(start, "rev-parse", "--show-toplevel")).strip())


def _relative(repo: Path, folder: Path) -> Path:
    resolved = (folder if folder.is_absolute() else Path.cwd() / folder).resolve()
    try:
        return resolved.relative_to(repo.resolve())
    except ValueError:
        raise BranchPointError(f"{folder} is not inside the repository {repo}") from None


def read_ledger(repo: Path) -> list[dict[str, str]]:
    """The ledger's rows, oldest first ([] when there is none yet)."""
    path = repo / LEDGER
    if not path.is_file():
        return []
    with path.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    if rows and set(rows[0]) != set(LEDGER_FIELDS):
        raise BranchPointError(f"{path}: columns {sorted(rows[0])}, expected {list(LEDGER_FIELDS)}")
    return rows


def kept_files(repo: Path, folder: Path) -> list[Path]:
    """The ignored files ``keep`` takes from a folder (repository-relative): a relay folder's state and ONNX, or a
    kernel-cache folder's parts; a ``BranchPointError`` names a folder that is neither."""
    relative = _relative(repo, folder)
    if (repo / relative / KEPT_FILES[0]).is_file():
        return [relative / name for name in KEPT_FILES if (repo / relative / name).is_file()]
    parts = sorted((repo / relative).glob(CACHE_PARTS))
    if parts:
        return [relative / part.name for part in parts]
    raise BranchPointError(f"{relative}: no {KEPT_FILES[0]} and no {CACHE_PARTS} to keep (is it an arm's relay "
                           "folder or .warp_cache_parts?)")


def keep(folders: list[Path], repo: Path | None = None) -> str:
    """Commit the folders' ignored files (``kept_files``) into history, then take them out of the tree; returns the
    commit."""
    repo = _repo_root(repo or Path.cwd())
    if str(git(repo, "diff", "--cached", "--name-only")).strip():
        raise BranchPointError("the index holds staged changes: commit or unstage them first, so that the "
                               "branch-point commits hold only the kept files")
    files = [path for folder in folders for path in kept_files(repo, folder)]
    names = [str(path) for path in files]
    tracked = str(git(repo, "ls-files", "--", *names)).split()
    if tracked:
        raise BranchPointError(f"already tracked in the tree, not kept: {', '.join(tracked)}")
    git(repo, "add", "-f", "--", *names)
    labels = ", ".join(str(_relative(repo, folder)) for folder in folders)
    git(repo, "commit", "-q", "-m", f"Branch point kept in history: {labels} (git-ignored files, out of the tree "
                                     "in the next commit)")
    commit = str(git(repo, "rev-parse", "HEAD")).strip()
    git(repo, "rm", "-q", "--cached", "--", *names)
    rows = read_ledger(repo)
    stamp = datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    for path in files:
        data = (repo / path).read_bytes()
        rows.append({"path": str(path), "sha256": _sha256(data), "bytes": str(len(data)), "commit": commit,
                     "kept_at": stamp})
    (repo / LEDGER).parent.mkdir(parents=True, exist_ok=True)
    with (repo / LEDGER).open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=LEDGER_FIELDS, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
    git(repo, "add", "--", str(LEDGER))
    git(repo, "commit", "-q", "-m", f"Branch point out of the tree again: {labels} ({LEDGER} names {commit[:12]})")
    return commit


def restore(folders: list[Path], repo: Path | None = None) -> list[Path]:
    """Write the kept files of the relay folders back from history; returns the files written (checked)."""
    repo = _repo_root(repo or Path.cwd())
    latest = {row["path"]: row for row in read_ledger(repo)}  # a later keep of the same path wins
    written = []
    for folder in folders:
        relative = _relative(repo, folder)
        rows = [row for path, row in latest.items() if Path(path).parent == relative]
        if not rows:
            raise BranchPointError(f"{relative}: not in {LEDGER} (kept folders: "
                                   f"{sorted({str(Path(p).parent) for p in latest}) or 'none'})")
        for row in rows:
            target = repo / row["path"]
            if target.is_file() and _sha256(target.read_bytes()) == row["sha256"]:
                continue
            data = git(repo, "show", f"{row['commit']}:{row['path']}", binary=True)
            if _sha256(data) != row["sha256"]:
                raise BranchPointError(f"{row['path']} at {row['commit'][:12]}: sha256 differs from the ledger's")
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(data)
            written.append(target)
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.branch_points", description=__doc__.split("\n")[0])
    commands = parser.add_subparsers(dest="command", required=True)
    for name, text in (("keep", "commit relay folders' state and ONNX (or cache parts) into history"),
                       ("restore", "write them back from history")):
        sub = commands.add_parser(name, help=text)
        sub.add_argument("folders", nargs="+", type=Path,
                         help="relay folders (<stamp>_ab/<arm>/relay) or .warp_cache_parts")
    commands.add_parser("list", help="print the ledger")
    args = parser.parse_args(argv)
    try:
        if args.command == "keep":
            print(f"kept in {keep(args.folders)}")
        elif args.command == "restore":
            written = restore(args.folders)
            print("\n".join(f"restored {path}" for path in written) or "already in place")
        else:
            for row in read_ledger(_repo_root(Path.cwd())):
                print(f"{row['commit'][:12]}  {int(row['bytes']) / 1e6:6.2f} MB  {row['path']}")
    except BranchPointError as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
