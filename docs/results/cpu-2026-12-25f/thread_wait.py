"""How long a CPU evolution's physics waits for the slower of its launch threads (with
host_chunks_tried.patch applied: the tree as it stood at e2f565f).

    CHUNKS=16 python docs/results/cpu-2026-12-25f/thread_wait.py [GENERATIONS]

Runs the paper's setup (population 200, target out of reach) on the CPU with two threads and
times each launch thread of every ``simulate`` call; prints the physics' wall time (the slower
thread of each launch) against a perfect balance (their mean). ``CHUNKS`` sets
``HOST_CHUNKS_PER_THREAD`` (1: each thread takes one part of the population, the split before
the thirty-eighth session).
"""
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
sys.path[:0] = [str(ROOT)]
import snakewarp.physics._simulate as sim  # noqa: E402
from snakewarp.config import EvolveConfig, merge  # noqa: E402
from snakewarp.runner import run_until_done, start_run  # noqa: E402

threads: list = []


class Timed(threading.Thread):
    def __init__(self, *a, **k):
        super().__init__(*a, **k)
        threads.append(self)

    def run(self):
        t0 = time.perf_counter()
        super().run()
        self.took = time.perf_counter() - t0


class Threading:  # the threading module, with Thread timed, for _simulate alone
    Thread = Timed

    def __getattr__(self, name):
        return getattr(threading, name)


sim.threading = Threading()
sim.HOST_CHUNKS_PER_THREAD = int(os.environ.get("CHUNKS", "16"))
generations = int(sys.argv[1]) if len(sys.argv) > 1 else 40
cfg = merge(EvolveConfig(), {"device": "cpu", "gp.max_generations": generations,
                             "gp.target_fitness": float("inf")})
with tempfile.TemporaryDirectory() as d:
    run = start_run(Path(d) / "run", cfg, (ROOT / "grammars/snake.bnf").read_text())
    t0 = time.perf_counter()
    run_until_done([run])
    wall = time.perf_counter() - t0
    run.rundir.close()
pairs = [threads[i:i + 2] for i in range(0, len(threads), 2)]
slower = sum(max(t.took for t in p) for p in pairs)
balanced = sum(sum(t.took for t in p) / 2 for p in pairs)
print(f"chunks a thread {sim.HOST_CHUNKS_PER_THREAD}: {len(pairs)} two-thread launches; physics "
      f"wall {slower:.2f} s against {balanced:.2f} s balanced: {slower / balanced:.3f}x; "
      f"run {wall:.1f} s")
