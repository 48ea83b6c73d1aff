"""Partial damage (paper Section 4.3): joints whose two actuators are dead, the joint limp."""

from __future__ import annotations

__all__ = ["evenly_spread"]


def evenly_spread(n_dead: int, n_joints: int) -> tuple[int, ...]:
    """``n_dead`` distinct joint indices (0 = next to the head) spread evenly along the body.

    Joint ``k`` of ``n_dead`` sits at the centre of the k-th of ``n_dead`` equal stretches of the
    chain, so 1 dead joint is the middle one and 8 of 14 alternate with healthy ones.
    """
    if not 0 <= n_dead <= n_joints:
        raise ValueError(f"evenly_spread: n_dead must be in 0..{n_joints}, got {n_dead}")
    # stretches are >= 1 joint long, so the floored centres are distinct
    return tuple(int((k + 0.5) * n_joints / n_dead) for k in range(n_dead))
