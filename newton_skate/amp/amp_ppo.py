"""AMP-PPO: rsl-rl's PPO plus an adversarial motion prior (paper Sec. "Adversarial Motion Priors").

Each environment step is scored by the discriminator and the learner optimizes

    r_t = w_amp r_amp(z_t) + w_task r_task,t

where z_t is the AMP window that ends at the state reached by the step and r_task,t is the env's reward as returned
(already clipped at zero by the env when its ``only_positive_rewards`` is on). For a world that reset during the
step the env's returned window already belongs to the next episode, so the terminal window from
``extras["terminal_amp_obs"]`` is scored instead. Policy windows go into a replay buffer; each ``update()`` first
updates the AMP normalizer, then trains D on replay vs. reference batches with its own optimizer (PPO's adaptive
schedule rewrites every param group of PPO's optimizer, which would drag D's learning rate along), then runs PPO.

How hard D is trained is not in the paper, and too hard saturates it (issue 14: D(ref) - D(pi) ~ 19 within a few
dozen iterations, r_amp pinned near 0, no signal left for the policy). So D's training has its own knobs in
``DiscriminatorTrainingCfg``, independent of PPO's epochs and mini-batches and of the env count:
``num_updates_per_iteration``
optimizer steps of ``batch_size`` policy + reference windows, D's ``learning_rate``, the logit regularization
``logit_reg_weight`` (in the loss, :mod:`~newton_skate.amp.discriminator`) and weight decay per parameter group
(hidden layers ``weight_decay``, output layer ``output_weight_decay``). A resumed D optimizer keeps its moments but
takes these settings from the config (docs/amp.md).

A diverged world never poisons the discriminator: a scored window (terminal or live) with any non-finite value is
replaced by zeros before D sees it, gets r_amp = 0, and is left out of the replay buffer and hence of the normalizer
and of D's training. Masks only: nothing in ``process_env_step`` reads device memory on the host. The number of
dropped windows is logged per iteration.

Logging (rsl-rl 5.5.1): ``update()`` returns only losses (PPO's, ``discriminator`` = L_D and
``discriminator_grad_penalty``), which rsl-rl prints as ``Mean <key> loss`` and writes as ``Loss/<key>``. The AMP and
reward statistics of the iteration (:data:`ITERATION_STATISTICS`) are not losses; ``update()`` keeps them in
:attr:`AMPPPO.iteration_statistics` and writes nothing into the env's ``extras``. The runner
(:class:`~newton_skate.amp.runner.SkateRunner`) hands them to rsl-rl's ``Logger`` as one more entry of the iteration's
episode extras, whose every ``"/"`` key the logger writes under its own name to TensorBoard and into the console
block, so they appear as e.g. ``AMP/D_gap`` in both, and in ``iterations.jsonl``'s ``episode``.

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
from newton_skate.amp.runner_cfg import DiscriminatorTrainingCfg
from newton_skate.amp.value_refit import ValueRefit, refit_value_output

ITERATION_STATISTICS = {
    "AMP/style_reward_per_step": "mean r_amp per env step (unweighted; 0 for dropped windows)",
    "AMP/D_ref": "mean raw D on reference windows, over the iteration's D mini-batches",
    "AMP/D_policy": "mean raw D on replayed policy windows, over the same mini-batches",
    "AMP/D_gap": "D_ref - D_policy",
    "AMP/D_output_weight_norm": "||W_out|| of D's output layer after the iteration's D updates",
    "AMP/nonfinite_windows": "scored AMP windows dropped this iteration for a non-finite value",
    "Reward/task_per_step": "mean r_task per env step, as the env returns it (what training mixes in)",
    "Reward/task_unclipped_per_step": "mean task reward before the env's clip at zero (only if the env exposes it)",
    "Reward/task_weighted_per_step": "w_task * Reward/task_per_step",
    "Reward/style_weighted_per_step": "w_amp * AMP/style_reward_per_step",
    "Reward/total_per_step": "w_task r_task + w_amp r_amp per env step (before PPO's time-out bootstrap)",
    "Reward/task_share": "Reward/task_weighted_per_step / Reward/total_per_step (0 when the total is 0)",
    "Reward/style_share": "Reward/style_weighted_per_step / Reward/total_per_step (0 when the total is 0)",
    "PPO/kl_first": "KL(old || new) of the first mini-batch, before any gradient step (0 unless the rollout's stored "
                    "observations or actions do not match the policy that acted)",
    "PPO/kl_last": "KL of the update's last mini-batch (after all but its own gradient step)",
    "PPO/kl_mean": "mean KL over the update's mini-batches",
    "PPO/lr_min": "smallest learning rate the adaptive schedule used within the update",
    "PPO/lr_max": "largest learning rate the adaptive schedule used within the update",
}
"""Per-iteration statistics logged under their own names (not as losses): key -> meaning."""

UNCLIPPED_TASK_REWARD_KEY = "task_reward_unclipped"
"""``extras`` key of the env's per-world task reward before its clip at zero (SkateEnv), ``[num_envs]``."""


