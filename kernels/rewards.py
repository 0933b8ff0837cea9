"""Reward terms of both gaits, one ``@wp.func`` per paper key, fused into one kernel per gait.

Every term is defined in docs/rewards.md (heading ``## <key>``) and the functions below implement exactly
that text. Each returns the raw, unweighted value of its key for one world. The kernel built by
``make_rewards_kernel(terms)`` writes, per world ``w`` and term ``k`` (rsl-rl / legged_gym convention of
weights per second, Isaac Lab's too):

    terms_out[w, k] = dt_control * weight[k] * scale[k] * term_k(w)        reward[w] = sum_k terms_out[w, k]

``weight`` (the gait config's reward table) and ``scale`` (curriculum factors, 1 when a term has none,
kernels/curriculum.py) are device arrays ``[n_terms]``, so changing either needs no CUDA-graph recapture.
``terms_out`` summed over an episode is directly ``Episode_Reward/<key>``. The total is clipped at zero later,
in ``kernels/episode.finish_rewards_kernel``, when the gait asks for it (``SkateTaskCfg.only_positive_rewards``).

Inputs: ``RewardInputs`` bundles the env's ``RobotFrame``/``RobotConstants`` (kernels/frame.py), the velocity
filter state (kernels/filters.py), the per-world reward state (kernels/reward_state.py, updated by
``launch_update_reward_state`` just before the reward launch) and the scalar ``RewardParams``.

Public API: ``PUMP_GLIDE_TERMS``, ``PUSH_GLIDE_TERMS`` (term functions in the paper's order), ``term_keys``,
``RewardParams``/``make_reward_params(**values)``, ``RewardInputs``/``make_reward_inputs(...)``,
``make_rewards_kernel(terms)``, ``reward_weights_array(weights, terms, device)``,
``launch_compute_rewards(kernel, inputs, weights, scales, terms_out, reward, device)``.
"""

from __future__ import annotations

import warp as wp

from newton_skate.kernels.filters import VelocityFilterState
from newton_skate.kernels.frame import RobotConstants, RobotFrame
from newton_skate.kernels.math import (
    KEY_POINT_LEFT_FOOT,
    KEY_POINT_RIGHT_FOOT,
    NUM_CONTROLLED_JOINTS,
    NUM_WHEELS,
    phi_exp,
    projected_gravity,
    rotate_into_base,
    rotate_into_yaw_frame,
)
from newton_skate.kernels.reward_state import RewardState


@wp.struct
class RewardParams:
    """Scalar parameters of the reward terms (docs/rewards.md gives each one's meaning and unit)."""

    sigma_lin_vel: float
    sigma_ang_vel: float
    feet_min_distance: float
    feet_max_distance: float
    soft_limit_factor: float
    pitch_target: float
    pitch_tolerance: float
    single_stance_max_time: float
    single_leg_ahead_max: float
    wheel_spin_speed: float
    wheel_spin_over_grounded: float
    moving_command_threshold: float


@wp.struct
class RewardInputs:
    """Everything a reward term reads, for all worlds."""

    frame: RobotFrame
    constants: RobotConstants
    params: RewardParams
    lin_vel_filtered: wp.array[wp.vec3]
    ang_vel_filtered: wp.array[wp.vec3]
    air_time: wp.array2d[float]
    touchdown_air_time: wp.array2d[float]
    single_stance_time: wp.array[float]
    support_switched: wp.array[float]
    wheel_torque: wp.array2d[float]


REWARD_PARAM_FIELDS: tuple[str, ...] = tuple(RewardParams.vars)


def make_reward_params(**values: float) -> RewardParams:
    """Fill ``RewardParams`` from keyword values (e.g. ``**dataclasses.asdict(cfg.reward_params)``)."""
    missing = [n for n in REWARD_PARAM_FIELDS if n not in values]
    unknown = [n for n in values if n not in REWARD_PARAM_FIELDS]
    if missing or unknown:
        raise ValueError(f"make_reward_params: missing {missing}, unknown {unknown}")
    params = RewardParams()
    for name in REWARD_PARAM_FIELDS:
        setattr(params, name, float(values[name]))
    return params


def make_reward_inputs(
    frame: RobotFrame,
    constants: RobotConstants,
    filters: VelocityFilterState,
    state: RewardState,
    params: RewardParams,
) -> RewardInputs:
    """Bundle the reward inputs (arrays are referenced, not copied: build once, launch every step)."""
    x = RewardInputs()
    x.frame, x.constants, x.params = frame, constants, params
    x.lin_vel_filtered, x.ang_vel_filtered = filters.lin_vel_yaw, filters.ang_vel_world
    x.air_time, x.touchdown_air_time = state.air_time, state.touchdown_air_time
    x.single_stance_time, x.support_switched = state.single_stance_time, state.support_switched
    x.wheel_torque = state.wheel_torque
    return x


