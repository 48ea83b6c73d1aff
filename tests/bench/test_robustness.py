"""bench/robustness.py: the extreme tables beyond the tests, on any device and build."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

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


def test_clutter_surrounds_the_start_without_touching_it_and_the_bounds_hold_there(capsys):
    """The clutter scene: boxes the snake meets from the first step (within 0.4 m of its
    starting pose), none overlapping that pose, some stacked; extreme tables there keep the
    bounds (64 scenes x 57 full trials did in the sixteenth session: 85.8 mrad at most)."""
    from snakewarp.scene import Scene
    from snakewarp.snake import SnakeConfig

    snake = SnakeConfig()
    scene = Scene.clutter(snake, seed=5)
    b = scene.boxes
    assert b.shape == (40, 2, 3) and scene.start_overlap(snake) is None
    start = snake.start_centres_m()
    gap = np.linalg.norm(start[:, None] - np.clip(start[:, None], b[None, :, 0], b[None, :, 1]),
                         axis=-1).min(axis=0) - snake.radius_m  # each box's clearance, m
    assert gap.min() > 0 and np.median(gap) < 0.4 and (b[:, 0, 2] > 0).any()  # some stacked
    assert np.array_equal(b, Scene.clutter(snake, seed=5).boxes)
    assert not np.array_equal(b, Scene.clutter(snake, seed=6).boxes)
    assert rb.main(["--scene", "clutter", "--seeds", "3", "4", "--tables", "8", "--steps", "30",
                    "--full", "0"]) == 0
    out = capsys.readouterr().out
    assert "scene clutter" in out and "all within the bounds" in out


def test_damaged_snakes_run_limp_and_a_bad_damage_count_is_refused(capsys):
    """``--damage N``: the same tables with N joints dead, evenly spread (named in the header);
    a count the snake cannot have exits with the error that names it."""
    assert rb.main(["--damage", "8", "--seeds", "10", "--tables", "8", "--steps", "5",
                    "--full", "0"]) == 0
    out = capsys.readouterr().out
    assert "dead joints [0, 2, 4, 6, 7, 9, 11, 13]" in out and "all within the bounds" in out
    with pytest.raises(SystemExit) as e:
        rb.main(["--damage", "15", "--seeds", "10", "--tables", "8", "--full", "0"])
    assert e.value.code == 2 and "n_dead must be in 0..14, got 15" in capsys.readouterr().err


def test_set_changes_the_robot_of_every_set_and_a_bad_field_is_named(capsys, monkeypatch):
    """``--set snake.FIELD=VALUE`` (as ``snakewarp evolve`` takes it) changes the robot of the
    short sets and the full trials alike, named in the header; a field SnakeConfig lacks or a
    value it refuses exits with the error that names it."""
    seen = []
    plain = rb.simulate
    monkeypatch.setattr(rb, "simulate",
                        lambda tabs, snake, **kw: seen.append(snake) or plain(tabs, snake, **kw))
    assert rb.main(["--set", "snake.max_torque_nm=0.5", "--set", "snake.substeps=10",
                    "--seeds", "10", "--tables", "2", "--steps", "3", "--full", "2"]) == 0
    out = capsys.readouterr().out
    assert "snake.max_torque_nm=0.5, snake.substeps=10" in out.splitlines()[0]
    assert [(s.max_torque_nm, s.substeps, s.n_steps) for s in seen] == [(0.5, 10, 3),
                                                                         (0.5, 10, 180)]
    for bad, says in (("snake.nope=1", "snake.nope"), ("snake.max_torque_nm=-1",
                                                        "greater than 0"),
                      ("gp.population_size=3", "only snake.FIELD settings apply here")):
        with pytest.raises(SystemExit) as e:
            rb.main(["--set", bad, "--full", "0"])
        assert e.value.code == 2 and says in capsys.readouterr().err
