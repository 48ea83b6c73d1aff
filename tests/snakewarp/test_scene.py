"""Scenes: names, shapes, seeds, and obstacles placed where the snake must meet them."""

from __future__ import annotations

import numpy as np
import pytest

from snakewarp.scene import SCENES, Scene
from snakewarp.snake import SnakeConfig

SNAKE = SnakeConfig()
D = 2 * SNAKE.radius_m
L = SNAKE.body_length_m


def _ray_hits(boxes: np.ndarray, angle: float, r_max: float, width: float = 0.0) -> bool:
    """Does a ground-level strip `width` wide, from the origin towards `angle`, meet a box
    within r_max? (A snake one diameter wide cannot thread a gap narrower than that.)"""
    u = np.array([np.cos(angle), np.sin(angle)])
    n = np.array([-u[1], u[0]])
    for off in np.linspace(-width / 2, width / 2, 5):
        for r in np.linspace(0.0, r_max, 400):
            p = r * u + off * n
            if np.any(np.all((boxes[:, 0, :2] <= p) & (p <= boxes[:, 1, :2]), axis=1)):
                return True
    return False


@pytest.mark.parametrize("name", SCENES)
def test_every_named_scene_builds_valid_boxes(name):
    scene = Scene.by_name(name, SNAKE, seed=3)
    assert scene.name == name
    b = scene.boxes
    assert b.ndim == 3 and b.shape[1:] == (2, 3) and b.dtype == np.float32
    assert np.all(b[:, 1] >= b[:, 0])
    assert np.all(b[:, 0, 2] >= 0.0)  # nothing below the ground
    # the initial straight pose (|x| <= L/2, on the ground) is clear of every box
    seg = SNAKE.start_centres_m()
    if len(b):
        closest = np.clip(seg[:, None], b[None, :, 0], b[None, :, 1])
        assert np.linalg.norm(seg[:, None] - closest, axis=-1).min() > SNAKE.radius_m
    assert scene.start_overlap(SNAKE) is None


@pytest.mark.parametrize("name", SCENES)
def test_every_named_scene_clears_the_start_of_any_snake(name):
    """The scenes scale with the snake; the random rings move out for short snakes (under ~11
    spheres the pile's largest boxes would reach the starting pose)."""
    for n in (2, 3, 5, 8, 11, 15, 40, 64):
        for r in (0.01, 0.05, 0.3):
            snake = SnakeConfig(n_segments=n, radius_m=r)
            for seed in range(3):
                assert Scene.by_name(name, snake, seed).start_overlap(snake) is None, (n, r, seed)


def test_start_centres_are_where_the_physics_starts_the_snake():
    from snakewarp.physics import simulate

    snake = SnakeConfig(n_segments=6, n_steps=1)
    r = simulate(np.zeros((1, 1, 5, 2), np.float32), snake, record="segments",
                 drop_height_m=0.2)
    assert r.segments[0, 0] == pytest.approx(snake.start_centres_m(0.2), abs=1e-6)
    assert snake.start_centres_m()[0, 0] > 0  # the head at +x


@pytest.mark.parametrize(
    ("box", "segment", "depth"),
    [
        ([[-0.1, -0.2, 0.0], [0.1, 0.2, 0.3]], 7, 0.10),  # through the middle: centre inside
        ([[0.5, -0.2, 0.02], [0.9, 0.2, 0.3]], 0, 0.08),  # over the head
        ([[-1.0, -0.01, 0.0], [1.0, 0.01, 0.02]], 0, 0.02),  # a slab under every sphere
        ([[0.7499, -1.0, 0.0], [1.0, 1.0, 1.0]], 0, 1e-4),  # 0.1 mm into the head
    ],
    ids=["middle", "head", "slab", "a-tenth-of-a-mm"],
)
def test_a_box_in_the_starting_pose_is_named(box, segment, depth):
    scene = Scene("mine", np.array([box], np.float32))
    hit = scene.start_overlap(SNAKE)
    assert hit is not None and hit[:2] == (0, segment)
    assert hit[2] == pytest.approx(depth, abs=2e-6)
    with pytest.raises(ValueError, match=rf"scene 'mine': box 0 \(min .*\) overlaps segment "
                                         rf"{segment} of the snake's starting pose by"):
        scene.check_start(SNAKE)


