"""Statistics of independent GP runs: probability of success, Koza's computational effort.

Every function takes per-run best-fitness curves: a sequence of 1-D arrays, one per run, where
``curve[i]`` is the best fitness of generation ``i`` (generation 0 is the initial population).
Curves may have different lengths because a run stops once it succeeds. A run *succeeds* at the
first generation whose best fitness is ``> target``: strictly, as the paper's termination
criterion "(Fitness > 100)" and ``lpcsg.GPEngine`` have it.

Beyond the end of its curve a run is taken as

* a success, if it succeeded (whether or not it is marked finished);
* a failure, if it is finished (it stopped at its generation limit without success);
* unknown (*censored*), if it is unfinished and has not succeeded yet: it then drops out of
  the count of runs for the generations it has not reached. ``finished=None`` means every run
  is finished. Dropping censored runs can only raise P, never lower it, so P(M, i) stays
  non-decreasing; it also makes a provisional P optimistic, since the runs still going are
  those that have not succeeded yet.

Conventions (Koza 1992, "Genetic Programming", ch. 8): ``P[i]`` is the fraction of runs that
succeeded by generation ``i``; ``R(z) = ceil(log(1 - z) / log(1 - P))`` independent runs are
needed to succeed with probability ``z``; ``I(M, i, z) = M * (i + 1) * R(z)`` individuals, the
``(i + 1)`` because generation 0 (the initial population) is evaluated too. ``I / M`` is the
effort in *generations*, the unit in which the paper quotes it.

numpy only; randomness only from an explicit ``numpy.random.Generator``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from statistics import NormalDist

import numpy as np

ArrayLike = Sequence[float] | np.ndarray

#: Tolerance on ``log(1 - z) / log(1 - P)`` before ``ceil``, so that P = z gives R = 1 despite
#: rounding (e.g. ``log(0.1) / log(1 - 0.9)`` is not exactly 1 in floating point).
_R_TOLERANCE = 1e-9


def _as_curve(curve: ArrayLike) -> np.ndarray:
    c = np.asarray(curve, dtype=np.float64)
    if c.ndim != 1:
        raise ValueError(f"a fitness curve must be 1-D, got shape {c.shape}")
    return c


def _finished_flags(n_runs: int, finished: Sequence[bool] | None) -> list[bool]:
    if finished is None:
        return [True] * n_runs
    flags = [bool(f) for f in finished]
    if len(flags) != n_runs:
        raise ValueError(f"finished has {len(flags)} flags for {n_runs} runs")
    return flags


def success_generation(curve: ArrayLike, target: float) -> int | None:
    """First generation whose best fitness is ``> target``, or None if the run never succeeds."""
    hits = np.flatnonzero(_as_curve(curve) > target)
    return int(hits[0]) if hits.size else None


def run_status(
    curves: Sequence[ArrayLike],
    target: float,
    n_generations: int,
    finished: Sequence[bool] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Per-run status by generation: ``(succeeded, known)``, both bool [runs, n_generations].

    ``succeeded[r, i]``: run r has succeeded at or before generation i. ``known[r, i]``: run r
    counts at generation i (it reached i, or succeeded, or is finished); see the module notes.
    """
    if n_generations < 0:
        raise ValueError(f"n_generations must be >= 0, got {n_generations}")
    flags = _finished_flags(len(curves), finished)
    gens = np.arange(n_generations)
    succeeded = np.zeros((len(curves), n_generations), dtype=bool)
    known = np.zeros((len(curves), n_generations), dtype=bool)
    for r, (curve, done) in enumerate(zip(curves, flags)):
        c = _as_curve(curve)
        g = success_generation(c, target)
        if g is not None:
            succeeded[r] = gens >= g
            known[r] = True
        else:
            known[r] = True if done else gens < c.size
    return succeeded, known


def success_counts(
    curves: Sequence[ArrayLike],
    target: float,
    n_generations: int,
    finished: Sequence[bool] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """``(successes, n_runs)`` int [n_generations]: runs succeeded by generation i; runs counted."""
    succeeded, known = run_status(curves, target, n_generations, finished)
    return succeeded.sum(axis=0), known.sum(axis=0)


def probability_of_success(
    curves: Sequence[ArrayLike],
    target: float,
    n_generations: int,
    finished: Sequence[bool] | None = None,
) -> np.ndarray:
    """Koza's cumulative P(M, i), float [n_generations] in [0, 1]; NaN where no run counts."""
    successes, n = success_counts(curves, target, n_generations, finished)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, successes / np.maximum(n, 1), np.nan)


