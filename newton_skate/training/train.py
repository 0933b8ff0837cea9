"""``train.py``: check the arguments, build the env, the AMP-PPO runner and the reference data for one gait,
resume, learn, export and hand over.

This is where training lives: the one module that composes the env (``env/``), the learner (``amp/``), the
reference data (``motion/``), the saved formats (``checkpoints/``) and the relay's hand-over (``relay/``); its
command line is ``train_args.py`` beside it.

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
from pathlib import Path

import torch
import warp as wp

from newton_skate import REPO_ROOT
from newton_skate.cli import CliError, MissingInputError, check_positive, first_line, library_output_hidden
from newton_skate.cli import resolve_device as resolve_device_flag
from newton_skate.training.train_args import CPU_DEFAULT_ENVS, CPU_DEFAULT_ITERATIONS, GPU_DEFAULT_ENVS, TrainArgs

DISCRIMINATOR_FLAGS = {
    "disc_updates": "num_updates_per_iteration",
    "disc_batch_size": "batch_size",
    "disc_lr": "learning_rate",
    "disc_logit_reg": "logit_reg_weight",
    "disc_weight_decay": "weight_decay",
    "disc_output_weight_decay": "output_weight_decay",
}
"""``TrainArgs`` field -> the ``DiscriminatorTrainingCfg`` field it overrides."""


def discriminator_overrides(args: TrainArgs) -> dict:
    """Return the ``DiscriminatorTrainingCfg`` fields set by the ``--disc-*`` flags; raise ``CliError`` naming a bad
    flag."""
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


def check_train_args(args) -> None:
    """Validate ``TrainArgs`` before anything is built; resolve ``--resume`` (a run folder → its latest
    checkpoint) in place."""
    from newton_skate.checkpoints.files import resolve_policy_source
    from newton_skate.robot.asset_check import check_wheel_model
    from newton_skate.tasks import GAITS

    if args.gait not in GAITS:
        raise CliError(f"--gait {args.gait!r}: choose one of {', '.join(GAITS)}")
    for flag, value in (("--num-envs", args.num_envs), ("--max-iterations", args.max_iterations),
                        ("--num-steps-per-env", args.num_steps_per_env), ("--save-interval", args.save_interval),
                        ("--handover-trials", getattr(args, "handover_trials", None))):
        check_positive(flag, value)
    for flag, value in (("--max-minutes", args.max_minutes),
                        ("--handover-time-scale", getattr(args, "handover_time_scale", None))):
        check_positive(flag, value, integer=False)
    if args.device is not None:
        args.device = resolve_device_flag(args.device)
    resolve_device(args)  # torchrun / --distributed consistency
    args.wheel_model = check_wheel_model(args.wheel_model)
    if args.motion_file is not None:
        check_motion_dataset(args.motion_file, gait=args.gait)
    if args.resume is not None:
        args.resume = resolve_policy_source(args.resume, gait=args.gait, flag="--resume")
    elif args.fresh_discriminator:
        raise CliError("--fresh-discriminator needs --resume (a fresh run's discriminator is untrained anyway)")
    if args.log_root.exists() and not args.log_root.is_dir():
        raise CliError(f"--log-root {args.log_root} is a file, not a folder")
    stored, args.overrides = resolve_overrides(args)
    # checked once: build_run reads what was resolved here instead of checking again (and reading the state again)
    from newton_skate.overrides import changed_env_overrides

    object.__setattr__(args, CHECKED, {"discriminator": discriminator_overrides(args),
                                       "changed_env": changed_env_overrides(stored, args.overrides)})


CHECKED = "_checked_by_check_train_args"
"""Attribute ``check_train_args`` leaves on the args it checked (with the resolved ``--disc-*`` overrides)."""
RESUME_WITHOUT_DISCRIMINATOR = {"actor": True, "critic": True, "optimizer": True, "iteration": True,
                                "discriminator": False, "discriminator_optimizer": False}
"""``load_cfg`` of a resume with ``--fresh-discriminator``: everything but D and its optimizer."""


def resolve_overrides(args) -> tuple[list[str], tuple[str, ...]]:
    """The resumed state's stored ``--set`` list ([] for a fresh run) and the run's: the stored overrides, then the
    given ones (a key given again takes its new value); each is checked against fresh configs here, before anything
    is built."""
    from newton_skate.amp.runner_cfg import amp_runner_cfg
    from newton_skate.checkpoints.files import stored_overrides
    from newton_skate.overrides import apply_overrides, merge_overrides, parse_override, sim_overrides
    from newton_skate.tasks import GAITS

    stored = stored_overrides(args.resume) if args.resume is not None else []
    texts = merge_overrides(stored, getattr(args, "overrides", ()))
    overrides = [parse_override(text) for text in texts]
    env_cfg = apply_overrides(GAITS[args.gait](), overrides, tree="env")
    apply_overrides(amp_runner_cfg(env_cfg), overrides, tree="learner")
    sim_overrides(texts)
    return stored, tuple(texts)


def check_motion_dataset(path: Path, *, gait: str | None = None, flag: str = "--motion-file") -> None:
    """Open an AMP dataset (``data/motions/<gait>_glide.npz``) and check it is one, of ``gait``."""
    import zipfile

    from newton_skate.motion.dataset import MotionDataset

    if Path(path).suffix.lower() != ".npz":
        raise CliError(f"{flag} {path}: expected an .npz AMP dataset (data/motions/<gait>_glide.npz); a GMR clip "
                       "becomes one with `python -m newton_skate.motion build --gait <gait> --source <clip>`")
    try:
        dataset = MotionDataset(path, device="cpu")
    except FileNotFoundError as error:
        raise MissingInputError(f"{flag}: {error}") from None
    except (ValueError, KeyError, OSError, zipfile.BadZipFile, EOFError) as error:
        raise CliError(f"{flag} {path}: not a newton-skate motion dataset ({type(error).__name__}: "
                       f"{first_line(error)}); build one with `python -m newton_skate.motion build`",
                       exit_code=1) from None
    if gait is not None and dataset.gait != gait:
        raise CliError(f"{flag} {path}: dataset of the {dataset.gait} gait, this run is --gait {gait}")


def build_run(args: TrainArgs):
    """Create (env, runner, dataset, log_dir) for ``args``; every input is validated with a clear message."""
    from newton_skate.amp.runner_cfg import amp_runner_cfg, build_train_cfg
    from newton_skate.checkpoints.runner import ResumableRunner
    from newton_skate.env.contract import policy_contract
    from newton_skate.env.skate_env import SkateEnv
    from newton_skate.motion.dataset import MotionDataset
    from newton_skate.overrides import apply_overrides, parse_override, sim_overrides
    from newton_skate.sim.config import SimConfig
    from newton_skate.tasks import GAITS

    if getattr(args, CHECKED, None) is None:  # built from code (tests, benchmarks), not through train.py's main
        check_train_args(args)
    disc_overrides = getattr(args, CHECKED)["discriminator"]
    device, rank, world_size = resolve_device(args)
    on_gpu = device.startswith("cuda")
    if not on_gpu and "OMP_NUM_THREADS" not in os.environ:
        # the learner's small MLPs gain nothing from intra-op threads, which then contend with Warp's CPU kernels:
        # a 64-world PPO update took ~13 s with torch's default threads, 0.4-0.5 s with one (2-core machine)
        torch.set_num_threads(1)
    num_envs = args.num_envs if args.num_envs is not None else GPU_DEFAULT_ENVS if on_gpu else CPU_DEFAULT_ENVS
    overrides = [parse_override(text) for text in args.overrides]
    env_cfg = apply_overrides(GAITS[args.gait](), overrides, tree="env")
    motion_path = args.motion_file or (REPO_ROOT / env_cfg.amp.motion_file)
    dataset = MotionDataset(motion_path, device=device, seed=args.seed + rank)
    if env_cfg.amp.reference_min_speed is not None:
        kept = dataset.restrict_reference(env_cfg.amp.reference_min_speed)
        if rank == 0:
            print(f"[newton-skate] discriminator reference: {kept} of {dataset.num_windows} windows move at >= "
                  f"{env_cfg.amp.reference_min_speed} m/s (amp.reference_min_speed)", flush=True)

    learner = amp_runner_cfg(env_cfg)  # AMP constants from the gait config's amp block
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
    apply_overrides(learner, overrides, tree="learner")  # --set wins over the dedicated flags
    run_name = args.run_name or datetime.datetime.now().strftime("%Y-%m-%d_%H-%M-%S")
    log_dir = Path(args.log_root) / args.gait / run_name

    torch.manual_seed(args.seed + rank)
    if on_gpu:
        torch.backends.cuda.matmul.allow_tf32 = args.tf32
        torch.backends.cudnn.allow_tf32 = args.tf32
    sim_cfg = SimConfig(num_worlds=num_envs, wheel_model=args.wheel_model, device=device,
                        **sim_overrides(args.overrides))
    env = SkateEnv(env_cfg, num_envs=num_envs, wheel_model=args.wheel_model, device=device, seed=args.seed + rank,
                   motion=dataset, sim_cfg=sim_cfg)
    contract = policy_contract(env)
    train_cfg = build_train_cfg(learner, env_cfg.actions.action_scale)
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
    with library_output_hidden():  # rsl-rl's "Resolved observation sets" and both networks (40 lines)
        runner = ResumableRunner(env, train_cfg, log_dir=str(log_dir) if rank == 0 else None, device=device,
                                 contract=contract)
    _hide_code_state_lines(runner.logger)
    runner.config_overrides = list(args.overrides)
    runner.alg.set_motion_reference(dataset)
    if args.resume is not None:
        fresh_d = args.fresh_discriminator
        runner.load_checked(args.resume, load_cfg=RESUME_WITHOUT_DISCRIMINATOR if fresh_d else None)
        changed = getattr(args, CHECKED)["changed_env"]
        if fresh_d and rank == 0:
            print("[newton-skate] --fresh-discriminator: the discriminator, its AMP-window normalizer and "
                  "optimizer start untrained; the critic is refit to the first rollout's returns", flush=True)
        if (changed or fresh_d) and learner.refit_value_on_resume:  # a new D changes the style reward as well
            runner.alg.value_refit_pending = True
            if rank == 0 and changed:
                print(f"[newton-skate] the resume changes {', '.join(changed)}: the critic is refit to the first "
                      "rollout's returns (refit_value_on_resume)", flush=True)
    return env, runner, contract, log_dir, learner


def _hide_code_state_lines(logger) -> None:
    """rsl-rl prints "Storing git diff for ... in: ..." when ``learn`` opens its writer: hide it unless --verbose
    (the diff is still written to ``<run>/git/``; the per-iteration block stays)."""
    store = logger._store_code_state

    def store_quietly() -> list[str]:
        with library_output_hidden():
            return store()

    logger._store_code_state = store_quietly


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
        if resumed is not None:
            print(f"[newton-skate] {resume_summary(resumed)}", flush=True)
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


UNTRAINED_INTERRUPT = ("[newton-skate] interrupted before the first update finished: nothing saved (the weights were "
                       "still the untrained initial ones)")


def save_interrupted(runner, log_dir: Path) -> None:
    """Ctrl-C during ``learn``: save the last finished iteration's checkpoint and close the writer, so the run
    folder holds valid outputs to resume from. Before the first update of a fresh run there is nothing worth
    resuming (the weights are the random initial ones): nothing is saved and train.py removes the folder."""
    if getattr(runner.logger, "writer", None) is None:
        # interrupted before rsl-rl opened the run (e.g. in the normalizer warm-up): nothing of it to save
        if runner.iterations_done == 0:
            print(UNTRAINED_INTERRUPT, flush=True)
        return
    writer = runner.logger.writer
    runner.logger.stop_logging_writer()
    if hasattr(writer, "close"):  # TensorBoard's SummaryWriter: flush the events file
        writer.close()
    if runner.iterations_done == 0:
        print(UNTRAINED_INTERRUPT, flush=True)
        return
    path = log_dir / f"model_{runner.current_learning_iteration}.pt"
    runner.save(str(path))
    print(f"[newton-skate] interrupted: saved {path} after {runner.iterations_done} iterations (resume with "
          f"--resume {path})", flush=True)


def resume_summary(resumed: dict) -> str:
    """One line saying what a resumed run continues from: iterations done, env steps so far, relay hand-over.

    ``resumed`` is ``SkateRunner.loaded_state``: a relay state's (``iteration``, ``relay``: hand-overs, total env
    steps) or a checkpoint's metadata (``iterations_done``; its env steps come from the ``iterations.jsonl`` of
    the run folder it was saved in, when there is one).
    """
    source = Path(resumed["source"])
    relay = resumed.get("relay") or {}
    iterations = resumed.get("iteration", resumed.get("iterations_done"))
    env_steps = relay.get("total_env_steps")
    if env_steps is None:
        env_steps = _env_steps_in_run(source.parent, iterations)
    parts = [f"{iterations} iterations done" if iterations is not None else "iteration unknown",
             f"{env_steps:,} env steps" if env_steps is not None else "env steps not recorded"]
    if relay:
        parts.append(f"relay hand-over {relay.get('hand_overs')} (run {relay.get('last_run')}, "
                     f"{relay.get('date_utc')})")
    if "sim_step_counter" in resumed:
        parts.append(f"curriculum step {resumed['sim_step_counter']:,}")
    if "learning_rate" in resumed:
        parts.append(f"learning rate {resumed['learning_rate']:.2e}")
    return f"resumed from {source}: " + ", ".join(parts)


def _env_steps_in_run(run_dir: Path, iterations: int | None) -> int | None:
    """Env steps of the first ``iterations`` iterations logged in ``run_dir/iterations.jsonl`` (None: no log)."""
    from newton_skate.amp.iteration_log import ITERATIONS_FILENAME, read_iterations

    if iterations is None or not (run_dir / ITERATIONS_FILENAME).is_file():
        return None
    rows = read_iterations(run_dir)
    return int(sum(row.get("env_steps", 0) for row in rows if row.get("iteration", 0) < iterations))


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
