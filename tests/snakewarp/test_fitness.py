import numpy as np
import pytest

from snakewarp.fitness import fitness
from snakewarp.snake import SnakeConfig


def _track(dx, dy):
    com = np.zeros((1, 5, 3))
    com[0, -1, :2] = dx, dy
    return com


def test_twice_body_length_scores_100():
    s = SnakeConfig()
    L = s.body_length_m
    assert fitness(_track(0, 2 * L), s, "any")[0] == pytest.approx(100)
    assert fitness(_track(-2 * L, 0), s, "tunnel")[0] == pytest.approx(100)
    assert fitness(_track(-2 * L, 0), s, "forward")[0] == pytest.approx(-100)
    assert fitness(_track(0, 2 * L), s, "forward")[0] == pytest.approx(0)


def test_nan_scores_zero_and_unknown_kind_lists_valid():
    s = SnakeConfig()
    assert fitness(_track(np.nan, 0), s)[0] == 0
    with pytest.raises(ValueError, match="any, forward, tunnel"):
        fitness(_track(0, 0), s, "up")


def test_implausible_trials_score_zero():
    from snakewarp.evaluate import MAX_PLAUSIBLE_SPEED_M_S, plausible
    from snakewarp.physics import Rollout

    com = np.zeros((3, 4, 3))
    com[2, 1, 0] = np.nan
    speed = np.array([1.0, MAX_PLAUSIBLE_SPEED_M_S * 2, 1.0], dtype=np.float32)
    r = Rollout(com, None, np.zeros((3, 4)), np.zeros(3), np.zeros(3), speed)
    assert plausible(r).tolist() == [True, False, False]
