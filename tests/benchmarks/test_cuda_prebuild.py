"""benchmarks.cuda_prebuild: the CUDA binaries built without a GPU carry the ids a CUDA launch looks up."""

from __future__ import annotations

import numpy as np
import pytest
import warp as wp

from benchmarks.cuda_prebuild import GPU_ARCH, TILE_BLOCK_DIMS, compile_for_gpu, launch_block_dims


@wp.kernel(module="unique")
def _prebuild_fill(values: wp.array(dtype=float)):
    values[wp.tid()] = 2.0


@wp.kernel(module="unique")
def _prebuild_tile_sum(values: wp.array(dtype=float), total: wp.array(dtype=float)):
    tile = wp.tile_load(values, shape=8)
    wp.tile_store(total, wp.tile_sum(tile))


def _nvrtc_builds_sm90() -> bool:
    wp.init()
    return GPU_ARCH in wp._src.context.runtime.nvrtc_supported_archs


def test_a_cpu_loaded_module_is_built_under_the_id_a_cuda_launch_loads(tmp_path):
    if not _nvrtc_builds_sm90():
        pytest.skip("this Warp build has no NVRTC for sm_90")
    values = wp.zeros(4, dtype=float, device="cpu")
    wp.launch(_prebuild_fill, dim=4, inputs=[values], device="cpu")
    assert np.all(values.numpy() == 2.0)
    module = _prebuild_fill.module
    cpu_id = module.get_module_identifier(1)  # what the CPU launch loaded

    binaries = compile_for_gpu([module], cache_dir=tmp_path)

    # a unique module's id at CUDA's default block size repeats its name's hash (the GPU logs' module lines)
    cuda_id = f"wp_{module.name}_{module.name[-8:-1]}"
    assert cuda_id != cpu_id
    assert [path.relative_to(tmp_path).as_posix() for path in binaries] == [f"{cuda_id}/{cuda_id}.sm90.cubin"]
    assert (tmp_path / cuda_id / f"{cuda_id}.meta").is_file() and binaries[0].stat().st_size > 1000
    assert not (tmp_path / cpu_id).exists()


def test_tiled_kernels_are_built_at_mujoco_warps_tile_block_sizes_too():
    assert launch_block_dims(_prebuild_tile_sum.module) == sorted({*TILE_BLOCK_DIMS, 256})
    assert launch_block_dims(_prebuild_fill.module) == [256]
