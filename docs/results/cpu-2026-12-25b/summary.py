"""Best / median / worst ms a snake-trial, the ratio to MuJoCo per core and the per-round time
ratio of ``ab_throughput.sh`` logs (``docs/results/cpu-2026-12-25``), each file and all together.

    python docs/results/cpu-2026-12-25b/summary.py docs/results/cpu-2026-12-25b/throughput_*.txt
"""
import re
import statistics
import sys


def rounds(path: str) -> list[tuple[str, float, float]]:
    """(tree, ms a snake-trial a core, ratio to MuJoCo per core) of each half-round."""
    out = []
    for block in open(path).read().split("## round")[1:]:
        tree = "baseline" if block.split()[1] == "baseline" else "this tree"
        m = re.search(r"([\d.]+) ms/snake/core.*ratio ([\d.]+)x per core", block)
        out.append((tree, float(m.group(1)), float(m.group(2))))
    return out


def show(name: str, rows: list[tuple[str, float, float]]) -> None:
    print(f"{name} ({len(rows) // 2} rounds)")
    for tree in ("baseline", "this tree"):
        ms = [r[1] for r in rows if r[0] == tree]
        ratio = [r[2] for r in rows if r[0] == tree]
        print(f"  {tree}: {min(ms):.1f} / {statistics.median(ms):.1f} / {max(ms):.1f} ms, "
              f"ratio median {statistics.median(ratio):.2f}x ({min(ratio):.1f}-{max(ratio):.1f}x)")
    base = [r[1] for r in rows if r[0] == "baseline"]
    this = [r[1] for r in rows if r[0] == "this tree"]
    ratio = statistics.median(t / b for b, t in zip(base, this))
    print(f"  this tree / baseline, per round: median {ratio:.3f}")


if __name__ == "__main__":
    every = []
    for path in sys.argv[1:]:
        show(path, rounds(path))
        every += rounds(path)
    show("all", every)
