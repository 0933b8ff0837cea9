"""AMP-PPO: rsl-rl's PPO plus an adversarial motion prior (paper Sec. "Adversarial Motion Priors").

Each environment step is scored by the discriminator and the learner optimizes

    r_t = w_amp r_amp(z_t) + w_task r_task,t

where z_t is the AMP window that ends at the state reached by the step. For a world that reset during the step the
env's returned window already belongs to the next episode, so the terminal window from
``extras["terminal_amp_obs"]`` is scored instead. Policy windows go into a replay buffer; each ``update()`` first
updates the AMP normalizer, then trains D on replay vs. reference batches with its own optimizer (PPO's adaptive
schedule rewrites every param group of PPO's optimizer, which would drag D's learning rate along), then runs PPO.

Construction goes through rsl-rl's unchanged ``PPO.construct_algorithm`` (``algorithm.class_name =
"newton_skate.amp.amp_ppo:AMPPPO"``, ``algorithm.amp_cfg`` forwarded to ``__init__``). The reference motion is data,
not config, so it is attached after the runner is built with :meth:`AMPPPO.set_motion_reference`; evaluation runs
that only load a checkpoint do not need it.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import torch
from rsl_rl.algorithms import PPO
from rsl_rl.models import MLPModel
from rsl_rl.storage import RolloutStorage
from rsl_rl.utils import reduce_gradients_in_buckets, resolve_optimizer
from tensordict import TensorDict

from newton_skate.amp.discriminator import Discriminator
from newton_skate.amp.replay_buffer import AMPReplayBuffer
from newton_skate.amp.runner_cfg import AMPCfg


@runtime_checkable
class AMPReference(Protocol):
    """Source of reference AMP windows (the motion dataset)."""

    def sample_amp_windows(self, n: int) -> torch.Tensor:
        """Return ``n`` reference windows ``[n, dim]``, flattened exactly like the env's AMP observation."""
        ...


