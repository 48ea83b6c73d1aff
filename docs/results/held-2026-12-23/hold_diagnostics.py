"""What the self-contact hold does at each contact-substep of a gait (twenty-first session).

    mkdir /tmp/fm && git archive 9a671da | tar -x -C /tmp/fm
    patch -d /tmp/fm -p0 < docs/results/fast-math-2026-12-23/kernel_variants.patch
    python docs/results/held-2026-12-23/hold_diagnostics.py /tmp/fm \
        docs/results/self-static-friction-2026-12-23/runs_evolved_held

The patch (against snakewarp/physics/_kernels.py of 9a671da) reads SNAKEWARP_FM; its bit 256
prints a line per self contact within reach of the hold ("HOLD halvings-used
joints-past-before joints-at-limit slip_m", halvings 4 = dropped) and per contact beyond the
static cone ("SLIDE slip_m cone_m"). This runs each gait's best.xml in a process of its own with
that bit set and sums the lines.
"""
import os
import subprocess
import sys
from pathlib import Path

tree, runs = Path(sys.argv[1]).resolve(), Path(sys.argv[2]).resolve()
code = """
import sys, ctypes, lpcsg
from snakewarp.controller import angle_table
from snakewarp.physics import simulate
from snakewarp.snake import SnakeConfig
g = lpcsg.Grammar.from_file("grammars/snake.bnf")
s = SnakeConfig()
simulate(angle_table([lpcsg.phenotype(lpcsg.from_xml(open(sys.argv[1]).read(), g))], s), s)
ctypes.CDLL(None).fflush(None)
"""
env = dict(os.environ, SNAKEWARP_FM="256", PYTHONPATH=str(tree))
for run in sorted(p for p in runs.iterdir() if (p / "best.xml").exists()):
    out = subprocess.run([sys.executable, "-c", code, str(run / "best.xml")], cwd=tree, env=env,
                         capture_output=True, text=True, check=True).stdout.split("\n")
    holds = [ln.split() for ln in out if ln.startswith("HOLD")]
    slides = [ln.split() for ln in out if ln.startswith("SLIDE")]
    n = len(holds) + len(slides)
    full = sum(h[1] == "0" for h in holds)
    dropped = sum(h[1] == "4" for h in holds)
    mean = lambda rows, k: 1000 * sum(float(r[k]) for r in rows) / max(len(rows), 1)  # noqa: E731
    print(f"{run.name:12s} contact-substeps {n:5d}: held {len(holds):5d} "
          f"({100 * full / max(len(holds), 1):.1f} % of them unhalved, {dropped} dropped; slip "
          f"undone {mean(holds, 4):.2f} mm), beyond the cone {len(slides):5d} "
          f"({100 * len(slides) / max(n, 1):.0f} %; slip {mean(slides, 1):.2f} mm, cone "
          f"{mean(slides, 2):.2f} mm)")
