"""What every benchmark shares, at the bottom of ``benchmarks/`` (it imports no other benchmark module): the
settings and the result row (``BenchmarkSettings``, ``BenchmarkRow``, ``COLUMNS``), devices, tags and device
syncs, and the guard that turns a failed configuration (out of memory, an error) into a row's status.

``measure.py`` (one configuration), ``ceiling.py`` (bare physics), ``report.py`` (CSV, tables) and the scripts
import it; see the ``benchmarks-floors`` import-linter contract in pyproject.toml.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import gc
import math
import re
from dataclasses import dataclass

import torch
import warp as wp

from newton_skate.robot.skate import WheelModel, WheelModelKind
from newton_skate.tasks import pump_glide

GIB = float(1 << 30)
NAN = float("nan")


@dataclass(kw_only=True)
class BenchmarkSettings:
    """How long to measure each configuration, on which device."""

    env_steps: int = 200
    """Timed env steps (random actions) per configuration."""
    warmup: int = 20
    """Untimed env steps before the timed ones (graph capture, kernel load, post-reset transient); at least 1 runs."""
    stats_steps: int = 50
    """Untimed env steps after the timed ones that sample contacts and constraint rows."""
    train_iterations: int = 5
    """Timed PPO+AMP iterations per configuration; 0 skips training."""
    train_warmup: int = 1
    """Untimed PPO+AMP iterations before the timed ones."""
    num_steps_per_env: int | None = None
    """Rollout length per iteration; None: the gait's runner config (24)."""
    gait: str = pump_glide.NAME
    """Task whose env and learner are benchmarked (``newton_skate.tasks.GAITS`` key)."""
    device: str | None = None
    """Warp/torch device; None picks CUDA when available."""
    cuda_graph: bool = True
    """Capture the physics substeps in a CUDA graph (GPU only)."""
    seed: int = 0
    """Seed of the env, the random actions and torch (network initialisation)."""
    mixed_precision: bool = False
    """bf16 autocast in the PPO and discriminator updates (``PPOCfg.use_mixed_precision``)."""
    # --- simulator options (None: the SimConfig default); recorded in the row's ``options`` column
    solver_iterations: int | None = None
    """MuJoCo solver iterations (SimConfig default 10)."""
    ls_iterations: int | None = None
    """Line-search iterations (SimConfig default 20)."""
    cone: str | None = None
    """``pyramidal`` (default) or ``elliptic``."""
    solver: str | None = None
    """``newton`` (default) or ``cg``."""
    tolerance: float | None = None
    """Solver tolerance (MuJoCo default 1e-8); larger ends the solve earlier."""
    ls_tolerance: float | None = None
    """Line-search tolerance (MuJoCo default 0.01)."""
    warm_start: bool | None = None
    """False disables MuJoCo's warm start."""
    jacobian: str | None = None
    """``dense`` or ``sparse`` constraint Jacobian (default ``auto``: sparse for the skater's 37 DoFs)."""
    ground_contacts: str | None = None
    """``wheels``: only the wheels collide with the ground, other bodies' touch is a height test (default ``all``)."""
    nconmax: int | None = None
    """Contacts per world of the pooled buffer (default: ``pooled_contact_capacity``, ``SimConfig.nconmax``)."""
    njmax: int | None = None
    """Constraint rows per world (default: rows per contact × ``contact_bound`` + joint limits)."""
    contact_solimp_dmin: float | None = None
    """MuJoCo ``solimp`` dmin of every shape (default 0.9; ``SimConfig.contact_solimp_dmin``)."""
    contact_solimp_dmax: float | None = None
    """MuJoCo ``solimp`` dmax of every shape (default 0.95)."""
    physics_dt: float | None = None
    """Physics step [s] (default 1/200); with ``decimation``, whose product must stay the 0.02 s control period."""
    decimation: int | None = None
    """Physics steps per control step (default 4; 3 with ``physics_dt`` 1/150)."""
    # --- learner options (None: the gait's runner config)
    num_learning_epochs: int | None = None
    """PPO epochs per iteration (runner config 5)."""
    num_mini_batches: int | None = None
    """PPO mini-batches per epoch (runner config 4)."""
    disc_updates: int | None = None
    """Discriminator optimizer steps per iteration (``DiscriminatorTrainingCfg.num_updates_per_iteration``)."""
    disc_batch_size: int | None = None
    """Policy windows (and as many reference windows) per discriminator step
    (``DiscriminatorTrainingCfg.batch_size``)."""
    fused_adam: bool = False
    """Rebuild PPO's and D's Adam optimizers with ``fused=True`` (torch's fused kernel, CUDA or CPU)."""
    torch_compile_mode: str | None = None
    """rsl-rl's ``torch_compile_mode`` for actor and critic (e.g. ``reduce-overhead``); None: off."""
    label: str | None = None
    """Text of the CSV's ``options`` column; None: built from the options that differ from their defaults."""

    def sim_overrides(self) -> dict:
        """SimConfig fields set by this run's flags."""
        names = ("solver_iterations", "ls_iterations", "cone", "solver", "tolerance", "ls_tolerance", "warm_start",
                 "jacobian", "ground_contacts", "nconmax", "njmax", "contact_solimp_dmin", "contact_solimp_dmax",
                 "physics_dt", "decimation")
        return {n: getattr(self, n) for n in names if getattr(self, n) is not None}

    def options_label(self) -> str:
        """``name=value`` of every non-default simulator and learner option, space-separated ('' for defaults)."""
        if self.label is not None:
            return self.label
        learner = {n: getattr(self, n) for n in ("num_learning_epochs", "num_mini_batches", "disc_updates",
                                                  "disc_batch_size", "torch_compile_mode")
                   if getattr(self, n) is not None}
        if self.fused_adam:
            learner["fused_adam"] = True
        if self.mixed_precision:
            learner["mixed_precision"] = True
        return " ".join(f"{k}={v}" for k, v in {**self.sim_overrides(), **learner}.items())


