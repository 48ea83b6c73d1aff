"""Past 4 GiB an array the GPU launch takes Warp's indexing: 150,000 profiled snakes (their
counters 4.3 GB) against their first 20,000 alone (lean addresses), the same bits?"""
import sys, time
import numpy as np
sys.path.insert(0, ".")
from bench.throughput import gait_tables
from snakewarp.physics import _simulate as sim
from snakewarp.physics import simulate
from snakewarp.snake import SnakeConfig

snake = SnakeConfig(n_steps=180)
small = gait_tables(snake, 20000, np.random.default_rng(0))
big = np.resize(small, (150000,) + small.shape[1:])
seen = []
plain = sim.lean_index
sim.lean_index = lambda cpu, arrays: seen.append(plain(cpu, arrays)) or seen[-1]
for name, tab in (("20,000", small), ("150,000", big)):
    t0 = time.perf_counter()
    r = simulate(tab, snake, device="cuda:0", profile=True)
    print(f"{name} snakes, profiled: {time.perf_counter() - t0:.1f} s, lean addresses: {seen[-1]}",
          flush=True)
    if name == "20,000":
        ref = r
same = all(np.array_equal(getattr(ref, f), getattr(r, f)[:20000]) for f in
           ("com", "energy_j", "max_penetration_m", "max_joint_excess_rad", "max_speed_m_s"))
print("first 20,000 of 150,000 (Warp's indexing) the same bits as 20,000 alone (lean):", same)
