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
    from snakewarp.physics._simulate import kernel_options, simulate_kernel

    kernel = simulate_kernel(lanes, audit=audit, **kernel_options(False, lanes))  # as GPUs run it
    paths = wp.compile_aot_module(kernel.module, arch=90, module_dir=tmp_path)
    assert paths and all(p.exists() and p.stat().st_size > 0 for p in paths)


@pytest.mark.skipif(sys.platform != "linux", reason="Warp bundles NVRTC in its Linux wheels")
def test_fast_math_reaches_the_gpu_build_only(tmp_path):
    """``SnakeConfig.fast_math`` compiles the GPU kernel with approximate square roots (the
    precise build has only ``sqrt.rn``); on the CPU it changes nothing. The kernel is the one a
    CUDA launch of one thread a snake runs (``_simulate.kernel_options``: the masked blocks
    computed where they are used, whose products of masks are rounded on their own,
    ``mask_mul``)."""
    import numpy as np

    from snakewarp.gaits import sidewinding
    from snakewarp.physics import simulate
    from snakewarp.physics._simulate import kernel_options, simulate_kernel
    from snakewarp.snake import SnakeConfig

    wp.compile_aot_module(simulate_kernel(1, fast_math=True, **kernel_options(False, 1)).module,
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
def test_wide_loads_read_whole_words_on_the_gpu_and_the_element_on_the_cpu(tmp_path):
    """``load66`` reads a 6x6 block as nine 16-byte loads in the GPU build (no scalar load
    left), ``load33`` a padded 3x3 block (``MAT34``) as three, both the same element as
    ``a[s, j]`` on the CPU (``load33`` of a plain ``mat33`` array too), and a launch refuses
    such scratch that is not on 16-byte words (``check_wide_aligned``) instead of reading it
    misaligned."""
    import numpy as np

    from snakewarp.physics._kernels import MAT34, load33, load66
    from snakewarp.physics._simulate import check_wide_aligned

    @wp.kernel(module="unique", enable_backward=False)
    def read(a: wp.array2d(dtype=wp.spatial_matrix), out: wp.array(dtype=wp.spatial_matrix)):
        out[0] = load66(a, 1, 2)

    @wp.kernel(module="unique", enable_backward=False)
    def read33(a: wp.array2d(dtype=MAT34), out: wp.array(dtype=wp.mat33)):
        out[0] = load33(a, 1, 2)

    @wp.kernel(module="unique", enable_backward=False)
    def read33_plain(a: wp.array2d(dtype=wp.mat33), out: wp.array(dtype=wp.mat33)):
        out[0] = load33(a, 1, 2)

    for kernel, words in [(read, 9), (read33, 3)]:
        wp.compile_aot_module(kernel.module, arch=90, module_dir=tmp_path / kernel.key,
                              use_ptx=True)
        ptx = "".join(p.read_text() for p in (tmp_path / kernel.key).rglob("*.ptx"))
        loads = [ln.split()[0] for ln in ptx.splitlines() if ln.strip().startswith("ld.global")]
        assert len(loads) == words and all(".v4." in op for op in loads), loads
    vals = np.arange(2 * 3 * 36, dtype=np.float32).reshape(2, 3, 6, 6)
    a = wp.array(vals, dtype=wp.spatial_matrix, device="cpu")
    out = wp.zeros(1, dtype=wp.spatial_matrix, device="cpu")
    wp.launch(read, dim=1, inputs=[a, out], device="cpu")
    assert np.array_equal(out.numpy()[0], vals[1, 2])
    vals34 = np.arange(2 * 3 * 12, dtype=np.float32).reshape(2, 3, 3, 4)
    a34 = wp.array(vals34, dtype=MAT34, device="cpu")
    plain = wp.array(np.ascontiguousarray(vals34[..., :3]), dtype=wp.mat33, device="cpu")
    for kernel, arr in [(read33, a34), (read33_plain, plain)]:
        out = wp.zeros(1, dtype=wp.mat33, device="cpu")
        wp.launch(kernel, dim=1, inputs=[arr, out], device="cpu")
        assert np.array_equal(out.numpy()[0], vals34[1, 2, :, :3])
    check_wide_aligned([a, a.transpose(), a34, a34.transpose(), plain])
    for dtype in (wp.spatial_matrix, MAT34):
        off = wp.array(ptr=a.ptr + 4, dtype=dtype, shape=(1, 3), device="cpu")
        with pytest.raises(RuntimeError, match="16-byte words"):
            check_wide_aligned([off])


@pytest.mark.skipif(sys.platform != "linux", reason="Warp bundles NVRTC in its Linux wheels")
def test_prefetch_asks_for_every_sector_on_the_gpu_and_checks_the_index_on_the_cpu(tmp_path):
    """``prefetch`` of an element on 16-byte words asks the L1 for every 32-byte sector it may
    span (a 144-byte 6x6 block five, a 12-byte vec3 two, a float one), and the CPU build, which
    fetches nothing, stops the process on an index outside the array instead of letting the
    GPU builds' CPU tests pass over it."""
    import subprocess
    import textwrap

    from snakewarp.physics._kernels import prefetch

    def kernel(dtype):
        def pf(a: wp.array2d(dtype=dtype), s: int, j: int):
            prefetch(a, s, j)
        return wp.kernel(pf, name=f"pf_{dtype.__name__}", module="unique",
                         enable_backward=False)

    for dtype, sectors in ((wp.spatial_matrix, 5), (wp.vec3, 2), (float, 1)):
        out = tmp_path / dtype.__name__
        wp.compile_aot_module(kernel(dtype).module, arch=90, module_dir=out, use_ptx=True)
        ptx = "".join(p.read_text() for p in out.rglob("*.ptx"))
        assert ptx.count("prefetch.global.L1") == sectors, dtype
    script = tmp_path / "out_of_range.py"  # Warp reads a kernel's source from its file
    script.write_text(textwrap.dedent("""
        import sys, warp as wp
        from snakewarp.physics._kernels import prefetch
        wp.config.quiet = True

        @wp.kernel(module="unique", enable_backward=False)
        def pf(a: wp.array2d(dtype=wp.vec3), s: int, j: int):
            prefetch(a, s, j)

        a = wp.zeros((2, 3), dtype=wp.vec3, device="cpu")
        wp.launch(pf, 1, [a, 1, 2], device="cpu")
        print("in range", flush=True)
        wp.launch(pf, 1, [a, int(sys.argv[1]), int(sys.argv[2])], device="cpu")
        print("past the check", flush=True)
    """))
    for s, j in ((1, 3), (2, 0), (0, -1)):
        run = subprocess.run([sys.executable, str(script), str(s), str(j)], capture_output=True,
                             text=True, timeout=300)
        assert run.returncode != 0 and "in range" in run.stdout, run
        assert "past the check" not in run.stdout
        assert f"index ({s}, {j}) outside an array of shape (2, 3)" in run.stdout, run