def per_feature(block_values: tuple[float, ...], dim: int) -> torch.Tensor | None:
    """Expand one value per AMP frame block (``kernels.amp.AMP_FRAME_TERMS``) to every feature of a flattened window
    ``[dim]`` (frames oldest first); None for ``()``."""
    if not block_values:
        return None
    from newton_skate.kernels.layout import AMP_FRAME_SIZE, AMP_FRAME_TERMS

    frame = torch.cat([torch.full((size,), float(v)) for (_, size), v in zip(AMP_FRAME_TERMS, block_values,
                                                                             strict=True)])
    if dim % AMP_FRAME_SIZE != 0:
        raise ValueError(f"AMP windows of {dim} values are not whole frames of {AMP_FRAME_SIZE}")
    return frame.repeat(dim // AMP_FRAME_SIZE)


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
    discriminator_optimizer: torch.optim.Optimizer
    """D's own optimizer: two parameter groups (hidden layers, output layer) with their own weight decay."""
    discriminator_update_count: int
    """D optimizer steps taken since D was built (not saved; ``num_updates_per_iteration`` per ``update()``)."""

    def __init__(self, actor: MLPModel, critic: MLPModel, storage: RolloutStorage, *, amp_cfg: dict, **kwargs) -> None:
        """Build PPO, then the discriminator, its optimizer and the replay buffer.

        Args:
            actor: Policy model.
            critic: Value model.
            storage: Rollout storage; its observations must contain the AMP group named in ``amp_cfg``.
            amp_cfg: ``dataclasses.asdict`` of :class:`~newton_skate.amp.runner_cfg.DiscriminatorTrainingCfg`.
            **kwargs: rsl-rl ``PPO`` arguments.
        """
        super().__init__(actor, critic, storage, **kwargs)
        self.amp_cfg = DiscriminatorTrainingCfg.from_dict(amp_cfg)
        group = self.amp_cfg.obs_group
        if group not in storage.observations.keys():
            raise ValueError(
                f"AMPPPO needs the observation group '{group}' (flattened AMP window) from the env, but it only"
                f" provides {list(storage.observations.keys())}."
            )
        amp_dim = storage.observations[group].shape[-1]
        self.build_discriminator(amp_dim)
        self.amp_replay_buffer = AMPReplayBuffer(self.amp_cfg.replay_buffer_size, amp_dim, device=self.device)
        self.motion_reference: AMPReference | None = None
        self.iteration_statistics: dict[str, float] = {}
        """The last ``update()``'s :data:`ITERATION_STATISTICS` values."""
        self.value_refit_pending = False
        """Refit the critic to the next rollout's returns (set by train.py on a resume that changes the reward)."""
        self.last_value_refit: ValueRefit | None = None
        """The refit done in the last ``compute_returns``, until the runner logs it."""
        # Rollout sums on the device (one host read per update), allocated here so that in-place accumulation
        # under inference mode is legal: r_amp, r_task, unclipped r_task, dropped windows, kept windows
        self._rollout_sums = torch.zeros(5, dtype=torch.float64, device=self.device)
        self._reward_count = 0
        self._rollout_steps = 0
        self._has_unclipped_task_reward = False

    def build_discriminator(self, amp_dim: int) -> None:
        """(Re)build D, its optimizer and the update counter from :attr:`amp_cfg` (a fresh, untrained D)."""
        self.discriminator = Discriminator(
            amp_dim,
            self.amp_cfg.discriminator.hidden_dims,
            self.amp_cfg.discriminator.activation,
            eta=self.amp_cfg.eta,
            lambda_gp=self.amp_cfg.lambda_gp,
            c_amp=self.amp_cfg.c_amp,
            logit_reg_weight=self.amp_cfg.logit_reg_weight,
        ).to(self.device)
        # Separate optimizer: PPO's adaptive schedule overwrites the lr of every group in self.optimizer.
        # Two groups, trunk then output layer, each with its own weight decay.
        trunk, head = self.discriminator.parameter_groups()
        self.discriminator_optimizer = resolve_optimizer(self.amp_cfg.optimizer)(
            [{"params": trunk, "weight_decay": self.amp_cfg.weight_decay},
             {"params": head, "weight_decay": self.amp_cfg.output_weight_decay}],
            lr=self.amp_cfg.learning_rate,
        )
        self.discriminator_optimizer.register_load_state_dict_pre_hook(self._configured_discriminator_optimizer_state)
        self.discriminator_update_count = 0
        floor = per_feature(self.amp_cfg.normalizer_std_floor, amp_dim)
        self.discriminator.set_std_floor(None if floor is None else floor.to(self.device))
        noise = per_feature(self.amp_cfg.reference_noise_std, amp_dim)
        self._reference_noise = None if noise is None or not bool((noise > 0).any()) else noise.to(self.device)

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
        """Score the AMP transition, mix it into the reward and record the step (no host sync)."""
        windows = self.scored_amp_windows(obs, extras)
        # A window with any NaN/inf (a diverged world) is never scored, stored or normalized
        finite = torch.isfinite(windows).all(dim=-1)
        windows = torch.where(finite.unsqueeze(-1), windows, torch.zeros_like(windows))
        r_amp = torch.where(finite, self.discriminator.reward(windows), torch.zeros_like(rewards))
        self.amp_replay_buffer.insert(windows, keep=finite)
        unclipped = extras.get(UNCLIPPED_TASK_REWARD_KEY)
        self._has_unclipped_task_reward = unclipped is not None
        unclipped_sum = unclipped.to(self.device).sum() if unclipped is not None else rewards.new_zeros(())
        kept = finite.sum()
        parts = (r_amp.sum(), rewards.sum(), unclipped_sum, finite.numel() - kept, kept)
        self._rollout_sums += torch.stack([part.to(self._rollout_sums.dtype) for part in parts])
        self._reward_count += rewards.numel()
        self._rollout_steps += 1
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

    def compute_returns(self, obs: TensorDict) -> None:
        """PPO's returns and advantages; when :attr:`value_refit_pending` (a resume that changed the reward), first
        refit the critic's output layer to this rollout's returns (``amp/value_refit.py``, kept in
        :attr:`last_value_refit`)."""
        if not self.value_refit_pending:
            super().compute_returns(obs)
            return
        self.value_refit_pending = False
        reduce = torch.distributed.all_reduce if self.is_multi_gpu else None
        self.last_value_refit = refit_value_output(self.critic, self.storage, lambda: PPO.compute_returns(self, obs),
                                                   reduce=reduce)

    def update(self) -> dict[str, float]:
        """Update the AMP normalizer and the discriminator, then run PPO; return the losses.

        Besides PPO's keys the dict holds ``discriminator`` (L_D) and ``discriminator_grad_penalty`` (its gradient
        penalty before lambda_gp), means over D's mini-batches. The iteration's AMP and reward statistics
        (:data:`ITERATION_STATISTICS`) go to :attr:`iteration_statistics` (the runner logs them).
        """
        if self.motion_reference is None:
            raise RuntimeError(
                "AMPPPO has no motion reference: call runner.alg.set_motion_reference(dataset) before learn()."
            )
        if self._rollout_steps == 0:
            raise RuntimeError("AMPPPO.update() needs a rollout: no environment step was processed since the last one.")
        sums = self._rollout_sums.clone()
        num_kept = int(sums[4])  # the one host read of the rollout's device counters
        if len(self.amp_replay_buffer) == 0:
            raise RuntimeError(
                f"Every AMP window since training started was non-finite ({int(sums[3])} dropped in this rollout):"
                " the env diverges from its first steps; check the simulation before training."
            )
        disc_terms = self.update_discriminator(num_kept).tolist()
        with self._recording_kl() as kl_trace:
            loss_dict = super().update()
        self.iteration_statistics = self._iteration_statistics(sums.tolist(), disc_terms) | kl_trace.statistics()
        loss_dict["discriminator"], loss_dict["discriminator_grad_penalty"] = disc_terms[0], disc_terms[3]
        self._rollout_sums.zero_()
        self._reward_count = 0
        self._rollout_steps = 0
        return loss_dict

    def _recording_kl(self) -> _KLTrace:
        """A context in which the actor's KL calls (one per mini-batch, PPO's adaptive schedule) are recorded.

        rsl-rl computes the KL only to adapt the learning rate and keeps no trace of it; the logged learning rate is
        the one left after the last mini-batch, which reads 1e-5 even when the schedule rose within the update.
        """
        return _KLTrace(self)

    def _iteration_statistics(self, sums: list[float], disc_terms: list[float]) -> dict[str, float]:
        """Turn the rollout sums and D's terms (L_D, D_ref, D_pi, GP, ||W_out||) into :data:`ITERATION_STATISTICS`."""
        amp_sum, task_sum, unclipped_sum, dropped, _ = sums
        _, d_ref, d_pi, _, output_weight_norm = disc_terms
        style = amp_sum / self._reward_count
        task = task_sum / self._reward_count
        task_weighted = self.amp_cfg.task_reward_weight * task
        style_weighted = self.amp_cfg.amp_reward_weight * style
        total = task_weighted + style_weighted
        stats = {
            "AMP/style_reward_per_step": style,
            "AMP/D_ref": d_ref,
            "AMP/D_policy": d_pi,
            "AMP/D_gap": d_ref - d_pi,
            "AMP/D_output_weight_norm": output_weight_norm,
            "AMP/nonfinite_windows": dropped,
            "Reward/task_per_step": task,
            "Reward/task_unclipped_per_step": unclipped_sum / self._reward_count,
            "Reward/task_weighted_per_step": task_weighted,
            "Reward/style_weighted_per_step": style_weighted,
            "Reward/total_per_step": total,
            "Reward/task_share": task_weighted / total if total != 0.0 else 0.0,
            "Reward/style_share": style_weighted / total if total != 0.0 else 0.0,
        }
        if not self._has_unclipped_task_reward:
            del stats["Reward/task_unclipped_per_step"]
        return stats

    def update_discriminator(self, num_new_windows: int) -> torch.Tensor:
        """Update the AMP normalizer from the newest ``num_new_windows`` replayed windows (this rollout's) and as many
        reference windows, then train D; return (L_D, D_ref, D_pi, GP, ||W_out||) ``[5]`` (see
        :meth:`_update_discriminator`). ``update()`` calls it before PPO's update; benchmarks call it alone."""
        if self.motion_reference is None:
            raise RuntimeError("AMPPPO has no motion reference: call set_motion_reference(dataset) first.")
        # Normalizer: this rollout's kept policy windows and as many reference windows, raw
        policy_windows = self.amp_replay_buffer.latest(num_new_windows)
        reference_windows = (
            self._sample_reference(policy_windows.shape[0]) if num_new_windows > 0 else torch.zeros_like(policy_windows)
        )
        self.discriminator.update_normalization(policy_windows)
        self.discriminator.update_normalization(reference_windows)
        return self._update_discriminator()

    def _update_discriminator(self) -> torch.Tensor:
        """Train D on replay (policy) vs. reference batches; return the means of (L_D, D_ref, D_pi, GP) and the
        output layer's weight norm after the updates ``[5]``.

        ``num_updates_per_iteration`` optimizer steps, each on ``batch_size`` replayed policy windows and as many
        reference windows (independent of PPO's epochs and mini-batches and of the number of envs).
        """
        num_updates = self.amp_cfg.num_updates_per_iteration
        batch_size = self.amp_cfg.batch_size
        totals = torch.zeros(4, device=self.device)
        for _ in range(num_updates):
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
        self.discriminator_update_count += num_updates
        output_weight_norm = self.discriminator.output_layer.weight.detach().float().norm().reshape(1)
        return torch.cat([totals / num_updates, output_weight_norm])

    @staticmethod
    def _configured_discriminator_optimizer_state(optimizer: torch.optim.Optimizer, state_dict: dict) -> dict:
        """Load hook of D's optimizer: keep the saved moments, but today's hyperparameters and groups.

        torch's ``load_state_dict`` restores the saved groups' hyperparameters, which would silently undo a changed
        D learning rate, weight decay or optimizer kind on a resume; D's learning rate has no schedule, so the
        config loses nothing by winning. A saved single-group state (checkpoints before the trunk/output split) maps
        onto today's two groups: the parameter indices are ``parameters()`` order in both.
        """
        saved_ids = [index for group in state_dict["param_groups"] for index in group["params"]]
        sizes = [len(group["params"]) for group in optimizer.param_groups]
        if len(saved_ids) != sum(sizes):
            return state_dict  # another network: torch's own check names the mismatch
        groups, start = [], 0
        for group, size in zip(optimizer.param_groups, sizes, strict=True):
            settings = {key: value for key, value in group.items() if key != "params"}
            groups.append({**settings, "params": saved_ids[start:start + size]})
            start += size
        return {**state_dict, "param_groups": groups}

    def _sample_reference(self, n: int) -> torch.Tensor:
        """Draw ``n`` reference windows on this device as normal (autograd-capable) tensors."""
        windows = self.motion_reference.sample_amp_windows(n).to(self.device)
        # A dataset that built its tensors under inference mode would otherwise poison D's backward pass
        windows = windows.clone() if torch.is_inference(windows) else windows
        if self._reference_noise is not None:  # DiscriminatorTrainingCfg.reference_noise_std
            windows = windows + self._reference_noise * torch.randn_like(windows)
        return windows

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


class _KLTrace:
    """Wraps ``alg.actor.get_kl_divergence`` for one update; see :meth:`AMPPPO._recording_kl`."""

    def __init__(self, alg: PPO) -> None:
        self.alg = alg
        self.kl: list[torch.Tensor] = []
        self.learning_rates: list[float] = []

    def __enter__(self) -> _KLTrace:
        actor, original = self.alg.actor, self.alg.actor.get_kl_divergence

        def recording(old_params, new_params):
            kl = original(old_params, new_params)
            self.kl.append(kl.detach().mean())  # stays on the device: one host read after the update
            self.learning_rates.append(float(self.alg.learning_rate))
            return kl

        actor.get_kl_divergence = recording
        return self

    def __exit__(self, *_) -> None:
        del self.alg.actor.get_kl_divergence  # the instance attribute; the class method is back

    def statistics(self) -> dict[str, float]:
        """The ``PPO/kl_*`` and ``PPO/lr_*`` entries of :data:`ITERATION_STATISTICS` ({} without an adaptive KL)."""
        if not self.kl:
            return {}
        kl = torch.stack(self.kl).float().cpu()
        rates = self.learning_rates + [float(self.alg.learning_rate)]
        return {"PPO/kl_first": float(kl[0]), "PPO/kl_last": float(kl[-1]), "PPO/kl_mean": float(kl.mean()),
                "PPO/lr_min": min(rates), "PPO/lr_max": max(rates)}
