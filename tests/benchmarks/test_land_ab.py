"""benchmarks.land_ab: a window's A/B tars land as committed results, their ignored state kept in history."""

from __future__ import annotations

import gzip
import io
import subprocess
import tarfile
from pathlib import Path

import pytest

from benchmarks.branch_points import read_ledger
from benchmarks.land_ab import LandingError, land, main

COMMITTED_ARM = Path(__file__).parents[2] / "benchmarks/results/20261224_2104_ab/push_drv_lift_g3"
STAMP = "benchmarks/results/20261225_0100_ab"


def _git(repo, *args):
    return subprocess.run(["git", "-C", str(repo), *args], check=True, capture_output=True, text=True).stdout


def _arm_tar(files_at: Path, arm: str, members: dict[str, bytes], prefix: str = "ab_") -> Path:
    path = files_at / f"{prefix}{arm}.tar"
    with tarfile.open(path, "w") as tar:
        for name, data in members.items():
            info = tarfile.TarInfo(name)
            info.size = len(data)
            tar.addfile(info, io.BytesIO(data))
    return path


@pytest.fixture
def repo(tmp_path):
    repo = tmp_path / "repo"
    repo.mkdir()
    _git(repo, "init", "-q", "-b", "main")
    _git(repo, "config", "user.email", "t@example.org")
    _git(repo, "config", "user.name", "t")
    (repo / ".gitignore").write_text("/.warp_cache_parts/\nbenchmarks/results/*_ab/*/relay/state.pt\n"
                                     "benchmarks/results/*_ab/*/relay/policy.onnx\n")
    _git(repo, "add", "-A")
    _git(repo, "commit", "-q", "-m", "start")
    return repo


def _window_files(tmp_path: Path) -> list[Path]:
    """Two polls' files_at: the arms' tars in the first, the cache part in the second (as the plan's job returns)."""
    iterations = b"".join(gzip.decompress((COMMITTED_ARM / "iterations.jsonl.gz").read_bytes()).splitlines(True)[:30])
    first, second = tmp_path / "poll1", tmp_path / "poll2"
    first.mkdir()
    second.mkdir()
    for arm in ("push_a", "push_b"):
        _arm_tar(first, arm, {
            f"{STAMP}/{arm}/arm.txt": f"{arm}:push:resume=policies/push;handover=1 rc=0\n".encode(),
            f"{STAMP}/{arm}/iterations.jsonl": iterations,
            f"{STAMP}/{arm}/relay/progress.csv": b"handover\n1\n",
            f"{STAMP}/{arm}/relay/state.pt": f"state of {arm}".encode() * 100,
            f"{STAMP}/{arm}/relay/policy.onnx": f"onnx of {arm}".encode(),
        })
    _arm_tar(first, "snap_push_a", {"snapshots/push_a/relay_state_of_an_older_poll": b"superseded"}, prefix="")
    (second / "warp_cache.tgz.part00").write_bytes(b"cache bytes")
    return [first, second]


def test_a_window_lands_committed_with_its_state_and_cache_in_history(repo, tmp_path, capsys):
    folders = land(_window_files(tmp_path), repo)

    assert folders == [repo / STAMP]
    head = _git(repo, "ls-tree", "-r", "--name-only", "HEAD").split()
    for arm in ("push_a", "push_b"):
        assert f"{STAMP}/{arm}/iterations.jsonl.gz" in head and f"{STAMP}/{arm}/relay/progress.csv" in head
        assert f"{STAMP}/{arm}/iterations.jsonl" not in head
        assert not (repo / STAMP / arm / "iterations.jsonl").exists()
    assert f"{STAMP}/ab_summary.csv" in head and f"{STAMP}/ab_curves.png" in head
    assert not [name for name in head if name.endswith(("state.pt", "policy.onnx")) or "warp_cache" in name]
    assert not _git(repo, "status", "--porcelain")

    ledger = {row["path"]: row for row in read_ledger(repo)}
    assert set(ledger) == {f"{STAMP}/{arm}/relay/{name}" for arm in ("push_a", "push_b")
                           for name in ("state.pt", "policy.onnx")} | {".warp_cache_parts/warp_cache.tgz.part00"}
    kept = ledger[f"{STAMP}/push_b/relay/state.pt"]["commit"]
    assert _git(repo, "show", f"{kept}:{STAMP}/push_b/relay/state.pt") == "state of push_b" * 100
    assert not (repo / STAMP / "push_a" / "relay" / "relay_state_of_an_older_poll").exists()  # its tar came