def test_a_box_touching_the_start_or_below_a_dropped_snake_is_clear():
    head = SNAKE.start_centres_m()[0, 0] + SNAKE.radius_m
    touching = Scene("t", np.array([[[head, -1.0, 0.0], [head + 1.0, 1.0, 1.0]]], np.float32))
    assert touching.start_overlap(SNAKE) is None
    slab = Scene("s", np.array([[[-1.0, -1.0, 0.0], [1.0, 1.0, 0.05]]], np.float32))
    assert slab.start_overlap(SNAKE) is not None
    assert slab.start_overlap(SNAKE, drop_height_m=0.05) is None  # dropped onto it


def test_simulate_refuses_a_start_inside_a_box():
    """Started inside a box the chain was flung out at 112 m/s with 1,375 J; now it is named."""
    from snakewarp.physics import simulate

    scene = Scene("mine", np.array([[[-0.1, -0.2, 0.0], [0.1, 0.2, 0.3]]], np.float32))
    with pytest.raises(ValueError, match="box 0 .* overlaps segment 7 .* by 100.0 mm"):
        simulate(np.zeros((1, 2, 14, 2), np.float32), SNAKE, scene=scene)


def test_unknown_scene_lists_the_valid_ones():
    with pytest.raises(ValueError, match="flat, tunnel, challenging, pile, pen"):
        Scene.by_name("moon", SNAKE, 0)


def test_random_scenes_depend_on_the_seed_only():
    for name in ("challenging", "pile"):
        a = Scene.by_name(name, SNAKE, 7).boxes
        assert np.array_equal(a, Scene.by_name(name, SNAKE, 7).boxes)
        assert not np.array_equal(a, Scene.by_name(name, SNAKE, 8).boxes)


def test_challenging_scene_matches_section_4_2():
    b = Scene.challenging(SNAKE, 0).boxes
    heights = np.round((b[:, 1, 2] - b[:, 0, 2]) / D, 2)
    assert len(b) == 40 + 4 + 12  # small boxes, a square wall, 3 square stair rings
    assert np.sum(heights == 0.5) == 4  # the wall, 0.5 diameters high
    assert set(np.round(heights[-12:] / 0.33, 2)) == {1.0, 2.0, 3.0}  # stairs of 0.33 D each
    for angle in np.linspace(0, 2 * np.pi, 16, endpoint=False):
        assert _ray_hits(b, angle, 2 * L)  # in the way whichever direction the snake goes


def test_pen_walls_are_one_diameter_high_all_round():
    b = Scene.pen(SNAKE).boxes
    np.testing.assert_allclose(b[:, 1, 2], D, rtol=1e-6)
    for angle in np.linspace(0, 2 * np.pi, 16, endpoint=False):
        assert _ray_hits(b, angle, L)


def test_tunnel_is_a_narrow_corridor_along_x():
    b = Scene.tunnel(SNAKE).boxes
    gap = b[0, 0, 1] - b[1, 1, 1]
    assert D < gap < 1.5 * D
    np.testing.assert_allclose(b[:, 1, 2], D, rtol=1e-6)
    assert np.all(b[:, 0, 0] < -2 * L) and np.all(b[:, 1, 0] > 2 * L)


def test_pile_surrounds_the_start():
    b = Scene.pile(SNAKE, 0).boxes
    assert len(b) == 120 and b[:, 1, 2].max() > D  # stacked above one diameter
    hits = [_ray_hits(b, a, 2 * L, width=D) for a in np.linspace(0, 2 * np.pi, 16, endpoint=False)]
    assert sum(hits) >= 14  # rubble: the odd gap a diameter wide may remain