class AMPPPO(PPO):
    """PPO whose reward mixes the task reward with the discriminator's style reward."""

    discriminator: Discriminator
    """D_psi with its AMP-window normalizer."""

    def __init__(self, actor: MLPModel, critic: MLPModel, storage: RolloutStorage, *, amp_cfg: dict, **kwargs) -> None:
        """Build PPO, then the discriminator, its optimizer and the replay buffer.

        Args:
            actor: Policy model.
            critic: Value model.
            storage: Rollout storage; its observations must contain the AMP group named in ``amp_cfg``.
            amp_cfg: ``dataclasses.asdict`` of :class:`~newton_skate.amp.runner_cfg.AMPCfg`.
            **kwargs: rsl-rl ``PPO`` arguments.
        """
        super().__init__(actor, critic, storage, **kwargs)
        self.amp_cfg = AMPCfg.from_dict(amp_cfg)
        group = self.amp_cfg.obs_group
        if group not in storage.observations.keys():
            raise ValueError(
                f"AMPPPO needs the observation group '{group}' (flattened AMP window) from the env, but it only"
                f" provides {list(storage.observations.keys())}."
            )
        amp_dim = storage.observations[group].shape[-1]
        disc = self.amp_cfg.discriminator
        self.discriminator = Discriminator(
            amp_dim,
            disc.hidden_dims,
            disc.activation,
            eta=disc.eta,
            lambda_gp=disc.lambda_gp,
            reward_scale=disc.reward_scale,
        ).to(self.device)
        # Separate optimizer: PPO's adaptive schedule overwrites the lr of every group in self.optimizer
        self.discriminator_optimizer = resolve_optimizer(self.amp_cfg.optimizer)(
            self.discriminator.parameters(), lr=self.amp_cfg.learning_rate
        )
        self.amp_replay_buffer = AMPReplayBuffer(self.amp_cfg.replay_buffer_size, amp_dim, device=self.device)
        self.motion_reference: AMPReference | None = None
        # Rollout reward sums for logging, allocated here so that in-place accumulation under inference mode is legal
        self._amp_reward_sum = torch.zeros((), device=self.device)
        self._task_reward_sum = torch.zeros((), device=self.device)
        self._reward_count = 0
        self._rollout_windows = 0

    def set_motion_reference(self, reference: AMPReference) -> None:
        """Attach the reference motion source used for D's "real" batches and the normalizer.

        Raises:
            TypeError: If ``reference`` has no ``sample_amp_windows`` method.
            ValueError: If its windows do not have the env's AMP window size.
        """
        if not isinstance(reference, AMPReference):
            raise TypeError(f"The motion reference must provide sample_amp_windows(n), got {type(reference).__name__}.")
        probe = reference.sample_amp_windows(2)
        if probe.shape != (2, self.discriminator.input_dim):
            raise ValueError(
                f"sample_amp_windows(2) returned shape {tuple(probe.shape)}, but the env's AMP observation"
                f" '{self.amp_cfg.obs_group}' has {self.discriminator.input_dim} values per window."
            )
        self.motion_reference = reference

    def process_env_step(
        self, obs: TensorDict, rewards: torch.Tensor, dones: torch.Tensor, extras: dict[str, torch.Tensor]
    ) -> None:
        """Score the AMP transition, mix it into the reward and record the step."""
        windows = self.scored_amp_windows(obs, extras)
        r_amp = self.discriminator.reward(windows)
        self.amp_replay_buffer.insert(windows)
        self._amp_reward_sum += r_amp.sum()
        self._task_reward_sum += rewards.sum()
        self._reward_count += rewards.numel()
        self._rollout_windows += windows.shape[0]
        # r_t = w_amp * r_amp + w_task * r_task
        total = self.amp_cfg.amp_reward_weight * r_amp + self.amp_cfg.task_reward_weight * rewards
        super().process_env_step(obs, total, dones, extras)

    def scored_amp_windows(self, obs: TensorDict, extras: dict) -> torch.Tensor:
        """Return the windows ``[num_envs, dim]`` that close this step: terminal ones for worlds that reset."""
        windows = obs[self.amp_cfg.obs_group]
        env_ids = extras.get("terminal_amp_env_ids")
        if env_ids is not None and env_ids.numel() == windows.shape[0]:
            # our env hands over every world's closing window (ids = arange): no scatter needed
            return extras["terminal_amp_obs"].to(self.device, windows.dtype)
        if env_ids is not None and env_ids.numel() > 0:
            windows = windows.clone()
            windows[env_ids.to(self.device)] = extras["terminal_amp_obs"].to(self.device, windows.dtype)
        return windows

    def update(self) -> dict[str, float]:
        """Update the AMP normalizer and the discriminator, then run PPO; return all logged means.

        Besides PPO's keys the dict holds ``amp_disc`` (L_D), ``amp_d_ref`` and ``amp_d_pi`` (mean raw D on reference
        and policy windows), ``amp_grad_penalty`` (before lambda_gp), and the rollout means of the unweighted
        ``amp_reward`` and ``task_reward``; rsl-rl logs each as ``Loss/<key>``.
        """
        if self.motion_reference is None:
            raise RuntimeError(
                "AMPPPO has no motion reference: call runner.alg.set_motion_reference(dataset) before learn()."
            )
        if self._rollout_windows == 0:
            raise RuntimeError("AMPPPO.update() needs a rollout: no environment step was processed since the last one.")
        # Normalizer: this rollout's policy windows and as many reference windows, raw
        policy_windows = self.amp_replay_buffer.latest(self._rollout_windows)
        self.discriminator.update_normalization(policy_windows)
        self.discriminator.update_normalization(self._sample_reference(policy_windows.shape[0]))
        disc_stats = self._update_discriminator()
        loss_dict = super().update()
        loss_dict.update(disc_stats)
        loss_dict["amp_reward"] = (self._amp_reward_sum / max(self._reward_count, 1)).item()
        loss_dict["task_reward"] = (self._task_reward_sum / max(self._reward_count, 1)).item()
        self._amp_reward_sum.zero_()
        self._task_reward_sum.zero_()
        self._reward_count = 0
        self._rollout_windows = 0
        return loss_dict

    def _update_discriminator(self) -> dict[str, float]:
        """Train D on replay (policy) vs. reference batches; return mean loss terms."""
        num_epochs = self.amp_cfg.num_learning_epochs or self.num_learning_epochs
        num_mini_batches = self.amp_cfg.num_mini_batches or self.num_mini_batches
        batch_size = self.storage.num_envs * self.storage.num_transitions_per_env // num_mini_batches
        totals = torch.zeros(4, device=self.device)
        for _ in range(num_epochs * num_mini_batches):
            z_pi = self.amp_replay_buffer.sample(batch_size)
            z_ref = self._sample_reference(batch_size)
            with torch.amp.autocast(
                device_type=torch.device(self.device).type, enabled=self.use_mixed_precision, dtype=torch.bfloat16
            ):
                terms = self.discriminator.compute_loss(z_ref, z_pi)
            self.discriminator_optimizer.zero_grad()
            terms.loss.backward()
            if self.is_multi_gpu:
                # Average D's gradients across GPUs, as PPO.reduce_parameters does for actor and critic
                reduce_gradients_in_buckets(
                    self.discriminator.parameters(), self.gpu_world_size, self.grad_reduce_bucket_mb
                )
            self.discriminator_optimizer.step()
            totals += torch.stack([terms.loss.detach(), terms.d_ref, terms.d_pi, terms.grad_penalty])
        loss, d_ref, d_pi, grad_penalty = (totals / (num_epochs * num_mini_batches)).tolist()
        return {"amp_disc": loss, "amp_d_ref": d_ref, "amp_d_pi": d_pi, "amp_grad_penalty": grad_penalty}

    def _sample_reference(self, n: int) -> torch.Tensor:
        """Draw ``n`` reference windows on this device as normal (autograd-capable) tensors."""
        windows = self.motion_reference.sample_amp_windows(n).to(self.device)
        # A dataset that built its tensors under inference mode would otherwise poison D's backward pass
        return windows.clone() if torch.is_inference(windows) else windows

    def train_mode(self) -> None:
        """Set train mode for actor, critic and discriminator (the AMP normalizer only learns in train mode)."""
        super().train_mode()
        self.discriminator.train()

    def eval_mode(self) -> None:
        """Set evaluation mode for actor, critic and discriminator."""
        super().eval_mode()
        self.discriminator.eval()

    def save(self) -> dict:
        """Return PPO's checkpoint dict plus discriminator (with AMP normalizer) and its optimizer."""
        saved_dict = super().save()
        saved_dict["discriminator_state_dict"] = self.discriminator.state_dict()
        saved_dict["discriminator_optimizer_state_dict"] = self.discriminator_optimizer.state_dict()
        return saved_dict

    def load(self, loaded_dict: dict, load_cfg: dict | None, strict: bool) -> bool:
        """Load PPO's models and states, then the discriminator, its normalizer and optimizer.

        ``load_cfg`` keys are PPO's (``actor``, ``critic``, ``optimizer``, ``iteration``, ``rnd``) plus
        ``discriminator`` (network and normalizer) and ``discriminator_optimizer``; None loads everything.
        """
        load_iteration = super().load(loaded_dict, load_cfg, strict)
        load_all = load_cfg is None
        if load_all or load_cfg.get("discriminator"):
            if "discriminator_state_dict" not in loaded_dict:
                raise KeyError(
                    "Checkpoint has no 'discriminator_state_dict' (not written by AMPPPO?); pass load_cfg without"
                    " 'discriminator' to load only the PPO parts."
                )
            self.discriminator.load_state_dict(loaded_dict["discriminator_state_dict"], strict=strict)
        if load_all or load_cfg.get("discriminator_optimizer"):
            self.discriminator_optimizer.load_state_dict(loaded_dict["discriminator_optimizer_state_dict"])
        return load_iteration

    def broadcast_parameters(self) -> None:
        """Broadcast actor, critic and discriminator (with normalizer statistics) from rank 0."""
        super().broadcast_parameters()
        for tensor in self.discriminator.state_dict().values():
            torch.distributed.broadcast(tensor, src=0)
