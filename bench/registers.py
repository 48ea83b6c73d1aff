"""Registers, spills and code size of the physics kernel's CUDA builds, without a GPU.

Warp's bundled NVRTC writes each variant's PTX (``wp.compile_aot_module``, sm_90 by default) and
``ptxas -v`` reports the registers, spill stores and loads and stack frame of its entry, and its
machine code's size in instructions, for this tree and, with ``--baseline DIR``, a second tree
(another commit's ``git archive``) in the same run, as a ratio. Spills are local-memory traffic
in every sweep of the joint solve, and code beyond what the instruction caches hold makes warps
wait for their next instruction, so a change that adds either costs GPU time that no CPU run
shows (physics README, "Speed on the GPU", "Where a GPU thread waits").

    python bench/registers.py --baseline _baseline   # 0a4b2d8's tree: ~4 min on 2 cores

ptxas: ``--ptxas PATH``, $PTXAS, the CUDA toolkit's on PATH, or ``pip install '.[ptxas]'``
(the nvidia-cuda-nvcc package). Where ptxas is older than Warp's NVRTC, the PTX's ``.version``
is lowered to the newest that ptxas takes (ptxas then fails on any instruction that version
lacks; it does not miscount). These are ptxas's counts of the PTX path; the device compiles
with the NVRTC of its Warp, whose own ptxas can differ from this one by some bytes.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

sys.path.append(str(Path(__file__).resolve().parents[1]))  # bench.trees

from bench.trees import tree_env  # noqa: E402

#: lanes and build ("f" fast_math, "p" precise): the fast_math build (the default but in the
#: twentieth and twenty-first sessions; the physics README compares its counts) at the launch
#: shapes the GPU uses (``cuda_launch``: 1 lane per snake for large populations, 4-16 for
#: small), and precise;
#: a suffix "/regN" caps the registers at N, "/smemN" spills to shared memory for blocks of N,
#: "/pfN" prefetches N iterations ahead (``simulate_kernel``'s build options,
#: bench/cuda_options.py), e.g. "1f/reg168"
VARIANTS = "1f,4f,8f,16f,1p"
BUILDS = {"reg": "max_registers", "smem": "shared_spills", "pf": "prefetch"}

#: run in the tree under test (its ``snakewarp`` first on sys.path): each variant's PTX path
_COMPILE = """
import inspect, json, sys, warp as wp
from snakewarp.physics import _kernels as k, _simulate as sim
out = {}
for name, lanes, fast, build in json.loads(sys.argv[2]):
    opts = {"fast_math": fast} if "fast_math" in inspect.signature(k.simulate_kernel).parameters \\
        else {}
    if hasattr(sim, "kernel_options"):  # as simulate launches it on a GPU
        opts |= sim.kernel_options(False, lanes)
    kernel = k.simulate_kernel(lanes, **(opts | build))  # a build option over the default
    paths = wp.compile_aot_module(kernel.module, arch=int(sys.argv[3]), module_dir=sys.argv[1],
                                  use_ptx=True)
    out[name] = [str(p) for p in paths]
print("PTX=" + json.dumps(out))
"""


def find_ptxas(given: str | None) -> str:
    """The ptxas binary: ``given``, $PTXAS, PATH, or the nvidia-cuda-nvcc package's."""
    for cand in (given, os.environ.get("PTXAS"), shutil.which("ptxas")):
        if cand and Path(cand).is_file():
            return cand
    try:
        import nvidia  # the namespace package of pip's CUDA wheels

        for root in nvidia.__path__:
            for p in Path(root).glob("*/bin/ptxas"):
                return str(p)
    except ImportError:
        pass
    raise SystemExit("registers.py: no ptxas (--ptxas PATH, $PTXAS, the CUDA toolkit on PATH, "
                     "or pip install nvidia-cuda-nvcc)")


