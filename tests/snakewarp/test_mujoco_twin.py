"""The MuJoCo reference snake: it loads, matches SnakeConfig, lies still, and sidewinding moves."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repository root, for bench.vs_mujoco

from snakewarp.mujoco_twin import build_mjcf, build_model, simulate_mujoco
from bench.vs_mujoco import (Motion, compare, ensemble_motion, format_table, heading_diff, motion,
                             speed_ranks)
from snakewarp.gaits import sidewinding, zero
from snakewarp.snake import SnakeConfig

SNAKE = SnakeConfig(n_steps=40)
TIMESTEP = 0.0005


def test_model_matches_snake_config() -> None:
    model = build_model(SNAKE, timestep=TIMESTEP)
    assert model.nbody == SNAKE.n_segments + 1  # + world
    assert model.nu == 2 * SNAKE.n_joints
    assert model.nq == 7 + 2 * SNAKE.n_joints
    np.testing.assert_allclose(model.body_mass[1:], SNAKE.mass_kg)
    np.testing.assert_allclose(
        model.jnt_range[1:], [[-SNAKE.joint_limit_rad, SNAKE.joint_limit_rad]] * 28
    )
    np.testing.assert_allclose(
        model.actuator_forcerange, [[-SNAKE.max_torque_nm, SNAKE.max_torque_nm]] * 28
    )
    kp = model.actuator_gainprm[:, 0]
    kv = -model.actuator_biasprm[:, 2]
    np.testing.assert_allclose(kp / kv, SNAKE.servo_gain_per_s)
    assert model.opt.timestep == TIMESTEP
    np.testing.assert_allclose(model.opt.gravity, [0, 0, -SNAKE.gravity_m_s2])
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    centres = data.xpos[1:]
    np.testing.assert_allclose(centres.mean(axis=0)[:2], 0.0, atol=1e-12)
    np.testing.assert_allclose(centres[:, 2], SNAKE.radius_m)
    assert centres[0, 0] > centres[-1, 0]  # head at +x


def test_scene_boxes_and_bad_inputs() -> None:
    boxes = np.array([[[1.0, -0.5, 0.0], [1.2, 0.5, 0.05]]])
    model = mujoco.MjModel.from_xml_string(build_mjcf(SNAKE, boxes, TIMESTEP))
    assert model.ngeom == 1 + 1 + SNAKE.n_segments
    with pytest.raises(ValueError, match="scene_boxes"):
        build_mjcf(SNAKE, np.zeros((1, 3)))
    with pytest.raises(ValueError, match="angles"):
        simulate_mujoco(np.zeros((1, 5, 3, 2)), SNAKE)
    with pytest.raises(ValueError, match="whole number"):
        simulate_mujoco(np.zeros((1, 2, 14, 2)), SNAKE, timestep=0.0003)


def test_adjacent_spheres_do_not_collide_non_adjacent_do() -> None:
    # Curl the chain at the limits so the tail comes round to meet the body.
    angles = np.zeros((1, 30, SNAKE.n_joints, 2), np.float32)
    angles[..., 0] = SNAKE.joint_limit_rad
    model = build_model(SNAKE, timestep=TIMESTEP)
    segs = simulate_mujoco(angles, SNAKE, timestep=TIMESTEP, record="segments")[0, -1]
    d = np.linalg.norm(segs[:, None] - segs[None], axis=-1)
    far = ~np.eye(SNAKE.n_segments, dtype=bool) & (
        np.abs(np.subtract.outer(np.arange(15), np.arange(15))) >= 2
    )
    assert d[far].min() > 2 * SNAKE.radius_m - 0.01  # soft contacts: mm, not cm, of overlap
    assert d[far].min() < 2 * SNAKE.radius_m + 0.02  # and they do touch: the curl is tight
    assert model.nexclude == SNAKE.n_joints


def test_zero_gait_lies_still() -> None:
    com = simulate_mujoco(zero(SNAKE)[None], SNAKE, timestep=TIMESTEP)
    assert com.shape == (1, SNAKE.n_steps + 1, 3)
    assert np.abs(com[0] - com[0, 0]).max() < 1e-3


def test_sidewinding_moves_and_mirror_mirrors() -> None:
    table = sidewinding(SNAKE, waves=1.5)
    mirrored = table.copy()
    mirrored[..., 0] *= -1
    com = simulate_mujoco(np.stack([table, mirrored]), SNAKE, timestep=TIMESTEP)
    d = com[:, -1, :2] - com[:, 0, :2]
    assert np.linalg.norm(d[0]) > 0.1  # 10 cm in 2 s
    np.testing.assert_allclose(d[1], d[0] * [1, -1], atol=0.02)


def test_comparison_helpers() -> None:
    assert heading_diff(170, -170) == -20
    assert heading_diff(-90, 90) == 180
    assert speed_ranks([0.1, 0.3, 0.2, 0.0]) == [3, 1, 2, 4]
    com = np.array([[0.0, 0.0, 0.05], [0.0, 0.9, 0.05]])
    m = motion(com, 9.0)
    assert m.speed_m_s == pytest.approx(0.1) and m.heading_deg == pytest.approx(90)
    still = Motion(0.0, 0.0, 0.0)
    rows = compare(
        ["a", "b", "c"],
        [Motion(0.1, 90, 0.9), Motion(0.05, 0, 0.45), still],
        [Motion(0.12, 100, 1.08), Motion(0.02, 40, 0.18), still],
    )
    assert rows[0].passed
    assert not rows[1].speed_ok and not rows[1].heading_ok and rows[1].rank_ok
    assert rows[2].passed
    swapped = compare(
        ["a", "b"],
        [Motion(0.1, 0, 0.9), Motion(0.07, 0, 0.63)],
        [Motion(0.075, 0, 0.675), Motion(0.105, 0, 0.945)],
    )
    assert [r.speed_ok and r.heading_ok for r in swapped] == [True, True]
    assert [r.rank_ok for r in swapped] == [False, False]
    # Within the margin the order is not judged.
    close = compare(
        ["a", "b"],
        [Motion(0.1, 0, 0.9), Motion(0.09, 0, 0.81)],
        [Motion(0.09, 0, 0.81), Motion(0.1, 0, 0.9)],
    )
    assert all(r.passed for r in close)


def test_ensemble_rows_compare_the_means_and_show_their_errors() -> None:
    start = [0.0, 0.0, 0.05]
    coms = np.array([[start, [0.9, 0.0, 0.05]], [start, [0.0, 0.9, 0.05]]])
    m, sem = ensemble_motion(coms, 9.0)
    assert m.speed_m_s == pytest.approx(0.1) and m.distance_m == pytest.approx(0.9)
    assert m.heading_deg == pytest.approx(45)  # of the mean displacement
    assert sem == 0.0  # both copies travel 0.9 m
    faster = np.array([[start, [1.8, 0.0, 0.05]], [start, [0.0, 0.9, 0.05]]])
    m2, sem2 = ensemble_motion(faster, 9.0)
    assert m2.speed_m_s == pytest.approx(0.15) and sem2 == pytest.approx(0.05)
    assert ensemble_motion(coms[:1], 9.0)[1] == 0.0
    rows = compare(["a"], [m2], [m], sems=([sem2], [sem]))
    assert rows[0].snakewarp_sem == pytest.approx(0.05) and rows[0].mujoco_sem == 0.0
    table = format_table(rows)
    assert "sw +-" in table and "0.0500" in table
    assert "sw +-" not in format_table(compare(["a"], [m2], [m]))


def test_simulate_mujoco_splits_the_population_over_threads_bit_for_bit() -> None:
    tables = np.stack([sidewinding(SNAKE, waves=w)[:6] for w in (1.0, 1.5, 2.0)])
    one = simulate_mujoco(tables, SNAKE, timestep=TIMESTEP, threads=1)
    np.testing.assert_array_equal(simulate_mujoco(tables, SNAKE, timestep=TIMESTEP, threads=2),
                                  one)
    np.testing.assert_array_equal(simulate_mujoco(tables[1:2], SNAKE, timestep=TIMESTEP,
                                                  threads=4), one[1:2])
    for threads in (0, -1, 1.5):
        with pytest.raises(ValueError, match="threads"):
            simulate_mujoco(tables, SNAKE, timestep=TIMESTEP, threads=threads)


def test_a_replicated_run_is_checked_in_mujoco_over_its_own_perturbations() -> None:
    from snakewarp.config import EvolveConfig
    from snakewarp.evaluate import SnakeEvaluator
    from snakewarp.fitness import fitness
    from snakewarp.mujoco_twin import evaluate_in_mujoco

    cfg = EvolveConfig(snake=SnakeConfig(n_steps=6), fitness_replicas=3)
    phens = ["(sin (+ (* 6 time) segment_id)) ; 0.2", "0.5 ; (sin (* 9 time))"]
    one = evaluate_in_mujoco(phens, cfg)
    ens = evaluate_in_mujoco(phens, cfg, ensemble=True)
    assert "ensemble_fitness" not in one
    np.testing.assert_array_equal(ens["fitness"], one["fitness"])  # replica 0 is the table
    np.testing.assert_array_equal(ens["heading_deg"], one["heading_deg"])
    trials = SnakeEvaluator.from_config(cfg).trials(phens)
    f = fitness(simulate_mujoco(trials, cfg.snake, timestep=1e-4), cfg.snake, cfg.fitness)
    np.testing.assert_allclose(ens["ensemble_fitness"], f.reshape(2, 3).mean(axis=1))
    assert not np.allclose(ens["ensemble_fitness"], ens["fitness"])  # the noise moves them


def test_evolved_gaits_cross_check_reads_every_run_under_a_directory(tmp_path) -> None:
    """``vs_mujoco.py --runs``: every best-of-run under an experiment, with its own robot."""
    from bench.vs_mujoco import evolved_gaits, run
    from snakewarp.config import EvolveConfig, merge
    from snakewarp.runner import run_until_done, start_run

    grammar = (Path(__file__).resolve().parents[2] / "grammars" / "snake.bnf").read_text()
    cfg = merge(EvolveConfig(), {"gp.population_size": 6, "gp.max_generations": 1,
                                 "gp.elitism": 2, "snake.n_steps": 10})
    runs = [start_run(tmp_path / "exp" / "runs" / f"lms-{k}", merge(cfg, {"seed": k}), grammar)
            for k in range(2)]
    run_until_done(runs)
    snake, names, tables = evolved_gaits(tmp_path / "exp")
    assert snake == cfg.snake
    assert names == ["runs/lms-0", "runs/lms-1"]
    assert tables.shape == (2, 10, snake.n_joints, 2)
    rows, _ = run(snake, names, tables, timestep=0.001, spread=False)
    assert [r.gait for r in rows] == names and all(np.isfinite(r.mujoco.speed_m_s) for r in rows)
    with pytest.raises(SystemExit, match="no run directory"):
        evolved_gaits(tmp_path / "exp" / "runs" / "lms-0" / "generations")


def test_rolling_resistance_and_noslip_reach_the_mujoco_model() -> None:
    from snakewarp.mujoco_twin import MujocoSnakeOptions

    free = build_model(SNAKE, timestep=TIMESTEP)
    assert set(free.geom_condim) == {3}
    rolling = build_model(SNAKE.model_copy(update={"rolling_resistance_m": 2e-4}),
                          timestep=TIMESTEP, options=MujocoSnakeOptions(noslip_iterations=5))
    assert set(rolling.geom_condim) == {6}
    np.testing.assert_allclose(rolling.geom_friction[:, 2], 2e-4)
    assert rolling.opt.noslip_iterations == 5 and free.opt.noslip_iterations == 0


def test_self_friction_acts_between_spheres_only() -> None:
    from snakewarp.mujoco_twin import MujocoSnakeOptions

    model = build_model(SNAKE, timestep=TIMESTEP, options=MujocoSnakeOptions(self_friction=0.0))
    floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    sphere = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "sphere3")
    assert model.geom_friction[floor, 0] == pytest.approx(SNAKE.friction_dynamic)
    assert model.geom_friction[sphere, 0] == pytest.approx(1e-5)
    with pytest.raises(ValueError, match="self_friction above friction_dynamic"):
        build_model(SNAKE, timestep=TIMESTEP, options=MujocoSnakeOptions(self_friction=0.9))
    # the robot's own coefficient between its segments, unless the MuJoCo option overrides it
    own = SNAKE.model_copy(update={"self_friction": 0.3})
    for options, expected in ((MujocoSnakeOptions(), 0.3),
                              (MujocoSnakeOptions(self_friction=0.1), 0.1)):
        model = build_model(own, timestep=TIMESTEP, options=options)
        assert model.geom_friction[sphere, 0] == pytest.approx(expected)
        assert model.geom_friction[floor, 0] == pytest.approx(SNAKE.friction_dynamic)


def test_dead_joints_are_limp_in_mujoco() -> None:
    from snakewarp.mujoco_twin import MujocoSnakeOptions

    model = build_model(SNAKE, timestep=TIMESTEP, options=MujocoSnakeOptions(dead_joints=(0, 5)))
    kp = model.actuator_gainprm[:, 0].reshape(SNAKE.n_joints, 2)
    assert (kp[[0, 5]] == 0).all() and (kp[[1, 2, 3, 4]] > 0).all()
    # a fully dead snake driven by a sidewinding table does not travel
    dead = MujocoSnakeOptions(dead_joints=tuple(range(SNAKE.n_joints)))
    com = simulate_mujoco(sidewinding(SNAKE)[None], SNAKE, timestep=TIMESTEP, options=dead)
    assert np.linalg.norm(com[0, -1, :2] - com[0, 0, :2]) < 0.01


def test_vs_mujoco_set_changes_the_robot_of_both_engines(tmp_path, capsys) -> None:
    """``vs_mujoco.py --set snake.FIELD=VALUE``: the robot both engines get (the JSON's snake,
    the tables' length), named in the header; a field SnakeConfig lacks is named."""
    import json

    from bench.vs_mujoco import main

    out = tmp_path / "rows.json"
    assert main(["--gaits", "zero", "--no-spread", "--no-poses", "--timestep", "0.001",
                 "--set", "snake.n_steps=4", "--set", "snake.max_torque_nm=3",
                 "--json", str(out)]) == 0
    assert "snake.n_steps=4; snake.max_torque_nm=3" in capsys.readouterr().out
    snake = json.loads(out.read_text())["snake"]
    assert (snake["n_steps"], snake["max_torque_nm"]) == (4, 3.0)
    with pytest.raises(SystemExit) as e:
        main(["--gaits", "zero", "--set", "snake.nope=1"])
    assert e.value.code == 2 and "snake.nope" in capsys.readouterr().err
