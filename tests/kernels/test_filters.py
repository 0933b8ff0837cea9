"""Velocity filters: the exact recurrence, masked raw reset (kernels/filters.py)."""

from __future__ import annotations

import numpy as np
import warp as wp

from newton_skate.kernels import filters

from .reference import frame_from_arrays, random_frame_arrays, rotate_into_yaw

TOL = dict(rtol=1e-5, atol=1e-6)


def test_recurrence_and_reset(device, rng):
    num_worlds, num_steps = 5, 6
    state = filters.VelocityFilterState.allocate(num_worlds, device=device)
    ref_v = np.zeros((num_worlds, 3))
    ref_w = np.zeros((num_worlds, 3))
    for step in range(num_steps):
        arrays = random_frame_arrays(rng, num_worlds)
        frame = frame_from_arrays(arrays, device)
        mask = (rng.uniform(size=num_worlds) < 0.3).astype(np.int32)
        if step == 0:
            mask[:] = 1
        v_yaw = rotate_into_yaw(arrays["root_quat_w"], arrays["root_lin_vel_w"])
        w_world = arrays["root_ang_vel_w"]
        filters.launch_update_velocity_filters(frame, state, wp.array(mask, device=device), device=device)
        keep = mask[:, None] == 0
        ref_v = np.where(keep, 0.9 * ref_v + 0.1 * v_yaw, v_yaw)
        ref_w = np.where(keep, 0.9 * ref_w + 0.1 * w_world, w_world)
        np.testing.assert_allclose(state.lin_vel_yaw.numpy(), ref_v, **TOL)
        np.testing.assert_allclose(state.ang_vel_world.numpy(), ref_w, **TOL)
    # The reset launch touches masked worlds only.
    arrays = random_frame_arrays(rng, num_worlds)
    mask = np.array([1, 0, 0, 1, 0], dtype=np.int32)
    filters.launch_reset_velocity_filters(frame_from_arrays(arrays, device), state, wp.array(mask, device=device),
                                          device=device)
    v_yaw = rotate_into_yaw(arrays["root_quat_w"], arrays["root_lin_vel_w"])
    np.testing.assert_allclose(state.lin_vel_yaw.numpy(), np.where(mask[:, None] == 1, v_yaw, ref_v), **TOL)
    np.testing.assert_allclose(state.ang_vel_world.numpy(),
                               np.where(mask[:, None] == 1, arrays["root_ang_vel_w"], ref_w), **TOL)
