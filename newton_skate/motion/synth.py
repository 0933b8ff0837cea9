"""Procedural reference motions for the two gaits (the paper's mocap, Sec. III-C, is not public).

Both gaits are written as foot and trunk targets in a *path frame* that moves forward at the set speed
(x forward, y left, origin on the centre line), then solved by whole-body IK (``ik.py``) on the T1.

Rolling constraint: a skate on the ground can only roll along its heading, so the synthesizer does not pick
the yaw of a grounded skate freely: it is the direction of that foot's world velocity,
``yaw = atan2(ẏ_w, ẋ_w)``. This is what makes Pump Glide's feet trace the hourglass (toes out while the feet
open, in while they close) and what turns the pushing skate out in Push Glide.

- Pump Glide ("hourglass"/swizzle): both skates stay on the ground; the lateral separation oscillates
  between ``stance_width_min`` and ``stance_width_max`` with ``period``; the trunk is centred, steady and
  sinks slightly (``pelvis_bob``) as the feet open; the arms hold the crouch pose with a small symmetric sway.
- Push Glide: one leg glides straight under the body while the other pushes sideways-backwards (double
  support, ``push_fraction`` of each half cycle), lifts and swings back forward (single support); sides
  alternate every half ``period``. The trunk leans forward, shifts over the gliding skate and the arms swing
  in antiphase. ``toe_out`` is the pushing skate's yaw at lift-off; the lateral push distance follows from it.

Choices where the paper is silent: a quasi-static balance (the trunk's fore-aft offset puts the nominal
pose's COM over the axle row), flat skates (all four wheels touch when grounded), cubic Hermite foot paths.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from newton_skate.motion.clip import MotionClip
from newton_skate.motion.ik import IKSettings, PoseTask, solve_ik
from newton_skate.motion.kinematics import center_of_mass, forward_kinematics
from newton_skate.robot import t1
from newton_skate.robot.skate import SkateParams
from newton_skate.tasks import pump_glide, push_glide


@dataclass(kw_only=True)
class PumpGlideParams:
    """Pump Glide synthesis parameters (human-like defaults scaled to the 1.2 m T1)."""

    duration: float = 16.0
    """Clip length [s]."""
    fps: float = 60.0
    """Synthesis rate [Hz] (processing resamples to 50 Hz)."""
    speed: float = 0.5
    """Forward speed [m/s] (the task commands 0.2-0.7 m/s)."""
    period: float = 1.6
    """One open-close cycle [s]."""
    stance_width_min: float = 0.22
    """Foot-centre separation when closed [m] (the task's feet_too_near starts at 0.15 m)."""
    stance_width_max: float = 0.40
    """Foot-centre separation when open [m] (feet_too_far starts at 0.45 m)."""
    knee_bend: float = 0.8
    """Nominal knee flexion [rad]."""
    torso_lean: float = 0.1
    """Trunk pitch forward [rad] (inside body_pitch_penalty's 0.1 rad dead band)."""
    pelvis_bob: float = 0.02
    """Extra trunk drop when the feet are widest [m]."""
    arm_swing: float = 0.05
    """Symmetric shoulder-pitch sway amplitude [rad] (both arms in phase)."""


@dataclass(kw_only=True)
class PushGlideParams:
    """Push Glide synthesis parameters."""

    duration: float = 20.0
    """Clip length [s]."""
    fps: float = 60.0
    """Synthesis rate [Hz]."""
    speed: float = 1.2
    """Forward speed [m/s]."""
    period: float = 2.0
    """Full cycle (left push + right push) [s]."""
    push_fraction: float = 0.5
    """Fraction of each half cycle the pushing skate stays on the ground (double support)."""
    glide_width: float = 0.2
    """Lateral separation of the feet at the glide position [m]."""
    push_back: float = 0.15
    """How far the pushing foot moves backwards relative to the body [m] (fore-aft leg offset)."""
    toe_out: float = 0.4
    """Pushing skate's yaw at lift-off [rad]."""
    lift_height: float = 0.05
    """Wheel clearance at mid swing [m]."""
    knee_bend: float = 1.0
    """Nominal knee flexion [rad] (deeper crouch than Pump Glide)."""
    torso_lean: float = 0.4
    """Trunk pitch forward [rad]."""
    lateral_shift: float = 0.03
    """Trunk shift toward the gliding skate [m]."""
    arm_swing: float = 0.4
    """Antiphase shoulder-pitch swing amplitude [rad]."""


@dataclass
class _Targets:
    trunk_pos: np.ndarray  # [T, 3]
    trunk_rot: np.ndarray  # [T, 3, 3]
    foot_pos: np.ndarray  # [T, 2, 3] left, right
    foot_yaw: np.ndarray  # [T, 2]
    arm_joints: dict[str, np.ndarray]  # joint name -> [T]


def nominal_joint_pos(knee_bend: float, torso_lean: float) -> np.ndarray:
    """Crouch with soles level under a trunk pitched by ``torso_lean``; the arms of ``t1.default_joint_pos``, [23]."""
    pose = t1.default_joint_pos()
    for side in ("Left", "Right"):
        pose[f"{side}_Hip_Pitch"] = -0.5 * knee_bend - torso_lean
        pose[f"{side}_Knee_Pitch"] = knee_bend
        pose[f"{side}_Ankle_Pitch"] = -0.5 * knee_bend  # trunk + hip + knee + ankle pitch = 0
    return np.array([pose[n] for n in t1.JOINT_NAMES])


def _nominal_geometry(q_nominal: np.ndarray, torso_lean: float, skate: SkateParams) -> tuple[float, float]:
    """Return (trunk height above flat wheels [m], trunk x offset that puts the COM over the axle row [m])."""
    quat = Rotation.from_euler("y", torso_lean).as_quat()[None]
    state = forward_kinematics(np.zeros((1, 3)), quat, q_nominal[None], skate=skate)
    height = -float(state.wheel_lowest[0, :, 2].min())
    axle_row_x = float(state.wheel_centers[0, :, 0].mean())
    foot_x = 0.5 * float(state.link("left_foot_link")[0][0, 0] + state.link("right_foot_link")[0][0, 0])
    # Path-frame feet sit at x = 0: trunk offset = -(foot x), then shift so COM x = axle-row x.
    return height, -foot_x + (axle_row_x - float(center_of_mass(state)[0, 0]))


def _ground_yaw(pos: np.ndarray, speed: float, fps: float) -> np.ndarray:
    """Rolling-constraint yaw from path-frame foot positions [T, 3]: heading of the world velocity [rad]."""
    vel = np.gradient(pos, 1.0 / fps, axis=0)
    return np.arctan2(vel[:, 1], speed + vel[:, 0])


def _path_origin(time: np.ndarray, speed: float) -> np.ndarray:
    """World position of the path frame's origin [m], shape [T, 3]."""
    return np.stack([speed * time, np.zeros_like(time), np.zeros_like(time)], axis=-1)


def _hermite(p0: np.ndarray, p1: np.ndarray, m0: np.ndarray, m1: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Cubic Hermite with tangents per unit s; points [..., D], s [T] → [T, D]."""
    s = s[:, None]
    return ((2 * s**3 - 3 * s**2 + 1) * p0 + (s**3 - 2 * s**2 + s) * m0
            + (-2 * s**3 + 3 * s**2) * p1 + (s**3 - s**2) * m1)


def _min_jerk(s: np.ndarray) -> np.ndarray:
    """10s³ - 15s⁴ + 6s⁵: 0→1 with zero velocity and acceleration at both ends."""
    return s**3 * (10.0 - 15.0 * s + 6.0 * s * s)


def _pump_targets(p: PumpGlideParams, time: np.ndarray, foot_z: float, height: float, x_off: float) -> _Targets:
    phase = 2.0 * np.pi * time / p.period
    mid, amp = 0.5 * (p.stance_width_max + p.stance_width_min), 0.5 * (p.stance_width_max - p.stance_width_min)
    width = mid - amp * np.cos(phase)  # closed at t = 0
    zeros = np.zeros_like(time)
    left = np.stack([zeros, 0.5 * width, np.full_like(time, foot_z)], axis=-1)
    right = left * np.array([1.0, -1.0, 1.0])
    yaw_left = _ground_yaw(left, p.speed, p.fps)
    trunk = np.stack([p.speed * time + x_off, zeros, height - p.pelvis_bob * 0.5 * (1.0 - np.cos(phase))], axis=-1)
    trunk_rot = np.repeat(Rotation.from_euler("y", p.torso_lean).as_matrix()[None], len(time), axis=0)
    sway = p.arm_swing * np.sin(phase)
    default = t1.default_joint_pos()
    arms = {f"{s}_Shoulder_Pitch": default[f"{s}_Shoulder_Pitch"] + sway for s in ("Left", "Right")}
    feet = np.stack([left, right], axis=1) + _path_origin(time, p.speed)[:, None]
    return _Targets(trunk, trunk_rot, feet, np.stack([yaw_left, -yaw_left], axis=1), arms)


def _push_foot_path(p: PushGlideParams, tau: np.ndarray, sign: float, foot_z: float) -> tuple[np.ndarray, np.ndarray]:
    """Path-frame position [T, 3] and yaw [T] of one foot at cycle time ``tau`` ∈ [0, period).

    The cycle is glide (first half), push (ground), swing (air). Grounded yaw follows the rolling constraint;
    in the air the lift-off yaw (= ±toe_out by construction of the push) fades to 0 by touchdown (min-jerk).
    """
    half = 0.5 * p.period
    t_push, t_swing = p.push_fraction * half, (1.0 - p.push_fraction) * half
    # Lateral push from the lift-off yaw: tan(toe_out) = ẏ / (v + ẋ) with end velocities 1.5 Δ / t_push.
    lift_off_speed = p.speed - 1.5 * p.push_back / t_push  # forward world speed of the skate at lift-off
    if lift_off_speed <= 0.0:
        raise ValueError(f"push_back {p.push_back} m in {t_push:.2f} s is too fast for speed {p.speed} m/s: the "
                         "pushing skate would roll backwards; lower push_back or raise speed/period")
    dy = np.tan(p.toe_out) * lift_off_speed * t_push / 1.5
    glide = np.array([0.0, sign * 0.5 * p.glide_width])
    push_end = glide + np.array([-p.push_back, sign * dy])
    end_velocity = 1.5 * (push_end - glide) / t_push
    pos = np.repeat(glide[None], len(tau), axis=0)
    lift = np.zeros_like(tau)
    pushing = (tau >= half) & (tau < half + t_push)
    s = (tau[pushing] - half) / t_push
    pos[pushing] = _hermite(glide, push_end, np.zeros(2), end_velocity * t_push, s)
    swinging = tau >= half + t_push
    s_swing = (tau[swinging] - half - t_push) / t_swing
    pos[swinging] = _hermite(push_end, glide, end_velocity * t_swing, np.zeros(2), s_swing)
    lift[swinging] = p.lift_height * np.sin(np.pi * s_swing) ** 2
    pos3 = np.concatenate([pos, (foot_z + lift)[:, None]], axis=-1)
    yaw = _ground_yaw(pos3, p.speed, p.fps)
    yaw[swinging] = sign * p.toe_out * (1.0 - _min_jerk(s_swing))
    return pos3, yaw


def _push_targets(p: PushGlideParams, time: np.ndarray, foot_z: float, height: float, x_off: float) -> _Targets:
    # Left glides during the first half cycle, right during the second.
    feet, yaws = [], []
    for sign, offset in ((1.0, 0.0), (-1.0, 0.5 * p.period)):
        tau = np.mod(time + offset, p.period)
        pos, yaw = _push_foot_path(p, tau, sign, foot_z)
        feet.append(pos)
        yaws.append(yaw)
    phase = 2.0 * np.pi * time / p.period
    trunk = np.stack([p.speed * time + x_off, p.lateral_shift * np.sin(phase), np.full_like(time, height)], axis=-1)
    trunk_rot = np.repeat(Rotation.from_euler("y", p.torso_lean).as_matrix()[None], len(time), axis=0)
    default = t1.default_joint_pos()
    arms = {
        "Left_Shoulder_Pitch": default["Left_Shoulder_Pitch"] + p.arm_swing * np.sin(phase),
        "Right_Shoulder_Pitch": default["Right_Shoulder_Pitch"] - p.arm_swing * np.sin(phase),
    }
    feet_world = np.stack(feet, axis=1) + _path_origin(time, p.speed)[:, None]
    return _Targets(trunk, trunk_rot, feet_world, np.stack(yaws, axis=1), arms)


def _solve(targets: _Targets, q_nominal: np.ndarray, fps: float, source: str, meta: dict[str, str], *,
           settings: IKSettings | None = None, foot_weight: float = 1.0) -> MotionClip:
    """Solve the targets by IK; ``foot_weight`` > 1 lets the trunk, not the skates, give way when they conflict."""
    num = targets.trunk_pos.shape[0]
    q = np.repeat(q_nominal[None], num, axis=0)
    for name, values in targets.arm_joints.items():
        q[:, t1.JOINT_NAMES.index(name)] = values
    tasks = [PoseTask("Trunk", targets.trunk_pos, targets.trunk_rot, position_weight=1.0, rotation_weight=1.0)]
    for k, foot in enumerate(t1.FOOT_LINKS):
        rot = Rotation.from_euler("z", targets.foot_yaw[:, k, None]).as_matrix()
        tasks.append(PoseTask(foot, targets.foot_pos[:, k], rot, position_weight=foot_weight,
                              rotation_weight=0.3 * foot_weight))
    result = solve_ik(tasks, targets.trunk_pos, Rotation.from_matrix(targets.trunk_rot).as_quat(), q,
                      settings=settings or IKSettings())
    meta = {**meta, "ik_max_position_error_m": f"{result.max_position_error:.2e}",
            "ik_max_rotation_error_rad": f"{result.max_rotation_error:.2e}"}
    return MotionClip(fps, result.root_pos, result.root_quat_xyzw, result.joint_pos, source=source, meta=meta)


def synthesize_pump_glide(params: PumpGlideParams | None = None, *, skate: SkateParams | None = None) -> MotionClip:
    """Synthesize a Pump Glide clip (module docstring)."""
    p = params or PumpGlideParams()
    skate = skate or SkateParams()
    q_nominal = nominal_joint_pos(p.knee_bend, p.torso_lean)
    height, x_off = _nominal_geometry(q_nominal, p.torso_lean, skate)
    time = np.arange(int(round(p.duration * p.fps)) + 1) / p.fps
    foot_z = skate.wheel_radius - skate.axle_z  # foot-link height with flat skates on the ground
    targets = _pump_targets(p, time, foot_z, height, x_off)
    meta = {"gait": pump_glide.NAME, **{k: str(v) for k, v in dataclasses.asdict(p).items()}}
    return _solve(targets, q_nominal, p.fps, "synth:pump", meta)


def synthesize_push_glide(params: PushGlideParams | None = None, *, skate: SkateParams | None = None) -> MotionClip:
    """Synthesize a Push Glide clip (module docstring)."""
    p = params or PushGlideParams()
    skate = skate or SkateParams()
    q_nominal = nominal_joint_pos(p.knee_bend, p.torso_lean)
    height, x_off = _nominal_geometry(q_nominal, p.torso_lean, skate)
    time = np.arange(int(round(p.duration * p.fps)) + 1) / p.fps
    foot_z = skate.wheel_radius - skate.axle_z
    targets = _push_targets(p, time, foot_z, height, x_off)
    meta = {"gait": push_glide.NAME, **{k: str(v) for k, v in dataclasses.asdict(p).items()}}
    return _solve(targets, q_nominal, p.fps, "synth:push", meta)


SYNTHESIZERS = {pump_glide.NAME: synthesize_pump_glide, push_glide.NAME: synthesize_push_glide}
"""Gait key → synthesizer (code, not configuration: tests/tasks/test_registry.py checks the keys are exactly
``newton_skate.tasks.GAITS``'s)."""
