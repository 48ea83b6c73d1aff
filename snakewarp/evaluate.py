"""Batch fitness of genotypes: phenotypes -> angle table -> one simulator launch -> fitness."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from snakewarp.controller import angle_table
from snakewarp.damage import evenly_spread
from snakewarp.fitness import fitness
from snakewarp.physics import Rollout, simulate
from snakewarp.scene import Scene
from snakewarp.snake import SnakeConfig

if TYPE_CHECKING:
    from snakewarp.config import EvolveConfig


#: No sphere of the default robot legitimately moves this fast (the physics tests see at most
#: ~5 m/s under bang-bang tables); a trial that does was driven into numerical instability and
#: scores 0, so that evolution cannot exploit the solver.
MAX_PLAUSIBLE_SPEED_M_S = 20.0


def plausible(rollout: Rollout) -> np.ndarray:
    """bool [pop]: trials whose track is finite and whose spheres stayed below the speed bound."""
    finite = np.isfinite(rollout.com).all(axis=(1, 2))
    return finite & (np.nan_to_num(rollout.max_speed_m_s, nan=np.inf) <= MAX_PLAUSIBLE_SPEED_M_S)


class SnakeEvaluator:
    """Evaluates whole populations of snake phenotypes in one ``simulate`` call."""

    def __init__(self, snake: SnakeConfig, scene: str = "flat", scene_seed: int = 0,
                 fitness_kind: str = "any", damage: int = 0, device: str = "cpu"):
        self.snake = snake
        self.scene = Scene.by_name(scene, snake, scene_seed)
        self.fitness_kind = fitness_kind
        self.dead_joints = evenly_spread(damage, snake.n_joints) if damage else ()
        self.device = device
        #: trials scored 0 because the simulation became implausible (see ``plausible``)
        self.implausible = 0

    @classmethod
    def from_config(cls, cfg: EvolveConfig) -> SnakeEvaluator:
        """The evaluator of a run's settings (robot, scene, fitness, damage, device)."""
        return cls(cfg.snake, cfg.scene, cfg.scene_seed, cfg.fitness, cfg.damage, cfg.device)

    def rollout(self, phenotypes: Sequence[str], record: str = "com") -> Rollout:
        """Simulate the trial of every phenotype; see ``snakewarp.simulate``."""
        angles = angle_table(phenotypes, self.snake)
        return simulate(angles, snake=self.snake, scene=self.scene, device=self.device,
                        record=record, dead_joints=self.dead_joints)

    def __call__(self, phenotypes: Sequence[str]) -> np.ndarray:
        """Fitness float64 [len(phenotypes)]; 100 = twice the body length in the trial."""
        if len(phenotypes) == 0:
            return np.zeros(0)
        return self.score(self.rollout(phenotypes))

    def score(self, roll: Rollout) -> np.ndarray:
        """Fitness float64 [pop] of simulated trials; implausible ones score 0."""
        ok = plausible(roll)
        self.implausible += int((~ok).sum())
        return np.where(ok, fitness(roll.com, self.snake, self.fitness_kind), 0.0)