def test_an_arm_whose_tar_never_came_lands_from_its_newest_snapshot(repo, tmp_path):
    files_at = _window_files(tmp_path)
    iterations = (tmp_path / "iterations.jsonl")
    iterations.write_bytes(gzip.decompress((COMMITTED_ARM / "iterations.jsonl.gz").read_bytes()))
    for poll, state in ((files_at[0], b"older"), (files_at[1], b"newest")):  # each poll replaces the snapshot
        _arm_tar(poll, "snap_push_cut", {
            "snapshots/push_cut/state.pt": state, "snapshots/push_cut/progress.csv": b"handover\n1\n",
            "snapshots/push_cut/iterations.jsonl": iterations.read_bytes(),
            "snapshots/push_cut/config.json": b'{"args": {"gait": "push"}}'}, prefix="")
    land(files_at, repo)

    arm = repo / STAMP / "push_cut"
    assert (arm / "relay" / "state.pt").read_bytes() == b"newest"
    assert (arm / "iterations.jsonl.gz").is_file() and (arm / "relay" / "progress.csv").is_file()
    assert (arm / "arm.txt").read_text().startswith("push_cut:push snapshot")
    head = _git(repo, "ls-tree", "-r", "--name-only", "HEAD").split()
    assert f"{STAMP}/push_cut/relay/progress.csv" in head and f"{STAMP}/push_cut/relay/state.pt" not in head
    assert f"{STAMP}/push_cut/relay/state.pt" in {row["path"] for row in read_ledger(repo)}
    assert "push_cut" in (repo / STAMP / "ab_summary.csv").read_text()


def test_a_window_cut_before_any_arm_ended_lands_its_snapshots_in_a_new_ab_folder(repo, tmp_path):
    poll = tmp_path / "poll"
    poll.mkdir()
    iterations = gzip.decompress((COMMITTED_ARM / "iterations.jsonl.gz").read_bytes())
    members = {"snapshots/pump_cut/state.pt": b"s", "snapshots/pump_cut/iterations.jsonl": iterations,
               "snapshots/pump_cut/config.json": b'{"args": {"gait": "pump"}}'}
    _arm_tar(poll, "snap_pump_cut", members, prefix="")
    (folder,) = land([poll], repo)
    assert folder.name.endswith("_ab") and (folder / "pump_cut" / "relay" / "state.pt").read_bytes() == b"s"


def test_a_tar_with_a_path_outside_the_ab_folder_lands_nothing(repo, tmp_path):
    files_at = _window_files(tmp_path)
    _arm_tar(files_at[0], "push_c", {f"{STAMP}/push_c/arm.txt": b"x", "policies/push/state.pt": b"overwrite"})
    with pytest.raises(LandingError, match="ab_push_c.tar: 'policies/push/state.pt' is not under"):
        land(files_at, repo)
    assert not (repo / "benchmarks").exists() and len(_git(repo, "log", "--oneline").splitlines()) == 1
    (files_at[0] / "ab_push_c.tar").unlink()
    _arm_tar(files_at[1], "snap_push_d", {"snapshots/push_d/state.pt": b"s", "snapshots/other/state.pt": b"s"},
             prefix="")
    with pytest.raises(LandingError, match="snap_push_d.tar: 'snapshots/other/state.pt' is not under"):
        land(files_at, repo)
    assert not (repo / "benchmarks").exists()


def test_the_cli_names_a_missing_folder_and_an_empty_window(repo, tmp_path, capsys):
    assert main([str(tmp_path / "nowhere"), "--repo", str(repo)]) == 1
    assert "no such folder" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main([str(tmp_path / "empty"), "--repo", str(repo)]) == 1
    assert "no ab_<arm>.tar and no snap_<arm>.tar" in capsys.readouterr().err


def test_a_staged_index_stops_the_landing_before_anything_is_unpacked(repo, tmp_path):
    (repo / "draft.md").write_text("draft")
    _git(repo, "add", "draft.md")
    with pytest.raises(LandingError, match="staged changes.*nothing was unpacked"):
        land(_window_files(tmp_path), repo)
    assert not (repo / "benchmarks").exists()
