"""``train.py``: build the env, the AMP-PPO runner and the reference data for one gait, then learn.

Output layout: ``logs/<gait>/<run>/`` with rsl-rl's checkpoints (``model_<it>.pt``) and TensorBoard events,
``config.json`` (the resolved env + learner + CLI config, written before the runner mutates its dict) and, at
the end, ``exported/policy.onnx`` + ``exported/policy_contract.json``. For the training relay
(``newton_skate/relay``) also ``iterations.jsonl`` (one summary per iteration) and ``relay_chunk.json`` (what this
chunk resumed from, its device, wall clock and iterations); ``--handover policies/<gait>`` hands the chunk over at
the end (state, ONNX, evaluation, a progress.csv row).
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import torch
import warp as wp

from newton_skate import REPO_ROOT
from newton_skate.robot.skate import WheelModel

GPU_DEFAULT_ENVS = 4096
CPU_DEFAULT_ENVS = 64
CPU_DEFAULT_ITERATIONS = 10
"""A smoke-size CPU run (~20-40 s of CPU per 64-env iteration, 2026-12-15); the paper's run needs a GPU."""
PROCESS_START = time.time()
"""Roughly when this process started (this module is imported first by train.py): the chunk's wall clock."""


@dataclass(kw_only=True)
class TrainArgs:
    """Options of ``python train.py``."""

    gait: Literal["pump", "push"]
    """Which gait pipeline (reference data, discriminator, policy, reward set) to train."""
    num_envs: int | None = None
    """Parallel worlds (>= 1); default 4096 on a GPU, 64 on CPU."""
    max_iterations: int | None = None
    """Learning iterations (>= 1); default: the learner config's (30000) on a GPU, 10 on CPU."""
    wheel_model: str = "slices:9"
    """Wheel collision model: slices:1, slices:3, slices:9, slices:15 (the asset's slice counts), sphere, barrel or
    mesh."""
    device: str | None = None
    """Warp/torch device, e.g. cuda:0 or cpu; default: CUDA when available."""
    seed: int = 42
    """Seed; each distributed rank adds its rank."""
    resume: Path | None = None
    """Resume from a relay folder (policies/<gait>: networks, normalizers, iteration, curriculum step, learning rate)
    or a checkpoint (model_<it>.pt: also both optimizers); the curriculum step counter is restored from both."""
    handover: Path | None = None
    """After training, hand the chunk over to this relay folder (policies/<gait>): state, ONNX, evaluation and a
    progress.csv row (newton_skate/relay/handover.py)."""
    handover_trials: int = 16
    """Trials per command of the hand-over evaluation."""
    handover_time_scale: float = 1.0
    """Time scale of the hand-over evaluation (< 1 shortens it; CPU tests)."""
    run_name: str | None = None
    """Run folder name under logs/<gait>/ (default: a timestamp)."""
    logger: Literal["tensorboard", "wandb", "neptune"] = "tensorboard"
    """Where rsl-rl writes the training curves: TensorBoard event files in the run folder, or W&B / Neptune
    (their packages and accounts needed)."""
    log_root: Path = REPO_ROOT / "logs"
    """Root of the run folders: checkpoints, config.json and events go to <log-root>/<gait>/<run-name>/."""
    motion_file: Path | None = None
    """Override the gait's reference dataset (default from the gait config)."""
    num_steps_per_env: int | None = None
    """Rollout length per iteration (default 24)."""
    save_interval: int | None = None
    """Write model_<it>.pt every this many iterations (default: the learner config's, 500); the last iteration is
    always saved."""
    distributed: bool = False
    """Multi-GPU with torchrun: one process per GPU, each with its own worlds (NCCL; gloo on CPU)."""
    max_minutes: float | None = None
    """Wall-clock budget: stop (save, export) after the iteration that ends past it, even before max_iterations."""
    torch_compile_mode: Literal["default", "max-autotune-no-cudagraphs"] | None = None
    """torch.compile actor and critic through rsl-rl (None: eager)."""
    mixed_precision: bool = False
    """bf16 autocast in the PPO and discriminator updates (see ``PPOCfg.use_mixed_precision``)."""
    tf32: bool = True
    """Allow TF32 matmuls on GPU (policy, critic and discriminator updates); off for bit-exact GPU reruns."""
    # Discriminator saturation controls (AMPCfg fields; None: the learner config's default; docs/amp.md)
    disc_updates: int | None = None
    """D mini-batches (optimizer steps) per iteration (AMPCfg.num_updates_per_iteration)."""
    disc_batch_size: int | None = None
    """Policy windows (and as many reference windows) per D mini-batch (AMPCfg.batch_size)."""
    disc_lr: float | None = None
    """D learning rate (AMPCfg.learning_rate)."""
    disc_logit_reg: float | None = None
    """Weight of ||W_out||^2 of D's output layer added to L_D (AMPCfg.logit_reg_weight)."""
    disc_weight_decay: float | None = None
    """Weight decay of D's hidden layers (AMPCfg.weight_decay)."""
    disc_output_weight_decay: float | None = None
    """Weight decay of D's output layer (AMPCfg.output_weight_decay)."""


