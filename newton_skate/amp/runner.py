"""rsl-rl's ``OnPolicyRunner`` with three additions: gloo on CPU for multi-process runs, checkpoints that
carry the policy contract so a checkpoint from another gait or observation layout is refused, and an optional
wall-clock budget (``learn(..., time_budget_s=...)``) that ends training after the iteration that crosses it."""

from __future__ import annotations

import os
import time
from pathlib import Path

import torch
from rsl_rl.runners import OnPolicyRunner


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
        if time_budget_s is None:
            super().learn(num_learning_iterations, init_at_random_ep_len)
            return
        if time_budget_s <= 0:
            raise ValueError(f"time_budget_s must be > 0, got {time_budget_s}")
        deadline = time.monotonic() + time_budget_s
        log_iteration = self.logger.log

        def log_then_check(*args, **kwargs):
            log_iteration(*args, **kwargs)
            stop = time.monotonic() >= deadline
            if self.is_distributed:
                flag = torch.tensor([float(stop)], device=self.device)
                torch.distributed.broadcast(flag, src=0)
                stop = flag.item() > 0
            if stop:
                raise _TimeBudgetReached

        self.logger.log = log_then_check
        try:
            super().learn(num_learning_iterations, init_at_random_ep_len)
        except _TimeBudgetReached:
            if self.logger.writer is not None:
                self.save(os.path.join(self.logger.log_dir, f"model_{self.current_learning_iteration}.pt"))
                self.logger.stop_logging_writer()
        finally:
            self.logger.log = log_iteration

    def save(self, path: str, infos: dict | None = None) -> None:
        """Save rsl-rl's checkpoint with the gait, wheel model and layout signature in ``infos``."""
        infos = dict(infos or {})
        infos["newton_skate"] = {
            "gait": self.contract["gait"],
            "wheel_model": self.contract["wheel_model"],
            "layout_signature": self.contract["layout_signature"],
        }
        super().save(path, infos)

    def load_checked(self, path: str | Path, load_cfg: dict | None = None) -> dict:
        """Load a checkpoint after checking it exists and matches this run's gait and observation layout."""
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

    rsl-rl logs the git diff of ``rsl_rl.__file__``, which is a pip install here: it printed "Could not find git
    repository" and left an empty ``git/`` folder per run. Keep only paths inside a git checkout (this repository
    when it is one); with none, skip the hook so no empty folder is made.
    """
    import git

    from newton_skate import REPO_ROOT

    checkouts = []
    for path in (str(REPO_ROOT), *logger.git_status_repos):
        try:
            git.Repo(path, search_parent_directories=True)
        except Exception:  # not a checkout (InvalidGitRepositoryError, NoSuchPathError, git missing)
            continue
        checkouts.append(path)
    logger.git_status_repos = checkouts
    if not checkouts:
        logger._store_code_state = list  # rsl-rl's hook returns the files to upload: none
