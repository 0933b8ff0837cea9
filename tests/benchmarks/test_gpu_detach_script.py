"""benchmarks/gpu_detach.sh: a detached job outlives its start, and polls bring home its finished files once and a
snapshot of each train.py run still going (python3 replaced by a recorder)."""

from __future__ import annotations

import os
import subprocess
import sys
import tarfile
import time
from pathlib import Path

from .python3_recorder import install_python3_recorder, recorded_calls

REPO = Path(__file__).resolve().parents[2]


def detach(tmp_path: Path, *args: str, out: str = "out", python3: str | None = None) -> subprocess.CompletedProcess:
    bin_dir, _ = install_python3_recorder(tmp_path)  # a hand-over that writes nothing
    if python3 is not None:  # another stand-in in the recorder's place
        (bin_dir / "python3").write_text(python3)
    env = {"PATH": f"{bin_dir}:/usr/bin:/bin", "HOME": str(tmp_path), "DETACH_ROOT": str(tmp_path / "jobs"),
           "AB_RUNS": str(tmp_path / "ab_runs"), "RELAY_RUNS": str(tmp_path / "relay_runs"),
           "AB_RELAYS": str(tmp_path / "relays"), "OUT": str(tmp_path / out)}
    return subprocess.run(["bash", str(REPO / "benchmarks" / "gpu_detach.sh"), *args], capture_output=True,
                          text=True, env=env, timeout=60)


def backdate_start(tmp_path: Path, name: str, seconds: float) -> None:
    """Make job ``name`` look started ``seconds`` ago (its checkpoints must be newer than its start and 10 s old)."""
    (tmp_path / "jobs" / name / "started").write_text(f"{int(time.time() - seconds)}\n")


def write_checkpoints(run: Path, age_s: float, iterations: tuple[int, ...] = (20,)) -> None:
    """A train.py run folder whose checkpoints were saved ``age_s`` seconds ago."""
    run.mkdir(parents=True)
    for it in iterations:
        (run / f"model_{it}.pt").write_text("ckpt")
        os.utime(run / f"model_{it}.pt", (time.time() - age_s, time.time() - age_s))
    (run / "iterations.jsonl").write_text('{"iteration": 20}\n')


def test_a_detached_job_runs_on_and_its_files_come_home_once(tmp_path):
    flag = tmp_path / "go"
    started = detach(tmp_path, "start", "job", f'while [ ! -f {flag} ]; do sleep 0.2; done; echo r > "$OUT/a.tar"; '
                     "exit 3")
    assert started.returncode == 0, started.stderr
    running = detach(tmp_path, "poll", "job", "--wait", "1", out="out1")
    assert running.returncode == 0, running.stderr
    assert (tmp_path / "out1" / "status_job.txt").read_text().startswith("job job: running")
    assert not (tmp_path / "out1" / "a.tar").exists()
    again = detach(tmp_path, "start", "job", "true")  # a second job of the same name is refused while it runs
    assert again.returncode == 2 and "still running" in again.stderr
    flag.touch()
    ended = detach(tmp_path, "poll", "job", "--wait", "20", out="out2")
    assert ended.returncode == 0, ended.stderr
    assert "ended, rc 3" in (tmp_path / "out2" / "status_job.txt").read_text()
    assert (tmp_path / "out2" / "a.tar").read_text() == "r\n"
    later = detach(tmp_path, "poll", "job", "--wait", "1", out="out3")
    assert later.returncode == 0 and sorted(p.name for p in (tmp_path / "out3").iterdir()) == ["status_job.txt"]


def test_a_poll_snapshots_the_newest_settled_checkpoint_of_each_run_still_going(tmp_path):
    flag = tmp_path / "go"
    run = tmp_path / "ab_runs" / "push" / "arm1"
    run.mkdir(parents=True)
    old = time.time() - 60
    for it in (10, 20):
        (run / f"model_{it}.pt").write_text("ckpt")
        os.utime(run / f"model_{it}.pt", (old + it, old + it))
    (run / "model_30.pt").write_text("being written")  # too young: it may still be being written
    (run / "iterations.jsonl").write_text('{"iteration": 20}\n')
    relay = tmp_path / "relays" / "arm1"
    relay.mkdir(parents=True)
    (relay / "progress.csv").write_text("hand_over\n6\n")
    done = tmp_path / "ab_runs" / "push" / "arm2"  # ended: its own tar is in the job's OUT, no snapshot
    done.mkdir(parents=True)
    (done / "model_5.pt").write_text("ckpt")
    os.utime(done / "model_5.pt", (old, old))
    detach(tmp_path, "start", "job", f'echo t > "$OUT/ab_arm2.tar"; while [ ! -f {flag} ]; do sleep 0.2; done')
    backdate_start(tmp_path, "job", 120)
    time.sleep(0.5)
    polled = detach(tmp_path, "poll", "job", "--wait", "1")
    flag.touch()
    assert polled.returncode == 0, polled.stderr
    rows = recorded_calls(tmp_path / "calls.txt")
    handovers = [row for row in rows if row[:3] == ["-m", "newton_skate.relay", "handover"]]
    assert len(handovers) == 1
    (call,) = handovers
    snap = tmp_path / "jobs" / "job" / "snapshots" / "arm1"
    assert call[call.index("--run") + 1] == str(run) and call[call.index("--out") + 1] == str(snap)
    assert call[call.index("--checkpoint") + 1] == str(run / "model_20.pt") and "--no-eval" in call
    out = tmp_path / "out"
    assert (out / "ab_arm2.tar").is_file()
    with tarfile.open(out / "snap_arm1.tar") as tar:  # the relay folder it continues, and its curves
        names = set(tar.getnames())
    assert {"snapshots/arm1/progress.csv", "snapshots/arm1/iterations.jsonl"} <= names
    assert "snapshots: arm1@model_20" in (out / "status_job.txt").read_text()


