"""The physics ceiling beside our env: the same robot's bare physics, and MuJoCo Warp's own humanoid benchmark.

    python -m benchmarks.ceiling --worlds 4096 16384                    # both ceilings, GPU
    python -m benchmarks.ceiling --device cpu --worlds 2 --env-steps 2 --warmup 1 --stats-steps 1 --tag cpu_smoke

``benchmarks.throughput --ceiling`` measures the same rows inside its sweep (one CSV, one figure), so every figure
reads as "ours / bare physics" measured on the same card in the same run; there the bare row times the env's own
simulator (reset to the crouch) right after the env-only steps, instead of building a second one. The two ceilings:

- ``bare`` (per wheel model): our robot's Newton model stepped by ``SolverMuJoCo`` (MuJoCo Warp) exactly as the
  simulator steps it — same asset, wheel model, solver options and contact buffers — but with nothing else: no
  task kernels, no resets, no observations, no policy. The control is left as the simulator builds it (PD targets
  held at the skating crouch), so the robots stand and glide. ``decimation`` (4) solver steps are one env-step
  equivalent; on GPU they are one captured CUDA graph.
- ``humanoid``: ``benchmarks/models/humanoid.xml`` (MuJoCo Warp's benchmark model, unchanged: its own Newton solver
  options, zero control from keyframe 0 "squat", ``nconmax`` 24 / ``njmax`` 64 per world as in MuJoCo Warp's
  benchmark suite), stepped by ``mujoco_warp.step``; its timestep is our physics step (5 ms), so 4 steps are one
  env-step equivalent too.

Rates are env-steps/s (``worlds × env steps / s``, the env's unit) in the CSV column ``env_steps_per_s`` with
``kind`` = ``bare`` / ``humanoid``; timing rules are ``benchmarks/measure.py``'s (warm-up untimed, syncs only
around the timed region).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from pathlib import Path

import torch
import tyro
import warp as wp

from benchmarks.common import (
    NAN,
    BenchmarkRow,
    BenchmarkSettings,
    default_tag,
    guarded_measurement,
    new_row,
    resolve_device,
    synchronize,
)
from benchmarks.report import append_csv_row, format_rows

HUMANOID_XML = Path(__file__).parent / "models" / "humanoid.xml"
HUMANOID_NCONMAX = 24
"""Contacts per world MuJoCo Warp's benchmark suite gives its humanoid (``benchmarks/humanoid/__init__.py``)."""
HUMANOID_NJMAX = 64
"""Constraint rows per world, likewise."""
HUMANOID_SUBSTEPS = 4
"""Humanoid steps per env-step equivalent: its timestep (5 ms) is ours, and we step 4 per control step."""


class BarePhysics:
    """Our simulator's solver steps alone (``decimation`` per call), graph-captured on GPU."""

    def __init__(self, sim):
        self.sim = sim
        self.graph = None

    def substeps(self) -> None:
        """``decimation`` solver steps, state buffers swapped as the simulator does (even count: same object)."""
        sim = self.sim
        for _ in range(sim.cfg.decimation):
            if sim.use_newton_contacts:
                sim.collision_pipeline.collide(sim.state_0, sim.contacts)
            sim.solver.step(sim.state_0, sim.state_1, sim.control, sim.contacts, sim.cfg.physics_dt)
            sim.state_0, sim.state_1 = sim.state_1, sim.state_0
        if sim.cfg.decimation % 2 == 1:
            sim.state_1.assign(sim.state_0)
            sim.state_0, sim.state_1 = sim.state_1, sim.state_0

    def step(self) -> None:
        """One env-step equivalent."""
        if self.sim.device.is_cuda and self.sim.cfg.use_cuda_graph:
            if self.graph is None:
                with wp.ScopedCapture(device=self.sim.device) as capture:
                    self.substeps()
                self.graph = capture.graph
            wp.capture_launch(self.graph)
        else:
            self.substeps()


def time_steps(step, *, device: str, num_worlds: int, steps: int, warmup: int) -> tuple[float, float]:
    """Run ``warmup`` (at least 1: graph capture) untimed calls of ``step``, then return timed env-steps/s and the
    process CPU time per step [ms] (NaN, NaN for no steps)."""
    for _ in range(max(warmup, 1)):
        step()
    if steps <= 0:
        return NAN, NAN
    synchronize(device)
    start, cpu_start = time.perf_counter(), time.process_time()
    for _ in range(steps):
        step()
    synchronize(device)
    return num_worlds * steps / (time.perf_counter() - start), 1e3 * (time.process_time() - cpu_start) / steps


