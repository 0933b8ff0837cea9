"""AMP dataset: features are the env's amp_frame output, windows respect segments, the sampler works."""

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from newton_skate.kernels.amp import amp_frames_from_kinematics
from newton_skate.motion.dataset import MotionDataset, amp_arrays, default_dataset_path
from newton_skate.motion.kinematics import forward_kinematics
from newton_skate.motion.process import ProcessedMotion
from newton_skate.robot import t1

CONTROLLED = t1.joint_indices(t1.CONTROLLED_JOINTS)


def _motion(segment_lengths, *, yaw=np.pi / 2, lin_vel=(1.0, 0.0, 0.0), ang_vel=(1.0, 0.0, 2.0)) -> ProcessedMotion:
    num = sum(segment_lengths)
    root_pos = np.tile([5.0, 3.0, 0.7], (num, 1))
    quat = np.tile(Rotation.from_euler("z", yaw).as_quat(), (num, 1))
    joint_pos = np.zeros((num, 23))
    joint_pos[:, CONTROLLED] = np.linspace(-0.5, 0.5, 21)
    state = forward_kinematics(root_pos, quat, joint_pos)
    return ProcessedMotion(
        fps=50.0, root_pos=root_pos, root_quat_xyzw=quat, root_lin_vel_w=np.tile(lin_vel, (num, 1)),
        root_ang_vel_w=np.tile(ang_vel, (num, 1)), joint_pos=joint_pos, joint_vel=np.full((num, 23), 0.25),
        key_points_w=state.key_points, frame_index=np.arange(num, dtype=np.int32),
        segment_ids=np.concatenate([np.full(n, k) for k, n in enumerate(segment_lengths)]).astype(np.int32),
        source="test",
    )


def test_frame_layout_hand_checked():
    frames, _, _ = amp_arrays(_motion([5]))
    frame = frames[0]
    np.testing.assert_allclose(frame[0:21], np.linspace(-0.5, 0.5, 21), atol=1e-7)
    np.testing.assert_allclose(frame[21:42], 0.25)
    # Root yawed +90°: world +x velocity is the base's -y; world ω (1, 0, 2) is (0, -1, 2) in the base.
    np.testing.assert_allclose(frame[54:57], (0.0, -1.0, 0.0), atol=1e-6)
    np.testing.assert_allclose(frame[57:60], (0.0, -1.0, 2.0), atol=1e-6)
    # Key points in the base frame do not depend on the root pose; check them against FK at the origin.
    at_origin = forward_kinematics(np.zeros((1, 3)), np.array([[0.0, 0.0, 0.0, 1.0]]), _motion([1]).joint_pos)
    np.testing.assert_allclose(frame[42:54], at_origin.key_points[0].ravel(), atol=1e-5)


def test_windows_do_not_straddle_segments():
    frames, windows, ends = amp_arrays(_motion([6, 7, 3]))  # the 3-frame segment yields no window
    np.testing.assert_array_equal(ends, [4, 5, 10, 11, 12])
    for window, end in zip(windows, ends, strict=True):
        np.testing.assert_array_equal(window, frames[end - 4 : end + 1].ravel())


