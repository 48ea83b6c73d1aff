"""snakewarp: the paper's sphere-chain Snakebot simulated in NVIDIA Warp, evolved with lpcsg.

Public API: :class:`SnakeConfig` (the robot), :class:`Scene` (static boxes), :func:`simulate`
(a population of angle tables -> :class:`Rollout`), :class:`EvolveConfig` (one run's settings).
"""

from snakewarp.config import EvolveConfig
from snakewarp.physics import Rollout, simulate
from snakewarp.scene import SCENES, Scene
from snakewarp.snake import SnakeConfig

__all__ = ["SCENES", "EvolveConfig", "Rollout", "Scene", "SnakeConfig", "simulate"]
