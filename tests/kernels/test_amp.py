"""AMP frame layout, kinematic entry point, env window shifting and reset (kernels/amp.py)."""

from __future__ import annotations

import numpy as np
import pytest
import warp as wp
from scipy.spatial.transform import Rotation

from newton_skate.kernels import amp

from .reference import random_quats, rotate_inv

RTOL, ATOL = 1e-5, 1e-5  # float32 kernels vs float64 reference


def _random_clip(rng: np.random.Generator, num_frames: int) -> dict[str, np.ndarray]:
    return {
        "root_pos_w": rng.normal(size=(num_frames, 3)).astype(np.float32),
        "root_quat_xyzw": random_quats(rng, num_frames),
        "root_lin_vel_w": rng.normal(size=(num_frames, 3)).astype(np.float32),
        "root_ang_vel_w": rng.normal(size=(num_frames, 3)).astype(np.float32),
        "joint_pos": rng.normal(size=(num_frames, 21)).astype(np.float32),
        "joint_vel": rng.normal(size=(num_frames, 21)).astype(np.float32),
        "key_points_w": rng.normal(size=(num_frames, 4, 3)).astype(np.float32),
    }


def _reference_frames(clip: dict[str, np.ndarray]) -> np.ndarray:
    """AMP frames from the layout table of the module docstring, with scipy rotations."""
    q = clip["root_quat_xyzw"]
    num_frames = q.shape[0]
    rel = clip["key_points_w"] - clip["root_pos_w"][:, None, :]
    keys = np.stack([rotate_inv(q, rel[:, k]) for k in range(4)], axis=1).reshape(num_frames, 12)
    return np.concatenate(
        [clip["joint_pos"], clip["joint_vel"], keys, rotate_inv(q, clip["root_lin_vel_w"]),
         rotate_inv(q, clip["root_ang_vel_w"])], axis=1)


def test_frame_matches_reference(device, rng):
    clip = _random_clip(rng, 11)
    frames = amp.amp_frames_from_kinematics(**clip, device=device)
    assert frames.shape == (11, amp.AMP_FRAME_SIZE) and frames.dtype == np.float32
    np.testing.assert_allclose(frames, _reference_frames(clip), rtol=RTOL, atol=ATOL)
    assert sum(size for _, size in amp.AMP_FRAME_TERMS) == amp.AMP_FRAME_SIZE


