"""Batch fitness of genotypes: phenotypes -> angle table -> one simulator launch -> fitness."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from snakewarp.controller import angle_table
from snakewarp.damage import evenly_spread
from snakewarp.fitness import fitness
from snakewarp.physics import Rollout, simulate
from snakewarp.scene import Scene
from snakewarp.snake import SnakeConfig


class SnakeEvaluator:
    """Evaluates whole populations of snake phenotypes in one ``simulate`` call."""

    def __init__(self, snake: SnakeConfig, scene: str = "flat", scene_seed: int = 0,
                 fitness_kind: str = "any", damage: int = 0, device: str = "cpu"):
        self.snake = snake
        self.scene = Scene.by_name(scene, snake, scene_seed)
        self.fitness_kind = fitness_kind
        self.dead_joints = evenly_spread(damage, snake.n_joints) if damage else ()
        self.device = device

    def rollout(self, phenotypes: Sequence[str], record: str = "com") -> Rollout:
        """Simulate the trial of every phenotype; see ``snakewarp.simulate``."""
        angles = angle_table(phenotypes, self.snake)
        return simulate(angles, snake=self.snake, scene=self.scene, device=self.device,
                        record=record, dead_joints=self.dead_joints)

    def __call__(self, phenotypes: Sequence[str]) -> np.ndarray:
        """Fitness float64 [len(phenotypes)]; 100 = twice the body length in the trial."""
        if len(phenotypes) == 0:
            return np.zeros(0)
        return fitness(self.rollout(phenotypes).com, self.snake, self.fitness_kind)
