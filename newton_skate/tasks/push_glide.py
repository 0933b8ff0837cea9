"""Push Glide: alternate single stances, pushing off with one skate while gliding on the other.

Reward table: the paper's Table "Task reward weights for Pump Glide and Push Glide" (right half), keys in its
order and weights exactly (docs/rewards.md keeps a copy checked against the paper's text); weights per second of
simulated time. The curricula are the paper's.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from newton_skate.kernels.layout import CommandMode, CurriculumEntry
from newton_skate.tasks.common import (
    ActionCfg,
    AmpConstantsCfg,
    CommandCfg,
    RewardParamsCfg,
    SkateTaskCfg,
    make_evaluation,
)

NAME = "push"
"""Registry key of this gait (``GAITS``, ``--gait``, ``cfg.gait``); tables keyed by gait use this constant."""


PUSH_ACTION_RANGES: tuple[float, ...] = (
    0.6, 0.1, 0.1, 0.1, 0.6, 0.1, 0.1, 0.1,  # arms: shoulder pitch/roll, elbow pitch/yaw, left then right
    0.1,  # waist
    0.5, 0.45, 0.3, 0.5, 0.45, 0.4,  # left leg: hip pitch/roll/yaw, knee, ankle pitch/roll
    0.5, 0.45, 0.3, 0.5, 0.45, 0.4,  # right leg
)
"""Action range per controlled joint (t1.CONTROLLED_JOINTS order) [rad per unit action]: the largest deviation
of the push reference motion from the action centre (``PUSH_ACTION_OFFSET``) (the larger of each left/right pair),
rounded up to 0.05, within [0.1, 0.6]
(``python -m newton_skate.tasks.action_ranges --gait push`` recomputes it; tests check it matches the dataset)."""


PUSH_ACTION_OFFSET: tuple[float, ...] = (
    -0.01, 0.0, 0.0, 0.01, -0.01, 0.0, 0.0, -0.01,  # arms: shoulder pitch/roll, elbow pitch/yaw, left then right
    0.0,  # waist
    -0.54, 0.03, 0.02, 0.23, 0.01, -0.02,  # left leg: hip pitch/roll/yaw, knee, ankle pitch/roll
    -0.54, -0.03, -0.02, 0.23, 0.01, 0.02,  # right leg
)
"""Action centre minus the default crouch [rad] (t1.CONTROLLED_JOINTS order): the mean pose of the push reference
motion, rounded to 0.01 rad. A zero action (a fresh actor's mean) then commands the gait's own crouch (hip pitch
0.54 rad deeper, knees 0.23 rad more bent than the default), not a pose the Push starts jump out of
(docs/decisions.md, "Actions centred on the gait"; ``python -m newton_skate.tasks.action_ranges --gait push``)."""


@dataclass(kw_only=True)
class PushGlideRewardWeights:
    """Weights of the Push Glide reward table. Field names are the paper's keys, in its order."""

    survival: float = 0.5
    track_lin_vel_x_exp: float = 12.0
    track_lin_vel_y_exp: float = 3.0
    track_lin_vel_z_l2: float = -0.5
    track_ang_vel_z_exp: float = 2.0
    ang_vel_xy_l2: float = -3.0
    energy: float = -2.0e-5
    dof_vel_l2: float = -1.0e-4
    dof_acc_l2: float = -2.0e-7
    action_rate_l2: float = -0.004
    undesired_contacts: float = -0.05
    flat_orientation_l2: float = -0.5
    feet_too_near: float = -0.02
    dof_pos_limits: float = -0.6
    single_stance_time_reward: float = 0.05
    wheel_air_time_ratio: float = -1.0
    support_leg_switch_reward: float = 1.2
    penalize_single_leg_ahead: float = -0.03
    body_pitch_penalty: float = -0.35
    wheels_spinning_reward: float = 1.0
    wheel_drive_torque_penalty: float = -2.0e-4
    track_lin_vel_y_l2: float = -0.5
    track_ang_vel_z_l2: float = -0.6


def push_glide_curricula() -> tuple[CurriculumEntry, ...]:
    """The paper's Push Glide curricula over simulation steps (kernels/curriculum.py)."""
    return (
        CurriculumEntry(key="wheel_air_time_ratio", start_step=0, end_step=22000, start_scale=1.25, end_scale=0.9),
        CurriculumEntry(key="support_leg_switch_reward", start_step=5000, end_step=32000, start_scale=0.2,
                        end_scale=1.0),
    )


@dataclass(kw_only=True)
class PushGlideCfg(SkateTaskCfg):
    """Push Glide task: commands resampled every 12 s in 20 s episodes."""

    gait: str = NAME
    rewards: PushGlideRewardWeights = field(default_factory=PushGlideRewardWeights)


def push_glide_cfg(*, evaluation: bool = False) -> PushGlideCfg:
    """Build a fresh Push Glide config; ``evaluation`` gives the noise-free, nominal-physics variant."""
    cfg = PushGlideCfg(
        episode_length=20.0,
        # forward-leaning posture: pitch 0.1-0.5 rad is free (docs/rewards.md#body_pitch_penalty)
        reward_params=RewardParamsCfg(
            sigma_lin_vel=0.5, sigma_ang_vel=0.25, pitch_target=0.3, pitch_tolerance=0.2
        ),
        actions=ActionCfg(action_scale=PUSH_ACTION_RANGES, offset=PUSH_ACTION_OFFSET),
        commands=CommandCfg(mode=CommandMode.PUSH_RESAMPLE, period=12.0, start_hold=0.0, stop_hold=0.0,
                            lin_vel_x=(0.0, 2.0), lin_vel_y=(0.0, 0.0), ang_vel_z=(-0.2, 0.2)),
        curricula=push_glide_curricula(),
        amp=AmpConstantsCfg(amp_reward_weight=0.45, task_reward_weight=0.55, motion_file="data/motions/push_glide.npz"),
    )
    if evaluation:
        make_evaluation(cfg)
    return cfg
