"""The vectorized skating environment: rsl-rl 5.5 ``VecEnv`` over ``SkateSimulator`` + the task kernels.

``step(actions)`` order, and why (0 runs on the host; 1–7 are Warp launches on fixed arrays, replayed as one CUDA
graph on GPU, captured at the first step):
0. copy the actions in; every ``interval_steps`` apply the pending domain randomization of worlds that reset;
1. actions → PD targets (non-finite rows → zero action, flagged);
2. ``decimation`` physics substeps (one CUDA graph on GPU);
3. gather the 21 controlled joints; advance episode clocks;
4. filters → reward state → curriculum scales → terminations (+ non-finite actions) → rewards: all on the
   post-step state, so a world that falls this step is scored on the state that made it fall;
5. AMP window append, then a copy into the *terminal* window: AMP scores the transition that really happened,
   also for worlds about to be reset (``extras["terminal_amp_obs"]``);
6. resets of ``done`` worlds (reference-state or default init, domain randomization), re-gather;
7. commands → observations → AMP refill for reset worlds: the returned observations are those the policy
   acts on next.
Nothing in ``step`` reads device memory on the host; logging values are device tensors (rsl-rl's logger syncs).
Rewards are sanitized (non-finite → 0) and summed per episode on the device; the per-step log vector is built by
``kernels/episode.py``.

Resets (``kernels/resets.py``, drawn on the device, configured by ``cfg.reset``): a resetting world first draws
its new episode's command (``commands.launch_draw_reset_commands``); then a fraction ``reset.reference_fraction``
(0.8, the paper's) of resetting worlds start from a uniformly random frame of the gait's motion dataset at its own
speed (root pose, velocities, joints; their AMP history is prefilled with the reference window), whose speed then
becomes the first command period's v_x; a Pump reference start begins at the move phase (``reset.start_in_motion``).
The rest start from the default crouch at rest with small noise and the gait's own first command (Pump: the 2 s
standing hold). ``reset.speed_tolerance`` < inf restores speed-matched starts (docs/decisions.md). "Simulation step"
for the curricula = one call of ``step`` (all worlds share the counter).
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import newton
import numpy as np
import torch
import warp as wp
from tensordict import TensorDict

from newton_skate.env.buffers import EnvBuffers
from newton_skate.kernels import (
    actions as action_kernels,
)
from newton_skate.kernels import (
    amp,
    commands,
    curriculum,
    episode,
    filters,
    motion_log,
    observations,
    randomization,
    resets,
    reward_state,
    rewards,
    terminations,
)
from newton_skate.kernels.frame import make_robot_constants, make_robot_frame
from newton_skate.kernels.math import launch_advance_counter
from newton_skate.robot import t1
from newton_skate.sim.simulator import SimConfig, SkateSimulator
from newton_skate.tasks.common import SkateTaskCfg

try:  # rsl-rl is a learner dependency; the env only needs its interface
    from rsl_rl.env import VecEnv
except ImportError:  # pragma: no cover
    VecEnv = object

CONTROLLED_INDEX = np.array(t1.joint_indices(t1.CONTROLLED_JOINTS), dtype=np.int32)
TERMINATION_NAMES = {r.value: r.name.lower() for r in terminations.TerminationReason if r.value != 0}


class SkateEnv(VecEnv):
    """Thousands of T1-on-skates worlds for one gait, stepped at 50 Hz on one device."""

    num_actions = len(t1.CONTROLLED_JOINTS)

    def __init__(
        self,
        cfg: SkateTaskCfg,
        *,
        num_envs: int,
        wheel_model: str = "slices:9",
        device: str | None = None,
        seed: int = 0,
        motion=None,
        sim_cfg: SimConfig | None = None,
    ):
        self.cfg = cfg
        self.seed = int(seed)
        self.sim = SkateSimulator(sim_cfg or SimConfig(num_worlds=num_envs, wheel_model=wheel_model, device=device))
        if self.sim.num_worlds != num_envs:
            raise ValueError(f"sim_cfg.num_worlds={self.sim.num_worlds} differs from num_envs={num_envs}")
        self.num_envs = num_envs
        self.wp_device = self.sim.device
        self.device = "cuda:" + str(self.wp_device.ordinal) if self.wp_device.is_cuda else "cpu"
        if self.wp_device.is_cuda:
            # torch (rsl-rl, our views) and Warp must order their work on one stream: put torch on Warp's
            # stream (a captured CUDA graph needs a non-legacy stream, so not the other way round)
            torch.cuda.set_stream(
                torch.cuda.ExternalStream(wp.get_stream(self.wp_device).cuda_stream, device=self.device)
            )
        self.dt = self.sim.cfg.control_dt
        self.max_episode_length = int(math.ceil(cfg.episode_length / self.dt))
        self.motion = motion
        self.reference_init_fraction = cfg.reset.reference_fraction if motion is not None else 0.0
        """Share of resets from the motion dataset (``cfg.reset.reference_fraction``; 0 without a dataset)."""
        self._start_time = wp.zeros(num_envs, dtype=float, device=self.sim.device)
        """Per world: the episode time its reset starts the clock at (Pump reference starts: the move phase)."""
        self._solver_reset_mask = wp.zeros(num_envs + 1, dtype=wp.bool, device=self.sim.device)
        """Newton's reset mask has one extra slot (the global world) that stays false."""
        self._reference_window = wp.full(num_envs, -1, dtype=wp.int32, device=self.sim.device)
        """Per world: the dataset window it was reset from this step, or -1 (AMP history prefill)."""
        self.use_cuda_graph = self.wp_device.is_cuda and self.sim.cfg.use_cuda_graph
        """Replay the whole device part of ``step`` as one CUDA graph (captured at the first step)."""
        self._graph = None

        self.terms = rewards.terms_of(cfg.rewards)
        self.term_keys = rewards.term_keys(self.terms)
        self.buf = EnvBuffers(num_envs, len(self.term_keys), cfg.observations.history_length, self.wp_device)
        self._build_kernel_inputs()
        self._build_randomization()
        self._build_episode_log()
        self.reset()

    # ------------------------------------------------------------------ construction

    def _build_kernel_inputs(self) -> None:
        cfg, dev, b, s = self.cfg, self.wp_device, self.buf, self.sim.buffers
        scales = np.asarray(cfg.actions.action_scale, dtype=np.float32)
        if scales.shape != (self.num_actions,):
            raise ValueError(f"actions.action_scale needs {self.num_actions} values, got {scales.shape}")
        self._action_scale = wp.array(scales, dtype=float, device=dev)
        self._default_pos23 = wp.array(self.sim.default_joint_pos(), dtype=float, device=dev)
        offsets = np.asarray(cfg.actions.offsets(), dtype=np.float32)
        if offsets.shape != (self.num_actions,) or not np.all(np.isfinite(offsets)):
            raise ValueError(f"actions.offset needs {self.num_actions} finite values, got {offsets}")
        self.action_centre = self.sim.default_joint_pos().astype(np.float32)
        """[23] T1 order: the PD targets of a zero action (default crouch + ``actions.offset``; head at default)."""
        self.action_centre[CONTROLLED_INDEX] += offsets
        self._action_centre23 = wp.array(self.action_centre, dtype=float, device=dev)
        self._controlled_index = wp.array(CONTROLLED_INDEX, dtype=wp.int32, device=dev)
        defaults21 = self.sim.default_joint_pos()[CONTROLLED_INDEX]
        lower = np.array([t1.joint(n).lower for n in t1.CONTROLLED_JOINTS], dtype=np.float32)
        upper = np.array([t1.joint(n).upper for n in t1.CONTROLLED_JOINTS], dtype=np.float32)
        skate = self.sim.cfg.skate
        b.friction.fill_(skate.friction)
        b.wheel_damping.fill_(skate.wheel_damping)
        self.frame = make_robot_frame(
            root_pos_w=s.root_pos_w,
            root_quat_w=s.root_quat_w,
            root_lin_vel_w=s.root_lin_vel_w,
            root_ang_vel_w=s.root_ang_vel_w,
            joint_pos=b.joint_pos,
            joint_vel=b.joint_vel,
            joint_torque=b.joint_torque,
            wheel_vel=s.wheel_vel,
            wheel_contact=s.wheel_contact,
            wheel_normal_force=s.wheel_normal_force,
            foot_pos_w=s.foot_pos_w,
            foot_quat_w=s.foot_quat_w,
            key_points_w=s.key_points_w,
            fall_contact=s.fall_contact,
            undesired_contact=s.undesired_contact,
            actions=b.actions,
            prev_actions=b.prev_actions,
            prev_joint_vel=b.prev_joint_vel,
            command=b.command,
            episode_time=b.episode_time,
        )
        self.constants = make_robot_constants(
            default_joint_pos=wp.array(defaults21, dtype=float, device=dev),
            joint_lower=wp.array(lower, dtype=float, device=dev),
            joint_upper=wp.array(upper, dtype=float, device=dev),
            friction=b.friction,
            wheel_damping=b.wheel_damping,
            wheel_radius=skate.wheel_radius,
            wheel_inertia=skate.wheel_inertia()[1] + skate.wheel_armature,
            control_dt=self.dt,
        )
        self.filters = filters.VelocityFilterState.allocate(self.num_envs, device=dev)
        self.reward_state = reward_state.RewardState.allocate(self.num_envs, device=dev)
        self.rewards_kernel = rewards.make_rewards_kernel(self.terms)
        self.reward_inputs = rewards.make_reward_inputs(
            self.frame,
            self.constants,
            self.filters,
            self.reward_state,
            rewards.make_reward_params(**dataclasses.asdict(cfg.reward_params)),
        )
        self.reward_weight_factor = cfg.reward_weight_factor(self.dt)
        self.reward_weights = rewards.reward_weights_array(
            cfg.rewards, self.terms, device=dev, factor=self.reward_weight_factor
        )
        self.curriculum_scales = wp.ones(len(self.term_keys), dtype=float, device=dev)
        self.curriculum = curriculum.CurriculumSchedule.build(cfg.curricula, self.term_keys, device=dev)
        t = cfg.terminations
        self.sim.set_ground_contact_bodies(fall=t.fall_contact_bodies, undesired=t.undesired_contact_bodies)
        self.termination_params = terminations.make_termination_params(
            min_base_height=t.min_base_height,
            max_tilt=t.max_tilt,
            episode_length=cfg.episode_length,
            terminate_on_contact=t.terminate_on_contact,
            control_dt=self.dt,
        )
        c = cfg.commands
        self.command_params = commands.make_command_params(
            mode=c.mode,
            period=c.period,
            start_hold=c.start_hold,
            stop_hold=c.stop_hold,
            lin_vel_x=c.lin_vel_x,
            lin_vel_y=c.lin_vel_y,
            ang_vel_z=c.ang_vel_z,
        )
        self.command_state = commands.CommandState.allocate(self.num_envs, device=dev)
        noise = cfg.observations.noise
        scales = observations.noise_scales_from_terms(noise.term_scales()) if noise.enabled else None
        if scales is None:
            scales = np.zeros(observations.POLICY_FRAME_SIZE, dtype=np.float32)
        self.noise_scales = wp.array(np.asarray(scales, dtype=np.float32), dtype=float, device=dev)
        r = cfg.reset
        self.reset_params = resets.make_reset_params(
            default_height=self.sim.default_root_height(),
            yaw_range=r.yaw_range,
            joint_noise=r.joint_noise,
            reference_fraction=self.reference_init_fraction,
            wheel_radius=skate.wheel_radius,
            speed_tolerance=r.speed_tolerance,
            command_from_start=r.command_from_start,
            start_in_motion=r.start_in_motion,
        )
        self.reference_motion = resets.make_reference_motion(self.motion, dev,
                                                             trackable_only=r.start_windows == "trackable")

    def _build_randomization(self) -> None:
        model, lay, dev = self.sim.model, self.sim.layout, self.wp_device
        dr = self.cfg.domain_randomization
        self.randomize = dr.enabled
        if dr.interval_steps < 1:
            raise ValueError(f"domain_randomization.interval_steps must be >= 1, got {dr.interval_steps}")
        self._randomization_interval = dr.interval_steps
        self._randomization_pending = wp.zeros(self.num_envs, dtype=wp.int32, device=dev)
        self._steps_since_randomization = 0
        self.randomization_ranges = randomization.make_randomization_ranges(
            friction=dr.friction,
            link_mass_scale=dr.link_mass_scale,
            com_offset=dr.com_offset,
            pd_gain_scale=dr.pd_gain_scale,
            wheel_damping_scale=dr.wheel_damping_scale,
        )
        per_body = lay.bodies_per_world
        per_dof = lay.dofs_per_world
        self._nominal_mass = wp.array(model.body_mass.numpy()[:per_body], dtype=float, device=dev)
        self._nominal_inertia = wp.array(model.body_inertia.numpy()[:per_body], dtype=wp.mat33, device=dev)
        self._nominal_com = wp.array(model.body_com.numpy()[:per_body], dtype=wp.vec3, device=dev)
        self._nominal_ke = wp.array(model.joint_target_ke.numpy()[:per_dof], dtype=float, device=dev)
        self._nominal_kd = wp.array(model.joint_target_kd.numpy()[:per_dof], dtype=float, device=dev)
        self._nominal_damping = wp.array(model.joint_damping.numpy()[:per_dof], dtype=float, device=dev)
        self._body_joint_dof = wp.array(lay.body_joint_dof, dtype=wp.int32, device=dev)
        self._wheel_dof = wp.array(lay.wheel_dof, dtype=wp.int32, device=dev)
        self._wheel_shapes = wp.array(np.flatnonzero(lay.shape_wheel >= 0).astype(np.int32), dtype=wp.int32, device=dev)

    def _build_episode_log(self) -> None:
        self._log_names = self._log_keys()
        dev = self.wp_device
        num_episode_entries = len(self.term_keys) + len(TERMINATION_NAMES)
        self._log_scratch = wp.zeros(num_episode_entries + 1, dtype=float, device=dev)
        self._log_values = wp.zeros(len(self._log_names), dtype=float, device=dev)
        self._motion_log_offset = self._log_names.index(motion_log.MOTION_LOG_KEYS[0])
        self._motion_scratch = wp.zeros(motion_log.SCRATCH_SIZE, dtype=float, device=dev)
        self._forward_distance = wp.zeros(self.num_envs, dtype=float, device=dev)
        """Per world: forward distance [m] travelled since its reset (``Motion/episode_forward_distance``)."""
        self._start_class = wp.zeros(self.num_envs, dtype=wp.int32, device=dev)
        """Per world: did its episode start at rest (``Motion/rest_start_*``; ``motion_log.START_*``)."""
        self._track_term = self.term_keys.index("track_lin_vel_x_exp")
        self._track_weight = float(self.cfg.rewards.track_lin_vel_x_exp) * self.reward_weight_factor
        if self._track_weight == 0.0:
            raise ValueError("the motion log (kernels/motion_log.py) needs a nonzero track_lin_vel_x_exp weight")
        self._log_values_t = wp.to_torch(self._log_values)
        self._curriculum_terms = wp.array(
            np.array([self.term_keys.index(e.key) for e in self.cfg.curricula] or [0], dtype=np.int32),
            dtype=wp.int32,
            device=dev,
        )

    # ------------------------------------------------------------------ training state

    @property
    def curriculum_step(self) -> int:
        """The curriculum's simulation step (kernels/curriculum.py): env steps taken since training started, all
        worlds together; the learner saves it in checkpoints and sets it on a resume. Read from the device."""
        return int(self.buf.step_counter.numpy()[0])

    @curriculum_step.setter
    def curriculum_step(self, value: int) -> None:
        if isinstance(value, bool) or int(value) != value or not 0 <= int(value) < 2**31:
            raise ValueError(f"curriculum_step must be an integer in [0, 2^31), got {value!r}")
        # in place: a captured CUDA graph keeps reading the same array
        self.buf.step_counter.assign(np.array([int(value)], dtype=np.int32))

    # ------------------------------------------------------------------ VecEnv API

    @property
    def episode_length_buf(self) -> torch.Tensor:
        """Control steps since each world's reset (a torch view of the Warp counter)."""
        return self.buf.episode_steps_t

    @episode_length_buf.setter
    def episode_length_buf(self, value: torch.Tensor) -> None:
        # rsl-rl's ``init_at_random_ep_len`` assigns random lengths; keep the Warp clocks in step with them
        steps = value.to(device=self.device, dtype=torch.int32)
        self.buf.episode_steps_t.copy_(steps)
        wp.to_torch(self.buf.episode_time).copy_(steps.to(torch.float32) * self.dt)

    def get_observations(self) -> TensorDict:
        """Return a copy of the current observation groups.

        A copy, not the zero-copy views of the Warp buffers: rsl-rl keeps the observation it acted on
        (``PPO.act``) and stores it only after the next ``env.step`` (``process_env_step``), which overwrites the
        buffers. With views, every stored observation was the *next* one, so PPO's old action distribution did not
        match its own policy on the stored batch (KL 0.5 before the first gradient step), the adaptive schedule
        pinned the learning rate at its 1e-5 floor and nothing was learned (tests/env/test_skate_env.py).
        """
        b = self.buf
        return TensorDict(
            {"policy": b.policy_obs_t.clone(), "critic": b.critic_obs_t.clone(), "amp": b.amp_obs_t.clone()},
            batch_size=[self.num_envs],
            device=self.device,
        )

    def reset(self) -> TensorDict:
        """Reset every world (also called by the constructor) and return the observations."""
        self.buf.done.fill_(1)
        self._forward_distance.zero_()  # every episode starts afresh: its distance and its start class
        self._start_class.zero_()
        self._reset_done_worlds()
        if self.randomize:  # everyone gets fresh draws now
            self._apply_pending_randomization()
        self._compute_observations(self.buf.done)
        self.buf.done.zero_()
        return self.get_observations()

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        """Advance all worlds one control step (module docstring for the order)."""
        if tuple(actions.shape) != (self.num_envs, self.num_actions):
            raise ValueError(
                f"actions must have shape ({self.num_envs}, {self.num_actions}) = (num_envs, 21 controlled "
                f"joints {t1.CONTROLLED_JOINTS[0]}..{t1.CONTROLLED_JOINTS[-1]}), got {tuple(actions.shape)}"
            )
        b = self.buf
        b.raw_actions_t.copy_(actions.detach())
        if self.randomize:
            self._steps_since_randomization += 1
            if self._steps_since_randomization >= self._randomization_interval:
                self._apply_pending_randomization()
        if self.use_cuda_graph and self._graph is None:
            self._capture_step()
        if self.use_cuda_graph:
            wp.capture_launch(self._graph)
        else:
            self._advance()
        # rsl-rl's logger keeps every step's dict: hand it views of a fresh copy
        extras = {"log": dict(zip(self._log_names, self._log_values_t.clone().unbind(0), strict=True))}
        extras["time_outs"] = b.time_out_t
        extras["task_reward_unclipped"] = b.reward_unclipped_t
        extras["terminal_amp_obs"] = b.terminal_amp_obs_t
        extras["terminal_amp_env_ids"] = b.all_env_ids_t
        return self.get_observations(), b.reward_t, b.done_t, extras

    # ------------------------------------------------------------------ pieces of step

    def _capture_step(self) -> None:
        """Capture ``_advance`` as a CUDA graph; if capturing fails, say why and step without a graph.

        Capturing records launches without running them, so after a failed capture nothing has changed."""
        try:
            with wp.ScopedCapture(device=self.wp_device) as capture:
                self._advance()
        except Exception as error:  # noqa: BLE001 -- any capture failure leaves a correct (slower) eager path
            warnings.warn(
                f"CUDA graph capture of the env step failed ({type(error).__name__}: {error}); stepping without a "
                "graph (slower). Set env.use_cuda_graph = False to silence this.",
                RuntimeWarning,
                stacklevel=3,
            )
            self.use_cuda_graph = False
            return
        self._graph = capture.graph

    def _advance(self) -> None:
        """The device part of ``step``: only Warp launches on fixed arrays, so it can be one CUDA graph."""
        b, dev = self.buf, self.wp_device
        action_kernels.launch_apply_actions(
            b.raw_actions, self._action_scale, self._action_centre23, self._controlled_index, self.cfg.actions.clip,
            actions=b.actions, prev_actions=b.prev_actions, joint_target=self.sim.buffers.joint_target,
            nonfinite_action=b.nonfinite_action, device=dev,
        )
        self.sim.simulate()
        self._gather_controlled()
        action_kernels.launch_advance_episode_clock(
            self.dt, episode_time=b.episode_time, episode_steps=b.episode_steps, device=dev
        )

        filters.launch_update_velocity_filters(
            self.frame, self.filters, b.no_reset, alpha=self.cfg.observations.filter_alpha, device=dev
        )
        reward_state.launch_update_reward_state(self.frame, self.constants, self.reward_state, device=dev)
        curriculum.launch_update_curriculum_scales(self.curriculum, b.step_counter, self.curriculum_scales, device=dev)
        terminations.launch_check_terminations(
            self.frame, self.termination_params, b.terminated, b.time_out, b.done, b.reason, device=dev
        )
        action_kernels.launch_flag_nonfinite_actions(
            b.nonfinite_action, terminations.TerminationReason.NON_FINITE, terminated=b.terminated, done=b.done,
            reason=b.reason, device=dev,
        )
        rewards.launch_compute_rewards(
            self.rewards_kernel,
            self.reward_inputs,
            self.reward_weights,
            self.curriculum_scales,
            b.terms_out,
            b.reward,
            device=dev,
        )
        launch_advance_counter(b.step_counter, device=dev)
        episode.launch_finish_rewards(
            len(self.term_keys), self.cfg.only_positive_rewards, terms=b.terms_out, reward=b.reward,
            episode_sums=b.episode_sums, reward_unclipped=b.reward_unclipped, device=dev,
        )

        amp.launch_update_amp_window(*self._amp_inputs(), b.no_reset, b.amp_window, device=dev)
        wp.copy(b.terminal_amp_window, b.amp_window)

        episode.launch_episode_log(
            b.done,
            b.episode_sums,
            b.episode_time,
            b.reason,
            self.curriculum_scales,
            self._curriculum_terms,
            min_seconds=self.dt,
            num_reasons=len(TERMINATION_NAMES),
            scratch=self._log_scratch,
            log_values=self._log_values,
            num_curricula=len(self.cfg.curricula),
            device=dev,
        )
        s = self.sim.buffers
        motion_log.launch_motion_log(
            b.done, s.root_quat_w, s.root_lin_vel_w, b.command, b.terms_out, s.reset_root_quat, s.reset_root_lin_vel,
            track_term=self._track_term,
            track_weight=self._track_weight, move_threshold=self.cfg.reward_params.moving_command_threshold,
            dt=self.dt, distance=self._forward_distance, start_class=self._start_class, scratch=self._motion_scratch,
            log_values=self._log_values, offset=self._motion_log_offset, device=dev,
        )
        self._reset_done_worlds()
        self._compute_observations(b.done)

    # ------------------------------------------------------------------ pieces of step

    def _amp_inputs(self):
        s = self.sim.buffers
        b = self.buf
        return (
            s.root_pos_w,
            s.root_quat_w,
            s.root_lin_vel_w,
            s.root_ang_vel_w,
            b.joint_pos,
            b.joint_vel,
            s.key_points_w,
        )

    def _gather_controlled(self) -> None:
        b, s = self.buf, self.sim.buffers
        action_kernels.launch_gather_controlled_joints(
            s.joint_pos, s.joint_vel, s.joint_torque, self._controlled_index, controlled_pos=b.joint_pos,
            controlled_vel=b.joint_vel, controlled_torque=b.joint_torque, prev_controlled_vel=b.prev_joint_vel,
            device=self.wp_device,
        )

    def _compute_observations(self, reset_mask: wp.array) -> None:
        b, dev = self.buf, self.wp_device
        commands.launch_update_commands(
            self.command_params,
            self.command_state,
            b.episode_time,
            self.seed + 1,
            b.command_counter,
            b.command,
            device=dev,
        )
        observations.launch_compute_observations(
            self.frame,
            self.constants,
            self.filters,
            self.noise_scales,
            self.seed + 2,
            b.obs_counter,
            reset_mask,
            b.policy_history,
            b.critic_obs,
            device=dev,
        )
        amp.launch_update_amp_window(*self._amp_inputs(), reset_mask, b.amp_window, device=dev, append=False)
        # worlds started from the motion data begin with the reference window that led to their state
        resets.launch_copy_reference_windows(
            self._reference_window, self.reference_motion, amp_window=b.amp_window, device=dev
        )

    def _reset_done_worlds(self) -> None:
        """Reset the worlds flagged in ``buf.done`` (masked kernels; no host sync).

        The new episode's command is drawn first: the reference-state start is chosen to agree with it."""
        b, s, dev = self.buf, self.sim.buffers, self.wp_device
        commands.launch_draw_reset_commands(
            self.command_params, self.command_state, b.done, self.seed + 1, b.command_counter, b.command, device=dev
        )
        resets.launch_sample_reset_states(
            b.done,
            b.command,
            self.reset_params,
            self.command_params,
            self.reference_motion,
            default_joint_pos=self._default_pos23,
            seed=self.seed + 4,
            counter=b.reset_counter,
            mark_randomization=self.randomize,
            reset_mask=s.reset_mask,
            solver_reset_mask=self._solver_reset_mask,
            randomization_pending=self._randomization_pending,
            root_pos=s.reset_root_pos,
            root_quat=s.reset_root_quat,
            root_lin_vel=s.reset_root_lin_vel,
            root_ang_vel=s.reset_root_ang_vel,
            joint_pos=s.reset_joint_pos,
            joint_vel=s.reset_joint_vel,
            wheel_vel=s.reset_wheel_vel,
            reference_window=self._reference_window,
            start_time=self._start_time,
            sample=self.command_state.sample,
            device=dev,
        )
        launch_advance_counter(b.reset_counter, device=dev)
        # clear MuJoCo's per-world warm-start/actuator buffers (a diverged world must not poison its restart)
        self.sim.solver.reset(self.sim.state_0, world_mask=self._solver_reset_mask, flags=0)
        self.sim.apply_reset()
        self._gather_controlled()
        action_kernels.launch_clear_reset_worlds(
            b.done, b.joint_vel, self._start_time, self.dt, actions=b.actions, prev_actions=b.prev_actions,
            prev_controlled_vel=b.prev_joint_vel, episode_time=b.episode_time, episode_steps=b.episode_steps,
            device=dev,
        )
        episode.launch_clear_episode_sums(b.done, episode_sums=b.episode_sums, device=dev)
        filters.launch_reset_velocity_filters(self.frame, self.filters, b.done, device=dev)
        reward_state.launch_reset_reward_state(self.frame, self.reward_state, b.done, device=dev)

    def _apply_pending_randomization(self) -> None:
        """Domain randomization of the worlds that reset since the last batch (host-side: ``notify_model_changed``
        re-derives MuJoCo constants, too costly per step; see the ``interval_steps`` docstring)."""
        self._randomize(self._randomization_pending)
        self._randomization_pending.zero_()
        self._steps_since_randomization = 0

    def _randomize(self, mask: wp.array) -> None:
        model, lay, b, dev = self.sim.model, self.sim.layout, self.buf, self.wp_device
        r, seed, counter = self.randomization_ranges, self.seed + 3, b.randomization_counter
        randomization.launch_randomize_bodies(
            mask,
            r,
            seed,
            counter,
            nominal_mass=self._nominal_mass,
            nominal_inertia=self._nominal_inertia,
            nominal_com=self._nominal_com,
            trunk_body=lay.trunk_body,
            bodies_per_world=lay.bodies_per_world,
            body_mass=model.body_mass,
            body_inv_mass=model.body_inv_mass,
            body_inertia=model.body_inertia,
            body_inv_inertia=model.body_inv_inertia,
            body_com=model.body_com,
            device=dev,
        )
        randomization.launch_randomize_joints(
            mask,
            r,
            seed,
            counter,
            nominal_ke=self._nominal_ke,
            nominal_kd=self._nominal_kd,
            nominal_damping=self._nominal_damping,
            body_joint_dof=self._body_joint_dof,
            wheel_dof=self._wheel_dof,
            dofs_per_world=lay.dofs_per_world,
            joint_target_ke=model.joint_target_ke,
            joint_target_kd=model.joint_target_kd,
            joint_damping=model.joint_damping,
            world_wheel_damping=b.wheel_damping,
            device=dev,
        )
        randomization.launch_randomize_friction(
            mask,
            r,
            seed,
            counter,
            wheel_shapes=self._wheel_shapes,
            shapes_per_world=lay.shapes_per_world,
            shape_material_mu=model.shape_material_mu,
            world_friction=b.friction,
            device=dev,
        )
        launch_advance_counter(counter, device=dev)
        self.sim.notify_model_changed(
            newton.ModelFlags.BODY_INERTIAL_PROPERTIES
            | newton.ModelFlags.JOINT_DOF_PROPERTIES
            | newton.ModelFlags.SHAPE_PROPERTIES
        )

    # ------------------------------------------------------------------ logging

    def _log_keys(self) -> list[str]:
        keys = [f"Episode_Reward/{k}" for k in self.term_keys]
        keys += [f"Episode_Termination/{name}" for name in TERMINATION_NAMES.values()]
        keys += [f"Curriculum/{e.key}" for e in self.cfg.curricula]
        return keys + list(motion_log.MOTION_LOG_KEYS)

    # ------------------------------------------------------------------ evaluation helpers

    def set_command(self, command=None, *, times=None, values=None) -> None:
        """Override commands: fixed (v_x, v_y, ω_z) for all worlds or ``[W, 3]`` per world, or a piecewise-linear
        profile over episode time (``times [N]``, ``values [N, 3]``); no argument returns to the gait's sampling.

        The override is read when the observations are built, i.e. it is the command of the next step."""
        if command is not None:
            self.command_state.set_fixed_override(command)
        elif times is not None:
            self.command_state.set_profile_override(np.asarray(times), np.asarray(values))
        else:
            self.command_state.clear_override()

    def set_wheel_friction(self, friction: np.ndarray | float) -> None:
        """Set the wheel–ground friction coefficient of every world (scalar or [W]); evaluation only (host)."""
        values = np.broadcast_to(np.asarray(friction, dtype=np.float32), (self.num_envs,))
        if not np.all(np.isfinite(values)) or np.any(values < 0.0):
            raise ValueError(f"friction must be finite and >= 0, got {friction}")
        lay = self.sim.layout
        mu = self.sim.model.shape_material_mu.numpy()
        wheel = np.flatnonzero(lay.shape_wheel >= 0)
        for world in range(self.num_envs):
            mu[world * lay.shapes_per_world + wheel] = values[world]
        self.sim.model.shape_material_mu.assign(mu)
        self.buf.friction.assign(values)
        self.sim.notify_model_changed(newton.ModelFlags.SHAPE_PROPERTIES)

    def kick_base(self, delta_velocity: np.ndarray) -> None:
        """Add a world-frame velocity [W, 3] (m/s) to each trunk: the push disturbances of evaluation (host)."""
        delta = np.asarray(delta_velocity, dtype=np.float32)
        if delta.shape != (self.num_envs, 3) or not np.all(np.isfinite(delta)):
            raise ValueError(f"delta_velocity must be a finite [{self.num_envs}, 3] array, got {delta.shape}")
        qd = self.sim.state_0.joint_qd.numpy()
        per_world = self.sim.layout.dofs_per_world
        for world in range(self.num_envs):
            qd[world * per_world : world * per_world + 3] += delta[world]
        self.sim.state_0.joint_qd.assign(qd)

    def close(self) -> None:
        """Release nothing explicitly (Warp frees arrays with the object); present for the VecEnv protocol."""

