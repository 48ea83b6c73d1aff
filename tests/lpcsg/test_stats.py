"""lpcsg.stats against hand-computed cases of Koza's P(M, i) and I(M, i, z)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lpcsg import stats

TARGET = 100.0


def run_succeeding_at(g: int, length: int | None = None) -> np.ndarray:
    """A best-fitness curve below target before generation g, at target from g on."""
    length = g + 1 if length is None else length
    c = np.linspace(10.0, 90.0, length)
    c[g:] = TARGET + 1.0
    return c


def failing_run(length: int = 11) -> np.ndarray:
    return np.linspace(0.0, 99.0, length)


# -- success_generation ------------------------------------------------------------------------


def test_success_generation_first_hit_and_none():
    assert stats.success_generation([1.0, 100.1, 50.0, 120.0], TARGET) == 1
    assert stats.success_generation([1.0, 99.9], TARGET) is None
    assert stats.success_generation([], TARGET) is None
    # Strictly above target, as the paper's "(Fitness > 100)" and the engine's termination.
    assert stats.success_generation([100.0, 100.5], TARGET) == 1


def test_success_generation_rejects_2d():
    with pytest.raises(ValueError, match="1-D"):
        stats.success_generation(np.zeros((2, 2)), TARGET)


# -- probability_of_success --------------------------------------------------------------------


def test_p_all_succeed_at_generation_zero_is_one():
    curves = [[150.0], [100.01], [101.0]]
    p = stats.probability_of_success(curves, TARGET, 5)
    np.testing.assert_array_equal(p, np.ones(5))


def test_p_no_success_is_zero():
    curves = [failing_run(), failing_run(), failing_run(7)]
    p = stats.probability_of_success(curves, TARGET, 11)
    np.testing.assert_array_equal(p, np.zeros(11))


def test_p_partial_success_3_of_10():
    # 3 of 10 runs succeed, at generations 2, 5 and 5 (and stop there); 7 run to the end.
    curves = [run_succeeding_at(2), run_succeeding_at(5), run_succeeding_at(5)]
    curves += [failing_run(11) for _ in range(7)]
    p = stats.probability_of_success(curves, TARGET, 11)
    expected = np.array([0, 0, 0.1, 0.1, 0.1, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3])
    np.testing.assert_allclose(p, expected)
    s, n = stats.success_counts(curves, TARGET, 11)
    np.testing.assert_array_equal(s, [0, 0, 1, 1, 1, 3, 3, 3, 3, 3, 3])
    np.testing.assert_array_equal(n, [10] * 11)


def test_unfinished_runs_are_censored_past_their_last_generation():
    # Run 0 succeeded at 1; run 1 is still running at generation 2; run 2 finished, failed.
    curves = [run_succeeding_at(1), failing_run(3), failing_run(3)]
    s, n = stats.success_counts(curves, TARGET, 6, finished=[True, False, True])
    np.testing.assert_array_equal(s, [0, 1, 1, 1, 1, 1])
    np.testing.assert_array_equal(n, [3, 3, 3, 2, 2, 2])
    p = stats.probability_of_success(curves, TARGET, 6, finished=[True, False, True])
    np.testing.assert_allclose(p, [0, 1 / 3, 1 / 3, 0.5, 0.5, 0.5])


def test_p_is_nan_where_no_run_counts():
    p = stats.probability_of_success([failing_run(2)], TARGET, 4, finished=[False])
    np.testing.assert_array_equal(p[:2], [0.0, 0.0])
    assert np.isnan(p[2:]).all()


def test_finished_length_must_match():
    with pytest.raises(ValueError, match="2 flags for 1 runs"):
        stats.success_counts([failing_run()], TARGET, 3, finished=[True, True])


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.lists(st.floats(0.0, 200.0, allow_nan=False), min_size=0, max_size=15),
            st.booleans(),
        ),
        min_size=1,
        max_size=8,
    ),
    st.integers(0, 20),
)
def test_p_is_non_decreasing_and_in_unit_interval(runs, n_generations):
    curves = [np.array(c) for c, _ in runs]
    finished = [f for _, f in runs]
    p = stats.probability_of_success(curves, TARGET, n_generations, finished)
    assert p.shape == (n_generations,)
    known = p[~np.isnan(p)]
    assert np.all((known >= 0.0) & (known <= 1.0))
    assert np.all(np.diff(known) >= 0.0)
    # Once NaN (no run counts), P stays NaN: runs only drop out, never come back.
    nan_at = np.flatnonzero(np.isnan(p))
    if nan_at.size:
        assert np.isnan(p[nan_at[0] :]).all()
    # With every run finished, no generation is NaN.
    if curves:
        assert not np.isnan(stats.probability_of_success(curves, TARGET, n_generations)).any()


# -- Wilson interval ---------------------------------------------------------------------------


def test_wilson_interval_known_values():
    lo, hi = stats.wilson_interval(3, 10)
    # (p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n), z = 1.959964
    assert float(lo) == pytest.approx(0.107791, abs=1e-6)
    assert float(hi) == pytest.approx(0.603222, abs=1e-6)


def test_wilson_interval_edges():
    lo, hi = stats.wilson_interval(0, 10)
    assert float(lo) == 0.0 and float(hi) == pytest.approx(0.277533, abs=1e-6)
    lo, hi = stats.wilson_interval(10, 10)
    assert float(hi) == 1.0 and float(lo) == pytest.approx(0.722467, abs=1e-6)
    lo, hi = stats.wilson_interval(0, 0)
    assert np.isnan(lo) and np.isnan(hi)
    lo, hi = stats.wilson_interval(np.array([0, 5]), np.array([10, 10]), confidence=0.99)
    assert lo[0] == 0.0 and lo[1] < 0.5 < hi[1]
    with pytest.raises(ValueError):
        stats.wilson_interval(11, 10)
    with pytest.raises(ValueError):
        stats.wilson_interval(1, 10, confidence=1.0)


# -- R(z) and I(M, i, z) -----------------------------------------------------------------------


def test_runs_required_edge_cases():
    r = stats.runs_required([0.0, 1.0, 0.9, 0.5, 0.1, 0.95], z=0.9)
    # P = 0: never; P = 1: one run; P = z exactly: one run despite rounding;
    # 0.5: ceil(log .1 / log .5) = ceil(3.32) = 4; 0.1: ceil(21.85) = 22; P > z: 1.
    np.testing.assert_array_equal(r, [np.inf, 1, 1, 4, 22, 1])
    # z = 0.99 with P = 0.9: log(.01)/log(.1) = 2 exactly, not 3 by rounding.
    np.testing.assert_array_equal(stats.runs_required([0.9, 0.99], z=0.99), [2, 1])
    assert np.isnan(stats.runs_required([np.nan]))[0]
    with pytest.raises(ValueError):
        stats.runs_required([1.5])
    with pytest.raises(ValueError):
        stats.runs_required([0.5], z=1.0)


@settings(max_examples=100, deadline=None)
@given(st.floats(0.001, 0.999), st.sampled_from([0.9, 0.99]))
def test_runs_required_is_the_fewest_runs_reaching_z(p, z):
    r = float(stats.runs_required([p], z)[0])
    assert r >= 1
    # R runs fail together with probability (1 - P)^R <= 1 - z; R - 1 runs do not suffice.
    assert (1 - p) ** r <= (1 - z) * (1 + 1e-6)
    if r > 1:
        assert (1 - p) ** (r - 1) > (1 - z) * (1 - 1e-6)


def test_effort_p_one_is_m_times_generations():
    effort = stats.computational_effort(np.ones(4), population_size=200, z=0.9)
    np.testing.assert_array_equal(effort, [200, 400, 600, 800])  # M * (i + 1) * 1
    assert stats.minimum_effort(np.ones(4), 200) == (200.0, 0)


def test_effort_p_zero_is_infinite():
    effort = stats.computational_effort(np.zeros(5), population_size=200)
    assert np.isinf(effort).all()
    assert stats.minimum_effort(np.zeros(5), 200) == (math.inf, None)


def test_effort_partial_success_hand_computed():
    curves = [run_succeeding_at(2), run_succeeding_at(5), run_succeeding_at(5)]
    curves += [failing_run(11) for _ in range(7)]
    p = stats.probability_of_success(curves, TARGET, 11)
    effort = stats.computational_effort(p, population_size=50, z=0.9)
    # P = 0.1 from gen 2: R = 22; P = 0.3 from gen 5: R = ceil(log .1 / log .7) = ceil(6.46) = 7.
    assert np.isinf(effort[:2]).all()
    assert effort[2] == 50 * 3 * 22
    assert effort[4] == 50 * 5 * 22
    assert effort[5] == 50 * 6 * 7
    assert effort[10] == 50 * 11 * 7
    assert stats.minimum_effort(p, 50, 0.9) == (2100.0, 5)
    # z = 0.99: P = 0.3 needs ceil(log .01 / log .7) = ceil(12.91) = 13 runs.
    assert stats.minimum_effort(p, 50, 0.99) == (50 * 6 * 13, 5)


def test_minimum_effort_ties_pick_earliest_generation():
    # P = 0.5 at gen 1 (R = 4, I = 8M), P = 1 at gen 7 (R = 1, I = 8M): earliest wins.
    p = np.array([0.0, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 1.0])
    assert stats.minimum_effort(p, 10) == (80.0, 1)


def test_effort_rejects_bad_population():
    with pytest.raises(ValueError):
        stats.computational_effort([0.5], 0)


# -- bootstrap ---------------------------------------------------------------------------------


def _mixed_runs() -> list[np.ndarray]:
    return [run_succeeding_at(g) for g in (3, 4, 6, 9)] + [failing_run(12) for _ in range(6)]


def test_bootstrap_reproducible_with_seed():
    curves = _mixed_runs()
    a = stats.bootstrap_effort(curves, TARGET, 20, 0.9, 500, rng=np.random.default_rng(7))
    b = stats.bootstrap_effort(curves, TARGET, 20, 0.9, 500, rng=np.random.default_rng(7))
    assert a == b
    low, high, point = a
    p = stats.probability_of_success(curves, TARGET, 12)
    assert point == stats.minimum_effort(p, 20, 0.9)[0]
    assert low <= point <= high


def test_bootstrap_matches_direct_recomputation():
    curves = _mixed_runs()
    rng = np.random.default_rng(3)
    low, high, _ = stats.bootstrap_effort(curves, TARGET, 20, 0.9, 200, rng=rng)
    # Same draws, one resample at a time, through the public functions.
    idx = np.random.default_rng(3).integers(0, len(curves), size=(200, len(curves)))
    mins = np.sort(
        [
            stats.minimum_effort(
                stats.probability_of_success([curves[j] for j in row], TARGET, 12), 20, 0.9
            )[0]
            for row in idx
        ]
    )
    assert low == np.quantile(mins, 0.025, method="lower")
    assert high == np.quantile(mins, 0.975, method="higher")


def test_bootstrap_requires_an_explicit_generator():
    with pytest.raises(TypeError, match="numpy.random.Generator"):
        stats.bootstrap_effort(_mixed_runs(), TARGET, 20)
    # rng may be passed positionally, after z and n_boot.
    low, high, point = stats.bootstrap_effort(
        _mixed_runs(), TARGET, 20, 0.9, 100, np.random.default_rng(0)
    )
    assert low <= point <= high


def test_bootstrap_all_succeed_and_none_succeed():
    all_ok = [run_succeeding_at(0) for _ in range(5)]
    assert stats.bootstrap_effort(all_ok, TARGET, 10, rng=np.random.default_rng(0)) == (
        10.0,
        10.0,
        10.0,
    )
    none_ok = [failing_run() for _ in range(5)]
    low, high, point = stats.bootstrap_effort(none_ok, TARGET, 10, rng=np.random.default_rng(0))
    assert math.isinf(low) and math.isinf(high) and math.isinf(point)


def test_bootstrap_interval_is_infinite_when_resamples_can_miss_the_only_success():
    curves = [run_succeeding_at(2)] + [failing_run() for _ in range(9)]
    low, high, point = stats.bootstrap_effort(curves, TARGET, 10, rng=np.random.default_rng(1))
    assert point == 10 * 3 * 22
    assert math.isinf(high)  # about (0.9)^10 = 35% of resamples hold no success


def test_percentile_interval_keeps_infinite_ends_and_drops_nan():
    x = np.array([1.0, 2.0, 3.0, np.inf, np.nan])
    # Quartiles of [1, 2, 3, inf] at positions 0.75 and 2.25: lower -> 1, higher -> inf.
    assert stats.percentile_interval(x, 0.5) == (1.0, np.inf)
    assert stats.percentile_interval(np.arange(101.0), 0.9) == (5.0, 95.0)
    assert all(math.isnan(v) for v in stats.percentile_interval([np.nan]))


def test_bootstrap_samples_shape_and_ratio():
    curves = _mixed_runs()
    a = stats.bootstrap_minimum_effort(curves, TARGET, 20, 0.9, 300, rng=np.random.default_rng(0))
    assert a.shape == (300,) and np.all(a >= 20)
    r = stats.effort_ratios(a, a)
    np.testing.assert_array_equal(r[np.isfinite(a)], 1.0)
    assert np.isnan(r[np.isinf(a)]).all()


# -- evaluations, ratio, helpers ---------------------------------------------------------------


def test_mean_evaluations_to_success():
    curves = [run_succeeding_at(2), failing_run(4), run_succeeding_at(3)]
    evals = [
        np.array([200, 380, 560]),
        np.array([200, 380, 560, 740]),
        np.array([200, 400, 600, 800]),
    ]
    mean, n = stats.mean_evaluations_to_success(evals, curves, TARGET)
    assert n == 2 and mean == pytest.approx((560 + 800) / 2)
    mean, n = stats.mean_evaluations_to_success([evals[1]], [curves[1]], TARGET)
    assert n == 0 and math.isnan(mean)
    with pytest.raises(ValueError, match="run 0"):
        stats.mean_evaluations_to_success([np.array([200])], [curves[0]], TARGET)


def test_effort_ratio():
    assert stats.effort_ratio(3200.0, 2000.0) == pytest.approx(1.6)
    assert stats.effort_ratio(math.inf, 2000.0) == math.inf
    assert stats.effort_ratio(2000.0, math.inf) == 0.0
    assert math.isnan(stats.effort_ratio(math.inf, math.inf))
    np.testing.assert_array_equal(
        stats.effort_ratios(
            [3200.0, math.inf, 2000.0, math.inf], [2000.0, 2000.0, math.inf, math.inf]
        ),
        [1.6, math.inf, 0.0, math.nan],
    )


def test_first_generation_reaching_includes_the_level():
    assert stats.first_generation_reaching([0.5, 1.0, 1.2], 1.0) == 1
    assert stats.first_generation_reaching([0.5, np.nan], 1.0) is None


def test_carry_forward_and_convergence_ratio():
    padded = stats.carry_forward([[1.0, 2.0], [1.0, 2.0]], 4, finished=[True, False])
    np.testing.assert_array_equal(padded[0], [1, 2, 2, 2])
    np.testing.assert_array_equal(padded[1][:2], [1, 2])
    assert np.isnan(padded[1][2:]).all()
    canonical = np.array([0, 10, 20, 30, 40, 50, 60, 70.0])  # reaches 70 at gen 7
    lms = np.array([0, 70, 80, 90, 90, 90, 90, 90.0])  # reaches 70 at gen 1
    ratio, level, i_c, i_l = stats.convergence_ratio(canonical, lms)
    assert (level, i_c, i_l) == (70.0, 7, 1)
    assert ratio == pytest.approx(8 / 2)
