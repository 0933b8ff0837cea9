"""Zero-copy views of the simulator and the barrel model's two contact paths."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from newton_skate.robot.skate import SkateParams
from newton_skate.sim.simulator import SimConfig, SkateSimulator
from newton_skate.sim.views import SimViews


def test_views_alias_and_follow_the_simulation():
    sim = SkateSimulator(SimConfig(num_worlds=2, device="cpu", wheel_model="sphere"))
    views = SimViews(sim)
    assert views.root_pos_w.data_ptr() == sim.buffers.root_pos_w.ptr
    assert views.body_q.data_ptr() == sim.state_0.body_q.ptr
    z0 = views.root_pos_w[:, 2].clone()
    views.joint_target[:, 14] += 0.3  # bend the left knee through the view
    for _ in range(10):
        sim.step()
    assert views.body_q.data_ptr() == sim.state_0.body_q.ptr  # still the same state object
    assert not torch.equal(views.root_pos_w[:, 2], z0)
    assert views.joint_pos[0, 14] > views.joint_pos[0, 20] + 0.1  # left knee bent more than the right
    np.testing.assert_allclose(views.body_q[:, 0, :3].numpy(), views.root_pos_w.numpy(), atol=1e-6)


@pytest.mark.slow  # 25 s on 2 cores at load 3 (2026-12-18): Newton's collision pipeline for the barrel
def test_barrel_uses_newton_contacts_and_mujoco_would_flatten_it():
    params = SkateParams()
    sim = SkateSimulator(SimConfig(num_worlds=1, device="cpu", wheel_model="barrel"))
    assert sim.use_newton_contacts  # MuJoCo's collision has no crowned cylinder
    # what MuJoCo's own collision would use: a straight cylinder of the end (edge) radius
    mj = sim.solver.mj_model if hasattr(sim.solver, "mj_model") else None
    if mj is None:
        pytest.skip("solver exposes no MuJoCo model")
    wheel_geoms = [i for i in range(mj.ngeom) if "wheel_collision" in (mj.geom(i).name or "")]
    assert len(wheel_geoms) == 8
    for g in wheel_geoms:
        radius, half_height = mj.geom_size[g][:2]
        assert radius == pytest.approx(params.edge_radius, rel=1e-5)
        assert half_height == pytest.approx(params.wheel_width / 2, rel=1e-5)
    for _ in range(10):
        sim.step()
    assert sim.buffers.wheel_contact.numpy().sum() == 8  # the Newton pipeline's barrel contacts hold it up
