"""bench/robustness.py: the extreme tables beyond the tests, on any device and build."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repository root, for bench/

import bench.robustness as rb  # noqa: E402


def test_robustness_bench_passes_on_the_cpu_and_refuses_a_runaway(capsys):
    """bench/robustness.py: the tests' bounds hold on a few tables, and a bound it cannot meet
    (a tiny speed limit) makes it exit 1."""
    args = ["--seeds", "10", "--tables", "8", "--steps", "5", "--full", "0"]
    assert rb.main(args) == 0
    assert "all within the bounds" in capsys.readouterr().out
    limit = rb.MAX_SPEED_M_S
    try:
        rb.MAX_SPEED_M_S = 1e-6
        assert rb.main(args) == 1
    finally:
        rb.MAX_SPEED_M_S = limit
    assert "beyond the bounds" in capsys.readouterr().out
