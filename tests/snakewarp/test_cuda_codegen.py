"""The physics kernels also compile for the GPU (Hopper, sm_90) with Warp's bundled NVRTC, so a
CUDA-only codegen error shows up here, on a machine without a GPU: the kernel with one thread
per snake and the cooperative one (a block of threads per snake, tile barriers)."""

import sys

import pytest
import warp as wp


@pytest.mark.skipif(sys.platform != "linux", reason="Warp bundles NVRTC in its Linux wheels")
@pytest.mark.parametrize("lanes", [1, 16])
def test_physics_kernels_compile_for_sm90(tmp_path, lanes):
    from snakewarp.physics._kernels import simulate_kernel

    paths = wp.compile_aot_module(simulate_kernel(lanes).module, arch=90, module_dir=tmp_path)
    assert paths and all(p.exists() and p.stat().st_size > 0 for p in paths)
