"""benchmarks/gpu_detach.sh: a detached job outlives its start, and polls bring home its finished files once and a
snapshot of each train.py run still going (python3 replaced by a recorder)."""

from __future__ import annotations

import os
import subprocess
import tarfile
import time
from pathlib import Path

from .python3_recorder import install_python3_recorder, recorded_calls

REPO = Path(__file__).resolve().parents[2]


def detach(tmp_path: Path, *args: str, out: str = "out") -> subprocess.CompletedProcess:
    bin_dir, _ = install_python3_recorder(tmp_path)  # a hand-over that writes nothing
    env = {"PATH": f"{bin_dir}:/usr/bin:/bin", "HOME": str(tmp_path), "DETACH_ROOT": str(tmp_path / "jobs"),
           "AB_RUNS": str(tmp_path / "ab_runs"), "RELAY_RUNS": str(tmp_path / "relay_runs"),
           "AB_RELAYS": str(tmp_path / "relays"), "OUT": str(tmp_path / out)}
    return subprocess.run(["bash", str(REPO / "benchmarks" / "gpu_detach.sh"), *args], capture_output=True,
                          text=True, env=env, timeout=60)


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


def test_bad_names_and_unknown_jobs_are_refused(tmp_path):
    bad = detach(tmp_path, "start", "a/b", "true")
    assert bad.returncode == 2 and "must be letters" in bad.stderr
    unknown = detach(tmp_path, "poll", "nothing")
    assert unknown.returncode == 2 and "no job 'nothing'" in unknown.stderr
