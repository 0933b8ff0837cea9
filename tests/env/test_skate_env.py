"""The skating env: rsl-rl contract, zero-copy views, resets, domain randomization, determinism, bad input."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from newton_skate.env.skate_env import SkateEnv
from newton_skate.kernels.terminations import TerminationReason
from newton_skate.motion.dataset import MotionDataset, default_dataset_path
from newton_skate.tasks import GAITS


def make_env(gait: str = "pump", *, num_envs: int = 8, wheel_model: str = "slices:9", seed: int = 0, motion=True):
    dataset = MotionDataset(default_dataset_path(gait), device="cpu", seed=seed) if motion else None
    return SkateEnv(GAITS[gait](), num_envs=num_envs, wheel_model=wheel_model, device="cpu", seed=seed, motion=dataset)


@pytest.fixture(scope="module")
def pump_env():
    return make_env("pump")


def test_vecenv_contract_and_shapes(pump_env):
    env = pump_env
    obs = env.get_observations()
    assert obs["policy"].shape == (8, 72 * GAITS["pump"]().observations.history_length)
    assert obs["critic"].shape == (8, 101) and obs["amp"].shape == (8, 300)
    assert env.num_actions == 21 and env.max_episode_length == 600
    obs, rew, done, extras = env.step(torch.zeros(8, 21))
    assert rew.shape == (8,) and done.shape == (8,)
    assert extras["time_outs"].shape == (8,)
    assert extras["terminal_amp_obs"].shape == (8, 300)
    assert set(f"Episode_Reward/{k}" for k in env.term_keys) <= set(extras["log"])


def test_observations_are_snapshots_rewards_stay_zero_copy(pump_env):
    """rsl-rl stores the observation it acted on only after the next step: it must not change under it."""
    env, b = pump_env, pump_env.buf
    obs = env.get_observations()
    kept = {k: obs[k].clone() for k in ("policy", "critic", "amp")}
    next_obs, rew, done, extras = env.step(0.3 * torch.randn(8, 21, generator=torch.Generator().manual_seed(1)))
    for key, before in kept.items():
        torch.testing.assert_close(obs[key], before, rtol=0, atol=0, msg=f"obs[{key!r}] changed under the next step")
    assert not torch.equal(next_obs["policy"], kept["policy"])  # the step did produce new observations
    assert rew.data_ptr() == b.reward.ptr and done.data_ptr() == b.done.ptr  # consumed before the next step
    assert extras["terminal_amp_obs"].data_ptr() == b.terminal_amp_window.ptr


def test_curriculum_step_counts_env_steps_and_a_set_value_drives_the_curriculum():
    """The public training-state property the learner reads and restores (no Warp on the learner's side)."""
    env = make_env("push", num_envs=2)
    assert env.curriculum_step == 0
    env.step(torch.zeros(2, 21))
    env.step(torch.zeros(2, 21))
    assert env.curriculum_step == 2
    # a resumed step drives the scales: push's support_leg_switch_reward ramps 0.2 -> 1.0 over 5000-32000
    term = env.term_keys.index("support_leg_switch_reward")
    env.curriculum_step = 31_999
    assert int(env.buf.step_counter.numpy()[0]) == 31_999
    env.step(torch.zeros(2, 21))
    assert env.curriculum_step == 32_000
    assert float(env.curriculum_scales.numpy()[term]) == pytest.approx(0.2 + 0.8 * 26_999 / 27_000, rel=1e-5)
    for bad in (-1, 2**31, 1.5, True):
        with pytest.raises(ValueError, match="curriculum_step"):
            env.curriculum_step = bad
    assert env.curriculum_step == 32_000


def test_wrong_action_shape_is_rejected(pump_env):
    with pytest.raises(ValueError, match=r"actions must have shape \(8, 21\)"):
        pump_env.step(torch.zeros(8, 23))


def test_nonfinite_actions_reset_only_that_world(pump_env):
    env = pump_env
    actions = torch.zeros(8, 21)
    actions[3, 5] = float("nan")
    actions[5, 0] = float("inf")
    obs, rew, done, extras = env.step(actions)
    reasons = env.buf.reason.numpy()
    assert done[3] == 1 and done[5] == 1
    assert reasons[3] == TerminationReason.NON_FINITE and reasons[5] == TerminationReason.NON_FINITE
    assert float(extras["log"]["Episode_Termination/non_finite"]) > 0
    assert torch.isfinite(rew).all() and all(torch.isfinite(v).all() for v in obs.values())
    assert env.episode_length_buf[3] == 0 and env.episode_length_buf[0] > 0


@pytest.mark.slow
@pytest.mark.parametrize("gait", ["pump", "push"])
@pytest.mark.parametrize("wheel_model", ["slices:9", "sphere", "slices:1", "slices:3", "slices:15", "barrel", "mesh"])
def test_random_rollout_is_finite_and_resets(gait, wheel_model):
    env = make_env(gait, wheel_model=wheel_model)
    generator = torch.Generator().manual_seed(0)
    resets = 0
    for _ in range(200):
        obs, rew, done, extras = env.step(torch.randn(8, 21, generator=generator))
        for group in ("policy", "critic", "amp"):
            assert torch.isfinite(obs[group]).all(), group
        assert torch.isfinite(rew).all()
        resets += int(done.sum())
    assert resets > 0  # random actions make the robot fall: resets happen
    log = extras["log"]
    for key in env.term_keys:
        assert np.isfinite(float(log[f"Episode_Reward/{key}"]))
    env.sim.check_overflow()


def test_same_seed_gives_identical_rollouts():
    rollouts = []
    for _ in range(2):
        env = make_env("push", num_envs=4, seed=7)
        generator = torch.Generator().manual_seed(3)
        trace = []
        for _ in range(15):
            obs, rew, done, _ = env.step(torch.randn(4, 21, generator=generator) * 0.5)
            trace.append(torch.cat([obs["policy"], obs["critic"], rew[:, None]], dim=1).clone())
        rollouts.append(torch.stack(trace))
    torch.testing.assert_close(rollouts[0], rollouts[1], rtol=0, atol=0)


def test_domain_randomization_gives_worlds_different_friction_and_mass():
    env = make_env("pump", num_envs=4, motion=False)
    model, lay = env.sim.model, env.sim.layout
    mu = model.shape_material_mu.numpy()
    wheel_shape = int(np.flatnonzero(lay.shape_wheel >= 0)[0])
    per_world_mu = [mu[w * lay.shapes_per_world + wheel_shape] for w in range(4)]
    assert len(set(np.round(per_world_mu, 6))) == 4
    low, high = env.cfg.domain_randomization.friction
    assert all(low <= m <= high for m in per_world_mu)
    np.testing.assert_allclose(env.buf.friction.numpy(), per_world_mu, rtol=1e-6)
    mass = model.body_mass.numpy().reshape(4, lay.bodies_per_world)[:, lay.trunk_body]
    assert len(set(np.round(mass, 6))) == 4
    assert np.all(np.abs(mass / 11.7 - 1.0) <= 0.1 + 1e-6)
    # and the solver sees it: MuJoCo Warp's per-world body mass
    mj_mass = env.sim.solver.mjw_model.body_mass.numpy()
    assert mj_mass.ndim == 2 and len(set(np.round(mj_mass[:, 1:].sum(axis=1), 5))) == 4


def test_evaluation_config_is_nominal():
    env = SkateEnv(GAITS["pump"](evaluation=True), num_envs=2, device="cpu")
    mu = env.buf.friction.numpy()
    np.testing.assert_allclose(mu, env.sim.cfg.skate.friction)
    env.set_command((0.3, 0.0, 0.0))
    env.step(torch.zeros(2, 21))
    np.testing.assert_allclose(env.buf.command.numpy()[:, 0], 0.3)


def _reference_starts(gait: str, **reset) -> object:
    """A gait's training config whose every reset starts from the motion dataset (``reset``: ResetCfg fields)."""
    cfg = GAITS[gait]()
    cfg.reset.reference_fraction = 1.0
    for name, value in reset.items():
        setattr(cfg.reset, name, value)
    return cfg


def test_reference_state_initialisation_starts_from_dataset_frames():
    dataset = MotionDataset(default_dataset_path("pump"), device="cpu", seed=0)
    env = SkateEnv(_reference_starts("pump"), num_envs=4, device="cpu", seed=3, motion=dataset)
    windows = env._reference_window.numpy()
    assert np.all(windows >= 0)
    # the AMP history is the dataset window that led to the state, and the state is that window's last frame
    np.testing.assert_array_equal(env.buf.amp_obs_t.numpy(), dataset.amp_windows.numpy()[windows])
    frames = dataset.window_end.numpy()[windows]
    np.testing.assert_allclose(env.sim.buffers.root_pos_w.numpy()[:, 2], dataset.states["root_pos"].numpy()[frames, 2],
                               atol=1e-5)
    np.testing.assert_allclose(env.sim.buffers.joint_pos.numpy(), dataset.states["joint_pos"].numpy()[frames],
                               atol=1e-5)


def _heading_speed(quat_xyzw: np.ndarray, lin_vel_w: np.ndarray) -> np.ndarray:
    x, y, z, w = quat_xyzw.T
    heading = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return lin_vel_w[:, 0] * np.cos(heading) + lin_vel_w[:, 1] * np.sin(heading)


def test_speed_matched_reference_start_agrees_with_the_command_and_its_velocities_read_back():
    dataset = MotionDataset(default_dataset_path("push"), device="cpu", seed=0)
    cfg = _reference_starts("push", speed_tolerance=0.05, command_from_start=False)
    env = SkateEnv(cfg, num_envs=8, device="cpu", seed=5, motion=dataset)
    s = env.sim.buffers
    for speed in (0.0, 1.0):
        env.set_command((speed, 0.0, 0.0))
        env.reset()  # the reset draws each world's command first, then a reference frame that agrees with it
        np.testing.assert_allclose(env.buf.command.numpy()[:, 0], speed)
        frames = dataset.window_end.numpy()[env._reference_window.numpy()]
        states = {k: v.numpy()[frames] for k, v in dataset.states.items()}
        reference_speed = _heading_speed(states["root_quat_xyzw"], states["root_lin_vel_w"])
        assert np.all(np.abs(reference_speed - speed) <= cfg.reset.speed_tolerance + 1e-6), reference_speed
        # the simulator reads back the reference's root velocities (Newton's free joint wants the COM velocity)
        np.testing.assert_allclose(s.root_lin_vel_w.numpy(), states["root_lin_vel_w"], atol=1e-4)
        np.testing.assert_allclose(s.root_ang_vel_w.numpy(), states["root_ang_vel_w"], atol=1e-4)
    assert np.abs(states["root_ang_vel_w"]).max() > 0.05  # the moving frames turn: the COM term matters
    env.set_command()


def test_a_command_faster_than_the_trackable_starts_starts_from_the_fastest_of_them():
    dataset = MotionDataset(default_dataset_path("push"), device="cpu", seed=0)
    fastest = float(dataset.window_forward_speed[dataset.start_windows].max())
    cfg = _reference_starts("push", speed_tolerance=0.05, command_from_start=False, start_windows="trackable")
    env = SkateEnv(cfg, num_envs=8, device="cpu", seed=5, motion=dataset)
    env.set_command((1.0, 0.0, 0.0))
    env.reset()
    speeds = dataset.window_forward_speed.numpy()[env._reference_window.numpy()]
    env.close()
    assert set(env._reference_window.numpy().tolist()) <= set(dataset.start_windows.tolist())
    assert np.all(np.abs(speeds - fastest) <= cfg.reset.speed_tolerance + 1e-6), (speeds, fastest)


def test_shin_contact_is_penalized_and_a_trunk_contact_ends_the_episode():
    from newton_skate.sim.simulator import SimConfig
    from tests.sim.test_ground_contacts import kneeling_and_lying_worlds

    cfg = GAITS["pump"]()
    # set the height and tilt rules aside (a kneeling T1 is also too low, one on its back too tilted): the contact
    # rule alone decides here
    cfg.terminations.min_base_height, cfg.terminations.max_tilt = -1.0, 4.0
    sim_cfg = SimConfig(num_worlds=2, device="cpu", physics_dt=1e-5, decimation=1)  # keeps the reset pose
    env = SkateEnv(cfg, num_envs=2, device="cpu", sim_cfg=sim_cfg)
    kneeling_and_lying_worlds(env.sim)
    _, _, done, extras = env.step(torch.zeros(2, 21))
    k = env.term_keys.index("undesired_contacts")
    terms = env.buf.terms_out.numpy()
    assert done[0] == 0 and env.buf.reason.numpy()[0] == TerminationReason.NONE  # kneeling: penalized, goes on
    assert terms[0, k] == pytest.approx(2 * cfg.rewards.undesired_contacts * env.dt)  # two shins, this env's dt
    assert done[1] == 1 and env.buf.reason.numpy()[1] == TerminationReason.FALL_CONTACT  # on its back: a fall
    assert float(extras["log"]["Episode_Termination/fall_contact"]) > 0


@pytest.mark.parametrize("decimation", [4, 2])
def test_an_env_integrates_at_its_own_control_period(decimation):
    """Rewards, reward state and time-out use ``SimConfig.control_dt`` (physics_dt x decimation), not 0.02 s."""
    from newton_skate.sim.simulator import SimConfig

    cfg = GAITS["push"]()
    cfg.domain_randomization.enabled = False
    env = SkateEnv(cfg, num_envs=2, device="cpu", seed=2,
                   sim_cfg=SimConfig(num_worlds=2, device="cpu", decimation=decimation))
    dt = 0.005 * decimation
    assert env.dt == pytest.approx(dt)
    for _ in range(3):
        env.step(torch.zeros(2, env.num_actions))
    terms = env.buf.terms_out.numpy()
    survival = env.term_keys.index("survival")
    np.testing.assert_allclose(terms[:, survival], cfg.rewards.survival * dt, rtol=1e-6)  # a surviving step
    air = env.reward_state.air_time.numpy()
    np.testing.assert_allclose(air / dt, np.round(air / dt), atol=1e-4)  # whole steps of this env's dt
    assert np.all(air <= 3 * dt + 1e-6)
    assert env.termination_params.control_dt == pytest.approx(dt)
    env.close()