DISCRIMINATOR_FLAGS = {
    "disc_updates": "num_updates_per_iteration",
    "disc_batch_size": "batch_size",
    "disc_lr": "learning_rate",
    "disc_logit_reg": "logit_reg_weight",
    "disc_weight_decay": "weight_decay",
    "disc_output_weight_decay": "output_weight_decay",
}
"""``TrainArgs`` field -> the ``AMPCfg`` field it overrides."""


def discriminator_overrides(args: TrainArgs) -> dict:
    """Return the ``AMPCfg`` fields set by the ``--disc-*`` flags; raise ``CliError`` naming a bad flag."""
    from newton_skate.cli import CliError

    overrides = {}
    for arg_name, cfg_name in DISCRIMINATOR_FLAGS.items():
        value = getattr(args, arg_name)
        if value is None:
            continue
        flag = "--" + arg_name.replace("_", "-")
        if cfg_name in ("num_updates_per_iteration", "batch_size"):
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise CliError(f"{flag} must be a positive integer, got {value}")
        elif cfg_name == "learning_rate":
            if not (math.isfinite(value) and value > 0):
                raise CliError(f"{flag} must be finite and > 0, got {value}")
        elif not (math.isfinite(value) and value >= 0):
            raise CliError(f"{flag} must be finite and >= 0, got {value}")
        overrides[cfg_name] = value
    return overrides


def resolve_device(args: TrainArgs) -> tuple[str, int, int]:
    """Return (device, local rank, world size) for this process."""
    world_size = int(os.environ.get("WORLD_SIZE", "1"))
    local_rank = int(os.environ.get("LOCAL_RANK", "0"))
    if args.distributed and world_size < 2:
        raise ValueError("--distributed needs torchrun with --nproc_per_node >= 2 (WORLD_SIZE is 1)")
    if not args.distributed and world_size > 1:
        raise ValueError("WORLD_SIZE > 1 (torchrun) but --distributed was not given")
    if args.device is not None:
        device = args.device
    elif wp.is_cuda_available():
        device = f"cuda:{local_rank}"
    else:
        device = "cpu"
    return device, local_rank, world_size


def build_run(args: TrainArgs):
    """Create (env, runner, dataset, log_dir) for ``args``; every input is validated with a clear message."""
    from newton_skate.amp.runner import SkateRunner
    from newton_skate.amp.runner_cfg import RUNNER_CFGS, build_train_cfg
    from newton_skate.env.contract import policy_contract
    from newton_skate.env.skate_env import SkateEnv
    from newton_skate.motion.dataset import MotionDataset
    from newton_skate.tasks import GAITS

    if args.gait not in GAITS:
        raise ValueError(f"unknown gait {args.gait!r}; choose one of {sorted(GAITS)}")
    WheelModel.parse(args.wheel_model)  # raises naming the model
    if args.max_minutes is not None and not args.max_minutes > 0:
        raise ValueError(f"max_minutes must be > 0, got {args.max_minutes}")
    disc_overrides = discriminator_overrides(args)
    device, rank, world_size = resolve_device(args)
    on_gpu = device.startswith("cuda")
    num_envs = args.num_envs if args.num_envs is not None else GPU_DEFAULT_ENVS if on_gpu else CPU_DEFAULT_ENVS
    if num_envs < 1:
        raise ValueError(f"num_envs must be >= 1, got {num_envs}")
    env_cfg = GAITS[args.gait]()
    motion_path = args.motion_file or (REPO_ROOT / env_cfg.amp.motion_file)
    dataset = MotionDataset(motion_path, device=device, seed=args.seed + rank)

    learner = RUNNER_CFGS[args.gait](env_cfg)  # AMP constants from the gait config's amp block
    learner.seed = args.seed + rank
    learner.logger = args.logger
    if args.max_iterations is not None:
        learner.max_iterations = args.max_iterations
    elif not on_gpu:
        learner.max_iterations = CPU_DEFAULT_ITERATIONS
    learner.amp = dataclasses.replace(learner.amp, **disc_overrides)
    learner.ppo.use_mixed_precision = args.mixed_precision
    learner.torch_compile_mode = args.torch_compile_mode
    if args.num_steps_per_env is not None:
        learner.num_steps_per_env = args.num_steps_per_env
    if args.save_interval is not None:
        learner.save_interval = args.save_interval
    run_name = args.run_name or datetime.datetime.now().strftime("%Y-%m-%d_%H-%M-%S")
    log_dir = Path(args.log_root) / args.gait / run_name

    torch.manual_seed(args.seed + rank)
    if on_gpu:
        torch.backends.cuda.matmul.allow_tf32 = args.tf32
        torch.backends.cudnn.allow_tf32 = args.tf32
    env = SkateEnv(
        env_cfg, num_envs=num_envs, wheel_model=args.wheel_model, device=device, seed=args.seed + rank, motion=dataset
    )
    contract = policy_contract(env)
    train_cfg = build_train_cfg(learner)
    if rank == 0:
        log_dir.mkdir(parents=True, exist_ok=True)
        resolved = {
            "args": {k: str(v) if isinstance(v, Path) else v for k, v in dataclasses.asdict(args).items()},
            "env": _jsonable(dataclasses.asdict(env_cfg)),
            "learner": _jsonable(train_cfg),
            "contract": contract,
            "num_envs": num_envs,
            "device": device,
            "world_size": world_size,
        }
        (log_dir / "config.json").write_text(json.dumps(resolved, indent=2, default=str))
    runner = SkateRunner(env, train_cfg, log_dir=str(log_dir) if rank == 0 else None, device=device, contract=contract)
    runner.alg.set_motion_reference(dataset)
    if args.resume is not None:
        runner.load_checked(args.resume)
    return env, runner, contract, log_dir, learner


