"""Learner configs: paper constants per gait, and a dict in the format OnPolicyRunner 5.5 reads."""

from __future__ import annotations

import json

import pytest

from newton_skate.amp.runner_cfg import RUNNER_CFGS, AMPCfg, build_train_cfg

PAPER_WEIGHTS = {"pump": (0.40, 0.60), "push": (0.45, 0.55)}
"""(w_amp, w_task) per gait."""


@pytest.mark.parametrize("gait", sorted(RUNNER_CFGS))
def test_gait_configs_carry_the_papers_amp_constants(gait):
    cfg = RUNNER_CFGS[gait]()
    assert (cfg.amp.amp_reward_weight, cfg.amp.task_reward_weight) == PAPER_WEIGHTS[gait]
    assert cfg.amp.amp_reward_weight + cfg.amp.task_reward_weight == pytest.approx(1.0)
    disc = cfg.amp.discriminator
    assert (disc.eta, disc.lambda_gp, disc.reward_scale) == (0.4, 10.0, 2.0)
    assert cfg.ppo.schedule == "adaptive" and cfg.ppo.desired_kl > 0 and cfg.ppo.max_grad_norm > 0
    assert cfg.num_steps_per_env == 24
    assert cfg.actor_hidden_dims == cfg.critic_hidden_dims == (512, 256, 128)


def test_factories_return_fresh_objects():
    first = RUNNER_CFGS["pump"]()
    first.amp.discriminator.eta = 99.0
    assert RUNNER_CFGS["pump"]().amp.discriminator.eta == 0.4


@pytest.mark.parametrize("gait", sorted(RUNNER_CFGS))
def test_train_cfg_dict_has_the_runner_keys(gait):
    train_cfg = build_train_cfg(RUNNER_CFGS[gait]())
    for key in ("num_steps_per_env", "save_interval", "obs_groups", "actor", "critic", "algorithm"):
        assert key in train_cfg, key
    assert train_cfg["obs_groups"] == {"actor": ["policy"], "critic": ["critic"]}
    assert train_cfg["algorithm"]["class_name"] == "newton_skate.amp.amp_ppo:AMPPPO"
    assert train_cfg["actor"]["class_name"] == train_cfg["critic"]["class_name"] == "MLPModel"
    assert train_cfg["actor"]["distribution_cfg"]["class_name"] == "GaussianDistribution"
    # The AMP block survives the dict round trip, and the dict dumps to JSON (train.py logs it)
    cfg = RUNNER_CFGS[gait]()
    assert AMPCfg.from_dict(train_cfg["algorithm"]["amp_cfg"]) == cfg.amp
    assert json.loads(json.dumps(train_cfg)) == train_cfg
    # speed options pass through to rsl-rl's own keys
    cfg.ppo.use_mixed_precision, cfg.torch_compile_mode = True, "default"
    fast = build_train_cfg(cfg)
    assert fast["algorithm"]["use_mixed_precision"] is True and fast["torch_compile_mode"] == "default"


def test_train_cfg_dict_dumps_to_yaml():
    yaml = pytest.importorskip("yaml")  # PyYAML is not a project dependency
    train_cfg = build_train_cfg(RUNNER_CFGS["push"]())
    assert yaml.safe_load(yaml.safe_dump(train_cfg)) == train_cfg
