"""The second domain: examples/symreg.py finds Koza's quartic with both variants."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from lpcsg_testkit import ROOT

import lpcsg
from lpcsg.expr import Expression


def load_example():
    spec = importlib.util.spec_from_file_location("symreg_example", ROOT / "examples" / "symreg.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("variant", ["lms", "canonical"])
def test_finds_koza_quartic(variant):
    ex = load_example()
    state, history = ex.run(variant, seed=6)
    assert state.terminated and state.best_fitness > -0.01
    assert state.generation < 40
    f = Expression.parse(lpcsg.phenotype(state.best))
    x = np.linspace(-3, 3, 61)  # also right away from the training points
    np.testing.assert_allclose(f.evaluate({"x": x}), x**4 + x**3 + x**2 + x, atol=1e-9)
    assert [h.generation for h in history] == list(range(state.generation + 1))


def test_example_main_runs(capsys):
    ex = load_example()
    assert ex.main(["--variant", "canonical", "--seed", "6"]) == 0
    assert "best:" in capsys.readouterr().out
