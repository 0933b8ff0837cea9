"""Where an env step's time goes: the parts of ``SkateEnv.step`` timed with a device sync around each.

    python -m benchmarks.step_profile                       # 4096 worlds, slices:9, GPU
    python -m benchmarks.step_profile --device cpu --worlds 2 --steps 3 --warmup 1

Each part is wrapped (on the instance, nothing in the package changes) with ``synchronize → run → synchronize``,
so a part's time is its own GPU + host time; the sum is the fully serialized step (run without the whole-step
CUDA graph: a sync cannot sit inside a graph). Before the wrapping, the ordinary step time is measured with the
graph as configured and without it: their ratio is what replaying the step as one graph buys.
Writes ``<out-dir>/<tag>_step_profile.json``.
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass
from pathlib import Path

import tyro
import warp as wp

from benchmarks.common import default_tag, resolve_device, shared_stream, synchronize
from benchmarks.measure import SyncTimer, _random_actions
from newton_skate.tasks import pump_glide

PARTS = {
    "domain randomization (every interval_steps)": ("env", "_apply_pending_randomization"),
    "physics (sim.simulate)": ("sim", "simulate"),
    "gather controlled joints": ("env", "_gather_controlled"),
    "resets": ("env", "_reset_done_worlds"),
    "  solver buffer reset": ("solver", "reset"),
    "  apply reset (FK)": ("sim", "apply_reset"),
    "observations + AMP refill": ("env", "_compute_observations"),
}
"""Label → (owner, method). Nested parts (indented) are also inside their parent's time."""


@dataclass(kw_only=True)
class StepProfileArgs:
    """Profile the parts of one env step."""

    worlds: int = 4096
    wheel_model: str = "slices:9"
    gait: str = pump_glide.NAME
    steps: int = 100
    """Timed env steps (each part synchronized)."""
    warmup: int = 20
    device: str | None = None
    cuda_graph: bool = True
    seed: int = 0
    out_dir: Path = Path("benchmarks/results")
    tag: str | None = None


def profile_step(args: StepProfileArgs) -> dict:
    """Build the env, time ordinary steps, then time every part with syncs; return (and write) the result."""
    from newton_skate.env.skate_env import SkateEnv
    from newton_skate.motion.dataset import MotionDataset, default_dataset_path
    from newton_skate.sim.simulator import SimConfig
    from newton_skate.tasks import GAITS

    device = resolve_device(args.device)
    with shared_stream(device):
        motion = MotionDataset(default_dataset_path(args.gait), device=device, seed=args.seed)
        sim_cfg = SimConfig(num_worlds=args.worlds, wheel_model=args.wheel_model, device=device,
                            use_cuda_graph=args.cuda_graph)
        env = SkateEnv(GAITS[args.gait](), num_envs=args.worlds, device=device, seed=args.seed, motion=motion,
                       sim_cfg=sim_cfg)
        actions = _random_actions(env, count=8, seed=args.seed)
        for i in range(max(args.warmup, 1)):
            env.step(actions[i % len(actions)])
        step_ms = {}
        for use_graph in dict.fromkeys([env.use_cuda_graph, False]):
            env.use_cuda_graph = use_graph
            env.step(actions[0])
            synchronize(device)
            start = time.perf_counter()
            for i in range(args.steps):
                env.step(actions[i % len(actions)])
            synchronize(device)
            step_ms["graph" if use_graph else "no graph"] = 1e3 * (time.perf_counter() - start) / args.steps
        unsynchronized_ms = min(step_ms.values())

        owners = {"env": env, "sim": env.sim, "solver": env.sim.solver}
        timers = {label: SyncTimer(owners[owner], name, device) for label, (owner, name) in PARTS.items()}
        whole = SyncTimer(env, "step", device)
        for i in range(args.steps):
            env.step(actions[i % len(actions)])

    parts_ms = {label: 1e3 * timer.seconds / args.steps for label, timer in timers.items() if timer.seconds > 0}
    parts_ms["whole step (synchronized parts)"] = 1e3 * whole.seconds / args.steps
    top_level = [label for label in PARTS if not label.startswith(" ")]
    parts_ms["rest: actions, task kernels, episode log, AMP append (by difference)"] = parts_ms[
        "whole step (synchronized parts)"] - sum(parts_ms.get(label, 0.0) for label in top_level)
    result = {
        "device": device, "worlds": args.worlds, "wheel_model": args.wheel_model, "gait": args.gait,
        "steps": args.steps, "cuda_graph": args.cuda_graph,
        "unsynchronized_step_ms": unsynchronized_ms,
        "step_ms": step_ms,
        "env_steps_per_s": args.worlds / (unsynchronized_ms / 1e3),
        "parts_ms": parts_ms,
    }
    tag = args.tag or default_tag(device)
    args.out_dir.mkdir(parents=True, exist_ok=True)
    path = args.out_dir / f"{tag}_step_profile.json"
    path.write_text(json.dumps(result, indent=2))
    result["path"] = str(path)
    return result


def main(argv: list[str] | None = None) -> None:
    """Parse flags, profile, print one line per part."""
    wp.config.log_level = logging.WARNING
    result = profile_step(tyro.cli(StepProfileArgs, args=argv, prog="python -m benchmarks.step_profile"))
    print(f"{result['wheel_model']} × {result['worlds']} on {result['device']}: "
          f"{result['unsynchronized_step_ms']:.2f} ms per step ({result['env_steps_per_s']:,.0f} env-steps/s); "
          + ", ".join(f"{k}: {v:.2f} ms" for k, v in result["step_ms"].items()))
    for label, ms in result["parts_ms"].items():
        print(f"  {label:<58} {ms:8.3f} ms")
    print(f"JSON: {result['path']}")


if __name__ == "__main__":
    main()
