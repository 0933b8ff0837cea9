"""train.py end to end on a tiny env: both gaits train, checkpoint, resume bit-exactly, export ONNX; bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import onnxruntime as ort
import pytest
import torch

from newton_skate.training.train import TrainArgs, build_run, run_train


def tiny_args(tmp_path: Path, gait: str, **overrides) -> TrainArgs:
    values = dict(
        gait=gait,
        num_envs=4,
        max_iterations=2,
        num_steps_per_env=4,
        device="cpu",
        log_root=tmp_path,
        run_name="run",
        seed=1,
        save_interval=1,
    )
    values.update(overrides)
    return TrainArgs(**values)


def _state(runner) -> dict[str, torch.Tensor]:
    alg = runner.alg
    state = {}
    for prefix, module in (("actor", alg.actor), ("critic", alg.critic), ("disc", alg.discriminator)):
        for name, value in module.state_dict().items():
            state[f"{prefix}.{name}"] = value.detach().clone()
    for label, optimizer in (("ppo_opt", alg.optimizer), ("disc_opt", alg.discriminator_optimizer)):
        for index, group in optimizer.state_dict()["state"].items():
            for key, value in group.items():
                if torch.is_tensor(value):
                    state[f"{label}.{index}.{key}"] = value.clone()
    return state


@pytest.mark.slow
@pytest.mark.parametrize("gait", ["pump", "push"])
def test_two_iterations_checkpoint_resume_and_export(tmp_path, gait):
    args = tiny_args(tmp_path, gait)
    env, trained, contract, log_dir, learner = build_run(args)
    trained.learn(learner.max_iterations)
    from newton_skate.amp.export import export_policy

    export_policy(trained, log_dir / "exported", contract)
    assert (log_dir / "model_1.pt").exists() and (log_dir / "config.json").exists()
    assert any(p.name.startswith("events.out.tfevents") for p in log_dir.rglob("*"))
    config = json.loads((log_dir / "config.json").read_text())
    assert config["env"]["gait"] == gait and config["num_envs"] == 4

    # resume restores every parameter and optimizer state of the trained runner exactly
    reference = torch.load(log_dir / "model_1.pt", weights_only=False)
    assert "discriminator_state_dict" in reference and "discriminator_optimizer_state_dict" in reference
    _, fresh, *_ = build_run(tiny_args(tmp_path, gait, run_name="again", resume=log_dir / "model_1.pt"))
    from newton_skate.training.train import resume_summary

    line = resume_summary(fresh.loaded_state)  # train.py prints it: what the run continues from
    assert line.startswith(f"resumed from {log_dir / 'model_1.pt'}: 2 iterations done, 32 env steps"), line  # 2x4x4
    before, after = _state(trained), _state(fresh)
    assert before.keys() == after.keys()
    for key in before:
        torch.testing.assert_close(before[key], after[key], rtol=0, atol=0, msg=key)
    assert fresh.current_learning_iteration == reference["iter"]

    # the exported ONNX policy reproduces the torch policy
    contract = json.loads((log_dir / "exported" / "policy_contract.json").read_text())
    assert contract["gait"] == gait and contract["observation"]["size"] == 360
    session = ort.InferenceSession(str(log_dir / "exported" / "policy.onnx"))
    obs = np.random.default_rng(0).normal(size=(5, 360)).astype(np.float32)
    onnx_actions = session.run(None, {session.get_inputs()[0].name: obs})[0]
    policy = fresh.get_inference_policy()
    from tensordict import TensorDict

    with torch.no_grad():
        torch_actions = policy(TensorDict({"policy": torch.from_numpy(obs)}, batch_size=[5])).numpy()
    np.testing.assert_allclose(onnx_actions, torch_actions, atol=1e-5)


@pytest.mark.slow
def test_time_budget_stops_training_and_other_gait_checkpoint_is_refused(tmp_path, capsys):
    # a budget spent after the first iteration: training stops there (not at 50), saves and exports as usual
    log_dir = run_train(tiny_args(tmp_path, "pump", max_iterations=50, max_minutes=1e-6))
    # quiet as every command is (docs/cli.md): our status lines and rsl-rl's iteration block, no library chatter
    out = capsys.readouterr().out
    assert "[newton-skate] training pump glide" in out and "[newton-skate] exported" in out
    assert "Learning iteration" in out
    for noise in ("Resolved observation sets", "Actor Model", "Critic Model", "Storing git diff"):
        assert noise not in out, noise
    assert sorted(p.name for p in log_dir.glob("model_*.pt")) == ["model_0.pt"]
    assert (log_dir / "exported" / "policy.onnx").is_file()
    # refused by the one check of the arguments, before an env is built
    with pytest.raises(ValueError, match="checkpoint of the pump gait, this run is --gait push"):
        build_run(tiny_args(tmp_path, "push", resume=log_dir / "model_0.pt"))


def test_clear_errors_for_bad_input(tmp_path):
    with pytest.raises(ValueError, match="unknown wheel model 'donut'"):
        build_run(tiny_args(tmp_path, "pump", wheel_model="donut"))
    with pytest.raises(FileNotFoundError, match="missing.npz"):
        build_run(tiny_args(tmp_path, "pump", motion_file=tmp_path / "missing.npz"))
    with pytest.raises(ValueError, match="--max-minutes must be > 0"):
        build_run(tiny_args(tmp_path, "pump", max_minutes=0.0))
    with pytest.raises(ValueError, match="--gait .walk.: choose one of pump, push"):
        build_run(tiny_args(tmp_path, "walk"))


@pytest.mark.slow
def test_training_takes_the_amp_constants_from_the_gait_config(tmp_path):
    # changed in the gait config (its amp block, through --set env.amp.*): the learner must follow
    changed = ("env.amp.amp_reward_weight=0.3", "env.amp.task_reward_weight=0.7", "env.amp.c_amp=1.5",
               "env.amp.eta=0.25", "env.amp.lambda_gp=3.0")
    env, runner, _, log_dir, _ = build_run(tiny_args(tmp_path, "pump", num_envs=2, overrides=changed))
    alg = runner.alg
    assert (alg.discriminator.eta, alg.discriminator.lambda_gp, alg.discriminator.c_amp) == (0.25, 3.0, 1.5)
    assert (alg.amp_cfg.amp_reward_weight, alg.amp_cfg.task_reward_weight) == (0.3, 0.7)
    z = torch.randn(3, alg.discriminator.input_dim)
    with torch.no_grad():
        torch.testing.assert_close(alg.discriminator.reward(z), 1.5 * (1.0 + torch.tanh(0.25 * alg.discriminator(z))))
    learner = json.loads((log_dir / "config.json").read_text())["learner"]["algorithm"]["amp_cfg"]
    assert (learner["c_amp"], learner["eta"], learner["lambda_gp"]) == (1.5, 0.25, 3.0)


def test_disc_flags_override_the_learner_config_and_bad_values_name_the_flag(tmp_path):
    from newton_skate.cli import CliError
    from newton_skate.training.train import DISCRIMINATOR_FLAGS, discriminator_overrides

    assert discriminator_overrides(tiny_args(tmp_path, "pump")) == {}
    values = {"disc_updates": 3, "disc_batch_size": 512, "disc_lr": 5e-5, "disc_logit_reg": 0.05,
              "disc_weight_decay": 1e-3, "disc_output_weight_decay": 1e-1}
    assert values.keys() == DISCRIMINATOR_FLAGS.keys()
    overrides = discriminator_overrides(tiny_args(tmp_path, "pump", **values))
    assert overrides == {DISCRIMINATOR_FLAGS[k]: v for k, v in values.items()}
    for flag, bad in (("disc_updates", 0), ("disc_batch_size", -4), ("disc_lr", 0.0), ("disc_logit_reg", -1.0),
                      ("disc_weight_decay", float("inf")), ("disc_output_weight_decay", float("nan"))):
        with pytest.raises(CliError, match="--" + flag.replace("_", "-")):
            discriminator_overrides(tiny_args(tmp_path, "pump", **{flag: bad}))


@pytest.mark.slow
def test_disc_flags_reach_the_discriminator_and_its_optimizer(tmp_path):
    _, runner, _, log_dir, _ = build_run(tiny_args(tmp_path, "pump", num_envs=2, disc_updates=3, disc_batch_size=64,
                                                   disc_lr=5e-5, disc_logit_reg=0.05, disc_weight_decay=1e-3,
                                                   disc_output_weight_decay=1e-1))
    alg = runner.alg
    assert (alg.amp_cfg.num_updates_per_iteration, alg.amp_cfg.batch_size) == (3, 64)
    assert alg.discriminator.logit_reg_weight == 0.05
    groups = alg.discriminator_optimizer.param_groups
    assert [(g["lr"], g["weight_decay"]) for g in groups] == [(5e-5, 1e-3), (5e-5, 1e-1)]
    saved = json.loads((log_dir / "config.json").read_text())["learner"]["algorithm"]["amp_cfg"]
    assert (saved["num_updates_per_iteration"], saved["logit_reg_weight"]) == (3, 0.05)


def test_build_run_does_not_check_again_what_check_train_args_checked(tmp_path, monkeypatch):
    from newton_skate.training import train

    args = tiny_args(tmp_path, "pump", num_envs=1, disc_lr=3e-5)
    train.check_train_args(args)

    def checked_twice(_):
        raise AssertionError("build_run checked the arguments again")

    monkeypatch.setattr(train, "check_train_args", checked_twice)
    monkeypatch.setattr(train, "discriminator_overrides", checked_twice)
    env, runner, _, _, _ = train.build_run(args)
    assert runner.alg.amp_cfg.learning_rate == 3e-5  # the --disc-* values resolved by the one check
    env.close()


@pytest.mark.slow
@pytest.mark.parametrize("source", ["checkpoint", "relay"])
def test_a_resume_with_a_fresh_discriminator_keeps_the_policy_and_starts_d_untrained(tmp_path, source):
    from newton_skate.checkpoints.relay_state import state_from_checkpoint, write_state

    _, trained, _, log_dir, learner = build_run(tiny_args(tmp_path, "push", max_iterations=1))
    trained.learn(learner.max_iterations)
    resume = log_dir / "model_0.pt"
    if source == "relay":  # a relay folder with optimizer.pt: D's Adam moments must stay out as well
        resume = tmp_path / "relay"
        write_state(resume, *state_from_checkpoint(log_dir / "model_0.pt", contract=trained.contract, config=None,
                                                   relay={}))
    _, untrained, *_ = build_run(tiny_args(tmp_path, "push", run_name="untrained"))
    _, resumed, *_ = build_run(tiny_args(tmp_path, "push", run_name="resumed", resume=resume,
                                         fresh_discriminator=True))
    before, fresh, after = _state(trained), _state(untrained), _state(resumed)
    for key in after:
        if key.startswith(("actor.", "critic.", "ppo_opt.")):  # the policy, critic and PPO's moments go on
            torch.testing.assert_close(after[key], before[key], rtol=0, atol=0, msg=key)
        elif key.startswith("disc."):  # D and its AMP-window normalizer: the same seed's untrained ones
            torch.testing.assert_close(after[key], fresh[key], rtol=0, atol=0, msg=key)
    trained_d = [k for k in before if k.startswith("disc.") and not torch.equal(before[k], fresh[k])]
    assert trained_d, "one iteration left D as it was initialised: the test cannot tell the two apart"
    assert not any(k.startswith("disc_opt.") for k in after)  # no Adam moments of the old D
    assert resumed.iterations_done == 1  # the counters still load
    assert resumed.alg.value_refit_pending  # a new D changes the style reward: the critic is refit


def test_fresh_discriminator_without_resume_is_refused(tmp_path):
    with pytest.raises(ValueError, match="--fresh-discriminator needs --resume"):
        build_run(tiny_args(tmp_path, "pump", fresh_discriminator=True))
