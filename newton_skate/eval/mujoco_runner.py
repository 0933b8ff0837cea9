"""MuJoCo sim2sim runner: the exported ONNX policy in plain MuJoCo, the way a deployment would run it.

Imports no Newton and no Warp. Inputs are only ``policy.onnx`` and ``policy_contract.json`` (written by
``newton_skate/amp/export.py``) plus the MJCF from ``eval/mjcf.py``. Observations are rebuilt in NumPy from
MuJoCo state following the contract:

- ``base_ang_vel``: MuJoCo's free-joint ``qvel[3:6]`` is already the angular velocity in the body (trunk) frame;
  ``qvel[0:3]`` is the trunk origin's linear velocity in the world frame (MuJoCo docs, "Floating objects").
- ``projected_gravity``: R^T (0, 0, -1) with R from ``qpos[3:7]`` (MuJoCo quaternions are wxyz).
- ``command``: (v_x, v_y, omega_z) as given; ``joint_pos`` minus the contract's ``joint_pos_reference`` (the crouch),
  ``joint_vel`` and ``last_action`` in the contract's controlled-joint order, resolved by joint name.
- history: ``history_length`` frames, oldest first, refilled with the current frame at reset.
Actions: target = offset + scale * clip(action, -clip, clip), offset = the action centre (non-finite → 0, as
the env), head joints held at
``head_targets``; the MJCF's ``<position>`` gains are checked against the contract's ``pd_gains`` at load.

Terminations mirror kernels/terminations.py (non-finite, base too low, tilt, fall-body ground contact) with the
thresholds the caller passes (the gait's ``TerminationCfg``); a terminated trial stops stepping (its samples are
outside ``Traces.alive``). Initial state: the Newton run's start states when given (``initial_states``; then both
engines start every trial identically), else the default crouch with the env's reset noise (yaw ±0.1 rad, joints
±0.05 rad, uniform) at the height that puts the lowest wheel on the ground.

Trials run one ``MjData`` each, stepped by a thread pool (``mj_step`` releases the GIL); the policy is batched over
all trials per control step.
"""

from __future__ import annotations

import json
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from newton_skate.eval.metrics import tilt_from_quat
from newton_skate.eval.trials import Traces, TrialPlan, progress

WHEEL_CONTACT_FORCE_THRESHOLD = 0.5
"""A wheel is in contact above this ground normal force [N] (as sim/simulator.py)."""
GAIN_TOLERANCE = 1e-6


@dataclass(kw_only=True)
class TerminationSpec:
    """Termination thresholds (the gait's ``TerminationCfg``; defaults are its defaults)."""

    min_base_height: float = 0.45
    """[m]"""
    max_tilt: float = 1.0
    """[rad]"""
    terminate_on_contact: bool = True
    fall_contact_bodies: tuple[str, ...] = ("Trunk", "H2", "AL3", "AR3")
    """Bodies whose ground contact ends a trial (the gait's ``TerminationCfg.fall_contact_bodies``); the other
    non-wheel bodies may touch, as in training."""


def quat_wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    """Reorder MuJoCo (w, x, y, z) quaternions ``[..., 4]`` to our xyzw."""
    return np.concatenate([q[..., 1:4], q[..., :1]], axis=-1)


