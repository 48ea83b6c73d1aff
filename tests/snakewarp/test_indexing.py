"""The physics kernels' two-index array access (``_kernels.INDEXING``: no negative indices, byte
offsets from unsigned products, the CPU's 64-bit, CUDA's a 32-bit sum) reads and writes the
elements Warp's own indexing does, in the per-snake layout and in the interleaved one (a
transposed view), for every element size the scratch uses (the CUDA template built here as a
CPU preamble); the builds that should carry it do; and the 4 GiB check of the 32-bit offsets."""

import numpy as np
import pytest
import warp as wp

from snakewarp.physics import _kernels
from snakewarp.physics._kernels import INDEXING_CPU, INDEXING_CUDA, MAT34, OFFSET32_LIMIT
from snakewarp.physics._simulate import kernel_options, lean_index

#: the scratch arrays' element types (the padded 3x3 blocks as MAT34)
DTYPES = {"float": float, "vec3": wp.vec3, "quat": wp.quat, "spatial_matrix": wp.spatial_matrix,
          "mat34": MAT34}


def copy_kernel(dtype, preamble):
    """b[i, j] = a[i, j] for each (i, j) of ``ij``, in a module of its own built on the CPU with
    ``preamble`` (no ``from __future__ import annotations`` here: Warp reads the dtype from the
    closure)."""

    @wp.kernel(module="unique", enable_backward=False)
    def copy(a: wp.array2d(dtype=dtype), b: wp.array2d(dtype=dtype), ij: wp.array(dtype=wp.vec2i)):
        t = wp.tid()
        b[ij[t][0], ij[t][1]] = a[ij[t][0], ij[t][1]]

    wp.set_module_options({"extra_build_options": wp.ModuleBuildOptions(
        extra_cpu_preamble=preamble)}, module=copy.module)
    return copy


@pytest.mark.parametrize("preamble", [INDEXING_CPU, INDEXING_CUDA], ids=["cpu", "cuda"])
@pytest.mark.parametrize("name", DTYPES)
@pytest.mark.parametrize("interleaved", [False, True], ids=["per-snake", "interleaved"])
def test_two_index_access_reads_and_writes_the_elements_warp_does(name, interleaved, preamble):
    dtype = DTYPES[name]
    pop, k = 7, 5
    rng = np.random.default_rng(3)
    width = wp.types.type_size_in_bytes(dtype) // 4
    values = rng.normal(size=(pop, k, width)).astype(np.float32).reshape(
        (pop, k) if width == 1 else (pop, k, *getattr(dtype, "_shape_", (width,))))

    def make(v):
        if not interleaved:
            return wp.array(v, dtype=dtype, device="cpu")
        t = wp.array(np.ascontiguousarray(np.swapaxes(v, 0, 1)), dtype=dtype, device="cpu")
        return t.transpose()  # [pop, k] viewed over [k, pop] storage, as CUDA's scratch

    a, b = make(values), make(np.zeros_like(values))
    assert a.shape == (pop, k) and (a.strides[0] < a.strides[1]) == interleaved
    ij = np.array([(i, j) for i in range(pop) for j in range(k) if (i + 2 * j) % 3], np.int32)
    copy = copy_kernel(dtype, preamble)
    wp.launch(copy, dim=len(ij), inputs=[a, b, wp.array(ij, dtype=wp.vec2i, device="cpu")],
              device="cpu")
    got, want = b.numpy(), np.zeros_like(values)
    want[ij[:, 0], ij[:, 1]] = values[ij[:, 0], ij[:, 1]]
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize(("lanes", "options"), [
    (1, {}), (8, {}), (16, {"audit": True}), (8, {"profile": True}), (1, {"fast_math": True})])
@pytest.mark.parametrize("lean", [True, False], ids=["lean", "warp"])
def test_lean_builds_carry_the_cpu_and_the_cuda_indexing_and_the_others_none(lanes, options,
                                                                              lean):
    kernel = _kernels.simulate_kernel(lanes, **options, **kernel_options(False, lanes),
                                      lean_index=lean)
    build = kernel.module.options["extra_build_options"]
    assert build.extra_cuda_preamble == (INDEXING_CUDA if lean else "")
    assert build.extra_cpu_preamble == (INDEXING_CPU if lean else "")


def test_32_bit_offsets_are_refused_where_an_element_starts_4_gib_or_more_into_its_array():
    """A CUDA launch with such an array builds with Warp's indexing instead, the CPU's with its
    64-bit lean offsets whatever the arrays (``lean_index``); the arrays here are views of 4
    bytes, never read."""
    buf = np.zeros(4, np.float32)

    def view(shape, dtype=float):
        return wp.array(ptr=buf.ctypes.data, shape=shape, dtype=dtype, device="cpu")

    def fits(arrays):
        assert lean_index(True, arrays)
        return lean_index(False, arrays)

    last = OFFSET32_LIMIT // 4 - 1  # the last float that starts below 4 GiB
    assert fits([view((1, last + 1)), view((last + 1, 1)), 3, view((4, 4, 2 ** 30))])
    assert not fits([view((2, 2)), view((1, last + 2))])
    assert not fits([view((last + 2, 1)).transpose()])
    k = OFFSET32_LIMIT // (4 * 16)  # [k, 16] floats span 4 GiB; a column of [k + 1, 16] too
    assert fits([view((k, 16))]) and not fits([view((k + 1, 16))[:, :1]])
    rows = OFFSET32_LIMIT // 12 + 1  # vec3 rows of 12 bytes: the last starts 4 bytes below it
    assert fits([view((rows, 1), wp.vec3)]) and not fits([view((rows + 1, 1), wp.vec3)])
