"""benchmarks.contact_rows: per-world contacts and rows per scenario, MuJoCo Warp's stage tracer on the CPU, and the
random-target soak that the capacities must hold (issue 28)."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.contact_rows import (
    ContactRowsArgs,
    flatten_trace,
    format_stages,
    format_summary,
    rolling_speeds,
    run_contact_rows,
    run_scenario,
)
from newton_skate.robot.skate import WheelModel
from newton_skate.sim.config import contact_capacity
from newton_skate.sim.simulator import SimConfig, SkateSimulator


def test_flatten_trace_by_hand():
    trace = {"step": ((1.0, 2.0), {"collision": ((0.5,), {}), "solve": ((1.5, 0.5), {})})}
    assert flatten_trace(trace) == [("step", 3.0, 2), ("step/collision", 0.5, 1), ("step/solve", 2.0, 2)]


def test_rolling_speeds_stay_in_the_band_at_any_world_count():
    # 4 worlds: the speeds of the committed CPU results; 4096: a step per world gave world 4095 1024 m/s
    assert rolling_speeds(4).tolist() == [1.0, 1.25, 1.5, 1.75]
    assert rolling_speeds(1).tolist() == [1.0]
    many = rolling_speeds(4096)
    assert many.shape == (4096,) and many.min() == 1.0 and many.max() == 1.75
    assert np.all(np.diff(many) > 0)


def test_contact_rows_standing_and_rolling(tmp_path):
    args = ContactRowsArgs(scenarios=("standing", "rolling"), worlds=2, steps=2, settle=3, profile_steps=1,
                           out_dir=tmp_path, tag="t")
    summaries, stages, path = run_contact_rows(args)
    assert path.exists() and (tmp_path / "t_contact_rows_stages.csv").exists()
    for row in summaries:
        # upright wheels in the crouch: three slices per wheel touch, two rim points each, 4 pyramid rows a contact
        assert row["contacts_max"] >= 48 and row["rows_max"] == 4 * row["contacts_max"]
        assert row["overflow_worlds"] == 0 and row["substeps_sampled"] == 2 * 4
        assert 0.0 < row["collision_share"] < 1.0 and 0.0 < row["solve_share"] < 1.0
    names = {r["stage"].rsplit("/", 1)[-1] for r in stages}
    assert {"collision", "make_constraint", "solve", "newton (outside mjw.step)"} <= names
    assert "rolling" in format_summary(summaries) and "collision" in format_stages(stages)


@pytest.mark.slow
def test_random_targets_soak_stays_within_the_capacities():
    """Two worlds, 300 control steps of random PD targets (the robots fall, flail and lie), every substep."""
    sim = SkateSimulator(SimConfig(num_worlds=2, wheel_model="slices:9", device="cpu"))
    summary, _ = run_scenario(sim, "random", ContactRowsArgs(worlds=2, steps=300, profile_steps=0, seed=1))
    assert summary["overflow_worlds"] == 0
    assert summary["contacts_max"] <= sim.contact_bound
    assert summary["rows_max"] <= sim.njmax
    assert summary["pool_peak"] <= summary["naconmax"]
    assert summary["contacts_max"] > 0 and summary["trunk_height_end_m"] < 0.6  # they did fall


@pytest.mark.slow
def test_every_world_lying_sunk_on_its_skates_fits_the_pool():
    """With ``ground_contacts=wheels`` a lying robot's links pass through the floor and it sinks onto its skates:
    its wheels then make more contacts than upright ones. Every world can lie at once (the bare-physics ceiling's
    robots all fall), so the pool's mean share per world must hold that."""
    sim = SkateSimulator(SimConfig(num_worlds=4, wheel_model="slices:9", device="cpu", ground_contacts="wheels"))
    summary, _ = run_scenario(sim, "fallen", ContactRowsArgs(worlds=4, steps=40, settle=25, profile_steps=0))
    mean_share = contact_capacity(WheelModel.parse("slices:9"), wheels_only=True)
    assert summary["contacts_max"] > 80  # sunk: more than an upright robot's settle maximum
    assert summary["contacts_max"] <= mean_share <= sim.nconmax
    assert summary["overflow_worlds"] == 0
