"""bench/substeps.py end to end on tiny trials: the table, its doubling columns and MuJoCo's."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repository root, for bench/


def test_substep_table_with_mujoco_columns(monkeypatch, capsys):
    pytest.importorskip("mujoco")
    from bench import substeps

    monkeypatch.setattr(sys, "argv", ["substeps.py", "--substeps", "5", "10", "--replicas", "2",
                                      "--steps", "4", "--mujoco", "0.0005"])
    substeps.main()
    out = capsys.readouterr().out
    head, rule, *rows = [line for line in out.splitlines() if line.startswith("|")]
    assert head == "| gait | 5 substeps | 10 substeps | 5->10 | MuJoCo 0.5 ms |"
    assert rule == "|---" * 5 + "|"
    gaits = [r.split(" | ")[0][2:] for r in rows[:-1]]
    assert gaits[0] == "sidewinding_w1" and "zero" not in gaits
    assert all(len(r.split(" | ")) == 5 for r in rows[:-1])  # every row has MuJoCo's cell
    assert rows[-1].startswith("| wall s |") and "smallest substep count" in out
