"""Every per-world Warp array of the skating env, allocated once, with the torch views rsl-rl sees.

Each ``wp.to_torch`` alias is made here, once; ``tensor.data_ptr() == array.ptr`` (tests/env). Arrays that
the simulator already owns (root state, feet, key points, wheel contacts in ``SimBuffers``) are referenced,
not copied: ``RobotFrame`` points at them directly.
"""

from __future__ import annotations

import torch
import warp as wp

from newton_skate.kernels import amp, observations
from newton_skate.kernels.math import NUM_CONTROLLED_JOINTS


class EnvBuffers:
    """Warp arrays ``[world, ...]`` plus their torch aliases (attribute names end in ``_t``)."""

    def __init__(self, num_worlds: int, num_terms: int, history_length: int, device):
        w, j = num_worlds, NUM_CONTROLLED_JOINTS
        zeros = lambda *shape, dtype=float: wp.zeros(shape, dtype=dtype, device=device)  # noqa: E731
        # inputs of the task kernels that the simulator does not hold in our 21-joint layout
        self.raw_actions = zeros(w, j)
        """Actions as handed in by the policy (copied from torch, unsanitized)."""
        self.actions = zeros(w, j)
        self.prev_actions = zeros(w, j)
        self.joint_pos = zeros(w, j)
        self.joint_vel = zeros(w, j)
        self.joint_torque = zeros(w, j)
        self.prev_joint_vel = zeros(w, j)
        self.command = zeros(w, dtype=wp.vec3)
        self.episode_time = zeros(w)
        self.episode_steps = zeros(w, dtype=wp.int32)
        self.nonfinite_action = zeros(w, dtype=wp.int32)
        # per-world physical parameters seen by rewards / critic (domain randomization writes them)
        self.friction = zeros(w)
        self.wheel_damping = zeros(w)
        # outputs
        self.policy_history = zeros(w, history_length, observations.POLICY_FRAME_SIZE)
        self.critic_obs = zeros(w, observations.CRITIC_OBS_SIZE)
        self.amp_window = zeros(w, amp.AMP_WINDOW_LENGTH, amp.AMP_FRAME_SIZE)
        self.terminal_amp_window = zeros(w, amp.AMP_WINDOW_LENGTH, amp.AMP_FRAME_SIZE)
        """The window that closed each world's transition this step (pre-reset for worlds that reset)."""
        self.terms_out = zeros(w, num_terms)
        self.reward = zeros(w)
        self.reward_unclipped = zeros(w)
        """Task reward before the only-positive clip (for logs: what the penalties really cost)."""
        self.episode_sums = zeros(w, num_terms)
        self.terminated = zeros(w, dtype=wp.int32)
        self.time_out = zeros(w, dtype=wp.int32)
        self.done = zeros(w, dtype=wp.int32)
        self.reason = zeros(w, dtype=wp.int32)
        self.no_reset = zeros(w, dtype=wp.int32)
        # device counters (random streams and the curriculum's simulation-step counter)
        self.step_counter = zeros(1, dtype=wp.int32)
        self.obs_counter = zeros(1, dtype=wp.int32)
        self.command_counter = zeros(1, dtype=wp.int32)
        self.randomization_counter = zeros(1, dtype=wp.int32)
        self.reset_counter = zeros(1, dtype=wp.int32)

        # torch aliases (zero-copy)
        self.raw_actions_t = wp.to_torch(self.raw_actions)
        self.policy_obs_t = wp.to_torch(self.policy_history).view(w, -1)
        self.critic_obs_t = wp.to_torch(self.critic_obs)
        self.amp_obs_t = wp.to_torch(self.amp_window).view(w, -1)
        self.terminal_amp_obs_t = wp.to_torch(self.terminal_amp_window).view(w, -1)
        self.reward_t = wp.to_torch(self.reward)
        self.reward_unclipped_t = wp.to_torch(self.reward_unclipped)
        self.terms_out_t = wp.to_torch(self.terms_out)
        self.episode_sums_t = wp.to_torch(self.episode_sums)
        self.done_t = wp.to_torch(self.done)
        self.time_out_t = wp.to_torch(self.time_out)
        self.terminated_t = wp.to_torch(self.terminated)
        self.reason_t = wp.to_torch(self.reason)
        self.episode_steps_t = wp.to_torch(self.episode_steps)
        self.command_t = wp.to_torch(self.command)
        self.friction_t = wp.to_torch(self.friction)
        self.wheel_damping_t = wp.to_torch(self.wheel_damping)
        self.all_env_ids_t = torch.arange(w, device=self.reward_t.device)