# ---------------------------------------------------------------- helpers


@wp.func
def moving_gate(x: RewardInputs, world: int) -> float:
    """1 when the forward command asks for motion (|v_x^cmd| > threshold), else 0."""
    return wp.where(wp.abs(x.frame.command[world][0]) > x.params.moving_command_threshold, 1.0, 0.0)


@wp.func
def feet_offset_yaw(x: RewardInputs, world: int) -> wp.vec3:
    """Left minus right skate-axle centre (key points 2, 3) in the yaw-aligned base frame [m]."""
    left = x.frame.key_points_w[world, wp.static(KEY_POINT_LEFT_FOOT)]
    right = x.frame.key_points_w[world, wp.static(KEY_POINT_RIGHT_FOOT)]
    return rotate_into_yaw_frame(x.frame.root_quat_w[world], left - right)


@wp.func
def trunk_pitch(q: wp.quat) -> float:
    """Trunk pitch [rad] from projected gravity, positive nose-down: atan2(g_x, -g_z)."""
    g = projected_gravity(q)
    return wp.atan2(g[0], -g[2])


# ---------------------------------------------------------------- terms of both gaits


@wp.func
def survival(x: RewardInputs, world: int) -> float:
    """1 per step alive, docs/rewards.md#survival."""
    return 1.0


@wp.func
def track_lin_vel_x_exp(x: RewardInputs, world: int) -> float:
    """phi_exp(v_x^f - v_x^cmd; sigma_lin_vel), docs/rewards.md#track_lin_vel_x_exp."""
    return phi_exp(x.lin_vel_filtered[world][0] - x.frame.command[world][0], x.params.sigma_lin_vel)


@wp.func
def track_lin_vel_y_exp(x: RewardInputs, world: int) -> float:
    """phi_exp(v_y^f - v_y^cmd; sigma_lin_vel), docs/rewards.md#track_lin_vel_y_exp."""
    return phi_exp(x.lin_vel_filtered[world][1] - x.frame.command[world][1], x.params.sigma_lin_vel)


@wp.func
def track_lin_vel_z_l2(x: RewardInputs, world: int) -> float:
    """(v_z^f)^2, docs/rewards.md#track_lin_vel_z_l2."""
    v = x.lin_vel_filtered[world][2]
    return v * v


@wp.func
def track_ang_vel_z_exp(x: RewardInputs, world: int) -> float:
    """phi_exp(w_z^f - omega_z^cmd; sigma_ang_vel), docs/rewards.md#track_ang_vel_z_exp."""
    return phi_exp(x.ang_vel_filtered[world][2] - x.frame.command[world][2], x.params.sigma_ang_vel)


@wp.func
def ang_vel_xy_l2(x: RewardInputs, world: int) -> float:
    """Raw base-frame roll and pitch rates squared, docs/rewards.md#ang_vel_xy_l2."""
    w = rotate_into_base(x.frame.root_quat_w[world], x.frame.root_ang_vel_w[world])
    return w[0] * w[0] + w[1] * w[1]


@wp.func
def energy(x: RewardInputs, world: int) -> float:
    """sum_j |tau_j qdot_j| [W], docs/rewards.md#energy."""
    total = float(0.0)
    for j in range(wp.static(NUM_CONTROLLED_JOINTS)):
        total += wp.abs(x.frame.joint_torque[world, j] * x.frame.joint_vel[world, j])
    return total


@wp.func
def dof_vel_l2(x: RewardInputs, world: int) -> float:
    """sum_j qdot_j^2, docs/rewards.md#dof_vel_l2."""
    total = float(0.0)
    for j in range(wp.static(NUM_CONTROLLED_JOINTS)):
        total += x.frame.joint_vel[world, j] * x.frame.joint_vel[world, j]
    return total


@wp.func
def dof_acc_l2(x: RewardInputs, world: int) -> float:
    """sum_j ((qdot_j - qdot_j^prev) / dt)^2, docs/rewards.md#dof_acc_l2."""
    total = float(0.0)
    for j in range(wp.static(NUM_CONTROLLED_JOINTS)):
        acc = (x.frame.joint_vel[world, j] - x.frame.prev_joint_vel[world, j]) / x.constants.control_dt
        total += acc * acc
    return total


@wp.func
def action_rate_l2(x: RewardInputs, world: int) -> float:
    """sum_j (a_j - a_j^prev)^2, docs/rewards.md#action_rate_l2."""
    total = float(0.0)
    for j in range(wp.static(NUM_CONTROLLED_JOINTS)):
        d = x.frame.actions[world, j] - x.frame.prev_actions[world, j]
        total += d * d
    return total


@wp.func
def undesired_contacts(x: RewardInputs, world: int) -> float:
    """Number of undesired-contact bodies touching the ground, docs/rewards.md#undesired_contacts."""
    return x.frame.undesired_contact[world]


