"""Pump Glide: both skates stay on the ground; the robot propels itself by sculling its feet in and out.

Reward table: the paper's Table "Task reward weights for Pump Glide and Push Glide" (left half), keys in its
order and weights exactly (docs/rewards.md keeps a copy checked against the paper's text). Weights are per second
of simulated time (Isaac Lab convention: the kernel multiplies by the env's control period,
SimConfig.control_dt = 0.02 s).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from newton_skate.tasks.common import (
    ActionCfg,
    AmpConstantsCfg,
    CommandCfg,
    RewardParamsCfg,
    SkateTaskCfg,
    make_evaluation,
)

NAME = "pump"
"""Registry key of this gait (``GAITS``, ``--gait``, ``cfg.gait``); tables keyed by gait use this constant."""


PUMP_ACTION_RANGES: tuple[float, ...] = (
    0.25, 0.1, 0.1, 0.1, 0.25, 0.1, 0.1, 0.1,  # arms: shoulder pitch/roll, elbow pitch/yaw, left then right
    0.1,  # waist
    0.45, 0.35, 0.45, 0.35, 0.25, 0.25,  # left leg: hip pitch/roll/yaw, knee, ankle pitch/roll
    0.45, 0.35, 0.45, 0.35, 0.25, 0.25,  # right leg
)
"""Action range per controlled joint (t1.CONTROLLED_JOINTS order) [rad per unit action]: the largest deviation
of the pump reference motion from the default crouch (the larger of each left/right pair), rounded up
to 0.05, within [0.1, 0.6]
(``python -m newton_skate.tasks.action_ranges --gait pump`` recomputes it; tests check it matches the dataset)."""


@dataclass(kw_only=True)
class PumpGlideRewardWeights:
    """Weights of the Pump Glide reward table. Field names are the paper's keys, in its order."""

    survival: float = 0.5
    track_lin_vel_x_exp: float = 12.0
    track_lin_vel_y_exp: float = 5.0
    track_lin_vel_z_l2: float = -0.5
    track_ang_vel_z_exp: float = 12.0
    ang_vel_xy_l2: float = -1.0
    energy: float = -2.0e-6
    dof_vel_l2: float = -1.0e-3
    dof_acc_l2: float = -1.0e-6
    action_rate_l2: float = -0.01
    undesired_contacts: float = -0.05
    flat_orientation_l2: float = -0.7
    feet_too_near: float = -1.0
    feet_too_far: float = -1.0
    dof_pos_limits: float = -0.3
    body_pitch_penalty: float = -0.7


@dataclass(kw_only=True)
class PumpGlideCfg(SkateTaskCfg):
    """Pump Glide task: 12 s episodes with one hold-move-stop speed profile."""

    gait: str = NAME
    rewards: PumpGlideRewardWeights = field(default_factory=PumpGlideRewardWeights)


def pump_glide_cfg(*, evaluation: bool = False) -> PumpGlideCfg:
    """Build a fresh Pump Glide config; ``evaluation`` gives the noise-free, nominal-physics variant."""
    cfg = PumpGlideCfg(
        episode_length=12.0,
        reward_params=RewardParamsCfg(
            sigma_lin_vel=0.3, sigma_ang_vel=0.3, feet_max_distance=0.45, pitch_target=0.1, pitch_tolerance=0.1
        ),
        actions=ActionCfg(action_scale=PUMP_ACTION_RANGES),
        commands=CommandCfg(),  # hold 0-2 s, v_x ~ U[0.2, 0.7] m/s, stop 9-12 s
        amp=AmpConstantsCfg(amp_reward_weight=0.40, task_reward_weight=0.60, motion_file="data/motions/pump_glide.npz"),
    )
    if evaluation:
        make_evaluation(cfg)
    return cfg
