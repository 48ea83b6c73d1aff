"""Where ptxas puts the physics kernel's spills when they go to shared memory, against the size
of the shared section it declares (no GPU needed: Warp's NVRTC compiles for sm_90 here).

    pip install nvidia-cuda-nvdisasm   # for nvdisasm
    python docs/results/h200-2026-12-24/smem_spills.py

For each (lanes, ``shared_spills``) it prints the shared section's size, the largest spill
offset in the SASS (every spill is ``[R0 + offset]``, ``R0 = 0x400 + 4 * lane + warp * stride``)
and how many spill accesses there are. A slot is a warp wide (128 bytes), so the last warp's
last slot ends at 0x400 + (warps - 1) * stride + largest offset + 128, and that must not pass
the section (warps: the block's, at most ``shared_spills`` threads).
"""

import glob
import re
import shutil
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3]))

import warp as wp  # noqa: E402

from snakewarp.physics._kernels import simulate_kernel  # noqa: E402

NVDISASM = shutil.which("nvdisasm") or next(iter(glob.glob(
    str(Path(sys.prefix) / "lib/python3*/site-packages/nvidia/cu*/bin/nvdisasm"))), "nvdisasm")

for lanes, n in [(16, 16), (8, 8), (16, 32), (1, 32), (1, 64)]:
    d = f"/tmp/smem_spills_{lanes}_{n}"
    shutil.rmtree(d, ignore_errors=True)
    wp.compile_aot_module(simulate_kernel(lanes, shared_spills=n).module, arch=90, module_dir=d)
    cubin = glob.glob(d + "/*.cubin")[0]
    sass = subprocess.run([NVDISASM, "-c", cubin], capture_output=True, text=True,
                          check=True).stdout
    sections = subprocess.run(["readelf", "-SW", cubin], capture_output=True, text=True).stdout
    size = max(int(m, 16) for m in re.findall(
        r"\.nv\.shared\.\S+\s+NOBITS\s+\S+\s+\S+\s+([0-9a-f]+)", sections))
    offsets = [int(m, 16) for m in re.findall(r"(?:STS|LDS)[.\w]*\s+\[R\w+\+(0x[0-9a-f]+)\]", sass)]
    stride = re.findall(r"IMAD\.U32 R0, R\d+, (0x[0-9a-f]+), R\d+", sass)
    warp_stride = int(stride[0], 16) if stride else 0
    end = 0x400 + (-(-n // 32) - 1) * warp_stride + max(offsets) + 128
    print(f"lanes {lanes:2d}, shared_spills {n:3d}: shared section {size:6d} B, last spill slot "
          f"ends at {end:6d} B (warp stride {warp_stride}), {len(offsets)} "
          f"spill accesses: {'fits' if end <= size else 'PAST THE SECTION'}")