@wp.func
def flat_orientation_l2(x: RewardInputs, world: int) -> float:
    """g_x^2 + g_y^2 of projected gravity, docs/rewards.md#flat_orientation_l2."""
    g = projected_gravity(x.frame.root_quat_w[world])
    return g[0] * g[0] + g[1] * g[1]


@wp.func
def feet_too_near(x: RewardInputs, world: int) -> float:
    """max(0, d_min - d_lat) [m], docs/rewards.md#feet_too_near."""
    return wp.max(0.0, x.params.feet_min_distance - feet_offset_yaw(x, world)[1])


@wp.func
def feet_too_far(x: RewardInputs, world: int) -> float:
    """max(0, d_lat - d_max) [m], docs/rewards.md#feet_too_far."""
    return wp.max(0.0, feet_offset_yaw(x, world)[1] - x.params.feet_max_distance)


@wp.func
def dof_pos_limits(x: RewardInputs, world: int) -> float:
    """sum_j of the distance [rad] outside the soft joint limits, docs/rewards.md#dof_pos_limits."""
    total = float(0.0)
    for j in range(wp.static(NUM_CONTROLLED_JOINTS)):
        lower = x.constants.joint_lower[j]
        upper = x.constants.joint_upper[j]
        mid = 0.5 * (lower + upper)
        half = 0.5 * (upper - lower) * x.params.soft_limit_factor
        q = x.frame.joint_pos[world, j]
        total += wp.max(0.0, (mid - half) - q) + wp.max(0.0, q - (mid + half))
    return total


@wp.func
def body_pitch_penalty(x: RewardInputs, world: int) -> float:
    """max(0, |theta - theta_0| - theta_tol)^2 [rad^2], docs/rewards.md#body_pitch_penalty."""
    excess = wp.abs(trunk_pitch(x.frame.root_quat_w[world]) - x.params.pitch_target) - x.params.pitch_tolerance
    clipped = wp.max(0.0, excess)
    return clipped * clipped


# ---------------------------------------------------------------- Push Glide only


@wp.func
def single_stance_time_reward(x: RewardInputs, world: int) -> float:
    """gate * min(t_single, T_single) [s], docs/rewards.md#single_stance_time_reward."""
    return moving_gate(x, world) * wp.min(x.single_stance_time[world], x.params.single_stance_max_time)


@wp.func
def wheel_air_time_ratio(x: RewardInputs, world: int) -> float:
    """Fraction of the 8 wheels off the ground (a penalty: negative weight), docs/rewards.md#wheel_air_time_ratio."""
    airborne = float(0.0)
    for i in range(wp.static(NUM_WHEELS)):
        airborne += wp.where(x.frame.wheel_contact[world, i] > 0.5, 0.0, 1.0)
    return airborne / float(NUM_WHEELS)


@wp.func
def support_leg_switch_reward(x: RewardInputs, world: int) -> float:
    """gate * 1[support leg switched this step], docs/rewards.md#support_leg_switch_reward."""
    return moving_gate(x, world) * x.support_switched[world]


@wp.func
def penalize_single_leg_ahead(x: RewardInputs, world: int) -> float:
    """max(0, |d_lon| - d_ahead) [m], docs/rewards.md#penalize_single_leg_ahead."""
    return wp.max(0.0, wp.abs(feet_offset_yaw(x, world)[0]) - x.params.single_leg_ahead_max)


@wp.func
def wheels_spinning_reward(x: RewardInputs, world: int) -> float:
    """(1/n) sum_i c_i min(|omega_i| R / v_spin, 1), n = 8 or the grounded wheels' count
    (``wheel_spin_over_grounded``), docs/rewards.md#wheels_spinning_reward."""
    total = float(0.0)
    grounded = float(0.0)
    for i in range(wp.static(NUM_WHEELS)):
        rim = wp.abs(x.frame.wheel_vel[world, i]) * x.constants.wheel_radius
        down = wp.where(x.frame.wheel_contact[world, i] > 0.5, 1.0, 0.0)
        total += down * wp.min(rim / x.params.wheel_spin_speed, 1.0)
        grounded += down
    count = wp.where(x.params.wheel_spin_over_grounded > 0.5, wp.max(grounded, 1.0), float(NUM_WHEELS))
    return total / count


@wp.func
def wheel_drive_torque_penalty(x: RewardInputs, world: int) -> float:
    """sum_i tau_i^2 [N^2 m^2], tau_i = I_w domega_i/dt + d_w omega_i, docs/rewards.md#wheel_drive_torque_penalty."""
    total = float(0.0)
    for i in range(wp.static(NUM_WHEELS)):
        total += x.wheel_torque[world, i] * x.wheel_torque[world, i]
    return total


