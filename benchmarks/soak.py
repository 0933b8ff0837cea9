"""Soak check: many env steps, random or a policy's actions; the learner sees only finite values, nothing overflows.

    python -m benchmarks.soak                                       # 100,000 steps × 4096 worlds (GPU)
    python -m benchmarks.soak --steps 3000 --max-minutes 1.5         # a short one (the GPU suite's)
    python -m benchmarks.soak --device cpu --worlds 4 --steps 20     # CPU smoke
    python -m benchmarks.soak --device cpu --worlds 16 --steps 300 --checkpoint policies/pump   # a trained gait's rows
    python -m benchmarks.soak --checkpoint policies/pump --sim contact_solimp_dmin=0.95 contact_solimp_dmax=0.99

Checks, accumulated on the device every step (no host sync inside the loop, except every ``--sync-every`` steps
for the time budget):
- every value the learner reads is finite: policy / critic / AMP observations, rewards, the terminal AMP
  windows and the per-step log values;
- no world overflows a solver buffer (``sim.overflow_flags``: contacts, constraint rows, broad/narrow phase);
- resets keep every world alive: no world terminates on the first step after a reset ``--max-restart-streak``
  times in a row (a reset state that cannot stand), and done flags are 0/1.
With ``--checkpoint`` a policy acts instead (its mean action): the contacts and constraint rows a skating robot
makes, which random actions (robots that fall and lie) understate. Reported: steps and env-steps/s, the mean and
the most contacts and constraint rows per world, resets by termination reason, among them worlds reset for
non-finite physics (``NON_FINITE``: the env catches NaN/inf state and restarts the world), the longest restart
streak.
Writes ``<out-dir>/<tag>_soak.json``; exits 1 when a check fails.
"""

from __future__ import annotations

import json
import logging
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import torch
import tyro
import warp as wp

from benchmarks.common import default_tag, resolve_device, shared_stream, synchronize
from benchmarks.measure import _random_actions
from newton_skate.tasks import pump_glide


@dataclass(kw_only=True)
class SoakArgs:
    """Random-action soak of the training env."""

    worlds: int = 4096
    steps: int = 100_000
    """Control steps (each steps every world once)."""
    max_minutes: float | None = None
    """Stop early after this many minutes (the report says how many steps ran)."""
    wheel_model: str = "slices:9"
    gait: str = pump_glide.NAME
    device: str | None = None
    seed: int = 0
    sim: tuple[str, ...] = ()
    """Simulator options, ``NAME=VALUE`` of ``SimConfig`` fields as in ``evaluate.py --sim`` (e.g.
    ``contact_solimp_dmin=0.95 contact_solimp_dmax=0.99``, ``ground_contacts=wheels``, ``njmax=622``,
    ``physics_dt=0.006666666666666667 decimation=3``); none: the defaults. With ``--checkpoint`` the control period
    must stay the policies' 0.02 s."""
    checkpoint: Path | None = None
    """A policy that acts instead of random actions (a relay folder, run folder or ``model_<it>.pt``)."""
    max_restart_streak: int = 3
    """Fail when a world terminates on the first step after a reset this many times in a row."""
    sync_every: int = 500
    """Steps between host checks of the time budget."""
    out_dir: Path = Path("benchmarks/results")
    tag: str | None = None
    """File-name prefix; None: ``<device name>_<UTC date>``."""


def _nonfinite(tensor: torch.Tensor) -> torch.Tensor:
    return (~torch.isfinite(tensor)).sum()


LEARNER_INPUTS = ("policy_obs", "critic_obs", "amp_obs", "reward", "terminal_amp_obs", "log_values")


