"""Build the GPU kernel cache on a machine without a GPU, for a window whose cache was lost.

    python -m benchmarks.cuda_prebuild [--out .warp_cache_parts] [--arch 90] [--gaits pump push]

A fresh GPU machine compiles every Warp module before its first step (start-up ~117 s cold against ~45 s with the
cache, docs/dev/gpu.md). The cache a window brings back can be lost with the checkout; this rebuilds most of it here:

1. one CPU training iteration per gait (4 worlds) that hands over to a scratch relay with a one-trial evaluation,
   so that every Warp module a GPU job loads (env, resets, curriculum, rewards, the hand-over evaluation, Newton and
   MuJoCo Warp) is loaded in this process;
2. each loaded module compiled for ``sm_<arch>`` (90: H100 and H200) with Warp's NVRTC, at the block sizes a CUDA
   launch loads it with;
3. the CUDA binaries and metadata packed into ``--out`` as ``warp_cache.tgz.partNN`` (``gpu_ab.sh`` and the plan's
   ``unpack-cache`` read them there).

Why it hits: a module's cache id hashes its kernels' source and its options, the block size among them, not the
device. A CPU launch loads block size 1; a CUDA launch loads the module's default (256) or the block size it names
(MuJoCo Warp's tiled kernels: ``BlockDim``'s 32 / 64 / 128), so each module is compiled at 256, at any other size
this process hashed it with, and, when its kernels use tiles, at 32, 64 and 128. Checked against the module lines of
the 2026-12-13/15 H100 logs (``benchmarks/results/logs/``, ``h100_20261215/``): 57 of the 78 ids the GPU loaded are
among the prebuilt ones; the other 21 are our own kernels (changed since those runs) and CUDA-only variants (the
NxN broadphase, a tiled forward kinematics, ``repeat_array``), which still compile on the GPU. Uses Warp's module
internals (``user_modules``, ``Module._compile``): Warp is pinned exactly (pyproject).
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path

GPU_ARCH = 90
"""sm_90: the H100 and H200 the device tool lends."""
DEFAULT_BLOCK_DIM = 256
TILE_BLOCK_DIMS = (32, 64, 128)
"""The block sizes of MuJoCo Warp's tiled launches (``mujoco_warp._src.types.BlockDim``) other than 256."""
KEPT_SUFFIXES = (".cubin", ".meta")


def launch_block_dims(module) -> list[int]:
    """The block sizes a CUDA launch may load ``module`` with: its default, any size this process hashed it with
    (a CPU launch's 1 aside) and, for kernels that use tiles, MuJoCo Warp's tiled sizes."""
    dims = {module.options["block_dim"], *(dim for dim in module.hashers if dim != 1)}
    if any("tile" in getattr(kernel.adj, "source", "") for kernel in module.kernels.values()):
        dims |= set(TILE_BLOCK_DIMS)
    return sorted(dims)


def loaded_modules() -> list:
    """Every Warp module loaded (on any device) in this process."""
    from warp._src.context import user_modules

    return [module for module in list(user_modules.values()) if module.execs]


def compile_for_gpu(modules: list, arch: int = GPU_ARCH, cache_dir: Path | None = None) -> list[Path]:
    """Compile each module for ``sm_<arch>`` at its launch block sizes into ``cache_dir`` (default: Warp's kernel
    cache, where a CUDA launch looks); returns the binaries (already cached ones included)."""
    import warp as wp

    cache_dir = Path(cache_dir or wp.config.kernel_cache_dir)
    binaries = []
    for module in modules:
        for block_dim in launch_block_dims(module):
            module.get_module_hash(block_dim)  # resolves the variant's options
            options = module.resolved_options[block_dim]
            name = module.get_module_identifier(block_dim)
            folder = cache_dir / name
            module._compile(None, folder, output_arch=arch, options=options)
            binaries += sorted(folder.glob(f"{name}.sm{arch}*.cubin"))
    return binaries


def exercise(gaits: list[str], scratch: Path) -> None:
    """One CPU training iteration per gait with a one-trial hand-over evaluation (loads the GPU job's modules)."""
    from newton_skate.training.train import run_train
    from newton_skate.training.train_args import TrainArgs

    for gait in gaits:
        run_train(TrainArgs(gait=gait, num_envs=4, max_iterations=1, device="cpu", log_root=scratch / "logs",
                            run_name=f"prebuild_{gait}", handover=scratch / "relays" / gait, handover_trials=1,
                            handover_time_scale=0.02))


def prebuild(out: Path, gaits: list[str], arch: int = GPU_ARCH) -> dict:
    """Steps 1-3 of the module docstring into ``out``; returns a summary. Every module is loaded and built afresh in
    a scratch kernel cache, so that ``out`` holds this code's binaries only."""
    import warp as wp
    import warp._src.build as build
    import warp._src.context as context

    from newton_skate.relay.warp_cache import pack

    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="cuda_prebuild_") as scratch_name:
        scratch = Path(scratch_name)
        base = scratch / "cache"
        wp.init()
        build.init_kernel_cache(str(base))  # Warp appends its version folder, as for WARP_CACHE_PATH
        if arch not in context.runtime.nvrtc_supported_archs:
            supported = context.runtime.nvrtc_supported_archs
            raise RuntimeError(f"this Warp's NVRTC cannot build sm_{arch} (it builds {sorted(supported)})")
        exercise(gaits, scratch)
        modules = loaded_modules()
        binaries = compile_for_gpu(modules, arch)
        for path in base.rglob("*"):
            if path.is_file() and not path.name.endswith(KEPT_SUFFIXES):
                path.unlink()
        if out.is_dir():
            shutil.rmtree(out)
        parts = pack(base, out)
    return {"arch": arch, "gaits": gaits, "modules": len(modules), "binaries": len(binaries),
            "parts": [part.name for part in parts], "bytes": sum(part.stat().st_size for part in parts),
            "seconds": round(time.perf_counter() - start, 1)}


def main(argv: list[str]) -> None:
    from newton_skate.tasks import GAIT_NAMES

    parser = argparse.ArgumentParser(prog="python -m benchmarks.cuda_prebuild", description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=Path(".warp_cache_parts"), help="where the parts go (replaced)")
    parser.add_argument("--arch", type=int, default=GPU_ARCH, help="CUDA compute capability, e.g. 90 (sm_90)")
    parser.add_argument("--gaits", nargs="+", default=list(GAIT_NAMES), choices=GAIT_NAMES)
    args = parser.parse_args(argv)
    print(json.dumps(prebuild(args.out, args.gaits, args.arch)))


if __name__ == "__main__":
    from newton_skate.cli import run_main

    run_main(main)  # quiet library output (the training iterations), one-line errors