def test_a_poll_leaves_alone_the_runs_of_an_earlier_job(tmp_path):
    """/tmp/ab_runs outlives the job that trained there: a run whose checkpoints predate this job's start is not
    this job's and is not handed over (that cost a minute of GPU time); one saved since the start is."""
    flag = tmp_path / "go"
    write_checkpoints(tmp_path / "ab_runs" / "push" / "stale", age_s=300)
    write_checkpoints(tmp_path / "ab_runs" / "push" / "fresh", age_s=60)
    detach(tmp_path, "start", "job", f"while [ ! -f {flag} ]; do sleep 0.2; done")
    backdate_start(tmp_path, "job", 120)
    polled = detach(tmp_path, "poll", "job", "--wait", "1")
    flag.touch()
    assert polled.returncode == 0, polled.stderr
    handed = [row[row.index("--run") + 1] for row in recorded_calls(tmp_path / "calls.txt") if "handover" in row]
    assert handed == [str(tmp_path / "ab_runs" / "push" / "fresh")]
    out = tmp_path / "out"
    assert (out / "snap_fresh.tar").is_file() and not (out / "snap_stale.tar").exists()
    assert "snapshots: fresh@model_20\n" in (out / "status_job.txt").read_text()


HANDOVER_BARRIER = """#!{python}
# a hand-over that waits until {count} hand-overs have begun (or {timeout} s), writes state.pt, fails for arm b
import pathlib, sys, time
args = sys.argv[1:]
events = pathlib.Path({events!r})
if args[:3] == ["-m", "newton_skate.relay", "handover"]:
    arm = pathlib.Path(args[args.index("--run") + 1]).name
    with events.open("a") as f:
        f.write(f"begin {{arm}}\\n")
    deadline = time.time() + {timeout}
    while events.read_text().count("begin") < {count} and time.time() < deadline:
        time.sleep(0.05)
    with events.open("a") as f:
        f.write(f"end {{arm}}\\n")
    if arm == "b":
        sys.exit("boom")
    (pathlib.Path(args[args.index("--out") + 1]) / "state.pt").write_text(arm)
"""


def test_the_hand_overs_of_one_poll_run_side_by_side_within_the_free_slots(tmp_path):
    """Five hand-overs one after another took ~225 s: they now all begin before any ends. The job's own four files
    leave three slots: runs a, b, c (name order) are handed over, d and the relay run are not; b fails."""
    flag = tmp_path / "go"
    for arm in ("a", "b", "c", "d"):
        write_checkpoints(tmp_path / "ab_runs" / "push" / arm, age_s=30)
    write_checkpoints(tmp_path / "relay_runs" / "pump" / "r", age_s=30)
    detach(tmp_path, "start", "job", 'for i in 1 2 3 4; do echo $i > "$OUT/f$i.tar"; done; '
                                     f"while [ ! -f {flag} ]; do sleep 0.2; done")
    backdate_start(tmp_path, "job", 120)
    last = tmp_path / "jobs" / "job" / "out" / "f4.tar"
    for _ in range(100):  # until the job's files are written
        if last.exists():
            break
        time.sleep(0.05)
    events = tmp_path / "events.txt"
    barrier = HANDOVER_BARRIER.format(python=sys.executable, count=3, timeout=10, events=str(events))
    polled = detach(tmp_path, "poll", "job", "--wait", "0", python3=barrier)
    flag.touch()
    assert polled.returncode == 0, polled.stderr
    lines = events.read_text().split()
    kinds = lines[0::2]
    assert kinds == ["begin"] * 3 + ["end"] * 3  # sequential: begin a, end a (after the timeout), begin b, ...
    assert sorted(lines[1::2][:3]) == ["a", "b", "c"]
    out = tmp_path / "out"
    assert sorted(p.name for p in out.iterdir()) == ["f1.tar", "f2.tar", "f3.tar", "f4.tar", "snap_a.tar",
                                                     "snap_c.tar", "status_job.txt"]
    for arm in ("a", "c"):
        with tarfile.open(out / f"snap_{arm}.tar") as tar:
            assert {f"snapshots/{arm}/state.pt", f"snapshots/{arm}/iterations.jsonl"} <= set(tar.getnames())
            assert tar.extractfile(f"snapshots/{arm}/state.pt").read() == arm.encode()
    status = (out / "status_job.txt").read_text()
    assert "snapshots: a@model_20 b: hand-over failed: boom c@model_20\n" in status


def test_bad_names_and_unknown_jobs_are_refused(tmp_path):
    bad = detach(tmp_path, "start", "a/b", "true")
    assert bad.returncode == 2 and "must be letters" in bad.stderr
    unknown = detach(tmp_path, "poll", "nothing")
    assert unknown.returncode == 2 and "no job 'nothing'" in unknown.stderr