@pytest.mark.parametrize("gait", ["pump", "push"])
def test_committed_dataset_features_equal_amp_frames_from_kinematics(gait):
    path = default_dataset_path(gait)
    assert path.stat().st_size < 3.5e6
    with np.load(path) as data:
        frames = amp_frames_from_kinematics(
            data["root_pos"], data["root_quat_xyzw"], data["root_lin_vel_w"], data["root_ang_vel_w"],
            data["joint_pos"][:, CONTROLLED], data["joint_vel"][:, CONTROLLED], data["key_points_w"], device="cpu",
        )
        np.testing.assert_array_equal(frames, data["amp_frames"])
        ends, segments = data["window_end"], data["segment_ids"]
        for k in (0, len(ends) // 2, len(ends) - 1):
            np.testing.assert_array_equal(data["amp_windows"][k], frames[ends[k] - 4 : ends[k] + 1].ravel())
            assert len(set(segments[ends[k] - 4 : ends[k] + 1].tolist())) == 1
        assert float(data["fps"]) == 50.0 and str(data["gait"]) == gait
        assert tuple(data["joint_names"]) == t1.JOINT_NAMES


def test_sampler_returns_windows_and_matching_states():
    dataset = MotionDataset(default_dataset_path("push"), device="cpu", seed=0)
    windows = dataset.sample_amp_windows(64)
    assert windows.shape == (64, 300) and windows.dtype == torch.float32
    states = dataset.sample_states(32)
    assert states["joint_pos"].shape == (32, 23) and states["root_quat_xyzw"].shape == (32, 4)
    assert states["amp_window"].shape == (32, 300)
    torch.testing.assert_close(states["root_quat_xyzw"].norm(dim=1), torch.ones(32), atol=1e-5, rtol=0)
    # The window that comes with a state ends at that state: its newest frame's joints are the state's.
    torch.testing.assert_close(states["amp_window"][:, 240:261], states["joint_pos"][:, CONTROLLED])
    again = MotionDataset(default_dataset_path("push"), device="cpu", seed=0).sample_amp_windows(64)
    torch.testing.assert_close(windows, again)


def test_missing_dataset_names_path_and_command(tmp_path):
    expected = r"pump_glide.npz not found.*python -m newton_skate.motion build --gait pump"
    with pytest.raises(FileNotFoundError, match=expected):
        MotionDataset(tmp_path / "pump_glide.npz")


def test_task_config_motion_files_load_from_any_working_directory(tmp_path, monkeypatch):
    from newton_skate.tasks import GAITS

    monkeypatch.chdir(tmp_path)
    for gait, factory in GAITS.items():
        dataset = MotionDataset(factory().amp.motion_file)
        assert dataset.gait == gait and dataset.sample_amp_windows(4).shape == (4, 300)


COVERAGE_GAP = {"pump": 0.1, "push": 0.2}
"""Widest speed interval [m/s] of the command range that a shipped dataset may leave uncovered (issue 13)."""
MAX_CHANGE_PER_FRAME = {"joint_pos": 0.15, "joint_vel": 4.0, "root_lin_vel_w": 0.05, "root_ang_vel_w": 0.2}
"""Largest change between consecutive 50 Hz frames of one segment: 7.5 rad/s, 200 rad/s² (the processing's
acceleration limit), 2.5 m/s², 10 rad/s²; a splice of two poses or speeds exceeds them."""


def _largest_jump(data) -> dict[str, float]:
    """Largest per-frame change of each state field within segments."""
    same = data["segment_ids"][1:] == data["segment_ids"][:-1]
    return {k: float(np.abs(np.diff(data[k], axis=0))[same].max()) for k in MAX_CHANGE_PER_FRAME}


def test_forward_speed_is_the_heading_frame_velocity():
    from newton_skate.motion.dataset import forward_speed

    motion = _motion([6, 7], yaw=np.pi / 2, lin_vel=(0.3, 1.5, 0.0))  # facing +y: forward = world +y
    np.testing.assert_allclose(forward_speed(motion.root_quat_xyzw, motion.root_lin_vel_w), 1.5, atol=1e-12)
    tilted = Rotation.from_euler("ZY", [[np.pi, 0.3]]).as_quat()  # facing -x, pitched: forward = -v_x
    np.testing.assert_allclose(forward_speed(tilted, np.array([[-0.7, 0.0, 0.2]])), 0.7, atol=1e-12)


def test_dataset_exposes_frame_and_window_forward_speed(tmp_path):
    from newton_skate.motion.dataset import save_dataset

    motion = _motion([6, 7], yaw=0.0, lin_vel=(0.0, 0.0, 0.0))
    motion.root_lin_vel_w[:, 0] = np.arange(13) * 0.1
    dataset = MotionDataset(save_dataset(motion, tmp_path / "d.npz", gait="pump", report={}))
    torch.testing.assert_close(dataset.frame_forward_speed, torch.arange(13, dtype=torch.float32) * 0.1)
    torch.testing.assert_close(dataset.window_forward_speed, dataset.frame_forward_speed[dataset.window_end])
    assert dataset.window_forward_speed.shape == (dataset.num_windows,)


@pytest.mark.parametrize("gait", ["pump", "push"])
def test_shipped_dataset_stands_and_covers_the_command_range(gait):
    from newton_skate.motion.stats import largest_speed_gap
    from newton_skate.tasks import GAITS

    dataset = MotionDataset(default_dataset_path(gait))
    speed = dataset.frame_forward_speed.numpy()
    segments = dataset.segment_ids.numpy()
    high = GAITS[gait]().commands.lin_vel_x[1]
    gap, where = largest_speed_gap(speed, 0.0, high)
    assert gap <= COVERAGE_GAP[gait], f"{gait}: no frame between {where:.2f} and {where + gap:.2f} m/s"
    assert (np.abs(speed) < 0.02).mean() > 0.1, "standing frames are missing"
    assert (np.abs(dataset.window_forward_speed.numpy()) < 0.02).sum() > 100, "no standing windows for RSI"
    for g in np.unique(segments):  # every segment starts from rest and stops
        rows = np.nonzero(segments == g)[0]
        assert np.abs(speed[rows[:10]]).max() < 0.03 and np.abs(speed[rows[-10:]]).max() < 0.03


@pytest.mark.parametrize("gait", ["pump", "push"])
def test_shipped_dataset_has_no_pose_or_velocity_jumps(gait):
    with np.load(default_dataset_path(gait)) as data:
        data = {k: data[k] for k in ("segment_ids", *MAX_CHANGE_PER_FRAME)}
    jumps = _largest_jump(data)
    for key, limit in MAX_CHANGE_PER_FRAME.items():
        assert jumps[key] <= limit, f"{gait} {key}: per-frame change {jumps[key]:.3g} > {limit}"
    # The check sees a splice: the last frames of one session glued to the cruise of another.
    rows = np.nonzero(data["segment_ids"] == 0)[0]
    cruise = rows[len(rows) // 2]
    spliced = {k: np.concatenate([v[rows[-3:]], v[cruise : cruise + 3]]) for k, v in data.items()}
    spliced["segment_ids"][:] = 0
    jumped = _largest_jump(spliced)
    assert any(jumped[k] > limit for k, limit in MAX_CHANGE_PER_FRAME.items())


def test_push_dataset_ships_left_right_mirrored_sessions():
    with np.load(default_dataset_path("push")) as data:
        segments, root_pos, joint_pos = data["segment_ids"], data["root_pos"], data["joint_pos"]
    count = int(segments.max()) + 1
    assert count % 2 == 0
    left_roll, right_roll = t1.JOINT_NAMES.index("Left_Hip_Roll"), t1.JOINT_NAMES.index("Right_Hip_Roll")
    for g in range(0, count, 2):
        a, b = segments == g, segments == g + 1
        np.testing.assert_allclose(root_pos[b] * [1, -1, 1], root_pos[a], atol=1e-5)
        np.testing.assert_allclose(joint_pos[b, right_roll], -joint_pos[a, left_roll], atol=1e-5)


def test_a_restricted_reference_draws_only_moving_windows_and_starts_keep_every_window():
    dataset = MotionDataset(default_dataset_path("push"), seed=0)
    kept = dataset.restrict_reference(0.1)
    moving = dataset.window_forward_speed >= 0.1
    assert kept == int(moving.sum()) and 0 < kept < dataset.num_windows  # 26 % of its frames stand
    allowed = dataset.amp_windows[moving]
    sampled = dataset.sample_amp_windows(64)
    match = (sampled[:, None, :] == allowed[None, :, :]).all(dim=-1).any(dim=1)
    assert bool(match.all())
    starts = dataset.window_forward_speed[dataset.window_end.new_tensor(
        [int(torch.nonzero(dataset.window_end == f).flatten()[0]) for f in dataset.sample_states(256)["frame_index"]])]
    assert bool((starts < 0.1).any())  # reference-state starts still stand at times
    assert dataset.restrict_reference(None) == dataset.num_windows


def test_a_reference_speed_no_window_reaches_is_named():
    dataset = MotionDataset(default_dataset_path("push"))
    with pytest.raises(ValueError, match=r"no reference window .* moves at >= 5.0 m/s \(fastest 2\.0"):
        dataset.restrict_reference(5.0)


def test_a_reference_speed_that_is_not_finite_is_refused_by_the_config():
    from newton_skate.tasks.common import AmpConstantsCfg

    with pytest.raises(ValueError, match="amp.reference_min_speed must be finite"):
        AmpConstantsCfg(reference_min_speed=float("nan"))
