"""The shared command-line helpers (newton_skate/cli.py): cleanup of half-made folders, one-line error text,
checkpoint resolution, CPU-sized evaluation defaults, quiet Warp start-up and rsl-rl's code-state hook."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import torch

from newton_skate.checkpoints.files import resolve_checkpoint
from newton_skate.cli import CliError, error_line, remove_on_failure
from newton_skate.eval.evaluation import EvalArgs, plan_evaluation


def test_failed_block_removes_the_folder_and_the_parents_it_made(tmp_path):
    run = tmp_path / "logs" / "pump" / "run"
    with pytest.raises(RuntimeError), remove_on_failure(run, keep="model_*.pt"):
        run.mkdir(parents=True)
        (run / "config.json").write_text("{}")
        raise RuntimeError("env build failed")
    assert not (tmp_path / "logs").exists()


def test_interrupted_block_keeps_a_folder_with_outputs_and_one_that_existed(tmp_path):
    run = tmp_path / "logs" / "pump" / "run"
    with pytest.raises(KeyboardInterrupt), remove_on_failure(run, keep="model_*.pt"):
        run.mkdir(parents=True)
        (run / "model_3.pt").write_bytes(b"x")
        raise KeyboardInterrupt
    assert (run / "model_3.pt").is_file()
    earlier = tmp_path / "earlier"
    earlier.mkdir()
    with pytest.raises(ValueError), remove_on_failure(earlier, keep="metrics.json"):
        raise ValueError("bad")
    assert earlier.is_dir()


def test_error_line_is_one_line_and_flags_unexpected_errors():
    assert error_line(CliError("--num-envs must be a positive integer, got 0")) == (
        "--num-envs must be a positive integer, got 0")
    assert error_line(FileNotFoundError(2, "No such file or directory", "x.pt")) == "x.pt: no such file or directory"
    line = error_line(RuntimeError("kernel failed\n  at line 3"))
    assert "\n" not in line and line.startswith("RuntimeError: kernel failed at line 3") and "--verbose" in line


def _save(path: Path, gait: str) -> Path:
    torch.save({"actor_state_dict": {}, "iter": 0, "infos": {"newton_skate": {"gait": gait}}}, path)
    return path


def test_run_folder_resolves_to_its_latest_checkpoint(tmp_path, capsys):
    for iteration in (2, 10, 9):
        _save(tmp_path / f"model_{iteration}.pt", "pump")
    (tmp_path / "model_best.pt").write_bytes(b"not an iteration")  # ignored: no iteration number
    assert resolve_checkpoint(tmp_path, gait="pump") == tmp_path / "model_10.pt"
    assert "model_10.pt (the latest of 3" in capsys.readouterr().out
    with pytest.raises(CliError, match="checkpoint of the pump gait, this run is --gait push"):
        resolve_checkpoint(tmp_path / "model_2.pt", gait="push")
    stale = tmp_path / "stale.pt"
    torch.save({"actor_state_dict": {}, "infos": {"newton_skate": {"gait": "pump", "layout_signature": "0" * 16}}},
               stale)
    with pytest.raises(CliError, match="another observation/action layout"):
        resolve_checkpoint(stale, gait="pump")  # refused before an env is built, not after
    torch.save({"model_state_dict": {}}, tmp_path / "other.pt")
    with pytest.raises(CliError, match="not an rsl-rl checkpoint"):
        resolve_checkpoint(tmp_path / "other.pt", gait="pump")


def test_push_evaluation_runs_mujoco_by_default_and_newton_on_request(tmp_path):
    push = plan_evaluation(EvalArgs(gait="push", device="cpu", out_root=tmp_path))
    assert push.engine == "mujoco"
    assert plan_evaluation(EvalArgs(gait="push", engine="newton", device="cpu", out_root=tmp_path)).engine == "newton"
    assert plan_evaluation(EvalArgs(gait="pump", device="cpu", out_root=tmp_path)).engine == "newton"
    assert not any(tmp_path.iterdir())  # planning writes nothing


def test_cpu_evaluation_defaults_to_a_smoke_size_unless_full_or_given(tmp_path):
    small = plan_evaluation(EvalArgs(gait="pump", device="cpu", out_root=tmp_path))
    assert small.reduced and (small.trials, small.time_scale) == (1, 0.25)
    full = plan_evaluation(EvalArgs(gait="pump", device="cpu", full=True, out_root=tmp_path))
    assert not full.reduced and (full.trials, full.time_scale) == (None, 1.0)  # None: the protocols' 64 / 16
    given = plan_evaluation(EvalArgs(gait="pump", device="cpu", trials=4, time_scale=0.5, out_root=tmp_path))
    assert not given.reduced and (given.trials, given.time_scale) == (4, 0.5)
    half = plan_evaluation(EvalArgs(gait="pump", device="cpu", trials=4, out_root=tmp_path))
    assert half.reduced and (half.trials, half.time_scale) == (4, 0.25)


QUIET_PROBE = """
import sys
from newton_skate.cli import configure_output
configure_output(verbose=sys.argv[1] == "verbose")
import warp as wp

