"""The ceiling rows (bare physics, MuJoCo Warp humanoid), option variants and the soak checks, on the CPU."""

from __future__ import annotations

import math

import pytest
import torch

from benchmarks.ceiling import CeilingArgs, run_ceiling
from benchmarks.report import format_ceiling, format_options, read_csv
from benchmarks.soak import LEARNER_INPUTS, SoakArgs, SoakChecks, run_soak, soak_sim_options
from benchmarks.throughput import ThroughputArgs, parse_variant, run_throughput


def test_soak_sim_options_are_checked_before_anything_is_built():
    substeps = ("physics_dt=0.006666666666666667", "decimation=3")
    assert soak_sim_options(substeps, policy=True) == {"physics_dt": 1 / 150, "decimation": 3}
    assert soak_sim_options(("decimation=2",), policy=False) == {"decimation": 2}  # random actions have no rate
    for items, policy, message in [(("decimation=2",), True, "control period the policies are trained at"),
                                   (("num_worlds=4",), False, "num_worlds is set by --worlds instead"),
                                   (("bogus=1",), False, "expected name=value with a SimConfig field"),
                                   (("cone=circle",), False, "SimConfig.cone must be")]:
        with pytest.raises(ValueError, match=message):
            soak_sim_options(items, policy=policy)


@pytest.mark.slow  # 19 s on 2 cores at load 3 (2026-12-18): the MuJoCo Warp humanoid model's build
def test_bare_physics_and_humanoid_rows(tmp_path):
    args = CeilingArgs(device="cpu", wheel_models=("sphere",), worlds=(2,), env_steps=2, warmup=1, stats_steps=1,
                       out_dir=tmp_path, tag="smoke")
    rows, csv_path = run_ceiling(args)
    bare, humanoid = rows
    assert (bare.kind, bare.status, humanoid.kind, humanoid.status) == ("bare", "ok", "humanoid", "ok")
    assert bare.env_steps_per_s > 0 and humanoid.env_steps_per_s > 0
    # the robot stands in the crouch on its 8 sphere wheels: one contact each, 4 pyramidal rows per contact
    assert bare.contacts_mean == 8 and bare.constraint_rows_mean == 32 and bare.overflow_worlds == 0
    assert humanoid.constraint_rows_mean > 0 and humanoid.njmax == 64
    assert [r.kind for r in read_csv(csv_path)] == ["bare", "humanoid"]


def test_variant_flags_parse_and_bad_ones_name_the_problem():
    base = ThroughputArgs(device="cpu")
    variant = parse_variant("solver_iterations=5 --ls-iterations=10 fused_adam=true tolerance=1e-6", base)
    assert (variant.solver_iterations, variant.ls_iterations, variant.fused_adam) == (5, 10, True)
    assert variant.sim_overrides() == {"solver_iterations": 5, "ls_iterations": 10, "tolerance": 1e-6}
    assert variant.options_label() == "solver_iterations=5 ls_iterations=10 tolerance=1e-06 fused_adam=True"
    assert variant.device == "cpu" and base.options_label() == ""
    for text, message in (("iterations=5", "not name=value with a benchmark option"),
                          ("solver_iterations=many", "cannot read 'many'"), ("warm_start=maybe", "as bool"),
                          ("", "sets no option")):
        with pytest.raises(ValueError, match=message):
            parse_variant(text, base)


def test_a_variant_can_run_the_physics_at_150_hz_with_training():
    base = ThroughputArgs(device="cpu")  # training stays on (the base's train_iterations): issue 28's training rate
    variant = parse_variant("physics_dt=0.006666666666666667 decimation=3", base)
    assert variant.sim_overrides() == {"physics_dt": 0.006666666666666667, "decimation": 3}
    assert variant.train_iterations == base.train_iterations > 0


@pytest.mark.slow
def test_a_150_hz_variant_times_the_same_control_step_with_fewer_physics_steps(tmp_path):
    args = ThroughputArgs(device="cpu", wheel_models=("slices:1",), worlds=(2,), env_steps=2, warmup=1,
                          stats_steps=1, train_iterations=1, train_warmup=0, num_steps_per_env=2, out_dir=tmp_path,
                          tag="dt150", figure_worlds=2, variants=("physics_dt=0.006666666666666667 decimation=3",),
                          variant_wheel_model="slices:1")
    rows, _, _ = run_throughput(args)
    assert [(r.kind, r.options) for r in rows] == [("env", ""),
                                                   ("env", "physics_dt=0.006666666666666667 decimation=3")]
    assert all(r.status == "ok" for r in rows), [r.status for r in rows]
    assert all(r.train_env_steps_per_s > 0 for r in rows)


