"""Contacts and constraint rows per world, and where a physics step's time goes, on the CPU (issue 28).

    python -m benchmarks.contact_rows                                   # 4 worlds, slices:9, defaults, CPU
    python -m benchmarks.contact_rows --sets defaults "ground_contacts=wheels" --profile-steps 5
    python -m benchmarks.contact_rows --scenarios random --steps 1500 --worlds 4   # a capacity soak

Scenarios (``SkateSimulator`` alone, no env; PD targets at the crouch unless said):
- ``standing``: the crouch at rest;
- ``rolling``: pushed to 1.0–1.75 m/s (``rolling_speeds``: evenly spread over the worlds), wheels spun up to
  ω = v/R, as the physics tests;
- ``fallen``: dropped lying on its side (trunk rolled 90° about x) and left to lie;
- ``random``: from the crouch, PD targets redrawn every control step uniformly within ``--random-scale`` [rad] of
  the crouch (what random actions do to the env's robot): the robots fall, flail and lie; the capacity soak.

Every solver substep is sampled (``settle`` control steps first are skipped; ``random`` samples from the first
step): contacts per world (MuJoCo Warp's contact buffer, by ``worldid``) and constraint rows per world
(``Data.nefc``), mean and max, beside the capacities (``nconmax`` per world, pooled over worlds as
``naconmax``; ``njmax`` per world), the pool's peak use and the worlds whose capacity bits
(``capacity_overflow_mask``) were set.

Stage profile: MuJoCo Warp times its stages with ``warp_util.EventTracer`` (CUDA events around every
``@event_scope`` function: ``collision``, ``make_constraint``, ``solve``, ...); on a GPU it is used as is (the
simulator then runs without a CUDA graph). CUDA events do not exist on the CPU, so ``host_event_tracer`` swaps the
tracer's event functions for a host clock (the thread's CPU time: Warp's CPU kernels run on the launching thread,
so another job on the machine does not inflate it). The same tree, in ms per substep; ``newton (outside
mjw.step)`` is ``SolverMuJoCo.step`` minus ``mujoco_warp.step``.

Writes ``<out-dir>/<tag>_contact_rows.csv`` (one row per option set × scenario) and
``<tag>_contact_rows_stages.csv`` (option set × scenario × stage) and prints both as markdown tables.
"""

from __future__ import annotations

import contextlib
import csv
import logging
import time
import types
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tyro
import warp as wp

from newton_skate.sim.config import parse_sim_options

SCENARIOS = ("standing", "rolling", "fallen", "random")


@dataclass(kw_only=True)
class ContactRowsArgs:
    """Measure contacts / constraint rows per world and the stage profile for each option set and scenario."""

    sets: tuple[str, ...] = ("defaults",)
    """Option sets, each ``"name=value ..."`` of SimConfig fields, or ``defaults``."""
    scenarios: tuple[str, ...] = SCENARIOS
    worlds: int = 4
    wheel_model: str = "slices:9"
    steps: int = 40
    """Control steps per scenario (each ``decimation`` substeps)."""
    settle: int = 25
    """Control steps before sampling starts (not for ``random``, whose peaks are the point)."""
    random_scale: float = 0.8
    """[rad] half-range of the random PD targets around the crouch."""
    profile_steps: int = 5
    """Control steps of each scenario run under the stage tracer (after the sampled ones); 0: no profile."""
    seed: int = 0
    device: str = "cpu"
    out_dir: Path = Path("benchmarks/results")
    tag: str = "cpu"


# --------------------------------------------------------------------------- stage timer on the CPU


class _HostEvent:
    """Stand-in for ``wp.Event``: a host time stamp."""

    __slots__ = ("time",)

    def __init__(self, enable_timing: bool = True):
        self.time = 0.0


class _HostWarp:
    """``warp`` as ``warp_util`` sees it, with events on a host clock; everything else is Warp's."""

    Event = _HostEvent

    def __init__(self, clock):
        self._clock = clock

    def record_event(self, event: _HostEvent, *args, **kwargs) -> None:
        """Stamp ``event`` with the clock."""
        event.time = self._clock()

    def get_event_elapsed_time(self, begin: _HostEvent, end: _HostEvent, *args, **kwargs) -> float:
        """Elapsed time between two stamps [ms]."""
        return 1000.0 * (end.time - begin.time)

    def __getattr__(self, name: str):
        return getattr(wp, name)


