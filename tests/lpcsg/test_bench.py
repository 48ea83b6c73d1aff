"""bench/lpcsg_ops.py runs headless and prints its table (tiny sizes here)."""

from __future__ import annotations

import importlib.util

from lpcsg_testkit import ROOT

import lpcsg
from lpcsg import _engine


def test_bench_runs_and_restores_the_engine(capsys):
    spec = importlib.util.spec_from_file_location("lpcsg_ops", ROOT / "bench" / "lpcsg_ops.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.main(["--generations", "2", "--sizes", "20"])
    out = capsys.readouterr().out
    rows = [line.split() for line in out.splitlines() if line.strip().startswith("20 ")]
    assert [r[1] for r in rows] == ["lms", "canonical", "naive", "lms-big", "can-big"]
    assert all(float(x) >= 0 for r in rows for x in r[2:])
    assert _engine.crossover is lpcsg.crossover
    assert _engine.subtree_mutation is lpcsg.subtree_mutation