def ptxas_counts(ptxas: str, ptx: Path, arch: int) -> dict[str, int]:
    """ptxas -v of one PTX file -> registers, spill stores/loads (bytes), stack frame (bytes),
    and the size of the cubin it writes beside the PTX (instructions, ``code_bytes``)."""
    text = ptx.read_text()
    cubin = ptx.with_suffix(".cubin")
    for _ in range(2):
        run = subprocess.run([ptxas, f"-arch=sm_{arch}", "-v", "-o", str(cubin), str(ptx)],
                             check=False, capture_output=True, text=True)
        log = run.stdout + run.stderr
        newest = re.search(r"Unsupported \.version [\d.]+; current version is '([\d.]+)'", log)
        if run.returncode == 0 or not newest:
            break
        ptx = ptx.with_suffix(".lowered.ptx")
        ptx.write_text(re.sub(r"^\.version [\d.]+", f".version {newest.group(1)}", text,
                              count=1, flags=re.MULTILINE))
    if run.returncode != 0:
        raise SystemExit(f"registers.py: ptxas failed on {ptx}:\n{log}")
    entry = log[log.index("Compiling entry function"):]

    def num(pattern: str) -> int:
        return int(re.search(pattern, entry).group(1))

    return {"registers": num(r"Used (\d+) registers"),
            "spill_stores": num(r"(\d+) bytes spill stores"),
            "spill_loads": num(r"(\d+) bytes spill loads"),
            "stack": num(r"(\d+) bytes stack frame"),
            "code": code_bytes(cubin) // 16}


def code_bytes(cubin: Path) -> int:
    """Bytes of machine code in the kernel's ``.text`` section of ``cubin`` (16 an instruction on
    sm_70 and later): what a GPU's instruction caches must hold (physics README, "Where a GPU
    thread waits")."""
    elf = cubin.read_bytes()  # ELF64, little-endian: the section headers and their names
    shoff, = struct.unpack_from("<Q", elf, 0x28)
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", elf, 0x3A)
    heads = [struct.unpack_from("<IIQQQQ", elf, shoff + k * shentsize) for k in range(shnum)]
    names = heads[shstrndx][4]  # sh_offset of the section-name table

    def name(h) -> bytes:
        return elf[names + h[0]:elf.index(b"\0", names + h[0])]

    return sum(h[5] for h in heads if name(h).startswith(b".text."))


def parse_variant(text: str) -> tuple[str, int, bool, dict[str, int]]:
    """"1f/reg168" -> (the text, lanes, fast_math, ``simulate_kernel``'s build options)."""
    head, *opts = text.split("/")
    build = {}
    for o in opts:
        key = o.rstrip("0123456789")
        build[BUILDS[key]] = int(o[len(key):])
    return text, int(head[:-1]), {"f": True, "p": False}[head[-1]], build


def tree_counts(tree: Path, ptxas: str, arch: int, variants: list[tuple]
                ) -> dict[str, dict[str, int]]:
    """Each variant's counts for the tree at ``tree`` (compiled in a process of its own)."""
    with tempfile.TemporaryDirectory() as tmp:
        env = tree_env(tree)
        run = subprocess.run([sys.executable, "-c", _COMPILE, tmp, json.dumps(variants),
                              str(arch)], check=False, capture_output=True, text=True,
                              env=env, cwd=tree)
        line = [x for x in run.stdout.splitlines() if x.startswith("PTX=")]
        if run.returncode != 0 or not line:
            raise SystemExit(f"registers.py: compiling {tree} failed:\n{run.stderr[-3000:]}")
        paths = json.loads(line[0][4:])
        return {v: ptxas_counts(ptxas, Path(p[0]), arch) for v, p in paths.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--baseline", type=Path, default=None, help="a second tree to compare")
    ap.add_argument("--ptxas", default=None)
    ap.add_argument("--arch", type=int, default=90, help="SM version (90: H100, H200)")
    ap.add_argument("--variants", default=VARIANTS,
                    help=f"lanes and build, f fast_math or p precise, then /regN or /smemN "
                    f"(default {VARIANTS})")
    args = ap.parse_args()
    try:
        variants = [parse_variant(v) for v in args.variants.split(",")]
    except (KeyError, ValueError, IndexError):
        ap.error(f"--variants: {args.variants!r} is not like {VARIANTS}")
    ptxas = find_ptxas(args.ptxas)
    version = subprocess.run([ptxas, "--version"], check=False, capture_output=True,
                             text=True).stdout
    trees = [Path(__file__).resolve().parents[1]] + ([args.baseline.resolve()] if args.baseline
                                                     else [])
    with ThreadPoolExecutor(len(trees)) as pool:  # a process each: one core each
        head, *rest = pool.map(lambda t: tree_counts(t, ptxas, args.arch, variants), trees)
    base = rest[0] if rest else None
    print(f"# sm_{args.arch}, {version.strip().splitlines()[-1]}; this tree"
          + (f" against {args.baseline}" if base else ""))
    cols = ("registers", "spill_stores", "spill_loads", "stack", "code")
    units = {"registers": "", "code": " (instructions)"}
    print("| lanes | build | " + " | ".join(c.replace("_", " ") + units.get(c, " (bytes)")
                                           for c in cols) + " |")
    print("|---|---|" + "---|" * len(cols))
    for v, c in head.items():
        _, lanes, fast, build = parse_variant(v)
        cells = []
        for k in cols:
            cell = str(c[k])
            if base and v in base:
                b = base[v][k]
                cell += f" ({b}, {c[k] / b:.2f}x)" if b else f" ({b})"
            cells.append(cell)
        name = " ".join(["fast_math" if fast else "precise"]
                        + [f"{k}={n}" for k, n in build.items()])
        print(f"| {lanes} | {name} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
