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


def test_simulator_options_are_named_in_the_report(tmp_path):
    results = _results(engines=("newton",))
    write_outputs(results, tmp_path)
    assert "simulator options" not in (tmp_path / "report.md").read_text()  # the training settings: no line
    results["meta"]["sim_options"] = {"contact_solimp_dmin": 0.95, "contact_solimp_dmax": 0.99}
    write_outputs(results, tmp_path)
    assert "`contact_solimp_dmin=0.95 contact_solimp_dmax=0.99`" in (tmp_path / "report.md").read_text()


def test_the_report_says_whether_the_speed_rises_with_the_command(tmp_path):
    results = _results(engines=("newton",))
    write_outputs(results, tmp_path)
    text = (tmp_path / "report.md").read_text()
    assert text.count("Speed against the command (newton): rises through every command.") == 2  # sweep, Push
    push = results["engines"]["newton"]["push-velocity"]
    push["per_command"]["0.20"]["speed"]["mean"] = 0.05  # below the 0.10 command's 0.12
    push["speed_order_breaks"] = protocols.speed_order_breaks(push["per_command"])
    write_outputs(results, tmp_path)
    text = (tmp_path / "report.md").read_text()
    assert "**The speed does not rise with the command** (newton; 0.20 m/s: 0.050 ≤ 0.120 at 0.10)." in text
    # a metrics.json written before the check holds the speeds: the redrawn report reads the order from them
    del push["speed_order_breaks"]
    write_outputs(results, tmp_path)
    assert "**The speed does not rise with the command** (newton; 0.20 m/s: 0.050 ≤ 0.120 at 0.10)." in (
        tmp_path / "report.md").read_text()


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


class FallingEngine(SyntheticEngine):
    """Every trial falls at ``fall_step`` (before every protocol's statistics window at time scale 0.5)."""

    def run(self, plan):
        """The synthetic traces with every trial terminated early."""
        traces = super().run(plan)
        traces.first_termination[:] = self.fall_step
        traces.termination_reason[:] = 3
        return traces


def _fallen_results(fall_step: int) -> dict:
    options = ProtocolOptions(trials=2, time_scale=0.5)
    engine = FallingEngine(fall_step=fall_step)
    meta = {"gait": "push", "checkpoint": "untrained", "wheel_model": "slices:9", "device": "cpu", "seed": 0,
            "time_scale": 0.5, "dt": 0.02}
    runs = {name: fn(engine, options) for name, fn in protocols.PROTOCOLS.items()}
    return {"meta": meta, "engines": {"newton": runs}}


def test_trials_that_fell_before_the_window_are_reported_not_a_crash(tmp_path):
    # at time scale 0.5 the Push window opens at 5.5 s and the sweep's at 1.5 s: step 10 (0.22 s) is before both
    results = _fallen_results(fall_step=10)
    push = results["engines"]["newton"]["push-velocity"]["per_command"]["0.10"]
    assert push["fell_before_window"] == 2 and push["trials"] == 2
    assert results["engines"]["newton"]["push-support"]["fell_before_window"] == 2
    written = write_outputs(results, tmp_path)
    assert sorted(p.stem for p in written["figures"]) == sorted(FIGURES)
    text = (tmp_path / "report.md").read_text()
    assert "newton: 10 of 10 trials fell before the window" in text  # 5 Push commands x 2 trials
    assert "fell before the window (of 2)" in text  # the column header says what the count is out of


def test_trials_that_fell_inside_the_window_still_count_in_its_statistics():
    # step 400 (8.02 s) is inside the Push window (5.5 s ... 10 s at time scale 0.5)
    push = _fallen_results(fall_step=400)["engines"]["newton"]["push-velocity"]["per_command"]["0.10"]
    assert push["fell_before_window"] == 0 and push["tilt_rms_deg"] > 0


def test_one_trial_is_not_written_as_trials(tmp_path):
    options = ProtocolOptions(trials=1, time_scale=0.5)
    engine = SyntheticEngine()
    meta = {"gait": "pump", "checkpoint": "untrained", "wheel_model": "slices:9", "device": "cpu", "seed": 0,
            "time_scale": 0.5, "dt": 0.02}
    results = {"meta": meta, "engines": {"newton": {n: fn(engine, options) for n, fn in protocols.PROTOCOLS.items()}}}
    text = write_outputs(results, tmp_path)["report"].read_text()
    assert "1 trials" not in text and "1 trial per command" in text and "1 trial per cell" in text


def test_heat_map_labels_are_black_on_light_cells_and_white_on_dark_ones(tmp_path, monkeypatch):
    import matplotlib
    from matplotlib.figure import Figure

    from newton_skate.eval.report import figure_robustness, label_colour

    viridis = matplotlib.colormaps["viridis"]
    assert label_colour(viridis(1.0)) == "black"  # the yellow of a completion rate of 1
    assert label_colour(viridis(0.0)) == "white"  # the dark purple of 0
    drawn = []
    monkeypatch.setattr(Figure, "savefig", lambda figure, *args, **kwargs: drawn.append(figure))  # keep it to read
    figure_robustness(_results(engines=("newton",)), tmp_path / "robustness.png")
    colours = {text.get_text(): text.get_color() for text in drawn[0].axes[0].texts}
    assert colours["1.00"] == "black"  # the synthetic run's cells without a fall
