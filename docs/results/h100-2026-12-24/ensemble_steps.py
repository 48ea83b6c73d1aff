"""Both Fig. 5 experiments' best-of-run gaits as 8-copy ensembles in this engine at several
substep counts, over MuJoCo's 8-copy ensemble (csv/mujoco.csv of `snakewarp report EXP
--mujoco-copies 8`): is the gap at the default step selection on a trial, or the step?

    tar -xJf fig5-gpu.tar.xz; tar -xJf fig5-ensemble.tar.xz
    snakewarp report fig5-gpu --mujoco-copies 8 --device cpu --out rep-fig5-gpu  # and the other
    python ensemble_steps.py fig5-gpu rep-fig5-gpu fig5-ensemble rep-fig5-ensemble
"""
import csv
import statistics as st
import sys
from pathlib import Path

import lpcsg
from snakewarp.config import merge
from snakewarp.evaluate import SnakeEvaluator
from snakewarp.replay import load_genotype

COPIES, COUNTS = 8, (10, 20, 40, 80, 160)
args = sys.argv[1:]
for exp, rep in zip(args[::2], args[1::2]):
    mj = {r["run"]: float(r["mujoco_ensemble_fitness"])
          for r in csv.DictReader(open(Path(rep) / "csv" / "mujoco.csv"))}
    runs = sorted(p for p in (Path(exp) / "runs").iterdir() if (p / "done").exists())
    gts = [load_genotype(p) for p in runs]
    cfg = merge(gts[0].cfg, {"fitness_replicas": COPIES, "fitness_resample": False,
                             "fitness_substeps": [], "device": "cpu"})
    phens = [lpcsg.phenotype(g.tree) for g in gts]
    print(f"\n{exp}: {len(runs)} gaits, median ratio of {COPIES}-copy ensembles to MuJoCo's "
          f"(0.1 ms); mean ensemble fitness here / there")
    for n in COUNTS:
        fit = SnakeEvaluator.from_config(merge(cfg, {"snake.substeps": n}))(phens)
        ratios = [f / mj[p.name] for f, p in zip(fit, runs)]
        print(f"  {n:4d} substeps: median {st.median(ratios):.2f}  (quartiles "
              f"{st.quantiles(ratios, n=4)[0]:.2f}-{st.quantiles(ratios, n=4)[2]:.2f})  "
              f"mean {fit.mean():.1f} / {st.mean(mj.values()):.1f}", flush=True)
