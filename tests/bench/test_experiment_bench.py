"""bench/experiment.py end to end on a tiny CPU experiment."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repository root, for bench/

import bench.experiment as be  # noqa: E402


def test_experiment_bench_reports_its_work_and_why_a_ratio_is_degenerate(capsys, tmp_path):
    out = tmp_path / "fig5"
    args = ["--runs", "1", "--population", "8", "--generations", "1", "--steps", "5",
            "--no-baseline", "--out", str(out)]
    assert be.main(args) == 0
    text = capsys.readouterr().out
    assert "generation 0 of all" not in text  # --no-baseline
    trials = int(text.split("evaluated ")[1].split()[0])
    # every run evaluated generation 0's population (8 genotypes) and some of generation 1's
    assert 2 * 8 <= trials <= 2 * 16
    # no run reaches fitness 100 in 5 steps: the ratio says that neither variant succeeded
    assert "effort ratio canonical / LMS: nan (neither succeeded)" in text
    assert sorted(p.name for p in (out / "runs").iterdir()) == ["canonical-0", "lms-0"]


def test_experiment_bench_sets_config_fields_for_every_run(capsys, tmp_path):
    import json

    out = tmp_path / "fig5"
    args = ["--runs", "1", "--population", "8", "--generations", "1", "--steps", "5",
            "--no-baseline", "--out", str(out), "--set", "fitness_replicas=3",
            "--set", "seed=100"]
    assert be.main(args) == 0
    trials = int(capsys.readouterr().out.split("evaluated ")[1].split()[0])
    assert 2 * 8 * 3 <= trials <= 2 * 16 * 3  # three trials a genotype
    for run in ("canonical-0", "lms-0"):
        cfg = json.loads((out / "runs" / run / "config.json").read_text())
        assert cfg["fitness_replicas"] == 3 and cfg["seed"] == 100
    from snakewarp.config import ConfigError

    with pytest.raises(ConfigError, match="fitness_replicas"):
        be.main(args[:-4] + ["--set", "fitness_replicas=0"])
