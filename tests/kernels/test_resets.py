"""kernels/resets.py: reset worlds get reference frames that agree with their command, or the noisy default crouch;
other worlds are untouched."""

from __future__ import annotations

import numpy as np
import pytest
import warp as wp

from newton_skate.kernels import commands, resets
from newton_skate.motion.dataset import MotionDataset, default_dataset_path

WORLDS = 256
SENTINEL = 7.0


@pytest.fixture(scope="module")
def dataset():
    return MotionDataset(default_dataset_path("pump"), device="cpu", seed=0)


def _outputs(device):
    full = lambda shape, dtype=float: wp.array(np.full(shape, SENTINEL, np.float32), dtype=dtype, device=device)  # noqa: E731
    return dict(
        reset_mask=wp.zeros(WORLDS, dtype=wp.bool, device=device),
        solver_reset_mask=wp.zeros(WORLDS + 1, dtype=wp.bool, device=device),
        pending=wp.zeros(WORLDS, dtype=wp.int32, device=device),
        root_pos=full((WORLDS, 3), wp.vec3),
        root_quat=full((WORLDS, 4), wp.quat),
        lin_vel=full((WORLDS, 3), wp.vec3),
        ang_vel=full((WORLDS, 3), wp.vec3),
        joint_pos=full((WORLDS, 23)),
        joint_vel=full((WORLDS, 23)),
        wheel_vel=full((WORLDS, 8)),
        reference_window=wp.zeros(WORLDS, dtype=wp.int32, device=device),
        start_time=full(WORLDS),
    )


def _sample(device, motion_source, *, fraction, done, counter=0, mark=1, command_x=None, tolerance=0.05):
    params = resets.make_reset_params(default_height=0.62, yaw_range=0.2, joint_noise=0.1,
                                      reference_fraction=fraction, wheel_radius=0.032, speed_tolerance=tolerance)
    motion = resets.make_reference_motion(motion_source, device)
    default = np.linspace(-0.5, 0.5, 23).astype(np.float32)
    if command_x is None:  # spread over the Pump command range
        command_x = np.random.default_rng(counter).uniform(0.0, 0.7, WORLDS)
    command = np.zeros((WORLDS, 3), np.float32)
    command[:, 0] = command_x
    out = _outputs(device)
    # Push's resampling (no hold): the speed match targets the command; the first sample is the command itself
    command_params = commands.make_command_params(mode=commands.CommandMode.PUSH_RESAMPLE, period=12.0,
                                                  start_hold=0.0, stop_hold=0.0, lin_vel_x=(0.0, 2.0),
                                                  lin_vel_y=(0.0, 0.0), ang_vel_z=(0.0, 0.0))
    sample = wp.array(command, dtype=wp.vec3, device=device)
    resets.launch_sample_reset_states(
        wp.array(done, dtype=wp.int32, device=device), wp.array(command, dtype=wp.vec3, device=device), params,
        command_params, motion, default_joint_pos=wp.array(default, dtype=float, device=device), seed=11,
        counter=wp.array([counter], dtype=wp.int32, device=device), mark_randomization=bool(mark),
        reset_mask=out["reset_mask"], solver_reset_mask=out["solver_reset_mask"], randomization_pending=out["pending"],
        root_pos=out["root_pos"], root_quat=out["root_quat"], root_lin_vel=out["lin_vel"], root_ang_vel=out["ang_vel"],
        joint_pos=out["joint_pos"], joint_vel=out["joint_vel"], wheel_vel=out["wheel_vel"],
        reference_window=out["reference_window"], start_time=out["start_time"], sample=sample, device=device,
    )
    return {k: v.numpy() for k, v in out.items()}, default


def _done():
    done = np.zeros(WORLDS, np.int32)
    done[::2] = 1
    return done


