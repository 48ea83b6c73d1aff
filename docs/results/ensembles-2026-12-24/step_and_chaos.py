"""The 20 best-of-run gaits of Fig. 5 evolved without self contacts
(``../evolved-steps-2026-12-24/fig5_no_self_contact/runs``) in this engine:

    python docs/results/ensembles-2026-12-24/step_and_chaos.py steps     # speed at 10-320 substeps
    python docs/results/ensembles-2026-12-24/step_and_chaos.py noise     # exact table against 7
                                                                         # copies with 1 mrad noise
    python docs/results/ensembles-2026-12-24/step_and_chaos.py settings  # one contact setting
                                                                         # changed, 20, 320 steps

Speed: centre of mass displacement in the ground plane over the 9 s trial (m/s).
"""
import sys
from pathlib import Path

import numpy as np

import lpcsg
from snakewarp.controller import angle_table
from snakewarp.physics import simulate
from snakewarp.snake import SnakeConfig

root = Path(__file__).resolve().parents[3]
runs = root / "docs/results/evolved-steps-2026-12-24/fig5_no_self_contact/runs"
grammar = lpcsg.Grammar.from_file(root / "grammars/snake.bnf")
dirs = sorted(d for d in runs.iterdir() if (d / "best.xml").exists())
phenotypes = [lpcsg.phenotype(lpcsg.from_xml((d / "best.xml").read_text(), grammar)) for d in dirs]
names = [d.name for d in dirs]


def speeds(tables: np.ndarray | None = None, **kw) -> np.ndarray:
    snake = SnakeConfig(**kw)
    tables = angle_table(phenotypes, snake) if tables is None else tables
    r = simulate(tables, snake)
    return np.linalg.norm(r.com[:, -1, :2] - r.com[:, 0, :2], axis=1) / snake.trial_s


mode = sys.argv[1] if len(sys.argv) > 1 else "steps"
if mode == "steps":
    counts = (10, 20, 40, 80, 160, 320)
    rows = {n: speeds(substeps=n) for n in counts}
    print("gait        ", *[f"{n:>7}" for n in counts])
    for i, name in enumerate(names):
        print(f"{name:12s}", *[f"{rows[n][i]:7.3f}" for n in counts])
    print("median speed / at 320:", *[f"{np.median(rows[n] / rows[320]):.2f}" for n in counts])
elif mode == "noise":
    copies = 8
    exact = angle_table(phenotypes, SnakeConfig())
    noisy = np.repeat(exact, copies, axis=0)
    noisy += np.random.default_rng(0).normal(0, 1e-3, noisy.shape).astype(np.float32)
    noisy[::copies] = exact
    for n in (20, 320):
        v = speeds(noisy, substeps=n).reshape(-1, copies)
        print(f"substeps {n}: median exact {np.median(v[:, 0]):.3f}, median of the perturbed "
              f"copies' means {np.median(v[:, 1:].mean(1)):.3f}")
        for i, name in enumerate(names):
            print(f"  {name:12s} exact {v[i, 0]:.3f}  perturbed {v[i, 1:].mean():.3f} "
                  f"+- {v[i, 1:].std():.3f}")
elif mode == "settings":
    variants = {"default": {}, "mu_s=mu_d=0.6": {"friction_static": 0.6},
                "mu_s=mu_d=0.8": {"friction_dynamic": 0.8}, "restitution 0": {"restitution": 0.0},
                "48 sweeps": {"solver_sweeps": 48}}
    for label, kw in variants.items():
        v20, v320 = speeds(**kw), speeds(substeps=320, **kw)
        print(f"{label:16s} median speed at 20 {np.median(v20):.3f}, at 320 {np.median(v320):.3f},"
              f" median ratio 20/320 {np.median(v20 / v320):.2f}")
else:
    raise SystemExit(f"unknown mode {mode!r}: steps, noise or settings")