def rotate_inverse(q_wxyz: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate world vectors ``[..., 3]`` into the frame of the unit wxyz quaternions ``q [..., 4]`` (R^T v)."""
    w, u = q_wxyz[..., :1], q_wxyz[..., 1:]
    t = 2.0 * np.cross(-u, v)
    return v + w * t + np.cross(-u, t)


def rotate(q_wxyz: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate body vectors ``[..., 3]`` into the world frame (R v)."""
    w, u = q_wxyz[..., :1], q_wxyz[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def contract_targets(action_cfg: dict, raw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(clipped action, PD targets) [trial, 21] of raw policy outputs under a contract's ``action`` block: a
    non-finite row acts as zero (the env does the same), target = offset (the action centre) + scale * action."""
    scale, offset, clip = np.asarray(action_cfg["scale"]), np.asarray(action_cfg["offset"]), float(action_cfg["clip"])
    finite = np.isfinite(raw).all(axis=1, keepdims=True)
    action = np.where(finite, np.clip(raw, -clip, clip), 0.0).astype(np.float32)
    return action, offset + scale * action


class ContractObservation:
    """Builds the policy input ``[trial, frame_size * history]`` from MuJoCo state, following the contract only."""

    def __init__(self, contract: dict, model, num_trials: int):
        import mujoco

        obs = contract["observation"]
        self.terms = [(name, int(size)) for name, size in obs["frame_terms"]]
        self.frame_size = int(obs["frame_size"])
        self.history_length = int(obs["history_length"])
        if sum(size for _, size in self.terms) != self.frame_size:
            raise ValueError(f"policy_contract.json: frame_terms sizes do not add up to frame_size {self.frame_size}")
        known = {"base_ang_vel", "projected_gravity", "command", "joint_pos", "joint_vel", "last_action"}
        unknown = [name for name, _ in self.terms if name not in known]
        if unknown:
            raise ValueError(f"policy_contract.json: observation term(s) {unknown} unknown to the MuJoCo runner")
        self.controlled = list(contract["joints"]["controlled"])
        missing = [n for n in self.controlled if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) < 0]
        if missing:
            raise ValueError(f"MJCF lacks the contract's joints {missing}")
        joint_ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in self.controlled]
        self.qpos_index = np.array([model.jnt_qposadr[j] for j in joint_ids])
        self.qvel_index = np.array([model.jnt_dofadr[j] for j in joint_ids])
        # version 1 contracts had no reference: their action offset was the default crouch
        self.joint_pos_reference = np.asarray(
            contract["observation"].get("joint_pos_reference", contract["action"]["offset"]), dtype=np.float64)
        self.history = np.zeros((num_trials, self.history_length, self.frame_size), dtype=np.float32)

    def frame(self, qpos: np.ndarray, qvel: np.ndarray, command: np.ndarray, last_action: np.ndarray) -> np.ndarray:
        """One frame per trial from stacked ``qpos [trial, nq]``, ``qvel [trial, nv]``, command and last action."""
        quat = qpos[:, 3:7]
        values = {
            "base_ang_vel": qvel[:, 3:6],
            "projected_gravity": rotate_inverse(quat, np.broadcast_to([0.0, 0.0, -1.0], (len(qpos), 3))),
            "command": command,
            "joint_pos": qpos[:, self.qpos_index] - self.joint_pos_reference,
            "joint_vel": qvel[:, self.qvel_index],
            "last_action": last_action,
        }
        return np.concatenate([np.asarray(values[name], dtype=np.float64).reshape(len(qpos), size)
                               for name, size in self.terms], axis=1).astype(np.float32)

    def reset(self, frame: np.ndarray) -> None:
        """Fill every history with copies of ``frame [trial, frame_size]`` (the env's reset refill)."""
        self.history[:] = frame[:, None, :]

    def push(self, frame: np.ndarray) -> None:
        """Shift every history one frame older and append ``frame`` as the newest."""
        self.history[:, :-1] = self.history[:, 1:]
        self.history[:, -1] = frame

    def observation(self) -> np.ndarray:
        """The policy input ``[trial, history * frame]``, oldest frame first."""
        return self.history.reshape(len(self.history), -1)


def load_contract(path: Path | str) -> dict:
    """Read ``policy_contract.json``; raise naming the file when it is missing or not a contract."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"policy contract {path} does not exist (train.py writes it to exported/)")
    contract = json.loads(path.read_text())
    for key in ("observation", "joints", "action", "pd_gains", "control_dt", "decimation"):
        if key not in contract:
            raise ValueError(f"{path}: not a newton-skate policy contract (missing {key!r})")
    return contract


class MujocoEngine:
    """Run ``TrialPlan``s in MuJoCo with the exported ONNX policy (one ``MjData`` per trial)."""

    name = "mujoco"

    def __init__(self, onnx_path: Path | str, contract_path: Path | str, *, wheel_model: str | None = None,
                 terminations: TerminationSpec | None = None, seed: int = 0, progress: bool = True,
                 threads: int | None = None, initial_states: dict[str, dict[str, np.ndarray]] | None = None):
        import onnxruntime

        self.contract = load_contract(contract_path)
        self.wheel_model = wheel_model or self.contract["wheel_model"]
        self.terminations = terminations or TerminationSpec()
        self.seed = seed
        self.progress = progress
        self.threads = threads or os.cpu_count() or 1
        """Worker threads stepping trials (MuJoCo releases the GIL in ``mj_step``)."""
        self.initial_states = initial_states or {}
        """Optional per-plan start states (``NewtonEngine.initial_states``): the sim2sim run then starts every trial
        where the Newton run started it; plans without one draw the env's reset noise."""
        self.session = onnxruntime.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
        self.input_name = self.session.get_inputs()[0].name
        self._models: dict[float, object] = {}

    # ------------------------------------------------------------------ model

    def model(self, friction: float | None = None):
        """The MuJoCo model for a wheel friction (built once per value), gains checked against the contract."""
        import mujoco

        from newton_skate.eval.mjcf import build_mjcf

        key = -1.0 if friction is None else float(friction)
        if key not in self._models:
            model = mujoco.MjModel.from_xml_string(build_mjcf(self.wheel_model, wheel_friction=friction))
            if abs(model.opt.timestep * self.contract["decimation"] - self.contract["control_dt"]) > 1e-9:
                raise ValueError(f"MJCF timestep {model.opt.timestep} × decimation {self.contract['decimation']} "
                                 f"!= contract control_dt {self.contract['control_dt']}")
            self._check_gains(model)
            self._models[key] = model
        return self._models[key]

    def _check_gains(self, model) -> None:
        import mujoco

        for name, gains in self.contract["pd_gains"].items():
            actuator = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
            if actuator < 0:
                raise ValueError(f"MJCF has no actuator for contract joint {name!r}")
            kp, kv = model.actuator_gainprm[actuator, 0], -model.actuator_biasprm[actuator, 2]
            if abs(kp - gains["kp"]) > GAIN_TOLERANCE or abs(kv - gains["kd"]) > GAIN_TOLERANCE:
                raise ValueError(f"joint {name}: MJCF gains kp={kp}, kv={kv} differ from the contract's {gains}")

    def _tables(self, model) -> dict:
        import mujoco

        from newton_skate.robot.skate import wheel_names

        def body(name):
            return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)

        wheels = [body(n) for n in (*wheel_names("Left"), *wheel_names("Right"))]
        geom_wheel = np.full(model.ngeom, -1)
        for k, b in enumerate(wheels):
            geom_wheel[model.geom_bodyid == b] = k
        fall_bodies = [body(n) for n in self.terminations.fall_contact_bodies]
        if min(fall_bodies, default=0) < 0:
            missing = [n for n, b in zip(self.terminations.fall_contact_bodies, fall_bodies, strict=True) if b < 0]
            raise ValueError(f"fall-contact bodies {missing} are not bodies of the MuJoCo model")
        geom_fall = np.isin(model.geom_bodyid, fall_bodies)
        actuator = lambda n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n)  # noqa: E731
        return {
            "ground": mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "ground"),
            "geom_wheel": geom_wheel,
            "geom_fall": geom_fall,
            "wheel_bodies": np.array(wheels),
            "feet": np.array([body("left_foot_link"), body("right_foot_link")]),
            "controlled_actuators": np.array([actuator(n) for n in self.contract["joints"]["controlled"]]),
            "head_actuators": np.array([actuator(n) for n in self.contract["joints"]["held_at_default"]]),
        }

    def initial_state(self, model, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """(qpos, qvel) of the default crouch with the env's reset noise, lowest wheel on the ground."""
        import mujoco

        from newton_skate.robot.skate import SkateParams

        data = mujoco.MjData(model)
        all_joints = self.contract["joints"]["all"]
        crouch = self.contract["observation"].get("joint_pos_reference", self.contract["action"]["offset"])
        defaults = dict(zip(self.contract["joints"]["controlled"], crouch, strict=True))
        defaults |= dict(zip(self.contract["joints"]["held_at_default"], self.contract["action"]["head_targets"],
                             strict=True))
        qpos = model.qpos0.copy()
        noise = (rng.random(len(all_joints)) - 0.5) * 0.1
        for name, dq in zip(all_joints, noise, strict=True):
            qpos[model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)]] = defaults[name] + dq
        yaw = (rng.random() - 0.5) * 0.2
        qpos[3:7] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
        qpos[:3] = 0.0
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        tables = self._tables(model)
        lowest = data.xpos[tables["wheel_bodies"], 2].min()
        qpos[2] = -(lowest - SkateParams().wheel_radius)
        return qpos, np.zeros(model.nv)

    def given_state(self, model, given: dict[str, np.ndarray], trial: int) -> np.ndarray:
        """qpos of ``trial`` from a start-state table (root pose xyzw, joints in the contract's ``all`` order)."""
        import mujoco

        qpos = model.qpos0.copy()
        qpos[:3] = given["root_pos"][trial]
        x, y, z, w = given["root_quat"][trial]
        qpos[3:7] = (w, x, y, z)
        for k, name in enumerate(self.contract["joints"]["all"]):
            joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            qpos[model.jnt_qposadr[joint]] = given["joint_pos"][trial, k]
        return qpos

    # ------------------------------------------------------------------ run

    def _contacts(self, model, data, tables) -> tuple[np.ndarray, bool]:
        """Per-wheel ground normal force [8] and whether a fall-contact body's geom touches the ground."""
        import mujoco

        force = np.zeros(8)
        other = False
        f6 = np.zeros(6)
        for i in range(data.ncon):
            c = data.contact[i]
            if tables["ground"] not in (c.geom1, c.geom2):
                continue
            geom = c.geom2 if c.geom1 == tables["ground"] else c.geom1
            wheel = tables["geom_wheel"][geom]
            if wheel < 0:
                other = other or bool(tables["geom_fall"][geom])
                continue
            mujoco.mj_contactForce(model, data, i, f6)
            force[wheel] += f6[0]
        return force, other

    def run(self, plan: TrialPlan) -> Traces:
        """Execute ``plan``: one ``MjData`` per trial, ONNX policy batched over trials."""
        import mujoco

        n = plan.num_trials
        dt = float(self.contract["control_dt"])
        decimation = int(self.contract["decimation"])
        steps = int(round(plan.duration / dt))
        commands = plan.commands_at(np.arange(steps + 1) * dt).astype(np.float32)
        friction = plan.friction if plan.friction is not None else [None] * n
        models = [self.model(mu) for mu in friction]
        datas = [mujoco.MjData(m) for m in models]
        tables = self._tables(models[0])  # names → ids are the same in every friction variant
        rng = np.random.default_rng(self.seed)
        given = self.initial_states.get(plan.name)
        if given is not None and len(given["root_pos"]) != n:
            raise ValueError(f"initial states for {plan.name} have {len(given['root_pos'])} trials, the plan {n}")
        for i, (m, d) in enumerate(zip(models, datas, strict=True)):
            d.qpos[:], d.qvel[:] = self.initial_state(m, rng)
            if given is not None:
                d.qpos[:] = self.given_state(m, given, i)
            mujoco.mj_forward(m, d)
        action_cfg = self.contract["action"]
        scale, head = np.asarray(action_cfg["scale"]), np.asarray(action_cfg["head_targets"])
        builder = ContractObservation(self.contract, models[0], n)
        last_action = np.zeros((n, len(scale)), dtype=np.float32)
        builder.reset(builder.frame(self._stack(datas, "qpos"), self._stack(datas, "qvel"), commands[:, 0],
                                    last_action))
        kicks = {int(round(t / dt)): delta for t, delta in plan.kicks}
        rec = {k: np.zeros((n, steps) + shape, dtype=np.float32) for k, shape in
               (("root_pos", (3,)), ("root_quat", (4,)), ("root_lin_vel", (3,)), ("root_ang_vel", (3,)),
                ("foot_pos", (2, 3)), ("wheel_contact", (8,)))}
        first = np.full(n, -1, dtype=np.int64)
        reason = np.zeros(n, dtype=np.int64)
        spec = self.terminations
        pool = ThreadPoolExecutor(max_workers=self.threads)
        for step in progress(range(steps), desc=f"{plan.name} ({n} trials, mujoco)", enabled=self.progress):
            if step in kicks:
                for i, d in enumerate(datas):
                    d.qvel[:3] += kicks[step][i]
            (raw,) = self.session.run(None, {self.input_name: builder.observation()})
            action, targets = contract_targets(action_cfg, raw)

            def advance(i: int, step: int = step, targets: np.ndarray = targets) -> None:
                m, d = models[i], datas[i]
                d.ctrl[tables["controlled_actuators"]] = targets[i]
                d.ctrl[tables["head_actuators"]] = head
                for _ in range(decimation):
                    mujoco.mj_step(m, d)  # releases the GIL: trials step in parallel threads
                force, other = self._contacts(m, d, tables)
                rec["wheel_contact"][i, step] = force > WHEEL_CONTACT_FORCE_THRESHOLD
                code = self._termination(d, other, spec)
                if code:
                    first[i], reason[i] = step, code

            list(pool.map(advance, np.flatnonzero(first < 0)))
            qpos, qvel = self._stack(datas, "qpos"), self._stack(datas, "qvel")
            rec["root_pos"][:, step] = qpos[:, :3]
            rec["root_quat"][:, step] = quat_wxyz_to_xyzw(qpos[:, 3:7])
            rec["root_lin_vel"][:, step] = qvel[:, :3]
            rec["root_ang_vel"][:, step] = rotate(qpos[:, 3:7], qvel[:, 3:6])
            rec["foot_pos"][:, step] = np.stack([d.xpos[tables["feet"]] for d in datas])
            last_action = action
            builder.push(builder.frame(qpos, qvel, commands[:, step + 1], last_action))
        pool.shutdown()
        return Traces(dt=dt, command=commands[:, 1:], first_termination=first, termination_reason=reason, **rec)

    @staticmethod
    def _stack(datas, field: str) -> np.ndarray:
        return np.stack([getattr(d, field) for d in datas])

    @staticmethod
    def _termination(data, nonwheel_contact: bool, spec: TerminationSpec) -> int:
        """Reason code of kernels/terminations.py (1 non-finite, 2 too low, 3 tilt, 4 contact), 0 if none."""
        if not (np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()):
            return 1
        if data.qpos[2] < spec.min_base_height:
            return 2
        if tilt_from_quat(quat_wxyz_to_xyzw(data.qpos[3:7])) > spec.max_tilt:
            return 3
        if nonwheel_contact and spec.terminate_on_contact:
            return 4
        return 0
