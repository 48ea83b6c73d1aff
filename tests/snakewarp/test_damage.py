"""Damage helper: the paper's evenly spread dead joints (Section 4.3)."""

from __future__ import annotations

import pytest

from snakewarp.damage import evenly_spread


@pytest.mark.parametrize("n_dead", [0, 1, 2, 4, 8, 14])
def test_evenly_spread_gives_distinct_joints_in_range(n_dead):
    dead = evenly_spread(n_dead, 14)
    assert len(dead) == n_dead == len(set(dead))
    assert all(0 <= j < 14 for j in dead)
    assert list(dead) == sorted(dead)


def test_evenly_spread_is_even():
    assert evenly_spread(1, 14) == (7,)
    assert evenly_spread(2, 14) == (3, 10)
    gaps = [b - a for a, b in zip(evenly_spread(4, 14), evenly_spread(4, 14)[1:], strict=False)]
    assert max(gaps) - min(gaps) <= 1


def test_evenly_spread_rejects_impossible_requests():
    with pytest.raises(ValueError, match="n_dead"):
        evenly_spread(15, 14)
    with pytest.raises(ValueError, match="n_dead"):
        evenly_spread(-1, 14)