def test_reference_and_default_states(device, dataset):
    ds = dataset if device == "cpu" else MotionDataset(default_dataset_path("pump"), device=device, seed=0)
    done = _done()
    out, default = _sample(device, ds, fraction=0.5, done=done)
    on = done.astype(bool)
    np.testing.assert_array_equal(out["reset_mask"], on)
    np.testing.assert_array_equal(out["solver_reset_mask"][:WORLDS], on)
    assert not out["solver_reset_mask"][WORLDS]  # Newton's global-world slot
    np.testing.assert_array_equal(out["pending"], done)
    for key in ("root_pos", "joint_pos", "wheel_vel"):  # untouched where no reset
        np.testing.assert_array_equal(out[key][~on], SENTINEL)
    np.testing.assert_array_equal(out["reference_window"][~on], -1)

    window = out["reference_window"]
    reference = on & (window >= 0)
    crouch = on & (window < 0)
    # 128 resetting worlds at p = 0.5: 3.5 sigma is +-20
    assert abs(reference.sum() - 64) <= 20 and reference.sum() + crouch.sum() == on.sum()

    states = {k: v.numpy() for k, v in dataset.states.items()}
    frames = dataset.window_end.numpy()[window[reference]]
    np.testing.assert_allclose(out["root_pos"][reference, :2], 0.0)
    np.testing.assert_allclose(out["root_pos"][reference, 2], states["root_pos"][frames, 2])
    np.testing.assert_allclose(out["root_quat"][reference], states["root_quat_xyzw"][frames])
    np.testing.assert_allclose(out["lin_vel"][reference], states["root_lin_vel_w"][frames])
    np.testing.assert_allclose(out["ang_vel"][reference], states["root_ang_vel_w"][frames])
    np.testing.assert_allclose(out["joint_pos"][reference], states["joint_pos"][frames])
    np.testing.assert_allclose(out["joint_vel"][reference], states["joint_vel"][frames])
    x, y, z, w = states["root_quat_xyzw"][frames].T
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    forward = states["root_lin_vel_w"][frames, 0] * np.cos(yaw) + states["root_lin_vel_w"][frames, 1] * np.sin(yaw)
    np.testing.assert_allclose(out["wheel_vel"][reference], np.repeat(forward[:, None] / 0.032, 8, 1), rtol=1e-4,
                               atol=1e-3)

    np.testing.assert_allclose(out["root_pos"][crouch], np.tile([0.0, 0.0, 0.62], (crouch.sum(), 1)))
    q = out["root_quat"][crouch]
    np.testing.assert_allclose(q[:, :2], 0.0)
    crouch_yaw = 2 * np.arctan2(q[:, 2], q[:, 3])
    assert np.all(np.abs(crouch_yaw) <= 0.1 + 1e-6) and np.std(crouch_yaw) > 0.02
    noise = out["joint_pos"][crouch] - default
    assert np.all(np.abs(noise) <= 0.05 + 1e-6) and np.std(noise) > 0.01
    for key in ("lin_vel", "ang_vel", "joint_vel", "wheel_vel"):
        np.testing.assert_array_equal(out[key][crouch], 0.0)


def test_fraction_extremes_missing_dataset_and_fresh_draws(dataset):
    done = np.ones(WORLDS, np.int32)
    all_ref, _ = _sample("cpu", dataset, fraction=1.0, done=done)
    assert np.all(all_ref["reference_window"] >= 0)
    assert np.all(all_ref["reference_window"] < dataset.num_windows)
    assert len(np.unique(all_ref["reference_window"])) > WORLDS // 2  # spread over ~4000 windows
    none_ref, _ = _sample("cpu", dataset, fraction=0.0, done=done)
    assert np.all(none_ref["reference_window"] == -1)
    no_data, _ = _sample("cpu", None, fraction=1.0, done=done, mark=0)
    assert np.all(no_data["reference_window"] == -1)
    np.testing.assert_array_equal(no_data["pending"], 0)  # randomization marking off
    next_step, _ = _sample("cpu", dataset, fraction=1.0, done=done, counter=1)
    assert np.mean(next_step["reference_window"] != all_ref["reference_window"]) > 0.9


def test_copy_reference_windows(device, dataset):
    ds = dataset if device == "cpu" else MotionDataset(default_dataset_path("pump"), device=device, seed=0)
    motion = resets.make_reference_motion(ds, device)
    chosen = np.array([-1, 3, -1, 100, 0], np.int32)
    window = wp.array(np.full((5, 5, 60), SENTINEL, np.float32), dtype=float, device=device)
    resets.launch_copy_reference_windows(wp.array(chosen, dtype=wp.int32, device=device), motion, amp_window=window,
                                         device=device)
    got = window.numpy().reshape(5, 300)
    expected = dataset.amp_windows.numpy()
    for world, index in enumerate(chosen):
        if index < 0:
            np.testing.assert_array_equal(got[world], SENTINEL)
        else:
            np.testing.assert_array_equal(got[world], expected[index])


def test_bad_parameters_are_rejected():
    with pytest.raises(ValueError, match="reference_fraction must lie in"):
        resets.make_reset_params(default_height=0.6, yaw_range=0.2, joint_noise=0.1, reference_fraction=1.5,
                                 wheel_radius=0.032)
    with pytest.raises(ValueError, match="must be >= 0"):
        resets.make_reset_params(default_height=0.6, yaw_range=-0.2, joint_noise=0.1, reference_fraction=0.5,
                                 wheel_radius=0.032)


