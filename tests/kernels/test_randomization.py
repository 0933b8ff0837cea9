"""kernels/randomization.py: masked worlds get in-range draws that differ per world; others keep their values."""

from __future__ import annotations

import numpy as np
import pytest
import warp as wp

from newton_skate.kernels import randomization


def _ranges():
    return randomization.make_randomization_ranges(
        friction=(0.3, 1.2), link_mass_scale=(0.8, 1.2), com_offset=(-0.05, 0.05), pd_gain_scale=(0.5, 1.5),
        wheel_damping_scale=(0.5, 2.0),
    )


def test_bodies_and_friction(device, rng):
    worlds, bodies = 6, 5
    mask = np.array([1, 0, 1, 1, 0, 1], dtype=np.int32)
    nominal_mass = rng.uniform(0.5, 5.0, bodies).astype(np.float32)
    nominal_inertia = np.stack([np.diag(rng.uniform(0.01, 0.1, 3)) for _ in range(bodies)]).astype(np.float32)
    nominal_com = rng.normal(scale=0.1, size=(bodies, 3)).astype(np.float32)
    mass = wp.array(np.full(worlds * bodies, -1.0, np.float32), device=device)
    inv_mass = wp.zeros(worlds * bodies, dtype=float, device=device)
    inertia = wp.zeros(worlds * bodies, dtype=wp.mat33, device=device)
    inv_inertia = wp.zeros(worlds * bodies, dtype=wp.mat33, device=device)
    com = wp.zeros(worlds * bodies, dtype=wp.vec3, device=device)
    counter = wp.zeros(1, dtype=wp.int32, device=device)
    wp.launch(randomization.randomize_bodies_kernel, dim=(worlds, bodies),
              inputs=[wp.array(mask, device=device), _ranges(), 7, counter, wp.array(nominal_mass, device=device),
                      wp.array(nominal_inertia, dtype=wp.mat33, device=device),
                      wp.array(nominal_com, dtype=wp.vec3, device=device), 0, bodies],
              outputs=[mass, inv_mass, inertia, inv_inertia, com], device=device)
    m = mass.numpy().reshape(worlds, bodies)
    on = mask.astype(bool)
    np.testing.assert_array_equal(m[~on], -1.0)  # untouched
    scale = m[on] / nominal_mass
    assert np.all((scale >= 0.8) & (scale <= 1.2))
    assert len(np.unique(np.round(scale, 6))) == scale.size  # every link of every world draws its own
    np.testing.assert_allclose(inv_mass.numpy().reshape(worlds, bodies)[on], 1.0 / m[on], rtol=1e-6)
    inertia_np = inertia.numpy().reshape(worlds, bodies, 3, 3)[on]
    np.testing.assert_allclose(inertia_np, nominal_inertia[None] * scale[..., None, None], rtol=1e-5)
    offsets = com.numpy().reshape(worlds, bodies, 3)[on][:, 0] - nominal_com[0]
    assert np.all(np.abs(offsets) <= 0.05 + 1e-7) and np.abs(offsets).max() > 0.0  # trunk (body 0) only
    np.testing.assert_allclose(com.numpy().reshape(worlds, bodies, 3)[on][:, 1:], np.broadcast_to(
        nominal_com[1:], (on.sum(), bodies - 1, 3)), rtol=1e-6)

    shapes_per_world, wheel_shapes = 4, np.array([1, 3], dtype=np.int32)
    mu = wp.array(np.full(worlds * shapes_per_world, 9.0, np.float32), device=device)
    world_mu = wp.zeros(worlds, dtype=float, device=device)
    wp.launch(randomization.randomize_friction_kernel, dim=worlds,
              inputs=[wp.array(mask, device=device), _ranges(), 7, counter, wp.array(wheel_shapes, device=device),
                      shapes_per_world], outputs=[mu, world_mu], device=device)
    mu_np = mu.numpy().reshape(worlds, shapes_per_world)
    np.testing.assert_array_equal(mu_np[:, [0, 2]], 9.0)  # non-wheel shapes untouched
    np.testing.assert_array_equal(mu_np[~on][:, [1, 3]], 9.0)
    assert np.all((mu_np[on][:, 1] >= 0.3) & (mu_np[on][:, 1] <= 1.2))
    np.testing.assert_array_equal(mu_np[on][:, 1], mu_np[on][:, 3])  # one value per world
    np.testing.assert_array_equal(world_mu.numpy()[on], mu_np[on][:, 1])


def test_inverted_range_is_rejected():
    with pytest.raises(ValueError, match="friction=.*lower bound above upper"):
        randomization.make_randomization_ranges(friction=(1.0, 0.5), link_mass_scale=(1, 1), com_offset=(0, 0),
                                                pd_gain_scale=(1, 1), wheel_damping_scale=(1, 1))
