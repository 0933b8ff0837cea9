"""Push Glide curriculum scales at the paper's knots, computed on the device (kernels/curriculum.py)."""

from __future__ import annotations

import numpy as np
import pytest
import warp as wp

from newton_skate.kernels import curriculum, rewards
from newton_skate.kernels.math import launch_advance_counter
from newton_skate.tasks import GAITS

PUSH_KEYS = rewards.term_keys(rewards.PUSH_GLIDE_TERMS)
AIR = PUSH_KEYS.index("wheel_air_time_ratio")
SWITCH = PUSH_KEYS.index("support_leg_switch_reward")

# step: (wheel_air_time_ratio scale, support_leg_switch_reward scale), by hand from the paper's schedule
EXPECTED = {
    0: (1.25, 0.2),
    5000: (1.25 - 0.35 * 5000 / 22000, 0.2),
    11000: (1.075, 0.2 + 0.8 * 6000 / 27000),
    18500: (1.25 - 0.35 * 18500 / 22000, 0.6),
    22000: (0.9, 0.2 + 0.8 * 17000 / 27000),
    30000: (0.9, 0.2 + 0.8 * 25000 / 27000),
    32000: (0.9, 1.0),
    40000: (0.9, 1.0),
}


@pytest.mark.parametrize("step", sorted(EXPECTED))
def test_scales_at_steps(device, step):
    cfg = GAITS["push"]()
    schedule = curriculum.CurriculumSchedule.build(cfg.curricula, PUSH_KEYS, device=device)
    scales = wp.ones(len(PUSH_KEYS), dtype=float, device=device)
    counter = wp.array([step], dtype=wp.int32, device=device)
    curriculum.launch_update_curriculum_scales(schedule, counter, scales, device=device)
    got = scales.numpy()
    air, switch = EXPECTED[step]
    assert got[AIR] == pytest.approx(air, rel=1e-5)
    assert got[SWITCH] == pytest.approx(switch, rel=1e-5)
    others = np.delete(got, [AIR, SWITCH])
    np.testing.assert_array_equal(others, 1.0)
    for entry in cfg.curricula:  # the host reference agrees
        assert curriculum.curriculum_scale(entry, step) == pytest.approx(got[PUSH_KEYS.index(entry.key)], rel=1e-5)


def test_device_counter_drives_the_scale(device):
    """Advancing the device counter (as the env does each step) moves the scale without host scalars."""
    cfg = GAITS["push"]()
    schedule = curriculum.CurriculumSchedule.build(cfg.curricula, PUSH_KEYS, device=device)
    scales = wp.ones(len(PUSH_KEYS), dtype=float, device=device)
    counter = wp.array([10999], dtype=wp.int32, device=device)
    launch_advance_counter(counter, device=device)
    curriculum.launch_update_curriculum_scales(schedule, counter, scales, device=device)
    assert scales.numpy()[AIR] == pytest.approx(1.075, rel=1e-5)


def test_unknown_key_and_empty_range_are_rejected():
    with pytest.raises(ValueError, match="feet_too_far"):
        curriculum.CurriculumSchedule.build(
            [curriculum.CurriculumEntry(key="feet_too_far", start_step=0, end_step=1, start_scale=1,
                                        end_scale=2)], PUSH_KEYS)
    with pytest.raises(ValueError, match="end_step"):
        curriculum.CurriculumSchedule.build(
            [curriculum.CurriculumEntry(key="survival", start_step=5, end_step=5, start_scale=1, end_scale=2)],
            PUSH_KEYS)


def test_pump_has_no_curriculum(device):
    schedule = curriculum.CurriculumSchedule.build(GAITS["pump"]().curricula,
                                                   rewards.term_keys(rewards.PUMP_GLIDE_TERMS), device=device)
    scales = wp.ones(16, dtype=float, device=device)
    curriculum.launch_update_curriculum_scales(schedule, wp.zeros(1, dtype=wp.int32, device=device), scales,
                                               device=device)
    np.testing.assert_array_equal(scales.numpy(), 1.0)
