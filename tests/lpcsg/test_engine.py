"""The GP engine (Figure 3): config, ask/tell, offspring counts, determinism, save/resume."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from lpcsg_testkit import check_tree, snake, symreg
from pydantic import ValidationError

import lpcsg
from lpcsg import GPConfig, GPEngine
from lpcsg.expr import Expression

SYM = symreg()
X = np.linspace(-1, 1, 20)
Y = X**4 + X**3 + X**2 + X


def quartic(trees):
    out = []
    for t in trees:
        v = np.broadcast_to(Expression.parse(lpcsg.phenotype(t)).evaluate({"x": X}), X.shape)
        out.append(-np.abs(v - Y).sum())
    return np.array(out)


def small(**kw):
    base = {"population_size": 40, "max_generations": 6, "target_fitness": 1.0,
            "min_entries": 20, "max_entries": 60}
    base.update(kw)
    return GPConfig(**base)


# -- config -------------------------------------------------------------------------------------

def test_table_1_defaults():
    c = GPConfig()
    assert (c.population_size, c.tournament_size, c.selection_ratio, c.reproduction_ratio,
            c.elitism, c.mutation_ratio, c.max_generations, c.target_fitness) == (
        200, 2, 0.1, 0.9, 4, 0.01, 40, 100.0)
    assert (c.variant, c.context, c.k, c.max_age, c.min_entries, c.max_entries) == (
        "lms", "preceding", 3, 4, 300, 500)
    assert c.mating_pool_size == 20
    assert GPConfig.model_validate(json.loads(c.model_dump_json())) == c


@pytest.mark.parametrize("kw, words", [
    ({"context": "nearby"}, "valid names: ancestors, preceding"),
    ({"variant": "greedy"}, "variant"),
    ({"min_entries": 600}, "min_entries"),
    ({"elitism": 200}, "elitism"),
    ({"bogus": 1}, "bogus"),
])
def test_config_errors(kw, words):
    with pytest.raises(ValidationError, match=words):
        GPConfig(**kw)


# -- one generation -------------------------------------------------------------------------------

@pytest.mark.parametrize("variant", ["lms", "canonical"])
def test_offspring_counts_and_stats(variant):
    cfg = small(variant=variant, population_size=50, elitism=4)
    eng = GPEngine(SYM, cfg)
    s = eng.init(0)
    assert len(s.population) == 50 and s.generation == 0
    asked = eng.ask(s)
    s1, st = eng.tell(s, quartic(asked))
    assert st.generation == 0 and not st.terminated
    assert len(s1.population) == 50 and s1.generation == 1
    if variant == "lms":
        assert st.k_lms == 5 and st.n_co == round(46 / 6) and st.n_lms == 46 - st.n_co
        assert 0 < st.lms_size <= 60
    else:
        assert st.k_lms == 0 and st.n_co == 46 and st.n_lms == 0 and st.lms_size == 0
    assert st.best_fitness == max(quartic(asked)) == st.generation_best
    assert st.evaluations == len(asked)
    assert set(st.timings) >= {"selection", "lms_update", "crossover", "mutation",
                               "lms_mutation", "variation"}
    for t in s1.population:
        check_tree(t, SYM, cfg.max_depth, cfg.max_size)
    # The elites are the best of the previous generation.
    best_prev = sorted(quartic(s.population), reverse=True)[:4]
    assert sorted(quartic(s1.population[:4]), reverse=True) == best_prev


def test_k_lms_follows_stagnation():
    eng = GPEngine(SYM, small(max_generations=12))
    s = eng.init(1)
    seen = []
    while not s.terminated:
        # A constant fitness never improves: C_s counts up and K_LMS = 5 - min(5, C_s).
        s, st = eng.tell(s, np.zeros(len(eng.ask(s))))
        seen.append((st.stagnation, st.k_lms))
    assert seen[:8] == [(0, 5), (1, 4), (2, 3), (3, 2), (4, 1), (5, 0), (6, 0), (7, 0)]
    assert s.generation == 12 and len(seen) == 13


def test_termination_on_target_and_generations():
    eng = GPEngine(SYM, small(target_fitness=-5.0, max_generations=30))
    s = eng.run(quartic, 0)
    assert s.terminated and (s.best_fitness > -5.0 or s.generation == 30)
    assert eng.ask(s) == []
    with pytest.raises(ValueError, match="terminated"):
        eng.tell(s, [])
    eng0 = GPEngine(SYM, small(max_generations=0))
    s0, st = eng0.tell(eng0.init(0), quartic(eng0.ask(eng0.init(0))))
    assert st.terminated and s0.generation == 0 and s0.fitness.shape == (40,)


def test_fitness_length_checked_and_nonfinite_sanitised():
    eng = GPEngine(SYM, small())
    s = eng.init(0)
    n = len(eng.ask(s))
    with pytest.raises(ValueError, match=f"for {n} genotypes"):
        eng.tell(s, np.zeros(n + 1))
    f = np.full(n, np.nan)
    f[3] = 1.0
    _, st = eng.tell(s, f)
    assert st.best_fitness == 1.0 and st.mean_fitness == 1.0


def test_cache_skips_known_phenotypes():
    eng = GPEngine(SYM, small(population_size=60))
    s = eng.init(0)
    s, _ = eng.tell(s, quartic(eng.ask(s)))
    asked = eng.ask(s)
    phen = [lpcsg.phenotype(t) for t in asked]
    assert len(set(phen)) == len(phen)
    assert not set(phen) & set(s.known)
    assert len(asked) < 60  # elites at least are cached
    nocache = GPEngine(SYM, small(population_size=60, cache_fitness=False))
    s2 = nocache.init(0)
    s2, _ = nocache.tell(s2, quartic(nocache.ask(s2)))
    assert len(nocache.ask(s2)) == 60


def test_seed_individuals():
    g = snake()
    seed = lpcsg.from_xml('<GP nt="GP" alt="0"><STM nt="STM" alt="2"><VAR nt="VAR" alt="0">time'
                          '</VAR></STM> ; <STM nt="STM" alt="2"><VAR nt="VAR" alt="1">segment_id'
                          '</VAR></STM></GP>', g)
    eng = GPEngine(g, small())
    s = eng.init(0, seed_individuals=[seed, seed])
    assert lpcsg.phenotype(s.population[0]) == "time ; segment_id"
    assert s.population[0] is not seed
    with pytest.raises(lpcsg.TreeError, match="seed individual 0"):
        eng.init(0, seed_individuals=[lpcsg.grow(SYM, np.random.default_rng(0), 5)])
    with pytest.raises(ValueError, match="seed individuals for a population of 40"):
        eng.init(0, seed_individuals=[seed] * 41)


# -- determinism and persistence --------------------------------------------------------------------

def trajectory(eng, seed, gens):
    s = eng.init(seed)
    out = []
    for _ in range(gens):
        s, st = eng.tell(s, quartic(eng.ask(s)))
        out.append((st.best_fitness, st.mean_fitness, st.k_lms, st.lms_size,
                    tuple(lpcsg.to_xml(t) for t in s.population)))
    return out, s


@pytest.mark.parametrize("variant", ["lms", "canonical"])
@pytest.mark.parametrize("context", ["preceding", "ancestors"])
def test_same_seed_same_run(variant, context):
    cfg = small(variant=variant, context=context)
    a, _ = trajectory(GPEngine(SYM, cfg), 7, 4)
    b, _ = trajectory(GPEngine(SYM, cfg), 7, 4)
    c, _ = trajectory(GPEngine(SYM, cfg), 8, 4)
    assert a == b and a != c


def test_generator_seeds_are_spawned():
    eng = GPEngine(SYM, small())

    def xml(state):
        return [lpcsg.to_xml(t) for t in state.population]

    r1, r2 = np.random.default_rng(3), np.random.default_rng(3)
    a, b = eng.init(r1), eng.init(r1)  # one Generator, two runs: independent
    assert xml(a) != xml(b)
    assert xml(eng.init(r2)) == xml(a) and xml(eng.init(r2)) == xml(b)  # reproducible
    mt = eng.init(np.random.Generator(np.random.MT19937(5)))
    mt, _ = eng.tell(mt, quartic(eng.ask(mt)))
    d = json.loads(json.dumps(eng.save_state(mt)))
    assert eng.save_state(eng.load_state(d)) == d


@pytest.mark.parametrize("variant", ["lms", "canonical"])
def test_resume_is_bit_identical(variant):
    cfg = small(variant=variant, max_generations=8)
    eng = GPEngine(SYM, cfg)
    full_run, _ = trajectory(eng, 11, 8)
    s = eng.init(11)
    got = []
    for gen in range(8):
        # Checkpoint through JSON text and a fresh engine every generation.
        d = json.loads(json.dumps(eng.save_state(s)))
        eng = GPEngine(SYM, cfg)
        s = eng.load_state(d)
        assert eng.save_state(s) == d
        s, st = eng.tell(s, quartic(eng.ask(s)))
        got.append((st.best_fitness, st.mean_fitness, st.k_lms, st.lms_size,
                    tuple(lpcsg.to_xml(t) for t in s.population)))
    assert got == full_run


def test_tell_does_not_change_its_input_state():
    eng = GPEngine(SYM, small())
    s = eng.init(0)
    s, _ = eng.tell(s, quartic(eng.ask(s)))
    before = json.dumps(eng.save_state(s))
    f = quartic(eng.ask(s))
    n1, _ = eng.tell(s, f)
    assert json.dumps(eng.save_state(s)) == before
    n2, _ = eng.tell(s, f)
    assert eng.save_state(n1) == eng.save_state(n2)


def test_load_state_rejects_bad_input():
    eng = GPEngine(SYM, small())
    d = eng.save_state(eng.init(0))
    with pytest.raises(ValueError, match="format"):
        eng.load_state({"format": "x"})
    with pytest.raises(ValueError, match="canonical"):
        GPEngine(SYM, small(variant="canonical")).load_state(d)
    with pytest.raises(ValueError, match="context"):
        GPEngine(SYM, small(context="ancestors")).load_state(d)
    d["population"][0] = d["population"][0].replace('alt="0"', 'alt="9"', 1)
    with pytest.raises(lpcsg.TreeError):
        eng.load_state(d)


def test_run_callback_and_lms_snapshot():
    eng = GPEngine(SYM, small(max_generations=3))
    log = []
    s = eng.run(quartic, 0, lambda st, state: log.append((st.generation, state.generation)))
    assert log == [(0, 1), (1, 2), (2, 3), (3, 3)]
    snap = json.loads(json.dumps(eng.lms_snapshot(s)))
    assert len(snap) == len(s.lms) > 0
    groups = {}
    for e in snap:
        key = (json.dumps(e["context"]), e["lhs"])
        groups[key] = groups.get(key, 0.0) + e["probability"]
    assert all(abs(v - 1) < 1e-9 for v in groups.values())
    can = GPEngine(SYM, small(variant="canonical"))
    assert can.lms_snapshot(can.init(0)) is None


def test_engine_rejects_impossible_limits():
    with pytest.raises(ValueError, match="min depth"):
        GPEngine(snake(), GPConfig(max_depth=2, init_max_depth=2, init_min_depth=1))


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), variant=st.sampled_from(["lms", "canonical"]),
       context=st.sampled_from(["preceding", "ancestors"]), max_depth=st.integers(6, 12),
       max_size=st.integers(12, 40))
def test_every_generation_respects_limits_and_table_bounds(seed, variant, context, max_depth,
                                                            max_size):
    g = snake()
    cfg = small(variant=variant, context=context, max_depth=max_depth, max_size=max_size,
                init_min_depth=3, init_max_depth=min(6, max_depth), mutation_ratio=0.3,
                max_generations=5, min_entries=5, max_entries=30, max_age=2)
    eng = GPEngine(g, cfg)
    s = eng.init(seed)
    rng = np.random.default_rng(seed)
    while not s.terminated:
        for t in s.population:
            check_tree(t, g, max_depth, max_size)
        s, st_ = eng.tell(s, rng.random(len(eng.ask(s))))
        assert st_.lms_size <= 30
        if variant == "lms" and not s.terminated:
            for e in s.lms.entries():
                assert s.generation - 1 - e.generation_added < 2 or len(s.lms) <= 5