@wp.kernel
def double_values_kernel(x: wp.array[float]):
    x[wp.tid()] = 2.0 * x[wp.tid()]

wp.launch(double_values_kernel, dim=4, inputs=[wp.ones(4, dtype=float, device="cpu")], device="cpu")
wp.synchronize()
print("done")
"""


def test_warp_start_up_is_quiet_unless_verbose(tmp_path):
    probe = tmp_path / "probe.py"  # Warp reads kernel source from a file
    probe.write_text(QUIET_PROBE)
    quiet = subprocess.run([sys.executable, str(probe), "quiet"], capture_output=True, text=True, timeout=300)
    assert quiet.returncode == 0, quiet.stderr
    assert quiet.stdout.strip() == "done" and quiet.stderr.strip() == ""
    loud = subprocess.run([sys.executable, str(probe), "verbose"], capture_output=True, text=True, timeout=300)
    assert f"Warp {__import__('warp').__version__} initialized" in loud.stdout + loud.stderr
    assert "Module " in loud.stdout + loud.stderr  # the kernel-load line


def _rsl_logger(log_dir: Path):
    from rsl_rl.utils.logger import Logger

    return Logger(str(log_dir), {"algorithm": {}}, {}, num_envs=1, is_distributed=False, gpu_world_size=1,
                  gpu_global_rank=0, device="cpu")


def test_code_state_is_logged_for_this_checkout_only(tmp_path, monkeypatch, capsys):
    import git

    import newton_skate
    from newton_skate.amp.runner import _log_code_state_of_checkouts_only

    logger = _rsl_logger(tmp_path / "run")
    _log_code_state_of_checkouts_only(logger)
    try:
        git.Repo(newton_skate.REPO_ROOT)
    except git.InvalidGitRepositoryError:
        pytest.skip("the package is not a git checkout here")
    assert logger.git_status_repos == [str(newton_skate.REPO_ROOT)]  # rsl_rl's pip install is dropped
    logger._store_code_state()
    assert [p.name for p in (tmp_path / "run" / "git").iterdir()] == [f"{newton_skate.REPO_ROOT.name}.diff"]
    assert "Could not find git repository" not in capsys.readouterr().out

    elsewhere = tmp_path / "not_a_checkout"
    elsewhere.mkdir()
    monkeypatch.setattr(newton_skate, "REPO_ROOT", elsewhere)
    logger = _rsl_logger(tmp_path / "run2")
    _log_code_state_of_checkouts_only(logger)
    assert logger._store_code_state() == []
    assert not (tmp_path / "run2" / "git").exists()
    assert "Could not find git repository" not in capsys.readouterr().out


def test_sigterm_ends_a_command_like_ctrl_c(capsys):
    import os
    import signal

    from newton_skate.cli import run_main

    def entry(argv):
        os.kill(os.getpid(), signal.SIGTERM)  # `kill <pid>` while the command runs
        raise AssertionError("SIGTERM did not interrupt the command")

    with pytest.raises(SystemExit) as exit_:
        run_main(entry, [])
    assert exit_.value.code == 130
    assert capsys.readouterr().err.strip() == "interrupted"


@pytest.mark.gpu
@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_cuda_devices_are_accepted_and_a_missing_index_is_named():
    from newton_skate.cli import resolve_device

    assert resolve_device("cuda") == "cuda:0" and resolve_device("cuda:0") == "cuda:0"
    assert resolve_device(None) == "cuda:0"
    with pytest.raises(CliError, match="cuda:0 to cuda:"):
        resolve_device(f"cuda:{torch.cuda.device_count()}")


def test_an_interrupt_inside_a_finalizer_adds_no_exception_ignored_block(capsys, monkeypatch):
    # a progress bar finalized while Ctrl-C unwinds made Python print "Exception ignored in ... KeyboardInterrupt"
    from newton_skate.cli import run_main

    monkeypatch.setattr(sys, "unraisablehook", sys.unraisablehook)  # run_main wraps it: put pytest's back after

    class Finalizer:
        def __del__(self):
            raise KeyboardInterrupt

    def interrupted(argv):
        Finalizer()  # collected at once: its exception goes to sys.unraisablehook
        raise KeyboardInterrupt

    with pytest.raises(SystemExit) as exit_:
        run_main(interrupted, [])
    assert exit_.value.code == 130
    assert capsys.readouterr().err.strip() == "interrupted"
