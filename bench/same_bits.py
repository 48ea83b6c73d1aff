"""Whether a kernel change kept every bit: the same tables through this tree and a baseline tree.

    python bench/same_bits.py --baseline _baseline [--device cuda:0] [--pop 2000] [--steps 60]
                              [--lanes 1 8 16] [--tables serpenoid | genotypes]

A refactoring of the physics that is meant to give the same results (the same operations on
the same values, fewer of them) is checked on the CPU by the tests; on a GPU the compiler may
fuse products into multiply-adds differently, so it must be checked there too. Each tree
(``--baseline``: a directory holding an older ``snakewarp``, e.g. ``git archive``'d) simulates
the same ``--pop`` tables of ``--steps`` control steps in a process of its own at each number
of threads per snake in ``--lanes`` (the larger ones on the first ``--pop // 5`` tables); the
table says per launch shape whether the centres of mass, energies and sample extremes are the
same bits, else the largest difference of the centres (m) and how many snakes differ.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.append(str(ROOT))  # bench.trees; a tree first on PYTHONPATH keeps its own snakewarp

from bench.trees import tree_env  # noqa: E402

FIELDS = ("com", "energy_j", "max_penetration_m", "max_joint_excess_rad", "max_speed_m_s")


def emit(out: str, device: str, pop: int, steps: int, lanes: list[int], tables: str) -> None:
    """Simulate with the ``snakewarp`` first on the path and save every field per lanes."""
    import warp as wp

    import snakewarp
    from bench.throughput import TABLES
    from snakewarp.physics import simulate
    from snakewarp.snake import SnakeConfig

    wp.config.enable_cpu_blocks = True  # lanes > 1 on the CPU (GPU launches are unchanged)
    snake = SnakeConfig(n_steps=steps)
    tab = TABLES[tables](snake, pop, np.random.default_rng(5))
    res = {}
    for n in lanes:
        r = simulate(tab if n == 1 else tab[: max(pop // 5, 1)], snake, device=device, lanes=n)
        res.update({f"{n}.{k}": getattr(r, k) for k in FIELDS})
    np.savez(out, snakewarp=np.array(snakewarp.__file__), **res)


def main() -> None:
    from bench.throughput import add_tables_option

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", type=Path, help="directory of the tree to compare with")
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--pop", type=int, default=2000)
    ap.add_argument("--steps", type=int, default=60)
    ap.add_argument("--lanes", nargs="+", type=int, default=[1, 8, 16])
    add_tables_option(ap)
    ap.add_argument("--emit", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.emit:
        emit(args.emit, args.device, args.pop, args.steps, args.lanes, args.tables)
        return
    if args.baseline is None or not (args.baseline / "snakewarp").is_dir():
        ap.error(f"--baseline must be a directory holding snakewarp/ (got {args.baseline})")
    with tempfile.TemporaryDirectory() as tmp:
        paths = {name: f"{tmp}/{name}.npz" for name in ("baseline", "this")}
        procs = []
        for name, root in (("baseline", args.baseline.resolve()), ("this", ROOT)):
            env = tree_env(root, ROOT)
            procs.append(subprocess.Popen(
                [sys.executable, str(Path(__file__).resolve()), "--emit", paths[name],
                 "--device", args.device, "--pop", str(args.pop), "--steps", str(args.steps),
                 "--tables", args.tables, "--lanes", *map(str, args.lanes)], env=env, cwd=root))
        if any(p.wait() for p in procs):
            sys.exit("same_bits: a tree's simulation failed (its output is above)")
        base, this = np.load(paths["baseline"]), np.load(paths["this"])
        for name, root, got in (("baseline", args.baseline.resolve(), base),
                                ("this", ROOT, this)):
            if not Path(str(got["snakewarp"])).resolve().is_relative_to(root):
                sys.exit(f"same_bits: the {name} process imported {got['snakewarp']}, "
                         f"not the snakewarp of {root}")
        print(f"# {args.device}: {args.pop} {args.tables} tables, {args.steps} control steps; "
              f"this tree against {args.baseline}")
        print("| lanes | snakes | same bits | snakes that differ | largest difference of the "
              "centres (m) |")
        print("|---|---|---|---|---|")
        for n in args.lanes:
            same = all(np.array_equal(base[f"{n}.{k}"], this[f"{n}.{k}"], equal_nan=True)
                       for k in FIELDS)
            a, b = base[f"{n}.com"], this[f"{n}.com"]
            differ = sum(not np.array_equal(x, y, equal_nan=True) for x, y in zip(a, b))
            gap = float(np.nanmax(np.abs(a - b))) if differ else 0.0
            print(f"| {n} | {len(a)} | {'yes' if same else 'NO'} | {differ} | {gap:.3g} |")


if __name__ == "__main__":
    main()
