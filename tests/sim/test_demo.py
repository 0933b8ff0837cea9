"""The glide demo writes a rerun recording that reads back with the robot, contacts and plots."""

from __future__ import annotations

import subprocess
import sys

import pytest

from newton_skate.replay.recorder import read_recording_entities
from newton_skate.robot.skate import WheelModel
from newton_skate.sim.config import contact_capacity
from newton_skate.sim.demo import measure_contacts, run_glide


def test_demo_recording_reads_back(tmp_path):
    path = tmp_path / "glide.rrd"
    report = run_glide(worlds=2, seconds=0.4, rrd=path, record_worlds=2, device="cpu")
    assert path.stat().st_size > 10_000
    entities = read_recording_entities(path)
    for world in (0, 1):
        assert f"world_{world}/bodies/Trunk" in entities
        assert f"world_{world}/bodies/Left_Wheel_0" in entities  # the rounded visual wheel
        assert f"world_{world}/contacts" in entities
        assert f"plots/world_{world}/base_speed_m_s" in entities
        assert f"plots/world_{world}/wheel_speed_rad_s/left_0" in entities
    assert report.root_pos.shape == (20, 2, 3)


@pytest.mark.slow
def test_demo_cli_checks_physics(tmp_path):
    path = tmp_path / "demo.rrd"
    result = subprocess.run(
        [sys.executable, "-m", "newton_skate.sim", "demo", "--worlds", "1", "--seconds", "2", "--rrd", str(path)],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert "physics checks passed" in result.stdout and path.exists()


@pytest.mark.parametrize("wheel_model", ["sphere", "slices:9"])
def test_contact_counts_stay_inside_the_buffers(wheel_model):
    row = measure_contacts(wheel_model, worlds=1, seconds=0.5, device="cpu")
    assert not row["overflow"]
    assert 8 <= row["contacts_max"] <= contact_capacity(WheelModel.parse(wheel_model))
    if wheel_model == "slices:9":
        # a crowned stack touches flat ground with a few central slices (2 MuJoCo points each), not all nine
        assert row["contacts_mean"] / 8 <= 2 * 3
