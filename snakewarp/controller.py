"""Genotype phenotypes -> tables of desired joint angles (the physics never sees a tree).

A snake phenotype is two prefix S-expressions joined by ``" ; "``: the horizontal and the vertical
actuator's desired angle as functions of ``time`` (seconds since the trial's start, sampled at
each control step) and ``segment_id`` (joint index, 0 at the head).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numpy as np

from lpcsg.expr import Expression
from snakewarp.snake import SnakeConfig


class ControllerError(ValueError):
    """A phenotype that is not two expressions separated by ';'."""


@lru_cache(maxsize=8192)
def _expressions(phenotype: str) -> tuple[Expression, Expression]:
    parts = phenotype.split(";")
    if len(parts) != 2:
        raise ControllerError(
            f"a snake phenotype needs 2 expressions separated by ';', got {len(parts)}: "
            f"{phenotype[:80]!r}"
        )
    return Expression.parse(parts[0].strip()), Expression.parse(parts[1].strip())


def joint_angles(phenotype: str, snake: SnakeConfig) -> np.ndarray:
    """Desired angles float32 [steps, joints, 2] (rad) of one phenotype, clamped to the limits.

    NaN becomes 0 and +-inf the limit, so any expression yields a safe table.
    """
    time_s = (np.arange(snake.n_steps, dtype=np.float64) * snake.dt_control_s)[:, None]
    segment_id = np.arange(snake.n_joints, dtype=np.float64)[None, :]
    env = {"time": time_s, "segment_id": segment_id}
    lim = snake.joint_limit_rad
    out = np.empty((snake.n_steps, snake.n_joints, 2), dtype=np.float32)
    with np.errstate(all="ignore"):
        for axis, expr in enumerate(_expressions(phenotype)):
            value = np.broadcast_to(np.asarray(expr.evaluate(env), dtype=np.float64),
                                    (snake.n_steps, snake.n_joints))
            out[..., axis] = np.clip(np.nan_to_num(value, nan=0.0, posinf=lim, neginf=-lim),
                                     -lim, lim)
    return out


def angle_table(phenotypes: Sequence[str], snake: SnakeConfig) -> np.ndarray:
    """Desired angles float32 [pop, steps, joints, 2] (rad) for a population of phenotypes."""
    table = np.empty((len(phenotypes), snake.n_steps, snake.n_joints, 2), dtype=np.float32)
    for i, phenotype in enumerate(phenotypes):
        table[i] = joint_angles(phenotype, snake)
    return table