@wp.func
def track_lin_vel_y_l2(x: RewardInputs, world: int) -> float:
    """(v_y^f - v_y^cmd)^2, docs/rewards.md#track_lin_vel_y_l2."""
    e = x.lin_vel_filtered[world][1] - x.frame.command[world][1]
    return e * e


@wp.func
def track_ang_vel_z_l2(x: RewardInputs, world: int) -> float:
    """(w_z^f - omega_z^cmd)^2, docs/rewards.md#track_ang_vel_z_l2."""
    e = x.ang_vel_filtered[world][2] - x.frame.command[world][2]
    return e * e


COMMON_TERMS = (
    survival, track_lin_vel_x_exp, track_lin_vel_y_exp, track_lin_vel_z_l2, track_ang_vel_z_exp, ang_vel_xy_l2,
    energy, dof_vel_l2, dof_acc_l2, action_rate_l2, undesired_contacts, flat_orientation_l2, feet_too_near,
)
"""The first 13 keys of both halves of the paper's table, in its order."""
PUMP_GLIDE_TERMS = (*COMMON_TERMS, feet_too_far, dof_pos_limits, body_pitch_penalty)
"""Pump Glide reward table, paper order (16 keys)."""
PUSH_GLIDE_TERMS = (
    *COMMON_TERMS, dof_pos_limits, single_stance_time_reward, wheel_air_time_ratio, support_leg_switch_reward,
    penalize_single_leg_ahead, body_pitch_penalty, wheels_spinning_reward, wheel_drive_torque_penalty,
    track_lin_vel_y_l2, track_ang_vel_z_l2,
)
"""Push Glide reward table, paper order (23 keys; no feet_too_far)."""
TERMS_BY_KEY = {t.key: t for t in (*PUMP_GLIDE_TERMS, *PUSH_GLIDE_TERMS)}
"""Every reward term by its paper key: a gait's table is its weights dataclass, whose field names pick the terms."""


def terms_of(weights: object) -> tuple:
    """Return the term tuple of a reward-weights config (dataclass field names = keys, in table order).

    Raises:
        KeyError: a field names no term (docs/rewards.md lists the keys).
    """
    keys = tuple(getattr(weights, "__dataclass_fields__", {}) or vars(weights))
    unknown = [k for k in keys if k not in TERMS_BY_KEY]
    if unknown:
        raise KeyError(f"reward weights {unknown} name no reward term; known keys: {sorted(TERMS_BY_KEY)}")
    return tuple(TERMS_BY_KEY[k] for k in keys)


def term_keys(terms) -> tuple[str, ...]:
    """Return the paper keys of a term tuple (the ``@wp.func`` names)."""
    return tuple(t.key for t in terms)


def make_rewards_kernel(terms):
    """Build the fused reward kernel of one gait's term tuple (STYLE.md §3)."""

    @wp.kernel(module="unique")
    def compute_rewards_kernel(
        x: RewardInputs,
        weights: wp.array[float],
        scales: wp.array[float],
        # outputs
        terms_out: wp.array2d[float],
        reward: wp.array[float],
    ):
        world = wp.tid()
        total = float(0.0)
        for k in range(wp.static(len(terms))):
            value = wp.static(terms[k])(x, world) * weights[k] * scales[k] * x.constants.control_dt
            terms_out[world, k] = value
            total += value
        reward[world] = total

    return compute_rewards_kernel


def reward_weights_array(weights: object, terms, device: wp.context.Devicelike = None, factor: float = 1.0) -> wp.array:
    """Build the ``[n_terms]`` weight array from a config object whose attribute names are the keys, each weight
    times ``factor`` (``SkateTaskCfg.reward_weight_factor``: 1 for weights per second, 1/dt for weights per step).

    Raises:
        ValueError: the config's fields differ from the term keys (a missing or an extra key).
    """
    keys = term_keys(terms)
    fields = tuple(getattr(weights, "__dataclass_fields__", {}) or vars(weights))
    if tuple(fields) != keys:
        raise ValueError(f"reward weights fields {list(fields)} do not match the term keys {list(keys)} (in order)")
    if not (factor > 0.0 and factor < float("inf")):
        raise ValueError(f"reward weight factor must be finite and > 0, got {factor}")
    return wp.array([float(getattr(weights, k)) * factor for k in keys], dtype=float, device=device)


def launch_compute_rewards(
    kernel,
    inputs: RewardInputs,
    weights: wp.array,
    scales: wp.array,
    terms_out: wp.array,
    reward: wp.array,
    device: wp.context.Devicelike = None,
) -> None:
    """Write ``terms_out [W, n_terms]`` (weighted, scaled, times dt) and ``reward [W]``."""
    wp.launch(kernel, dim=reward.shape[0], inputs=[inputs, weights, scales], outputs=[terms_out, reward],
              device=device)
