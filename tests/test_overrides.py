"""``train.py --set KEY=VALUE``: typed overrides of the gait and learner configs, stored and kept by a resume."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from newton_skate.amp.runner_cfg import amp_runner_cfg
from newton_skate.cli import CliError
from newton_skate.overrides import apply_overrides, merge_overrides, parse_override, sim_overrides
from newton_skate.tasks import GAITS
from newton_skate.training.train import TrainArgs, build_run, check_train_args


def _apply(texts: list[str], gait: str = "pump"):
    overrides = [parse_override(t) for t in texts]
    env_cfg = apply_overrides(GAITS[gait](), overrides, tree="env")
    learner = apply_overrides(amp_runner_cfg(env_cfg), overrides, tree="learner")
    return env_cfg, learner


def test_values_are_parsed_by_the_field_type():
    env_cfg, learner = _apply([
        "ppo.learning_rate=1e-4", "env.reset.speed_tolerance=0.05", "env.only_positive_rewards=false",
        "learner.ppo.use_clipped_value_loss=off", "noise_std_range=0.01,0.5", "env.commands.mode=PUSH_RESAMPLE",
        "env.reset.start_windows=trackable", "amp.num_updates_per_iteration=8", "env.amp.eta=0.5",
    ])
    assert learner.ppo.learning_rate == 1e-4 and isinstance(learner.ppo.learning_rate, float)
    assert env_cfg.reset.speed_tolerance == 0.05 and env_cfg.only_positive_rewards is False
    assert learner.ppo.use_clipped_value_loss is False and learner.noise_std_range == (0.01, 0.5)
    assert env_cfg.commands.mode.name == "PUSH_RESAMPLE" and env_cfg.reset.start_windows == "trackable"
    assert learner.amp.num_updates_per_iteration == 8
    assert learner.amp.eta == 0.5  # the env's AMP block reaches the learner built from it
    env_cfg, _ = _apply(["env.reset.speed_tolerance=inf"])
    assert math.isinf(env_cfg.reset.speed_tolerance)


@pytest.mark.parametrize(("text", "message"), [
    ("ppo.learnin_rate=1e-4", "nearest key: learner.ppo.learning_rate"),
    ("env.rest.speed_tolerance=inf", "nearest key: env.reset"),
    ("ppo.learning_rate=fast", "not a float"),
    ("ppo.num_mini_batches=2.5", "not a int"),
    ("env.reset.start_windows=some", "choose one of all, trackable"),
    ("env.reset.reference_fraction=1.5", "reference_fraction must lie in [0, 1]"),
    ("amp.batch_size=0", "batch_size must be an integer >= 1"),
    ("ppo.learning_rate", "expected KEY=VALUE"),
])
def test_a_bad_override_is_one_clear_error(text, message):
    with pytest.raises(CliError) as error:
        _apply([text])
    assert message in str(error.value), str(error.value)


def test_sim_overrides_are_checked_simulator_options():
    texts = ["sim.physics_dt=0.006666666666666667", "env.reset.speed_tolerance=0.05", "sim.decimation=3"]
    assert parse_override(texts[0]).tree == "sim"
    assert sim_overrides(texts) == {"physics_dt": 1 / 150, "decimation": 3}
    assert sim_overrides(["env.reset.speed_tolerance=0.05"]) == {}
    for text, message in [("sim.num_worlds=4", "set num_worlds with --num-envs"),
                          ("sim.decimation=2", "not the 0.02 s control period"),
                          ("sim.solver_iters=3", "nearest key: sim.solver_iterations"),
                          ("sim.cone=circle", "SimConfig.cone must be"),
                          ("sim.contact_solimp_dmin=high", "not a float")]:
        with pytest.raises(CliError) as error:
            sim_overrides([text])
        assert message in str(error.value), str(error.value)


def test_a_resume_keeps_the_stored_overrides_and_a_key_given_again_takes_its_new_value():
    merged = merge_overrides(["ppo.learning_rate=1e-4", "env.reset.speed_tolerance=0.05"],
                             ["learner.ppo.learning_rate=3e-4", "amp.learning_rate=1e-5"])
    assert merged == ["learner.ppo.learning_rate=3e-4", "env.reset.speed_tolerance=0.05",
                      "learner.amp.learning_rate=1e-5"]


@pytest.mark.slow
def test_set_round_trips_into_config_json_and_a_resumed_run(tmp_path: Path):
    substeps = ("sim.physics_dt=0.006666666666666667", "sim.decimation=3")
    given = ("ppo.learning_rate=1e-4", "env.reset.speed_tolerance=0.05", *substeps)
    args = TrainArgs(gait="pump", num_envs=2, max_iterations=1, num_steps_per_env=2, device="cpu",
                     log_root=tmp_path, run_name="first", seed=1, save_interval=1, overrides=given)
    check_train_args(args)
    env, runner, _, log_dir, learner = build_run(args)
    assert runner.alg.learning_rate == 1e-4 and env.cfg.reset.speed_tolerance == 0.05
    assert env.sim.cfg.decimation == 3 and env.sim.cfg.physics_dt == 1 / 150 and env.dt == pytest.approx(0.02)
    runner.learn(learner.max_iterations)
    config = json.loads((log_dir / "config.json").read_text())
    assert config["args"]["overrides"] == ["learner.ppo.learning_rate=1e-4", "env.reset.speed_tolerance=0.05",
                                           *substeps]
    # the checkpoint carries them, so the hand-over and evaluate.py run the policy in the simulator it trained in
    from newton_skate.eval.evaluation import trained_sim_options

    assert trained_sim_options(log_dir / "model_0.pt") == {"physics_dt": 1 / 150, "decimation": 3}
    assert config["learner"]["algorithm"]["learning_rate"] == 1e-4
    assert config["env"]["reset"]["speed_tolerance"] == 0.05
    env.close()

    resumed = TrainArgs(gait="pump", num_envs=2, max_iterations=1, num_steps_per_env=2, device="cpu",
                        log_root=tmp_path, run_name="second", seed=1, save_interval=1, resume=log_dir,
                        overrides=("env.reset.joint_noise=0.05",))
    check_train_args(resumed)
    env, runner, _, log_dir, _ = build_run(resumed)
    assert env.cfg.reset.speed_tolerance == 0.05 and env.cfg.reset.joint_noise == 0.05
    assert env.sim.cfg.decimation == 3  # the stored sim. overrides too
    config = json.loads((log_dir / "config.json").read_text())
    assert config["args"]["overrides"] == ["learner.ppo.learning_rate=1e-4", "env.reset.speed_tolerance=0.05",
                                           *substeps, "env.reset.joint_noise=0.05"]
    assert runner.config_overrides == config["args"]["overrides"]
    env.close()
