"""The kernels' plain facts, without Warp: counts, observation and AMP frame layouts, the filter constant, the
command modes and the curriculum entry.

The gait configs (``newton_skate.tasks``) and the learner (``newton_skate.amp``) read these, and neither may import
Warp (pyproject's ``learner-and-configs-without-warp`` contract). The kernel modules that use them import them from
here and re-export them under their old homes (``kernels.math.NUM_CONTROLLED_JOINTS``,
``kernels.observations.POLICY_OBS_TERMS``, ``kernels.amp.AMP_FRAME_TERMS``, ``kernels.filters.FILTER_ALPHA``,
``kernels.commands.CommandMode``, ``kernels.curriculum.CurriculumEntry``), whose docstrings keep the layout tables.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

NUM_CONTROLLED_JOINTS = 21
NUM_WHEELS = 8
WHEELS_PER_FOOT = 4
NUM_FEET = 2
NUM_KEY_POINTS = 4
KEY_POINT_LEFT_FOOT = 2
KEY_POINT_RIGHT_FOOT = 3

# ------------------------------------------------------------------ observations (kernels/observations.py)

POLICY_OBS_TERMS: tuple[tuple[str, int], ...] = (
    ("base_ang_vel", 3),
    ("projected_gravity", 3),
    ("command", 3),
    ("joint_pos", NUM_CONTROLLED_JOINTS),
    ("joint_vel", NUM_CONTROLLED_JOINTS),
    ("last_action", NUM_CONTROLLED_JOINTS),
)
"""(name, size) of the policy frame's terms, in layout order."""
CRITIC_OBS_TERMS: tuple[tuple[str, int], ...] = (
    *POLICY_OBS_TERMS,
    ("base_lin_vel", 3),
    ("foot_contact", 2),
    ("wheel_speed", NUM_WHEELS),
    ("wheel_normal_force", NUM_WHEELS),
    ("friction", 1),
    ("base_height", 1),
    ("filtered_lin_vel", 3),
    ("filtered_ang_vel", 3),
)
"""(name, size) of the critic observation's terms, in layout order."""
POLICY_FRAME_SIZE = sum(size for _, size in POLICY_OBS_TERMS)
CRITIC_OBS_SIZE = sum(size for _, size in CRITIC_OBS_TERMS)
HISTORY_LENGTH = 5
"""Policy frames in the observation history (oldest first)."""
assert POLICY_FRAME_SIZE == 72 and CRITIC_OBS_SIZE == 101

# ------------------------------------------------------------------ AMP frames (kernels/amp.py)

AMP_FRAME_SIZE = 60
"""Values per AMP frame."""
AMP_WINDOW_LENGTH = 5
"""Frames per discriminator window (oldest first)."""
AMP_FRAME_TERMS: tuple[tuple[str, int], ...] = (
    ("joint_pos", NUM_CONTROLLED_JOINTS),
    ("joint_vel", NUM_CONTROLLED_JOINTS),
    ("key_points_base", 3 * NUM_KEY_POINTS),
    ("root_lin_vel_base", 3),
    ("root_ang_vel_base", 3),
)
"""(name, size) of the frame's blocks, in layout order."""
assert sum(size for _, size in AMP_FRAME_TERMS) == AMP_FRAME_SIZE

# ------------------------------------------------------------------ filters, commands, curricula

FILTER_ALPHA = 0.1
"""Weight of the new sample in the paper's filter (v_f = 0.9 v_f + 0.1 v; kernels/filters.py)."""


class CommandMode(enum.IntEnum):
    """How a gait generates its command (kernels/commands.py)."""

    PUMP_PROFILE = 0
    PUSH_RESAMPLE = 1


@dataclass(frozen=True, kw_only=True)
class CurriculumEntry:
    """One term's linear schedule (kernels/curriculum.py)."""

    key: str
    """Reward key the scale applies to."""
    start_step: int
    """Simulation step where the ramp starts; ``start_scale`` before it."""
    end_step: int
    """Simulation step where the ramp ends; ``end_scale`` after it."""
    start_scale: float
    end_scale: float
