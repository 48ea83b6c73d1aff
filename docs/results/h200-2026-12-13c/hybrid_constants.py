"""Re-measure the hybrid constants (HOST_SNAKES_PER_CORE, GPU_CORES_PER_SM) for the default build
and time cuda:0+cpu with the kept and the measured ones (run from the repository root)."""
import os, sys
sys.path.insert(0, os.getcwd())
import numpy as np
import warp as wp
wp.config.quiet = True
from bench.throughput import gait_tables, time_snakewarp
from snakewarp.physics import _simulate as sim
from snakewarp.snake import SnakeConfig
snake = SnakeConfig()
rng = np.random.default_rng(0)
cores = os.cpu_count()
wall, cpu = time_snakewarp(gait_tables(snake, 320, rng), snake, "cpu")
per_core = cpu / 320
print(f"cpu 320 snakes: {wall:.2f} s wall, {per_core * 1e3:.1f} ms per snake-trial per core ({cpu / wall:.1f} cores busy)")
g200 = time_snakewarp(gait_tables(snake, 200, rng), snake, "cuda:0")[0]
g4000 = time_snakewarp(gait_tables(snake, 4000, rng), snake, "cuda:0")[0]
sms = wp.get_device("cuda:0").sm_count
host = g200 / per_core
gpu = 4000 / g4000 * per_core / sms
print(f"cuda:0 200 {g200:.2f} s, 4000 {g4000:.2f} s; constants kept {sim.HOST_SNAKES_PER_CORE} {sim.GPU_CORES_PER_SM} -> measured {host:.2f} {gpu:.2f}")
kept = (sim.HOST_SNAKES_PER_CORE, sim.GPU_CORES_PER_SM)
for rep in (1, 2):
    for consts in (kept, (max(1, round(host)), round(gpu, 2))):
        sim.HOST_SNAKES_PER_CORE, sim.GPU_CORES_PER_SM = consts
        for pop in (200, 2000, 4000):
            t = time_snakewarp(gait_tables(snake, pop, np.random.default_rng(pop)), snake, "cuda:0+cpu")[0]
            print(f"  hybrid {consts} pop {pop}: {t:.2f} s, host share {sim.host_share(pop, cores, sms)}", flush=True)
