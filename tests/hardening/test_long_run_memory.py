"""A long CPU experiment (a shortened version of scripts/robustness.py's 300 generations) keeps
its resident memory flat, and the population search reports the largest launch that worked."""

from __future__ import annotations

import os

from hardkit import long_run_memory, population_search

GENERATIONS = int(os.environ.get("HARDENING_GENERATIONS", "100"))
WARM_UP = 20
MAX_GROWTH_MB = 20.0


def test_memory_stays_flat_over_a_long_experiment(tmp_path):
    samples = long_run_memory(tmp_path / "exp", GENERATIONS, every=WARM_UP)
    gens = [g for g, _ in samples]
    assert gens == list(range(0, GENERATIONS + 1, WARM_UP))
    after_warm_up = [mb for g, mb in samples if g >= WARM_UP]
    growth = max(after_warm_up) - after_warm_up[0]
    assert growth < MAX_GROWTH_MB, f"RSS grew by {growth:.1f} MB: {samples}"
    for run in ("lms-0", "canonical-0"):
        assert (tmp_path / "exp" / "runs" / run / "done").exists()


def test_population_search_stops_at_the_cap_on_cpu():
    tried = population_search("cpu", steps=2, start=8, max_population=32)
    assert [t["population"] for t in tried] == [8, 16, 32]
    assert all(t["ok"] and t["error"] is None for t in tried)
