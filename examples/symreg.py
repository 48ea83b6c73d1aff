"""Symbolic regression of Koza's quartic x^4 + x^3 + x^2 + x with the lpcsg engine.

The second domain of the library: the same engine and S-expression evaluator as the snake,
a different grammar (grammars/symreg.bnf) and fitness. Fitness is minus the sum of absolute
errors over 20 points in [-1, 1] (higher is better, 0 is a perfect fit); a run stops once it
exceeds -0.01.

    python examples/symreg.py --variant lms --seed 6
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import lpcsg
from lpcsg.expr import Expression

GRAMMAR = Path(__file__).resolve().parent.parent / "grammars" / "symreg.bnf"
X = np.linspace(-1.0, 1.0, 20)
Y = X**4 + X**3 + X**2 + X


def fitness(trees: list) -> np.ndarray:
    """float64 [len(trees)]: minus the summed absolute error on the 20 sample points."""
    out = np.empty(len(trees))
    for i, t in enumerate(trees):
        v = np.broadcast_to(Expression.parse(lpcsg.phenotype(t)).evaluate({"x": X}), X.shape)
        err = np.abs(v - Y).sum()
        out[i] = -err if np.isfinite(err) else -np.inf
    return out


def run(variant: str = "lms", seed: int = 6, population_size: int = 200,
        max_generations: int = 40, verbose: bool = False):
    """One run; returns (final GPState, list of GenerationStats)."""
    cfg = lpcsg.GPConfig(variant=variant, population_size=population_size,
                         max_generations=max_generations, target_fitness=-0.01)
    engine = lpcsg.GPEngine(lpcsg.Grammar.from_file(GRAMMAR), cfg)
    history = []

    def log(stats, state):
        history.append(stats)
        if verbose:
            print(f"gen {stats.generation:3d} best {stats.best_fitness:9.4f} mean "
                  f"{stats.mean_fitness:10.3g} K_LMS {stats.k_lms} C_s {stats.stagnation} "
                  f"LMS {stats.lms_size:3d} evals {stats.evaluations}")

    state = engine.run(fitness, seed, log)
    return state, history


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variant", choices=["lms", "canonical"], default="lms")
    ap.add_argument("--seed", type=int, default=6)
    ap.add_argument("--population", type=int, default=200)
    ap.add_argument("--generations", type=int, default=40)
    a = ap.parse_args(argv)
    state, _ = run(a.variant, a.seed, a.population, a.generations, verbose=True)
    print(f"best: {lpcsg.phenotype(state.best)}  fitness {state.best_fitness:.6g}")
    return 0 if state.best_fitness > -0.01 else 1


if __name__ == "__main__":
    sys.exit(main())
