"""``policy_contract.json``: everything a deployment (or the MuJoCo sim2sim runner) needs to run the policy.

It is written next to the ONNX file by ``train.py`` and read by ``evaluate.py``; the checkpoint stores the
``layout_signature`` so a checkpoint from another gait or observation layout is refused on resume.
"""

from __future__ import annotations

import hashlib
import json

from newton_skate.kernels import observations
from newton_skate.robot import t1

CONTRACT_VERSION = 2
"""2: ``action.offset`` is the action centre (default + ``ActionCfg.offset``), ``observation.joint_pos_reference``
the crouch the joint_pos term is relative to (version 1 had both equal to the default crouch)."""


def policy_contract(env) -> dict:
    """Build the contract of a ``SkateEnv`` (gait, observation layout + history, joints, actions, gains, rates)."""
    cfg = env.cfg
    sim_cfg = env.sim.cfg
    defaults = t1.default_joint_pos()
    centre = dict(zip(t1.JOINT_NAMES, (float(x) for x in env.action_centre), strict=True))
    return {
        "version": CONTRACT_VERSION,
        "gait": cfg.gait,
        "wheel_model": str(env.sim.wheel_model),
        "control_dt": sim_cfg.control_dt,
        "physics_dt": sim_cfg.physics_dt,
        "decimation": sim_cfg.decimation,
        "observation": {
            "frame_terms": [[name, size] for name, size in observations.POLICY_OBS_TERMS],
            "frame_size": observations.POLICY_FRAME_SIZE,
            "history_length": cfg.observations.history_length,
            "history_order": "oldest first, newest last; refilled with the current frame at reset",
            "size": observations.POLICY_FRAME_SIZE * cfg.observations.history_length,
            "frames": {
                "base_ang_vel": "trunk angular velocity in the trunk frame [rad/s]",
                "projected_gravity": "gravity unit vector in the trunk frame",
                "command": "(v_x, v_y, omega_z) in the yaw-aligned frame [m/s, rad/s]",
                "joint_pos": "controlled joint positions minus joint_pos_reference (the default crouch) [rad]",
                "joint_vel": "controlled joint velocities [rad/s]",
                "last_action": "previous raw (clipped) action",
            },
            "velocity_filter_alpha": cfg.observations.filter_alpha,
            "joint_pos_reference": [defaults[n] for n in t1.CONTROLLED_JOINTS],
        },
        "joints": {
            "controlled": list(t1.CONTROLLED_JOINTS),
            "held_at_default": list(t1.HEAD_JOINTS),
            "all": list(t1.JOINT_NAMES),
        },
        "action": {
            "rule": "target = offset + scale * clip(action, -clip, clip); offset = the action centre, the pose a "
                    "zero action commands (the default crouch + the gait's ActionCfg.offset)",
            "scale": list(cfg.actions.action_scale),
            "offset": [centre[n] for n in t1.CONTROLLED_JOINTS],
            "clip": cfg.actions.clip,
            "head_targets": [centre[n] for n in t1.HEAD_JOINTS],
        },
        "pd_gains": {
            name: {"kp": t1.joint(name).stiffness, "kd": t1.joint(name).damping, "effort": t1.joint(name).effort}
            for name in t1.JOINT_NAMES
        },
        "commands": {
            "mode": cfg.commands.mode.name.lower(),
            "lin_vel_x": list(cfg.commands.lin_vel_x),
            "lin_vel_y": list(cfg.commands.lin_vel_y),
            "ang_vel_z": list(cfg.commands.ang_vel_z),
        },
        "layout_signature": layout_signature(env),
    }


def layout_signature(env) -> str:
    """Hash of what a policy's input/output means: gait, obs terms + history, joint order, action scales and centre."""
    cfg = env.cfg
    key = {
        "gait": cfg.gait,
        "terms": observations.POLICY_OBS_TERMS,
        "history": cfg.observations.history_length,
        "joints": t1.CONTROLLED_JOINTS,
        "scale": list(cfg.actions.action_scale),
    }
    if any(cfg.actions.offsets()):  # a centred gait; crouch-centred layouts keep their old signature
        key["offset"] = list(cfg.actions.offsets())
    return hashlib.sha256(json.dumps(key, sort_keys=True, default=list).encode()).hexdigest()[:16]