def measure_bare(wheel_model: str, num_worlds: int, settings: BenchmarkSettings, *, tag: str) -> BenchmarkRow:
    """Bare physics of our robot (module docstring); failures are recorded in ``status``."""
    row = new_row(wheel_model, num_worlds, settings, tag=tag, kind="bare")
    device = resolve_device(settings.device)
    return guarded_measurement(row, device, lambda holder: _bare_into(row, holder, wheel_model, num_worlds,
                                                                       settings, device))


def _bare_into(row: BenchmarkRow, holder: dict, wheel_model: str, num_worlds: int, settings: BenchmarkSettings,
               device: str) -> None:
    from newton_skate.sim.simulator import SimConfig, SkateSimulator

    start = time.perf_counter()
    sim = SkateSimulator(SimConfig(num_worlds=num_worlds, wheel_model=wheel_model, device=device,
                                   use_cuda_graph=settings.cuda_graph, **settings.sim_overrides()))
    holder["sim"] = sim
    synchronize(device)
    row.build_s = time.perf_counter() - start
    time_bare_into(row, sim, settings)


def time_bare_into(row: BenchmarkRow, sim, settings: BenchmarkSettings) -> None:
    """Time ``sim``'s solver steps alone, then sample contacts, rows and overflows through ``sim.step``."""
    num_worlds = sim.num_worlds
    device = str(sim.device)
    row.nconmax, row.njmax = float(sim.nconmax), float(sim.njmax)
    physics = BarePhysics(sim)
    row.env_steps = settings.env_steps
    row.env_steps_per_s, row.env_step_cpu_ms = time_steps(physics.step, device=device, num_worlds=num_worlds,
                                                          steps=settings.env_steps, warmup=settings.warmup)
    if settings.stats_steps > 0:  # through the simulator's own step, which gathers contacts and overflow flags
        contacts = wp.to_torch(sim.buffers.contact_count)
        nefc = wp.to_torch(sim.solver.mjw_data.nefc)[:num_worlds]
        flags = wp.to_torch(sim.overflow_flags)
        sums = torch.zeros(2, dtype=torch.float64, device=contacts.device)
        maxima = torch.zeros(2, dtype=torch.int64, device=contacts.device)
        overflowed = torch.zeros(num_worlds, dtype=torch.bool, device=contacts.device)
        for _ in range(settings.stats_steps):
            sim.step()
            sample = torch.stack([contacts.to(torch.int64), nefc.to(torch.int64)])
            sums += sample.sum(dim=1)
            maxima = torch.maximum(maxima, sample.amax(dim=1))
            overflowed |= flags != 0
        row.contacts_mean, row.constraint_rows_mean = (sums / (settings.stats_steps * num_worlds)).tolist()
        row.contacts_max, row.constraint_rows_max = (float(v) for v in maxima.tolist())
        row.overflow_worlds = float(overflowed.sum().item())


def measure_humanoid(num_worlds: int, settings: BenchmarkSettings, *, tag: str) -> BenchmarkRow:
    """MuJoCo Warp's humanoid benchmark model at ``num_worlds`` (module docstring)."""
    row = new_row("humanoid", num_worlds, settings, tag=tag, kind="humanoid")
    device = resolve_device(settings.device)
    return guarded_measurement(row, device, lambda holder: _humanoid_into(row, holder, num_worlds, settings, device))