class SoakChecks:
    """The soak's checks, accumulated on the device one env step at a time (``update``), read once (``report``)."""

    def __init__(self, num_worlds: int, *, num_reasons: int, time_out_code: int, device: str):
        self.num_reasons = num_reasons
        self.time_out_code = time_out_code
        zeros = lambda *shape, dtype=torch.int64: torch.zeros(shape, dtype=dtype, device=device)  # noqa: E731
        self.nonfinite = zeros(len(LEARNER_INPUTS))
        self.resets_by_reason = zeros(num_reasons)
        self.invalid_done = zeros()
        self.overflowed = zeros(num_worlds, dtype=torch.bool)
        self.steps_since_reset = zeros(num_worlds) + 1  # the first checked step follows the untimed warm-up step
        self.streak = zeros(num_worlds)
        self.max_streak = zeros()

    def update(self, obs, reward: torch.Tensor, done: torch.Tensor, extras: dict, reason: torch.Tensor,
               overflow_flags: torch.Tensor) -> None:
        """Add one env step: what ``env.step`` returned, the termination reasons and the solver overflow flags."""
        log_values = torch.stack(list(extras["log"].values())) if extras["log"] else reward[:0]
        self.nonfinite += torch.stack([_nonfinite(obs["policy"]), _nonfinite(obs["critic"]), _nonfinite(obs["amp"]),
                                       _nonfinite(reward), _nonfinite(extras["terminal_amp_obs"]),
                                       _nonfinite(log_values)])
        self.invalid_done += ((done != 0) & (done != 1)).sum()
        self.overflowed |= overflow_flags != 0
        is_done = done != 0
        # one-hot sum instead of bincount or mask indexing: no host sync per step
        codes = reason.to(torch.int64).clamp(0, self.num_reasons - 1)
        self.resets_by_reason += (torch.nn.functional.one_hot(codes, self.num_reasons) * is_done[:, None]).sum(dim=0)
        self.steps_since_reset += 1
        # a world that ends its episode on the very step after a reset (time-outs excepted) restarts badly
        immediate = is_done & (self.steps_since_reset <= 1) & (reason != self.time_out_code)
        zero = torch.zeros_like(self.streak)
        self.streak = torch.where(immediate, self.streak + 1, torch.where(is_done, zero, self.streak))
        self.max_streak = torch.maximum(self.max_streak, self.streak.max())
        self.steps_since_reset = torch.where(is_done, zero, self.steps_since_reset)

    def report(self, reason_names: dict[int, str], *, max_restart_streak: int) -> dict:
        """Host-side summary (one sync) with ``failures`` (empty when every check held) and ``passed``."""
        counts = dict(zip(LEARNER_INPUTS, self.nonfinite.tolist(), strict=True))
        by_reason = {reason_names[code]: int(n) for code, n in enumerate(self.resets_by_reason.tolist())
                     if code in reason_names}
        report = {
            "nonfinite_values": counts,
            "overflow_worlds": int(self.overflowed.sum().item()),
            "resets_by_reason": by_reason,
            "worlds_reset_for_nonfinite_physics": by_reason.get("non_finite", 0),
            "max_restart_streak": int(self.max_streak.item()),
            "invalid_done_values": int(self.invalid_done.item()),
        }
        failures = []
        if sum(counts.values()):
            failures.append(f"{sum(counts.values())} non-finite values reached the learner ({counts})")
        if report["overflow_worlds"]:
            failures.append(f"{report['overflow_worlds']} world(s) overflowed a solver buffer")
        if report["max_restart_streak"] >= max_restart_streak:
            failures.append(f"a world terminated right after {report['max_restart_streak']} consecutive resets")
        if report["invalid_done_values"]:
            failures.append(f"{report['invalid_done_values']} done values not 0/1")
        report["failures"] = failures
        report["passed"] = not failures
        return report


SOAK_SETS = {"num_worlds": "--worlds", "wheel_model": "--wheel-model", "device": "--device"}
"""``SimConfig`` fields the soak sets from its own flags."""


def soak_sim_options(items: tuple[str, ...], *, policy: bool) -> dict:
    """``--sim`` → checked ``SimConfig`` keyword arguments; ``ValueError`` naming a bad field, one the soak sets
    itself, or (with a ``policy`` acting) a control period other than the policies' 0.02 s."""
    from newton_skate.sim.config import checked_sim_options

    try:
        return checked_sim_options(items, owned=SOAK_SETS, keep_control_period=policy)
    except ValueError as error:
        raise ValueError(f"--sim: {error}") from None


