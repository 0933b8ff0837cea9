"""The training relay end to end on a tiny CPU run (push gait: it has curricula): train, hand over, resume, hand
over again; the state round-trips exactly, the curriculum counter, iteration and learning rate continue."""

from __future__ import annotations

import copy
import csv
import math
import shutil
from pathlib import Path

import pytest
import torch

from newton_skate.amp.runner import CheckpointMismatchError
from newton_skate.checkpoints.relay_state import RelayStateError, read_state
from newton_skate.kernels.curriculum import curriculum_scale
from newton_skate.relay.handover import PROGRESS_COLUMNS, check_can_hand_over
from newton_skate.training.train import TrainArgs, build_run, run_train

STEPS = 4
ENVS = 8
SUBSTEPS = ("sim.physics_dt=0.006666666666666667", "sim.decimation=3")


def tiny_args(root: Path, run: str, **overrides) -> TrainArgs:
    values = dict(gait="push", num_envs=ENVS, max_iterations=1, num_steps_per_env=STEPS, device="cpu",
                  log_root=root / "logs", run_name=run, seed=3, save_interval=1, handover_trials=1,
                  handover_time_scale=0.02)
    values.update(overrides)
    return TrainArgs(**values)


@pytest.fixture(scope="module")
def relay(tmp_path_factory):
    """Chunk 1 (fresh, handed over to policies/push), then chunk 2 (resumed from it, handed over again)."""
    root = tmp_path_factory.mktemp("relay")
    policies = root / "policies" / "push"
    first = run_train(tiny_args(root, "c1", handover=policies))
    after_first = read_state(policies)
    rows_first = list(csv.DictReader((policies / "progress.csv").open()))
    snapshot = root / "after_first"
    shutil.copytree(policies, snapshot)
    # chunk 2 trains in another simulator (3 physics steps per control step): the relay keeps its sim. overrides
    second = run_train(tiny_args(root, "c2", resume=policies, handover=policies, overrides=SUBSTEPS))
    return {"root": root, "policies": policies, "first": first, "second": second, "state1": after_first,
            "rows1": rows_first, "snapshot": snapshot}


@pytest.fixture(scope="module")
def probe(relay):
    """A runner (and its env) built fresh and resumed from the relay folder as chunk 1 left it."""
    env, runner, *_ = build_run(tiny_args(relay["root"], "probe", resume=relay["snapshot"]))
    return env, runner


@pytest.mark.slow
def test_resume_continues_iteration_curriculum_counter_and_lr(relay, probe):
    state1 = relay["state1"]
    assert state1["iteration"] == 1 and state1["sim_step_counter"] == STEPS
    # a fresh runner resumed from the relay folder starts where chunk 1 stopped, not at 0
    env, runner = probe
    assert runner.current_learning_iteration == 1 and runner.iterations_done == 1
    from newton_skate.training.train import resume_summary

    line = resume_summary(runner.loaded_state)  # train.py prints it
    assert f": 1 iterations done, {ENVS * STEPS:,} env steps, relay hand-over 1 (run c1" in line, line
    assert runner.sim_step_counter == STEPS
    fresh_lr = runner.cfg["algorithm"]["learning_rate"]
    assert state1["learning_rate"] != pytest.approx(fresh_lr)  # the adaptive schedule moved it in chunk 1
    assert runner.alg.learning_rate == pytest.approx(state1["learning_rate"], rel=1e-6)
    assert all(g["lr"] == pytest.approx(state1["learning_rate"], rel=1e-6) for g in runner.alg.optimizer.param_groups)
    # the next env step's curriculum scales are those of step STEPS (the counter is read before it advances)
    env.step(torch.zeros(env.num_envs, env.num_actions))
    scales = env.curriculum_scales.numpy()
    assert env.cfg.curricula
    for entry in env.cfg.curricula:
        expected = curriculum_scale(entry, STEPS)
        assert scales[env.term_keys.index(entry.key)] == pytest.approx(expected, abs=1e-6)
    assert any(curriculum_scale(e, 0) != pytest.approx(curriculum_scale(e, STEPS), abs=1e-7)
               for e in env.cfg.curricula)  # distinguishable from a restart at step 0
    # an rsl-rl checkpoint (model_<it>.pt) carries the counter and the learning rate too
    runner.sim_step_counter = 0
    runner.set_learning_rate(fresh_lr)
    runner.load_checked(relay["first"] / "model_0.pt")
    assert runner.sim_step_counter == STEPS
    assert runner.alg.learning_rate == pytest.approx(state1["learning_rate"], rel=1e-6)
    # chunk 2 continued: one more iteration, the counter went on from STEPS
    state2 = read_state(relay["policies"])
    assert state2["iteration"] == 2 and state2["sim_step_counter"] == 2 * STEPS
    assert state2["relay"]["id"] == state1["relay"]["id"] and state2["relay"]["hand_overs"] == 2


