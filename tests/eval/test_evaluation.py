"""End to end on CPU with an untrained policy and tiny settings: every protocol runs (Newton and MuJoCo) and
writes valid metrics.json, report.md, figures and a rerun recording (newton_skate/eval/evaluation.py)."""

from __future__ import annotations

import json

import pytest

from newton_skate.eval.evaluation import EvalArgs, run_evaluation
from newton_skate.eval.protocols import PROTOCOLS
from newton_skate.eval.report import FIGURES
from newton_skate.tasks import GAITS

TINY = {"trials": 1, "time_scale": 0.02, "device": "cpu", "progress": False}
"""1 trial per command / cell; the 20 s protocols become 0.4 s, the 100 s one 2 s."""


def _check_outputs(out_dir, protocols, engines):
    text = (out_dir / "metrics.json").read_text()
    results = json.loads(text)  # strict JSON: NaN would be an invalid token
    assert "NaN" not in text
    assert set(results["engines"]) == set(engines)
    for engine in engines:
        assert set(results["engines"][engine]) == set(protocols)
        for name, m in results["engines"][engine].items():
            assert m["protocol"] == name and m["engine"] == engine
            if "per_command" in m:
                for c in m["per_command"].values():
                    assert 0.0 <= c["completion_rate"] <= 1.0
                    assert c["duration"]["max"] <= m["horizon_s"] + 1e-6
                    assert c["e_v"] is not None and c["e_v"] >= 0.0
            else:
                assert "cells" in m or 0.0 <= m["completion_rate"] <= 1.0
    report = (out_dir / "report.md").read_text()
    for figure in results["meta"].get("figures", []):
        assert figure in report
    pngs = sorted(p.stem for p in out_dir.glob("*.png"))
    assert pngs and set(pngs) <= set(FIGURES)
    for png in out_dir.glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"({png.name})" in report
    return results, report


@pytest.mark.slow
def test_pump_protocols_newton_and_mujoco(tmp_path):
    out = run_evaluation(EvalArgs(gait="pump", engine="mujoco", out_root=tmp_path, record_worlds=1, **TINY))
    results, report = _check_outputs(out, GAITS["pump"].protocols, ["newton", "mujoco"])
    assert "## Pump Glide velocity sweep" in report and "## Sim2sim: Newton / MuJoCo" in report
    sweep = results["engines"]["newton"]["pump-sweep"]
    assert list(sweep["per_command"]) == [f"{0.10 + 0.05 * i:.2f}" for i in range(9)]
    assert (out / "policy" / "policy.onnx").is_file() and (out / "policy" / "policy_contract.json").is_file()
    # same start states, twin models, same network: the two engines agree closely over the short run
    mj = results["engines"]["mujoco"]["pump-sweep"]
    for key, c in sweep["per_command"].items():
        assert abs(c["e_v"] - mj["per_command"][key]["e_v"]) < 0.01
        assert abs(c["tilt_rms_deg"] - mj["per_command"][key]["tilt_rms_deg"]) < 0.5
    assert {"speed_vs_command", "completion_vs_command", "tilt", "foot_separation", "long_horizon",
            "robustness"} <= {p.stem for p in out.glob("*.png")}
    from newton_skate.replay.recorder import read_recording_entities

    rrd = out / "recordings" / "pump-sweep.rrd"
    entities = read_recording_entities(rrd)
    assert any(e.startswith("world_0/bodies/") for e in entities)
    assert any(e.startswith("plots/world_0/speed") for e in entities)


@pytest.mark.slow
def test_push_protocols_newton(tmp_path, capsys):
    out = run_evaluation(EvalArgs(gait="push", engine="newton", out_root=tmp_path, record_worlds=0,
                                  protocols=("push-velocity", "push-support"), **TINY))
    results, report = _check_outputs(out, ("push-velocity", "push-support"), ["newton"])
    assert "## Push Glide forward velocity response" in report and "## Push Glide support-phase timing" in report
    support = results["engines"]["newton"]["push-support"]
    assert len(support["example"]["left_contact"]) == len(support["example"]["right_contact"]) > 0
    assert (out / "support_phases.png").is_file()
    printed = capsys.readouterr().out
    assert "Actor Model" not in printed and "MLP(" not in printed  # rsl-rl's network summary, unless --verbose


