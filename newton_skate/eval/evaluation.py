"""``evaluate.py``: run the evaluation protocols of one gait on one policy and write the report.

Output layout: ``eval/<gait>/<run>/`` with ``metrics.json``, ``report.md``, the PNG figures and
``recordings/<protocol>.rrd``; with the MuJoCo engine also ``policy/policy.onnx`` + ``policy_contract.json``
(the exported policy the MuJoCo runner executes). ``<run>`` defaults to ``<training run>_<checkpoint>`` or
``untrained``.

Choices:
- Engine: Push Glide's velocity table is the paper's MuJoCo test, so ``--gait push`` runs the MuJoCo sim2sim
  by default (Newton first, then the exported policy in MuJoCo, reported side by side); Pump Glide defaults to
  Newton only. ``--engine newton`` / ``--engine mujoco`` choose explicitly.
- Size: the full protocols (64 or 16 trials per command, 576 worlds for the Pump sweep, a 100 s long-horizon
  run) take hours on a CPU, so on a CPU the default is a smoke-size check: one trial per command / grid cell and
  every duration x 0.25 (20 s protocols become 5 s, the 100 s one 25 s), a few minutes on 2 cores. Its numbers
  check the pipeline, not the policy; ``--full`` runs the paper's size anyway, ``--trials`` / ``--time-scale``
  set either by hand.
- Everything is validated before an environment is built; a run that fails or is interrupted before its first
  protocol finishes leaves no output folder, a later interruption writes the report of the finished protocols
  (``meta.interrupted``) and closes the recordings.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

import tyro

from newton_skate import REPO_ROOT
from newton_skate.cli import default_hint
from newton_skate.eval.protocols import PROTOCOLS, ProtocolName, ProtocolOptions
from newton_skate.tasks import GAITS, Gait

CPU_DEFAULT_TRIALS = 1
"""Trials per command / grid cell on a CPU unless ``--full`` or ``--trials`` (the protocols' own: 64 or 16)."""
CPU_DEFAULT_TIME_SCALE = 0.25
"""Duration scale on a CPU unless ``--full`` or ``--time-scale`` (1 on a GPU)."""
PROTOCOLS_HELP = "Protocols to run, of this gait: " + "; ".join(
    f"{' '.join(entry.protocols)} ({gait})" for gait, entry in GAITS.items()) + "."
"""``--protocols`` help: the choices, per gait (another gait's protocol is refused)."""
ENGINES_HINT = ", ".join(f"{entry.eval_engine} for {gait}" for gait, entry in GAITS.items())
"""``--engine`` default, per gait (``GaitEntry.eval_engine``: Push Glide's velocity table is the paper's MuJoCo test,
Sec. V)."""
EVAL_EXAMPLES = """\
examples:
  python evaluate.py --gait pump                                          # untrained, CPU smoke size
  python evaluate.py --gait pump --checkpoint policies/pump               # the shipped relay policy
  python evaluate.py --gait push --checkpoint logs/push/<run> --engine newton   # a run's latest, Newton only
  python evaluate.py --gait pump --checkpoint logs/pump/<run>/model_<it>.pt --protocols pump-sweep --full"""
"""Shown by ``evaluate.py --help`` (as ``TRAIN_EXAMPLES`` by ``train.py --help``)."""


@dataclass(kw_only=True)
class EvalArgs:
    """Options of ``python evaluate.py``."""

    gait: Gait
    """Which gait's policy and protocols."""
    checkpoint: Annotated[str | None, default_hint("an untrained policy", "PATH")] = None
    """logs/<gait>/<run>/model_<it>.pt, its run folder (its latest checkpoint), a relay folder policies/<gait>, or
    ``untrained`` (a freshly initialised policy)."""
    engine: Annotated[Literal["newton", "mujoco"] | None, default_hint(ENGINES_HINT,
                                                                      "{newton,mujoco}")] = None
    """``newton``: the Newton env only; ``mujoco``: also the exported ONNX policy in MuJoCo (sim2sim), both
    reported (the paper's Push Glide table is its MuJoCo test)."""
    protocols: Annotated[tuple[ProtocolName, ...] | None, default_hint("all of the gait's", "PROTOCOL [PROTOCOL ...]"),
                         tyro.conf.arg(help=PROTOCOLS_HELP)] = None
    """Protocols to run (``PROTOCOLS_HELP``: each gait's, from the registry)."""
    trials: Annotated[int | None, default_hint("each protocol's, 64 or 16; 1 on a CPU unless --full", "INT")] = None
    """Trials per command / grid cell."""
    time_scale: Annotated[float | None, default_hint(f"1; {CPU_DEFAULT_TIME_SCALE} on a CPU unless --full",
                                                     "FLOAT")] = None
    """Multiply every protocol duration (0.05 turns 20 s into 1 s: smoke tests)."""
    full: bool = False
    """Run the paper-sized protocols on a CPU too (the default on a GPU). Pump's sweep and 100 s profile in Newton
    took 31 min on 2 cores (2026-12-24); the other protocols have not been timed at full size on a CPU."""
    wheel_model: str = "slices:9"
    """Wheel collision model: slices:1, slices:3, slices:9, slices:15 (the asset's), sphere, barrel or mesh."""
    sim: Annotated[tuple[str, ...], default_hint("the training settings", "NAME=VALUE [NAME=VALUE ...]")] = ()
    """Simulator options of the Newton run, each ``name=value`` of a ``SimConfig`` field (e.g.
    ``contact_solimp_dmin=0.95 contact_solimp_dmax=0.99``): a trained policy under other physics settings. The
    MuJoCo twin keeps its own."""
    seed: int = 0
    """Seed of initial-state noise, pushes and the untrained policy."""
    device: Annotated[str | None, default_hint("cuda:0 when available, else cpu", "STR")] = None
    """Warp/torch device of the Newton run, cpu or cuda:N."""
    out_root: Annotated[Path, tyro.conf.arg(help_behavior_hint="(default: eval/ in the repository)")] = (
        REPO_ROOT / "eval")
    """Outputs go to <out_root>/<gait>/<run>/."""
    run_name: Annotated[str | None, default_hint("<training run>_<checkpoint>, or untrained", "STR")] = None
    """Run folder name under <out_root>/<gait>/."""
    record_worlds: int = 3
    """Representative trials per protocol recorded to rerun (0: none)."""
    progress: bool = True
    """Show a progress bar (with ETA) per protocol."""


@dataclass(frozen=True)
class EvalPlan:
    """What ``EvalArgs`` resolve to, checked before anything is built."""

    protocols: tuple[str, ...]
    checkpoint: Path | None
    engine: str
    device: str
    wheel_model: str
    trials: int | None
    time_scale: float
    out_dir: Path
    reduced: bool
    """True when the CPU default size replaced the protocols' own trial counts or durations."""
    sim_options: dict
    """``SimConfig`` fields of the Newton run (``--sim``)."""


def resolve_protocols(args: EvalArgs) -> tuple[str, ...]:
    """The protocols to run, validated against the registry."""
    from newton_skate.cli import CliError

    own = GAITS[args.gait].protocols
    names = args.protocols or own
    unknown = [n for n in names if n not in PROTOCOLS]  # EvalArgs built in code; tyro checks the command line
    if unknown:
        raise CliError(f"--protocols: unknown protocol(s) {unknown}; choose from {sorted(PROTOCOLS)}")
    # another gait's protocol would fail only after its engine was built and run (28 s on a CPU)
    foreign = [n for n in names if n not in own]
    if foreign:
        raise CliError(f"--protocols {' '.join(foreign)}: not a protocol of the {args.gait} gait; choose from "
                       f"{', '.join(own)}")
    return tuple(names)


def resolve_checkpoint(args: EvalArgs) -> Path | None:
    """The policy to load (checkpoint file, run folder → its latest checkpoint, relay folder), or None for the
    untrained policy; raise ``CliError`` naming a missing, corrupt or other-gait file."""
    from newton_skate.checkpoints.files import resolve_policy_source

    if args.checkpoint is None or args.checkpoint == "untrained":
        return None
    return resolve_policy_source(args.checkpoint, gait=args.gait)


def default_run_name(checkpoint: Path | None) -> str:
    """``<training run>_<checkpoint stem>`` (``<relay folder>_relay`` for a relay) or ``untrained``."""
    if checkpoint is None:
        return "untrained"
    if checkpoint.is_dir():
        return f"{checkpoint.name}_relay"
    return f"{checkpoint.parent.name}_{checkpoint.stem}"


def plan_evaluation(args: EvalArgs) -> EvalPlan:
    """Validate every argument, file and device of ``args`` (nothing is built or written) and resolve defaults."""
    from newton_skate.cli import CliError, check_positive, resolve_device
    from newton_skate.robot.asset_check import check_wheel_model

    check_positive("--time-scale", args.time_scale, integer=False)
    check_positive("--trials", args.trials)
    if args.record_worlds < 0:
        raise CliError(f"--record-worlds must be >= 0, got {args.record_worlds}")
    if args.out_root.exists() and not args.out_root.is_dir():
        raise CliError(f"--out-root {args.out_root} is a file, not a folder")
    names = resolve_protocols(args)
    device = resolve_device(args.device)
    wheel_model = check_wheel_model(args.wheel_model)
    checkpoint = resolve_checkpoint(args)
    # the simulator the policy trained in (its --set sim. overrides), then --sim on top
    sim_options = trained_sim_options(checkpoint) | resolve_sim_options(args.sim)
    small = device == "cpu" and not args.full
    trials = CPU_DEFAULT_TRIALS if small and args.trials is None else args.trials
    time_scale = args.time_scale if args.time_scale is not None else CPU_DEFAULT_TIME_SCALE if small else 1.0
    engine = args.engine or GAITS[args.gait].eval_engine
    out_dir = Path(args.out_root) / args.gait / (args.run_name or default_run_name(checkpoint))
    return EvalPlan(protocols=names, checkpoint=checkpoint, engine=engine, device=device, wheel_model=wheel_model,
                    trials=trials, time_scale=time_scale, out_dir=out_dir,
                    reduced=small and (args.trials is None or args.time_scale is None), sim_options=sim_options)


EVALUATION_SETS = {"num_worlds": "the evaluation itself (each protocol's trials)", "device": "--device",
                   "wheel_model": "--wheel-model"}
"""``SimConfig`` fields the evaluation sets itself, and from what."""


def trained_sim_options(checkpoint: Path | None) -> dict:
    """The ``SimConfig`` fields a checkpoint or relay state was trained with (``train.py --set sim.``; {} for none,
    an untrained policy, or a checkpoint saved before the overrides were stored)."""
    from newton_skate.checkpoints.files import stored_overrides
    from newton_skate.overrides import sim_overrides

    return {} if checkpoint is None else sim_overrides(stored_overrides(checkpoint))


def resolve_sim_options(items: tuple[str, ...]) -> dict:
    """``--sim`` → checked ``SimConfig`` keyword arguments; ``CliError`` naming a bad or evaluation-owned field."""
    from newton_skate.cli import CliError
    from newton_skate.sim.config import checked_sim_options

    try:
        return checked_sim_options(items, owned=EVALUATION_SETS, keep_control_period=True)
    except ValueError as error:
        raise CliError(f"--sim: {error}") from None


def run_evaluation(args: EvalArgs) -> Path:
    """Run the protocols on the chosen engine(s); write metrics.json, report.md, figures, recordings; return the dir."""
    from newton_skate.cli import remove_on_failure, say

    plan = plan_evaluation(args)
    if plan.reduced:
        trials = "each protocol's trials" if plan.trials is None else f"{plan.trials} trial(s) per command / cell"
        say(f"CPU run: a smoke-size check, {trials}, durations x {plan.time_scale:g} (a few minutes); --full runs "
            "the paper's protocols (64/16 trials, full durations: hours on a CPU, minutes on a GPU)")
    with remove_on_failure(plan.out_dir, keep="metrics.json"):
        return _evaluate(args, plan)


def _evaluate(args: EvalArgs, plan: EvalPlan) -> Path:
    from newton_skate.cli import say
    from newton_skate.eval.newton_engine import NewtonEngine

    out_dir = plan.out_dir
    out_dir.mkdir(parents=True, exist_ok=True)
    options = ProtocolOptions(trials=plan.trials, time_scale=plan.time_scale, seed=args.seed,
                              record_worlds=args.record_worlds)
    newton = NewtonEngine(args.gait, checkpoint=plan.checkpoint, wheel_model=plan.wheel_model, device=plan.device,
                          seed=args.seed, record_dir=out_dir / "recordings" if args.record_worlds > 0 else None,
                          progress=args.progress, sim_options=plan.sim_options)
    engines: dict[str, dict] = {"newton": {}}
    timings: dict[str, float] = {}

    def meta(interrupted: bool) -> dict:
        finished = list(engines["newton"])
        return {"gait": args.gait, "checkpoint": str(plan.checkpoint) if plan.checkpoint else "untrained",
                "wheel_model": plan.wheel_model, "sim_options": plan.sim_options, "device": plan.device,
                "seed": args.seed,
                "time_scale": plan.time_scale, "trials": plan.trials, "protocols": finished,
                "dt": newton.contract["control_dt"], "wall_time_s": timings,
                "recordings": [str(p.relative_to(out_dir)) for p in newton.recordings if p.is_file()],
                "interrupted": interrupted}

    try:
        _run_engine(newton, plan.protocols, options, engines["newton"], timings)
        if plan.engine == "mujoco":
            mujoco = _mujoco_engine(args, plan, newton, out_dir)
            engines["mujoco"] = {}
            _run_engine(mujoco, plan.protocols, options, engines["mujoco"], timings)
    except KeyboardInterrupt:
        from newton_skate.replay.recorder import close_open_recorders

        close_open_recorders()
        if engines["newton"]:  # a report of what finished; nothing (the folder is removed) otherwise
            if set(engines.get("mujoco", {})) != set(engines["newton"]):
                engines.pop("mujoco", None)  # side-by-side tables need every protocol on both engines
            written = _write(engines, meta(interrupted=True), out_dir)
            say(f"interrupted: wrote the report of {', '.join(engines['newton'])} to {written['report']}")
        raise
    written = _write(engines, meta(interrupted=False), out_dir)
    say(f"wrote {written['report']} ({len(written['figures'])} figures)")
    return out_dir


def _run_engine(engine, names: tuple[str, ...], options: ProtocolOptions, results: dict, timings: dict) -> None:
    from newton_skate.cli import say

    for name in names:
        start = time.perf_counter()
        results[name] = PROTOCOLS[name](engine, options)
        timings[f"{engine.name}/{name}"] = time.perf_counter() - start
        say(f"{name} ({engine.name}): {timings[f'{engine.name}/{name}']:.1f} s")


def _mujoco_engine(args: EvalArgs, plan: EvalPlan, newton, out_dir: Path):
    from newton_skate.amp.export import export_policy
    from newton_skate.eval.mujoco_runner import MujocoEngine, TerminationSpec
    exported = export_policy(newton.runner, out_dir / "policy", newton.contract)
    t = GAITS[args.gait](evaluation=True).terminations
    spec = TerminationSpec(min_base_height=t.min_base_height, max_tilt=t.max_tilt,
                           terminate_on_contact=t.terminate_on_contact, fall_contact_bodies=t.fall_contact_bodies)
    return MujocoEngine(exported.onnx_path, exported.contract_path, wheel_model=plan.wheel_model, terminations=spec,
                        seed=args.seed, progress=args.progress, initial_states=newton.initial_states)


def _write(engines: dict, meta: dict, out_dir: Path) -> dict:
    from newton_skate.eval.report import write_outputs

    return write_outputs({"meta": meta, "engines": engines}, out_dir)
