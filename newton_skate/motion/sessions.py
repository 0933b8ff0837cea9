"""Skating sessions: a gait synthesized along a speed profile (stand, start, glide, change speed, stop, stand).

The constant-speed synthesizers of ``synth.py`` never stand, start or stop, and every cycle is the same. A
*session* runs one gait along a piecewise speed profile ``v(t)`` (plateaus joined by minimum-jerk
transitions, ``profile.SpeedProfile``) and adds seeded, smooth cycle-to-cycle variation
(``profile.Variation``). Everything is written in the path frame (x forward, y left; the path origin moves at
``v(t)``) and solved by the same IK.

Rolling constraint (``synth.py``): a grounded skate moves only along its heading. Here the skate's forward
world speed ``u = v + ẋ_rel`` varies and may be zero, so the constraint is built in rather than read off:

- Pump Glide: each skate's lateral motion is integrated from its yaw, ``ẏ = u (tan ψ - sgn(u) (y - y_mid)/L)``
  with ``ψ = Ψ(v) sin φ`` (the hourglass) and a relaxation over ``L`` metres of travel toward the stance half
  width ``y_mid`` (so the stance width only changes while rolling and never drifts). The skate's yaw is
  ``atan(ẏ / u)``. At ``v = 0`` nothing can move sideways: the skater stands, sways the trunk and arms, and
  may rock the skates fore-aft (rolling along their heading). The width amplitude at constant speed is
  ``2 v tan Ψ / ω``: it grows with speed from zero, the pumping starts small.
- Push Glide: per foot, each cycle is glide, push (ground), swing (air) as in ``synth.py``, with the cycle's
  push-back, lateral push and lift scaled by an activity ``a(v) ∈ [0, 1]`` that is 0 at rest (double support,
  standing) and 1 above ``activity_speed``. The push-back is capped so the pushing skate still rolls forward
  at lift-off (``u ≥ (1 - push_back_ratio) v``, with the cycle's lowest speed), and the grounded yaw is the
  heading of the world velocity, ``atan2(ẏ, u)``.

Variation (``profile.Variation``, one ``numpy.random.default_rng(seed)`` per session): every varied quantity is a
smooth random process (a C² cubic spline through Gaussian knots about one cycle apart), so the period,
amplitudes, stance width, trunk pitch/roll/height, fore-aft foot offsets and arm swing change from cycle to
cycle without jumps. Trunk pitch and height also change with phase (dip and lean into each push or pump)
and with speed (deeper, more forward crouch when faster). ``mirror_clip`` gives the left/right mirror image.

Choices where the paper is silent (documented in ``docs/motion.md``): the tables of period, pitch and crouch
against speed, the noise levels, the accelerations (``SpeedProfile.accel``), and kinematic starts (the
reference shows the pose sequence of a start; whether it propels is for the simulator to decide).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from newton_skate.motion.clip import MotionClip
from newton_skate.motion.ik import IKSettings
from newton_skate.motion.kinematics import center_of_mass, forward_kinematics
from newton_skate.motion.profile import SpeedProfile, Variation, lookup, smooth_noise, smoothstep
from newton_skate.motion.synth import _hermite, _min_jerk, _solve, _Targets, nominal_joint_pos
from newton_skate.robot import t1
from newton_skate.robot.skate import SkateParams
from newton_skate.tasks import pump_glide, push_glide

SESSION_IK = IKSettings(limit_fraction=0.9)
"""Sessions keep the legs inside the env's soft joint limits (0.9 of each range); the residual is reported."""
SESSION_FOOT_WEIGHT = 10.0
"""Skate pose tasks weigh this much more than the trunk's: where a soft limit is reached the trunk gives way,
and the grounded skates keep rolling along their heading."""


