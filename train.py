"""Train a roller-skating policy with AMP-PPO: ``python train.py --gait pump|push [options]``.

``--help`` lists every option (newton_skate/training/train.py). On a CPU the default is a small run (64 envs,
10 iterations); the full run is ``--num-envs 4096`` (the GPU default) and 30000 iterations. Multi-GPU:
``torchrun --nproc_per_node=N train.py --gait pump --distributed``.
"""

from __future__ import annotations

import contextlib
import datetime
import os

import tyro

from newton_skate.cli import (
    VERBOSE_HELP,
    claim_run_folder,
    dataclass_flags,
    one_line_parse_errors,
    remove_on_failure,
    run_main,
    say,
)


def main(argv: list[str]) -> None:
    """Parse and validate the command line (before anything is built), then train."""
    from newton_skate.training import train as training
    from newton_skate.training.train_args import TRAIN_EXAMPLES, TrainCommand

    with one_line_parse_errors(flags=dataclass_flags(TrainCommand)):  # a mistyped flag gets a "did you mean"
        command = tyro.cli(TrainCommand, args=argv, prog="python train.py",
                           config=(tyro.conf.AvoidSubcommands, tyro.conf.OmitArgPrefixes),
                           description=f"Train one gait with AMP-PPO. {VERBOSE_HELP}\n\n{TRAIN_EXAMPLES}")
    args = command.to_args()
    training.check_train_args(args)
    device, _, _ = training.resolve_device(args)
    rank0 = int(os.environ.get("RANK", "0")) == 0
    args.run_name = args.run_name or datetime.datetime.now().strftime("%Y-%m-%d_%H-%M-%S")
    run_dir = args.log_root / args.gait / args.run_name
    if rank0:  # the other ranks write nothing there (and would race rank 0's deletion)
        claim_run_folder(run_dir, overwrite=args.overwrite, resume=args.resume)
    if device == "cpu" and rank0 and (args.num_envs is None or args.max_iterations is None):
        say(f"CPU run: {args.num_envs or training.CPU_DEFAULT_ENVS} envs x "
            f"{args.max_iterations or training.CPU_DEFAULT_ITERATIONS} iterations (CPU defaults: "
            f"{training.CPU_DEFAULT_ENVS} envs, {training.CPU_DEFAULT_ITERATIONS} iterations, a smoke-size run; "
            "rsl-rl prints an ETA after every iteration). The paper's size is --num-envs 4096 --max-iterations "
            "30000, on a GPU.")
    with remove_on_failure(run_dir, keep="model_*.pt") if rank0 else contextlib.nullcontext():
        training.run_train(args)


if __name__ == "__main__":
    run_main(main)
