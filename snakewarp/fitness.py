"""Fitness of a trial (paper Section 2.2.4): velocity of the centre of mass over the trial, scaled
so that 100 means a displacement of twice the body length during the trial; and what is
reported beside it: the heading, and how much of the trial the snake touches itself."""

from __future__ import annotations

import numpy as np

from snakewarp.snake import SnakeConfig

#: Fitness variants: ``any`` horizontal displacement in any direction; ``forward`` signed
#: displacement along the initial head direction (+x; moving backwards scores below zero);
#: ``tunnel`` displacement along the tunnel's axis (x), either way.
FITNESS_KINDS = ("any", "forward", "tunnel")


def displacement(com: np.ndarray, kind: str = "any") -> np.ndarray:
    """Distance [pop] in metres credited by ``kind`` for centre-of-mass tracks ``com`` [pop, T, 3]."""
    if kind not in FITNESS_KINDS:
        raise ValueError(f"unknown fitness {kind!r}; valid: {', '.join(FITNESS_KINDS)}")
    d = np.asarray(com, dtype=np.float64)[:, -1, :2] - np.asarray(com, dtype=np.float64)[:, 0, :2]
    if kind == "any":
        return np.hypot(d[:, 0], d[:, 1])
    if kind == "forward":
        return d[:, 0]
    return np.abs(d[:, 0])


def fitness(com: np.ndarray, snake: SnakeConfig, kind: str = "any") -> np.ndarray:
    """Fitness [pop]: 100 * displacement / (2 * body length); NaN tracks score 0."""
    f = 100.0 * displacement(com, kind) / (2.0 * snake.body_length_m)
    return np.nan_to_num(f, nan=0.0, posinf=0.0, neginf=0.0)


def heading_deg(com: np.ndarray) -> np.ndarray:
    """Direction [pop] of the final horizontal displacement of tracks ``com`` [pop, T, 3], in
    degrees from +x (counterclockwise seen from above)."""
    d = np.asarray(com, dtype=np.float64)[:, -1, :2] - np.asarray(com, dtype=np.float64)[:, 0, :2]
    return np.degrees(np.arctan2(d[:, 1], d[:, 0]))


#: two spheres touch when their centres are closer than a diameter times 1 + this (the
#: push-out leaves touching spheres a diameter apart, up to rounding)
TOUCH_SLACK = 0.02


def self_contact_share(segments: np.ndarray, radius_m: float) -> np.ndarray:
    """Share [pop] of the samples of ``segments`` [pop, T, n_segments, 3] (m) at which some two
    segments that are not neighbours touch (three or more apart: two apart cannot touch within
    the joint limits). Evolved gaits that lean on such contacts are the least trustworthy
    (physics README, "Self-contact friction creeps at the default step")."""
    x = np.asarray(segments, dtype=np.float64)
    i, k = np.triu_indices(x.shape[2], 3)
    dist = np.linalg.norm(x[:, :, i] - x[:, :, k], axis=-1)  # [pop, T, pairs]
    return (dist < 2.0 * radius_m * (1.0 + TOUCH_SLACK)).any(axis=2).mean(axis=1)
