"""Tests of the wheel-contact fidelity analysis (newton_skate/analysis/wheel.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from newton_skate.analysis.__main__ import main
from newton_skate.analysis.wheel import (
    band_support,
    band_volume,
    contact_hops,
    fidelity_table,
    model_volume,
    paper_numbers,
    run_wheel_analysis,
    sphere_volume,
    support_profile,
)
from newton_skate.robot.skate import SkateParams, WheelModel

PARAMS = SkateParams()
SLICE_COUNTS = (1, 3, 9, 15)


@pytest.fixture(scope="module")
def rows() -> dict[str, dict]:
    """The default fidelity table, keyed by model name."""
    models = [WheelModel.parse(text) for text in ("sphere", "slices:1", "slices:3", "slices:9", "slices:15")]
    models += [WheelModel.parse("barrel"), WheelModel.parse("mesh")]
    return {row["model"]: row for row in fidelity_table(PARAMS, models, samples=1501)}


def test_paper_numbers_match_the_paper():
    numbers = paper_numbers(PARAMS)
    # Exact values: eta = 48.149 %, phi_edge = 21.187 deg; the paper prints 48.2 % and 21.2 deg.
    assert numbers["eta_extra"] * 100.0 == pytest.approx(48.2, abs=0.1)
    assert round(numbers["eta_extra"] * 100.0, 2) == 48.15
    assert numbers["phi_edge_deg"] == pytest.approx(21.2, rel=1e-3)
    assert round(numbers["phi_edge_deg"], 1) == 21.2
    # Two spherical caps of height R - w/2 make up the difference.
    cap = PARAMS.wheel_radius - 0.5 * PARAMS.wheel_width
    caps = 2.0 * math.pi * cap**2 * (3.0 * PARAMS.wheel_radius - cap) / 3.0
    assert sphere_volume(PARAMS) - band_volume(PARAMS) == pytest.approx(caps, rel=1e-12)


def test_paper_numbers_reject_a_width_that_is_not_a_band():
    with pytest.raises(ValueError, match="wheel width"):
        paper_numbers(SkateParams(wheel_width=0.07))


def test_band_support_is_the_sphere_below_the_edge_and_the_edge_circle_past_it():
    phi_edge = paper_numbers(PARAMS)["phi_edge"]
    below = np.linspace(0.0, phi_edge, 50)
    height, lateral = band_support(PARAMS, below)
    np.testing.assert_allclose(height, PARAMS.wheel_radius, rtol=1e-12)
    np.testing.assert_allclose(lateral, 0.0, atol=1e-15)
    # Past the edge: brute force over points of the edge circle's bottom generator (y = w/2, z = -r_e).
    past = np.linspace(phi_edge + 1e-3, math.radians(40.0), 20)
    height, lateral = band_support(PARAMS, past)
    y, z = 0.5 * PARAMS.wheel_width, -PARAMS.edge_radius
    np.testing.assert_allclose(height, np.sin(past) * y - np.cos(past) * z, rtol=1e-12)
    np.testing.assert_allclose(lateral, np.cos(past) * y + np.sin(past) * z, atol=1e-15)
    assert np.all(height < PARAMS.wheel_radius)


def test_band_support_matches_brute_force_over_the_band_surface():
    ys = np.linspace(-0.5 * PARAMS.wheel_width, 0.5 * PARAMS.wheel_width, 4001)
    radii = np.sqrt(PARAMS.wheel_radius**2 - ys**2)
    phi = np.radians([0.0, 7.0, 15.0, 21.0, 25.0, 33.0])
    depth = np.sin(phi)[:, None] * ys[None, :] + np.cos(phi)[:, None] * radii[None, :]
    height, _ = band_support(PARAMS, phi)
    np.testing.assert_allclose(height, depth.max(axis=1), atol=1e-8)


def test_barrel_reproduces_the_band(rows):
    phi = np.linspace(0.0, math.radians(35.0), 400)
    band_height, band_lateral = band_support(PARAMS, phi)
    height, lateral = support_profile(WheelModel.parse("barrel"), PARAMS, phi)
    np.testing.assert_allclose(height, band_height, atol=1e-12)
    np.testing.assert_allclose(lateral, band_lateral, atol=1e-12)
    assert rows["barrel"]["max_height_error_mm"] < 1e-9
    assert rows["barrel"]["outside_cm3"] == 0.0


def test_slice_height_error_shrinks_with_slice_count(rows):
    errors = [rows[f"slices:{n}"]["max_height_error_mm"] for n in SLICE_COUNTS]
    assert errors[0] > errors[1] > errors[2] > errors[3] > 0.0
    # Single cylinder: worst where its rim is farthest out, sqrt(R^2 + (w/2)^2) - R.
    expected = 1e3 * (math.hypot(PARAMS.wheel_radius, 0.5 * PARAMS.wheel_width) - PARAMS.wheel_radius)
    assert errors[0] == pytest.approx(expected, rel=1e-5)
    jumps = [rows[f"slices:{n}"]["max_offset_jump_mm"] for n in SLICE_COUNTS]
    assert jumps[0] > jumps[1] > jumps[2] > jumps[3] > 0.0


def test_slices_touch_at_radius_r_upright_and_sit_higher_when_leaned():
    phi = np.linspace(0.0, math.radians(35.0), 300)
    band_height, _ = band_support(PARAMS, phi)
    for count in SLICE_COUNTS:
        height, lateral = support_profile(WheelModel.parse(f"slices:{count}"), PARAMS, phi)
        assert height[0] == pytest.approx(PARAMS.wheel_radius, rel=1e-12)
        assert lateral[0] == pytest.approx(0.0, abs=1e-15)  # flat central slice: centre of the line contact
        assert np.all(height >= band_height - 1e-12)  # the stack circumscribes the band


def test_single_slice_hops_to_its_rim_by_half_the_width():
    phi = np.linspace(0.0, math.radians(10.0), 101)
    hops = contact_hops(WheelModel.parse("slices:1"), PARAMS, phi)
    assert hops.jumps.size == 1
    assert hops.roll_angles[0] == pytest.approx(phi[1])
    assert hops.largest == pytest.approx(0.5 * PARAMS.wheel_width, rel=1e-3)
    assert contact_hops(WheelModel.parse("sphere"), PARAMS, phi).largest == 0.0


def test_sphere_is_exact_before_the_edge_and_worst_in_offset_past_it(rows):
    sphere = rows["sphere"]
    assert sphere["max_offset_error_edge_mm"] == 0.0
    phi_edge = paper_numbers(PARAMS)["phi_edge"]
    phi = np.linspace(0.0, phi_edge, 100)
    height, _ = support_profile(WheelModel.parse("sphere"), PARAMS, phi)
    np.testing.assert_allclose(height, band_support(PARAMS, phi)[0], atol=1e-15)
    # Past the edge the sphere keeps rolling on material the wheel does not have.
    expected = 1e3 * PARAMS.wheel_radius * math.sin(math.radians(35.0) - phi_edge)
    assert sphere["max_offset_error_past_mm"] == pytest.approx(expected, rel=1e-6)
    others = [row["max_offset_error_past_mm"] for name, row in rows.items() if name != "sphere"]
    assert sphere["max_offset_error_past_mm"] > max(others)


def test_extra_volume(rows):
    outside = [rows[f"slices:{n}"]["outside_cm3"] for n in SLICE_COUNTS]
    assert outside[0] > outside[1] > outside[2] > outside[3] > 0.0
    # One cylinder of radius R over the tread: pi R^2 w - V_band = pi w^3 / 12.
    assert outside[0] == pytest.approx(1e6 * math.pi * PARAMS.wheel_width**3 / 12.0, rel=1e-9)
    assert rows["sphere"]["outside_percent_sphere"] == pytest.approx(100.0 * paper_numbers(PARAMS)["eta_extra"])
    assert rows["sphere"]["outside_percent_sphere"] == pytest.approx(48.2, abs=0.1)
    assert rows["sphere"]["outside_percent_model"] == rows["sphere"]["outside_percent_sphere"]
    for count in SLICE_COUNTS:
        total, extra, missing = model_volume(WheelModel.parse(f"slices:{count}"), PARAMS)
        assert total - extra == pytest.approx(band_volume(PARAMS), rel=1e-12)
        assert missing == 0.0
    # The mesh is inscribed: nothing outside, a little missing.
    assert rows["mesh"]["outside_cm3"] == 0.0
    assert 0.0 < rows["mesh"]["missing_cm3"] < 0.01 * 1e6 * band_volume(PARAMS)


def test_mesh_follows_the_band_closely(rows):
    mesh = rows["mesh"]
    assert mesh["max_height_error_mm"] < 0.1
    assert mesh["max_height_error_mm"] < rows["slices:15"]["max_height_error_mm"]


def test_cli_writes_plot_and_table(tmp_path, capsys):
    plot, table = tmp_path / "wheel.png", tmp_path / "out" / "wheel.md"
    rows = run_wheel_analysis(plot=plot, table=table, models=("sphere", "slices:3", "barrel"))
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = table.read_text()
    assert [row["model"] for row in rows] == ["sphere", "slices:3", "barrel"]
    assert text.count("\n| `") == 3 and "`slices:3`" in text
    assert text in capsys.readouterr().out


def test_cli_module_entry_point(tmp_path, monkeypatch):
    table = tmp_path / "t.md"
    monkeypatch.setattr("sys.argv", ["newton_skate.analysis", "wheel", "--table", str(table), "--models", "mesh"])
    main()
    assert "`mesh`" in table.read_text()


def test_unknown_model_is_rejected():
    with pytest.raises(ValueError, match="unknown wheel model"):
        run_wheel_analysis(models=("cube",))


def test_phi_edge_is_named_in_the_legend_not_written_over_the_curves():
    from newton_skate.analysis.wheel import support_profiles_figure

    figure = support_profiles_figure(SkateParams(), [WheelModel.parse("slices:9"), WheelModel.parse("sphere")])
    for axes in figure.axes:
        assert not [t.get_text() for t in axes.texts if "phi_edge" in t.get_text()]  # no label inside the plot
        assert any(t.get_text().startswith("phi_edge = 21.19") for t in axes.get_legend().get_texts())
