# What ordering the snakes could buy a GPU launch of one thread a snake, where a warp of 32
# snakes runs each substep's sweeps as often as its slowest snake needs: the sweeps needed over
# the sweeps a warp runs (x 32), for 512 serpenoid tables (bench/throughput.py's) and 512
# random genotypes (GP's initial population), 30 control steps, in the given order, shuffled,
# sorted by the sweeps themselves (an oracle) and by proxies of the tables. From the root:
#   python docs/results/cpu-2026-12-25e/warp_efficiency.py
import sys

import numpy as np

sys.path.insert(0, ".")
from bench.throughput import gait_tables, genotype_tables  # noqa: E402
from snakewarp.physics import simulate  # noqa: E402
from snakewarp.snake import SnakeConfig  # noqa: E402

snake = SnakeConfig(n_steps=30)
rng = np.random.default_rng(0)
for name, tab in (("serpenoid", gait_tables(snake, 512, rng)),
                  ("genotypes", genotype_tables(snake, 512, rng)[0])):
    sw = simulate(tab, snake, profile=True).substep_sweeps.astype(float)  # [pop, substeps]

    def efficiency(order):
        warps = sw[order].reshape(-1, 32, sw.shape[1])
        return sw.sum() / (warps.max(axis=1).sum() * 32)

    a = tab.astype(float)
    orders = {"given": np.arange(len(sw)), "shuffled": rng.permutation(len(sw)),
              "the sweeps (oracle)": np.argsort(sw.sum(1)),
              "activity (sum of |angle changes|)": np.argsort(
                  np.abs(np.diff(a, axis=1)).sum((1, 2, 3))),
              "amplitude (mean |angle|)": np.argsort(np.abs(a).mean((1, 2, 3))),
              "share of angles at the limit": np.argsort(
                  (np.abs(a) >= snake.joint_limit_rad - 1e-3).mean((1, 2, 3)), kind="stable")}
    print(f"{name}: {sw.mean():.2f} sweeps a substep; warp efficiency by order: " + ", ".join(
        f"{k} {efficiency(v):.3f}" for k, v in orders.items()))
