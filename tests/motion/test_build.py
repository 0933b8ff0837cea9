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
