"""benchmarks/train_curves.py reads rsl-rl's console blocks and summarizes start vs end."""

from __future__ import annotations

import pytest

from benchmarks.train_curves import parse_log, summarize


def _block(it: int, d_ref: float, d_pi: float, length: float) -> str:
    return (f"\x1b[1m  Learning iteration {it}/3  \x1b[0m\n\n"
            f"  Steps per second: {50000 + it}\n  Collection time: 1.25s\n"
            f"  Mean amp_d_ref loss: {d_ref}\n  Mean amp_d_pi loss: {d_pi}\n"
            f"  Mean episode length: {length}\n  Episode_Reward/energy: -1.2e-3\n")


def test_parse_and_summarize(tmp_path):
    log = tmp_path / "run.log"
    log.write_text("start line\n" + "".join(_block(i, 1.0 + i, -1.0 - i, 10.0 * (i + 1)) for i in range(3)))
    rows = parse_log(log)
    assert [r["iteration"] for r in rows] == [0, 1, 2]
    assert rows[1]["Steps per second"] == 50001 and rows[2]["Collection time"] == 1.25
    assert rows[0]["Episode_Reward/energy"] == -1.2e-3
    summary = summarize(rows, window=1)
    assert summary["D(ref) - D(pi)"] == (2.0, 6.0)
    assert summary["episode length"] == (10.0, 30.0)


def test_not_a_log_is_rejected(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.log"):
        parse_log(tmp_path / "missing.log")
    (tmp_path / "other.log").write_text("hello\n")
    with pytest.raises(ValueError, match="no 'Learning iteration' blocks"):
        parse_log(tmp_path / "other.log")
