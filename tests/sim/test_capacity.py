"""Solver capacities (issue 28): constraint rows hold the most contacts one world's shapes can make, the pooled
contact buffer holds one world at that bound, and an overflow is detected, not silent."""

from __future__ import annotations

import newton
import numpy as np
import pytest

from newton_skate.robot.skate import WheelModel
from newton_skate.sim.config import (
    LIMIT_ROWS,
    ROWS_PER_CONTACT,
    ContactOverflowError,
    contact_bound,
    contact_capacity,
    pooled_contact_capacity,
)
from newton_skate.sim.simulator import SimConfig, SkateSimulator

CYL, BOX, SPHERE = int(newton.GeoType.CYLINDER), int(newton.GeoType.BOX), int(newton.GeoType.SPHERE)


def test_contact_bound_by_hand():
    # two wheels of three slices (2 rim points each, +2 per wheel lying flat), a box (4), a sphere (1), a
    # cylinder limb (4, its triangle points included) and a non-colliding box (0)
    shape_type = np.array([CYL, CYL, CYL, CYL, CYL, CYL, BOX, SPHERE, CYL, BOX])
    shape_wheel = np.array([0, 0, 0, 1, 1, 1, -1, -1, -1, -1])
    colliding = np.array([True] * 9 + [False])
    assert contact_bound(shape_type, shape_wheel, colliding) == 6 * 2 + 2 * 2 + 4 + 1 + 4


def test_pooled_capacity_by_hand():
    assert pooled_contact_capacity(144, 205, 1) == 205
    assert pooled_contact_capacity(144, 205, 2) == 144 + 31  # ceil(61 / 2)
    assert pooled_contact_capacity(144, 205, 4096) == 145
    assert pooled_contact_capacity(144, 100, 3) == 144  # a bound below the mean capacity adds nothing


@pytest.mark.parametrize(("num_worlds", "ground_contacts", "cone"),
                         [(1, "all", "pyramidal"), (64, "all", "pyramidal"), (1, "wheels", "pyramidal"),
                          (1, "all", "elliptic")])
def test_capacities_hold_one_world_at_the_contact_bound(num_worlds, ground_contacts, cone):
    sim = SkateSimulator(SimConfig(num_worlds=num_worlds, wheel_model="slices:9", device="cpu",
                                   ground_contacts=ground_contacts, cone=cone))
    # slices:9: 72 slices × 2 + 8 wheels × 2; the 12 body shapes (8 cylinders, 3 boxes, a sphere) add 45
    assert sim.contact_bound == (160 if ground_contacts == "wheels" else 205)
    data = sim.solver.mjw_data
    assert data.njmax == sim.njmax >= ROWS_PER_CONTACT[cone] * sim.contact_bound + LIMIT_ROWS
    mean = contact_capacity(WheelModel.parse("slices:9"), wheels_only=ground_contacts == "wheels")
    assert data.naconmax >= (num_worlds - 1) * mean + sim.contact_bound


def _two_worlds_one_standing(**options) -> SkateSimulator:
    sim = SkateSimulator(SimConfig(num_worlds=2, wheel_model="slices:9", device="cpu", **options))
    height = sim.default_root_height()
    sim.reset(np.ones(2, dtype=bool), root_pos=np.array([[0.0, 0.0, height], [0.0, 0.0, height + 1.0]]),
              root_quat=np.tile([0.0, 0.0, 0.0, 1.0], (2, 1)), joint_pos=np.tile(sim.default_joint_pos(), (2, 1)))
    for _ in range(2):
        sim.step()
    return sim


def test_overflow_of_the_pool_or_the_rows_is_detected():
    pool = _two_worlds_one_standing(nconmax=20)  # 40 pooled contacts for a standing world's 48 or more
    assert np.all(pool.overflow_flags.numpy() != 0)  # the pool is shared: every world is flagged
    with pytest.raises(ContactOverflowError, match="nconmax=20"):
        pool.check_overflow()
    rows = _two_worlds_one_standing(njmax=150)  # 150 rows for the standing world's 192 or more
    flags = rows.overflow_flags.numpy()
    assert flags[0] != 0 and flags[1] == 0  # rows are per world: only the standing one
    with pytest.raises(ContactOverflowError, match="njmax=150"):
        rows.check_overflow()


def test_defaults_do_not_overflow_at_rest():
    sim = _two_worlds_one_standing()
    assert not np.any(sim.overflow_flags.numpy())
    sim.check_overflow()
