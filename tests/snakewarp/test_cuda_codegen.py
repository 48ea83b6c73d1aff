"""The physics kernels also compile for the GPU (Hopper, sm_90) with Warp's bundled NVRTC, so a
CUDA-only codegen error shows up here, on a machine without a GPU: the kernel with one thread
per snake and the cooperative one (a block of threads per snake, tile barriers), and the
cooperative one's audit variant (diagnostics at every substep)."""

import sys

import pytest
import warp as wp


@pytest.mark.skipif(sys.platform != "linux", reason="Warp bundles NVRTC in its Linux wheels")
@pytest.mark.parametrize(("lanes", "audit"), [(1, False), (16, False), (16, True)])
def test_physics_kernels_compile_for_sm90(tmp_path, lanes, audit):
    from snakewarp.physics._kernels import simulate_kernel

    paths = wp.compile_aot_module(simulate_kernel(lanes, audit=audit).module, arch=90,
                                  module_dir=tmp_path)
    assert paths and all(p.exists() and p.stat().st_size > 0 for p in paths)


@pytest.mark.skipif(sys.platform != "linux", reason="Warp bundles NVRTC in its Linux wheels")
def test_fast_math_reaches_the_gpu_build_only(tmp_path):
    """``SnakeConfig.fast_math`` compiles the GPU kernel with approximate square roots (the
    precise build has only ``sqrt.rn``); on the CPU it changes nothing."""
    import numpy as np

    from snakewarp.gaits import sidewinding
    from snakewarp.physics import simulate
    from snakewarp.physics._kernels import simulate_kernel
    from snakewarp.snake import SnakeConfig

    wp.compile_aot_module(simulate_kernel(1, fast_math=True).module, arch=90,
                          module_dir=tmp_path, use_ptx=True)
    ptx = b"".join(p.read_bytes() for p in tmp_path.rglob("*.ptx"))
    assert b"sqrt.approx" in ptx and b"sqrt.rn" not in ptx
    precise, fast = SnakeConfig(n_steps=5), SnakeConfig(n_steps=5, fast_math=True)
    tab = np.stack([sidewinding(precise)[:5]] * 2)
    assert np.array_equal(simulate(tab, precise).com, simulate(tab, fast).com)
