"""report.py and the ``python -m newton_skate.eval`` verbs on synthetic-engine metrics (fast, no simulator)."""

from __future__ import annotations

import json

import mujoco

from newton_skate.eval import protocols
from newton_skate.eval.__main__ import mjcf, report
from newton_skate.eval.protocols import ProtocolOptions
from newton_skate.eval.report import FIGURES, write_outputs
from tests.eval.test_protocols import SyntheticEngine


def _results(engines=("newton", "mujoco")) -> dict:
    options = ProtocolOptions(trials=2, time_scale=0.5)
    runs = {}
    for engine_name in engines:
        engine = SyntheticEngine(fall_step=20)
        engine.name = engine_name
        runs[engine_name] = {name: fn(engine, options) for name, fn in protocols.PROTOCOLS.items()}
    meta = {"gait": "pump", "checkpoint": "untrained", "wheel_model": "slices:9", "device": "cpu", "seed": 0,
            "time_scale": 0.5, "dt": 0.02, "recordings": ["recordings/pump-sweep.rrd"]}
    return {"meta": meta, "engines": runs}


def test_every_table_and_figure_is_written(tmp_path):
    written = write_outputs(_results(), tmp_path)
    assert sorted(p.stem for p in written["figures"]) == sorted(FIGURES)
    text = (tmp_path / "report.md").read_text()
    for heading in ("Pump Glide velocity sweep", "Push Glide forward velocity response", "Pump Glide long horizon",
                    "Push Glide support-phase timing", "Robustness", "Sim2sim: Newton / MuJoCo"):
        assert f"## {heading}" in text
    assert "| mujoco | 0.10 |" in text and "| newton | 0.10 |" in text
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert saved["engines"]["newton"]["pump-sweep"]["per_command"]["0.10"]["completion_rate"] == 0.5


def test_report_verb_redraws_from_metrics_json(tmp_path):
    write_outputs(_results(engines=("newton",)), tmp_path / "first")
    report(tmp_path / "first" / "metrics.json", tmp_path / "again")
    assert (tmp_path / "again" / "report.md").read_text() == (tmp_path / "first" / "report.md").read_text()
    assert "Sim2sim" not in (tmp_path / "again" / "report.md").read_text()


def test_mjcf_verb_writes_a_loadable_model(tmp_path):
    mjcf(tmp_path / "t1.xml", "sphere")
    assert mujoco.MjModel.from_xml_path(str(tmp_path / "t1.xml")).njnt == 32


def test_tilt_is_reported_in_radians_with_degrees_in_brackets():
    from newton_skate.eval.report import _tilt

    assert _tilt({"tilt_rms_deg": 7.5631}) == "0.132 (7.6°)"  # the paper's 0.132 rad long-horizon tilt
    assert _tilt({"tilt_rms_deg": float("nan")}) == "–"
    assert _tilt({}) == "–"