@dataclass(kw_only=True)
class BenchmarkRow:
    """One CSV row: a configuration, its status and what was measured (NaN where not measured)."""

    tag: str
    device_name: str
    date: str
    wheel_model: str
    slices: float
    """Slices per wheel for ``slices:N``; NaN for sphere / barrel / mesh."""
    num_worlds: int
    status: str = "ok"
    """``ok``, ``oom: ...``, ``error: ...`` or ``skipped: ...``."""
    env_steps_per_s: float = NAN
    train_env_steps_per_s: float = NAN
    train_iteration_s: float = NAN
    """Mean wall time of one timed PPO+AMP iteration [s]."""
    train_update_s: float = NAN
    """Of which the learning update (AMP normalizer + discriminator + PPO) [s]; the rest is the rollout."""
    train_disc_update_s: float = NAN
    """Of which the discriminator's epochs [s]."""
    contacts_mean: float = NAN
    contacts_max: float = NAN
    constraint_rows_mean: float = NAN
    constraint_rows_max: float = NAN
    nconmax: float = NAN
    """Contact capacity per world the solver was built with."""
    njmax: float = NAN
    """Constraint-row capacity per world the solver was built with."""
    torch_peak_mem_gib: float = NAN
    warp_mem_gib: float = NAN
    """Warp mempool bytes in use while the env is alive, minus those in use before it was built."""
    gpu_mem_gib: float = NAN
    """``torch_peak_mem_gib + warp_mem_gib``."""
    device_mem_used_gib: float = NAN
    """Whole-device ``total - free`` at the end of the configuration (context and caches included)."""
    build_s: float = NAN
    """Env construction time (USD → model → solver) [s]."""
    env_steps: int = 0
    train_iterations: int = 0
    num_steps_per_env: int = 0
    cuda_graph: int = 0
    """1 when the env step ran as a captured CUDA graph."""
    mixed_precision: int = 0
    """1 when the updates ran under bf16 autocast."""
    kind: str = "env"
    """``env`` (our environment), ``bare`` (our robot's physics only) or ``humanoid`` (MuJoCo Warp's model)."""
    options: str = ""
    """Non-default simulator / learner options of this row ('' = the defaults)."""
    rollout_us_per_sample: float = NAN
    """Rollout (policy + env step + AMP bookkeeping) time per env step of one world [µs]."""
    ppo_update_us_per_sample: float = NAN
    """PPO update time (normalizer and discriminator excluded) per collected sample [µs]."""
    disc_update_us_per_sample: float = NAN
    """Discriminator update time per collected sample [µs]."""
    overflow_worlds: float = NAN
    """Worlds whose solver buffers overflowed in the stats steps (0 expected)."""
    env_step_cpu_ms: float = NAN
    """Process CPU time per timed env step [ms]: on the CPU device the step's compute (independent of other load
    on the machine), on a GPU the host's launch overhead."""


COLUMNS = tuple(f.name for f in dataclasses.fields(BenchmarkRow))
"""CSV header, in order."""


def resolve_device(device: str | None) -> str:
    """Return the device string the env will use (``cuda:0`` when available and not given)."""
    return str(wp.get_device(device)) if device is not None else ("cuda:0" if wp.is_cuda_available() else "cpu")


def device_name(device: str) -> str:
    """Return the accelerator's name (``torch.cuda.get_device_name``, else Warp's), or ``cpu``."""
    wp_device = wp.get_device(device)
    if not wp_device.is_cuda:
        return "cpu"
    if torch.cuda.is_available():
        return torch.cuda.get_device_name(wp_device.ordinal)
    return wp_device.name


