"""Evaluate a skating policy with the paper's protocols: ``python evaluate.py --gait pump|push [options]``.

``--checkpoint logs/pump/<run>/model_<it>.pt`` (or the run folder; omit for an untrained policy), ``--protocols
pump-sweep pump-long-horizon``, ``--engine newton|mujoco`` (MuJoCo sim2sim: the default for push). On a CPU the
default is a smoke size: one trial per command / grid cell, every duration x 0.25 (a few minutes); ``--full`` runs
the paper's size. ``--help`` lists every option (newton_skate/eval/evaluation.py); docs/evaluation.md explains the
protocols and outputs.
"""

from __future__ import annotations

import tyro

from newton_skate.cli import VERBOSE_HELP, dataclass_flags, one_line_parse_errors, run_main


def main(argv: list[str]) -> None:
    """Parse the command line, validate it (before anything is built) and evaluate."""
    from newton_skate.eval.evaluation import EVAL_EXAMPLES, EvalArgs, run_evaluation

    with one_line_parse_errors(flags=dataclass_flags(EvalArgs)):  # a mistyped flag gets a "did you mean"
        args = tyro.cli(EvalArgs, args=argv, prog="python evaluate.py", config=(tyro.conf.AvoidSubcommands,),
                        description=f"Evaluate one gait's policy with the paper's protocols. {VERBOSE_HELP}\n\n"
                                    f"{EVAL_EXAMPLES}")
    run_evaluation(args)


if __name__ == "__main__":
    run_main(main)