@contextlib.contextmanager
def host_event_tracer(clock=time.thread_time):
    """MuJoCo Warp's ``EventTracer`` with host-clock events (CPU device): yields the tracer; call ``trace()``
    inside the block. ``event_scope`` walks ``inspect.stack()`` on every call to skip graph-conditional code
    (GPU only); the walk is swapped for an empty one so that it does not land in the parents' times."""
    from mujoco_warp._src import warp_util

    saved = warp_util.wp, warp_util.inspect
    warp_util.wp = _HostWarp(clock)
    warp_util.inspect = types.SimpleNamespace(stack=lambda: [])
    try:
        with warp_util.EventTracer() as tracer:
            yield tracer
    finally:
        warp_util.wp, warp_util.inspect = saved


def flatten_trace(trace: dict, prefix: str = "") -> list[tuple[str, float, int]]:
    """``EventTracer.trace()`` tree → ``(path, total ms, calls)`` rows, depth first (``a/b/c`` paths)."""
    rows = []
    for name, (events, sub) in trace.items():
        path = f"{prefix}{name}"
        rows.append((path, float(sum(events)), len(events)))
        rows.extend(flatten_trace(sub, prefix=path + "/"))
    return rows


# --------------------------------------------------------------------------- scenarios


@contextlib.contextmanager
def stage_tracer(device: wp.context.Device):
    """MuJoCo Warp's ``EventTracer``: CUDA events on a GPU (the simulator runs without a graph), the host clock on
    the CPU (``host_event_tracer``)."""
    if device.is_cpu:
        with host_event_tracer() as tracer:
            yield tracer
        return
    from mujoco_warp._src import warp_util

    with warp_util.EventTracer() as tracer:
        yield tracer


class SubstepSampler:
    """Wraps ``sim.solver.step`` on the instance: after every substep, contacts and rows per world (host copy); the
    time of each ``SolverMuJoCo.step`` call (thread CPU time on the CPU, CUDA events on a GPU)."""

    def __init__(self, sim):
        self.sim = sim
        self.contacts: list[np.ndarray] = []
        self.rows: list[np.ndarray] = []
        self.pool_used = 0
        self.enabled = True
        self._times: list[tuple] = []
        self._host = _HostWarp(time.thread_time) if sim.device.is_cpu else wp
        inner = sim.solver.step

        def step(*args, **kwargs):
            begin, end = self._host.Event(enable_timing=True), self._host.Event(enable_timing=True)
            self._host.record_event(begin)
            result = inner(*args, **kwargs)
            self._host.record_event(end)
            self._times.append((begin, end))
            if self.enabled:
                self._sample()
            return result

        sim.solver.step = step

    def restart_timing(self) -> None:
        """Forget the step times recorded so far."""
        self._times = []

    @property
    def substeps(self) -> int:
        """``SolverMuJoCo.step`` calls since ``restart_timing``."""
        return len(self._times)

    def solver_ms(self) -> float:
        """Total time of those calls [ms] (synchronizes the device)."""
        wp.synchronize_device(self.sim.device)
        return float(sum(self._host.get_event_elapsed_time(b, e) for b, e in self._times))

    def _sample(self) -> None:
        data = self.sim.solver.mjw_data
        count = int(data.nacon.numpy()[0])
        self.pool_used = max(self.pool_used, count)
        worlds = data.contact.worldid.numpy()[: min(count, data.naconmax)]
        self.contacts.append(np.bincount(worlds, minlength=self.sim.num_worlds)[: self.sim.num_worlds])
        self.rows.append(data.nefc.numpy()[: self.sim.num_worlds].copy())


ROLLING_SPEED_RANGE = (1.0, 1.75)
"""[m/s] slowest and fastest ``rolling`` start speed."""


def rolling_speeds(num_worlds: int) -> np.ndarray:
    """Start speeds of the ``rolling`` worlds [m/s], shape ``[world]``: evenly spread over ``ROLLING_SPEED_RANGE``,
    whatever the world count (a step per world made world 4095 of 4096 start at 1024 m/s); one world: the slowest."""
    return np.linspace(*ROLLING_SPEED_RANGE, num_worlds)


