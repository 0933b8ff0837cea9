"""The gait registry is the one list of gaits: every per-gait table has its keys, and a new gait needs one entry."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from newton_skate import REPO_ROOT
from newton_skate.eval.protocols import PROTOCOLS
from newton_skate.motion.build import DATASET_RECIPES
from newton_skate.motion.synth import SYNTHESIZERS
from newton_skate.tasks import GAIT_NAMES, GAITS, GaitEntry, gait_entry, register_gait
from newton_skate.tasks.pump_glide import pump_glide_cfg

THIRD = "pump_copy"
"""A throwaway gait: Pump Glide under another name, registered by the tests below only."""


def test_every_per_gait_table_has_exactly_the_registrys_keys():
    assert set(SYNTHESIZERS) == set(DATASET_RECIPES) == set(GAITS) == set(GAIT_NAMES)


@pytest.mark.parametrize("gait", GAIT_NAMES)
def test_each_entry_is_consistent(gait):
    entry = GAITS[gait]
    assert entry.name == gait == entry().gait == entry(evaluation=True).gait
    assert set(entry.protocols) <= set(PROTOCOLS) and entry.protocols
    assert (REPO_ROOT / entry().amp.motion_file).is_file()
    assert entry().amp.motion_file == f"data/motions/{entry.dataset_stem}.npz"
    assert entry.init_noise_std > 0 and entry.speed_bin_width > 0
    assert len({e.experiment_name for e in GAITS.values()}) == len(GAITS)


def test_a_gait_is_registered_once_and_an_unknown_one_is_named():
    with pytest.raises(ValueError, match="registered already"):
        register_gait(GAITS["pump"])
    with pytest.raises(KeyError, match="unknown gait 'nope'; choose one of pump, push"):
        gait_entry("nope")


def test_an_entry_refuses_a_factory_of_another_gait():
    entry = dataclasses.replace(GAITS["pump"], name="other")
    with pytest.raises(ValueError, match="its factory built a config of gait 'pump'"):
        entry()


def _third_gait_cfg(*, evaluation: bool = False):
    cfg = pump_glide_cfg(evaluation=evaluation)
    cfg.gait = THIRD
    return cfg


@pytest.fixture
def third_gait(monkeypatch):
    """Register the copy of Pump for one test (``monkeypatch`` takes it out again)."""
    entry = dataclasses.replace(GAITS["pump"], name=THIRD, make_cfg=_third_gait_cfg, experiment_name="t1_copy",
                                init_noise_std=0.12)
    monkeypatch.setitem(GAITS, THIRD, entry)
    return entry


@pytest.mark.slow
def test_a_third_gait_steps_trains_and_is_evaluated_through_the_registry(third_gait, tmp_path: Path):
    from newton_skate.amp.runner_cfg import amp_runner_cfg
    from newton_skate.env.skate_env import SkateEnv
    from newton_skate.relay.evaluation import evaluation_columns, handover_evaluation
    from newton_skate.training.train import TrainArgs, build_run

    # env step
    env = SkateEnv(GAITS[THIRD](), num_envs=2, device="cpu", seed=3)
    assert env.cfg.gait == THIRD and env.term_keys[0] == "survival"
    _, rewards, _, _ = env.step(torch.zeros(2, env.num_actions))
    assert torch.isfinite(rewards).all()

    # learner config and one learning iteration, through train.py's own builder
    learner = amp_runner_cfg(THIRD)
    assert (learner.experiment_name, learner.init_noise_std) == ("t1_copy", 0.12)
    args = TrainArgs(gait=THIRD, num_envs=2, max_iterations=1, num_steps_per_env=2, device="cpu", log_root=tmp_path,
                     run_name="run", seed=1, save_interval=1)
    env, runner, contract, log_dir, learner = build_run(args)
    assert contract["gait"] == THIRD and log_dir == tmp_path / THIRD / "run"
    runner.learn(1)
    assert (log_dir / "model_0.pt").is_file()

    # the hand-over protocol, untrained policy, tiny size
    evaluation = handover_evaluation(THIRD, None, trials=1, time_scale=0.05)
    row = evaluation_columns(THIRD, evaluation)
    assert all(math.isfinite(row[f"eval_completion_{k}"]) for k in ("0.10", "0.30", "0.50"))
    assert np.isfinite(row["eval_tilt_rms_rad_0.30"])
    assert THIRD not in GAIT_NAMES  # registered at run time: the import-time choices are the shipped gaits


def test_the_third_gait_is_gone_after_its_test():
    assert set(GAITS) == {"pump", "push"} and isinstance(GAITS["pump"], GaitEntry)