def wilson_interval(
    successes: ArrayLike | int, n: ArrayLike | int, confidence: float = 0.95
) -> tuple[np.ndarray, np.ndarray]:
    """Wilson score interval ``(low, high)`` of a binomial proportion; NaN where ``n == 0``.

    Broadcasts over array arguments; scalars give 0-d arrays (``float()`` them).
    """
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    k = np.asarray(successes, dtype=np.float64)
    n_ = np.asarray(n, dtype=np.float64)
    if np.any(k < 0) or np.any(k > n_):
        raise ValueError("successes must be between 0 and n")
    zq = NormalDist().inv_cdf(0.5 + confidence / 2.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = k / n_
        denom = 1.0 + zq * zq / n_
        centre = (p + zq * zq / (2.0 * n_)) / denom
        half = zq * np.sqrt(p * (1.0 - p) / n_ + zq * zq / (4.0 * n_ * n_)) / denom
        low = np.where(n_ > 0, np.clip(centre - half, 0.0, 1.0), np.nan)
        high = np.where(n_ > 0, np.clip(centre + half, 0.0, 1.0), np.nan)
    # Exact ends: k = 0 has low 0 and k = n has high 1 (the formula gives them up to rounding).
    low = np.where(k == 0, np.where(n_ > 0, 0.0, np.nan), low)
    high = np.where((k == n_) & (n_ > 0), 1.0, high)
    return low, high


def runs_required(P: ArrayLike, z: float = 0.9) -> np.ndarray:
    """R(z) = ceil(log(1 - z) / log(1 - P)), float [len(P)]: inf where P = 0, 1 where P >= z.

    NaN where P is NaN (no run counted).
    """
    if not 0.0 < z < 1.0:
        raise ValueError(f"z must be in (0, 1), got {z}")
    p = np.asarray(P, dtype=np.float64)
    if np.any((p < 0) | (p > 1)):
        raise ValueError("probabilities must be in [0, 1]")
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.log1p(-z) / np.log1p(-np.clip(p, 0.0, 1.0))
        r = np.ceil(ratio - _R_TOLERANCE)
    r = np.where(p >= 1.0, 1.0, r)
    r = np.where(p == 0.0, np.inf, r)
    r = np.where(np.isnan(p), np.nan, np.maximum(r, 1.0))
    return r


def computational_effort(P: ArrayLike, population_size: int, z: float = 0.9) -> np.ndarray:
    """Koza's I(M, i, z) = M * (i + 1) * R(z), individuals, float [len(P)]; inf where P = 0.

    ``i`` is the generation index, generation 0 being the initial population, hence ``i + 1``
    generations of M evaluations each.
    """
    if population_size <= 0:
        raise ValueError(f"population_size must be positive, got {population_size}")
    r = runs_required(P, z)
    return population_size * (np.arange(r.size) + 1.0) * r


def minimum_effort(
    P: ArrayLike, population_size: int, z: float = 0.9
) -> tuple[float, int | None]:
    """``(I_min, i_star)``: min over i of I(M, i, z) and the first generation attaining it.

    ``(inf, None)`` when no run ever succeeds (or P is all NaN).
    """
    effort = computational_effort(P, population_size, z)
    finite = np.isfinite(effort)
    if not finite.any():
        return math.inf, None
    i_star = int(np.argmin(np.where(finite, effort, np.inf)))
    return float(effort[i_star]), i_star


def bootstrap_minimum_effort(
    curves: Sequence[ArrayLike],
    target: float,
    population_size: int,
    z: float = 0.9,
    n_boot: int = 2000,
    rng: np.random.Generator | None = None,
    *,
    n_generations: int | None = None,
    finished: Sequence[bool] | None = None,
) -> np.ndarray:
    """``I_min`` of each of ``n_boot`` resamples of the runs (with replacement), float [n_boot].

    A resample without any success has ``inf``. ``n_generations`` defaults to the longest curve.
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError("pass rng, an explicit numpy.random.Generator (no hidden global seed)")
    if not curves:
        raise ValueError("a bootstrap needs at least one run")
    if n_boot <= 0:
        raise ValueError(f"n_boot must be positive, got {n_boot}")
    if n_generations is None:
        n_generations = max(len(_as_curve(c)) for c in curves)
    succeeded, known = run_status(curves, target, n_generations, finished)
    idx = rng.integers(0, len(curves), size=(n_boot, len(curves)))
    s = succeeded[idx].sum(axis=1)  # [n_boot, n_generations]
    n = known[idx].sum(axis=1)
    if n_generations == 0:
        return np.full(n_boot, np.inf)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = np.where(n > 0, s / np.maximum(n, 1), np.nan)
    r = runs_required(p.ravel(), z).reshape(p.shape)
    effort = population_size * (np.arange(n_generations) + 1.0) * r
    return np.where(np.isnan(effort), np.inf, effort).min(axis=1)


def percentile_interval(samples: ArrayLike, confidence: float = 0.95) -> tuple[float, float]:
    """``(low, high)`` order statistics at ``(1 -+ confidence) / 2`` of the non-NaN samples.

    No interpolation, so infinite samples give an infinite end rather than NaN.
    NaN ends when every sample is NaN.
    """
    x = np.asarray(samples, dtype=np.float64)
    x = x[~np.isnan(x)]
    if x.size == 0:
        return math.nan, math.nan
    alpha = round((1.0 - confidence) / 2.0, 12)  # (1 - 0.9) / 2 is 0.04999... in binary
    return (
        float(np.quantile(x, alpha, method="lower")),
        float(np.quantile(x, 1.0 - alpha, method="higher")),
    )


def bootstrap_effort(
    curves: Sequence[ArrayLike],
    target: float,
    population_size: int,
    z: float = 0.9,
    n_boot: int = 2000,
    rng: np.random.Generator | None = None,
    *,
    confidence: float = 0.95,
    n_generations: int | None = None,
    finished: Sequence[bool] | None = None,
) -> tuple[float, float, float]:
    """Percentile bootstrap over runs of the minimum effort: ``(low, high, point)``, individuals.

    ``low, high`` from :func:`bootstrap_minimum_effort` and :func:`percentile_interval`;
    ``point`` is ``I_min`` of the runs as given.
    """
    samples = bootstrap_minimum_effort(
        curves, target, population_size, z, n_boot, rng=rng,
        n_generations=n_generations, finished=finished,
    )
    if n_generations is None:
        n_generations = max(len(_as_curve(c)) for c in curves)
    point, _ = minimum_effort(
        probability_of_success(curves, target, n_generations, finished), population_size, z
    )
    low, high = percentile_interval(samples, confidence)
    return low, high, point


def mean_evaluations_to_success(
    eval_curves: Sequence[ArrayLike], curves: Sequence[ArrayLike], target: float
) -> tuple[float, int]:
    """``(mean, n_successes)``: mean over successful runs of cumulative evaluations at success.

    ``eval_curves[r][i]`` is the number of individuals run r evaluated up to and including
    generation i. The mean is NaN when no run succeeded.
    """
    if len(eval_curves) != len(curves):
        raise ValueError(f"{len(eval_curves)} evaluation curves for {len(curves)} fitness curves")
    at_success = []
    for r, (ev, curve) in enumerate(zip(eval_curves, curves)):
        g = success_generation(curve, target)
        if g is None:
            continue
        e = np.asarray(ev, dtype=np.float64)
        if g >= e.size:
            raise ValueError(f"run {r}: success at generation {g} but {e.size} evaluation counts")
        at_success.append(e[g])
    if not at_success:
        return math.nan, 0
    return float(np.mean(at_success)), len(at_success)


def effort_ratio(canonical: float, lms: float) -> float:
    """``canonical / lms`` effort: how many times less effort LMS needs (> 1: LMS is faster).

    inf when only LMS succeeds, 0 when only canonical does, NaN when neither does.
    """
    canonical, lms = float(canonical), float(lms)
    if math.isnan(canonical) or math.isnan(lms):
        return math.nan
    if math.isinf(canonical) and math.isinf(lms):
        return math.nan
    if math.isinf(lms):
        return 0.0
    if math.isinf(canonical):
        return math.inf
    return canonical / lms


def effort_ratios(canonical: ArrayLike, lms: ArrayLike) -> np.ndarray:
    """:func:`effort_ratio` element by element (e.g. over paired bootstrap samples)."""
    c = np.asarray(canonical, dtype=np.float64)
    l_ = np.asarray(lms, dtype=np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = c / l_
    return np.where(np.isinf(c) & np.isinf(l_), np.nan, r)


def carry_forward(
    curves: Sequence[ArrayLike], n_generations: int, finished: Sequence[bool] | None = None
) -> np.ndarray:
    """Curves as one float array [runs, n_generations]; a finished run keeps its last value.

    An unfinished run is NaN past its last generation (use ``np.nanmean`` across runs).
    """
    flags = _finished_flags(len(curves), finished)
    out = np.full((len(curves), n_generations), np.nan)
    for r, (curve, done) in enumerate(zip(curves, flags)):
        c = _as_curve(curve)[:n_generations]
        out[r, : c.size] = c
        if done and 0 < c.size < n_generations:
            out[r, c.size :] = c[-1]
    return out


def first_generation_reaching(curve: ArrayLike, level: float) -> int | None:
    """First generation at which ``curve >= level`` (NaN never reaches), or None."""
    hits = np.flatnonzero(_as_curve(curve) >= level)
    return int(hits[0]) if hits.size else None


def convergence_ratio(
    canonical_mean: ArrayLike, lms_mean: ArrayLike
) -> tuple[float, float, int | None, int | None]:
    """How many times sooner LMS's mean best-fitness curve reaches what both variants reach.

    ``level`` is the lower of the two curves' final values; ``i_c``, ``i_l`` are the first
    generations at which each curve reaches it; ``ratio = (i_c + 1) / (i_l + 1)`` in
    generations evaluated (the ``+ 1`` as in I(M, i, z)). Returns ``(ratio, level, i_c, i_l)``,
    ratio NaN when a curve is empty or all NaN.
    """
    c, l_ = _as_curve(canonical_mean), _as_curve(lms_mean)
    if not (np.isfinite(c).any() and np.isfinite(l_).any()):
        return math.nan, math.nan, None, None
    # The final value is the last finite one: a curve may end in NaN where no run reached.
    level = float(min(c[np.isfinite(c)][-1], l_[np.isfinite(l_)][-1]))
    i_c = first_generation_reaching(c, level)
    i_l = first_generation_reaching(l_, level)
    assert i_c is not None and i_l is not None  # both reach their own final value
    return (i_c + 1) / (i_l + 1), level, i_c, i_l
