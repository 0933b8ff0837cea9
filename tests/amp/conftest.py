"""A real, tiny AMP task for the learner tests: a 2-D point mass and a circular reference motion."""

from __future__ import annotations

import math

import pytest
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

NUM_AMP_FRAMES = 5
"""Frames per AMP window, as in the skating env."""
AMP_FRAME_DIM = 4
"""Values per AMP frame: position [m] (2) and velocity [m/s] (2)."""
AMP_DIM = NUM_AMP_FRAMES * AMP_FRAME_DIM


class PointMassEnv(VecEnv):
    """Point masses in the plane, driven by acceleration commands, asked to track a velocity command.

    Observations: ``policy`` = (velocity, command) [world, 4], ``critic`` = (position, velocity, command)
    [world, 6], ``amp`` = the last 5 (position, velocity) frames, oldest first, flattened [world, 20]. A world
    terminates when it leaves the disc of radius ``bound`` and times out after ``max_episode_length`` steps; both
    reset it, and its closing AMP window is reported in ``extras["terminal_amp_obs"]``. ``curriculum_step`` counts
    the env steps (SkateEnv's curriculum simulation step; the runner saves and restores it).
    """

    def __init__(
        self, num_envs: int, *, max_episode_length: int = 12, dt: float = 0.1, bound: float = 2.0, seed: int = 0
    ) -> None:
        """Allocate the state and reset every world."""
        self.num_envs = num_envs
        self.num_actions = 2
        self.max_episode_length = max_episode_length
        self.device = "cpu"
        self.cfg = {"dt": dt, "bound": bound}
        self.dt = dt
        self.bound = bound
        self.generator = torch.Generator().manual_seed(seed)
        self.episode_length_buf = torch.zeros(num_envs, dtype=torch.long)
        self.position = torch.zeros(num_envs, 2)
        self.velocity = torch.zeros(num_envs, 2)
        self.command = torch.zeros(num_envs, 2)
        self.amp_history = torch.zeros(num_envs, NUM_AMP_FRAMES, AMP_FRAME_DIM)
        self.curriculum_step = 0
        self._reset(torch.arange(num_envs))

    def _frame(self) -> torch.Tensor:
        """Return the current AMP frame [world, 4]."""
        return torch.cat([self.position, self.velocity], dim=-1)

    def _reset(self, env_ids: torch.Tensor) -> None:
        """Place worlds near the origin at rest with a fresh command; fill their history with the first frame."""
        n = env_ids.numel()
        self.position[env_ids] = 0.2 * torch.randn(n, 2, generator=self.generator)
        self.velocity[env_ids] = 0.0
        self.command[env_ids] = torch.rand(n, 2, generator=self.generator) - 0.5
        self.episode_length_buf[env_ids] = 0
        self.amp_history[env_ids] = self._frame()[env_ids].unsqueeze(1)

    def get_observations(self) -> TensorDict:
        """Return the observation groups of the current state."""
        return TensorDict(
            {
                "policy": torch.cat([self.velocity, self.command], dim=-1),
                "critic": torch.cat([self.position, self.velocity, self.command], dim=-1),
                "amp": self.amp_history.flatten(1),
            },
            batch_size=[self.num_envs],
        )

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        """Integrate one step (semi-implicit Euler), then reward, terminate, reset and observe."""
        acceleration = 2.0 * actions.clamp(-1.0, 1.0)
        self.velocity += self.dt * acceleration
        self.position += self.dt * self.velocity
        self.episode_length_buf += 1
        self.curriculum_step += 1
        self.amp_history = torch.cat([self.amp_history[:, 1:], self._frame().unsqueeze(1)], dim=1)
        # Task reward: exp(-||v - v_cmd||^2)
        rewards = torch.exp(-(self.velocity - self.command).square().sum(-1))
        terminated = self.position.norm(dim=-1) > self.bound
        time_outs = (self.episode_length_buf >= self.max_episode_length) & ~terminated
        dones = terminated | time_outs
        env_ids = dones.nonzero().squeeze(-1)
        extras = {
            "time_outs": time_outs,
            "terminal_amp_obs": self.amp_history[env_ids].flatten(1).clone(),
            "terminal_amp_env_ids": env_ids,
            "log": {"/point_mass/speed": self.velocity.norm(dim=-1).mean()},
        }
        self._reset(env_ids)
        return self.get_observations(), rewards, dones.long(), extras


class CircleMotion:
    """Reference motion: uniform circular motion of radius ``radius`` [m] at ``omega`` [rad/s]."""

    def __init__(self, *, radius: float = 0.5, omega: float = 1.0, dt: float = 0.1, seed: int = 0) -> None:
        """Store the motion parameters and a private random generator for the phase."""
        self.radius = radius
        self.omega = omega
        self.dt = dt
        self.generator = torch.Generator().manual_seed(seed)

    def sample_amp_windows(self, n: int) -> torch.Tensor:
        """Return ``n`` windows [n, 20] of 5 consecutive (position, velocity) frames at random phases."""
        phase = 2.0 * math.pi * torch.rand(n, 1, generator=self.generator)
        angle = phase + self.omega * self.dt * torch.arange(NUM_AMP_FRAMES)  # [n, 5]
        position = self.radius * torch.stack([angle.cos(), angle.sin()], dim=-1)
        velocity = self.radius * self.omega * torch.stack([-angle.sin(), angle.cos()], dim=-1)
        return torch.cat([position, velocity], dim=-1).flatten(1)


@pytest.fixture
def point_mass_env() -> type[PointMassEnv]:
    """The point-mass env class (tests choose the world count)."""
    return PointMassEnv


@pytest.fixture
def circle_motion() -> CircleMotion:
    """A fresh circular reference motion."""
    return CircleMotion()
