"""Fitness of the 2,000 random genotypes (cpu_vs_cuda's, seed 0) for one SNAKEWARP_FM variant:
python fm_eval.py TAG DEVICE BUILD -> $OUT/TAG.npy; rank correlation against $OUT/cpu0.npy."""
import os, sys, time
import numpy as np
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lpcsg
from snakewarp.controller import angle_table
from snakewarp.fitness import fitness
from snakewarp.physics import simulate
from snakewarp.snake import SnakeConfig
tag, dev, build = sys.argv[1:4]
root = os.path.dirname(os.path.abspath(__file__))
g = lpcsg.Grammar.from_file(os.path.join(root, "grammars", "snake.bnf"))
trees = lpcsg.ramped_half_and_half(g, np.random.default_rng(0), 2000, 6, 12)
s = SnakeConfig(fast_math=(build == "fast"), self_static_friction=os.environ.get("FM_HOLD", "1") == "1")
t = angle_table([lpcsg.phenotype(x) for x in trees], s)
t0 = time.time()
f = fitness(simulate(t, s, device=dev).com, s)
out = os.environ.get("OUT", "/tmp/out")
np.save(f"{out}/{tag}.npy", f)
line = f"{tag} FM={os.environ.get('SNAKEWARP_FM', '0')} {dev} {build}: mean {f.mean():.3f} median {np.median(f):.3f} ({time.time() - t0:.1f} s)"
ref = os.path.join(root, "cpu0.npy" if os.environ.get("FM_HOLD", "1") == "1" else "nohold0.npy")
if os.path.exists(ref) and not tag.startswith("cpu"):
    a = np.load(ref)
    r = lambda x: np.argsort(np.argsort(x, kind="stable"), kind="stable")
    corr = np.corrcoef(r(a), r(f))[0, 1]
    agree = np.mean(np.abs(a - f) <= np.maximum(1.0, 0.05 * np.abs(a)))
    line += f" rank corr vs {os.path.basename(ref)} {corr:.3f} within 5 % {agree:.1%}"
print(line, flush=True)
