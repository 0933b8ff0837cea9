"""Measure one benchmark configuration (wheel model × world count): env-only and training env-steps/s.

Timing rules (the same for every configuration):
- warm-up steps / iterations run first and are not timed (they also capture the CUDA graph and load kernels);
- the device is synchronized (``wp.synchronize_device`` and ``torch.cuda.synchronize``) right before and right
  after the timed region only, so nothing inside it waits on the host;
- env-steps/s = ``num_envs × steps / seconds``; training env-steps/s = ``num_envs × num_steps_per_env ×
  iterations / seconds`` of ``OnPolicyRunner.learn(iterations)``, timed by us: rollout (policy inference + env
  steps + AMP bookkeeping) and the PPO + discriminator update. The runner has no log dir, so rsl-rl writes no
  tensorboard files or checkpoints and prints nothing (its "Steps per second" line needs a writer); the timed region
  is the learner's own work only.
- Contacts and constraint rows per world are sampled in a separate, untimed pass after the timed one, from
  ``sim.buffers.contact_count`` (ground contacts of each world) and MuJoCo Warp's ``Data.nefc`` (rows per world,
  last substep), accumulated on the device: mean and max over worlds × steps.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import gc
import io
import math
import re
import time
from dataclasses import dataclass

import torch
import warp as wp

from newton_skate.robot.skate import WheelModel, WheelModelKind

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
    gait: str = "pump"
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
    ground_contacts: str | None = None
    """``wheels``: only the wheels collide with the ground, other bodies' touch is a height test (default ``all``)."""
    nconmax: int | None = None
    """Contacts per world (default: ``contact_capacity`` of the wheel model)."""
    njmax: int | None = None
    """Constraint rows per world (default: 5 × nconmax + joint limits)."""
    # --- learner options (None: the gait's runner config)
    num_learning_epochs: int | None = None
    """PPO epochs per iteration (runner config 5)."""
    num_mini_batches: int | None = None
    """PPO mini-batches per epoch (runner config 4)."""
    disc_updates: int | None = None
    """Discriminator optimizer steps per iteration (``AMPCfg.num_updates_per_iteration``)."""
    disc_batch_size: int | None = None
    """Policy windows (and as many reference windows) per discriminator step (``AMPCfg.batch_size``)."""
    fused_adam: bool = False
    """Rebuild PPO's and D's Adam optimizers with ``fused=True`` (torch's fused kernel, CUDA or CPU)."""
    torch_compile_mode: str | None = None
    """rsl-rl's ``torch_compile_mode`` for actor and critic (e.g. ``reduce-overhead``); None: off."""
    label: str | None = None
    """Text of the CSV's ``options`` column; None: built from the options that differ from their defaults."""

    def sim_overrides(self) -> dict:
        """SimConfig fields set by this run's flags."""
        names = ("solver_iterations", "ls_iterations", "cone", "solver", "tolerance", "ls_tolerance", "warm_start",
                 "ground_contacts", "nconmax", "njmax")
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


def measure_config(wheel_model: str, num_worlds: int, settings: BenchmarkSettings, *, tag: str,
                   bare_row: BenchmarkRow | None = None) -> BenchmarkRow:
    """Measure one configuration; an out-of-memory or any other failure is recorded in ``status``, not raised.

    With ``bare_row`` (a ``kind="bare"`` row), the env's own simulator is also timed without the env (bare physics,
    ``benchmarks/ceiling.py``) right after the env-only steps, its worlds first reset to the standing crouch: the
    same model, solver and buffers, no second build."""
    row = new_row(wheel_model, num_worlds, settings, tag=tag)
    device = resolve_device(settings.device)
    measured = guarded_measurement(
        row, device, lambda holder: _measure_into(row, holder, wheel_model, num_worlds, settings, device, bare_row))
    if bare_row is not None and bare_row.status == "ok" and not is_finite_rate(bare_row.env_steps_per_s):
        bare_row.status = "skipped: env failed before the bare-physics timing" if row.status != "ok" else "ok"
    return measured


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


