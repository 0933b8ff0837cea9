"""benchmarks/gpu_suite.sh turns a preset into its parts' benchmark commands (python3 replaced by a recorder,
nvidia-smi by a stand-in that names a GPU)."""

from __future__ import annotations

import itertools
import subprocess
from pathlib import Path

from .python3_recorder import install_python3_recorder, recorded_calls

REPO = Path(__file__).resolve().parents[2]


def run_suite(tmp_path: Path, *parts: str) -> list[list[str]]:
    """Run gpu_suite.sh (the GPU path) in ``tmp_path``; return the recorded python3 calls."""
    bin_dir, calls = install_python3_recorder(tmp_path)
    smi = bin_dir / "nvidia-smi"
    smi.write_text("#!/bin/sh\necho 'NVIDIA H200'\n")
    smi.chmod(0o755)
    env = {"PATH": f"{bin_dir}:/usr/bin:/bin", "HOME": str(tmp_path), "OUT": str(tmp_path / "out")}
    result = subprocess.run(["bash", str(REPO / "benchmarks" / "gpu_suite.sh"), *parts], capture_output=True,
                            text=True, env=env, cwd=tmp_path, timeout=60)
    assert result.returncode == 0, result.stderr
    return recorded_calls(calls)


def values(call: list[str], name: str) -> list[str]:
    """The words after ``name`` up to the next flag."""
    start = call.index(name) + 1
    end = next((i for i in range(start, len(call)) if call[i].startswith("--")), len(call))
    return call[start:end]


def test_issue28b_measures_what_sweep28_did_not_reach(tmp_path):
    calls = run_suite(tmp_path, "issue28b")
    modules = [(call[1], values(call, "--tag")[0].rsplit("_", 1)[-1] if "--tag" in call else "from-csv")
               for call in calls]
    assert modules == [("benchmarks.throughput", "issue28b"), ("benchmarks.throughput", "from-csv"),
                       ("benchmarks.soak", "issue28"), ("benchmarks.throughput", "big"),
                       ("benchmarks.contact_rows", "issue28")]
    sweep = calls[0]
    # the default row first (the variants' reference), the three variants, then slices:1 / slices:15 (deferred)
    assert values(sweep, "--worlds") == ["16384"] and values(sweep, "--figure-worlds") == ["16384"]
    assert values(sweep, "--wheel-models") == ["slices:9", "slices:1", "slices:15"]
    assert values(sweep, "--variants") == ["cone=elliptic train_iterations=0",
                                           "solver_iterations=3 ls_iterations=5 train_iterations=0",
                                           "ground_contacts=wheels train_iterations=0"]
    # no training and no ceiling rows (sweep28 has them); the last configuration starts early enough for ~6 min
    assert values(sweep, "--train-iterations") == ["0"] and "--ceiling" not in sweep
    assert float(values(sweep, "--max-minutes")[0]) <= 5.0
    assert values(calls[1], "--from-csv")[0].endswith("_issue28b_throughput.csv")


def test_skaters_soaks_16384_worlds_under_each_shipped_policy(tmp_path):
    calls = run_suite(tmp_path, "skaters")
    assert [call[1] for call in calls] == ["benchmarks.soak", "benchmarks.soak"]
    for call, gait in zip(calls, ("pump", "push"), strict=True):
        assert values(call, "--gait") == [gait] and values(call, "--checkpoint") == [f"policies/{gait}"]
        assert values(call, "--worlds") == ["16384"] and float(values(call, "--max-minutes")[0]) <= 1.0
        assert values(call, "--tag")[0].endswith(f"_{gait}_skaters")


def sim_options(call: list[str]) -> list[str]:
    """The NAME=VALUE items after ``--sim`` in one call."""
    if "--sim" not in call:
        return []
    return list(itertools.takewhile(lambda arg: not arg.startswith("--"), call[call.index("--sim") + 1:]))


def test_skaters_solimp_soaks_each_policy_with_stiffer_contacts(tmp_path):
    calls = run_suite(tmp_path, "skaters_solimp")
    assert [call[1] for call in calls] == ["benchmarks.soak", "benchmarks.soak"]
    for call, gait in zip(calls, ("pump", "push"), strict=True):
        assert values(call, "--checkpoint") == [f"policies/{gait}"] and values(call, "--worlds") == ["16384"]
        assert sim_options(call) == ["contact_solimp_dmin=0.95", "contact_solimp_dmax=0.99"]
        assert values(call, "--tag")[0].endswith(f"_{gait}_skaters_solimp")


def test_skaters_dt150_soaks_each_policy_with_three_substeps_per_control_step(tmp_path):
    calls = run_suite(tmp_path, "skaters_dt150")
    assert [call[1] for call in calls] == ["benchmarks.soak", "benchmarks.soak"]
    for call, gait in zip(calls, ("pump", "push"), strict=True):
        assert values(call, "--checkpoint") == [f"policies/{gait}"] and values(call, "--worlds") == ["16384"]
        physics_dt, decimation = sim_options(call)
        assert physics_dt.startswith("physics_dt=") and decimation == "decimation=3"
        assert float(physics_dt.split("=")[1]) * 3 == 0.02  # the policies' control period, exactly
        assert values(call, "--tag")[0].endswith(f"_{gait}_skaters_dt150")


def test_skaters_soaks_leave_a_minute_past_their_budget_for_the_build(tmp_path):
    # a 16384-world soak spends ~45 s before its first timed step on the H200 (soak28: 137 s for 92.5 s of steps);
    # under a 90 s cap a 45 s budget wrote no JSON in the eleventh session's window
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    caps = tmp_path / "caps.txt"
    stand_in = bin_dir / "timeout"
    stand_in.write_text(f'#!/bin/sh\necho "$1" >> {caps}\nshift\nexec "$@"\n')
    stand_in.chmod(0o755)
    calls = run_suite(tmp_path, "skaters", "skaters_solimp")
    soak_caps = [int(c) for c in caps.read_text().split()][-len(calls):]
    assert len(calls) == 4
    for call, cap in zip(calls, soak_caps, strict=True):
        assert cap >= 60.0 * float(values(call, "--max-minutes")[0]) + 60


def test_train150_times_training_at_16384_worlds_with_and_without_150_hz_physics(tmp_path):
    (call,) = run_suite(tmp_path, "train150")
    assert call[1] == "benchmarks.throughput"
    assert values(call, "--worlds") == ["16384"] == values(call, "--figure-worlds")
    assert values(call, "--wheel-models") == ["slices:9"]
    # training stays on for the variant too (issue 28's target is the training rate)
    assert int(values(call, "--train-iterations")[0]) > 0
    assert values(call, "--variants") == ["physics_dt=0.006666666666666667 decimation=3"]
    assert values(call, "--tag")[0].endswith("_train150")
