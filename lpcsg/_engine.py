"""The GP loop of Figure 3 as an ask/tell engine with explicit, serialisable state.

``init`` makes generation 0 (Step 0); the caller evaluates ``ask(state)`` (Step 2), in one
batch that may span many independent runs; ``tell(state, fitness)`` ranks (3), checks
termination (4) and, unless terminated, selects the mating pool (5), updates the LMS table and
K_LMS (6), and breeds the next population (7-9). ``GPState`` is a frozen value: ``tell``
returns a new one and never changes its argument, so states can be checkpointed and resumed
bit-identically (``save_state`` / ``load_state``).

Breeding (our documented reading of the paper): the next population is

* the ``elitism`` best individuals, unchanged;
* ``N_CO`` offspring: two parents drawn uniformly from the mating pool; with probability
  ``reproduction_ratio`` the child is their strongly typed crossover, else a copy of the first;
  each is then changed by canonical subtree mutation with probability ``mutation_ratio``;
* ``N_LMS`` offspring by LMS-biased mutation of mating-pool members drawn uniformly.

``N_LMS = K_LMS * N_CO`` and the population size is fixed, so with ``R = population_size -
elitism`` we take ``N_CO = round(R / (1 + K_LMS))`` and ``N_LMS = R - N_CO``;
``K_LMS = k_lms_max - min(k_lms_max, C_s)`` with the stagnation counter ``C_s`` (generations
since the best-so-far fitness last improved). The ``canonical`` variant skips Steps 6 and 9:
``N_CO = R``. The mating pool is ``round(selection_ratio * population_size)`` (>= 2) winners of
tournaments of ``tournament_size`` drawn with replacement from the whole population.

Fitness: higher is better; non-finite values count as ``-inf``. With ``cache_fitness`` (the
default) a phenotype whose fitness is known from the previous generation, or that repeats an
earlier one in the same population, is not asked again (elites and copies cost nothing);
``evaluations`` counts the individuals actually asked. Termination: best-so-far fitness
``> target_fitness`` or ``generation >= max_generations``.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from lxml import etree

from lpcsg._config import GPConfig
from lpcsg._context import LearnedChooser, make_context
from lpcsg._generate import ramped_half_and_half
from lpcsg._grammar import Grammar
from lpcsg._lms import LmsTable
from lpcsg._operators import Limits, crossover, subtree_mutation, tournament
from lpcsg._tree import TreeError, clone, depth, from_xml, phenotype, size, to_xml, validate

__all__ = ["GPEngine", "GPState", "GenerationStats"]

_BIT_GENERATORS = ("PCG64", "PCG64DXSM", "Philox", "SFC64", "MT19937")
STATE_FORMAT = "lpcsg.GPState/1"


@dataclass(frozen=True)
class GPState:
    """Everything that changes during a run (trees are shared read-only, never modified).

    ``population`` holds the individuals of ``generation``; ``fitness`` float64 [pop] is set
    once they are evaluated and the run ``terminated`` (otherwise None). ``known`` maps
    phenotypes of the previous generation to their fitness (the evaluation cache).
    """

    generation: int
    population: tuple[etree._Element, ...]
    rng_state: dict
    lms: LmsTable | None
    best: etree._Element | None = None
    best_fitness: float = -math.inf
    stagnation: int = 0
    k_lms: int = 0
    evaluations: int = 0
    terminated: bool = False
    fitness: np.ndarray | None = None
    known: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class GenerationStats:
    """Statistics of one evaluated generation (``generation`` 0 is the initial population).

    ``best_fitness`` is the best so far (with elitism, also this generation's best unless the
    fitness is noisy), ``generation_best`` this generation's best; ``mean_fitness`` is over
    the finite values; ``evaluations`` is cumulative, ``n_evaluated`` this generation's;
    ``n_co`` / ``n_lms`` are the offspring counts bred for the next generation; ``timings``
    are seconds per phase of this ``tell`` (selection, lms_update, crossover, mutation,
    lms_mutation, variation = their sum, evaluate_bookkeeping).
    """

    generation: int
    best_fitness: float
    mean_fitness: float
    generation_best: float
    k_lms: int
    stagnation: int
    lms_size: int
    evaluations: int
    n_evaluated: int
    n_co: int
    n_lms: int
    timings: dict[str, float]
    terminated: bool
    best: etree._Element


def _make_rng(state: dict) -> np.random.Generator:
    name = state.get("bit_generator")
    if name not in _BIT_GENERATORS:
        raise ValueError(f"unknown bit generator {name!r}; valid names: "
                         f"{', '.join(_BIT_GENERATORS)}")
    bg = getattr(np.random, name)()
    st = copy.deepcopy(state)
    if name == "MT19937":
        st["state"]["key"] = np.asarray(st["state"]["key"], dtype=np.uint32)
    bg.state = st
    return np.random.Generator(bg)


def _rng_state(rng: np.random.Generator) -> dict:
    st = rng.bit_generator.state
    if isinstance(st.get("state"), dict) and isinstance(st["state"].get("key"), np.ndarray):
        st["state"]["key"] = st["state"]["key"].tolist()
    return st


def _f2j(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _j2f(x) -> float:
    return -math.inf if x is None else float(x)


class GPEngine:
    """Grammar-guided GP with (``variant="lms"``) or without learned mutation strategies."""

    def __init__(self, grammar: Grammar, config: GPConfig | None = None):
        self.grammar = grammar
        self.config = cfg = GPConfig() if config is None else config
        self.context = make_context(cfg.context, grammar, cfg.k)
        self.limits = Limits(cfg.max_depth, cfg.max_size)
        if grammar.start_rule.min_depth > cfg.max_depth:
            raise ValueError(f"max_depth {cfg.max_depth} < min depth "
                             f"{grammar.start_rule.min_depth} of the grammar's start symbol")
        if grammar.start_rule.min_size > cfg.max_size:
            raise ValueError(f"max_size {cfg.max_size} < min size "
                             f"{grammar.start_rule.min_size} of the grammar's start symbol")

    # -- Step 0 -----------------------------------------------------------------------------
    def init(self, seed: int | np.random.Generator | None = None,
             seed_individuals: Sequence[etree._Element] = ()) -> GPState:
        """Generation 0: ``seed_individuals`` (validated, copied) then ramped half-and-half.

        ``seed`` is an int (or None) for ``numpy.random.default_rng``, or a Generator, which
        is *spawned*: its child stream drives the run, so several runs initialised from one
        Generator are independent and the whole set is reproducible.
        """
        cfg = self.config
        if isinstance(seed, np.random.Generator):
            rng = seed.spawn(1)[0]
        else:
            rng = np.random.default_rng(seed)
        seeds = list(seed_individuals)
        if len(seeds) > cfg.population_size:
            raise ValueError(f"{len(seeds)} seed individuals for a population of "
                             f"{cfg.population_size}")
        pop = []
        for i, t in enumerate(seeds):
            try:
                validate(t, self.grammar)
            except TreeError as e:
                raise TreeError(f"seed individual {i}: {e}") from None
            if depth(t) > cfg.max_depth or size(t) > cfg.max_size:
                raise TreeError(f"seed individual {i}: depth {depth(t)} / size {size(t)} "
                                f"exceed max_depth {cfg.max_depth} / max_size {cfg.max_size}")
            pop.append(clone(t))
        pop += ramped_half_and_half(self.grammar, rng, cfg.population_size - len(pop),
                                    cfg.init_min_depth, cfg.init_max_depth,
                                    max_size=cfg.max_size)
        lms = (LmsTable(self.grammar, cfg.max_age, cfg.min_entries, cfg.max_entries)
               if cfg.variant == "lms" else None)
        k0 = cfg.k_lms_max if cfg.variant == "lms" else 0
        return GPState(0, tuple(pop), _rng_state(rng), lms, k_lms=k0)

    # -- Step 2 -----------------------------------------------------------------------------
    def _pending(self, state: GPState) -> tuple[list[int], list[str]]:
        phen = [phenotype(t) for t in state.population]
        if not self.config.cache_fitness:
            return list(range(len(phen))), phen
        known, seen, asked = state.known, set(), []
        for i, p in enumerate(phen):
            if p not in known and p not in seen:
                seen.add(p)
                asked.append(i)
        return asked, phen

    def ask(self, state: GPState) -> list[etree._Element]:
        """Individuals whose fitness :meth:`tell` needs, in order (possibly fewer than the
        population: see ``cache_fitness``). Empty once the run has terminated."""
        if state.terminated:
            return []
        asked, _ = self._pending(state)
        return [state.population[i] for i in asked]

    # -- Steps 3-9 --------------------------------------------------------------------------
    def tell(self, state: GPState, fitness) -> tuple[GPState, GenerationStats]:
        """Take the fitness float64 [len(ask(state))] (higher is better); return the next state
        (or the terminated one) and this generation's statistics."""
        if state.terminated:
            raise ValueError("tell() on a terminated state")
        cfg = self.config
        t_start = time.perf_counter()
        asked, phen = self._pending(state)
        f = np.asarray(fitness, dtype=np.float64).reshape(-1)
        if f.shape[0] != len(asked):
            raise ValueError(f"got {f.shape[0]} fitness values for {len(asked)} genotypes asked")
        f = np.where(np.isfinite(f), f, -np.inf)
        n = len(state.population)
        if cfg.cache_fitness:
            value = dict(state.known)
            for i, v in zip(asked, f.tolist()):
                value[phen[i]] = v
            full = np.array([value[p] for p in phen], dtype=np.float64)
        else:
            full = f
        order = np.argsort(-full, kind="stable")
        i0 = int(order[0])
        gen_best = float(full[i0])
        best, best_fitness, stagnation = state.best, state.best_fitness, state.stagnation
        if best is None or gen_best > best_fitness:
            best, best_fitness = clone(state.population[i0]), gen_best
            stagnation = 0
        else:
            stagnation += 1
        if state.generation == 0:
            stagnation = 0
        finite = full[np.isfinite(full)]
        mean = float(finite.mean()) if finite.size else -math.inf
        evaluations = state.evaluations + len(asked)
        lms_on = cfg.variant == "lms"
        k_lms = cfg.k_lms_max - min(cfg.k_lms_max, stagnation) if lms_on else 0
        timings = {"evaluate_bookkeeping": time.perf_counter() - t_start}

        def stats(next_lms, terminated, n_co=0, n_lms=0):
            return GenerationStats(state.generation, best_fitness, mean, gen_best, k_lms,
                                   stagnation, len(next_lms) if next_lms is not None else 0,
                                   evaluations, len(asked), n_co, n_lms, timings, terminated,
                                   best)

        if best_fitness > cfg.target_fitness or state.generation >= cfg.max_generations:
            done = replace(state, best=best, best_fitness=best_fitness, stagnation=stagnation,
                           k_lms=k_lms, evaluations=evaluations, terminated=True, fitness=full)
            return done, stats(state.lms, True)

        rng = _make_rng(state.rng_state)
        pop = state.population
        t0 = time.perf_counter()
        # Step 5: mating pool, ranked best first (its rank sets the LMS reward).
        pool_idx = tournament(full, cfg.mating_pool_size, cfg.tournament_size, rng)
        pool_idx = pool_idx[np.argsort(-full[pool_idx], kind="stable")]
        pool = [pop[i] for i in pool_idx]
        m = len(pool)
        t1 = time.perf_counter()
        # Step 6: LMS table and K_LMS.
        table = state.lms
        if lms_on:
            table = table.copy()
            table.update(pool, self.context, state.generation)
        t2 = time.perf_counter()
        rest = n - cfg.elitism
        n_co = int(rest / (1 + k_lms) + 0.5) if lms_on else rest
        n_lms = rest - n_co
        children = [clone(pop[i]) for i in order[:cfg.elitism]]
        # Step 7: crossover / reproduction.
        rnd = rng.random
        offspring = []
        for _ in range(n_co):
            p1 = pool[int(rnd() * m)]
            if rnd() < cfg.reproduction_ratio:
                p2 = pool[int(rnd() * m)]
                offspring.append(crossover(p1, p2, rng, self.limits))
            else:
                offspring.append(clone(p1))
        t3 = time.perf_counter()
        # Step 8: canonical mutation of the new offspring.
        for j in range(n_co):
            if rnd() < cfg.mutation_ratio:
                offspring[j] = subtree_mutation(offspring[j], self.grammar, rng, self.limits,
                                                max_subtree_depth=cfg.mutation_max_depth)
        t4 = time.perf_counter()
        # Step 9: LMS-biased mutation of the mating pool.
        if n_lms:
            chooser = LearnedChooser(table)
            for _ in range(n_lms):
                parent = pool[int(rnd() * m)]
                offspring.append(subtree_mutation(parent, self.grammar, rng, self.limits,
                                                  max_subtree_depth=cfg.mutation_max_depth,
                                                  chooser=chooser, context=self.context))
        t5 = time.perf_counter()
        timings.update(selection=t1 - t0, lms_update=t2 - t1, crossover=t3 - t2,
                       mutation=t4 - t3, lms_mutation=t5 - t4, variation=t5 - t0)
        known = dict(zip(phen, full.tolist())) if cfg.cache_fitness else {}
        nxt = GPState(state.generation + 1, tuple(children + offspring), _rng_state(rng), table,
                      best, best_fitness, stagnation, k_lms, evaluations, False, None, known)
        return nxt, stats(table, False, n_co, n_lms)

    # -- convenience loop ---------------------------------------------------------------------
    def run(self, batch_fitness: Callable[[list[etree._Element]], np.ndarray],
            seed: int | np.random.Generator | None = None,
            callback: Callable[[GenerationStats, GPState], None] | None = None, *,
            seed_individuals: Sequence[etree._Element] = (),
            state: GPState | None = None) -> GPState:
        """Run to termination: ``batch_fitness(trees) -> float64 [len(trees)]`` once per
        generation; ``callback(stats, state)`` after each ``tell``. Resumes from ``state``."""
        if state is None:
            state = self.init(seed, seed_individuals)
        while not state.terminated:
            asked = self.ask(state)
            fit = batch_fitness(asked) if asked else np.zeros(0)
            state, st = self.tell(state, fit)
            if callback is not None:
                callback(st, state)
        return state

    # -- persistence ------------------------------------------------------------------------
    def save_state(self, state: GPState) -> dict:
        """JSON-able dict (trees as XML strings, the random generator's state included)."""
        return {
            "format": STATE_FORMAT,
            "variant": self.config.variant,
            "context": [self.config.context, self.config.k],
            "generation": state.generation,
            "population": [to_xml(t) for t in state.population],
            "rng": state.rng_state,
            "lms": state.lms.to_dict() if state.lms is not None else None,
            "best": to_xml(state.best) if state.best is not None else None,
            "best_fitness": _f2j(state.best_fitness),
            "stagnation": state.stagnation,
            "k_lms": state.k_lms,
            "evaluations": state.evaluations,
            "terminated": state.terminated,
            "fitness": None if state.fitness is None else [_f2j(v) for v in
                                                           state.fitness.tolist()],
            "known": [[p, _f2j(v)] for p, v in state.known.items()],
        }

    def load_state(self, d: dict) -> GPState:
        """Inverse of :meth:`save_state`; trees are re-validated against the grammar."""
        if not isinstance(d, dict) or d.get("format") != STATE_FORMAT:
            raise ValueError(f"not a saved GP state (expected format {STATE_FORMAT!r})")
        if d["variant"] != self.config.variant:
            raise ValueError(f"state of a {d['variant']!r} run loaded into a "
                             f"{self.config.variant!r} engine")
        if d["lms"] is not None and d.get("context") != [self.config.context, self.config.k]:
            raise ValueError(f"state learned with context {d.get('context')} loaded into an "
                             f"engine with context {[self.config.context, self.config.k]}")
        g = self.grammar
        pop = tuple(from_xml(x, g) for x in d["population"])
        lms = LmsTable.from_dict(d["lms"], g) if d["lms"] is not None else None
        _make_rng(d["rng"])  # fails early on a bad generator state
        fit = d["fitness"]
        return GPState(
            generation=int(d["generation"]), population=pop, rng_state=copy.deepcopy(d["rng"]),
            lms=lms, best=from_xml(d["best"], g) if d["best"] is not None else None,
            best_fitness=_j2f(d["best_fitness"]), stagnation=int(d["stagnation"]),
            k_lms=int(d["k_lms"]), evaluations=int(d["evaluations"]),
            terminated=bool(d["terminated"]),
            fitness=None if fit is None else np.array([_j2f(v) for v in fit], dtype=np.float64),
            known={p: _j2f(v) for p, v in d["known"]})

    def lms_snapshot(self, state: GPState) -> list[dict] | None:
        """JSON-able LMS entries (context, lhs, alt, rhs, reward, probability, generation
        added) for logs; None for the canonical variant."""
        return state.lms.snapshot() if state.lms is not None else None