def _reset(sim, scenario: str) -> None:
    """Put every world in the scenario's start state."""
    w = sim.num_worlds
    height = sim.default_root_height()
    pose = np.tile(sim.default_joint_pos(), (w, 1))
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (w, 1))
    pos = np.tile([0.0, 0.0, height], (w, 1))
    lin_vel = np.zeros((w, 3))
    wheel_vel = np.zeros((w, 8))
    if scenario == "rolling":
        speeds = rolling_speeds(w)
        lin_vel[:, 0] = speeds
        wheel_vel[:] = (speeds / sim.cfg.skate.wheel_radius)[:, None]
    elif scenario == "fallen":
        half = np.sqrt(0.5)
        quat[:] = [half, 0.0, 0.0, half]  # rolled 90° about x: lying on its side
        pos[:, 2] = 0.35
    sim.reset(np.ones(w, dtype=bool), root_pos=pos, root_quat=quat, joint_pos=pose, root_lin_vel=lin_vel,
              wheel_vel=wheel_vel)


def run_scenario(sim, scenario: str, args: ContactRowsArgs) -> tuple[dict, list[tuple[str, float, int]]]:
    """Run one scenario on ``sim``; return its summary row and its stage rows (ms per substep)."""
    rng = np.random.default_rng(args.seed)
    sampler = SubstepSampler(sim)
    _reset(sim, scenario)
    crouch = sim.default_joint_pos()
    overflow = np.zeros(sim.num_worlds, dtype=bool)
    settle = 0 if scenario == "random" else args.settle

    def control_step(step=None) -> None:
        if scenario == "random":
            noise = rng.uniform(-1.0, 1.0, size=(sim.num_worlds, crouch.size)) * args.random_scale
            sim.buffers.joint_target.assign((crouch + noise).astype(np.float32))
        (step or sim.step)()
        overflow[:] |= sim.overflow_flags.numpy() != 0

    sampler.enabled = False
    for _ in range(settle):
        control_step()
    sampler.enabled = True
    for _ in range(args.steps):
        control_step()
    sampler.enabled = False
    contacts, rows = np.asarray(sampler.contacts), np.asarray(sampler.rows)
    summary = {
        "scenario": scenario, "worlds": sim.num_worlds, "substeps_sampled": len(contacts),
        "contacts_mean": float(contacts.mean()), "contacts_max": int(contacts.max()),
        "rows_mean": float(rows.mean()), "rows_max": int(rows.max()),
        "nconmax": sim.nconmax, "njmax": sim.njmax, "naconmax": int(sim.solver.mjw_data.naconmax),
        "pool_peak": sampler.pool_used, "overflow_worlds": int(overflow.sum()),
        "trunk_height_end_m": float(sim.buffers.root_pos_w.numpy()[:, 2].mean()),
    }
    stages: list[tuple[str, float, int]] = []
    if args.profile_steps > 0:
        stages, step_ms, substeps = _profile(sim, sampler, control_step, args.profile_steps)
        mjw_step = sum(ms for path, ms, _ in stages if path == "step")
        summary["solver_step_ms"] = step_ms
        summary["profile_substeps"] = substeps
        stages.append(("newton (outside mjw.step)", step_ms - mjw_step, substeps))
        for stage in ("collision", "make_constraint", "solve"):
            summary[f"{stage}_share"] = sum(ms for path, ms, _ in stages
                                            if path.rsplit("/", 1)[-1] == stage) / max(step_ms, 1e-12)
    return summary, stages


def _profile(sim, sampler: SubstepSampler, control_step, steps: int) -> tuple[list[tuple[str, float, int]], float, int]:
    """``steps`` control steps under the stage tracer: stage rows in ms per substep, ``SolverMuJoCo.step`` ms per
    substep, substeps. On a GPU one control step is captured with the tracer on and the graph launched ``steps``
    times (as MuJoCo Warp's ``testspeed --event_trace``): the events then time the GPU's work, not the host's
    launches."""
    totals: dict[str, list] = {}
    solver_ms = 0.0
    with stage_tracer(sim.device) as tracer:
        if sim.device.is_cpu:
            sampler.restart_timing()
            for _ in range(steps):
                control_step()
            traces, solver_ms, substeps = [tracer.trace()], sampler.solver_ms(), sampler.substeps
        else:
            sampler.restart_timing()
            with wp.ScopedCapture(device=sim.device) as capture:
                sim.simulate()
            traces = []
            for _ in range(steps):
                control_step(lambda: wp.capture_launch(capture.graph))
                solver_ms += sampler.solver_ms()  # the captured substeps' events, re-recorded by each launch
                traces.append(tracer.trace())
            substeps = steps * sampler.substeps
    for trace in traces:
        for path, ms, calls in flatten_trace(trace):
            entry = totals.setdefault(path, [0.0, 0])
            entry[0] += ms
            entry[1] += calls
    substeps = max(substeps, 1)
    return [(path, ms / substeps, calls) for path, (ms, calls) in totals.items()], solver_ms / substeps, substeps


