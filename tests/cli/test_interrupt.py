"""Ctrl-C leaves valid, closed outputs: evaluation writes the report of the protocols that finished and closes
the recording it was writing; training saves the current iteration's checkpoint and closes its event file.

The interrupt is raised from inside our own code at a chosen point (a recorded frame, an env step), as a
KeyboardInterrupt from the terminal would arrive there.
"""

from __future__ import annotations

import json
import runpy
from pathlib import Path

import pytest
import torch

REPO_ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_interrupted_evaluation_reports_finished_protocols_and_closes_the_recording(tmp_path, monkeypatch):
    from newton_skate.eval.evaluation import EvalArgs, run_evaluation
    from newton_skate.eval.newton_engine import NewtonEngine
    from newton_skate.replay import recorder as recorder_module

    record = NewtonEngine._record

    def record_then_interrupt(self, recorder, *args, **kwargs):
        record(self, recorder, *args, **kwargs)
        if recorder.path.stem == "pump-sweep":
            raise KeyboardInterrupt  # Ctrl-C while the second protocol records its first frame

    monkeypatch.setattr(NewtonEngine, "_record", record_then_interrupt)
    args = EvalArgs(gait="pump", protocols=("pump-long-horizon", "pump-sweep"), trials=1, time_scale=0.01, device="cpu",
                    progress=False, record_worlds=1, out_root=tmp_path, run_name="cut")
    with pytest.raises(KeyboardInterrupt):
        run_evaluation(args)
    out = tmp_path / "pump" / "cut"
    results = json.loads((out / "metrics.json").read_text())
    assert results["meta"]["interrupted"] is True
    finished = ["pump-long-horizon"]
    assert results["meta"]["protocols"] == finished and list(results["engines"]["newton"]) == finished
    assert "long horizon" in (out / "report.md").read_text().lower()
    assert not list(recorder_module._OPEN_RECORDERS)  # the pump-sweep recorder was closed
    entities = recorder_module.read_recording_entities(out / "recordings" / "pump-sweep.rrd")
    assert any(e.startswith("world_0/bodies/") for e in entities)


@pytest.mark.slow
def test_interrupted_training_saves_a_checkpoint_to_resume_from(tmp_path, monkeypatch):
    from newton_skate.env.skate_env import SkateEnv

    step = SkateEnv.step
    calls = {"n": 0}

    def step_then_interrupt(self, actions):
        calls["n"] += 1
        # the normalizer warm-up takes one rollout (4 steps), then the third iteration: rsl-rl saved only model_0.pt
        if calls["n"] == 14:
            raise KeyboardInterrupt
        return step(self, actions)

    monkeypatch.setattr(SkateEnv, "step", step_then_interrupt)
    argv = ["--gait", "pump", "--num-envs", "2", "--max-iterations", "3", "--num-steps-per-env", "4", "--device",
            "cpu", "--log-root", str(tmp_path), "--run-name", "cut", "--save-interval", "100"]
    monkeypatch.setattr("sys.argv", [str(REPO_ROOT / "train.py"), *argv])
    with pytest.raises(SystemExit) as exit_:
        runpy.run_path(str(REPO_ROOT / "train.py"), run_name="__main__")
    assert exit_.value.code == 130
    run = tmp_path / "pump" / "cut"
    saved = torch.load(run / "model_1.pt", weights_only=False, map_location="cpu")  # the last finished iteration
    assert saved["infos"]["newton_skate"]["gait"] == "pump" and "actor_state_dict" in saved
    assert any(p.name.startswith("events.out.tfevents") and p.stat().st_size > 0 for p in run.iterdir())


def test_a_run_that_fails_before_its_first_checkpoint_leaves_no_folder(tmp_path, monkeypatch):
    from newton_skate.training import train as training

    def fail_after_making_the_folder(args):
        (Path(args.log_root) / args.gait / args.run_name).mkdir(parents=True)
        (Path(args.log_root) / args.gait / args.run_name / "config.json").write_text("{}")
        raise RuntimeError("the env could not be built")

    monkeypatch.setattr(training, "run_train", fail_after_making_the_folder)
    monkeypatch.setattr("sys.argv", [str(REPO_ROOT / "train.py"), "--gait", "pump", "--device", "cpu",
                                     "--log-root", str(tmp_path / "logs")])
    with pytest.raises(SystemExit) as exit_:
        runpy.run_path(str(REPO_ROOT / "train.py"), run_name="__main__")
    assert exit_.value.code == 1
    assert not (tmp_path / "logs").exists()


def test_overwrite_replaces_an_earlier_run_folder(tmp_path, monkeypatch):
    from newton_skate.training import train as training

    earlier = tmp_path / "logs" / "pump" / "again"
    earlier.mkdir(parents=True)
    for name in ("model_2.pt", "iterations.jsonl", "events.out.tfevents.1"):
        (earlier / name).write_text("from the earlier run")
    seen = {}

    def record_the_folder(args):
        seen["files"] = sorted(p.name for p in earlier.iterdir()) if earlier.exists() else None
        raise KeyboardInterrupt  # stop before anything is built

    monkeypatch.setattr(training, "run_train", record_the_folder)
    monkeypatch.setattr("sys.argv", [str(REPO_ROOT / "train.py"), "--gait", "pump", "--device", "cpu", "--log-root",
                                     str(tmp_path / "logs"), "--run-name", "again", "--overwrite"])
    with pytest.raises(SystemExit) as exit_:
        runpy.run_path(str(REPO_ROOT / "train.py"), run_name="__main__")
    assert exit_.value.code == 130
    assert seen["files"] is None  # deleted before training started: nothing of the earlier run to mix with


@pytest.mark.slow
def test_interrupt_before_the_first_update_saves_no_untrained_checkpoint(tmp_path, monkeypatch, capsys):
    from newton_skate.env.skate_env import SkateEnv

    def interrupt(self, actions):
        raise KeyboardInterrupt  # Ctrl-C during the first rollout: no update has happened

    monkeypatch.setattr(SkateEnv, "step", interrupt)
    argv = ["--gait", "pump", "--num-envs", "2", "--max-iterations", "3", "--num-steps-per-env", "4", "--device",
            "cpu", "--log-root", str(tmp_path / "logs"), "--run-name", "early"]
    monkeypatch.setattr("sys.argv", [str(REPO_ROOT / "train.py"), *argv])
    with pytest.raises(SystemExit) as exit_:
        runpy.run_path(str(REPO_ROOT / "train.py"), run_name="__main__")
    assert exit_.value.code == 130
    assert "nothing saved (the weights were still the untrained initial ones)" in capsys.readouterr().out
    assert not (tmp_path / "logs").exists()  # no model_0.pt of random weights to offer as a resume point
