"""The MuJoCo runner's observation equals the env's for the same state (the contract, checked as a deployment)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import torch
import warp as wp

from newton_skate.env.contract import policy_contract
from newton_skate.env.skate_env import SkateEnv
from newton_skate.eval.mjcf import build_mjcf
from newton_skate.eval.mujoco_runner import ContractObservation, rotate_inverse
from newton_skate.robot import t1
from newton_skate.tasks import GAITS

COMMAND = (0.3, 0.05, -0.1)


def _copy_newton_state_to_mujoco(env, model) -> tuple[np.ndarray, np.ndarray]:
    """qpos/qvel of world 0 of the env, mapping joints by name and the free joint's frames MuJoCo's way."""
    s = env.sim.buffers
    qpos, qvel = model.qpos0.copy(), np.zeros(model.nv)
    quat_xyzw = s.root_quat_w.numpy()[0].astype(np.float64)
    quat_wxyz = np.concatenate([quat_xyzw[3:], quat_xyzw[:3]])
    qpos[:3] = s.root_pos_w.numpy()[0]
    qpos[3:7] = quat_wxyz
    qvel[:3] = s.root_lin_vel_w.numpy()[0]  # world frame, trunk origin
    qvel[3:6] = rotate_inverse(quat_wxyz, s.root_ang_vel_w.numpy()[0].astype(np.float64))  # body frame
    joint_pos, joint_vel = s.joint_pos.numpy()[0], s.joint_vel.numpy()[0]
    for k, name in enumerate(t1.JOINT_NAMES):
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        qpos[model.jnt_qposadr[j]] = joint_pos[k]
        qvel[model.jnt_dofadr[j]] = joint_vel[k]
    return qpos[None], qvel[None]


def test_mujoco_observation_equals_env_observation():
    env = SkateEnv(GAITS["pump"](evaluation=True), num_envs=1, wheel_model="slices:9", device="cpu", seed=3)
    env.set_command(COMMAND)
    contract = policy_contract(env)
    model = mujoco.MjModel.from_xml_string(build_mjcf("slices:9"))
    builder = ContractObservation(contract, model, num_trials=1)
    generator = torch.Generator().manual_seed(0)
    command = np.array([COMMAND], dtype=np.float32)
    steps = contract["observation"]["history_length"] + 2
    for step in range(steps):
        actions = 0.6 * (2.0 * torch.rand((1, env.num_actions), generator=generator) - 1.0)
        obs, _, done, _ = env.step(actions)
        assert not bool(done[0]), "world 0 fell during the short random rollout; pick another seed"
        qpos, qvel = _copy_newton_state_to_mujoco(env, model)
        last_action = wp.to_torch(env.buf.actions).numpy()
        frame = builder.frame(qpos, qvel, command, last_action)
        newest = obs["policy"].numpy()[:, -contract["observation"]["frame_size"]:]
        np.testing.assert_allclose(frame, newest, atol=1e-4, err_msg=f"policy frame differs at step {step}")
        if step == 0:
            builder.reset(frame)
        else:
            builder.push(frame)
    # the whole history (oldest first) once every frame came from a step with the fixed command
    np.testing.assert_allclose(builder.observation(), obs["policy"].numpy(), atol=1e-4)


def test_mujoco_trials_end_only_on_fall_body_contacts():
    """As in training: a shin or foot box touching the floor does not end a trial, the trunk does."""
    from newton_skate.eval.mujoco_runner import MujocoEngine, TerminationSpec

    engine = MujocoEngine.__new__(MujocoEngine)  # only the contact tables: no policy needed
    engine.contract = {"joints": {"controlled": list(t1.CONTROLLED_JOINTS), "held_at_default": list(t1.HEAD_JOINTS)}}
    engine.terminations = TerminationSpec()
    model = mujoco.MjModel.from_xml_string(build_mjcf("slices:1"))
    tables = engine._tables(model)
    body_of = lambda g: mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.geom_bodyid[g])  # noqa: E731
    fall = {body_of(g) for g in np.flatnonzero(tables["geom_fall"])}
    assert fall and fall <= set(TerminationSpec().fall_contact_bodies)
    assert not any(tables["geom_fall"][g] for g in range(model.ngeom) if body_of(g).startswith("Shank"))

    data = mujoco.MjData(model)

    def lying_on_its_back(height: float) -> bool:
        data.qpos[:] = model.qpos0
        data.qpos[2] = height
        data.qpos[3:7] = (np.cos(np.pi / 4), 0.0, -np.sin(np.pi / 4), 0.0)
        mujoco.mj_forward(model, data)
        return engine._contacts(model, data, tables)[1]

    assert not lying_on_its_back(0.03)  # only the foot boxes and wheels touch (measured): no fall contact
    touching = {body_of(c.geom2 if c.geom1 == tables["ground"] else c.geom1) for c in data.contact[: data.ncon]}
    assert {"left_foot_link", "right_foot_link"} <= touching
    assert lying_on_its_back(0.0)  # the trunk and head on the floor
    assert MujocoEngine._termination(data, True, engine.terminations) in (2, 3, 4)

    with pytest.raises(ValueError, match="not bodies of the MuJoCo model"):
        engine.terminations = TerminationSpec(fall_contact_bodies=("Tail",))
        engine._tables(model)


@pytest.mark.parametrize("gait", ["pump", "push"])
def test_contract_targets_equal_the_env_targets(gait):
    """The deployment rule (contract offset = action centre) gives the env's PD targets for the same raw action;
    Push is centred on its reference pose, so a runner that used the crouch as the offset fails here."""
    from newton_skate.env.skate_env import CONTROLLED_INDEX
    from newton_skate.eval.mujoco_runner import contract_targets

    env = SkateEnv(GAITS[gait](evaluation=True), num_envs=3, device="cpu", seed=1)
    contract = policy_contract(env)
    raw = torch.tensor([[0.0] * env.num_actions, [0.7] * env.num_actions, [float("nan")] * env.num_actions])
    env.step(raw)
    env_targets = env.sim.buffers.joint_target.numpy()[:, CONTROLLED_INDEX]
    _, targets = contract_targets(contract["action"], raw.numpy())
    np.testing.assert_allclose(targets, env_targets, atol=1e-5)
    np.testing.assert_allclose(targets[0], env.action_centre[CONTROLLED_INDEX], atol=1e-6)  # zero action: centre
    np.testing.assert_allclose(targets[2], targets[0], atol=1e-6)  # non-finite acts as zero in both
    if gait == "push":
        crouch = np.asarray(contract["observation"]["joint_pos_reference"])
        assert np.abs(targets[0] - crouch).max() > 0.5  # the hip pitch centre sits 0.54 rad from the crouch
