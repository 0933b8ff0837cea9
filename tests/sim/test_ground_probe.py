"""``SimConfig.ground_contacts="wheels"``: only the wheels collide; the other shapes' ground touch is a height test."""

from __future__ import annotations

import newton
import numpy as np
import pytest
import warp as wp
from scipy.spatial.transform import Rotation

from newton_skate.sim.sim_kernels import shape_lowest_z
from newton_skate.sim.simulator import SimConfig, SkateSimulator


@wp.kernel
def lowest_z_kernel(
    geo_type: wp.array[wp.int32],
    scale: wp.array[wp.vec3],
    pose: wp.array[wp.transform],
    # output
    lowest: wp.array[float],
):
    i = wp.tid()
    lowest[i] = shape_lowest_z(geo_type[i], scale[i], pose[i])


def _reference_lowest_z(geo_type: int, scale: np.ndarray, position: np.ndarray, rotation: Rotation) -> float:
    """Lowest z from surface points (box corners, rim circles, end spheres), written from the shapes' definitions."""
    r, h = scale[0], scale[1]
    if geo_type == int(newton.GeoType.SPHERE):
        return position[2] - r
    if geo_type == int(newton.GeoType.BOX):
        corners = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T * scale
        return float((position + rotation.apply(corners))[:, 2].min())
    if geo_type == int(newton.GeoType.CAPSULE):
        ends = rotation.apply(np.array([[0, 0, -h], [0, 0, h]]))
        return float((position + ends)[:, 2].min() - r)
    angle = np.linspace(0.0, 2 * np.pi, 20_001)
    rims = np.concatenate([np.stack([r * np.cos(angle), r * np.sin(angle), np.full_like(angle, z)], axis=1)
                           for z in (-h, h)])
    return float((position + rotation.apply(rims))[:, 2].min())


def test_lowest_point_of_each_shape_type_matches_reference():
    rng = np.random.default_rng(0)
    types = [int(t) for t in (newton.GeoType.SPHERE, newton.GeoType.BOX, newton.GeoType.CAPSULE,
                              newton.GeoType.CYLINDER)] * 25
    scales = rng.uniform(0.01, 0.2, size=(len(types), 3))
    positions = rng.uniform(-0.5, 0.5, size=(len(types), 3))
    rotations = Rotation.random(len(types), random_state=1)
    poses = np.concatenate([positions, rotations.as_quat()], axis=1)  # xyzw, Warp's order
    lowest = wp.zeros(len(types), dtype=float, device="cpu")
    wp.launch(lowest_z_kernel, dim=len(types),
              inputs=[wp.array(types, dtype=wp.int32, device="cpu"), wp.array(scales, dtype=wp.vec3, device="cpu"),
                      wp.array(poses, dtype=wp.transform, device="cpu")],
              outputs=[lowest], device="cpu")
    expected = [_reference_lowest_z(t, s, p, rotations[i]) for i, (t, s, p) in
                enumerate(zip(types, scales, positions, strict=True))]
    np.testing.assert_allclose(lowest.numpy(), expected, atol=2e-5)


def _lying_robot_touch(ground_contacts: str) -> tuple[np.ndarray, np.ndarray, SkateSimulator]:
    """nonwheel_contact of world 0 (standing crouch) and world 1 (on its side, 12 cm up) over 5 control steps."""
    sim = SkateSimulator(SimConfig(num_worlds=2, wheel_model="sphere", device="cpu", ground_contacts=ground_contacts))
    side = Rotation.from_euler("x", 90, degrees=True).as_quat()
    sim.reset(np.ones(2, dtype=bool),
              root_pos=np.array([[0.0, 0.0, sim.default_root_height()], [0.0, 0.0, 0.12]]),
              root_quat=np.array([[0.0, 0.0, 0.0, 1.0], side]),
              joint_pos=np.tile(sim.default_joint_pos(), (2, 1)))
    touch = []
    for _ in range(5):
        sim.step()
        touch.append(sim.buffers.nonwheel_contact.numpy().copy())
    return np.array(touch)[:, 0], np.array(touch)[:, 1], sim


@pytest.mark.parametrize("ground_contacts", ["all", "wheels"])
def test_standing_robot_touches_with_wheels_only_and_lying_robot_with_its_body(ground_contacts):
    standing, lying, sim = _lying_robot_touch(ground_contacts)
    assert np.all(standing == 0.0)
    assert np.all(lying > 0.0)  # trunk, arms, head on (or, with the probe, through) the floor
    assert sim.buffers.contact_count.numpy()[0] == 8  # one per sphere wheel in both modes


def test_wheels_only_leaves_the_solver_wheel_ground_pairs_only():
    everything = SkateSimulator(SimConfig(num_worlds=1, wheel_model="sphere", device="cpu"))
    wheels = SkateSimulator(SimConfig(num_worlds=1, wheel_model="sphere", device="cpu", ground_contacts="wheels"))
    colliders = everything.layout.shape_is_collider
    assert everything.solver.mjw_model.nxn_geom_pair_filtered.shape[0] == int(colliders.sum())
    assert wheels.solver.mjw_model.nxn_geom_pair_filtered.shape[0] == 8  # 8 sphere wheels × ground
    assert wheels.nconmax < everything.nconmax  # no fallen-link margin in the contact buffer
    with pytest.raises(ValueError, match="ground_contacts"):
        SkateSimulator(SimConfig(num_worlds=1, wheel_model="sphere", device="cpu", ground_contacts="feet"))