def _geometry_table(knee_bend: float, skate: SkateParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Trunk height over flat wheels and COM-over-axles x offset for trunk pitches 0-0.7 rad (``synth.py``)."""
    leans = np.linspace(0.0, 0.7, 15)
    q = np.stack([nominal_joint_pos(knee_bend, lean) for lean in leans])
    quat = Rotation.from_euler("y", leans[:, None]).as_quat()
    state = forward_kinematics(np.zeros((len(leans), 3)), quat, q, skate=skate)
    height = -state.wheel_lowest[..., 2].min(axis=1)
    axle_row_x = state.wheel_centers[..., 0].mean(axis=1)
    foot_x = 0.5 * (state.link("left_foot_link")[0][:, 0] + state.link("right_foot_link")[0][:, 0])
    return leans, height, -foot_x + (axle_row_x - center_of_mass(state)[:, 0])


def _trunk_rotation(pitch: np.ndarray, roll: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Rotation matrices [T, 3, 3] of yaw (z), then pitch (y), then roll (x) about the moving axes."""
    return Rotation.from_euler("ZYX", np.stack([yaw, pitch, roll], axis=-1)).as_matrix()


@dataclass(kw_only=True)
class PumpSessionParams:
    """Pump Glide along a speed profile (defaults: the constant-speed ``PumpGlideParams`` extended to 0 m/s)."""

    profile: SpeedProfile
    variation: Variation = field(default_factory=Variation)
    fps: float = 60.0
    """Synthesis rate [Hz]."""
    period_table: tuple[tuple[float, float], ...] = ((0.0, 2.6), (0.1, 2.5), (0.3, 2.2), (0.5, 1.6), (0.7, 1.3))
    """(speed [m/s], open-close period [s]): cadence rises with speed."""
    yaw_amplitude: tuple[tuple[float, float], ...] = ((0.0, 0.29), (0.4, 0.29), (0.7, 0.25))
    """(speed, Ψ): the skates' peak yaw once pumping [rad] (17° → 14° when fast; width amplitude 2 v tan Ψ / ω,
    so the narrowest stance stays off the hip-roll soft limit)."""
    pump_speed: float = 0.12
    """Speed at which the pumping reaches full yaw amplitude [m/s] (smoothstep from 0)."""
    stance_width: tuple[tuple[float, float], ...] = ((0.0, 0.27), (0.3, 0.31), (0.7, 0.34))
    """(speed, mean skate separation [m]): the hourglass stays inside feet_too_near/far (0.15/0.45 m)."""
    relax_length: float = 1.5
    """L: travel over which a skate relaxes to its stance half width [m]."""
    knee_bend: float = 0.8
    """Nominal knee flexion [rad] (the IK reference pose)."""
    pitch_table: tuple[tuple[float, float], ...] = ((0.0, 0.05), (0.3, 0.08), (0.7, 0.11))
    """(speed, mean trunk pitch [rad])."""
    pitch_phase: float = 0.02
    """Pitch change with the pump phase [rad] (leans in as the feet open)."""
    crouch_table: tuple[tuple[float, float], ...] = ((0.0, 0.01), (0.3, 0.0), (0.7, -0.005))
    """(speed, trunk height offset from the nominal crouch [m])."""
    pelvis_bob: float = 0.02
    """Extra trunk drop when the feet are widest [m] (scaled by the pumping amplitude)."""
    arm_swing: tuple[tuple[float, float], ...] = ((0.0, 0.02), (0.7, 0.10))
    """(speed, symmetric shoulder-pitch sway amplitude [rad])."""
    fore_aft_phase: float = 0.02
    """Scissor: fore-aft foot offset amplitude that follows the pump phase [m]."""


def synthesize_pump_session(params: PumpSessionParams, *, skate: SkateParams | None = None) -> MotionClip:
    """Synthesize Pump Glide along ``params.profile`` with seeded variation (module docstring)."""
    p, var = params, params.variation
    skate = skate or SkateParams()
    rng = np.random.default_rng(var.seed)
    dt = 1.0 / p.fps
    time = np.arange(int(round(p.profile.duration * p.fps)) + 1) * dt
    num = len(time)
    v = p.profile.speed(time)
    path_x = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * dt)])
    noise = lambda sigma, spacing=var.spacing: smooth_noise(rng, time, spacing, sigma)  # noqa: E731
    phase = np.cumsum(2.0 * np.pi / lookup(v, p.period_table) * (1.0 + noise(var.period)) * dt)
    pumping = smoothstep(v / p.pump_speed)
    amp_scale = 1.0 + noise(var.amplitude)
    psi = lookup(v, p.yaw_amplitude) * pumping * amp_scale * np.sin(phase)

    # Fore-aft offsets: a slow random stagger plus a scissor that follows the phase (skates roll along x).
    stagger = noise(var.fore_aft, 3.0 * var.spacing) + p.fore_aft_phase * pumping * np.sin(phase + 0.7)
    feet_x = np.stack([0.5 * stagger, -0.5 * stagger], axis=1)  # [T, 2] relative to the path
    u = v[:, None] + np.gradient(feet_x, dt, axis=0)  # forward world speed of each skate
    half_width = 0.5 * lookup(v, p.stance_width)
    y_mid = np.stack([half_width + noise(var.stance_width), -(half_width + noise(var.stance_width))], axis=1)
    # Both skates open together (the hourglass): the left skate's yaw is +ψ when the right one's is -ψ.
    psi_feet = np.stack([psi, -psi], axis=1) + 0.1 * np.stack([noise(0.05), noise(0.05)], axis=1) * pumping[:, None]
    feet_y = np.zeros((num, 2))
    feet_y[0] = y_mid[0]
    ratio = np.zeros((num, 2))
    for k in range(num):  # ẏ = u (tan ψ - sgn(u) (y - y_mid) / L), trapezoid-in-u Euler (rolling by construction)
        ratio[k] = np.tan(psi_feet[k]) - np.sign(u[k]) * (feet_y[k] - y_mid[k]) / p.relax_length
        if k + 1 < num:
            feet_y[k + 1] = feet_y[k] + dt * 0.5 * (u[k] + u[k + 1]) * ratio[k]
    yaw = np.arctan(np.gradient(feet_y, dt, axis=0) / np.where(np.abs(u) > 1e-6, u, 1.0))
    yaw = np.where(np.abs(u) > 1e-6, yaw, np.arctan(ratio))
    foot_z = skate.wheel_radius - skate.axle_z
    feet = np.stack([feet_x + path_x[:, None], feet_y, np.full((num, 2), foot_z)], axis=-1)  # [T, 2, 3]

    leans, heights, x_offsets = _geometry_table(p.knee_bend, skate)
    opening = 0.5 * (1.0 - np.cos(phase))  # 0 closed, 1 widest
    pitch = lookup(v, p.pitch_table) + p.pitch_phase * pumping * np.sin(phase) + noise(var.pitch)
    roll, trunk_yaw = noise(var.roll_yaw), noise(var.roll_yaw)
    height = (np.interp(pitch, leans, heights) + lookup(v, p.crouch_table)
              - p.pelvis_bob * pumping * amp_scale * opening + noise(var.height))
    trunk = np.stack([
        path_x + np.interp(pitch, leans, x_offsets) + 0.5 * (feet_x[:, 0] + feet_x[:, 1]) + noise(var.sway),
        0.5 * (feet_y[:, 0] + feet_y[:, 1]) + noise(var.sway),
        height,
    ], axis=-1)
    arms = _arm_targets(noise, var, lookup(v, p.arm_swing) * amp_scale * np.sin(phase), symmetric=True)
    targets = _Targets(trunk, _trunk_rotation(pitch, roll, trunk_yaw), feet, yaw, arms)
    q_nominal = nominal_joint_pos(p.knee_bend, float(np.mean(pitch)))
    meta = {"gait": pump_glide.NAME, "profile": str(p.profile.plateaus), "seed": str(var.seed)}
    return _solve(targets, q_nominal, p.fps, "synth:pump-session", meta, settings=SESSION_IK,
                  foot_weight=SESSION_FOOT_WEIGHT)


