"""benchmarks/gpu_ab.sh turns each arm spec into the train.py command it runs (python3 replaced by a recorder)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from .python3_recorder import install_python3_recorder, recorded_calls

REPO = Path(__file__).resolve().parents[2]


def run_ab(tmp_path: Path, *arms: str, options: tuple[str, ...] = (), log: str = "",
           env_extra: dict | None = None) -> list[list[str]]:
    """Run gpu_ab.sh (with ``options``) and a ``python3`` on PATH that records its arguments (and prints ``log``);
    return the train.py calls. Branch relay folders (``handover=1``) go to ``tmp_path/relays``."""
    bin_dir, calls = install_python3_recorder(tmp_path, stdout=log)
    env = {"PATH": f"{bin_dir}:/usr/bin:/bin", "HOME": str(tmp_path), "AB_RELAYS": str(tmp_path / "relays"),
           **(env_extra or {})}
    result = subprocess.run(["bash", str(REPO / "benchmarks" / "gpu_ab.sh"), "--minutes", "1", "--envs", "64",
                             "--out", str(tmp_path / "out"), "--cache", str(tmp_path / "cache"),
                             "--results", str(tmp_path / "results"), *options, *arms],
                            capture_output=True, text=True, env=env, timeout=60)
    assert result.returncode == 0, result.stderr
    rows = recorded_calls(calls)
    return [row for row in rows if row and row[0] == "train.py"]


def flag(call: list[str], name: str) -> list[str]:
    """Every value given to ``name`` in one call."""
    return [call[i + 1] for i, arg in enumerate(call[:-1]) if arg == name]


def test_arm_specs_become_train_arguments(tmp_path):
    calls = run_ab(tmp_path, "plain:pump",
                   "branch:push:resume=policies/push;env.reward_params.sigma_lin_vel=1.0;num_envs=128")
    by_name = {flag(call, "--run-name")[0]: call for call in calls}
    assert set(by_name) == {"plain", "branch"}
    plain, branch = by_name["plain"], by_name["branch"]
    assert flag(plain, "--gait") == ["pump"] and flag(plain, "--num-envs") == ["64"]
    assert flag(plain, "--resume") == [] and flag(plain, "--set") == []
    # resume= branches the arm off a relay folder; it is not a config override
    assert flag(branch, "--resume") == ["policies/push"]
    assert flag(branch, "--set") == ["env.reward_params.sigma_lin_vel=1.0"]
    assert flag(branch, "--num-envs") == ["128"] and flag(branch, "--gait") == ["push"]
    for arm in ("plain", "branch"):  # each arm's keep folder comes back as one tar
        assert (tmp_path / "out" / f"ab_{arm}.tar").is_file()
        assert (tmp_path / "results" / arm / "arm.txt").read_text().startswith(arm)


def test_each_arm_keeps_warps_module_lines_so_a_window_reads_what_the_cache_saved(tmp_path):
    log = ("Module newton._src.geometry.bvh b8a138d load on device 'cuda:0' took 1.03 ms  (cached)\n"
           + "iteration line\n" * 100
           + "Module newton_skate.kernels.resets a5ae7a8 load on device 'cuda:0' took 2201.50 ms  (compiled)\n")
    (call,) = run_ab(tmp_path, "plain:pump", log=log)
    # train.py prints Warp's module lines only with --verbose (its quiet output raises Warp's log level): the
    # 2026-12-25 window's module_loads.log files were empty without it
    assert "--verbose" in call
    kept = (tmp_path / "results" / "plain" / "module_loads.log").read_text().splitlines()
    assert [line.split()[1] for line in kept] == ["newton._src.geometry.bvh", "newton_skate.kernels.resets"]
    assert "bvh" not in (tmp_path / "results" / "plain" / "train_tail.log").read_text()  # the tail misses the head


@pytest.mark.parametrize("detached, parts", [(False, "1"), (True, "4")])
def test_the_cache_takes_the_slots_the_tars_leave_unless_polls_bring_it(tmp_path, detached, parts):
    (tmp_path / "out").mkdir()
    for index in range(6):  # six arms' tars already there: with this arm's, 7 of the 8 files that come back
        (tmp_path / "out" / f"ab_earlier{index}.tar").write_bytes(b"")
    run_ab(tmp_path, "arm:pump", options=("--pack-cache",), env_extra={"GPU_DETACHED": "1"} if detached else {})
    (pack,) = [call for call in recorded_calls(tmp_path / "calls.txt") if "pack-cache" in call]
    assert pack[pack.index("--max-parts") + 1] == parts  # a detached job's polls bring more than one call's 8


def test_a_handover_branch_trains_and_returns_a_copy_of_the_relay_folder(tmp_path):
    source = tmp_path / "policies" / "push"
    source.mkdir(parents=True)
    (source / "progress.csv").write_text("hand_over\n6\n")
    calls = run_ab(tmp_path, f"branch:push:resume={source};handover=1;env.reward_params.sigma_lin_vel=1.0")
    (call,) = calls
    copy = tmp_path / "relays" / "branch"
    # it resumes from and hands over to the copy, never to the relay folder it branched off
    assert flag(call, "--resume") == [str(copy)] and flag(call, "--handover") == [str(copy)]
    assert (copy / "progress.csv").read_text() == "hand_over\n6\n"
    assert flag(call, "--set") == ["env.reward_params.sigma_lin_vel=1.0"]
    kept = tmp_path / "results" / "branch" / "relay" / "progress.csv"
    assert kept.is_file()  # the branch's relay folder comes back in the arm's tar
    assert (source / "progress.csv").read_text() == "hand_over\n6\n"


def test_a_fresh_arm_with_handover_new_starts_a_relay_in_an_empty_folder(tmp_path):
    stale = tmp_path / "relays" / "fresh"
    stale.mkdir(parents=True)
    (stale / "state.pt").write_text("an older arm's state")
    (call,) = run_ab(tmp_path, "fresh:push:handover=new;env.reward_weight_unit=step")
    assert flag(call, "--resume") == [] and flag(call, "--handover") == [str(stale)]
    assert flag(call, "--set") == ["env.reward_weight_unit=step"]
    assert not (stale / "state.pt").exists()  # a new relay: nothing of an older arm is handed over to
    assert (tmp_path / "results" / "fresh" / "relay").is_dir()


def test_trials_set_the_handover_evaluation_of_the_arms_that_hand_over(tmp_path):
    source = tmp_path / "policies" / "push"
    source.mkdir(parents=True)
    arms = ("plain:pump", f"branch:push:resume={source};handover=1", "fresh:pump:handover=new")
    by_name = {flag(call, "--run-name")[0]: call for call in run_ab(tmp_path, *arms)}
    assert flag(by_name["branch"], "--handover-trials") == ["16"] == flag(by_name["fresh"], "--handover-trials")
    assert flag(by_name["plain"], "--handover-trials") == []  # no hand-over, no evaluation
    by_name = {flag(call, "--run-name")[0]: call for call in run_ab(tmp_path, *arms, options=("--trials", "1"))}
    assert flag(by_name["branch"], "--handover-trials") == ["1"] == flag(by_name["fresh"], "--handover-trials")
    for bad in ("0", "two"):
        result = subprocess.run(["bash", str(REPO / "benchmarks" / "gpu_ab.sh"), "--trials", bad, "plain:pump"],
                                capture_output=True, text=True, env={"PATH": "/usr/bin:/bin", "HOME": str(tmp_path)},
                                timeout=30)
        assert result.returncode == 2 and f"--trials needs a positive whole number, got '{bad}'" in result.stderr


def test_fresh_d_becomes_the_flag_and_needs_a_relay_folder(tmp_path):
    source = tmp_path / "policies" / "push"
    source.mkdir(parents=True)
    (call,) = run_ab(tmp_path, f"newd:push:resume={source};handover=1;fresh_d=1;env.task_reward_gain=20")
    assert "--fresh-discriminator" in call and flag(call, "--set") == ["env.task_reward_gain=20"]
    result = subprocess.run(["bash", str(REPO / "benchmarks" / "gpu_ab.sh"), "lone:push:fresh_d=1"],
                            capture_output=True, text=True, env={"PATH": "/usr/bin:/bin", "HOME": str(tmp_path)},
                            timeout=30)
    assert result.returncode == 2 and "fresh_d=1 needs resume=DIR" in result.stderr


def test_handover_new_with_a_relay_folder_is_refused(tmp_path):
    arm = "x:push:resume=policies/push;handover=new"
    result = subprocess.run(["bash", str(REPO / "benchmarks" / "gpu_ab.sh"), arm], capture_output=True, text=True,
                            env={"PATH": "/usr/bin:/bin", "HOME": str(tmp_path)}, timeout=30)
    assert result.returncode == 2 and "handover=new starts a new relay" in result.stderr


def test_a_handover_without_a_relay_folder_is_refused(tmp_path):
    result = subprocess.run(["bash", str(REPO / "benchmarks" / "gpu_ab.sh"), "lost:push:handover=1"],
                            capture_output=True, text=True, env={"PATH": "/usr/bin:/bin", "HOME": str(tmp_path)},
                            timeout=30)
    assert result.returncode == 2 and "handover=1 needs resume=DIR" in result.stderr


def test_bad_arguments_are_refused(tmp_path):
    result = subprocess.run(["bash", str(REPO / "benchmarks" / "gpu_ab.sh"), "--bogus"], capture_output=True,
                            text=True, env={"PATH": "/usr/bin:/bin", "HOME": str(tmp_path)}, timeout=30)
    assert result.returncode == 2 and "unknown option '--bogus'" in result.stderr


def test_gpu_ab_relay_counts_arms_against_the_files_that_come_back(tmp_path):
    def run(*args):
        return subprocess.run(["bash", str(REPO / "benchmarks" / "gpu_ab_relay.sh"), *args], capture_output=True,
                              text=True, env={"PATH": "/usr/bin:/bin", "HOME": str(tmp_path)}, timeout=30)

    both = run("a:pump", "b:pump", "c:pump", "d:pump", "e:pump")  # 2 gaits x 2 files + 5 arms > 8
    assert both.returncode == 2 and "at most 4 arms beside the relay of 2 gait(s)" in both.stderr
    pump_only = run("--relay", "pump", *[f"a{i}:push" for i in range(7)])
    assert pump_only.returncode == 2 and "at most 6 arms beside the relay of 1 gait(s)" in pump_only.stderr


def test_gpu_warm_compiles_each_gait_on_a_copy_of_its_relay(tmp_path):
    bin_dir, calls = install_python3_recorder(tmp_path)
    relays = tmp_path / "relays"
    env = {"PATH": f"{bin_dir}:/usr/bin:/bin", "HOME": str(tmp_path), "WARM_RELAYS": str(relays),
           "OUT": str(tmp_path / "out")}
    result = subprocess.run(["bash", str(REPO / "benchmarks" / "gpu_warm.sh"), "--envs", "16", "--cache",
                             str(tmp_path / "cache"), "pump", "push"], capture_output=True, text=True, env=env,
                            timeout=60)
    assert result.returncode == 0, result.stderr
    rows = recorded_calls(calls)
    trains = {flag(row, "--gait")[0]: row for row in rows if row and row[0] == "train.py"}
    assert set(trains) == {"pump", "push"}
    for gait, call in trains.items():
        copy = str(relays / gait)
        # it hands over to a copy, never to policies/<gait>, and trains one iteration at the given size
        assert flag(call, "--handover") == [copy] and flag(call, "--max-iterations") == ["1"]
        assert flag(call, "--num-envs") == ["16"] and flag(call, "--handover-trials") == ["1"]
        if (REPO / "policies" / gait / "state.pt").is_file():
            assert flag(call, "--resume") == [copy] and (relays / gait / "state.pt").is_file()
    packs = [row for row in rows if row[:3] == ["-m", "newton_skate.relay", "pack-cache"]]
    assert len(packs) == 1 and flag(packs[0], "--max-parts") == ["8"]


def test_gpu_warm_refuses_an_unknown_argument(tmp_path):
    result = subprocess.run(["bash", str(REPO / "benchmarks" / "gpu_warm.sh"), "walk"], capture_output=True,
                            text=True, env={"PATH": "/usr/bin:/bin", "HOME": str(tmp_path)}, timeout=30)
    assert result.returncode == 2 and "unknown argument 'walk'" in result.stderr