def _measure_into(row: BenchmarkRow, holder: dict, wheel_model: str, num_worlds: int,
                  settings: BenchmarkSettings, device: str, bare_row: BenchmarkRow | None = None) -> None:
    """Build the env, time env-only steps, sample contacts, then time training; fill ``row`` as it goes."""
    from newton_skate.env.skate_env import SkateEnv
    from newton_skate.motion.dataset import MotionDataset, default_dataset_path
    from newton_skate.sim.simulator import SimConfig
    from newton_skate.tasks import GAITS

    start = time.perf_counter()
    motion = MotionDataset(default_dataset_path(settings.gait), device=device, seed=settings.seed)
    sim_cfg = SimConfig(num_worlds=num_worlds, wheel_model=wheel_model, device=device,
                        use_cuda_graph=settings.cuda_graph, **settings.sim_overrides())
    env = SkateEnv(GAITS[settings.gait](), num_envs=num_worlds, device=device, seed=settings.seed, motion=motion,
                   sim_cfg=sim_cfg)
    holder["env"] = env
    synchronize(device)
    row.build_s = time.perf_counter() - start
    row.nconmax, row.njmax = float(env.sim.nconmax), float(env.sim.njmax)

    actions = _random_actions(env, count=min(8, max(settings.warmup, settings.env_steps, 1)), seed=settings.seed)
    row.env_steps = settings.env_steps
    row.env_steps_per_s = time_env_steps(env, actions, steps=settings.env_steps, warmup=settings.warmup)
    row.env_step_cpu_ms = getattr(env, "last_timed_cpu_ms", NAN)
    _contact_stats_into(row, env, actions, steps=settings.stats_steps)
    if bare_row is not None:
        from benchmarks.ceiling import time_bare_into

        env.sim._set_initial_state()  # every world back to the standing crouch, PD targets held there
        try:
            time_bare_into(bare_row, env.sim, settings)
        except Exception as error:  # noqa: BLE001 -- the env row goes on to training
            bare_row.status = failure_status(error)
        env.reset()

    if settings.train_iterations > 0:
        runner = make_runner(env, motion, settings)
        holder["runner"] = runner
        row.num_steps_per_env = runner.cfg["num_steps_per_env"]
        row.train_iterations = settings.train_iterations
        if settings.train_warmup > 0:
            runner.learn(settings.train_warmup)
        update_timer = SyncTimer(runner.alg, "update", device)
        disc_timer = SyncTimer(runner.alg, "_update_discriminator", device)
        seconds = time_training(runner, iterations=settings.train_iterations, warmup=0)
        row.train_iteration_s = seconds / settings.train_iterations
        row.train_update_s = update_timer.seconds / settings.train_iterations
        row.train_disc_update_s = disc_timer.seconds / settings.train_iterations
        row.train_env_steps_per_s = num_worlds * row.num_steps_per_env * settings.train_iterations / seconds
        samples = num_worlds * row.num_steps_per_env
        row.rollout_us_per_sample = 1e6 * (row.train_iteration_s - row.train_update_s) / samples
        row.ppo_update_us_per_sample = 1e6 * (row.train_update_s - row.train_disc_update_s) / samples
        row.disc_update_us_per_sample = 1e6 * row.train_disc_update_s / samples


def _random_actions(env, *, count: int, seed: int) -> torch.Tensor:
    """Return ``count`` uniform [-1, 1] action batches ``[count, N, 21]``, drawn before timing starts."""
    generator = torch.Generator(device=env.device).manual_seed(seed)
    shape = (count, env.num_envs, env.num_actions)
    return torch.rand(shape, generator=generator, device=env.device) * 2.0 - 1.0


def time_env_steps(env, actions: torch.Tensor, *, steps: int, warmup: int) -> float:
    """Step ``env`` with pre-drawn random ``actions`` [K, N, 21]; return timed env-steps/s (NaN if steps is 0).

    At least one warm-up step always runs: the first ``step`` captures the CUDA graph, which must not be timed.
    """
    for i in range(max(warmup, 1)):
        env.step(actions[i % len(actions)])
    if steps <= 0:
        return NAN
    synchronize(env.device)
    start, cpu_start = time.perf_counter(), time.process_time()
    for i in range(steps):
        env.step(actions[i % len(actions)])
    synchronize(env.device)
    env.last_timed_cpu_ms = 1e3 * (time.process_time() - cpu_start) / steps  # read by _measure_into
    return env.num_envs * steps / (time.perf_counter() - start)