def test_known_pose_gives_known_base_frame_key_points(device):
    """Base yawed +90 deg at (1, 2, 0.7): a key point 0.3 m along world +y is 0.3 m along base +x."""
    clip = {
        "root_pos_w": np.array([[1.0, 2.0, 0.7]]),
        "root_quat_xyzw": Rotation.from_euler("z", 90, degrees=True).as_quat()[None],
        "root_lin_vel_w": np.array([[0.0, 1.5, 0.0]]),  # forward in the base frame
        "root_ang_vel_w": np.array([[0.0, 0.0, 0.4]]),
        "joint_pos": np.arange(21, dtype=np.float32)[None] * 0.01,
        "joint_vel": -np.arange(21, dtype=np.float32)[None],
        "key_points_w": np.array([[[1.0, 2.3, 0.7], [0.0, 2.0, 0.7], [1.0, 2.0, 0.0], [1.0, 2.0, 1.7]]]),
    }
    frame = amp.amp_frames_from_kinematics(**clip, device=device)[0]
    np.testing.assert_allclose(frame[:21], clip["joint_pos"][0], atol=1e-7)
    np.testing.assert_allclose(frame[21:42], clip["joint_vel"][0], atol=1e-7)
    expected_keys = [[0.3, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -0.7], [0.0, 0.0, 1.0]]
    np.testing.assert_allclose(frame[42:54].reshape(4, 3), expected_keys, atol=1e-6)
    np.testing.assert_allclose(frame[54:57], [1.5, 0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(frame[57:60], [0.0, 0.0, 0.4], atol=1e-6)


def test_unnormalized_quaternions_are_normalized(device, rng):
    clip = _random_clip(rng, 4)
    scaled = dict(clip, root_quat_xyzw=clip["root_quat_xyzw"] * 3.0)
    np.testing.assert_allclose(
        amp.amp_frames_from_kinematics(**scaled, device=device),
        amp.amp_frames_from_kinematics(**clip, device=device), rtol=RTOL, atol=ATOL)


def test_bad_shape_names_the_input(rng):
    clip = _random_clip(rng, 4)
    clip["joint_vel"] = clip["joint_vel"][:, :20]
    with pytest.raises(ValueError, match="joint_vel must have shape"):
        amp.amp_frames_from_kinematics(**clip)


def test_windows_oldest_first():
    frames = np.arange(8 * 60, dtype=np.float32).reshape(8, 60)
    windows = amp.amp_windows(frames)
    assert windows.shape == (4, 300)
    for t in range(4):
        for k in range(5):
            np.testing.assert_array_equal(windows[t, 60 * k : 60 * (k + 1)], frames[t + k])
    with pytest.raises(ValueError, match="at least 5 frames"):
        amp.amp_windows(frames[:4])


def test_env_window_shifts_and_resets(device, rng):
    """The env window equals amp_windows of the frame history, and a reset refills it with the current frame."""
    num_worlds, num_steps = 3, 7
    clips = [_random_clip(rng, num_worlds) for _ in range(num_steps)]
    window = wp.zeros((num_worlds, amp.AMP_WINDOW_LENGTH, amp.AMP_FRAME_SIZE), dtype=float, device=device)
    history = []
    for step, clip in enumerate(clips):
        reset = np.zeros(num_worlds, dtype=np.int32)
        if step == 0:
            reset[:] = 1
        if step == 5:
            reset[1] = 1
        arrays = [
            wp.array(clip["root_pos_w"], dtype=wp.vec3, device=device),
            wp.array(clip["root_quat_xyzw"], dtype=wp.quat, device=device),
            wp.array(clip["root_lin_vel_w"], dtype=wp.vec3, device=device),
            wp.array(clip["root_ang_vel_w"], dtype=wp.vec3, device=device),
            wp.array(clip["joint_pos"], dtype=float, device=device),
            wp.array(clip["joint_vel"], dtype=float, device=device),
            wp.array(clip["key_points_w"], dtype=wp.vec3, device=device),
        ]
        amp.launch_update_amp_window(*arrays, wp.array(reset, device=device), window, device=device)
        history.append(_reference_frames(clip))
    got = window.numpy().reshape(num_worlds, 5 * amp.AMP_FRAME_SIZE)
    all_frames = np.stack(history, axis=1)  # [world, step, 60]
    for world in (0, 2):
        np.testing.assert_allclose(got[world], amp.amp_windows(all_frames[world])[-1], rtol=RTOL, atol=ATOL)
    # world 1 reset at step 5: frames 5, 5, 5, 5, 6
    expected = np.concatenate([all_frames[1, 5]] * 4 + [all_frames[1, 6]])
    np.testing.assert_allclose(got[1], expected, rtol=RTOL, atol=ATOL)


def test_refill_only_touches_reset_worlds(device, rng):
    """``append=False`` (the env's post-reset pass) refills masked worlds and leaves the others untouched."""
    num_worlds = 3
    clip = _random_clip(rng, num_worlds)
    arrays = [
        wp.array(clip["root_pos_w"], dtype=wp.vec3, device=device),
        wp.array(clip["root_quat_xyzw"], dtype=wp.quat, device=device),
        wp.array(clip["root_lin_vel_w"], dtype=wp.vec3, device=device),
        wp.array(clip["root_ang_vel_w"], dtype=wp.vec3, device=device),
        wp.array(clip["joint_pos"], dtype=float, device=device),
        wp.array(clip["joint_vel"], dtype=float, device=device),
        wp.array(clip["key_points_w"], dtype=wp.vec3, device=device),
    ]
    before = rng.normal(size=(num_worlds, amp.AMP_WINDOW_LENGTH, amp.AMP_FRAME_SIZE)).astype(np.float32)
    window = wp.array(before, dtype=float, device=device)
    mask = wp.array(np.array([0, 1, 0], dtype=np.int32), device=device)
    amp.launch_update_amp_window(*arrays, mask, window, device=device, append=False)
    got = window.numpy()
    np.testing.assert_array_equal(got[[0, 2]], before[[0, 2]])
    frame = _reference_frames(clip)[1]
    for k in range(amp.AMP_WINDOW_LENGTH):
        np.testing.assert_allclose(got[1, k], frame, rtol=RTOL, atol=ATOL)