@pytest.mark.slow
def test_sweep_with_ceiling_and_variant(tmp_path):
    args = ThroughputArgs(device="cpu", wheel_models=("sphere",), worlds=(2,), env_steps=2, warmup=1, stats_steps=1,
                          train_iterations=0, out_dir=tmp_path, tag="smoke", figure_worlds=2, ceiling=True,
                          variants=("solver_iterations=5 ls_iterations=10",), variant_wheel_model="sphere")
    rows, csv_path, _ = run_throughput(args)
    assert [(r.kind, r.options) for r in rows] == [
        ("env", ""), ("bare", ""), ("humanoid", ""),
        ("env", "solver_iterations=5 ls_iterations=10"), ("bare", "solver_iterations=5 ls_iterations=10")]
    assert all(r.status == "ok" for r in rows), [r.status for r in rows]
    env, bare = rows[0], rows[1]
    # the bare row times the env's own simulator: same model, same buffers
    assert (bare.nconmax, bare.njmax) == (env.nconmax, env.njmax) and bare.contacts_mean == 8
    assert "sphere" in format_ceiling(rows) and "solver_iterations=5" in format_options(rows)
    assert len(read_csv(csv_path)) == 5


def _step_outputs(worlds: int, *, policy_value: float = 0.0):
    obs = {"policy": torch.full((worlds, 4), policy_value), "critic": torch.zeros(worlds, 3),
           "amp": torch.zeros(worlds, 6)}
    extras = {"log": {"a": torch.tensor(1.0)}, "terminal_amp_obs": torch.zeros(worlds, 6)}
    return obs, torch.zeros(worlds), extras


def test_soak_checks_count_what_they_should():
    checks = SoakChecks(3, num_reasons=6, time_out_code=5, device="cpu")
    no_flags = torch.zeros(3, dtype=torch.int32)
    obs, reward, extras = _step_outputs(3)
    checks.update(obs, reward, torch.tensor([0, 1, 0]), extras, torch.tensor([0, 2, 0]), no_flags)
    assert checks.report({1: "non_finite", 2: "base_too_low"}, max_restart_streak=3)["passed"]
    # world 1 falls again on the first step after each reset: a restart streak
    checks.update(obs, reward, torch.tensor([0, 1, 0]), extras, torch.tensor([0, 1, 0]), no_flags)
    checks.update(obs, reward, torch.tensor([0, 1, 0]), extras, torch.tensor([0, 1, 0]), no_flags)
    report = checks.report({1: "non_finite", 2: "base_too_low"}, max_restart_streak=3)
    assert report["max_restart_streak"] == 2 and report["passed"]
    assert report["resets_by_reason"] == {"non_finite": 2, "base_too_low": 1}
    assert report["worlds_reset_for_nonfinite_physics"] == 2
    checks.update(obs, reward, torch.tensor([0, 1, 0]), extras, torch.tensor([0, 1, 0]), no_flags)
    assert not checks.report({1: "non_finite"}, max_restart_streak=3)["passed"]

    checks = SoakChecks(3, num_reasons=6, time_out_code=5, device="cpu")
    bad_obs, reward, extras = _step_outputs(3, policy_value=math.nan)
    checks.update(bad_obs, reward, torch.tensor([0, 0, 2]), extras, torch.zeros(3, dtype=torch.int64),
                  torch.tensor([0, 4, 0], dtype=torch.int32))
    report = checks.report({}, max_restart_streak=3)
    assert report["nonfinite_values"] == dict.fromkeys(LEARNER_INPUTS, 0) | {"policy_obs": 12}
    assert report["overflow_worlds"] == 1 and report["invalid_done_values"] == 1
    assert len(report["failures"]) == 3 and not report["passed"]


@pytest.mark.slow
def test_soak_cpu_smoke(tmp_path):
    report = run_soak(SoakArgs(device="cpu", worlds=2, steps=4, out_dir=tmp_path, tag="smoke", sim=("njmax=700",)))
    assert report["passed"], report["failures"]
    assert report["njmax"] == 700 and report["sim_options"] == {"njmax": 700}  # --sim reached the simulator
    assert report["steps"] == 4 and report["overflow_worlds"] == 0
    # the robots stand on their wheels: contacts every step, at least 4 pyramidal rows per contact
    assert 8 <= report["contacts_max"] <= report["nconmax"]
    assert 4 * 8 <= report["constraint_rows_max"] <= report["njmax"]
    assert (tmp_path / "smoke_soak.json").is_file()


@pytest.mark.slow
def test_a_soak_with_a_trained_policy_skates_and_counts_the_rows_a_skater_makes(tmp_path):
    """Random actions make robots that fall and lie on few contacts; the shipped Pump policy keeps its worlds up on
    both skates, and the soak's per-world means must show it (1.7x the rows on 8 worlds x 200 steps, results/)."""
    from newton_skate import REPO_ROOT

    common = dict(device="cpu", worlds=4, steps=120, out_dir=tmp_path, seed=3)
    skating = run_soak(SoakArgs(**common, checkpoint=REPO_ROOT / "policies" / "pump", tag="policy"))
    falling = run_soak(SoakArgs(**common, tag="random"))
    assert skating["passed"] and falling["passed"]
    assert skating["actions"].startswith("policy") and falling["actions"] == "random"
    falls = {k: v for k, v in skating["resets_by_reason"].items() if k != "time_out"}
    assert sum(falls.values()) == 0, falls
    assert sum(v for k, v in falling["resets_by_reason"].items() if k != "time_out") > 0
    assert skating["constraint_rows_mean"] > 1.3 * falling["constraint_rows_mean"]
    assert 4 * skating["contacts_mean"] <= skating["constraint_rows_mean"] <= skating["constraint_rows_max"]
