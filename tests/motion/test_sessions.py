"""Sessions: speed profiles from rest to rest, the rolling constraint at every speed, seeded variation, mirroring."""

import numpy as np
import pytest

from newton_skate.motion.kinematics import forward_kinematics
from newton_skate.motion.profile import SpeedProfile, Variation, lookup, smoothstep
from newton_skate.motion.sessions import (
    PumpSessionParams,
    PushSessionParams,
    _push_driven_speed,
    mirror_clip,
    synthesize_pump_session,
    synthesize_push_session,
)
from newton_skate.robot import t1

GROUNDED = 0.003
"""A skate is on the ground when its lowest wheel point is below this [m]."""


def _pump(seed=0):
    profile = SpeedProfile(plateaus=((0.0, 1.0), (0.5, 1.5), (0.0, 1.0)), accel=0.5)
    return synthesize_pump_session(PumpSessionParams(profile=profile, variation=Variation(seed=seed)))


@pytest.fixture(scope="module")
def pump():
    clip = _pump()
    return clip, forward_kinematics(clip.root_pos, clip.root_quat_xyzw, clip.joint_pos)


@pytest.fixture(scope="module")
def push():
    profile = SpeedProfile(plateaus=((0.0, 1.0), (1.2, 3.0), (0.0, 1.0)), accel=0.8)
    clip = synthesize_push_session(PushSessionParams(profile=profile))
    return clip, forward_kinematics(clip.root_pos, clip.root_quat_xyzw, clip.joint_pos)


def _lateral_skate_speed(clip, state):
    """Per skate: world speed across its heading [m/s] and whether it is grounded, shapes [T, 2]."""
    lateral, grounded = [], []
    for k, foot in enumerate(t1.FOOT_LINKS):
        pos, rot = state.link(foot)
        vel = np.gradient(pos, 1.0 / clip.fps, axis=0)
        side = rot[:, :, 1]  # the foot's y axis (across the skate) in the world
        side[:, 2] = 0.0
        side /= np.linalg.norm(side, axis=1, keepdims=True)
        lateral.append(np.einsum("ti,ti->t", vel, side))
        grounded.append(state.wheel_lowest[:, 4 * k : 4 * k + 4, 2].min(axis=1) < GROUNDED)
    return np.stack(lateral, axis=1), np.stack(grounded, axis=1)


def test_profile_goes_from_rest_to_rest_smoothly():
    profile = SpeedProfile(plateaus=((0.0, 1.0), (0.6, 2.0), (0.2, 0.0), (0.0, 1.0)), accel=0.3)
    time = np.linspace(0.0, profile.duration, 4001)
    v = profile.speed(time)
    assert v[0] == 0.0 and v[-1] == 0.0 and v.max() == pytest.approx(0.6)
    dt = time[1] - time[0]
    accel = np.diff(v) / dt
    assert np.abs(accel).max() <= 0.3 * 1.001  # peak of a min-jerk step = 1.875 Δv / T = accel
    assert np.abs(np.diff(accel)).max() < 0.01  # no acceleration jumps either
    with pytest.raises(ValueError, match="speed -0.1"):
        SpeedProfile(plateaus=((0.0, 1.0), (-0.1, 1.0)))


def test_pump_session_rolls_without_sliding(pump):
    clip, state = pump
    lateral, grounded = _lateral_skate_speed(clip, state)
    assert grounded.all(), "Pump Glide keeps both skates on the ground"
    # Sideways speed of a skate is at most a few mm/s (IK residual), against ~0.15 m/s of lateral foot motion.
    assert np.abs(lateral).max() < 0.02
    feet_y = np.stack([state.link(f)[0][:, 1] for f in t1.FOOT_LINKS], axis=1)
    assert np.gradient(feet_y, 1.0 / clip.fps, axis=0).std() > 0.03


