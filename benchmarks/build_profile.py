"""Where the env's build time goes: its stages timed (process CPU time and wall) at several world counts.

    python -m benchmarks.build_profile --device cpu --worlds 64 256 1024 2048
    python -m benchmarks.build_profile --worlds 4096 16384            # GPU
    python -m benchmarks.build_profile --device cpu --worlds 2 --no-env --cprofile 20   # + top cProfile rows

Each stage is a function of Newton / MuJoCo Warp / ours wrapped for the run (nothing in the package changes)
with a timer; a stage called inside another stage's call is listed indented and is also in its parent's time.
Rows in parentheses cut across the stages: Warp kernel launches (on CPU the host runs the kernels, device work
that a GPU does in a fraction of the time) and Python's cyclic GC. The top-level stages sum to at most ``total``;
``rest`` is what they leave over (the simulator's and env's buffers, initial reset and randomisation).
A 2-world build runs first so Warp's module loads (and a first-time kernel compile) are not in any row.
Process CPU time is the number to compare on a shared machine; on GPU it also leaves out device work.
Writes ``<out-dir>/<tag>_build_profile.json`` when ``--tag`` is given.
"""

from __future__ import annotations

import contextlib
import cProfile
import gc
import io
import json
import pstats
import resource
import time
from dataclasses import dataclass
from pathlib import Path

import tyro
import warp as wp

KERNELS = "(Warp kernel launches: device work, run by the host on CPU)"
GC = "(Python cyclic GC)"
STAGES: dict[str, tuple[str, str, str]] = {
    "motion dataset": ("newton_skate.motion.dataset", "MotionDataset", "__init__"),
    "USD open + add_usd + layout": ("newton_skate.sim.model", "", "load_robot_builder"),
    "replicate": ("newton", "ModelBuilder", "replicate"),
    "add_ground_plane": ("newton", "ModelBuilder", "add_ground_plane"),
    "finalize": ("newton", "ModelBuilder", "finalize"),
    "SolverMuJoCo": ("newton.solvers", "SolverMuJoCo", "__init__"),
    "  put_model": ("mujoco_warp", "", "put_model"),
    "  put_data": ("mujoco_warp", "", "put_data"),
    "  notify_model_changed": ("newton.solvers", "SolverMuJoCo", "notify_model_changed"),
    "CollisionPipeline": ("newton", "CollisionPipeline", "__init__"),
    KERNELS: ("warp", "", "launch"),
    KERNELS + " ": ("warp", "", "launch_tiled"),
}
"""Label → (module, class or "" for a module function, attribute). Indented labels nest in the one above;
labels in parentheses cut across the stages (both launch functions count into one row)."""


@dataclass(kw_only=True)
class BuildProfileArgs:
    """Time the build stages of the env (or the simulator alone) at several world counts."""

    worlds: tuple[int, ...] = (4096,)
    """World counts to build, one after another (each build is timed on its own)."""
    wheel_model: str = "slices:9"
    """Wheel collision model of the asset (``slices:N``, ``sphere``, ...)."""
    device: str | None = None
    """Warp device (``cpu``, ``cuda:0``); None: Warp's preferred device."""
    env: bool = True
    """Build the whole ``SkateEnv`` (what ``benchmarks.throughput`` times as ``build_s``); False: the simulator."""
    cprofile: int = 0
    """Print this many cProfile rows (cumulative) of the last world count's build; 0: no cProfile."""
    out_dir: Path = Path("benchmarks/results")
    """Folder of the JSON written with ``--tag``."""
    tag: str | None = None
    """Write ``<out-dir>/<tag>_build_profile.json``; None: print only."""


class _StageTimers:
    """Wraps each stage's function with a (CPU, wall) timer; only the outermost call of a stage counts."""

    def __init__(self):
        self.cpu: dict[str, float] = {}
        self.wall: dict[str, float] = {}
        self._patched: list[tuple[object, str, object]] = []
        self._depth: dict[str, int] = {}
        self._gc_start = 0.0

    def __enter__(self):
        import importlib

        for label, (module_name, class_name, attr) in STAGES.items():
            owner = importlib.import_module(module_name)
            if class_name:
                owner = getattr(owner, class_name)
            original = getattr(owner, attr)
            setattr(owner, attr, self._timed(label.rstrip(), original))
            self._patched.append((owner, attr, original))
        gc.callbacks.append(self._on_gc)
        return self

    def __exit__(self, *exc):
        gc.callbacks.remove(self._on_gc)
        for owner, attr, original in reversed(self._patched):
            setattr(owner, attr, original)

    def _add(self, label: str, cpu: float, wall: float) -> None:
        self.cpu[label] = self.cpu.get(label, 0.0) + cpu
        self.wall[label] = self.wall.get(label, 0.0) + wall

    def _timed(self, label, original):
        def wrapper(*args, **kwargs):
            self._depth[label] = self._depth.get(label, 0) + 1
            cpu, wall = time.process_time(), time.perf_counter()
            try:
                return original(*args, **kwargs)
            finally:
                self._depth[label] -= 1
                if self._depth[label] == 0:
                    self._add(label, time.process_time() - cpu, time.perf_counter() - wall)

        return wrapper

    def _on_gc(self, phase: str, info: dict) -> None:
        if phase == "start":
            self._gc_start = time.process_time()
        else:
            elapsed = time.process_time() - self._gc_start
            self._add(GC, elapsed, elapsed)


