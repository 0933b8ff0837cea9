"""Options of ``python train.py``: one flat ``TrainArgs`` for code, the same fields grouped for ``--help``.

``TrainArgs`` is what ``run_train`` / ``build_run`` take (and what tests and benchmarks construct with keyword
arguments). It inherits its fields from five option groups; ``TrainCommand`` nests the same groups, and tyro's
``OmitArgPrefixes`` keeps their flags flat (``--num-envs``, not ``--run.num-envs``), so the help lists run, relay,
logging, performance and discriminator options under their own headings with nothing typed twice. Options whose
default is resolved at run time (``None`` here) say what it resolves to (``help_behavior_hint``) instead of tyro's
"(default: None)".
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Literal

import tyro

from newton_skate import REPO_ROOT
from newton_skate.amp.runner_cfg import AMPRunnerCfg, DiscriminatorTrainingCfg
from newton_skate.cli import default_hint
from newton_skate.tasks import Gait

GPU_DEFAULT_ENVS = 4096
CPU_DEFAULT_ENVS = 64
CPU_DEFAULT_ITERATIONS = 10
"""A smoke-size CPU run (10-18 s per 64-env iteration on 2 cores, 2026-12-16); the paper's run needs a GPU."""
_AMP_DEFAULTS = {f.name: f.default for f in dataclasses.fields(DiscriminatorTrainingCfg)
                 if f.default is not dataclasses.MISSING}
_LEARNER_DEFAULTS = {f.name: f.default for f in dataclasses.fields(AMPRunnerCfg)
                     if f.default is not dataclasses.MISSING}




def _learner_default(name: str) -> object:
    return default_hint(_LEARNER_DEFAULTS[name], "INT")


def _amp_default(name: str) -> object:
    value = _AMP_DEFAULTS[name]
    return default_hint(f"{value:g}", "FLOAT") if isinstance(value, float) else default_hint(value, "INT")


@dataclass(kw_only=True)
class GaitOption:
    """The gait to train."""

    gait: Gait
    """Which gait pipeline (reference data, discriminator, policy, reward set) to train."""


@dataclass(kw_only=True)
class RunOptions:
    """What is simulated and for how long."""

    num_envs: Annotated[int | None, default_hint(f"{GPU_DEFAULT_ENVS} on a GPU, {CPU_DEFAULT_ENVS} on a CPU",
                                                 "INT")] = None
    """Parallel worlds (>= 1)."""
    max_iterations: Annotated[int | None, default_hint(f"{_LEARNER_DEFAULTS['max_iterations']} on a GPU, "
                                                   f"{CPU_DEFAULT_ITERATIONS} on a CPU", "INT")] = None
    """Learning iterations (>= 1)."""
    max_minutes: Annotated[float | None, default_hint("no budget", "FLOAT")] = None
    """Wall-clock budget: stop (save, export) after the iteration that ends past it, even before max_iterations."""
    num_steps_per_env: Annotated[int | None, _learner_default("num_steps_per_env")] = None
    """Rollout length per iteration and world."""
    wheel_model: str = "slices:9"
    """Wheel collision model: slices:1, slices:3, slices:9, slices:15 (the asset's), sphere, barrel or mesh."""
    motion_file: Annotated[Path | None, default_hint("the gait config's, data/motions/<gait>_glide.npz",
                                                     "PATH")] = None
    """Override the gait's reference dataset."""
    device: Annotated[str | None, default_hint("cuda:0 when available, else cpu", "STR")] = None
    """Warp/torch device, e.g. cuda:0 or cpu."""
    seed: int = 42
    """Seed; each distributed rank adds its rank."""


@dataclass(kw_only=True)
class RelayOptions:
    """Continue from a relay folder or checkpoint, hand the chunk over (docs/relay.md)."""

    resume: Annotated[Path | None, default_hint("a fresh run", "PATH")] = None
    """Resume from a relay folder policies/<gait> (networks, normalizers, counters) or a model_<it>.pt (+ optimizer)."""
    fresh_discriminator: Annotated[bool, tyro.conf.FlagCreatePairsOff] = False
    """With --resume: keep this run's untrained discriminator (network, AMP-window normalizer, optimizer) instead of
    the resumed one; the critic is refit to the first rollout's returns. For a D that separates the resumed policy
    from the reference so far that its style reward is flat (docs/amp.md, "A fresh discriminator on resume")."""
    handover: Annotated[Path | None, default_hint("no hand-over", "PATH")] = None
    """After training, hand the chunk over to this relay folder policies/<gait> (state, ONNX, evaluation, progress)."""
    handover_trials: int = 16
    """Trials per command of the hand-over evaluation."""
    handover_time_scale: float = 1.0
    """Time scale of the hand-over evaluation (< 1 shortens it; CPU tests)."""


@dataclass(kw_only=True)
class LoggingOptions:
    """Where the run folder, checkpoints and training curves go."""

    run_name: Annotated[str | None, default_hint("a timestamp, YYYY-MM-DD_HH-MM-SS", "STR")] = None
    """Run folder name under <log-root>/<gait>/; an existing non-empty folder is refused unless --overwrite."""
    overwrite: Annotated[bool, tyro.conf.FlagCreatePairsOff] = False
    """Delete an existing run folder of this --run-name first (two runs in one folder mix their checkpoints)."""
    log_root: Annotated[Path, tyro.conf.arg(help_behavior_hint="(default: logs/ in the repository)")] = (
        REPO_ROOT / "logs")
    """Root of the run folders: checkpoints, config.json and events go to <log-root>/<gait>/<run-name>/."""
    logger: Literal["tensorboard", "wandb", "neptune"] = "tensorboard"
    """Where rsl-rl writes the training curves: TensorBoard events in the run folder, or W&B / Neptune (accounts)."""
    save_interval: Annotated[int | None, _learner_default("save_interval")] = None
    """Write model_<it>.pt every this many iterations; the last iteration is always saved."""


