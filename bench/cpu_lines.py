"""Where the CPU kernel's instructions go: valgrind's count per instruction, by line of _kernels.py.

    python bench/cpu_lines.py [--snakes 8] [--steps 60] [--top 40] [--baseline DIR]
                              [--target haswell]

On this 2-core machine the wall time of the same work moves by 1.8x between runs, so CPU
changes to the kernel are measured by the instructions they make. This runs ``--snakes``
scaled sidewinding tables for ``--steps`` control steps on one thread under ``valgrind
--tool=callgrind --dump-instr=yes`` and maps every instruction of the kernel to the Python
lines it came from, through the same kernel built with line tables (the module's
``cpu_compiler_flags`` plus ``-debug-info-kind=line-tables-only``: the same instructions, only
the object file's debug sections differ) and ``llvm-addr2line``. It prints the kernel's total
and three tables of shares: by the innermost line of ``_kernels.py`` (a ``wp.func``'s line where
one was inlined), by the kernel's own line (the call site in ``simulate_snakes``), and by Warp's
native helper. With ``--baseline DIR`` (a directory holding an older ``snakewarp``), that tree's
total is counted too, in a process of its own, and the ratio printed.

Valgrind's virtual CPU reports other ISA features than the host, so Warp would compile the
kernel again under it (about 14 minutes); each run first builds the kernel natively and copies
the object to the name the process under valgrind looks for (valgrind runs the host's
instructions). Valgrind 3.19 cannot run AVX-512: on a host that has it, ``--target haswell``
builds both trees for an older processor (the counts then are that build's, not comparable with
a native one's). Needs valgrind and llvm-addr2line on the path; about 2 minutes a tree.
"""

from __future__ import annotations

import argparse
import collections
import glob
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.append(str(ROOT))  # bench.trees; a tree first on PYTHONPATH keeps its own snakewarp

from bench.trees import tree_env  # noqa: E402

LINE_TABLES = " -debug-info-kind=line-tables-only -dwarf-version=4"


def kernel_module():
    """The one-thread kernel's module with line tables in its CPU build."""
    import warp as wp

    from snakewarp.physics._kernels import simulate_kernel

    module = simulate_kernel(1).module
    cpu = os.environ.get("CPU_LINES_TARGET", "native")
    flags = wp.config.cpu_compiler_flags
    if cpu != "native":  # Warp's clang takes the compiler's own (cc1) option
        flags = flags.replace("-march=native", f"-target-cpu {cpu}")
    module.options["cpu_compiler_flags"] = flags + LINE_TABLES
    return module


def child(snakes: int, steps: int, info: str) -> None:
    """Simulate: natively (building the kernel; then write its directory and object to
    ``info``), or under valgrind, with the native object of ``info`` copied to the name this
    process's CPU features give it (Warp's ``_get_cpu_target_hash``)."""
    import numpy as np
    import warp as wp
    from warp._src import context

    from snakewarp.gaits import sidewinding
    from snakewarp.physics import simulate
    from snakewarp.snake import SnakeConfig

    wp.init()
    module = kernel_module()
    if os.environ.get("CPU_LINES_UNDER_VALGRIND"):
        native = Path(json.loads(Path(info).read_text())["obj"])
        flags = context._resolve_cpu_compiler_flags(module.options["cpu_compiler_flags"],
                                                    wp.config.cpu_compiler_flags)
        here = native.with_name(f"{native.name.split('.cpu')[0]}.cpu"
                                f"{context._get_cpu_target_hash(flags)}.o")
        if not here.exists():
            shutil.copy(native, here)
    snake = SnakeConfig()
    rng = np.random.default_rng(0)
    base = sidewinding(snake)
    tab = np.stack([base * rng.uniform(0.5, 1.2) for _ in range(snakes)]).astype(np.float32)
    simulate(tab[:, :steps], snake, threads=1)
    if not os.environ.get("CPU_LINES_UNDER_VALGRIND"):
        import snakewarp

        obj = Path(next(iter(module.execs.values())).binary_path)  # the CPU launch's object
        Path(info).write_text(json.dumps({"dir": str(obj.parent), "obj": str(obj),
                                          "snakewarp": snakewarp.__file__}))


def self_costs(path: str) -> tuple[int, dict[int, int]]:
    """(start address, {offset: instructions}) of the JIT'd kernel in a callgrind
    ``--dump-instr=yes`` profile: the costliest function that callgrind can only name by its
    address (no file maps it)."""
    names: dict[str, str] = {}
    fns: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
    fn, addr, skip = "", 0, False
    with open(path) as f:
        for raw in f:
            m = re.match(r"c?fn=(\(\d+\))(?: (.*))?", raw)
            if m:
                if m.group(2):
                    names[m.group(1)] = m.group(2).strip()
                if raw.startswith("fn="):
                    fn = m.group(1)
                continue
            if raw.startswith("calls="):
                skip = True  # the next cost line is the call's inclusive cost
                continue
            if not raw[:1] or raw[0] not in "+-*0123456789":
                continue
            parts = raw.split()  # instruction, line, cost
            tok = parts[0]
            addr = addr if tok == "*" else addr + int(tok) if tok[0] in "+-" else int(tok, 16)
            if skip:
                skip = False
            elif len(parts) > 2:
                fns[fn][addr] += int(parts[2])
    unnamed = [c for k, c in fns.items() if re.fullmatch(r"0x[0-9a-f]+", names.get(k, ""))]
    best = max(unnamed, key=lambda c: sum(c.values()))
    start = min(best)
    return start, {a - start: n for a, n in best.items()}


