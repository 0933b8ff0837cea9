"""Reset velocities in Newton's free-joint convention: the simulator and MuJoCo read back what was written."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from newton_skate.sim.simulator import SimConfig, SkateSimulator

WORLDS = 2


@pytest.fixture(scope="module")
def sim():
    """Two worlds with a tiny physics step, so one step barely changes the velocities."""
    return SkateSimulator(SimConfig(num_worlds=WORLDS, device="cpu", physics_dt=1e-5, decimation=1))


def test_root_joint_parent_frame_is_the_world(sim):
    # reset_joint_state_kernel writes world-frame velocities into joint_qd: valid while the free joint's
    # parent and child anchors are identities
    identity = np.array([0, 0, 0, 0, 0, 0, 1], np.float32)
    np.testing.assert_allclose(sim.model.joint_X_p.numpy()[0], identity)
    np.testing.assert_allclose(sim.model.joint_X_c.numpy()[0], identity)
    assert sim.model.joint_child.numpy()[0] == sim.layout.trunk_body


def test_reset_velocities_read_back_with_angular_velocity(sim):
    quat = Rotation.from_euler("xyz", [[0.1, 0.15, 0.6], [-0.05, 0.3, -1.2]]).as_quat().astype(np.float32)
    lin_vel = np.array([[0.8, -0.1, 0.05], [0.3, 0.4, -0.2]], np.float32)
    ang_vel = np.array([[0.7, -1.1, 1.5], [-2.0, 0.5, -0.8]], np.float32)  # omega x com ~ 0.2 m/s
    pose = np.tile(sim.default_joint_pos(), (WORLDS, 1))
    sim.reset(np.ones(WORLDS, bool), root_pos=np.tile([0.0, 0.0, 1.5], (WORLDS, 1)), root_quat=quat,
              joint_pos=pose, root_lin_vel=lin_vel, root_ang_vel=ang_vel)  # 1.5 m up: no ground contact
    b = sim.buffers
    np.testing.assert_allclose(b.root_lin_vel_w.numpy(), lin_vel, atol=1e-5)
    np.testing.assert_allclose(b.root_ang_vel_w.numpy(), ang_vel, atol=1e-5)

    sim.step()  # 10 us: gravity changes v by 1e-4 m/s
    np.testing.assert_allclose(b.root_lin_vel_w.numpy(), lin_vel, atol=2e-3)
    np.testing.assert_allclose(b.root_ang_vel_w.numpy(), ang_vel, atol=2e-3)
    # MuJoCo's own free-joint velocity: body-origin velocity in world, angular velocity in the body frame
    qvel = sim.solver.mjw_data.qvel.numpy()
    np.testing.assert_allclose(qvel[:, :3], lin_vel, atol=2e-3)
    np.testing.assert_allclose(qvel[:, 3:6], Rotation.from_quat(quat).inv().apply(ang_vel), atol=2e-3)