def _humanoid_into(row: BenchmarkRow, holder: dict, num_worlds: int, settings: BenchmarkSettings,
                   device: str) -> None:
    import mujoco
    import mujoco_warp as mjw

    start = time.perf_counter()
    mjm = mujoco.MjModel.from_xml_path(str(HUMANOID_XML))
    mjd = mujoco.MjData(mjm)
    mujoco.mj_resetDataKeyframe(mjm, mjd, 0)  # what MuJoCo Warp's benchmark does (keyframe 0, its ctrl = 0)
    with wp.ScopedDevice(device):
        model = mjw.put_model(mjm)
        data = mjw.put_data(mjm, mjd, nworld=num_worlds, nconmax=HUMANOID_NCONMAX, njmax=HUMANOID_NJMAX)
    holder["humanoid"] = (model, data)
    synchronize(device)
    row.build_s = time.perf_counter() - start
    row.nconmax, row.njmax = float(HUMANOID_NCONMAX), float(HUMANOID_NJMAX)
    is_cuda = wp.get_device(device).is_cuda
    graph: list = []

    def substeps() -> None:
        for _ in range(HUMANOID_SUBSTEPS):
            mjw.step(model, data)

    def step() -> None:
        with wp.ScopedDevice(device):
            if not (is_cuda and settings.cuda_graph):
                substeps()
                return
            if not graph:
                with wp.ScopedCapture(device=device) as capture:
                    substeps()
                graph.append(capture.graph)
            wp.capture_launch(graph[0])

    row.env_steps = settings.env_steps
    row.env_steps_per_s, row.env_step_cpu_ms = time_steps(step, device=device, num_worlds=num_worlds,
                                                          steps=settings.env_steps, warmup=settings.warmup)
    if settings.stats_steps > 0:
        nacon = wp.to_torch(data.nacon)
        nefc = wp.to_torch(data.nefc)[:num_worlds]
        contact_sum, rows_sum, rows_max = 0.0, 0.0, 0
        for _ in range(settings.stats_steps):
            step()
            contact_sum += float(nacon.sum().item())
            rows_sum += float(nefc.sum().item())
            rows_max = max(rows_max, int(nefc.max().item()))
        row.contacts_mean = contact_sum / (settings.stats_steps * num_worlds)
        row.constraint_rows_mean = rows_sum / (settings.stats_steps * num_worlds)
        row.constraint_rows_max = float(rows_max)


@dataclass(kw_only=True)
class CeilingArgs(BenchmarkSettings):
    """Bare physics of our robot and MuJoCo Warp's humanoid at a few world counts."""

    train_iterations: int = 0
    """Unused here (no learner)."""
    wheel_models: tuple[str, ...] = ("slices:9",)
    """Wheel models of the bare-physics rows."""
    worlds: tuple[int, ...] = (1024, 4096, 16384)
    humanoid: bool = True
    """Also measure MuJoCo Warp's humanoid."""
    out_dir: Path = Path("benchmarks/results")
    tag: str | None = None
    """File-name prefix; None: ``<device name>_<UTC date>``."""


def ceiling_rows(args: BenchmarkSettings, num_worlds: int, wheel_models: tuple[str, ...], *, tag: str,
                 humanoid: bool, csv_path: Path | None = None) -> list[BenchmarkRow]:
    """Measure the bare rows of ``wheel_models`` (and the humanoid) at ``num_worlds``; append each to ``csv_path``."""
    rows = []
    jobs = [(m, lambda m=m: measure_bare(m, num_worlds, args, tag=tag)) for m in wheel_models]
    if humanoid:
        jobs.append(("humanoid", lambda: measure_humanoid(num_worlds, args, tag=tag)))
    for name, job in jobs:
        print(f"    ceiling {name} × {num_worlds} worlds ...", flush=True)
        row = job()
        print(f"    {row.status[:200]}: {row.kind} {row.env_steps_per_s:,.0f} env-steps/s", flush=True)
        if csv_path is not None:
            append_csv_row(row, csv_path)
        rows.append(row)
    return rows


def run_ceiling(args: CeilingArgs) -> tuple[list[BenchmarkRow], Path]:
    """Measure every world count; write ``<out-dir>/<tag>_ceiling.csv``; return the rows and the path."""
    tag = args.tag or default_tag(resolve_device(args.device))
    csv_path = args.out_dir / f"{tag}_ceiling.csv"
    csv_path.unlink(missing_ok=True)
    rows = []
    for num_worlds in args.worlds:
        rows += ceiling_rows(args, num_worlds, args.wheel_models, tag=tag, humanoid=args.humanoid, csv_path=csv_path)
    return rows, csv_path


def main(argv: list[str] | None = None) -> None:
    """Parse flags, measure, print the table."""
    wp.config.log_level = logging.WARNING
    rows, csv_path = run_ceiling(tyro.cli(CeilingArgs, args=argv, prog="python -m benchmarks.ceiling"))
    print(format_rows(rows))
    print(f"\nCSV: {csv_path}")


if __name__ == "__main__":
    main()
