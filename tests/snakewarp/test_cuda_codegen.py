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
    precise build has only ``sqrt.rn``); on the CPU it changes nothing. The kernel is the one a
    CUDA launch of one thread a snake runs (the masked blocks computed where they are used,
    ``_simulate._MASKED``), whose products of masks are rounded on their own (``mask_mul``)."""
    import numpy as np

    from snakewarp.gaits import sidewinding
    from snakewarp.physics import simulate
    from snakewarp.physics._kernels import simulate_kernel
    from snakewarp.snake import SnakeConfig

    wp.compile_aot_module(simulate_kernel(1, fast_math=True, store_masked=False).module,
                          arch=90, module_dir=tmp_path, use_ptx=True)
    ptx = b"".join(p.read_bytes() for p in tmp_path.rglob("*.ptx"))
    assert b"sqrt.approx" in ptx and b"sqrt.rn" not in ptx and b"mul.rn.ftz.f32" in ptx
    precise, fast = SnakeConfig(n_steps=5), SnakeConfig(n_steps=5, fast_math=True)
    tab = np.stack([sidewinding(precise)[:5]] * 2)
    assert np.array_equal(simulate(tab, precise).com, simulate(tab, fast).com)


@pytest.mark.skipif(sys.platform != "linux", reason="Warp bundles NVRTC in its Linux wheels")
@pytest.mark.parametrize(("build", "directive"), [
    ({"max_registers": 128}, ".maxnreg 128"),
    ({"shared_spills": 32}, '.pragma "enable_smem_spilling"'),
    ({"shared_spills": 16}, '.pragma "enable_smem_spilling"'),
])
def test_cuda_build_options_reach_the_ptx(tmp_path, build, directive):
    """``simulate_kernel``'s register cap and shared-memory spills (bench/cuda_options.py) are
    in the PTX that ptxas places: a cap ptxas must keep to, spills it may put in shared memory
    for blocks of at most that many threads, a whole warp at least (under a bound of 16 ptxas
    addresses its spill slots a warp wide past the shared memory it sizes)."""
    from snakewarp.physics._kernels import simulate_kernel

    kernel = simulate_kernel(1, **build)
    assert kernel is not simulate_kernel(1)
    wp.compile_aot_module(kernel.module, arch=90, module_dir=tmp_path, use_ptx=True)
    ptx = "".join(p.read_text() for p in tmp_path.rglob("*.ptx"))
    assert directive in ptx
    if "shared_spills" in build:
        assert ".maxntid 32, 1, 1" in ptx and ".maxnreg" not in ptx


@pytest.mark.skipif(sys.platform != "linux", reason="Warp bundles NVRTC in its Linux wheels")
def test_wide_loads_read_nine_words_on_the_gpu_and_the_element_on_the_cpu(tmp_path):
    """``load66`` reads a 6x6 block as nine 16-byte loads in the GPU build (no scalar load
    left), the same element as ``a[s, j]`` on the CPU, and a launch refuses 6x6 scratch that
    is not on 16-byte words (``check_wide_aligned``) instead of reading it misaligned."""
    import numpy as np

    from snakewarp.physics._kernels import load66
    from snakewarp.physics._simulate import check_wide_aligned

    @wp.kernel(module="unique", enable_backward=False)
    def read(a: wp.array2d(dtype=wp.spatial_matrix), out: wp.array(dtype=wp.spatial_matrix)):
        out[0] = load66(a, 1, 2)

    wp.compile_aot_module(read.module, arch=90, module_dir=tmp_path, use_ptx=True)
    ptx = "".join(p.read_text() for p in tmp_path.rglob("*.ptx"))
    loads = [ln.split()[0] for ln in ptx.splitlines() if ln.strip().startswith("ld.global")]
    assert len(loads) == 9 and all(".v4." in op for op in loads), loads
    vals = np.arange(2 * 3 * 36, dtype=np.float32).reshape(2, 3, 6, 6)
    a = wp.array(vals, dtype=wp.spatial_matrix, device="cpu")
    out = wp.zeros(1, dtype=wp.spatial_matrix, device="cpu")
    wp.launch(read, dim=1, inputs=[a, out], device="cpu")
    assert np.array_equal(out.numpy()[0], vals[1, 2])
    check_wide_aligned([a, a.transpose()])
    off = wp.array(ptr=a.ptr + 4, dtype=wp.spatial_matrix, shape=(1, 3), device="cpu")
    with pytest.raises(RuntimeError, match="16-byte words"):
        check_wide_aligned([off])