def test_pump_session_stands_still_then_stops(pump):
    clip, state = pump
    second = int(clip.fps)
    for rows in (slice(0, second // 2), slice(-second // 2, None)):
        feet = np.stack([state.link(f)[0][rows] for f in t1.FOOT_LINKS], axis=1)
        assert np.ptp(feet[..., 1], axis=0).max() < 1e-3, "a standing skate cannot move sideways"
        speed = np.linalg.norm(np.gradient(clip.root_pos[rows, :2], 1.0 / clip.fps, axis=0), axis=1)
        assert speed.max() < 0.03
    assert np.ptp(clip.root_pos[: second // 2, 0]) > 0.0  # ... but it sways


def test_session_stays_inside_the_soft_joint_limits(pump, push):
    lower = np.array([j.lower for j in t1.JOINTS])
    upper = np.array([j.upper for j in t1.JOINTS])
    margin = 0.05 * (upper - lower)
    for clip, _ in (pump, push):
        assert (clip.joint_pos >= lower + margin - 1e-9).all() and (clip.joint_pos <= upper - margin + 1e-9).all()


def test_variation_is_seeded_and_breaks_regularity(pump):
    clip, state = pump
    again = _pump(seed=0)
    np.testing.assert_array_equal(clip.joint_pos, again.joint_pos)
    other = _pump(seed=1)
    assert np.abs(other.joint_pos - clip.joint_pos).max() > 0.01
    forward = np.einsum("tij,j->ti", state.link("Trunk")[1], [0.0, 0.0, 1.0])
    pitch = np.arcsin(np.clip(forward[:, 0], -1.0, 1.0))
    assert pitch.std() > 0.005, "trunk pitch must not be constant"
    assert np.ptp(clip.root_pos[:, 2]) > 0.01, "trunk height must not be constant"
    left_x, right_x = (state.link(f)[0][:, 0] for f in t1.FOOT_LINKS)
    assert np.abs(left_x - right_x).max() > 0.005, "Pump skates need a fore-aft offset now and then"


def test_push_session_pushes_only_when_moving(push):
    clip, state = push
    lateral, grounded = _lateral_skate_speed(clip, state)
    second = int(clip.fps)
    assert grounded[: second // 2].all() and grounded[-second // 2 :].all(), "standing is double support"
    cruise = slice(int(4.0 * clip.fps), int(6.0 * clip.fps))
    assert (~grounded[cruise]).any(axis=0).all(), "both skates swing while cruising"
    assert grounded.any(axis=1).all()
    # Grounded skates roll along their heading; the air phase is free.
    assert np.abs(lateral[grounded]).max() < 0.05


def test_mirror_reflects_the_whole_body(push):
    clip, state = push
    mirrored = mirror_clip(clip)
    mirrored_state = forward_kinematics(mirrored.root_pos, mirrored.root_quat_xyzw, mirrored.joint_pos)
    flip = np.array([1.0, -1.0, 1.0])
    for link in ("Trunk", "left_hand_link", "left_foot_link", "right_foot_link"):
        other = link.replace("left", "#").replace("right", "left").replace("#", "right")
        np.testing.assert_allclose(mirrored_state.link(other)[0], state.link(link)[0] * flip, atol=1e-9)
    np.testing.assert_allclose(mirror_clip(mirrored).joint_pos, clip.joint_pos, atol=1e-12)


def test_push_driven_speed_gains_speed_only_while_pushing_and_keeps_the_profile_at_every_push():
    # a session that speeds up from rest to 1 m/s and stops: the re-timed speed meets the profile at each push's
    # start, rises only in the push phases, coasts between them, and is never negative
    p = PushSessionParams(profile=SpeedProfile(plateaus=((0.0, 1.0), (1.0, 3.0), (0.0, 1.0)), accel=0.5),
                          push_driven_speed=True)
    dt = 1.0 / p.fps
    time = np.arange(int(round(p.profile.duration * p.fps)) + 1) * dt
    v = p.profile.speed(time)
    cycles = np.cumsum(1.0 / lookup(v, p.period_table) * dt) + 0.25
    driven = _push_driven_speed(v, cycles, 0.0, smoothstep(v / p.activity_speed), p, dt)
    half = 2.0 * cycles
    push_starts = np.flatnonzero(np.diff(np.floor(half))) + 1
    np.testing.assert_allclose(driven[push_starts], np.maximum(v[push_starts], 0.0), atol=1e-9)
    frac = half - np.floor(half)
    rate = np.gradient(driven, dt)
    gliding = (frac > p.push_fraction + 0.02) & (v > p.activity_speed)  # full activity, between pushes
    assert gliding.any() and np.all(rate[gliding] <= -p.glide_decel + 1e-6)
    accelerating = np.gradient(v, dt) > 0.1
    assert rate[accelerating].max() > 2.0 * np.gradient(v, dt).max()  # the gain is concentrated in the pushes
    assert driven.min() >= 0.0 and abs(driven[-1]) < 1e-9
    assert np.max(np.abs(driven - v)) > 0.05  # it is a re-timing, not the profile itself
