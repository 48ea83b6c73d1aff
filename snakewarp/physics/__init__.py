"""The Snakebot's physics: substepped XPBD rigid spheres as one Warp kernel (see README.md)."""

import warp as wp

wp.config.log_level = wp.LOG_WARNING  # the start-up banner is noise in a CLI; warnings show

from snakewarp.physics._simulate import (  # noqa: E402
    Rollout,
    check_device,
    physics_fingerprint,
    simulate,
)

__all__ = ["Rollout", "check_device", "physics_fingerprint", "simulate"]