def run_soak(args: SoakArgs) -> dict:
    """Step the env with random actions, accumulate the checks on the device; return (and write) the report."""
    from newton_skate.env.skate_env import TERMINATION_NAMES, SkateEnv
    from newton_skate.kernels.terminations import TerminationReason
    from newton_skate.motion.dataset import MotionDataset, default_dataset_path
    from newton_skate.sim.simulator import SimConfig
    from newton_skate.tasks import GAITS

    if args.worlds < 1 or args.steps < 1:
        raise ValueError(f"--worlds and --steps must be >= 1, got {args.worlds} and {args.steps}")
    options = soak_sim_options(args.sim, policy=args.checkpoint is not None)
    device = resolve_device(args.device)
    with shared_stream(device):
        motion = MotionDataset(default_dataset_path(args.gait), device=device, seed=args.seed)
        env = SkateEnv(GAITS[args.gait](), num_envs=args.worlds, device=device, seed=args.seed, motion=motion,
                       sim_cfg=SimConfig(num_worlds=args.worlds, wheel_model=args.wheel_model, device=device,
                                         **options))
        actions = _random_actions(env, count=16, seed=args.seed)
        policy = None
        if args.checkpoint is not None:
            from newton_skate.eval.newton_engine import NewtonEngine

            engine = NewtonEngine(args.gait, checkpoint=args.checkpoint, wheel_model=args.wheel_model, device=device,
                                  seed=args.seed, progress=False)
            engine.load_policy(env)
            policy = engine.policy
        checks = SoakChecks(args.worlds, num_reasons=max(TERMINATION_NAMES) + 1,
                            time_out_code=int(TerminationReason.TIME_OUT), device=env.device)
        flags = wp.to_torch(env.sim.overflow_flags)
        reason = env.buf.reason_t
        # the most contacts / constraint rows any world needed: what the buffers must hold (nconmax, njmax)
        contacts = wp.to_torch(env.sim.buffers.contact_count)
        nefc = wp.to_torch(env.sim.solver.mjw_data.nefc)[: args.worlds]
        most = torch.zeros(2, dtype=torch.int64, device=env.device)
        total = torch.zeros(2, dtype=torch.float64, device=env.device)
        obs, *_ = env.step(actions[0])  # graph capture / kernel load, untimed and unchecked
        synchronize(device)
        start = time.perf_counter()
        steps_done = 0
        for step in range(args.steps):
            if policy is None:
                action = actions[step % len(actions)]
            else:
                with torch.inference_mode():
                    action = policy(obs)
            obs, reward, done, extras = env.step(action)
            checks.update(obs, reward, done, extras, reason, flags)
            now = torch.stack([contacts, nefc])
            most = torch.maximum(most, now.max(dim=1).values.to(torch.int64))
            total += now.to(torch.float64).mean(dim=1)
            steps_done = step + 1
            if args.max_minutes is not None and steps_done % args.sync_every == 0:
                synchronize(device)
                if (time.perf_counter() - start) / 60.0 > args.max_minutes:
                    break
        synchronize(device)
        seconds = time.perf_counter() - start

    report = {
        "device": device, "worlds": args.worlds, "wheel_model": args.wheel_model, "gait": args.gait,
        "actions": "random" if args.checkpoint is None else f"policy {args.checkpoint}", "sim_options": options,
        "steps_requested": args.steps, "steps": steps_done, "seconds": seconds,
        "env_steps_per_s": args.worlds * steps_done / seconds,
        **checks.report(TERMINATION_NAMES, max_restart_streak=args.max_restart_streak),
    }
    report["contacts_max"], report["constraint_rows_max"] = most.tolist()
    report["contacts_mean"], report["constraint_rows_mean"] = (total / max(steps_done, 1)).tolist()
    report["nconmax"], report["njmax"] = env.sim.nconmax, env.sim.njmax
    tag = args.tag or default_tag(device)
    args.out_dir.mkdir(parents=True, exist_ok=True)
    path = args.out_dir / f"{tag}_soak.json"
    path.write_text(json.dumps(report, indent=2))
    report["path"] = str(path)
    env.close()
    return report


def main(argv: list[str] | None = None) -> None:
    """Parse flags, soak, print the report; exit 1 when a check failed."""
    wp.config.log_level = logging.WARNING
    report = run_soak(tyro.cli(SoakArgs, args=argv, prog="python -m benchmarks.soak"))
    print(f"soak {report['wheel_model']} × {report['worlds']} worlds, {report['steps']}/{report['steps_requested']} "
          f"steps in {report['seconds']:.1f} s ({report['env_steps_per_s']:,.0f} env-steps/s) on {report['device']}")
    print(f"  resets by reason: {report['resets_by_reason']}")
    print(f"  worlds reset for non-finite physics: {report['worlds_reset_for_nonfinite_physics']}, "
          f"overflow worlds: {report['overflow_worlds']}, longest restart streak: {report['max_restart_streak']}")
    print(f"  actions: {report['actions']}; contacts / constraint rows per world, mean: "
          f"{report['contacts_mean']:.1f} / {report['constraint_rows_mean']:.1f}")
    print(f"  most contacts / constraint rows in one world: {report['contacts_max']} / "
          f"{report['constraint_rows_max']} (capacity {report['nconmax']} / {report['njmax']} per world)")
    print(f"  non-finite values reaching the learner: {report['nonfinite_values']}")
    print("PASS" if report["passed"] else "FAIL: " + "; ".join(report["failures"]))
    print(f"JSON: {report['path']}")
    if not report["passed"]:
        sys.exit(1)


if __name__ == "__main__":
    main()
