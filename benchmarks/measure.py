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
import io
import time

import torch
import warp as wp

from benchmarks.common import (
    NAN,
    BenchmarkRow,
    BenchmarkSettings,
    failure_status,
    guarded_measurement,
    is_finite_rate,
    new_row,
    resolve_device,
    synchronize,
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

    from newton_skate.amp.runner_cfg import amp_runner_cfg, build_train_cfg

    cfg = amp_runner_cfg(settings.gait)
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

