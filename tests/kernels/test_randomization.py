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
    randomization.launch_randomize_bodies(
        wp.array(mask, device=device), _ranges(), 7, counter, nominal_mass=wp.array(nominal_mass, device=device),
        nominal_inertia=wp.array(nominal_inertia, dtype=wp.mat33, device=device),
        nominal_com=wp.array(nominal_com, dtype=wp.vec3, device=device), trunk_body=0, bodies_per_world=bodies,
        body_mass=mass, body_inv_mass=inv_mass, body_inertia=inertia, body_inv_inertia=inv_inertia, body_com=com,
        device=device,
    )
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
    randomization.launch_randomize_friction(
        wp.array(mask, device=device), _ranges(), 7, counter, wheel_shapes=wp.array(wheel_shapes, device=device),
        shapes_per_world=shapes_per_world, shape_material_mu=mu, world_friction=world_mu, device=device,
    )
    mu_np = mu.numpy().reshape(worlds, shapes_per_world)
    np.testing.assert_array_equal(mu_np[:, [0, 2]], 9.0)  # non-wheel shapes untouched
    np.testing.assert_array_equal(mu_np[~on][:, [1, 3]], 9.0)
    assert np.all((mu_np[on][:, 1] >= 0.3) & (mu_np[on][:, 1] <= 1.2))
    np.testing.assert_array_equal(mu_np[on][:, 1], mu_np[on][:, 3])  # one value per world
    np.testing.assert_array_equal(world_mu.numpy()[on], mu_np[on][:, 1])


def test_joints(device, rng):
    worlds, dofs_per_world = 4, 6
    body_joint_dof, wheel_dof = np.array([0, 2, 3], np.int32), np.array([4, 5], np.int32)
    mask = np.array([1, 0, 1, 1], dtype=np.int32)
    nominal_ke = rng.uniform(10.0, 100.0, dofs_per_world).astype(np.float32)
    nominal_kd = rng.uniform(1.0, 10.0, dofs_per_world).astype(np.float32)
    nominal_damping = rng.uniform(0.01, 0.1, dofs_per_world).astype(np.float32)
    full = lambda n: wp.array(np.full(n, -1.0, np.float32), device=device)  # noqa: E731
    ke, kd, damping, wheel_damping = full(worlds * dofs_per_world), full(worlds * dofs_per_world), full(
        worlds * dofs_per_world), full(worlds)
    randomization.launch_randomize_joints(
        wp.array(mask, device=device), _ranges(), 7, wp.zeros(1, dtype=wp.int32, device=device),
        nominal_ke=wp.array(nominal_ke, device=device), nominal_kd=wp.array(nominal_kd, device=device),
        nominal_damping=wp.array(nominal_damping, device=device),
        body_joint_dof=wp.array(body_joint_dof, device=device), wheel_dof=wp.array(wheel_dof, device=device),
        dofs_per_world=dofs_per_world, joint_target_ke=ke,
        joint_target_kd=kd, joint_damping=damping, world_wheel_damping=wheel_damping, device=device,
    )
    on = mask.astype(bool)
    ke_np, kd_np = ke.numpy().reshape(worlds, dofs_per_world), kd.numpy().reshape(worlds, dofs_per_world)
    damping_np = damping.numpy().reshape(worlds, dofs_per_world)
    for values, nominal in ((ke_np, nominal_ke), (kd_np, nominal_kd)):
        np.testing.assert_array_equal(values[~on], -1.0)  # untouched
        np.testing.assert_array_equal(values[:, [1, 4, 5]], -1.0)  # not a body joint
        scale = values[on][:, body_joint_dof] / nominal[body_joint_dof]
        assert np.all((scale >= 0.5 - 1e-6) & (scale <= 1.5 + 1e-6)) and len(np.unique(np.round(scale, 6))) > 1
    np.testing.assert_array_equal(damping_np[~on], -1.0)
    np.testing.assert_array_equal(damping_np[:, :4], -1.0)  # only the wheel joints
    wheel_scale = damping_np[on][:, wheel_dof] / nominal_damping[wheel_dof]
    np.testing.assert_allclose(wheel_scale[:, 0], wheel_scale[:, 1], rtol=1e-6)  # one bearing condition per world
    assert np.all((wheel_scale >= 0.5 - 1e-6) & (wheel_scale <= 2.0 + 1e-6))
    np.testing.assert_array_equal(wheel_damping.numpy()[~on], -1.0)
    np.testing.assert_allclose(wheel_damping.numpy()[on], damping_np[on][:, wheel_dof[0]], rtol=1e-6)


def test_inverted_range_is_rejected():
    with pytest.raises(ValueError, match="friction=.*lower bound above upper"):
        randomization.make_randomization_ranges(friction=(1.0, 0.5), link_mass_scale=(1, 1), com_offset=(0, 0),
                                                pd_gain_scale=(1, 1), wheel_damping_scale=(1, 1))
