"""Static scenes: the ground plane z = 0 plus axis-aligned boxes (paper Sections 4.1-4.2).

Sizes scale with the snake: ``D`` is the body cross-section (one sphere diameter) and ``L`` the
body length. The snake starts straight along x with its centre of mass at the origin, so every
obstacle scene keeps a clear patch of radius > L/2 around the origin and puts its obstacles on
rings around it: the snake meets them whichever direction it travels (fitness 100 means 2 L).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from snakewarp.snake import SnakeConfig

__all__ = ["SCENES", "Scene"]

SCENES: tuple[str, ...] = ("flat", "tunnel", "challenging", "pile", "pen")


def _box(x0: float, x1: float, y0: float, y1: float, z0: float, z1: float) -> np.ndarray:
    return np.array([[x0, y0, z0], [x1, y1, z1]], dtype=np.float64)


def _square_ring(inner: float, outer: float, z0: float, z1: float) -> list[np.ndarray]:
    """Four non-overlapping boxes forming a square ring of half-sides inner..outer."""
    return [
        _box(inner, outer, -outer, outer, z0, z1),
        _box(-outer, -inner, -outer, outer, z0, z1),
        _box(-inner, inner, inner, outer, z0, z1),
        _box(-inner, inner, -outer, -inner, z0, z1),
    ]


def _scatter(
    rng: np.random.Generator,
    n: int,
    snake: SnakeConfig,
    size: tuple[float, float],
    height: tuple[float, float],
) -> list[np.ndarray]:
    """n boxes standing on the ground at uniform positions in the annulus 0.6-1.2 L around the
    start; for a snake too short for that to clear its starting pose (under ~11 spheres with the
    pile's boxes), the annulus starts where the largest box clears it and is 0.6 L wide."""
    length = snake.body_length_m
    clear = np.hypot(0.5 * length, snake.radius_m) + size[1] / np.sqrt(2.0)
    r_in = max(0.6 * length, 1.01 * clear)
    r_out = max(1.2 * length, r_in + 0.6 * length)
    out = []
    for _ in range(n):
        r = np.sqrt(rng.uniform(r_in**2, r_out**2))
        t = rng.uniform(0.0, 2.0 * np.pi)
        cx, cy = r * np.cos(t), r * np.sin(t)
        sx, sy = rng.uniform(*size, 2)
        hz = rng.uniform(*height)
        out.append(_box(cx - sx / 2, cx + sx / 2, cy - sy / 2, cy + sy / 2, 0.0, hz))
    return out


@dataclass(frozen=True)
class Scene:
    """A named static scene. boxes: float32 [n_boxes, 2, 3], (min corner, max corner) in metres."""

    name: str
    boxes: np.ndarray = field(default_factory=lambda: np.zeros((0, 2, 3), np.float32))

    def __post_init__(self) -> None:
        b = np.asarray(self.boxes, dtype=np.float32).reshape(-1, 2, 3)
        if np.any(b[:, 1] < b[:, 0]):
            raise ValueError(f"Scene {self.name!r}: a box has max corner below min corner")
        b.setflags(write=False)
        object.__setattr__(self, "boxes", b)

    def start_overlap(self, snake: SnakeConfig, drop_height_m: float = 0.0
                      ) -> tuple[int, int, float] | None:
        """The deepest overlap of a box with the snake's starting pose
        (``SnakeConfig.start_centres_m``): (box index, segment, depth in m), or None where every
        box clears it (touching is clear; 1 um of slack for float32 corners)."""
        if not len(self.boxes):
            return None
        c = snake.start_centres_m(drop_height_m)[:, None]  # [segments, 1, 3]
        lo, hi = self.boxes[None, :, 0].astype(float), self.boxes[None, :, 1].astype(float)
        gap = np.linalg.norm(c - np.clip(c, lo, hi), axis=-1)  # [segments, boxes], 0 inside
        inside = np.minimum(c - lo, hi - c).min(axis=-1)  # distance to the nearest face inside
        depth = snake.radius_m - np.where(gap > 0.0, gap, -inside)
        seg, box = np.unravel_index(np.argmax(depth), depth.shape)
        return (int(box), int(seg), float(depth[seg, box])) if depth[seg, box] > 1e-6 else None

    def check_start(self, snake: SnakeConfig, drop_height_m: float = 0.0,
                    box_name: str = "box {}") -> None:
        """ValueError naming the box (``box_name`` formatted with its index) that overlaps the
        snake's starting pose, its corners, the segment and the depth: a snake started inside
        an obstacle is flung out of it (tens of m/s), so no trial of it means anything."""
        hit = self.start_overlap(snake, drop_height_m)
        if hit is None:
            return
        box, seg, depth = hit
        lo, hi = (", ".join(f"{v:g}" for v in corner) for corner in self.boxes[box])
        raise ValueError(
            f"scene {self.name!r}: {box_name.format(box)} (min ({lo}), max ({hi})) overlaps "
            f"segment {seg} of the snake's starting pose by {depth * 1e3:.1f} mm; the snake "
            f"starts straight along +x, {snake.n_segments} spheres of radius {snake.radius_m:g} m "
            f"centred on the origin (x from {-0.5 * snake.body_length_m:g} to "
            f"{0.5 * snake.body_length_m:g} m), resting on the ground: move the box or change the "
            f"snake")

    @classmethod
    def flat(cls) -> Scene:
        """The unconstrained environment: ground plane only."""
        return cls("flat")

    @classmethod
    def tunnel(cls, snake: SnakeConfig) -> Scene:
        """A narrow corridor along the initial body axis (x): walls one diameter high and thick,
        a gap of 1.2 diameters, 8 body lengths long, open at both ends (Fig. 7)."""
        d, length = 2 * snake.radius_m, snake.body_length_m
        half_gap, x = 0.6 * d, 4.0 * length
        return cls(
            "tunnel",
            np.stack(
                [
                    _box(-x, x, half_gap, half_gap + d, 0.0, d),
                    _box(-x, x, -half_gap - d, -half_gap, 0.0, d),
                ]
            ),
        )

    @classmethod
    def challenging(cls, snake: SnakeConfig, seed: int = 0) -> Scene:
        """Section 4.2: 40 small boxes scattered from ``seed`` on a ring 0.6-1.2 L from the start
        (``_scatter``: further out for short snakes),
        then a square wall 0.5 D high (inner half-side 1.3 L), then a flight of 3 stairs, each
        0.33 D high and 0.15 L deep, rising outwards from half-side 1.45 L to a plateau at 3 L."""
        d, length = 2 * snake.radius_m, snake.body_length_m
        rng = np.random.default_rng(seed)
        boxes = _scatter(rng, 40, snake, (0.3 * d, 0.8 * d), (0.2 * d, 0.5 * d))
        boxes += _square_ring(1.3 * length, 1.3 * length + d, 0.0, 0.5 * d)
        for k in range(3):
            boxes += _square_ring((1.45 + 0.15 * k) * length, 3.0 * length, 0.0, (k + 1) * 0.33 * d)
        return cls("challenging", np.stack(boxes))

    @classmethod
    def pile(cls, snake: SnakeConfig, seed: int = 0) -> Scene:
        """Fig. 11: a pile of boxes around the start: 90 boxes 0.5-1.5 D wide and 0.3-1.2 D high
        on a ring 0.6-1.2 L out (``_scatter``: further out for short snakes), and 30 more stacked
        on top of randomly chosen ones."""
        d = 2 * snake.radius_m
        rng = np.random.default_rng(seed)
        base = _scatter(rng, 90, snake, (0.5 * d, 1.5 * d), (0.3 * d, 1.2 * d))
        top = []
        for k in rng.integers(0, len(base), 30):
            lo, hi = base[k]
            sx, sy = rng.uniform(0.5 * d, 1.0 * d, 2)
            cx, cy = rng.uniform(lo[0], hi[0]), rng.uniform(lo[1], hi[1])
            top.append(
                _box(
                    cx - sx / 2,
                    cx + sx / 2,
                    cy - sy / 2,
                    cy + sy / 2,
                    hi[2],
                    hi[2] + rng.uniform(0.3 * d, 0.8 * d),
                )
            )
        return cls("pile", np.stack(base + top))

    @classmethod
    def pen(cls, snake: SnakeConfig) -> Scene:
        """Fig. 13: a square pen of walls one diameter high and thick, inner half-side 0.7 L."""
        d, length = 2 * snake.radius_m, snake.body_length_m
        return cls("pen", np.stack(_square_ring(0.7 * length, 0.7 * length + d, 0.0, d)))

    @classmethod
    def clutter(cls, snake: SnakeConfig, seed: int = 0, n: int = 40) -> Scene:
        """A test scene, not one of the paper's: n boxes 0.5-2 D wide and 0.2-1.5 D high within
        0.4 m of the snake's starting pose and clear of it, a third of them stacked on an
        earlier one (overhangs, edges, corners and gaps narrower than a sphere), drawn from
        ``seed``: obstacles the snake meets from the first step, which the paper's scenes keep
        0.6 L away (``bench/robustness.py --scene clutter``, ``bench/adversary.py``)."""
        rng = np.random.default_rng(seed)
        d, half = 2 * snake.radius_m, 0.5 * snake.body_length_m
        boxes: list[np.ndarray] = []
        while len(boxes) < n:
            size = np.append(rng.uniform(0.5 * d, 2.0 * d, 2), rng.uniform(0.2 * d, 1.5 * d))
            centre = np.array([rng.uniform(-half - 0.4, half + 0.4), rng.uniform(-0.4, 0.4)])
            lo = np.append(centre - size[:2] / 2, 0.0)
            if boxes and rng.random() < 1 / 3:
                lo[2] = boxes[rng.integers(len(boxes))][1, 2]
            box = np.stack([lo, lo + size])
            if cls("clutter", box[None]).start_overlap(snake) is None:
                boxes.append(box)
        return cls("clutter", np.array(boxes, np.float32))

    @classmethod
    def by_name(cls, name: str, snake: SnakeConfig | None = None, seed: int = 0) -> Scene:
        """The scene called ``name`` (one of SCENES) for ``snake``; ``seed`` places random boxes."""
        snake = SnakeConfig() if snake is None else snake
        if name == "flat":
            return cls.flat()
        if name == "tunnel":
            return cls.tunnel(snake)
        if name == "challenging":
            return cls.challenging(snake, seed)
        if name == "pile":
            return cls.pile(snake, seed)
        if name == "pen":
            return cls.pen(snake)
        raise ValueError(f"unknown scene {name!r}; valid scenes: {', '.join(SCENES)}")