def _contact_stats_into(row: BenchmarkRow, env, actions: torch.Tensor, *, steps: int) -> None:
    """Sample ground contacts and MuJoCo Warp constraint rows per world over ``steps`` untimed env steps."""
    if steps <= 0:
        return
    contacts = wp.to_torch(env.sim.buffers.contact_count)
    nefc = wp.to_torch(env.sim.solver.mjw_data.nefc)[: env.num_envs]  # rows per world (last substep)
    sums = torch.zeros(2, dtype=torch.float64, device=env.device)
    maxima = torch.zeros(2, dtype=torch.int64, device=env.device)
    flags = wp.to_torch(env.sim.overflow_flags)
    overflowed = torch.zeros(env.num_envs, dtype=torch.bool, device=env.device)
    for i in range(steps):
        env.step(actions[i % len(actions)])
        overflowed |= flags != 0
        sample = torch.stack([contacts.to(torch.int64), nefc.to(torch.int64)])  # [2, W]
        sums += sample.sum(dim=1)
        maxima = torch.maximum(maxima, sample.amax(dim=1))
    means = (sums / (steps * env.num_envs)).tolist()
    row.contacts_mean, row.constraint_rows_mean = means
    row.contacts_max, row.constraint_rows_max = (float(v) for v in maxima.tolist())
    row.overflow_worlds = float(overflowed.sum().item())


def make_runner(env, motion, settings: BenchmarkSettings):
    """Build rsl-rl's ``OnPolicyRunner`` with the gait's AMP-PPO config, as train.py does (no log dir)."""
    from rsl_rl.runners import OnPolicyRunner

    from newton_skate.amp.runner_cfg import RUNNER_CFGS, build_train_cfg

    cfg = RUNNER_CFGS[settings.gait]()
    if settings.num_steps_per_env is not None:
        cfg.num_steps_per_env = settings.num_steps_per_env
    cfg.ppo.use_mixed_precision = settings.mixed_precision
    learner_fields = {  # flag → (config block, field)
        "num_learning_epochs": (cfg.ppo, "num_learning_epochs"),
        "num_mini_batches": (cfg.ppo, "num_mini_batches"),
        "disc_updates": (cfg.amp, "num_updates_per_iteration"),
        "disc_batch_size": (cfg.amp, "batch_size"),
    }
    for flag, (block, name) in learner_fields.items():
        value = getattr(settings, flag)
        if value is not None:
            if value < 1:
                raise ValueError(f"--{flag.replace('_', '-')} must be >= 1, got {value}")
            if name not in {f.name for f in dataclasses.fields(block)}:  # the learner config changed under us
                raise ValueError(f"--{flag.replace('_', '-')}: {type(block).__name__} has no field {name!r}")
            setattr(block, name, value)
    if settings.torch_compile_mode is not None:
        cfg.torch_compile_mode = settings.torch_compile_mode
    torch.manual_seed(settings.seed)
    with contextlib.redirect_stdout(io.StringIO()):  # model summaries
        runner = OnPolicyRunner(env, build_train_cfg(cfg), log_dir=None, device=env.device)
    runner.alg.set_motion_reference(motion)
    if settings.fused_adam:
        use_fused_adam(runner.alg)
    return runner


def use_fused_adam(alg) -> None:
    """Rebuild the PPO and discriminator Adam / AdamW optimizers with ``fused=True`` (same groups and settings).

    Called before the first update, so there is no optimizer state to carry over."""
    for name in ("optimizer", "discriminator_optimizer"):
        old = getattr(alg, name)
        if not isinstance(old, torch.optim.Adam):
            raise ValueError(f"--fused-adam: alg.{name} is {type(old).__name__}, not Adam or AdamW")
        if old.state:
            raise ValueError(f"--fused-adam: alg.{name} already has state (rebuild it before the first update)")
        groups = [{k: v for k, v in g.items() if k not in ("foreach", "fused")} for g in old.param_groups]
        new = type(old)(groups, fused=True)
        if not all(g["fused"] for g in new.param_groups):
            raise RuntimeError(f"--fused-adam: torch did not make alg.{name} fused")
        setattr(alg, name, new)


class SyncTimer:
    """Wrap ``owner.name`` (on the instance) to add up its wall time between device syncs (``seconds``).

    rsl-rl's update ends in host reads of its losses anyway, so the syncs add no wait the loop did not have."""

    def __init__(self, owner, name: str, device: str):
        self.seconds = 0.0
        inner = getattr(owner, name)

        def timed(*args, **kwargs):
            synchronize(device)
            start = time.perf_counter()
            out = inner(*args, **kwargs)
            synchronize(device)
            self.seconds += time.perf_counter() - start
            return out

        setattr(owner, name, timed)


def time_training(runner, *, iterations: int, warmup: int) -> float:
    """Run ``warmup`` untimed iterations, then return the seconds of ``runner.learn(iterations)``."""
    device = runner.env.device
    if warmup > 0:
        runner.learn(warmup)
    synchronize(device)
    start = time.perf_counter()
    runner.learn(iterations)
    synchronize(device)
    return time.perf_counter() - start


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
