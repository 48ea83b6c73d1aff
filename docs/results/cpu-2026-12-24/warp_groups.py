"""Would ordering a launch's snakes so that similar ones share a warp cut the warps' waiting?
Profiles random genotypes' distinct tables on the CPU (each substep's active-set sweeps), then
prints what groups of 4 and 8 neighbouring snakes (a warp at 8 and 4 lanes) pay for their
slowest one, for the given order, orders by cheap properties of the tables, and the oracle
order (by each snake's own mean sweeps: the best any order by one number can do).

    python docs/results/cpu-2026-12-24/warp_groups.py POPULATION CONTROL_STEPS
"""
import sys
import numpy as np
sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[3]))
from bench.phases import warp_cost
from bench.throughput import genotype_tables
from snakewarp.evaluate import distinct_trials
from snakewarp.physics import simulate
from snakewarp.snake import SnakeConfig

pop, steps = int(sys.argv[1]), int(sys.argv[2])
snake = SnakeConfig(n_steps=steps)
tables, _ = genotype_tables(snake, pop, np.random.default_rng(1))
first, _ = distinct_trials(tables)
tables = tables[first]
roll = simulate(tables, snake, profile=True)
sw = roll.substep_sweeps.astype(float)  # [n, substeps]
lim = snake.joint_limit_rad
keys = {
    "as given": np.arange(len(tables)),
    "share of angles at a limit": (np.abs(tables) >= lim * 0.999).mean(axis=(1, 2, 3)),
    "total variation": np.abs(np.diff(tables, axis=1)).sum(axis=(1, 2, 3)),
    "mean |angle|": np.abs(tables).mean(axis=(1, 2, 3)),
    "oracle: own mean sweeps": sw.mean(axis=1),
}
print(f"{len(tables)} distinct tables of {pop} random genotypes, {steps} control steps; "
      f"mean sweeps a substep {sw.mean():.2f}")
print("| order | 4 snakes a warp | 8 snakes a warp | 32 snakes |")
print("|---|---|---|---|")
for name, key in keys.items():
    order = np.argsort(key, kind="stable")
    print(f"| {name} | " + " | ".join(f"{warp_cost(sw[order], g):.3f}" for g in (4, 8, 32)) + " |")
