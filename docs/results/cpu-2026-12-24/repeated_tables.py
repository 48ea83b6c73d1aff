"""How many of Fig. 5's trials are distinct within their launch, and how many of those an
earlier generation (of any run) already had: counts every fitness_of_trials call of a Fig. 5
experiment on the CPU with 3-step trials (the tables do not depend on the trial's physics, the
evolution does).

    python docs/results/cpu-2026-12-24/repeated_tables.py
"""
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[3]))
from snakewarp.config import EvolveConfig, merge  # noqa: E402
from snakewarp.experiment import plan_experiment  # noqa: E402
from snakewarp.runner import advance  # noqa: E402
from snakewarp import evaluate  # noqa: E402
seen, stats = set(), []
orig = evaluate.SnakeEvaluator.fitness_of_trials
def counting(self, trials):
    rows = np.ascontiguousarray(trials).reshape(len(trials), -1)
    keys = {r.tobytes() for r in rows}
    stats.append((len(trials), len(keys), len(keys & seen)))
    seen.update(keys)
    return orig(self, trials)
evaluate.SnakeEvaluator.fitness_of_trials = counting
cfg = merge(EvolveConfig(), {"device": "cpu", "snake.n_steps": 3})
text = (Path(__file__).resolve().parents[3] / "grammars" / "snake.bnf").read_text()
with tempfile.TemporaryDirectory() as tmp:
    runs = [s.open() for s in plan_experiment("fig5-any", Path(tmp) / "x", text, 10, cfg)]
    evs = {}
    while advance(runs, evs, None):
        pass
tot = np.array(stats)
print("trials, distinct, distinct seen in an earlier generation:", tot.sum(axis=0))
for g in (0, 1, 5, 10, 20, 30, 39):
    if g < len(stats): print(g, stats[g])