def _arm_targets(noise, var: Variation, swing: np.ndarray, *, symmetric: bool) -> dict[str, np.ndarray]:
    """Shoulder pitch swing (symmetric or antiphase) plus slow per-joint variation of the arms and waist."""
    default = t1.default_joint_pos()
    arms = {}
    for side, sign in (("Left", 1.0), ("Right", 1.0 if symmetric else -1.0)):
        arms[f"{side}_Shoulder_Pitch"] = default[f"{side}_Shoulder_Pitch"] + sign * swing + noise(var.arm)
        for joint in ("Shoulder_Roll", "Elbow_Pitch", "Elbow_Yaw"):
            arms[f"{side}_{joint}"] = default[f"{side}_{joint}"] + noise(0.5 * var.arm)
    arms["Waist"] = default["Waist"] + noise(0.3 * var.arm)
    for name, values in arms.items():
        joint = t1.JOINTS[t1.JOINT_NAMES.index(name)]
        margin = 0.1 * (joint.upper - joint.lower)  # stay inside the soft limits (0.9 of the range)
        arms[name] = np.clip(values, joint.lower + margin, joint.upper - margin)
    return arms


@dataclass(kw_only=True)
class PushSessionParams:
    """Push Glide along a speed profile (defaults: the constant-speed ``PushGlideParams`` extended to 0-2 m/s)."""

    profile: SpeedProfile
    variation: Variation = field(default_factory=Variation)
    fps: float = 60.0
    """Synthesis rate [Hz]."""
    period_table: tuple[tuple[float, float], ...] = (
        (0.0, 2.8), (0.5, 2.6), (0.8, 2.4), (1.2, 2.0), (1.6, 1.7), (2.0, 1.5))
    """(speed [m/s], full left + right cycle [s])."""
    activity_speed: float = 0.4
    """Speed at which pushes reach full size [m/s] (smoothstep from 0: standing has no push)."""
    push_fraction: float = 0.5
    """Fraction of each half cycle the pushing skate stays on the ground."""
    glide_width: float = 0.21
    """Separation of the skates at the glide position [m]."""
    push_back_max: tuple[tuple[float, float], ...] = ((0.0, 0.10), (0.8, 0.15), (2.0, 0.15))
    """(speed, largest fore-aft push [m]) (penalize_single_leg_ahead allows 0.25 m)."""
    push_back_ratio: float = 0.6
    """Cap of the push-back as a fraction of the cycle's slowest speed × push time / 1.5 (rolls forward)."""
    toe_out: tuple[tuple[float, float], ...] = ((0.0, 0.42), (1.2, 0.40), (1.6, 0.35), (2.0, 0.30))
    """(speed, pushing skate yaw at lift-off [rad]); faster pushes turn out less (ankle-roll limits)."""
    push_out_max: float = 0.095
    """Largest sideways push [m]: the grounded skate is flat, so a wider push runs into the ankle-roll soft limit."""
    lift_height: float = 0.05
    """Wheel clearance at mid swing [m] (times the activity)."""
    knee_bend: float = 1.0
    """Nominal knee flexion [rad]."""
    pitch_table: tuple[tuple[float, float], ...] = ((0.0, 0.18), (0.5, 0.30), (1.2, 0.40), (2.0, 0.45))
    """(speed, mean trunk pitch [rad])."""
    pitch_phase: float = 0.04
    """Pitch change over each push [rad] (leans in while pushing)."""
    crouch_table: tuple[tuple[float, float], ...] = ((0.0, 0.03), (0.8, 0.0), (2.0, -0.015))
    """(speed, trunk height offset from the nominal crouch [m])."""
    push_dip: float = 0.015
    """Trunk drop during each push [m] (times the activity)."""
    lateral_shift: float = 0.02
    """Trunk shift toward the gliding skate [m] (times the activity)."""
    arm_swing: tuple[tuple[float, float], ...] = ((0.0, 0.03), (0.5, 0.25), (1.2, 0.40), (2.0, 0.45))
    """(speed, antiphase shoulder-pitch swing amplitude [rad])."""
    first_side: int = 0
    """Which skate glides first (0 left, 1 right); the right pushes first when 0."""
    push_driven_speed: bool = False
    """True: the speed gains of the profile (and the glide's ``glide_decel``) come during the pushes: the root speeds
    up while a skate pushes and coasts down between pushes, averaging the profile over each cycle. False: the
    profile's smooth speed, whatever the strokes (the committed dataset; docs/motion.md, "Does a reference propel?")."""
    glide_decel: float = 0.03
    """[m/s²] With ``push_driven_speed``: the deceleration of a glide between pushes (the bearings' drag, measured
    on the simulated skater), times the activity."""


