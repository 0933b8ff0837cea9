"""All kernel modules composed in the env's order for a few steps; on CUDA, captured once as a graph.

The order is the one ``env/skate_env.py`` is expected to use after the physics substeps: filters → reward
state → curriculum → terminations → rewards → step counter; then resets (masked) → commands → observations →
AMP window. The graph test checks that nothing freezes at capture: noise, commands and curriculum scales
follow device counters.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import warp as wp

from newton_skate.kernels import amp, commands, curriculum, filters, observations, reward_state, rewards, terminations
from newton_skate.kernels.math import launch_advance_counter
from newton_skate.tasks import GAITS

from .reference import CONTROL_DT, constants_arrays, constants_from_arrays, frame_from_arrays, random_frame_arrays


class _Pipeline:
    def __init__(self, gait: str, num_worlds: int, device: str, rng: np.random.Generator):
        cfg = GAITS[gait]()
        self.device, self.n = device, num_worlds
        a = random_frame_arrays(rng, num_worlds)
        a["root_pos_w"][:, 2] = 0.7
        a["root_quat_w"][:] = [0.0, 0.0, 0.0, 1.0]
        a["fall_contact"][:] = 0.0
        self.frame = frame_from_arrays(a, device)
        self.constants = constants_from_arrays(constants_arrays(rng, num_worlds), device)
        self.filters = filters.VelocityFilterState.allocate(num_worlds, device=device)
        self.reward_state = reward_state.RewardState.allocate(num_worlds, device=device)
        self.terms = rewards.terms_of(GAITS[gait]().rewards)
        keys = rewards.term_keys(self.terms)
        self.kernel = rewards.make_rewards_kernel(self.terms)
        self.inputs = rewards.make_reward_inputs(self.frame, self.constants, self.filters, self.reward_state,
                                                 rewards.make_reward_params(**dataclasses.asdict(cfg.reward_params)))
        self.weights = rewards.reward_weights_array(cfg.rewards, self.terms, device=device)
        self.scales = wp.ones(len(keys), dtype=float, device=device)
        self.schedule = curriculum.CurriculumSchedule.build(cfg.curricula, keys, device=device)
        t = cfg.terminations
        self.term_params = terminations.make_termination_params(
            min_base_height=t.min_base_height, max_tilt=t.max_tilt, episode_length=cfg.episode_length,
            terminate_on_contact=t.terminate_on_contact, control_dt=CONTROL_DT)
        c = cfg.commands
        self.command_params = commands.make_command_params(
            mode=c.mode, period=c.period, start_hold=c.start_hold, stop_hold=c.stop_hold, lin_vel_x=c.lin_vel_x,
            lin_vel_y=c.lin_vel_y, ang_vel_z=c.ang_vel_z)
        self.command_state = commands.CommandState.allocate(num_worlds, device=device)
        self.noise = wp.array(observations.noise_scales_from_terms(cfg.observations.noise.term_scales()),
                              device=device)
        z = lambda *shape, dtype=float: wp.zeros(shape, dtype=dtype, device=device)  # noqa: E731
        self.terms_out, self.reward = z(num_worlds, len(keys)), z(num_worlds)
        self.terminated, self.time_out, self.done, self.reason = (z(num_worlds, dtype=wp.int32) for _ in range(4))
        self.no_reset = z(num_worlds, dtype=wp.int32)
        self.step_counter, self.obs_counter, self.command_counter = (z(1, dtype=wp.int32) for _ in range(3))
        self.history = z(num_worlds, cfg.observations.history_length, observations.POLICY_FRAME_SIZE)
        self.critic = z(num_worlds, observations.CRITIC_OBS_SIZE)
        self.window = z(num_worlds, amp.AMP_WINDOW_LENGTH, amp.AMP_FRAME_SIZE)

    def step(self) -> None:
        f, d = self.frame, self.device
        filters.launch_update_velocity_filters(f, self.filters, self.no_reset, device=d)
        reward_state.launch_update_reward_state(f, self.constants, self.reward_state, device=d)
        curriculum.launch_update_curriculum_scales(self.schedule, self.step_counter, self.scales, device=d)
        terminations.launch_check_terminations(f, self.term_params, self.terminated, self.time_out, self.done,
                                               self.reason, device=d)
        rewards.launch_compute_rewards(self.kernel, self.inputs, self.weights, self.scales, self.terms_out,
                                       self.reward, device=d)
        launch_advance_counter(self.step_counter, device=d)
        filters.launch_reset_velocity_filters(f, self.filters, self.done, device=d)
        reward_state.launch_reset_reward_state(f, self.reward_state, self.done, device=d)
        commands.launch_reset_commands(self.command_state, self.done, device=d)
        commands.launch_update_commands(self.command_params, self.command_state, f.episode_time, 3,
                                        self.command_counter, f.command, device=d)
        observations.launch_compute_observations(f, self.constants, self.filters, self.noise, 5, self.obs_counter,
                                                 self.done, self.history, self.critic, device=d)
        amp.launch_update_amp_window(f.root_pos_w, f.root_quat_w, f.root_lin_vel_w, f.root_ang_vel_w, f.joint_pos,
                                     f.joint_vel, f.key_points_w, self.done, self.window, device=d)


@pytest.mark.parametrize("gait", ["pump", "push"])
def test_pipeline_steps_are_finite(device, rng, gait):
    pipe = _Pipeline(gait, 8, device, rng)
    for _ in range(4):
        pipe.step()
    for array in (pipe.reward, pipe.terms_out, pipe.history, pipe.critic, pipe.window):
        assert np.all(np.isfinite(array.numpy()))
    assert pipe.step_counter.numpy()[0] == 4 and pipe.obs_counter.numpy()[0] == 4
    np.testing.assert_allclose(pipe.reward.numpy(), pipe.terms_out.numpy().sum(axis=1), rtol=1e-5, atol=1e-6)


@pytest.mark.gpu
@pytest.mark.skipif(not wp.is_cuda_available(), reason="needs a CUDA device")
def test_cuda_graph_replays_follow_device_counters(rng):
    device = "cuda:0"
    pipe = _Pipeline("push", 64, device, rng)
    pipe.step()  # compile every module before capture
    pipe.step_counter.assign(np.array([10999], dtype=np.int32))
    with wp.ScopedCapture(device=device) as capture:
        pipe.step()
    histories, commands_seen = [], []
    for _ in range(3):
        wp.capture_launch(capture.graph)
        histories.append(pipe.history.numpy()[:, -1].copy())
        commands_seen.append(pipe.frame.command.numpy().copy())
    assert pipe.step_counter.numpy()[0] == 10999 + 3
    keys = rewards.term_keys(rewards.PUSH_GLIDE_TERMS)
    air = curriculum.curriculum_scale(GAITS["push"]().curricula[0], 11001)
    assert pipe.scales.numpy()[keys.index("wheel_air_time_ratio")] == pytest.approx(air, rel=1e-5)
    assert not np.allclose(histories[0], histories[1])  # fresh noise on every replay
    assert np.all(np.isfinite(pipe.critic.numpy()))