def _build(num_worlds: int, args: BuildProfileArgs):
    from newton_skate.sim.simulator import SimConfig, SkateSimulator

    sim_cfg = SimConfig(num_worlds=num_worlds, wheel_model=args.wheel_model, device=args.device)
    if not args.env:
        return SkateSimulator(sim_cfg)
    from newton_skate.env.skate_env import SkateEnv
    from newton_skate.motion.dataset import MotionDataset, default_dataset_path
    from newton_skate.tasks import GAITS, pump_glide

    motion = MotionDataset(default_dataset_path(pump_glide.NAME), device=args.device, seed=0)
    return SkateEnv(GAITS[pump_glide.NAME](), num_envs=num_worlds, device=args.device, motion=motion, sim_cfg=sim_cfg)


def profile_build(num_worlds: int, args: BuildProfileArgs, profiler: cProfile.Profile | None = None) -> dict:
    """Build once at ``num_worlds``; return ``{"worlds", "cpu_s": {stage: s}, "wall_s": {...}, "peak_rss_gib"}``
    with ``total`` and ``rest`` (total minus the top-level stages) among the stages."""
    with _StageTimers() as timers:
        cpu, wall = time.process_time(), time.perf_counter()
        with profiler or contextlib.nullcontext():
            built = _build(num_worlds, args)
            wp.synchronize()
        total_cpu, total_wall = time.process_time() - cpu, time.perf_counter() - wall
    del built
    result = {"worlds": num_worlds, "cpu_s": {}, "wall_s": {}}
    for key, times, total in (("cpu_s", timers.cpu, total_cpu), ("wall_s", timers.wall, total_wall)):
        stages = {label: times.get(label, 0.0) for label in dict.fromkeys([*(k.rstrip() for k in STAGES), GC])}
        top = sum(t for label, t in stages.items() if not label.startswith((" ", "(")))
        result[key] = {**stages, "rest": total - top, "total": total}
    result["peak_rss_gib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    return result


def format_table(results: list[dict], key: str = "cpu_s") -> str:
    """Markdown table: one row per stage, one column per world count."""
    labels = list(results[0][key])
    head = "| stage | " + " | ".join(f"{r['worlds']} worlds" for r in results) + " |"
    rule = "|---|" + "---:|" * len(results)
    rows = [
        f"| {label.replace('  ', '&nbsp;&nbsp;')} | " + " | ".join(f"{r[key][label]:.2f}" for r in results) + " |"
        for label in labels
    ]
    return "\n".join([head, rule, *rows])


def main(args: BuildProfileArgs) -> list[dict]:
    wp.config.quiet = True
    profile_build(2, args)  # loads (first time: compiles) every Warp module, so no row pays for it
    results, profiler = [], None
    for i, num_worlds in enumerate(args.worlds):
        profiler = cProfile.Profile() if args.cprofile and i == len(args.worlds) - 1 else None
        results.append(profile_build(num_worlds, args, profiler))
        print(f"{num_worlds} worlds: {results[-1]['cpu_s']['total']:.2f} s CPU", flush=True)
    print("process CPU seconds\n" + format_table(results) + "\n\nwall seconds\n" + format_table(results, "wall_s"))
    if profiler is not None:
        text = io.StringIO()
        pstats.Stats(profiler, stream=text).sort_stats("cumulative").print_stats(args.cprofile)
        print(text.getvalue())
    if args.tag is not None:
        path = args.out_dir / f"{args.tag}_build_profile.json"
        path.write_text(json.dumps({"wheel_model": args.wheel_model, "env": args.env, "results": results}, indent=1))
        print(f"wrote {path}")
    return results


if __name__ == "__main__":
    main(tyro.cli(BuildProfileArgs, prog="python -m benchmarks.build_profile"))