def run_contact_rows(args: ContactRowsArgs) -> tuple[list[dict], list[dict], Path]:
    """Measure every option set × scenario; write both CSVs; return summary rows, stage rows and the CSV path."""
    from newton_skate.sim.simulator import SimConfig, SkateSimulator

    unknown = [s for s in args.scenarios if s not in SCENARIOS]
    if unknown:
        raise ValueError(f"unknown scenarios {unknown}; choose from {SCENARIOS}")
    parsed = [(text, parse_sim_options(text)) for text in args.sets]
    summaries, stage_rows = [], []
    args.out_dir.mkdir(parents=True, exist_ok=True)
    path = args.out_dir / f"{args.tag}_contact_rows.csv"
    stage_path = args.out_dir / f"{args.tag}_contact_rows_stages.csv"
    for text, options in parsed:
        # no CUDA graph: the stage tracer's events and the per-substep samples sit between the solver's launches
        cfg = SimConfig(num_worlds=args.worlds, wheel_model=args.wheel_model, device=args.device,
                        use_cuda_graph=False, **options)
        for scenario in args.scenarios:
            sim = SkateSimulator(cfg)  # fresh per scenario: no warm-start or contact state carries over
            start = time.perf_counter()
            summary, stages = run_scenario(sim, scenario, args)
            summaries.append({"options": text, **summary, "seconds": time.perf_counter() - start})
            stage_rows += [{"options": text, "scenario": scenario, "stage": p, "ms_per_substep": ms, "calls": n}
                           for p, ms, n in stages]
            print(format_summary(summaries[-1:]).splitlines()[-1], flush=True)
        _write_csv(path, summaries)
        _write_csv(stage_path, stage_rows)
    return summaries, stage_rows, path


def _write_csv(path: Path, rows: list[dict]) -> None:
    columns = list(dict.fromkeys(key for row in rows for key in row))
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns, restval="")
        writer.writeheader()
        writer.writerows(rows)


def format_summary(rows: list[dict]) -> str:
    """Markdown table: contacts and rows per world per option set and scenario."""
    lines = ["| options | scenario | contacts mean | max | rows mean | max | nconmax / njmax | pool peak / naconmax "
             "| overflow worlds | collision / constraint / solve share of SolverMuJoCo.step |",
             "|" + "---|" * 10]
    for r in rows:
        shares = " / ".join(f"{100 * r[k]:.0f} %" if k in r else "–"
                            for k in ("collision_share", "make_constraint_share", "solve_share"))
        lines.append(f"| {r['options']} | {r['scenario']} | {r['contacts_mean']:.1f} | {r['contacts_max']} | "
                     f"{r['rows_mean']:.1f} | {r['rows_max']} | {r['nconmax']} / {r['njmax']} | "
                     f"{r['pool_peak']} / {r['naconmax']} | {r['overflow_worlds']} | {shares} |")
    return "\n".join(lines)


def format_stages(rows: list[dict], *, max_depth: int = 4) -> str:
    """Markdown table of the stage tree (``max_depth`` levels), ms per substep, one column per scenario."""
    keys = list(dict.fromkeys((r["options"], r["scenario"]) for r in rows))
    paths = list(dict.fromkeys(r["stage"] for r in rows if r["stage"].count("/") < max_depth))
    value = {(r["options"], r["scenario"], r["stage"]): r["ms_per_substep"] for r in rows}
    header = " | ".join(f"{o}: {s}" for o, s in keys)
    lines = [f"| stage (ms per substep; CPU: thread time, GPU: CUDA events) | {header} |",
             "|" + "---|" * (len(keys) + 1)]
    for p in paths:
        cells = [f"{value[(o, s, p)]:.2f}" if (o, s, p) in value else "–" for o, s in keys]
        lines.append(f"| {'  ' * p.count('/')}{p.rsplit('/', 1)[-1]} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    """Parse flags, measure, print the tables."""
    wp.config.log_level = logging.WARNING
    wp.config.quiet = True
    args = tyro.cli(ContactRowsArgs, args=argv, prog="python -m benchmarks.contact_rows")
    summaries, stages, path = run_contact_rows(args)
    print()
    print(format_summary(summaries))
    if stages:
        print()
        print(format_stages(stages))
    print(f"\nCSV: {path}")


if __name__ == "__main__":
    main()
