"""bench/robustness.py: the extreme tables beyond the tests, on any device and build."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repository root, for bench/

import bench.robustness as rb  # noqa: E402


def test_robustness_bench_passes_on_the_cpu_and_names_a_broken_bound(capsys, monkeypatch):
    """bench/robustness.py: the tests' bounds hold on a few tables, and a bound they cannot
    meet (a tiny overlap) makes it exit 1, naming the bound in the set's row."""
    args = ["--seeds", "10", "--tables", "8", "--steps", "5", "--full", "0"]
    assert rb.main(args) == 0
    assert "all within the bounds" in capsys.readouterr().out
    monkeypatch.setattr(rb, "BOUNDS", {**rb.BOUNDS, "overlap": 1e-6})
    assert rb.main(args) == 1
    out = capsys.readouterr().out
    assert "| overlap |" in out and "1 set(s) beyond the bounds" in out
