"""rsl-rl's ``OnPolicyRunner`` with these additions: gloo on CPU for multi-process runs, checkpoints that
carry the policy contract so a checkpoint from another gait or observation layout is refused, an optional
wall-clock budget (``learn(..., time_budget_s=...)``) that ends training after the iteration that crosses it,
training state that survives a resume (the env's curriculum simulation-step counter and PPO's adaptive learning
rate are stored in every checkpoint and restored on load), and a per-iteration summary
(``<log_dir>/iterations.jsonl``: episode length, termination shares, task/style reward, D(ref), D(pi), action std,
learning rate, throughput).

The learner reads and writes only its own checkpoints (``model_<it>.pt``); other saved formats are loaded from
the floors above it (``newton_skate/checkpoints/runner.py``)."""

from __future__ import annotations

import dataclasses
import math
import os
import time
from pathlib import Path

import numpy as np
import torch
from rsl_rl.runners import OnPolicyRunner

from newton_skate.amp.iteration_log import append_iteration


class CheckpointMismatchError(ValueError):
    """The checkpoint was trained for another gait or observation layout."""


class _TimeBudgetReached(Exception):
    """Raised from the logging hook to leave rsl-rl's iteration loop once the wall-clock budget is spent."""




class SkateRunner(OnPolicyRunner):
    """``OnPolicyRunner`` whose checkpoints record (and check) the policy contract's layout signature."""

    def __init__(self, env, train_cfg: dict, log_dir: str | None = None, device: str = "cpu", *, contract: dict):
        self.contract = contract
        super().__init__(env, train_cfg, log_dir=log_dir, device=device)
        _log_code_state_of_checkouts_only(self.logger)
        self.iterations_done = 0
        """Learning iterations completed (over all resumed chunks); the next one has this index in a relay."""
        self.loaded_state: dict | None = None
        """Metadata of the state this runner was resumed from (relay folder or checkpoint), None for a fresh run."""
        self.config_overrides: list[str] = []
        """``train.py --set`` overrides of this run, saved in every checkpoint (a resume applies them again)."""
        per_action = train_cfg.get("init_std_per_action")
        if per_action is not None:
            self._set_initial_std(per_action)

    def _set_initial_std(self, per_action: list[float]) -> None:
        """Set the actor's (scalar-parameterized) std per action; a resume then loads the trained one over it."""
        distribution = self.alg.actor.distribution
        param = getattr(distribution, "std_param", None)
        if param is None or param.shape != (len(per_action),):
            raise ValueError(f"init_std_per_action needs a scalar-std Gaussian actor with {len(per_action)} outputs")
        values = torch.as_tensor(per_action, dtype=param.dtype, device=param.device)
        if not torch.all(torch.isfinite(values) & (values > 0)):
            raise ValueError(f"init_std_per_action must be finite and > 0, got {per_action}")
        with torch.no_grad():
            param.copy_(values)

    def warm_up_normalizers(self, steps: int) -> int:
        """Fit the actor's and critic's observation normalizers on ``steps`` env steps of the current policy, before
        the first update; return the observations used (0: nothing to do, already fitted or not normalizing).

        rsl-rl updates the normalizers after the epochs, so a fresh run's first update trains on raw inputs and the
        first fit then shifts the mean action (KL 2-15 at iteration 0). The warm-up steps are not learned from."""
        normalizer = getattr(self.alg.actor, "obs_normalizer", None)
        if steps <= 0 or normalizer is None or not hasattr(normalizer, "count") or int(normalizer.count) > 0:
            return 0
        seen = []
        curriculum_step = self.sim_step_counter  # the warm-up is not training: the curricula do not advance
        with torch.inference_mode():
            obs = self.env.get_observations().to(self.device)
            for _ in range(steps):
                actions = self.alg.act(obs)
                obs, _, _, _ = self.env.step(actions.to(self.env.device))
                obs = obs.to(self.device)
                seen.append(obs)
        batch = torch.cat([o.clone() for o in seen]) if len(seen) > 1 else seen[0].clone()
        self.alg.actor.update_normalization(batch)
        self.alg.critic.update_normalization(batch)
        self.sim_step_counter = curriculum_step
        return int(batch.batch_size[0])

    # ------------------------------------------------------------------ resumable training state

    @property
    def sim_step_counter(self) -> int:
        """The env's curriculum simulation step (``env.curriculum_step``, kernels/curriculum.py)."""
        return int(self._curriculum_env().curriculum_step)

    @sim_step_counter.setter
    def sim_step_counter(self, value: int) -> None:
        value = int(value)
        if not 0 <= value < 2**31:
            raise ValueError(f"sim_step_counter must be in [0, 2^31), got {value}")
        self._curriculum_env().curriculum_step = value

    def _curriculum_env(self):
        """The env, if it exposes the curriculum's simulation step (SkateEnv's ``curriculum_step`` property)."""
        if not hasattr(self.env, "curriculum_step"):
            raise TypeError(f"{type(self.env).__name__} has no curriculum_step (the curriculum's simulation step)")
        return self.env

    def set_learning_rate(self, learning_rate: float) -> None:
        """Set PPO's current (adaptive-schedule) learning rate in the algorithm and every optimizer group."""
        if not (math.isfinite(learning_rate) and learning_rate > 0):
            raise ValueError(f"learning rate must be finite and > 0, got {learning_rate}")
        self.alg.learning_rate = float(learning_rate)
        for group in self.alg.optimizer.param_groups:
            group["lr"] = float(learning_rate)

    def training_state(self) -> dict:
        """The non-network training state a resume must restore (JSON-ready)."""
        return {
            "sim_step_counter": self.sim_step_counter,
            "learning_rate": float(self.alg.learning_rate),
            "iterations_done": int(self.iterations_done),
        }

    def _configure_multi_gpu(self) -> None:
        """rsl-rl's multi-GPU setup (NCCL, one process per GPU), with gloo when running on CPU (tests)."""
        world_size = int(os.getenv("WORLD_SIZE", "1"))
        if world_size > 1 and not str(self.device).startswith("cuda"):
            self.gpu_world_size = world_size
            self.is_distributed = True
            self.gpu_local_rank = int(os.getenv("LOCAL_RANK", "0"))
            self.gpu_global_rank = int(os.getenv("RANK", "0"))
            self.cfg["multi_gpu"] = {
                "global_rank": self.gpu_global_rank,
                "local_rank": self.gpu_local_rank,
                "world_size": world_size,
            }
            if not torch.distributed.is_initialized():
                torch.distributed.init_process_group("gloo", rank=self.gpu_global_rank, world_size=world_size)
            return
        super()._configure_multi_gpu()

    def learn(
        self, num_learning_iterations: int, init_at_random_ep_len: bool = False, *, time_budget_s: float | None = None
    ) -> None:
        """rsl-rl's ``learn``; with ``time_budget_s`` it stops after the first iteration that ends past the budget
        and then saves and closes the writer exactly as rsl-rl does at the end of a full run.

        The budget is checked after rsl-rl has logged the iteration (its loop has no other hook); in a
        distributed run rank 0 decides and broadcasts, so every rank leaves at the same iteration.
        """
        if time_budget_s is not None and time_budget_s <= 0:
            raise ValueError(f"time_budget_s must be > 0, got {time_budget_s}")
        deadline = None if time_budget_s is None else time.monotonic() + time_budget_s
        log_iteration = self.logger.log
        started = time.monotonic()

        def log_then_check(*args, **kwargs):
            self.iterations_done = int(kwargs["it"]) + 1
            summary = None
            if self.logger.writer is not None:
                self._hand_over_iteration_statistics()
                summary = self._iteration_summary(**kwargs)
            log_iteration(*args, **kwargs)
            if summary is not None:
                summary["elapsed_s"] = time.monotonic() - started
                append_iteration(self.logger.log_dir, summary)
            if deadline is None:
                return
            stop = time.monotonic() >= deadline
            if self.is_distributed:
                flag = torch.tensor([float(stop)], device=self.device)
                torch.distributed.broadcast(flag, src=0)
                stop = flag.item() > 0
            if stop:
                raise _TimeBudgetReached

        self.logger.log = log_then_check
        if self.cfg.get("normalizer_warmup_steps") and self.iterations_done == 0:
            self.warm_up_normalizers(int(self.cfg["normalizer_warmup_steps"]))
        try:
            super().learn(num_learning_iterations, init_at_random_ep_len)
        except _TimeBudgetReached:
            if self.logger.writer is not None:
                self.save(os.path.join(self.logger.log_dir, f"model_{self.current_learning_iteration}.pt"))
                self.logger.stop_logging_writer()
        finally:
            self.logger.log = log_iteration

    def _hand_over_iteration_statistics(self) -> None:
        """Give rsl-rl's logger the learner's statistics of the iteration (``AMPPPO.iteration_statistics``: AMP/*,
        Reward/*, PPO/*) as one more entry of its episode extras, a dict of the runner's own.

        The logger writes every ``"/"`` key of those entries under its own name to TensorBoard and the console (the
        mean over the entries that hold it: here the one value), and ``iterations.jsonl``'s ``episode`` is built
        from the same list, so both show the same keys. Nothing is written into the env's ``extras``."""
        statistics = getattr(self.alg, "iteration_statistics", None)
        if statistics:
            self.logger.ep_extras.append(dict(statistics))

    def _iteration_summary(self, *, it: int, collect_time: float, learn_time: float, loss_dict: dict,
                           learning_rate: float, action_std: torch.Tensor, **_) -> dict:
        """One JSON line per iteration: the numbers the relay's progress.csv is made of (rank 0 only)."""
        logger = self.logger
        summary = {"iteration": int(it), "collect_s": float(collect_time), "learn_s": float(learn_time),
                   "env_steps": int(self.cfg["num_steps_per_env"] * self.env.num_envs * logger.gpu_world_size),
                   "learning_rate": float(learning_rate), "action_std": float(action_std.mean().item()),
                   "sim_step_counter": self.sim_step_counter}
        summary["losses"] = {k: float(v) for k, v in loss_dict.items()}
        refit = getattr(self.alg, "last_value_refit", None)
        if refit is not None:  # logged once, with the iteration whose returns it was fitted to
            self.alg.last_value_refit = None
            summary["value_refit"] = dataclasses.asdict(refit)
            print(f"[newton-skate] {refit.summary()}", flush=True)
        if len(logger.lenbuffer) > 0:
            summary["mean_episode_length_steps"] = float(np.mean(logger.lenbuffer))
            summary["mean_episode_return"] = float(np.mean(logger.rewbuffer))
        # mean over the rollout's steps of each episode log entry, with one device-to-host copy for all keys
        keys = list(dict.fromkeys(k for step in logger.ep_extras for k in step))
        means = [torch.stack([torch.as_tensor(step[k], device=self.device).float().mean()
                              for step in logger.ep_extras if k in step]).mean() for k in keys]
        summary["episode"] = dict(zip(keys, torch.stack(means).tolist(), strict=True)) if keys else {}
        return summary

    def save(self, path: str, infos: dict | None = None) -> None:
        """Save rsl-rl's checkpoint with the gait, wheel model, layout signature and the training state
        (curriculum simulation step, current learning rate) in ``infos``."""
        infos = dict(infos or {})
        infos["newton_skate"] = {
            "gait": self.contract["gait"],
            "wheel_model": self.contract["wheel_model"],
            "layout_signature": self.contract["layout_signature"],
            "overrides": list(self.config_overrides),
            **self.training_state(),
        }
        super().save(path, infos)

    def load(self, path: str, load_cfg: dict | None = None, strict: bool = True,
             map_location: str | None = None) -> dict:
        """rsl-rl's ``load``; when the iteration is loaded (a resume), also the curriculum simulation step and the
        learning rate saved in ``infos`` (checkpoints written before they were saved keep the fresh values)."""
        infos = super().load(path, load_cfg=load_cfg, strict=strict, map_location=map_location)
        meta = (infos or {}).get("newton_skate") or {}
        if load_cfg is None or load_cfg.get("iteration"):
            if "sim_step_counter" in meta:
                self.sim_step_counter = meta["sim_step_counter"]
            if "learning_rate" in meta and (load_cfg is not None and not load_cfg.get("optimizer")):
                self.set_learning_rate(meta["learning_rate"])
            # model_<it>.pt is written after iteration ``it``: it + 1 are complete (rsl-rl resumes at ``it``)
            self.iterations_done = int(self.current_learning_iteration) + 1
            self.loaded_state = {"source": str(path), **meta}
        return infos

    def load_checked(self, path: str | Path, load_cfg: dict | None = None) -> dict:
        """Load a checkpoint file after checking that it exists and matches this run's gait and observation
        layout."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"checkpoint {path} does not exist")
        check_checkpoint(path, self.contract)
        return self.load(str(path), load_cfg=load_cfg, map_location=self.device)


def check_checkpoint(path: Path, contract: dict) -> None:
    """Raise ``CheckpointMismatchError`` if ``path`` was written for another gait or layout."""
    saved = torch.load(path, weights_only=False, map_location="cpu")
    meta = (saved.get("infos") or {}).get("newton_skate")
    if meta is None:
        raise CheckpointMismatchError(f"{path}: not a newton-skate checkpoint (no gait/layout metadata)")
    if meta["gait"] != contract["gait"]:
        raise CheckpointMismatchError(
            f"{path}: checkpoint is for gait {meta['gait']!r}, this run trains {contract['gait']!r}"
        )
    if meta["layout_signature"] != contract["layout_signature"]:
        raise CheckpointMismatchError(
            f"{path}: observation/action layout {meta['layout_signature']} differs from this run's "
            f"{contract['layout_signature']} (history length, terms, joints or action scales changed)"
        )


def _log_code_state_of_checkouts_only(logger) -> None:
    """Point rsl-rl's code-state hook (``<log_dir>/git/<repo>.diff``) at the newton-skate checkout.

    rsl-rl logs the git diff of the repository around ``rsl_rl.__file__``, a pip install: that printed "Could not
    find git repository" and left an empty ``git/`` folder per run, or, with Python itself inside a git checkout
    (pyenv), logged that unrelated repository. Keep only paths that a git checkout tracks (this repository when
    it is one); with none, skip the hook so no empty folder is made.
    """
    import newton_skate

    checkouts = [path for path in (str(newton_skate.REPO_ROOT), *logger.git_status_repos) if _tracked_by_git(path)]
    logger.git_status_repos = checkouts
    if not checkouts:
        logger._store_code_state = list  # rsl-rl's hook returns the files to upload: none


def _tracked_by_git(path: str) -> bool:
    """True if ``path`` (a file or folder) is tracked by the git checkout around it."""
    import git

    try:
        repo = git.Repo(path, search_parent_directories=True)
        repo.git.ls_files("--error-unmatch", path)
    except Exception:  # no checkout, untracked (a pip install inside one), or no git executable
        return False
    return True