def run_train(args: TrainArgs) -> Path:
    """Train one gait; return the log directory."""
    env, runner, contract, log_dir, learner = build_run(args)
    rank = int(os.environ.get("RANK", "0"))
    if rank == 0:
        print(
            f"[newton-skate] training {args.gait} glide: device {env.device}, {env.num_envs} envs"
            f"{' per rank' if args.distributed else ''}, wheel model {env.sim.wheel_model}, "
            f"{learner.max_iterations} iterations, log dir {log_dir}",
            flush=True,
        )
    budget_s = None if args.max_minutes is None else 60.0 * args.max_minutes
    chunk = None
    if rank == 0:
        from newton_skate.relay.handover import check_can_hand_over, start_chunk

        resumed = runner.loaded_state
        if args.handover is not None:
            check_can_hand_over(args.handover, resumed)
        chunk = start_chunk(log_dir, runner, env, resumed)
    try:
        runner.learn(learner.max_iterations, init_at_random_ep_len=True, time_budget_s=budget_s)
    except KeyboardInterrupt:
        if rank == 0:
            save_interrupted(runner, log_dir)
        raise
    if rank == 0:
        from newton_skate.amp.export import check_onnx_matches_torch, export_policy
        from newton_skate.relay.handover import finish_chunk, handover, process_wall_s

        exported = export_policy(runner, log_dir / "exported", contract)
        error = check_onnx_matches_torch(exported.onnx_path, runner)
        print(f"[newton-skate] exported {exported.onnx_path} (max |onnx - torch| = {error:.2e})", flush=True)
        finish_chunk(log_dir, chunk, runner, train_wall_s=process_wall_s())
        if args.handover is not None:
            handover(run_dir=log_dir, out_dir=args.handover, trials=args.handover_trials,
                     time_scale=args.handover_time_scale, device=env.device)
    return log_dir


def save_interrupted(runner, log_dir: Path) -> None:
    """Ctrl-C during ``learn``: save the current iteration's checkpoint and close the writer, so the run folder
    holds valid outputs to resume from."""
    if getattr(runner.logger, "writer", None) is None:
        return  # interrupted before rsl-rl opened the run (nothing of it to save)
    path = log_dir / f"model_{runner.current_learning_iteration}.pt"
    runner.save(str(path))
    writer = runner.logger.writer
    runner.logger.stop_logging_writer()
    if hasattr(writer, "close"):  # TensorBoard's SummaryWriter: flush the events file
        writer.close()
    print(f"[newton-skate] interrupted: saved {path} (resume with --resume {path})", flush=True)


def _jsonable(value):
    if dataclasses.is_dataclass(value):
        return _jsonable(dataclasses.asdict(value))
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if hasattr(value, "name") and hasattr(value, "value"):  # enums
        return value.name
    return value