def _swing_path(p0: np.ndarray, p1: np.ndarray, m0: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Quintic from ``p0`` with tangent ``m0`` (per unit s) and zero acceleration to rest at ``p1``, [T, D].

    The push ends with zero acceleration (its cubic's ``p''(1) = 0``), so the skate leaves the ground on a
    smooth path: a cubic swing would brake the lateral motion at once and turn the velocity's heading away
    from the skate's while the wheels are still millimetres above the floor.
    """
    s = s[:, None]
    return p0 + (p1 - p0) * _min_jerk(s) + m0 * (s - 6.0 * s**3 + 8.0 * s**4 - 3.0 * s**5)


ROLLING_CLEARANCE = 0.005
"""Wheel height [m] below which a lifting skate's yaw still follows its velocity (rolling constraint)."""


def _bounded_walk(steps: np.ndarray, bound: float) -> np.ndarray:
    """Cumulative sum of ``steps`` [K] clipped to ±``bound`` at every step."""
    out = np.zeros_like(steps)
    for k, step in enumerate(steps):
        out[k] = np.clip((out[k - 1] if k else 0.0) + step, -bound, bound)
    return out


def _push_foot(p: PushSessionParams, cycles: np.ndarray, v: np.ndarray, sign: float, rng: np.random.Generator,
               var: Variation, fps: float, foot_z: float) -> tuple[np.ndarray, np.ndarray]:
    """Path-frame position [T, 3] and yaw [T] of one foot with cycle counter ``cycles`` [T] (synth.py's path).

    Cycle k: glide at ``glide[k]`` for τ < 0.5, push to ``glide[k] + (-push_back, ±dy)``, swing to ``glide[k+1]``.
    """
    index = np.floor(cycles).astype(int)
    tau = cycles - index
    first, last = index.min(), index.max()
    count = last - first + 2
    rate = np.gradient(cycles, 1.0 / fps)  # cycles per second
    v_cycle = np.array([float(v[index == k].min()) for k in range(first, last + 1)] + [0.0])  # slowest
    activities = smoothstep(v_cycle / p.activity_speed)
    # A skate can only move sideways by rolling on a yawed heading or in the air: the glide position of cycle
    # k + 1 differs from cycle k's only as much as cycle k's swing lifts.
    steps = rng.normal(0.0, var.stance_width, count) * np.concatenate([[0.0], activities[:-1]])
    glide = np.stack([rng.normal(0.0, 0.5 * var.fore_aft, count),
                      sign * (0.5 * p.glide_width + _bounded_walk(steps, var.stance_width))], axis=1)
    push_end, end_vel, lift = np.zeros((count, 2)), np.zeros((count, 2)), np.zeros(count)
    t_push_phase = 0.5 * p.push_fraction
    for k in range(first, last + 1):
        rows = index == k
        v_k = float(v_cycle[k - first])
        activity = float(activities[k - first])
        t_push = t_push_phase / float(rate[rows].max())  # [s], shortest this cycle
        scale = activity * (1.0 + rng.normal(0.0, var.amplitude))
        push_back = min(float(lookup(np.array(v_k), p.push_back_max)) * scale,
                        p.push_back_ratio * v_k * t_push / 1.5)
        lift_off_speed = v_k - 1.5 * push_back / t_push
        dy = min(np.tan(float(lookup(np.array(v_k), p.toe_out))) * lift_off_speed * t_push / 1.5,
                 p.push_out_max) * scale
        j = k - first
        push_end[j] = glide[j] + np.array([-push_back, sign * dy])
        end_vel[j] = 1.5 * (push_end[j] - glide[j])  # per unit push phase s (synth.py)
        lift[j] = p.lift_height * activity * (1.0 + rng.normal(0.0, var.amplitude))
    j = index - first
    pos = glide[j].copy()
    z = np.zeros(len(tau))
    pushing = (tau >= 0.5) & (tau < 0.5 + t_push_phase)
    s = (tau[pushing] - 0.5) / t_push_phase
    jp = j[pushing]
    pos[pushing] = _hermite(glide[jp], push_end[jp], np.zeros(2), end_vel[jp], s)
    swinging = tau >= 0.5 + t_push_phase
    t_swing_phase = 0.5 - t_push_phase
    s_swing = (tau[swinging] - 0.5 - t_push_phase) / t_swing_phase
    js = j[swinging]
    pos[swinging] = _swing_path(push_end[js], glide[js + 1], end_vel[js] * t_swing_phase / t_push_phase, s_swing)
    z[swinging] = lift[js] * np.sin(np.pi * s_swing) ** 2
    vel = np.gradient(pos, 1.0 / fps, axis=0)
    u = v + vel[:, 0]
    yaw = np.arctan2(vel[:, 1], np.maximum(u, 1e-9))  # rolling constraint; u >= 0 by the push-back cap
    yaw[np.abs(vel[:, 1]) < 1e-9] = 0.0
    lift_off_rows = np.nonzero(pushing[:-1] & swinging[1:])[0]
    lift_off_yaw = np.zeros(count)
    lift_off_yaw[j[lift_off_rows]] = yaw[lift_off_rows]
    # Near the ground (the first millimetres of the lift) the skate still rolls along its velocity; above
    # ``ROLLING_CLEARANCE`` the yaw is free and fades to 0 by touchdown.
    near = (1.0 - smoothstep(z[swinging] / ROLLING_CLEARANCE)) * smoothstep(u[swinging] / 0.1)
    yaw[swinging] = near * yaw[swinging] + (1.0 - near) * lift_off_yaw[js] * (1.0 - _min_jerk(s_swing))
    return np.concatenate([pos, (foot_z + z)[:, None]], axis=-1), yaw


def _push_driven_speed(v: np.ndarray, cycles: np.ndarray, first_offset: float, activity: np.ndarray,
                       p: PushSessionParams, dt: float) -> np.ndarray:
    """The profile's speed ``v`` [T] re-timed half-cycle by half-cycle (one push each): from the push's start to the
    next one's, the speed goes from the profile's value to the profile's value, but gains all of it, plus the
    glide's loss, while the skate pushes (a sin² bump over the push phase), and loses ``glide_decel`` × activity
    throughout. So the speed matches the profile at every push start and never drifts. Never below zero."""
    half = 2.0 * (cycles + first_offset)  # a push starts at every integer: left at τ = 0.5, right at τ = 0
    index = np.floor(half).astype(int)
    frac = half - index
    bump = np.where(frac < p.push_fraction, np.sin(np.pi * np.clip(frac / p.push_fraction, 0.0, 1.0)) ** 2, 0.0)
    drag = p.glide_decel * activity
    out = v.copy()
    starts = np.flatnonzero(np.diff(np.concatenate([[index[0] - 1], index])))
    ends = np.concatenate([starts[1:], [len(v) - 1]])  # each half-cycle runs to the next push's first frame
    for first, last in zip(starts, ends, strict=True):
        if last <= first:
            continue
        rows = slice(first, last + 1)
        weight = np.concatenate([[0.0], np.cumsum(bump[first:last])])
        weight = weight / weight[-1] if weight[-1] > 1e-9 else np.linspace(0.0, 1.0, last - first + 1)
        lost = np.concatenate([[0.0], np.cumsum(drag[first:last] * dt)])
        out[rows] = v[first] + (v[last] - v[first] + lost[-1]) * weight - lost
    return np.maximum(out, 0.0)


def synthesize_push_session(params: PushSessionParams, *, skate: SkateParams | None = None) -> MotionClip:
    """Synthesize Push Glide along ``params.profile`` with seeded variation (module docstring)."""
    p, var = params, params.variation
    skate = skate or SkateParams()
    rng = np.random.default_rng(var.seed)
    dt = 1.0 / p.fps
    time = np.arange(int(round(p.profile.duration * p.fps)) + 1) * dt
    v = p.profile.speed(time)
    noise = lambda sigma, spacing=var.spacing: smooth_noise(rng, time, spacing, sigma)  # noqa: E731
    cycles = np.cumsum(1.0 / lookup(v, p.period_table) * (1.0 + noise(var.period)) * dt) + 0.25
    activity = smoothstep(v / p.activity_speed)
    # Left glides while its cycle is in [0, 0.5); the right foot runs half a cycle later.
    offsets = (0.0, 0.5) if p.first_side == 0 else (0.5, 0.0)
    if p.push_driven_speed:
        v = _push_driven_speed(v, cycles, offsets[0], activity, p, dt)
        activity = smoothstep(v / p.activity_speed)
    path_x = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * dt)])
    foot_z = skate.wheel_radius - skate.axle_z
    feet, yaws = [], []
    for sign, offset in zip((1.0, -1.0), offsets, strict=True):
        pos, yaw = _push_foot(p, cycles + offset, v, sign, rng, var, p.fps, foot_z)
        feet.append(pos)
        yaws.append(yaw)
    feet = np.stack(feet, axis=1)
    feet[..., 0] += path_x[:, None]
    phase = 2.0 * np.pi * (cycles + offsets[0])  # left glides for sin(phase) > 0
    push_wave = 0.5 * (1.0 + np.cos(4.0 * np.pi * (cycles + offsets[0] - 0.125)))  # 1 mid push, 2 per cycle

    leans, heights, x_offsets = _geometry_table(p.knee_bend, skate)
    pitch = lookup(v, p.pitch_table) + p.pitch_phase * activity * (push_wave - 0.5) + noise(var.pitch)
    roll = -0.03 * activity * np.sin(phase) + noise(var.roll_yaw)
    trunk_yaw = 0.03 * activity * np.sin(phase) + noise(var.roll_yaw)
    height = (np.interp(pitch, leans, heights) + lookup(v, p.crouch_table) - p.push_dip * activity * push_wave
              + noise(var.height))
    trunk = np.stack([
        path_x + np.interp(pitch, leans, x_offsets) + noise(var.sway),
        p.lateral_shift * activity * np.sin(phase) + noise(var.sway),
        height,
    ], axis=-1)
    swing = lookup(v, p.arm_swing) * (1.0 + noise(var.amplitude)) * np.sin(phase)
    arms = _arm_targets(noise, var, swing, symmetric=False)
    targets = _Targets(trunk, _trunk_rotation(pitch, roll, trunk_yaw), feet, np.stack(yaws, axis=1), arms)
    q_nominal = nominal_joint_pos(p.knee_bend, float(np.mean(pitch)))
    meta = {"gait": push_glide.NAME, "profile": str(p.profile.plateaus), "seed": str(var.seed)}
    return _solve(targets, q_nominal, p.fps, "synth:push-session", meta, settings=SESSION_IK,
                  foot_weight=SESSION_FOOT_WEIGHT)


MIRROR_SIGN = {name: (1.0 if "Pitch" in name else -1.0) for name in t1.JOINT_NAMES}
"""Sign of each joint under the x-z mirror: pitch joints keep their angle, roll and yaw joints flip."""


def mirror_clip(clip: MotionClip) -> MotionClip:
    """Return the left/right mirror image of ``clip`` (reflection through the x-z plane)."""
    root_pos = clip.root_pos * np.array([1.0, -1.0, 1.0])
    quat = clip.root_quat_xyzw * np.array([-1.0, 1.0, -1.0, 1.0])  # R → S R S with S = diag(1, -1, 1)
    joint_pos = np.empty_like(clip.joint_pos)
    for k, name in enumerate(t1.JOINT_NAMES):
        other = name.replace("Left_", "#").replace("Right_", "Left_").replace("#", "Right_")
        joint_pos[:, t1.JOINT_NAMES.index(other)] = MIRROR_SIGN[name] * clip.joint_pos[:, k]
    return MotionClip(clip.fps, root_pos, quat, joint_pos, source=f"mirror({clip.source})", meta=dict(clip.meta))