def default_tag(device: str) -> str:
    """Return ``<device name slug>_<UTC date>``, e.g. ``nvidia-h100-80gb-hbm3_20261213``."""
    slug = re.sub(r"[^a-z0-9]+", "-", device_name(device).lower()).strip("-")
    return f"{slug}_{datetime.datetime.now(datetime.UTC):%Y%m%d}"


def synchronize(device: str) -> None:
    """Wait for all queued Warp and torch work on ``device``."""
    wp.synchronize_device(device)
    if wp.get_device(device).is_cuda:
        torch.cuda.synchronize(device)


def shared_stream(device: str):
    """Run torch on Warp's stream of ``device`` (as mjlab's sim_data does), so the two never race; no-op on CPU."""
    if not wp.get_device(device).is_cuda:
        return contextlib.nullcontext()
    return torch.cuda.stream(torch.cuda.ExternalStream(wp.get_stream(device).cuda_stream, device=device))


def slice_count(wheel_model: str) -> float:
    """Return N for ``slices:N``, NaN for the other wheel models (and for a name that does not parse)."""
    try:
        model = WheelModel.parse(wheel_model)
    except ValueError:  # measure_config records the parse error as the row's status
        return NAN
    return float(model.slices) if model.kind is WheelModelKind.SLICES else NAN


def new_row(wheel_model: str, num_worlds: int, settings: BenchmarkSettings, *, tag: str, kind: str = "env"
            ) -> BenchmarkRow:
    """An unmeasured row for one configuration (device, date, options filled in)."""
    device = resolve_device(settings.device)
    return BenchmarkRow(
        tag=tag, device_name=device_name(device), date=f"{datetime.datetime.now(datetime.UTC):%Y-%m-%d}",
        wheel_model=wheel_model, slices=slice_count(wheel_model), num_worlds=num_worlds, kind=kind,
        cuda_graph=int(wp.get_device(device).is_cuda and settings.cuda_graph),
        mixed_precision=int(settings.mixed_precision), options=settings.options_label(),
    )


def guarded_measurement(row: BenchmarkRow, device: str, measure) -> BenchmarkRow:
    """Run ``measure(holder)`` on the shared stream, add memory columns, record any failure in ``row.status``.

    ``measure`` keeps what it builds in the dict ``holder`` (an env under ``"env"`` is closed), so it is freed
    before the next configuration even when the measurement fails."""
    is_cuda = wp.get_device(device).is_cuda
    if is_cuda:
        torch.cuda.empty_cache()
        torch.cuda.reset_peak_memory_stats(device)
    warp_baseline = _warp_mem_used(device)
    holder: dict = {}
    try:
        with shared_stream(device):
            measure(holder)
        if is_cuda:
            row.torch_peak_mem_gib = torch.cuda.max_memory_allocated(device) / GIB
            row.warp_mem_gib = (_warp_mem_used(device) - warp_baseline) / GIB
            row.gpu_mem_gib = row.torch_peak_mem_gib + row.warp_mem_gib
            free, total = torch.cuda.mem_get_info(device)
            row.device_mem_used_gib = (total - free) / GIB
    except Exception as error:  # noqa: BLE001 -- one failed configuration must not end the sweep
        row.status = failure_status(error)
    finally:
        env = holder.pop("env", None)
        holder.clear()
        if env is not None:
            env.close()
        del env
        gc.collect()
        if is_cuda:
            torch.cuda.empty_cache()
    return row


OUT_OF_MEMORY = re.compile(r"out of memory|failed to allocate \d+ bytes|can.t allocate memory")
"""Allocation-failure messages (lower case): torch CUDA, Warp, torch CPU."""


def _warp_mem_used(device: str) -> float:
    """Bytes in use in Warp's mempool on ``device``; NaN on CPU or when the mempool is off."""
    if not wp.get_device(device).is_cuda or not wp.is_mempool_enabled(device):
        return NAN
    return float(wp.get_mempool_used_mem_current(device))


def failure_status(error: BaseException) -> str:
    """One-line status for a failed configuration: ``oom: ...`` for allocation failures, else ``error: ...``."""
    message = " ".join(str(error).split())[:300]
    text = message.lower()
    is_oom = isinstance(error, torch.OutOfMemoryError) or OUT_OF_MEMORY.search(text) is not None
    return f"{'oom' if is_oom else 'error'}: {type(error).__name__}: {message}"


def is_finite_rate(value: float) -> bool:
    """True for a measured, positive, finite rate."""
    return math.isfinite(value) and value > 0.0
