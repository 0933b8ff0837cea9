"""Config blocks shared by both gaits (STYLE.md §2: kw_only dataclasses, one docstring per field).

Values marked "our choice" are not in the paper. The paper gives the reward keys and weights (its Table
"Task reward weights", copied into each gait's config), the AMP constants and mixing weights, the curricula and
the command ranges; docs/rewards.md says which reward parameters (σ's, thresholds, formulas) are ours.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from newton_skate.kernels.layout import FILTER_ALPHA, HISTORY_LENGTH, POLICY_OBS_TERMS, CommandMode, CurriculumEntry
from newton_skate.robot import t1


@dataclass(kw_only=True)
class RewardParamsCfg:
    """Scalar parameters of the reward terms (field names = ``kernels.rewards.RewardParams``)."""

    sigma_lin_vel: float = 0.3
    """Tracking width of the linear-velocity exp terms [m/s]."""
    sigma_ang_vel: float = 0.3
    """Tracking width of track_ang_vel_z_exp [rad/s]."""
    feet_min_distance: float = 0.15
    """Lateral skate spacing below which feet_too_near grows [m] (hips are 0.212 m apart)."""
    feet_max_distance: float = 0.45
    """Lateral skate spacing above which feet_too_far grows [m]."""
    soft_limit_factor: float = 0.9
    """Fraction of each joint range inside which dof_pos_limits is zero."""
    pitch_target: float = 0.0
    """Trunk pitch body_pitch_penalty aims for [rad], positive nose-down."""
    pitch_tolerance: float = 0.1
    """Dead band around pitch_target [rad]."""
    single_stance_max_time: float = 0.5
    """Cap of the single-stance timer in single_stance_time_reward [s]."""
    single_leg_ahead_max: float = 0.25
    """Fore-aft skate offset tolerated by penalize_single_leg_ahead [m]."""
    wheel_spin_speed: float = 0.5
    """Rim speed at which wheels_spinning_reward saturates [m/s]."""
    wheel_spin_over_grounded: float = 0.0
    """wheels_spinning_reward's mean: 0 over all 8 wheels (a lifted skate loses half the term), 1 over the grounded
    wheels only (it asks grounded wheels to roll, whatever the stance; an A/B, docs/rewards.md)."""
    moving_command_threshold: float = 0.1
    """|v_x^cmd| above which the Push gait terms (stance, air time, switch) are active [m/s]."""


@dataclass(kw_only=True)
class CommandCfg:
    """Velocity command generation (kernels/commands.py)."""

    mode: CommandMode = CommandMode.PUMP_PROFILE
    """Pump profile (hold, move, stop) or Push resampling."""
    period: float = 12.0
    """Profile length / resampling period [s]."""
    start_hold: float = 2.0
    """Pump: zero command at the start of each period [s]."""
    stop_hold: float = 3.0
    """Pump: zero command at the end of each period [s]."""
    lin_vel_x: tuple[float, float] = (0.2, 0.7)
    """Forward speed range [m/s]."""
    lin_vel_y: tuple[float, float] = (0.0, 0.0)
    """Lateral speed range [m/s]."""
    ang_vel_z: tuple[float, float] = (0.0, 0.0)
    """Yaw rate range [rad/s]."""


def _default_action_scale() -> tuple[float, ...]:
    """Fallback range for a config without a gait (each gait sets its own, tasks/action_ranges.py): 0.5 rad per
    unit action for the arms, 0.25 rad elsewhere."""
    return tuple(0.5 if ("Shoulder" in name or "Elbow" in name) else 0.25 for name in t1.CONTROLLED_JOINTS)


@dataclass(kw_only=True)
class ActionCfg:
    """Joint position targets: target_j = default_j + offset_j + action_scale_j * action_j.

    ``default + offset`` is the action centre: the pose a zero action (a fresh actor's mean) commands
    (docs/decisions.md, "Actions centred on the gait"). Observations stay relative to the default crouch.

    The actuated joints and their order are not configurable: they are the robot's ``t1.CONTROLLED_JOINTS`` (T1
    order without the head), which also fix the policy observation, the AMP frame and the motion datasets.
    """

    action_scale: tuple[float, ...] = field(default_factory=_default_action_scale)
    """Per-joint action range [rad per unit action], ``t1.CONTROLLED_JOINTS`` order."""
    clip: float = 10.0
    """Actions are clipped to [-clip, clip] before scaling."""
    offset: tuple[float, ...] | None = None
    """Action centre minus the default crouch per controlled joint [rad], ``t1.CONTROLLED_JOINTS`` order; None: the
    crouch itself (all zero)."""

    def offsets(self) -> tuple[float, ...]:
        """``offset`` with None read as zeros (one value per controlled joint)."""
        return self.offset if self.offset is not None else (0.0,) * len(t1.CONTROLLED_JOINTS)


@dataclass(kw_only=True)
class ObservationNoiseCfg:
    """Uniform policy-observation noise amplitudes, obs += scale * U(-1, 1) (our choice, legged_gym-like)."""

    enabled: bool = True
    """False: no noise at all (evaluation)."""
    base_ang_vel: float = 0.2
    """[rad/s]"""
    projected_gravity: float = 0.05
    """[-]"""
    command: float = 0.0
    """[m/s, rad/s]"""
    joint_pos: float = 0.01
    """[rad]"""
    joint_vel: float = 1.5
    """[rad/s]"""
    last_action: float = 0.0
    """[-]"""

    def term_scales(self) -> dict[str, float]:
        """Return {policy obs term: amplitude}, all 0 when disabled (feeds ``noise_scales_from_terms``)."""
        return {name: (getattr(self, name) if self.enabled else 0.0) for name, _ in POLICY_OBS_TERMS}


@dataclass(kw_only=True)
class ObservationCfg:
    """Policy observation history and noise."""

    history_length: int = HISTORY_LENGTH
    """Policy frames stacked (oldest first); the policy input is 72 * history_length."""
    noise: ObservationNoiseCfg = field(default_factory=ObservationNoiseCfg)
    filter_alpha: float = FILTER_ALPHA
    """Weight of the new sample in the velocity filter (paper: 0.1)."""


@dataclass(kw_only=True)
class DomainRandomizationCfg:
    """Per-world physics randomization at reset (ranges are uniform (min, max); our choice)."""

    enabled: bool = True
    """False: nominal model in every world (evaluation)."""
    friction: tuple[float, float] = (0.5, 1.2)
    """Wheel-ground friction coefficient."""
    link_mass_scale: tuple[float, float] = (0.9, 1.1)
    """Multiplier of every link mass."""
    com_offset: tuple[float, float] = (-0.02, 0.02)
    """Trunk COM offset per axis [m]."""
    pd_gain_scale: tuple[float, float] = (0.9, 1.1)
    """Multiplier of kp and kd."""
    wheel_damping_scale: tuple[float, float] = (0.5, 2.0)
    """Multiplier of the wheel bearing damping."""
    interval_steps: int = 24
    """Apply the draws of worlds that reset every this many env steps (1 = before their first physics step).

    Telling MuJoCo Warp about new masses re-runs its ``set_const`` for every world (86 ms per call on CPU,
    the largest single cost of an env step on GPU), so worlds that reset are re-randomized in batches: one
    rsl-rl rollout (24 steps) at most after their reset, i.e. within their first 0.48 s."""


@dataclass(kw_only=True)
class ResetCfg:
    """How a resetting world starts its episode (kernels/resets.py; docs/decisions.md, "The paper's starts").

    The paper: "80% of environments are initialized from random frames of the corresponding reference motion".
    The defaults do that: uniform random frames at their own speeds (Pump 0-0.7 m/s, Push 0-2 m/s), each asked to
    keep its own speed in its first command period. Before 2026-12-18 the starts were speed-matched to the first
    command (tolerance 0.05 m/s) and, for Push, limited to the dataset's open-loop-trackable windows: every Pump
    start and 89 % of Push starts stood still (``speed_tolerance=0.05, command_from_start=false,
    start_in_motion=false, start_windows=trackable`` brings that back for an A/B).
    """

    reference_fraction: float = 0.8
    """Share of resets that start from a reference frame (paper: 80 %); the rest from the default crouch at rest."""
    speed_tolerance: float = math.inf
    """[m/s] inf: a uniform random frame (the paper). Finite: a frame whose forward speed lies within this of the
    episode's first moving command (``start_in_motion``) or its command at t = 0, else the nearest speed there is."""
    command_from_start: bool = True
    """Reference starts: the first period's v_x command is the start frame's heading-frame forward speed, clamped to
    ``commands.lin_vel_x`` (v_y, yaw rate stay drawn): a start is asked to keep the speed it has. Later periods draw
    as usual. False: the command is drawn first, as for a default start."""
    start_in_motion: bool = True
    """Pump (profile commands): a reference start begins at the move phase (episode clock = ``start_hold``), so a
    moving frame is not told to stand still by the 2 s zero-speed hold; default starts keep the standing hold (the
    paper's zero-speed initialisation). No effect on Push, which has no hold."""
    start_windows: Literal["all", "trackable"] = "all"
    """all: every AMP window may seed an episode. trackable: only the dataset's ``start_windows`` (open-loop PD
    tracking held 3 s; 1063 of 3738 Push windows, all <= 0.26 m/s). Zero actions from all windows fell within 2 s in
    8 % of Push and 0 % of Pump starts (64 CPU worlds, 2026-12-18), so no filter is needed."""
    yaw_range: float = 0.2
    """[rad] width of the uniform initial-yaw interval of default starts."""
    joint_noise: float = 0.1
    """[rad] width of the uniform joint-position noise interval of default starts."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.reference_fraction <= 1.0:
            raise ValueError(f"reset.reference_fraction must lie in [0, 1], got {self.reference_fraction}")
        if not self.speed_tolerance > 0.0:
            raise ValueError(f"reset.speed_tolerance must be > 0 [m/s] (inf: random frames), got "
                             f"{self.speed_tolerance}")
        if self.yaw_range < 0.0 or self.joint_noise < 0.0:
            raise ValueError(f"reset.yaw_range and reset.joint_noise must be >= 0, got {self.yaw_range}, "
                             f"{self.joint_noise}")
        if self.start_windows not in ("all", "trackable"):
            raise ValueError(f"reset.start_windows must be 'all' or 'trackable', got {self.start_windows!r}")


@dataclass(kw_only=True)
class TerminationCfg:
    """Termination thresholds (kernels/terminations.py)."""

    min_base_height: float = 0.45
    """Root height below which the robot has fallen [m] (crouch on skates: ~0.71 m)."""
    max_tilt: float = 1.0
    """Trunk tilt from vertical beyond which the robot has fallen [rad]."""
    terminate_on_contact: bool = True
    """End the episode when a ``fall_contact_bodies`` body touches the ground."""
    fall_contact_bodies: tuple[str, ...] = ("Trunk", "H2", "AL3", "AR3")
    """Bodies whose ground contact is a fall and ends the episode (our choice): trunk (the T1's pelvis is part of
    the Trunk link), head (H2) and upper arms (AL3/AR3)."""
    undesired_contact_bodies: tuple[str, ...] = (
        "Hip_Yaw_Left", "Hip_Yaw_Right",  # thighs
        "Shank_Left", "Shank_Right",  # shins and knees
        "left_foot_link", "right_foot_link",  # foot boxes above the skates: a tipped skate
        "Left_Skate_Frame", "Right_Skate_Frame",  # no collision shape in the asset today
        "left_hand_link", "right_hand_link",  # forearms and hands brushing the floor
    )
    """Non-wheel bodies whose ground contact is penalized (undesired_contacts) but does not end the episode. Every
    colliding non-wheel body must be in one of the two sets (``SkateSimulator.set_ground_contact_bodies``)."""


@dataclass(kw_only=True)
class AmpConstantsCfg:
    """AMP constants of the gait (the paper's values): r = amp_reward_weight r_amp + task_reward_weight r_task.

    The one place they are set: training copies them into the learner config (``DiscriminatorTrainingCfg.from_task`` in
    ``newton_skate/amp/runner_cfg.py``), so a value changed here changes the discriminator and the reward mix.
    The formulas live in ``newton_skate/amp/discriminator.py`` and ``amp_ppo.py``.
    """

    amp_reward_weight: float = 0.4
    """w_amp, weight of the discriminator (style) reward."""
    task_reward_weight: float = 0.6
    """w_task, weight of the task reward."""
    c_amp: float = 2.0
    """Style reward scale: r_amp = c_amp (1 + tanh(eta D))."""
    eta: float = 0.4
    """Scale inside tanh in the discriminator loss and r_amp."""
    lambda_gp: float = 10.0
    """Discriminator gradient-penalty weight."""
    motion_file: str = "data/motions/pump_glide.npz"
    """Reference motion dataset (newton_skate/motion)."""
    reference_min_speed: float | None = 0.1
    """If set [m/s]: the discriminator's reference windows are only those whose newest frame moves forward at least
    this fast (``MotionDataset.restrict_reference``); starts still draw from every window. Our knob, not the
    paper's: 37 % of Pump's and 28 % of Push's reference frames are below 0.1 m/s, so with every window a standing
    policy looks like the reference. 0.1 since 2026-12-24: both relays' winners trained with it, and on Pump it
    turned a policy that stood at 0.10 m/s into one that skates at every command (docs/dev/notes_issue27.md, ninth
    session). None (``--set env.amp.reference_min_speed=none``): every window."""

    def __post_init__(self) -> None:
        if self.reference_min_speed is not None and not math.isfinite(self.reference_min_speed):
            raise ValueError(f"amp.reference_min_speed must be finite or none, got {self.reference_min_speed}")


@dataclass(kw_only=True)
class SkateTaskCfg:
    """Fields every gait has; the gait subclasses add their reward table."""

    gait: str
    """Registry name (a ``newton_skate.tasks.GAITS`` key; each gait module's ``NAME``)."""
    episode_length: float = 12.0
    """[s]"""
    reward_params: RewardParamsCfg = field(default_factory=RewardParamsCfg)
    commands: CommandCfg = field(default_factory=CommandCfg)
    curricula: tuple[CurriculumEntry, ...] = ()
    """Reward-scale schedules over simulation steps (kernels/curriculum.py)."""
    actions: ActionCfg = field(default_factory=ActionCfg)
    observations: ObservationCfg = field(default_factory=ObservationCfg)
    domain_randomization: DomainRandomizationCfg = field(default_factory=DomainRandomizationCfg)
    terminations: TerminationCfg = field(default_factory=TerminationCfg)
    reset: ResetCfg = field(default_factory=ResetCfg)
    amp: AmpConstantsCfg = field(default_factory=AmpConstantsCfg)
    only_positive_rewards: bool = True
    """Clip the task reward of each step at zero (legged_gym's ``only_positive_rewards``): with the paper's weights
    the penalties under exploration noise outweigh survival and tracking, and a policy whose living steps cost
    would learn to end episodes early (docs/rewards.md, "A surviving step always pays")."""
    reward_weight_unit: Literal["second", "step"] = "second"
    """How the paper's weights are read. ``"second"``: per second, each term × control_dt per step (Isaac Lab and
    legged_gym; task reward per step ≤ 0.6 against the per-step style reward's 0–4). ``"step"``: per step,
    r_task = Σ w φ as the paper writes it (what AMP_for_hardware's T1 config gets by dividing its weights by dt), so
    the paper's 0.40/0.60 and 0.45/0.55 mixes weigh task and style on one footing (docs/rewards.md, "Which unit the
    weights are in")."""

    task_reward_gain: float = 1.0
    """One more factor on every task weight, after the unit: a balance between the two readings, which the GPU A/B of
    2026-12-24 found both one-sided (per second the style outbids the task ~10×, per step the task outbids it ~100×;
    docs/rewards.md). E.g. ``reward_weight_unit=second`` with ``task_reward_gain=20``: inside the break-even range
    9–29 that the style probe measured against the Push discriminators. Our knob, not the paper's; 1 leaves the
    unit's reading as it is."""

    def reward_weight_factor(self, control_dt: float) -> float:
        """Factor on every weight so that the reward kernel's ``dt · w`` reads them in ``reward_weight_unit``, times
        ``task_reward_gain``."""
        if not (math.isfinite(self.task_reward_gain) and self.task_reward_gain > 0.0):
            raise ValueError(f"task_reward_gain must be finite and > 0, got {self.task_reward_gain}")
        if self.reward_weight_unit == "second":
            return self.task_reward_gain
        if self.reward_weight_unit == "step":
            return self.task_reward_gain / control_dt
        raise ValueError(f"reward_weight_unit must be 'second' or 'step', got {self.reward_weight_unit!r}")


def make_evaluation(cfg: SkateTaskCfg) -> None:
    """Turn a training config into its evaluation variant in place: no noise, nominal physics."""
    cfg.observations.noise.enabled = False
    cfg.domain_randomization.enabled = False
