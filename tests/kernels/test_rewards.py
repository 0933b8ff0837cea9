"""Every reward term, the reward state and the weighted sum against NumPy references of docs/rewards.md."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import warp as wp

from newton_skate.kernels import filters, reward_state, rewards
from newton_skate.tasks import GAITS

from .reference import (
    CONTROL_DT,
    constants_arrays,
    constants_from_arrays,
    foot_contact,
    frame_from_arrays,
    phi_exp,
    projected_gravity,
    random_frame_arrays,
    rotate_into_yaw,
    rotate_inv,
)

DT = CONTROL_DT
RTOL, ATOL = 1e-5, 1e-5  # float32 kernels vs float64 references; ATOL for terms near 0


def _params(**overrides) -> dict[str, float]:
    values = dataclasses.asdict(GAITS["push"]().reward_params)
    values.update(overrides)
    return values


# ---------------------------------------------------------------- NumPy reference (docs/rewards.md)


class ReferenceState:
    """docs/rewards.md "Reward state", written independently of kernels/reward_state.py."""

    def __init__(self, num_worlds: int):
        self.air = np.zeros((num_worlds, 2))
        self.touchdown = np.zeros((num_worlds, 2))
        self.support = np.full(num_worlds, -1)
        self.last = np.full(num_worlds, -1)
        self.switched = np.zeros(num_worlds)
        self.single = np.zeros(num_worlds)
        self.prev_omega = np.zeros((num_worlds, 8))
        self.torque = np.zeros((num_worlds, 8))

    def update(self, a: dict, c: dict) -> None:
        contact = foot_contact(a["wheel_contact"])
        self.touchdown = np.where(contact, self.air, 0.0)
        self.air = np.where(contact, 0.0, self.air + DT)
        support = np.full(contact.shape[0], -1)
        support[contact[:, 0] & ~contact[:, 1]] = 0
        support[contact[:, 1] & ~contact[:, 0]] = 1
        valid = support >= 0
        self.switched = (valid & (self.last >= 0) & (support != self.last)).astype(float)
        self.last = np.where(valid, support, self.last)
        self.single = np.where(valid, np.where(support == self.support, self.single + DT, DT), 0.0)
        self.support = support
        omega = a["wheel_vel"].astype(np.float64)
        self.torque = c["wheel_inertia"] * (omega - self.prev_omega) / DT + c["wheel_damping"][:, None] * omega
        self.prev_omega = omega


def reference_terms(a: dict, c: dict, p: dict, v_f: np.ndarray, w_f: np.ndarray, s: ReferenceState) -> dict:
    """Raw value of every key, shape [W] each."""
    q, cmd = a["root_quat_w"], a["command"].astype(np.float64)
    g = projected_gravity(q)
    w_base = rotate_inv(q, a["root_ang_vel_w"])
    d = rotate_into_yaw(q, a["key_points_w"][:, 2] - a["key_points_w"][:, 3])
    lower, upper = c["joint_lower"], c["joint_upper"]
    mid, half = 0.5 * (lower + upper), 0.5 * (upper - lower) * p["soft_limit_factor"]
    qpos = a["joint_pos"].astype(np.float64)
    gate = (np.abs(cmd[:, 0]) > p["moving_command_threshold"]).astype(float)
    pitch = np.arctan2(g[:, 0], -g[:, 2])
    rim = np.abs(a["wheel_vel"]) * c["wheel_radius"]
    spinning = (a["wheel_contact"] > 0.5) * np.minimum(rim / p["wheel_spin_speed"], 1.0)
    return {
        "survival": np.ones(q.shape[0]),
        "track_lin_vel_x_exp": phi_exp(v_f[:, 0] - cmd[:, 0], p["sigma_lin_vel"]),
        "track_lin_vel_y_exp": phi_exp(v_f[:, 1] - cmd[:, 1], p["sigma_lin_vel"]),
        "track_lin_vel_z_l2": v_f[:, 2] ** 2,
        "track_ang_vel_z_exp": phi_exp(w_f[:, 2] - cmd[:, 2], p["sigma_ang_vel"]),
        "ang_vel_xy_l2": w_base[:, 0] ** 2 + w_base[:, 1] ** 2,
        "energy": np.abs(a["joint_torque"] * a["joint_vel"]).sum(axis=1),
        "dof_vel_l2": (a["joint_vel"] ** 2).sum(axis=1),
        "dof_acc_l2": (((a["joint_vel"] - a["prev_joint_vel"]) / DT) ** 2).sum(axis=1),
        "action_rate_l2": ((a["actions"] - a["prev_actions"]) ** 2).sum(axis=1),
        "undesired_contacts": a["undesired_contact"],
        "flat_orientation_l2": g[:, 0] ** 2 + g[:, 1] ** 2,
        "feet_too_near": np.maximum(0.0, p["feet_min_distance"] - d[:, 1]),
        "feet_too_far": np.maximum(0.0, d[:, 1] - p["feet_max_distance"]),
        "dof_pos_limits": (np.maximum(0.0, mid - half - qpos) + np.maximum(0.0, qpos - mid - half)).sum(axis=1),
        "body_pitch_penalty": np.maximum(0.0, np.abs(pitch - p["pitch_target"]) - p["pitch_tolerance"]) ** 2,
        "single_stance_time_reward": gate * np.minimum(s.single, p["single_stance_max_time"]),
        "wheel_air_time_ratio": (a["wheel_contact"] <= 0.5).mean(axis=1),
        "support_leg_switch_reward": gate * s.switched,
        "penalize_single_leg_ahead": np.maximum(0.0, np.abs(d[:, 0]) - p["single_leg_ahead_max"]),
        "wheels_spinning_reward": spinning.sum(1) / (np.maximum((a["wheel_contact"] > 0.5).sum(1), 1)
                                                     if p["wheel_spin_over_grounded"] > 0.5 else 8),
        "wheel_drive_torque_penalty": (s.torque**2).sum(axis=1),
        "track_lin_vel_y_l2": (v_f[:, 1] - cmd[:, 1]) ** 2,
        "track_ang_vel_z_l2": (w_f[:, 2] - cmd[:, 2]) ** 2,
    }


def _check_state(state: reward_state.RewardState, ref: ReferenceState) -> None:
    np.testing.assert_allclose(state.air_time.numpy(), ref.air, rtol=RTOL, atol=ATOL)
    np.testing.assert_allclose(state.touchdown_air_time.numpy(), ref.touchdown, rtol=RTOL, atol=ATOL)
    np.testing.assert_array_equal(state.support_leg.numpy(), ref.support)
    np.testing.assert_array_equal(state.last_support_leg.numpy(), ref.last)
    np.testing.assert_array_equal(state.support_switched.numpy(), ref.switched)
    np.testing.assert_allclose(state.single_stance_time.numpy(), ref.single, rtol=RTOL, atol=ATOL)
    np.testing.assert_allclose(state.wheel_torque.numpy(), ref.torque, rtol=1e-4, atol=1e-6)


# ---------------------------------------------------------------- tests


def test_reward_state_sequence_and_reset(device, rng):
    """Random contact sequences (sticky, so stances last several steps), checked every step."""
    num_worlds, num_steps = 16, 30
    c = constants_arrays(rng, num_worlds)
    constants = constants_from_arrays(c, device)
    state = reward_state.RewardState.allocate(num_worlds, device=device)
    ref = ReferenceState(num_worlds)
    contact = rng.integers(0, 2, size=(num_worlds, 8)).astype(np.float32)
    events = 0.0
    for step in range(num_steps):
        a = random_frame_arrays(rng, num_worlds)
        flip = rng.uniform(size=(num_worlds, 2)) < 0.25
        contact = np.where(np.repeat(flip, 4, axis=1), 1.0 - contact, contact).astype(np.float32)
        a["wheel_contact"] = contact
        frame = frame_from_arrays(a, device)
        reward_state.launch_update_reward_state(frame, constants, state, device=device)
        ref.update(a, c)
        _check_state(state, ref)
        events += ref.switched.sum() + ref.touchdown.sum()
        if step == 20:
            mask = (np.arange(num_worlds) % 3 == 0).astype(np.int32)
            reward_state.launch_reset_reward_state(frame, state, wp.array(mask, device=device), device=device)
            m = mask == 1
            ref.air[m], ref.touchdown[m], ref.single[m], ref.switched[m], ref.torque[m] = 0.0, 0.0, 0.0, 0.0, 0.0
            ref.support[m], ref.last[m] = -1, -1
            ref.prev_omega[m] = a["wheel_vel"][m]
            _check_state(state, ref)
    assert events > 0  # the sequence exercised switches and touchdowns


@pytest.mark.parametrize(("gait", "spin_over_grounded"), [("pump", 0.0), ("push", 0.0), ("push", 1.0)])
def test_every_term_and_weighted_sum(device, rng, gait, spin_over_grounded):
    num_worlds = 32
    terms = rewards.terms_of(GAITS[gait]().rewards)
    keys = rewards.term_keys(terms)
    # random key points cross both thresholds
    p = _params(feet_min_distance=0.1, feet_max_distance=0.2, wheel_spin_over_grounded=spin_over_grounded)
    c = constants_arrays(rng, num_worlds)
    constants = constants_from_arrays(c, device)
    state = reward_state.RewardState.allocate(num_worlds, device=device)
    ref = ReferenceState(num_worlds)
    filt = filters.VelocityFilterState.allocate(num_worlds, device=device)
    v_f = rng.normal(size=(num_worlds, 3)).astype(np.float32)
    w_f = rng.normal(size=(num_worlds, 3)).astype(np.float32) * 0.3
    filt.lin_vel_yaw.assign(v_f)
    filt.ang_vel_world.assign(w_f)
    weights = rng.uniform(-2.0, 2.0, size=len(keys)).astype(np.float32)
    scales = rng.uniform(0.5, 1.5, size=len(keys)).astype(np.float32)
    kernel = rewards.make_rewards_kernel(terms)
    terms_out = wp.zeros((num_worlds, len(keys)), dtype=float, device=device)
    reward = wp.zeros(num_worlds, dtype=float, device=device)
    for _ in range(3):  # three steps so timers and wheel torques are nonzero
        a = random_frame_arrays(rng, num_worlds)
        frame = frame_from_arrays(a, device)
        reward_state.launch_update_reward_state(frame, constants, state, device=device)
        ref.update(a, c)
    x = rewards.make_reward_inputs(frame, constants, filt, state, rewards.make_reward_params(**p))
    rewards.launch_compute_rewards(kernel, x, wp.array(weights, device=device), wp.array(scales, device=device),
                                   terms_out, reward, device=device)
    expected = reference_terms(a, c, p, v_f, w_f, ref)
    got = terms_out.numpy()
    for k, key in enumerate(keys):
        want = DT * weights[k] * scales[k] * expected[key]
        np.testing.assert_allclose(got[:, k], want, rtol=1e-4 if key == "wheel_drive_torque_penalty" else RTOL,
                                   atol=ATOL * max(1.0, np.abs(want).max()), err_msg=key)
        if key not in ("survival", "undesired_contacts"):
            assert np.ptp(expected[key]) > 0.0, f"{key}: random inputs did not vary the term"
    np.testing.assert_allclose(reward.numpy(), got.sum(axis=1), rtol=RTOL, atol=ATOL)


def test_term_tables():
    shared = rewards.term_keys(rewards.COMMON_TERMS)
    assert rewards.term_keys(rewards.PUMP_GLIDE_TERMS) == (
        *shared, "feet_too_far", "dof_pos_limits", "body_pitch_penalty"
    )
    push = rewards.term_keys(rewards.PUSH_GLIDE_TERMS)
    assert push[: len(shared)] == shared and "feet_too_far" not in push and len(push) == 23
    assert "body_pitch_penalty" in push


def test_weight_array_rejects_mismatched_fields(device):
    cfg = GAITS["pump"]()
    w = rewards.reward_weights_array(cfg.rewards, rewards.PUMP_GLIDE_TERMS, device=device)
    keys = rewards.term_keys(rewards.PUMP_GLIDE_TERMS)
    np.testing.assert_allclose(w.numpy(), [getattr(cfg.rewards, k) for k in keys])
    with pytest.raises(ValueError, match="do not match the term keys"):
        rewards.reward_weights_array(cfg.rewards, rewards.PUSH_GLIDE_TERMS, device=device)


def test_reward_params_names_missing_fields():
    with pytest.raises(ValueError, match="sigma_lin_vel"):
        rewards.make_reward_params(**{k: 1.0 for k in rewards.REWARD_PARAM_FIELDS if k != "sigma_lin_vel"})


@pytest.mark.parametrize(("spin_over_grounded", "want"), [(0.0, (1.0, 0.5, 0.0)), (1.0, (1.0, 1.0, 0.0))])
def test_wheels_spinning_in_a_single_stance(device, rng, spin_over_grounded, want):
    # worlds: both skates rolling at full rim speed, the left skate lifted, both lifted (no division by zero)
    terms = (rewards.wheels_spinning_reward,)
    a = random_frame_arrays(rng, 3)
    a["wheel_vel"][:] = 100.0  # rim 3.2 m/s > v_spin
    a["wheel_contact"][:] = np.array([[1.0] * 8, [0.0] * 4 + [1.0] * 4, [0.0] * 8], dtype=np.float32)
    c = constants_arrays(rng, 3)
    constants = constants_from_arrays(c, device)
    state = reward_state.RewardState.allocate(3, device=device)
    frame = frame_from_arrays(a, device)
    reward_state.launch_update_reward_state(frame, constants, state, device=device)
    filt = filters.VelocityFilterState.allocate(3, device=device)
    p = _params(wheel_spin_over_grounded=spin_over_grounded)
    x = rewards.make_reward_inputs(frame, constants, filt, state, rewards.make_reward_params(**p))
    terms_out = wp.zeros((3, 1), dtype=float, device=device)
    reward = wp.zeros(3, dtype=float, device=device)
    weights = wp.array([1.0 / DT], dtype=float, device=device)  # the raw term
    scales = wp.array([1.0], dtype=float, device=device)
    rewards.launch_compute_rewards(rewards.make_rewards_kernel(terms), x, weights, scales, terms_out, reward,
                                   device=device)
    np.testing.assert_allclose(terms_out.numpy()[:, 0], want, atol=1e-6)
