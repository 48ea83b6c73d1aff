"""Overflowing expressions and angle tables at, beyond and outside the joint limits: the
controller's tables stay finite within +-joint_limit_rad and the simulator outputs no NaN."""

from __future__ import annotations

import numpy as np
import pytest
from hardkit import (
    DEADLINE_MS,
    FUZZ_EXAMPLES,
    check_angles,
    check_rollout,
    expressions,
    extreme_tables,
    overflowing_phenotypes,
    snake_grammar,
)
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import lpcsg
from snakewarp import Scene, SnakeConfig, simulate
from snakewarp.controller import angle_table

G = snake_grammar()
SNAKE = SnakeConfig(n_steps=20)
LIM = SNAKE.joint_limit_rad
CFG = lpcsg.GPConfig()
FUZZ = settings(max_examples=FUZZ_EXAMPLES, deadline=DEADLINE_MS, database=None,
                suppress_health_check=[HealthCheck.too_slow])


@FUZZ
@given(st.integers(0, 2**32 - 1), st.sampled_from(["full", "grow"]),
       st.integers(CFG.init_min_depth, CFG.max_depth))
def test_grammar_phenotypes_up_to_the_depth_and_size_limits(seed, method, max_depth):
    tree = lpcsg.generate(G, np.random.default_rng(seed), max_depth, method=method,
                          max_size=CFG.max_size)
    check_angles(angle_table([lpcsg.phenotype(tree)], SNAKE), LIM)


@FUZZ
@given(expressions, expressions)
def test_random_expressions_with_extreme_constants(h, v):
    check_angles(angle_table([f"{h} ; {v}"], SNAKE), LIM)


def test_hand_made_overflows():
    phenotypes = overflowing_phenotypes()
    table = angle_table(phenotypes, SNAKE)
    check_angles(table, LIM)
    # -(sqr^12 (+ 2.0 time)) overflows to -inf: the table holds the negative limit
    assert np.all(table[4, :, :, 1] == np.float32(-LIM))
    # protected division by zero is 1, clamped to the limit
    assert np.all(table[1, :, :, 0] == np.float32(min(1.0, LIM)))
    # inf - inf is NaN, which the controller turns into 0
    assert np.all(table[2, 5:, :, 0] == 0)


def test_a_whole_population_of_extremes_simulates_without_nan():
    phenotypes = overflowing_phenotypes()
    phenotypes = (phenotypes * 2)[:12]
    r = simulate(angle_table(phenotypes, SNAKE), snake=SNAKE)
    check_rollout(r)


TABLES = extreme_tables(1, SNAKE.n_steps, SNAKE.n_joints, LIM)


def _population():
    """One snake per extreme table: a population of 12."""
    return np.concatenate(list(TABLES.values()), axis=0)


@pytest.mark.parametrize("scene", ["flat", "tunnel", "challenging", "pile", "pen"])
def test_extreme_tables_in_every_scene(scene):
    angles = _population()
    assert angles.shape[0] == 12
    r = simulate(angles, snake=SNAKE, scene=Scene.by_name(scene, SNAKE, 0),
                 record="segments" if scene == "pile" else "com")
    check_rollout(r)


def test_extreme_tables_with_dead_joints():
    r = simulate(_population(), snake=SNAKE, dead_joints=(0, 6, SNAKE.n_joints - 1))
    check_rollout(r)


@settings(max_examples=max(4, FUZZ_EXAMPLES // 30), deadline=None, database=None)
@given(st.lists(st.sampled_from([np.nan, np.inf, -np.inf, LIM, -LIM, 0.0, 1e30, -1e30,
                                 np.finfo(np.float32).max, 2 * LIM]),
                min_size=1, max_size=8), st.integers(0, 2**32 - 1))
def test_random_mixtures_of_extreme_values(values, seed):
    rng = np.random.default_rng(seed)
    angles = rng.choice(np.array(values, dtype=np.float32), (12, SNAKE.n_steps,
                                                              SNAKE.n_joints, 2))
    check_rollout(simulate(angles, snake=SNAKE))
