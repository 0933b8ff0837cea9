"""Dataset build: the synthesized variants fit each gait's task, and joined clips keep their own segments."""

import numpy as np
import pytest

from newton_skate.motion.build import concatenate_motions, session_params
from newton_skate.motion.dataset import amp_arrays, default_dataset_path
from newton_skate.motion.process import process_clip
from newton_skate.motion.synth import PumpGlideParams, synthesize_pump_glide
from newton_skate.tasks import GAITS


@pytest.mark.parametrize("gait", sorted(GAITS))
def test_sessions_span_the_commanded_speeds_from_rest(gait):
    low, high = GAITS[gait]().commands.lin_vel_x
    for params in session_params(gait):
        plateaus = params.profile.plateaus
        assert plateaus[0][0] == 0.0 and plateaus[-1][0] == 0.0, "every session starts and ends standing"
        assert all(0.0 <= speed <= high for speed, _ in plateaus)
    top = max(speed for params in session_params(gait) for speed, _ in params.profile.plateaus)
    assert top == pytest.approx(high)
    assert default_dataset_path(gait).name == GAITS[gait]().amp.motion_file.split("/")[-1]


def test_joined_clips_keep_separate_segments():
    slow = process_clip(synthesize_pump_glide(PumpGlideParams(duration=1.0, speed=0.3, period=2.0)))[0]
    fast = process_clip(synthesize_pump_glide(PumpGlideParams(duration=1.0, speed=0.7, period=1.3)))[0]
    joined = concatenate_motions([slow, fast])
    np.testing.assert_array_equal(np.unique(joined.segment_ids), [0, 1])
    _, windows, ends = amp_arrays(joined)
    # Each clip of n frames gives n - 4 windows; none ends in the first 4 frames of the second clip.
    assert len(windows) == len(slow.root_pos) - 4 + len(fast.root_pos) - 4
    assert not set(ends.tolist()) & set(range(len(slow.root_pos), len(slow.root_pos) + 4))


def test_gmr_clip_mixes_with_synthesized_sessions(tmp_path, monkeypatch):
    """A retargeted clip goes through the same processing as the sessions and keeps its own segment."""
    import newton_skate.motion.build as build
    from newton_skate.motion.dataset import MotionDataset
    from newton_skate.motion.gmr import load_motion, write_gmr_pickle
    from newton_skate.motion.profile import SpeedProfile
    from newton_skate.motion.sessions import PumpSessionParams, synthesize_pump_session

    session = synthesize_pump_session(PumpSessionParams(profile=SpeedProfile(plateaus=((0.0, 0.5), (0.3, 0.5)))))
    monkeypatch.setattr(build, "synthesized_clips",
                        lambda gait, session_overrides=None: [session])  # one short session, not the full set
    retargeted = synthesize_pump_glide(PumpGlideParams(duration=1.0, speed=0.6, period=1.3))
    retargeted.root_pos[:, 2] += 0.072  # GMR puts the soles on the floor; processing lowers it onto the wheels
    pkl = write_gmr_pickle(retargeted, tmp_path / "retargeted.pkl")
    path, report, _ = build.build_dataset("pump", source=[pkl], with_synth=True, out=tmp_path / "mixed.npz")
    dataset = MotionDataset(path)
    assert [c["source"] for c in report["clips"]] == [session.source, str(pkl)]
    assert report["clips"][1]["ground_shift_m"] == pytest.approx(-0.072, abs=1e-3)
    alone = process_clip(load_motion(pkl))[0]
    segments = dataset.segment_ids.numpy()
    assert set(segments.tolist()) == {0, 1}
    np.testing.assert_allclose(dataset.states["joint_pos"].numpy()[segments == 1], alone.joint_pos, atol=1e-6)
    assert dataset.window_forward_speed.numpy()[segments[dataset.window_end.numpy()] == 1].mean() > 0.5
    assert dataset.num_windows == dataset.num_frames - 2 * 4  # windows never straddle the two sources
