"""Ground contacts of non-wheel bodies split into fall contacts (end the episode) and undesired ones (penalized)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from newton_skate.robot import t1
from newton_skate.sim.simulator import SimConfig, SkateSimulator
from newton_skate.tasks.common import TerminationCfg

KNEEL = {"Left_Hip_Pitch": 0.0, "Right_Hip_Pitch": 0.0, "Left_Knee_Pitch": 2.0, "Right_Knee_Pitch": 2.0,
         "Left_Ankle_Pitch": -0.87, "Right_Ankle_Pitch": -0.87}
"""Thighs vertical, shins back along the floor: with the trunk origin at 0.368 m the shins sink 1 cm into the
floor, the foot boxes stay 5 mm above it and the trunk 0.34 m (FK of the asset)."""
KNEEL_HEIGHT = 0.368
ON_THE_BACK_HEIGHT = 0.005
"""Default crouch pitched -90° (face up): the trunk box sinks 1 cm, head and upper arms touch, hands do not."""


def kneeling_and_lying_worlds(sim: SkateSimulator) -> None:
    """Reset world 0 kneeling on its shins and world 1 lying on its back (tiny-step sims keep the pose)."""
    kneel = sim.default_joint_pos().copy()
    for name, value in KNEEL.items():
        kneel[t1.JOINT_NAMES.index(name)] = value
    back = Rotation.from_euler("y", -90, degrees=True).as_quat()
    sim.reset(np.ones(2, dtype=bool), root_pos=np.array([[0.0, 0.0, KNEEL_HEIGHT], [0.0, 0.0, ON_THE_BACK_HEIGHT]]),
              root_quat=np.array([[0.0, 0.0, 0.0, 1.0], back]),
              joint_pos=np.stack([kneel, sim.default_joint_pos()]))


@pytest.fixture(scope="module", params=["all", "wheels"])
def sim(request):
    """Two worlds, one 10 µs physics step per control step: the contacts of the reset pose, nothing else."""
    sim = SkateSimulator(SimConfig(num_worlds=2, device="cpu", physics_dt=1e-5, decimation=1,
                                   ground_contacts=request.param))
    cfg = TerminationCfg()
    sim.set_ground_contact_bodies(fall=cfg.fall_contact_bodies, undesired=cfg.undesired_contact_bodies)
    return sim


def test_shins_on_the_floor_are_undesired_and_a_trunk_on_the_floor_is_a_fall(sim):
    kneeling_and_lying_worlds(sim)
    sim.step()
    b, names = sim.buffers, sim.layout.body_names
    touching = [[names[i] for i in np.flatnonzero(row)] for row in b.body_ground_touch.numpy()]
    assert sorted(touching[0]) == ["Shank_Left", "Shank_Right"], touching[0]
    np.testing.assert_array_equal(b.undesired_contact.numpy()[0], 2.0)  # one count per body, not per point
    np.testing.assert_array_equal(b.fall_contact.numpy()[0], 0.0)
    assert "Trunk" in touching[1] and b.fall_contact.numpy()[1] >= 1.0, touching[1]
    fall = set(TerminationCfg().fall_contact_bodies)
    assert b.fall_contact.numpy()[1] == len(fall & set(touching[1]))
    assert b.undesired_contact.numpy()[1] == len(set(touching[1]) - fall)


def test_contact_body_sets_are_checked(sim):
    cfg = TerminationCfg()
    with pytest.raises(ValueError, match="not bodies of the model"):
        sim.set_ground_contact_bodies(fall=("Torso",), undesired=cfg.undesired_contact_bodies)
    with pytest.raises(ValueError, match="both fall and undesired"):
        sim.set_ground_contact_bodies(fall=(*cfg.fall_contact_bodies, "Shank_Left"),
                                      undesired=cfg.undesired_contact_bodies)
    with pytest.raises(ValueError, match="neither fall nor undesired"):
        sim.set_ground_contact_bodies(fall=cfg.fall_contact_bodies, undesired=("Shank_Left",))
    with pytest.raises(ValueError, match="wheel bodies"):
        sim.set_ground_contact_bodies(fall=cfg.fall_contact_bodies,
                                      undesired=(*cfg.undesired_contact_bodies, "Left_Wheel_0"))
    sim.set_ground_contact_bodies(fall=cfg.fall_contact_bodies, undesired=cfg.undesired_contact_bodies)