def test_unknown_protocol_and_missing_checkpoint_are_named(tmp_path):
    with pytest.raises(ValueError, match="unknown protocol"):
        run_evaluation(EvalArgs(gait="pump", protocols=("pump-swep",), out_root=tmp_path, **TINY))
    with pytest.raises(FileNotFoundError, match="does not exist"):
        run_evaluation(EvalArgs(gait="pump", checkpoint=str(tmp_path / "model_9.pt"), out_root=tmp_path, **TINY))
    # another gait's protocol is refused before an engine is built (it used to fail after 28 s of simulation)
    with pytest.raises(ValueError, match="push-velocity: not a protocol of the pump gait"):
        run_evaluation(EvalArgs(gait="pump", protocols=("push-velocity",), out_root=tmp_path, **TINY))
    assert not any(tmp_path.iterdir())


def test_bad_simulator_options_are_named_before_anything_runs(tmp_path):
    for items, message in ((("solver_iters=3",), "solver_iters=3"),
                           (("device=cuda:0",), "device is set by --device instead"),
                           (("contact_solimp_dmin=0.99",), "contact_solimp_dmin and contact_solimp_dmax"),
                           (("solver_iterations=three",), "is not a int"),
                           (("decimation=2",), "not the 0.02 s control period")):
        with pytest.raises(ValueError, match=f"--sim: .*{message}"):
            run_evaluation(EvalArgs(gait="pump", sim=items, out_root=tmp_path, **TINY))
    assert not any(tmp_path.iterdir())


def test_simulator_options_reach_the_evaluated_env():
    from newton_skate.eval.newton_engine import NewtonEngine

    engine = NewtonEngine("pump", checkpoint=None, device="cpu", progress=False,
                          sim_options={"contact_solimp_dmin": 0.95, "contact_solimp_dmax": 0.99})
    env = engine.make_env(num_envs=2, episode_length=1.0)
    assert env.sim.cfg.contact_solimp_dmin == 0.95 and env.sim.cfg.num_worlds == 2
    assert env.sim.solver.mjw_model.geom_solimp.numpy().reshape(-1, 5)[0, :2].tolist() == pytest.approx([0.95, 0.99])


def test_every_gait_protocol_is_registered():
    for names in (entry.protocols for entry in GAITS.values()):
        assert set(names) <= set(PROTOCOLS)


@pytest.mark.slow
def test_checkpoint_actor_is_the_evaluated_policy(tmp_path):
    import torch

    from newton_skate.eval.newton_engine import NewtonEngine

    trained = NewtonEngine("pump", checkpoint=None, device="cpu", seed=1, progress=False)
    env = trained.make_env(2, 1.0)
    trained.load_policy(env)
    path = tmp_path / "model_0.pt"
    trained.runner.save(str(path))
    loaded = NewtonEngine("pump", checkpoint=path, device="cpu", seed=2, progress=False)
    loaded.load_policy(env)
    fresh = NewtonEngine("pump", checkpoint=None, device="cpu", seed=2, progress=False)
    fresh.load_policy(env)
    obs = env.get_observations()
    with torch.inference_mode():
        torch.testing.assert_close(loaded.policy(obs), trained.policy(obs))
        assert not torch.allclose(fresh.policy(obs), trained.policy(obs))

    # stochastic: the same policy's actions drawn from its Gaussian, around the mean the default engine acts on
    noisy = NewtonEngine("pump", checkpoint=path, device="cpu", seed=2, progress=False, stochastic=True)
    noisy.load_policy(env)
    with torch.inference_mode():
        mean = loaded.policy(obs)
        samples = torch.stack([noisy.policy(obs) for _ in range(40)])  # 40 x 2 worlds x 23 actions
        std = noisy.runner.alg.actor.output_std  # the distribution's std, set by the samples' forward passes
    z = (samples - mean) / std
    assert abs(float(z.mean())) < 0.15 and 0.9 < float(z.std()) < 1.1