@pytest.mark.slow
def test_state_round_trip_identical_actor_and_normalizers(relay, probe):
    """Checkpoint → relay state → runner: the same networks and normalizer statistics as the checkpoint."""
    env, runner = probe
    checkpoint = torch.load(relay["first"] / "model_0.pt", map_location="cpu", weights_only=False)
    for name, key in (("_raw_actor", "actor_state_dict"), ("_raw_critic", "critic_state_dict"),
                      ("discriminator", "discriminator_state_dict")):
        loaded, saved = getattr(runner.alg, name).state_dict(), checkpoint[key]
        assert loaded.keys() == saved.keys()
        for k in saved:
            torch.testing.assert_close(loaded[k], saved[k], rtol=0, atol=0, msg=f"{name}.{k}")
    # the normalizers learned something (the comparison above is not between two fresh ones)
    assert int(runner.alg.discriminator.normalizer.count) > 0
    assert int(runner.alg._raw_actor.obs_normalizer.count) > 0
    # identical actor outputs: the resumed policy vs the checkpoint's actor in a copy of the model
    reference = copy.deepcopy(runner.alg._raw_actor)
    reference.load_state_dict(checkpoint["actor_state_dict"])
    obs = env.get_observations().clone()
    obs["policy"] = obs["policy"] + torch.randn_like(obs["policy"])
    with torch.no_grad():
        torch.testing.assert_close(runner.alg._raw_actor(obs), reference(obs), rtol=0, atol=0)


@pytest.mark.slow
def test_progress_rows_and_handover_evaluation(relay):
    rows = list(csv.DictReader((relay["policies"] / "progress.csv").open()))
    assert len(relay["rows1"]) == 1 and len(rows) == 2
    header = rows[0].keys()
    for column in PROGRESS_COLUMNS:
        assert column in header, column
    assert any(k.startswith("term_") for k in header)
    first, second = rows
    assert (int(first["hand_over"]), int(second["hand_over"])) == (1, 2)
    assert (int(first["iterations"]), int(second["iterations"])) == (1, 2)
    assert int(first["total_env_steps"]) == ENVS * STEPS
    assert int(second["total_env_steps"]) == 2 * ENVS * STEPS
    total = float(first["gpu_minutes"]) + float(second["chunk_gpu_minutes"])
    assert float(second["gpu_minutes"]) == pytest.approx(total, rel=1e-4)
    assert first["gpu"] == "cpu" and first["gait"] == "push"
    for command in ("0.10", "0.30", "0.50"):
        for prefix in ("eval_survival_", "eval_tilt_rms_rad_", "eval_e_v_"):
            value = float(second[prefix + command])
            assert math.isfinite(value), prefix + command
        assert 0.0 <= float(second["eval_survival_" + command]) <= 1.0
        assert 0.0 <= float(second["eval_tilt_rms_rad_" + command]) < math.pi
    for key in ("mean_task_reward", "mean_style_reward", "d_ref_minus_d_pi", "action_std"):
        assert math.isfinite(float(second[key])), key
    assert float(second["onnx_max_abs_error"]) < 1e-4
    # what the hand-over evaluation (and evaluate.py) read back to run the policy in the simulator it trained in
    from newton_skate.eval.evaluation import trained_sim_options

    assert all(item in second["overrides"].split() for item in SUBSTEPS) and first["overrides"] == ""
    assert trained_sim_options(relay["policies"]) == {"physics_dt": 1 / 150, "decimation": 3}
    assert trained_sim_options(relay["snapshot"]) == {}
    files = {p.name: p.stat().st_size for p in relay["policies"].iterdir()}
    assert {"policy.onnx", "policy_contract.json", "state.pt", "progress.csv"} <= files.keys()
    assert sum(files.values()) < 10e6  # the budget per gait


@pytest.mark.slow
def test_bad_states_give_clear_errors(relay, probe, tmp_path):
    broken = tmp_path / "broken"
    shutil.copytree(relay["snapshot"], broken)
    data = (broken / "state.pt").read_bytes()
    (broken / "state.pt").write_bytes(data[: len(data) // 2])
    with pytest.raises(RelayStateError, match="truncated or corrupted"):
        read_state(broken)
    with pytest.raises(RelayStateError, match="does not exist"):
        read_state(tmp_path / "nowhere")
    # a state of another gait is refused by the runner's checks
    state = read_state(relay["snapshot"])
    state["gait"] = "pump"
    torch.save(state, broken / "state.pt")
    with pytest.raises(CheckpointMismatchError, match="gait 'pump'"):
        probe[1].load_checked(broken)
    # a fresh run may not hand over into a folder that holds another relay
    with pytest.raises(RelayStateError, match="holds relay"):
        check_can_hand_over(relay["policies"], None)


@pytest.mark.slow
def test_a_hand_over_whose_onnx_check_fails_leaves_the_relay_as_it_was(relay, tmp_path, monkeypatch):
    from newton_skate.amp import export
    from newton_skate.relay.handover import handover

    folder = tmp_path / "push"
    shutil.copytree(relay["snapshot"], folder)
    before = {p.name: p.read_bytes() for p in folder.iterdir()}

    def mismatch(*_args, **_kwargs):
        raise AssertionError("ONNX and torch policies differ by 1 (test)")

    monkeypatch.setattr(export, "check_onnx_matches_torch", mismatch)
    with pytest.raises(AssertionError, match="differ by 1"):
        handover(run_dir=relay["second"], out_dir=folder, evaluate=False, quiet=True)
    after = {p.name: p.read_bytes() for p in folder.iterdir()}
    assert after == before  # no new state or ONNX without their progress row, and no staging folder left
