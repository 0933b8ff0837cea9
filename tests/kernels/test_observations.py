"""Policy history and critic observation layout, reset refill, noise (kernels/observations.py)."""

from __future__ import annotations

import numpy as np
import pytest
import warp as wp

from newton_skate.kernels import filters
from newton_skate.kernels import observations as obs

from .reference import (
    constants_arrays,
    constants_from_arrays,
    foot_contact,
    frame_from_arrays,
    projected_gravity,
    random_frame_arrays,
    rotate_inv,
)

TOL = dict(rtol=1e-5, atol=1e-5)


def _reference_policy(a: dict, c: dict) -> np.ndarray:
    q = a["root_quat_w"]
    return np.concatenate([rotate_inv(q, a["root_ang_vel_w"]), projected_gravity(q), a["command"],
                           a["joint_pos"] - c["default_joint_pos"], a["joint_vel"], a["actions"]], axis=1)


def _reference_critic(a: dict, c: dict, v_f: np.ndarray, w_f: np.ndarray) -> np.ndarray:
    q = a["root_quat_w"]
    return np.concatenate([
        _reference_policy(a, c), rotate_inv(q, a["root_lin_vel_w"]), foot_contact(a["wheel_contact"]),
        a["wheel_vel"] * c["wheel_radius"], a["wheel_normal_force"] * 0.01, c["friction"][:, None],
        a["root_pos_w"][:, 2:3], v_f, w_f], axis=1)


class _Setup:
    def __init__(self, device: str, rng: np.random.Generator, num_worlds: int, history: int = obs.HISTORY_LENGTH):
        self.device, self.rng, self.num_worlds = device, rng, num_worlds
        self.c = constants_arrays(rng, num_worlds)
        self.constants = constants_from_arrays(self.c, device)
        self.filters = filters.VelocityFilterState.allocate(num_worlds, device=device)
        self.filters.lin_vel_yaw.assign(rng.normal(size=(num_worlds, 3)).astype(np.float32))
        self.filters.ang_vel_world.assign(rng.normal(size=(num_worlds, 3)).astype(np.float32))
        self.history = wp.zeros((num_worlds, history, obs.POLICY_FRAME_SIZE), dtype=float, device=device)
        self.critic = wp.zeros((num_worlds, obs.CRITIC_OBS_SIZE), dtype=float, device=device)
        self.counter = wp.zeros(1, dtype=wp.int32, device=device)

    def step(self, mask: np.ndarray, noise: np.ndarray | None = None) -> dict:
        a = random_frame_arrays(self.rng, self.num_worlds)
        scale = np.zeros(obs.POLICY_FRAME_SIZE, np.float32) if noise is None else noise
        obs.launch_compute_observations(
            frame_from_arrays(a, self.device), self.constants, self.filters, wp.array(scale, device=self.device),
            7, self.counter, wp.array(mask.astype(np.int32), device=self.device), self.history, self.critic,
            device=self.device)
        return a


def test_layout_history_and_reset(device, rng):
    num_worlds = 4
    s = _Setup(device, rng, num_worlds)
    frames = []
    for step in range(7):
        mask = np.zeros(num_worlds, dtype=np.int32)
        if step == 0:
            mask[:] = 1
        if step == 5:
            mask[2] = 1
        a = s.step(mask)
        frames.append(_reference_policy(a, s.c))
    np.testing.assert_allclose(
        s.critic.numpy(), _reference_critic(a, s.c, s.filters.lin_vel_yaw.numpy(), s.filters.ang_vel_world.numpy()),
        **TOL)
    got = s.history.numpy().reshape(num_worlds, -1)
    assert got.shape == (num_worlds, obs.POLICY_FRAME_SIZE * obs.HISTORY_LENGTH)
    for world in (0, 1, 3):  # oldest first: frames 2..6
        np.testing.assert_allclose(got[world], np.concatenate([f[world] for f in frames[2:7]]), **TOL)
    np.testing.assert_allclose(got[2], np.concatenate([frames[5][2]] * 4 + [frames[6][2]]), **TOL)
    assert s.counter.numpy()[0] == 7


def test_term_tables_sum_to_sizes():
    assert sum(n for _, n in obs.POLICY_OBS_TERMS) == obs.POLICY_FRAME_SIZE == 72
    assert sum(n for _, n in obs.CRITIC_OBS_TERMS) == obs.CRITIC_OBS_SIZE == 101
    assert obs.CRITIC_OBS_TERMS[: len(obs.POLICY_OBS_TERMS)] == obs.POLICY_OBS_TERMS


def test_noise_is_bounded_per_term_and_fresh_each_step(device, rng):
    num_worlds = 64
    s = _Setup(device, rng, num_worlds, history=2)
    scales = obs.noise_scales_from_terms({"base_ang_vel": 0.2, "joint_vel": 1.5})
    mask = np.ones(num_worlds, dtype=np.int32)  # refill: both history slots get the same noisy frame
    noises = []
    for _ in range(2):
        a = s.step(mask, noise=scales)
        noise = s.history.numpy()[:, -1] - _reference_policy(a, s.c)
        np.testing.assert_allclose(s.critic.numpy()[:, :72], _reference_policy(a, s.c), **TOL)  # critic is clean
        np.testing.assert_array_equal(s.history.numpy()[:, 0], s.history.numpy()[:, 1])
        assert np.all(np.abs(noise) <= scales + 1e-5)
        assert np.all(np.abs(noise[:, scales == 0.0]) < 1e-5)
        assert np.abs(noise[:, 30:51]).max() > 1.0  # joint_vel amplitude 1.5 is used
        assert np.std(noise[:, 30:51]) == pytest.approx(1.5 / np.sqrt(3.0), rel=0.1)
        noises.append(noise)
    assert not np.allclose(noises[0], noises[1])  # the device counter advanced


def test_unknown_noise_term_is_named():
    with pytest.raises(KeyError, match="joint_speed"):
        obs.noise_scales_from_terms({"joint_speed": 1.0})
