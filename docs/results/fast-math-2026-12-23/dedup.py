import sys, numpy as np, lpcsg
sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[3]))  # the repository root
from bench.cpu_vs_cuda import distinct_tables, _ranks
from snakewarp.controller import angle_table
from snakewarp.snake import SnakeConfig
g = lpcsg.Grammar.from_file("grammars/snake.bnf")
trees = lpcsg.ramped_half_and_half(g, np.random.default_rng(0), 2000, 6, 12)
t = angle_table([lpcsg.phenotype(x) for x in trees], SnakeConfig())
keep, shared = distinct_tables(t)
print(len(keep), "distinct tables; largest group", shared.max(), "; groups > 1:", (shared > 1).sum())
D = "/tmp/fmout/"  # fm_eval.py runs with OUT=/tmp/fmout
for ref, other in [("nohold0", "nohold_freciprocalmath"), ("nohold0", "nohold_sc32768"), ("nohold0", "nohold_sc65536"),
                   ("nohold0", "nohold2048"), ("cpu0", "cpu63")]:
    a, b = np.load(D + ref + ".npy"), np.load(D + other + ".npy")
    for tag, (x, y) in (("per genotype", (a, b)), ("per table", (a[keep], b[keep]))):
        corr = np.corrcoef(_ranks(x), _ranks(y))[0, 1]
        agree = np.mean(np.abs(x - y) <= np.maximum(1.0, 0.05 * np.abs(x)))
        print(f"{ref:8s} vs {other:24s} {tag:12s} n {len(x):4d} median {np.median(x):6.3f} / {np.median(y):6.3f} "
              f"mean {x.mean():6.3f} / {y.mean():6.3f} rank corr {corr:.3f} within 5 % {agree:.1%}")