def python_lines(cpp: str) -> list[tuple[str, int, str]]:
    """For each line of Warp's generated C++, the Python file, line and source it came from (as
    the comments of the C++ have them: the source the kernel was built from)."""
    out, cur, src, text = [("", 0, "")], 0, "", ""
    for row in Path(cpp).read_text().split("\n"):
        m = re.match(r"\s*// (.*?)\s*<L (\d+)>", row)
        if m:
            text, cur = m.group(1).strip(), int(m.group(2))
        m = re.match(r"// (/\S+\.py):(\d+)", row)
        if m:
            src, cur, text = Path(m.group(1)).name, int(m.group(2)), ""
        out.append((src, cur, text))
    return out


def profile(root: Path, snakes: int, steps: int, target: str) -> tuple[int, dict]:
    """(the kernel's instructions, {table: Counter}) for the tree at ``root``, its CPU build
    for the processor ``target`` (clang's name, or "native": this host's)."""
    env = dict(tree_env(root, ROOT), CPU_LINES_TARGET=target)
    me = [sys.executable, str(Path(__file__).resolve()), "--child", "--snakes", str(snakes),
          "--steps", str(steps)]
    with tempfile.TemporaryDirectory() as tmp:
        info = f"{tmp}/info.json"
        subprocess.run([*me, "--info", info], env=env, check=True, cwd=tmp)
        cg = f"{tmp}/callgrind.out"
        run = subprocess.run(["valgrind", "--tool=callgrind", "--dump-instr=yes",
                              f"--callgrind-out-file={cg}", *me, "--info", info],
                             env=dict(env, CPU_LINES_UNDER_VALGRIND="1"), cwd=tmp,
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if run.returncode != 0:
            sys.exit(f"cpu_lines: the run under valgrind for {root} failed:\n"
                     f"{run.stderr[-3000:]}")
        _, costs = self_costs(cg)
        where = json.loads(Path(info).read_text())
    if not Path(where["snakewarp"]).resolve().is_relative_to(root):
        sys.exit(f"cpu_lines: the process for {root} imported {where['snakewarp']} instead")
    obj = where["obj"]
    cpp = glob.glob(f"{where['dir']}/*.cpp")[0]
    # the kernel's symbol sits at its offset in the object's text: the JIT keeps the layout
    sym = subprocess.run(["nm", obj], capture_output=True, text=True).stdout
    k_off = min(int(t.split()[0], 16) for t in sym.splitlines()
                if "cpu_kernel_forward" in t and t.split()[0].strip("0"))
    offsets = sorted(costs)
    a2l = subprocess.run(["llvm-addr2line", "-i", "-f", "-C", "-a", "-e", obj],
                         input="\n".join(hex(o + k_off) for o in offsets),
                         capture_output=True, text=True, check=True).stdout
    py = python_lines(cpp)
    tables = {"line": collections.Counter(), "kernel": collections.Counter(),
              "native": collections.Counter()}
    for off, block in zip(offsets, a2l.strip().split("\n0x")):
        rows = block.strip().split("\n")[1:]
        frames = [(rows[k], rows[k + 1].rsplit(":", 1)) for k in range(0, len(rows) - 1, 2)]
        in_cpp = [(fn, int(loc[1].split()[0])) for fn, loc in frames
                  if loc[0].endswith(".cpp") and loc[1].split()[0].isdigit()]
        n = costs[off]
        if in_cpp:
            src, line, text = py[in_cpp[0][1]]  # a native snippet has no Python text: its name
            tables["line"][(src, line, text or in_cpp[0][0].split("(")[0])] += n
            tables["kernel"][py[in_cpp[-1][1]]] += n
        if frames and not frames[0][1][0].endswith(".cpp"):
            tables["native"][frames[0][0].split("(")[0][:60]] += n
    return sum(costs.values()), tables


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--snakes", type=int, default=8)
    ap.add_argument("--steps", type=int, default=60)
    ap.add_argument("--top", type=int, default=40)
    ap.add_argument("--baseline", type=Path, help="directory of a tree to count beside")
    ap.add_argument("--target", default="native",
                    help="the CPU build's processor (clang's name, e.g. haswell where the host "
                         "has AVX-512, which valgrind 3.19 cannot run)")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--info", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.snakes, args.steps, args.info)
        return
    for tool in ("valgrind", "llvm-addr2line", "nm"):
        if shutil.which(tool) is None:
            sys.exit(f"bench/cpu_lines.py: needs {tool} on the path")
    total, tables = profile(ROOT, args.snakes, args.steps, args.target)
    print(f"# the CPU kernel (built for {args.target}), {args.snakes} snakes x {args.steps} "
          f"control steps on one thread: {total:.4g} instructions")
    if args.baseline is not None:
        base, _ = profile(args.baseline.resolve(), args.snakes, args.steps, args.target)
        print(f"# {args.baseline}: {base:.4g} instructions; this tree {total / base:.4f}x")
    for name, title in (("line", "innermost line"), ("kernel", "kernel line (call site)"),
                        ("native", "Warp's native helper")):
        print(f"\n| {title} | share |\n|---|---|")
        for key, n in tables[name].most_common(args.top):
            label = key if name == "native" else f"{key[0] or '?'}:{key[1]} `{key[2][:70]}`"
            print(f"| {label} | {100 * n / total:.2f} % |")

if __name__ == "__main__":
    main()
