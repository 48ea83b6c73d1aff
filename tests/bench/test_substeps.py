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
    assert head == "| gait | 5 substeps (10 ms) | 10 substeps (5 ms) | 5->10 | MuJoCo 0.5 ms |"
    assert rule == "|---" * 5 + "|"
    gaits = [r.split(" | ")[0][2:] for r in rows[:-1]]
    assert gaits[0] == "sidewinding_w1" and "zero" not in gaits
    assert all(len(r.split(" | ")) == 5 for r in rows[:-1])  # every row has MuJoCo's cell
    assert rows[-1].startswith("| wall s |") and "smallest substep count" in out


def test_a_subset_of_gaits_and_mujocos_own_change_when_its_step_halves(monkeypatch, capsys):
    pytest.importorskip("mujoco")
    from bench import substeps

    monkeypatch.setattr(sys, "argv", ["substeps.py", "--gaits", "rolling,rectilinear",
                                      "--substeps", "5", "10", "--replicas", "2", "--steps", "4",
                                      "--mujoco", "0.001", "0.0005"])
    substeps.main()
    head, _, *rows = [line for line in capsys.readouterr().out.splitlines()
                      if line.startswith("|")]
    assert head.endswith("| MuJoCo 1 ms | MuJoCo 0.5 ms | MuJoCo 1->0.5 ms |")
    assert [r.split(" | ")[0][2:] for r in rows[:-1]] == ["rolling", "rectilinear"]
    for r in rows[:-1]:  # MuJoCo's change: the relative change of its two means (printed to 0.1)
        *_, a, b, rel = r.rstrip(" |").split(" | ")
        ma, mb = float(a.split(" ± ")[0]), float(b.split(" ± ")[0])
        scale = max(abs(mb), 1.0)
        assert abs(float(rel.rstrip(" ✗%")) - 100 * abs(mb - ma) / scale) <= 10 / scale + 0.5


def test_an_unknown_gait_is_named(monkeypatch, capsys):
    from bench import substeps

    monkeypatch.setattr(sys, "argv", ["substeps.py", "--gaits", "rolling,crawl"])
    with pytest.raises(SystemExit):
        substeps.main()
    assert "unknown gait(s) crawl" in capsys.readouterr().err


def test_convergence_needs_every_later_doubling_to_pass():
    from bench.substeps import converged_from

    counts = [20, 40, 80, 160, 320]
    assert converged_from(counts, {20: False, 40: True, 80: False, 160: False}) is None
    assert converged_from(counts, {20: False, 40: True, 80: True, 160: True}) == 40
    assert converged_from(counts, {20: True, 40: True, 80: True, 160: True}) == 20


def test_phenotypes_one_replica_and_frictionless_self_contacts(monkeypatch, capsys):
    from bench import substeps

    arc = "(- segment_id time) ; 3.1416"
    monkeypatch.setattr(sys, "argv", ["substeps.py", "--phenotypes", arc, "(sin time) ; 0",
                                      "--substeps", "5", "10", "--replicas", "1", "--steps", "4",
                                      "--self-friction", "0"])
    substeps.main()
    _, _, *rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("|")]
    assert [r.split(" | ")[0][2:] for r in rows[:-1]] == [arc, "(sin time) ; 0"]
    assert "nan" not in " ".join(rows) and "± 0.0" in rows[0]


def test_a_bad_phenotype_is_named(monkeypatch, capsys):
    from bench import substeps

    monkeypatch.setattr(sys, "argv", ["substeps.py", "--phenotypes", "(+ time ; 1"])
    with pytest.raises(SystemExit):
        substeps.main()
    assert "--phenotypes: position 1: unclosed '(' of '+' in '(+ time'" in capsys.readouterr().err


def test_set_changes_the_robot_and_a_setting_of_a_run_is_refused(monkeypatch, capsys):
    """``--set snake.FIELD=VALUE``: the robot every substep count simulates; a field outside
    ``snake.`` is refused by name rather than ignored."""
    from bench import substeps

    seen = []
    plain = substeps.simulate
    monkeypatch.setattr(substeps, "simulate",
                        lambda tabs, snake, **kw: seen.append(snake) or plain(tabs, snake, **kw))
    monkeypatch.setattr(sys, "argv", ["substeps.py", "--gaits", "rolling", "--substeps", "5",
                                      "10", "--replicas", "1", "--steps", "4",
                                      "--set", "snake.max_torque_nm=0.001"])
    substeps.main()
    assert [(s.max_torque_nm, s.substeps, s.n_steps) for s in seen] == [(0.001, 5, 4),
                                                                        (0.001, 10, 4)]
    for bad, says in (("gp.population_size=3", "only snake.FIELD settings apply here"),
                      ("snake.nope=1", "snake.nope")):
        monkeypatch.setattr(sys, "argv", ["substeps.py", "--set", bad])
        with pytest.raises(SystemExit) as e:
            substeps.main()
        assert e.value.code == 2 and says in capsys.readouterr().err
