"""benchmarks.branch_points: an arm's ignored relay state survives in history and comes back byte for byte."""

from __future__ import annotations

import subprocess

import pytest

from benchmarks.branch_points import LEDGER, BranchPointError, keep, main, read_ledger, restore


def _git(repo, *args):
    return subprocess.run(["git", "-C", str(repo), *args], check=True, capture_output=True, text=True).stdout


@pytest.fixture
def repo(tmp_path):
    _git(tmp_path, "init", "-q", "-b", "main")
    _git(tmp_path, "config", "user.email", "t@example.org")
    _git(tmp_path, "config", "user.name", "t")
    (tmp_path / ".gitignore").write_text("results/*_ab/*/relay/state.pt\nresults/*_ab/*/relay/policy.onnx\n")
    relay = tmp_path / "results" / "20261224_ab" / "push_g3" / "relay"
    relay.mkdir(parents=True)
    (relay / "policy_contract.json").write_text("{}")
    (relay / "state.pt").write_bytes(b"\x00state" * 1000)
    (relay / "policy.onnx").write_bytes(b"onnx-bytes")
    _git(tmp_path, "add", "-A")
    _git(tmp_path, "commit", "-q", "-m", "arm results")
    return tmp_path


def test_kept_files_leave_the_tree_and_come_back_from_history(repo):
    relay = repo / "results" / "20261224_ab" / "push_g3" / "relay"
    state = (relay / "state.pt").read_bytes()
    commit = keep([relay], repo=repo)

    assert "state.pt" in _git(repo, "ls-tree", "-r", "--name-only", commit)
    head_files = _git(repo, "ls-tree", "-r", "--name-only", "HEAD").split()
    assert not [name for name in head_files if name.endswith(("state.pt", "policy.onnx"))]
    assert str(LEDGER) in head_files and not _git(repo, "status", "--porcelain")
    rows = read_ledger(repo)
    assert {row["path"].split("/")[-1] for row in rows} == {"state.pt", "policy.onnx"}
    assert all(row["commit"] == commit for row in rows)

    # a fresh checkout has no ignored files: only history holds them
    (relay / "state.pt").unlink()
    (relay / "policy.onnx").write_bytes(b"changed")
    written = restore([relay], repo=repo)
    assert sorted(path.name for path in written) == ["policy.onnx", "state.pt"]
    assert (relay / "state.pt").read_bytes() == state and (relay / "policy.onnx").read_bytes() == b"onnx-bytes"
    assert restore([relay], repo=repo) == []  # in place: nothing rewritten


def test_a_folder_without_state_or_with_staged_work_is_refused(repo):
    empty = repo / "results" / "20261224_ab" / "pump" / "relay"
    empty.mkdir(parents=True)
    with pytest.raises(BranchPointError, match="no state.pt and no warp_cache"):
        keep([empty], repo=repo)
    (repo / "notes.md").write_text("draft")
    _git(repo, "add", "notes.md")
    with pytest.raises(BranchPointError, match="staged changes"):
        keep([repo / "results" / "20261224_ab" / "push_g3" / "relay"], repo=repo)
    assert len(_git(repo, "log", "--oneline").splitlines()) == 1


def test_restore_names_an_unkept_folder_and_a_ledger_that_disagrees(repo, capsys, monkeypatch):
    relay = repo / "results" / "20261224_ab" / "push_g3" / "relay"
    keep([relay], repo=repo)
    with pytest.raises(BranchPointError, match="not in .*branch_points.csv"):
        restore([repo / "results" / "20261224_ab" / "other" / "relay"], repo=repo)

    ledger = repo / LEDGER
    rows = ledger.read_text().splitlines()
    rows[1] = rows[1].replace(rows[1].split(",")[1], "0" * 64)
    ledger.write_text("\n".join(rows) + "\n")
    (relay / "state.pt").unlink()
    (relay / "policy.onnx").unlink()
    with pytest.raises(BranchPointError, match="sha256 differs"):
        restore([relay], repo=repo)
    monkeypatch.chdir(repo)
    assert main(["restore", "results/20261224_ab/push_g3/relay"]) == 1  # the CLI reports, never raises
    assert "sha256 differs" in capsys.readouterr().err


def test_the_kernel_cache_parts_are_kept_and_restored_like_a_relay_folder(repo):
    parts = repo / ".warp_cache_parts"
    parts.mkdir()
    (repo / ".gitignore").write_text((repo / ".gitignore").read_text() + "/.warp_cache_parts/\n")
    _git(repo, "commit", "-q", "-am", "ignore the cache parts")
    for index, payload in enumerate((b"first-half", b"second-half")):
        (parts / f"warp_cache.tgz.part{index:02d}").write_bytes(payload)
    keep([parts], repo=repo)
    assert sorted(row["path"] for row in read_ledger(repo)) == [".warp_cache_parts/warp_cache.tgz.part00",
                                                                ".warp_cache_parts/warp_cache.tgz.part01"]
    for part in parts.iterdir():
        part.unlink()
    restore([parts], repo=repo)
    assert (parts / "warp_cache.tgz.part01").read_bytes() == b"second-half"
