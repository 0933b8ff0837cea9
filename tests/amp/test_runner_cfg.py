"""Learner configs: AMP constants from the gait configs, and a dict in the format OnPolicyRunner 5.5 reads."""

from __future__ import annotations

import dataclasses
import json

import pytest
import torch

from newton_skate.amp.amp_ppo import AMPPPO
from newton_skate.amp.runner_cfg import DiscriminatorTrainingCfg, amp_runner_cfg, build_train_cfg
from newton_skate.tasks import GAITS

from .conftest import PointMassEnv

PAPER_WEIGHTS = {"pump": (0.40, 0.60), "push": (0.45, 0.55)}
"""(w_amp, w_task) per gait."""


@pytest.mark.parametrize("gait", sorted(GAITS))
def test_gait_configs_carry_the_papers_amp_constants(gait):
    cfg = amp_runner_cfg(gait)
    assert (cfg.amp.amp_reward_weight, cfg.amp.task_reward_weight) == PAPER_WEIGHTS[gait]
    assert cfg.amp.amp_reward_weight + cfg.amp.task_reward_weight == pytest.approx(1.0)
    assert (cfg.amp.eta, cfg.amp.lambda_gp, cfg.amp.c_amp) == (0.4, 10.0, 2.0)
    assert cfg.ppo.schedule == "adaptive" and cfg.ppo.desired_kl > 0 and cfg.ppo.max_grad_norm > 0
    assert cfg.num_steps_per_env == 24
    assert cfg.actor_hidden_dims == cfg.critic_hidden_dims == (512, 256, 128)


def test_learner_amp_constants_have_no_defaults_of_their_own():
    required = {f.name for f in dataclasses.fields(DiscriminatorTrainingCfg) if f.default is dataclasses.MISSING
                and f.default_factory is dataclasses.MISSING}
    assert required == {"amp_reward_weight", "task_reward_weight", "c_amp", "eta", "lambda_gp"}


@pytest.mark.parametrize("gait", sorted(GAITS))
def test_a_changed_gait_config_changes_the_discriminator_and_the_reward_mix(gait):
    task = GAITS[gait]()
    task.amp = dataclasses.replace(task.amp, amp_reward_weight=0.3, task_reward_weight=0.7, c_amp=1.5, eta=0.25,
                                   lambda_gp=3.0)
    cfg = amp_runner_cfg(task)
    cfg.actor_hidden_dims = cfg.critic_hidden_dims = (8,)
    cfg.amp.discriminator.hidden_dims = (8,)
    cfg.amp.replay_buffer_size = 64
    train_cfg = {**build_train_cfg(cfg), "multi_gpu": None}  # as OnPolicyRunner sets it on one process
    env = PointMassEnv(4)
    alg = AMPPPO.construct_algorithm(env.get_observations(), env, train_cfg, "cpu")
    disc = alg.discriminator
    assert (disc.eta, disc.lambda_gp, disc.c_amp) == (0.25, 3.0, 1.5)
    assert (alg.amp_cfg.amp_reward_weight, alg.amp_cfg.task_reward_weight) == (0.3, 0.7)
    # The stored reward is 0.3 r_amp + 0.7 r_task with r_amp = 1.5 (1 + tanh(0.25 D))
    with torch.inference_mode():
        obs = env.get_observations()
        alg.act(obs)
        obs, rewards, dones, extras = env.step(torch.zeros(4, 2))
        alg.process_env_step(obs, rewards, dones, extras)
        windows = obs["amp"].clone()
        windows[extras["terminal_amp_env_ids"]] = extras["terminal_amp_obs"]
        r_amp = 1.5 * (1.0 + torch.tanh(0.25 * disc(windows)))
    torch.testing.assert_close(alg.storage.rewards[0].squeeze(-1), 0.3 * r_amp + 0.7 * rewards)


def test_learner_config_refuses_an_unregistered_gait():
    task = GAITS["pump"]()
    task.gait = "unregistered"
    with pytest.raises(ValueError, match="gait 'unregistered' of the config is not registered"):
        amp_runner_cfg(task)


@pytest.mark.parametrize("gait", sorted(GAITS))
def test_learner_config_takes_the_registry_entrys_defaults(gait):
    cfg = amp_runner_cfg(gait)
    assert (cfg.experiment_name, cfg.init_noise_std) == (GAITS[gait].experiment_name, GAITS[gait].init_noise_std)
    assert {"pump": ("t1_pump_glide", 0.15), "push": ("t1_push_glide", 0.1)}[gait] == (cfg.experiment_name,
                                                                                     cfg.init_noise_std)


def test_factories_return_fresh_objects():
    first = amp_runner_cfg("pump")
    first.amp.eta = 99.0
    assert amp_runner_cfg("pump").amp.eta == 0.4


@pytest.mark.parametrize("gait", sorted(GAITS))
def test_train_cfg_dict_has_the_runner_keys(gait):
    train_cfg = build_train_cfg(amp_runner_cfg(gait))
    for key in ("num_steps_per_env", "save_interval", "obs_groups", "actor", "critic", "algorithm"):
        assert key in train_cfg, key
    assert train_cfg["obs_groups"] == {"actor": ["policy"], "critic": ["critic"]}
    assert train_cfg["algorithm"]["class_name"] == "newton_skate.amp.amp_ppo:AMPPPO"
    assert train_cfg["actor"]["class_name"] == train_cfg["critic"]["class_name"] == "MLPModel"
    assert train_cfg["actor"]["distribution_cfg"]["class_name"] == "GaussianDistribution"
    # The AMP block survives the dict round trip, and the dict dumps to JSON (train.py logs it)
    cfg = amp_runner_cfg(gait)
    assert DiscriminatorTrainingCfg.from_dict(train_cfg["algorithm"]["amp_cfg"]) == cfg.amp
    assert json.loads(json.dumps(train_cfg)) == train_cfg
    # speed options pass through to rsl-rl's own keys
    cfg.ppo.use_mixed_precision, cfg.torch_compile_mode = True, "default"
    fast = build_train_cfg(cfg)
    assert fast["algorithm"]["use_mixed_precision"] is True and fast["torch_compile_mode"] == "default"


def test_train_cfg_dict_dumps_to_yaml():
    import yaml  # a project dependency (pyproject.toml)
    train_cfg = build_train_cfg(amp_runner_cfg("push"))
    assert yaml.safe_load(yaml.safe_dump(train_cfg)) == train_cfg


@pytest.mark.parametrize(("field", "value"), [("num_updates_per_iteration", 0), ("batch_size", 2.5),
                                              ("learning_rate", 0.0), ("logit_reg_weight", -0.01),
                                              ("weight_decay", float("nan")), ("output_weight_decay", -1.0)])
def test_bad_discriminator_training_settings_are_refused_naming_the_field(field, value):
    amp = amp_runner_cfg("pump").amp
    with pytest.raises(ValueError, match=f"DiscriminatorTrainingCfg.{field} must be"):
        dataclasses.replace(amp, **{field: value})


def test_amp_config_dict_of_an_older_learner_is_refused_by_name():
    values = dataclasses.asdict(amp_runner_cfg("pump").amp)
    values["num_mini_batches"] = None  # D's batches before they had their own fields
    with pytest.raises(ValueError, match=r"unknown DiscriminatorTrainingCfg fields \['num_mini_batches'\]"):
        DiscriminatorTrainingCfg.from_dict(values)
