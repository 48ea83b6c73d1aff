"""The Snakebot's physics: substepped XPBD rigid spheres as one Warp kernel (see README.md)."""

from snakewarp.physics._simulate import Rollout, simulate

__all__ = ["Rollout", "simulate"]