def _forward_speed(states: dict[str, np.ndarray], frames: np.ndarray) -> np.ndarray:
    x, y, z, w = states["root_quat_xyzw"][frames].T
    heading = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    v = states["root_lin_vel_w"][frames]
    return v[:, 0] * np.cos(heading) + v[:, 1] * np.sin(heading)


def _synthetic_dataset(tmp_path, speed_of_frame) -> MotionDataset:
    """The shipped Pump file with each frame's root velocity replaced by ``speed_of_frame(index)`` along its
    heading (a real ``MotionDataset``; speeds in controlled buckets)."""
    with np.load(default_dataset_path("pump"), allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    x, y, z, w = arrays["root_quat_xyzw"].T
    heading = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    speed = speed_of_frame(np.arange(len(heading)))
    arrays["root_lin_vel_w"] = np.stack([speed * np.cos(heading), speed * np.sin(heading),
                                         np.zeros_like(speed)], axis=1).astype(np.float32)
    path = tmp_path / "synthetic.npz"
    np.savez(path, **arrays)
    return MotionDataset(path, device="cpu", seed=0)


def _reference_speeds(dataset, out) -> np.ndarray:
    states = {k: v.numpy() for k, v in dataset.states.items()}
    window = out["reference_window"]
    assert np.all(window >= 0)
    return _forward_speed(states, dataset.window_end.numpy()[window])


def test_reference_start_agrees_with_the_command(tmp_path):
    # three speed buckets, 0 (standing), 0.5 and 1.2 m/s, each with +-0.02 m/s of spread
    bucket = lambda i: np.array([0.0, 0.5, 1.2])[i % 3] + 0.02 * np.sin(i)  # noqa: E731
    dataset = _synthetic_dataset(tmp_path, bucket)
    done = np.ones(WORLDS, np.int32)
    command_x = np.array([0.0, 0.5, 0.52, 2.0, 0.3, 0.9], np.float32)[np.arange(WORLDS) % 6]
    out, _ = _sample("cpu", dataset, fraction=1.0, done=done, command_x=command_x, tolerance=0.05)
    speed = _reference_speeds(dataset, out)
    zero = command_x == 0.0
    assert np.all(np.abs(speed[zero]) <= 0.02 + 1e-6)  # a zero command starts from standing frames
    near = (command_x == 0.5) | (command_x == 0.52)
    assert np.all(np.abs(speed[near] - command_x[near]) <= 0.05 + 1e-6)
    # nothing within tolerance: the band around the nearest speed the dataset has
    np.testing.assert_array_less(1.2 - 0.02 - 1e-6, speed[command_x == 2.0])  # fastest bucket
    assert np.all(np.abs(speed[command_x == 0.3] - 0.5) <= 0.02 + 1e-6)  # 0.5 is nearer than 0
    assert np.all(np.abs(speed[command_x == 0.9] - 1.2) <= 0.02 + 1e-6)  # 1.2 is nearer than 0.5
    assert len(np.unique(out["reference_window"][zero])) > zero.sum() // 2  # uniform within the bucket


def test_zero_command_without_standing_frames_starts_from_the_slowest(tmp_path):
    dataset = _synthetic_dataset(tmp_path, lambda i: 0.3 + 0.4 * (i % 7) / 6.0)  # 0.3 .. 0.7 m/s, no standing
    out, _ = _sample("cpu", dataset, fraction=1.0, done=np.ones(WORLDS, np.int32),
                     command_x=np.zeros(WORLDS, np.float32), tolerance=0.05)
    speed = _reference_speeds(dataset, out)
    np.testing.assert_allclose(speed, 0.3, atol=1e-5)  # the slowest bucket, never a faster one


def test_shipped_datasets_start_zero_commands_standing():
    for gait in ("pump", "push"):
        dataset = MotionDataset(default_dataset_path(gait), device="cpu", seed=0)
        out, _ = _sample("cpu", dataset, fraction=1.0, done=np.ones(WORLDS, np.int32),
                         command_x=np.zeros(WORLDS, np.float32))
        assert np.abs(_reference_speeds(dataset, out)).max() <= 0.05 + 1e-6, gait


def test_speed_tolerance_must_be_positive():
    with pytest.raises(ValueError, match="speed_tolerance must be > 0"):
        resets.make_reset_params(default_height=0.6, yaw_range=0.2, joint_noise=0.1, reference_fraction=0.5,
                                 wheel_radius=0.032, speed_tolerance=0.0)