@dataclass(kw_only=True)
class PerformanceOptions:
    """Multi-GPU, compilation and numeric precision."""

    distributed: bool = False
    """Multi-GPU with torchrun: one process per GPU, each with its own worlds (NCCL; gloo on CPU)."""
    torch_compile_mode: Annotated[Literal["default", "max-autotune-no-cudagraphs"] | None,
                                  default_hint("eager", "{default,max-autotune-no-cudagraphs}")] = None
    """torch.compile actor and critic through rsl-rl."""
    mixed_precision: bool = False
    """bf16 autocast in the PPO and discriminator updates (see ``PPOCfg.use_mixed_precision``)."""
    tf32: bool = True
    """Allow TF32 matmuls on GPU (policy, critic and discriminator updates); off for bit-exact GPU reruns."""


@dataclass(kw_only=True)
class DiscriminatorOptions:
    """How hard the AMP discriminator trains, set against saturation (DiscriminatorTrainingCfg fields; docs/amp.md)."""

    disc_updates: Annotated[int | None, _amp_default("num_updates_per_iteration")] = None
    """D mini-batches (optimizer steps) per iteration (DiscriminatorTrainingCfg.num_updates_per_iteration)."""
    disc_batch_size: Annotated[int | None, _amp_default("batch_size")] = None
    """Policy windows (and as many reference windows) per D mini-batch (DiscriminatorTrainingCfg.batch_size)."""
    disc_lr: Annotated[float | None, _amp_default("learning_rate")] = None
    """D learning rate (DiscriminatorTrainingCfg.learning_rate)."""
    disc_logit_reg: Annotated[float | None, _amp_default("logit_reg_weight")] = None
    """Weight of ||W_out||^2 of D's output layer added to L_D (DiscriminatorTrainingCfg.logit_reg_weight)."""
    disc_weight_decay: Annotated[float | None, _amp_default("weight_decay")] = None
    """Weight decay of D's hidden layers (DiscriminatorTrainingCfg.weight_decay)."""
    disc_output_weight_decay: Annotated[float | None, _amp_default("output_weight_decay")] = None
    """Weight decay of D's output layer (DiscriminatorTrainingCfg.output_weight_decay)."""


@dataclass(kw_only=True)
class ConfigOptions:
    """Any field of the gait config (``env.``) or the learner config (``ppo.``, ``amp.``, ...): see
    newton_skate/overrides.py and docs/cli.md."""

    overrides: Annotated[tuple[str, ...], tyro.conf.arg(name="set", metavar="KEY=VALUE"),
                         tyro.conf.UseAppendAction] = ()
    """KEY=VALUE, repeatable, e.g. --set ppo.learning_rate=1e-4 --set env.reset.speed_tolerance=inf; stored in
    config.json and the checkpoints, kept by a resumed run."""


OPTION_GROUPS = (RunOptions, RelayOptions, LoggingOptions, PerformanceOptions, DiscriminatorOptions, ConfigOptions)


@dataclass(kw_only=True)
class TrainArgs(ConfigOptions, DiscriminatorOptions, PerformanceOptions, LoggingOptions, RelayOptions, RunOptions,
                GaitOption):
    """Options of ``python train.py``, flat (every group's fields)."""


@dataclass(kw_only=True)
class TrainCommand(GaitOption):
    """The command line of ``train.py``: the option groups nested, so that ``--help`` shows one heading each."""

    run: RunOptions = field(default_factory=RunOptions)
    relay: RelayOptions = field(default_factory=RelayOptions)
    logging: LoggingOptions = field(default_factory=LoggingOptions)
    performance: PerformanceOptions = field(default_factory=PerformanceOptions)
    discriminator: DiscriminatorOptions = field(default_factory=DiscriminatorOptions)
    config: ConfigOptions = field(default_factory=ConfigOptions)
    verbose: Annotated[bool, tyro.conf.FlagCreatePairsOff] = False
    """Show library logs and full tracebacks (read before parsing, by newton_skate.cli.run_main)."""

    def to_args(self) -> TrainArgs:
        """The flat ``TrainArgs`` of this command line."""
        values = {"gait": self.gait}
        for group in (self.run, self.relay, self.logging, self.performance, self.discriminator, self.config):
            values |= {f.name: getattr(group, f.name) for f in dataclasses.fields(group)}
        return TrainArgs(**values)


TRAIN_EXAMPLES = """\
examples:
  python train.py --gait pump --max-iterations 3 --run-name quickstart     # CPU smoke run (64 envs)
  python train.py --gait push --num-envs 4096 --max-minutes 30              # GPU, 30-minute budget
  python train.py --gait pump --resume policies/pump --handover policies/pump --max-minutes 6   # a relay chunk
  python train.py --gait push --set ppo.learning_rate=1e-4 --set env.reset.speed_tolerance=0.05   # any config field"""
