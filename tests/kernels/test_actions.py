"""kernels/actions.py against NumPy references on random input (exact up to float32 rounding)."""

from __future__ import annotations

import numpy as np
import warp as wp

from newton_skate.kernels import actions

RTOL, ATOL = 1e-6, 1e-6


def test_apply_actions_matches_reference(device, rng):
    worlds = 5
    raw = rng.normal(scale=8.0, size=(worlds, 21)).astype(np.float32)
    raw[2, 7] = np.nan
    raw[4, 0] = -np.inf
    scale = rng.uniform(0.1, 0.6, size=21).astype(np.float32)
    default = rng.uniform(-1.0, 1.0, size=23).astype(np.float32)
    controlled = np.array([i for i in range(23) if i not in (0, 1)], dtype=np.int32)
    previous = rng.normal(size=(worlds, 21)).astype(np.float32)
    clip = 3.0
    a = wp.array(previous, dtype=float, device=device)
    prev = wp.zeros((worlds, 21), dtype=float, device=device)
    target = wp.zeros((worlds, 23), dtype=float, device=device)
    flag = wp.zeros(worlds, dtype=wp.int32, device=device)
    wp.launch(actions.apply_actions_kernel, dim=worlds,
              inputs=[wp.array(raw, dtype=float, device=device), wp.array(scale, dtype=float, device=device),
                      wp.array(default, dtype=float, device=device), wp.array(controlled, device=device), clip],
              outputs=[a, prev, target, flag], device=device)
    finite = np.all(np.isfinite(raw), axis=1)
    expected_a = np.where(finite[:, None], np.clip(raw, -clip, clip), 0.0)
    expected_target = np.tile(default, (worlds, 1))
    expected_target[:, controlled] = default[controlled] + scale * expected_a
    np.testing.assert_allclose(a.numpy(), expected_a, rtol=RTOL, atol=ATOL)
    np.testing.assert_allclose(prev.numpy(), previous, rtol=RTOL, atol=ATOL)
    np.testing.assert_allclose(target.numpy(), expected_target, rtol=RTOL, atol=ATOL)
    np.testing.assert_array_equal(flag.numpy(), (~finite).astype(np.int32))


def test_gather_and_reset_bookkeeping(device, rng):
    worlds = 4
    pos, vel, tau = (rng.normal(size=(worlds, 23)).astype(np.float32) for _ in range(3))
    controlled = np.arange(2, 23, dtype=np.int32)
    old_vel = rng.normal(size=(worlds, 21)).astype(np.float32)
    out = [wp.zeros((worlds, 21), dtype=float, device=device) for _ in range(3)]
    prev = wp.zeros((worlds, 21), dtype=float, device=device)
    out[1].assign(old_vel)
    actions.launch_gather_controlled_joints(
        wp.array(pos, device=device), wp.array(vel, device=device), wp.array(tau, device=device),
        wp.array(controlled, device=device), controlled_pos=out[0], controlled_vel=out[1], controlled_torque=out[2],
        prev_controlled_vel=prev, device=device)
    np.testing.assert_array_equal(out[0].numpy(), pos[:, 2:])
    np.testing.assert_array_equal(out[1].numpy(), vel[:, 2:])
    np.testing.assert_array_equal(out[2].numpy(), tau[:, 2:])
    np.testing.assert_array_equal(prev.numpy(), old_vel)

    done = np.array([0, 1, 0, 1], dtype=np.int32)
    acts = wp.array(np.ones((worlds, 21), np.float32), device=device)
    prev_acts = wp.array(np.ones((worlds, 21), np.float32), device=device)
    time = wp.array(np.full(worlds, 3.0, np.float32), device=device)
    steps = wp.array(np.full(worlds, 150, np.int32), device=device)
    # a reset world's clock starts where its reset put it (kernels/resets.py: start_time): world 1 at 0.5 s
    start_time = wp.array(np.array([0.0, 0.5, 0.0, 0.0], np.float32), device=device)
    actions.launch_clear_reset_worlds(wp.array(done, device=device), out[1], start_time, 0.02, actions=acts,
                                      prev_actions=prev_acts, prev_controlled_vel=prev, episode_time=time,
                                      episode_steps=steps, device=device)
    reset = done.astype(bool)
    np.testing.assert_array_equal(acts.numpy()[reset], 0.0)
    np.testing.assert_array_equal(acts.numpy()[~reset], 1.0)
    np.testing.assert_array_equal(prev.numpy()[reset], vel[reset][:, 2:])  # no acceleration spike
    np.testing.assert_array_equal(prev.numpy()[~reset], old_vel[~reset])
    np.testing.assert_array_equal(time.numpy(), [3.0, 0.5, 3.0, 0.0])
    np.testing.assert_array_equal(steps.numpy(), [150, 25, 150, 0])
