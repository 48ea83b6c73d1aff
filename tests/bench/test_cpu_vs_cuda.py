"""bench/cpu_vs_cuda.py: a device agrees with itself on every distinct table."""

from __future__ import annotations

import sys
from pathlib import Path


sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repository root, for bench/


def test_the_cpu_against_itself_agrees_on_every_distinct_table(capsys):
    from bench import cpu_vs_cuda

    assert cpu_vs_cuda.main(["--device", "cpu", "--population", "40", "--steps", "3"]) == 0
    out = capsys.readouterr().out
    head = next(line for line in out.splitlines() if "distinct angle tables" in line)
    n = int(head.split(", ")[1].split()[0])
    assert head.startswith("40 random genotypes") and 1 < n < 40  # some clamp to one table
    random = next(line.split() for line in out.splitlines() if line.startswith("random"))
    assert int(random[1]) == n and random[6:8] == ["1.000", "100.0%"]
