"""build_model's ground: one plane shared by every world, last in the shape list, with the ground's friction."""

from __future__ import annotations

import newton
import numpy as np

from newton_skate.robot.skate import WheelModel
from newton_skate.sim.model import build_model


def test_one_global_ground_plane_after_the_replicated_robots():
    model, _ = build_model(3, WheelModel.parse("slices:1"), device="cpu", ground_friction=0.37)
    world = model.shape_world.numpy()
    per_world = int(np.sum(world == 0))
    assert np.sum(world == -1) == 1 and world[-1] == -1  # global (every world touches it), added last
    assert [int(np.sum(world == w)) for w in range(3)] == [per_world] * 3
    assert model.shape_count == 3 * per_world + 1
    assert int(model.shape_type.numpy()[-1]) == int(newton.GeoType.PLANE)
    assert np.isclose(model.shape_material_mu.numpy()[-1], 0.37)
    assert model.shape_body.numpy()[-1] == -1  # static: attached to no body
