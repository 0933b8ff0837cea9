"""The motion CLI end to end: synth → import → build → view, on temporary files."""

import numpy as np

from newton_skate.motion.__main__ import BuildArgs, import_, run_build, synth, view
from newton_skate.motion.dataset import MotionDataset
from newton_skate.motion.gmr import load_motion


def test_synth_import_build_view(tmp_path, capsys):
    pkl = tmp_path / "pump.pkl"
    synth("pump", pkl)
    clip = load_motion(pkl)
    assert clip.fps == 60.0 and clip.num_frames > 100
    import_(pkl)
    assert "removed: nothing" in capsys.readouterr().out
    dataset_path = run_build(BuildArgs(gait="pump", source=(pkl,), out=tmp_path / "pump_glide.npz"))
    dataset = MotionDataset(dataset_path, seed=1)
    assert dataset.num_windows == dataset.num_frames - 4
    assert np.isfinite(dataset.sample_amp_windows(8).numpy()).all()
    rrd = tmp_path / "pump.rrd"
    view(dataset_path, rrd=rrd, seconds=1.0, segment=0)
    assert rrd.stat().st_size > 10_000
    strided = tmp_path / "strided.rrd"
    view(dataset_path, rrd=strided, seconds=1.0, segment=0, stride=2)
    assert strided.stat().st_size < 0.8 * rrd.stat().st_size  # static parts (ground, setup) do not shrink


def test_stats_and_build_reject_a_rollout_too_short_for_a_window(tmp_path):
    import pytest

    from newton_skate.cli import CliError
    from newton_skate.motion.__main__ import stats

    with pytest.raises(CliError, match="--rollout-steps must be 0 or more than 5"):
        stats("pump", rollout_steps=3)
    with pytest.raises(CliError, match="--rollout-steps must be 0 or more than 5"):
        run_build(BuildArgs(gait="pump", out=tmp_path / "p.npz", rollout_steps=-1))
    assert not (tmp_path / "p.npz").exists()


def test_push_driven_speed_is_a_push_variant_written_elsewhere(tmp_path):
    import pytest

    from newton_skate.cli import CliError

    with pytest.raises(CliError, match="synthesized Push sessions only"):
        run_build(BuildArgs(gait="pump", out=tmp_path / "p.npz", push_driven_speed=True))
    with pytest.raises(CliError, match="give --out"):
        run_build(BuildArgs(gait="push", push_driven_speed=True))


def test_an_unknown_session_parameter_is_named():
    import pytest

    from newton_skate.motion.build import synthesized_clips

    with pytest.raises(ValueError, match=r"no parameter\(s\) \['push_speed'\]"):
        synthesized_clips("push", {"push_speed": True})
