"""Time the CPU kernel under Warp module options given as JSON in argv[1] (e.g.
'{"optimization_level": 3}', '{"cpu_compiler_flags": "-target-cpu znver3"}'); save the centres
of mass to argv[2] (.npy) for a bit-for-bit comparison. 32 scaled sidewinding tables, 180 steps,
best of 3 after the compile, the population split over the host threads as simulate does.

    python cpu_build_options.py '{}' base.npy
"""
import json, sys, time
import numpy as np
import warp as wp
from snakewarp.physics import simulate
from snakewarp.physics import _kernels as K
from snakewarp.snake import SnakeConfig
from snakewarp.gaits import sidewinding
opts = json.loads(sys.argv[1])
k = K.simulate_kernel(1)
if opts:
    wp.set_module_options(opts, module=k.module)
s = SnakeConfig()
rng = np.random.default_rng(0)
base = sidewinding(s)
a = np.stack([base * rng.uniform(0.5, 1.2) for _ in range(32)]).astype(np.float32)
simulate(a[:2, :5], s)  # compile
best = 1e9
for r in range(3):
    t = time.perf_counter(); c = simulate(a, s).com; best = min(best, time.perf_counter() - t)
np.save(sys.argv[2], c)
print(sys.argv[1], f"best of 3: {best:.3f} s for 32 snakes")
