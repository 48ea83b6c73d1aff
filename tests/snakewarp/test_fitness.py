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


def test_ensemble_fitness_is_the_mean_of_its_perturbed_trials():
    """fitness_replicas = K scores a genotype by K trials in one launch: the exact one and K - 1
    whose desired angles carry fixed Gaussian perturbations; the fitness is their mean."""
    from snakewarp.controller import angle_table
    from snakewarp.evaluate import SnakeEvaluator
    from snakewarp.physics import simulate

    s = SnakeConfig(n_steps=20)
    phen = ["(sin (+ (* time 6.0) segment_id)) ; (cos (+ (* time 6.0) segment_id))",
            "(sin (* time 9.0)) ; 0.5"]
    one = SnakeEvaluator(s)
    ens = SnakeEvaluator(s, replicas=3, noise_rad=0.02)
    noise = ens.perturbations()
    assert noise.shape == (3, 20, s.n_joints, 2) and not noise[0].any()
    assert noise[1:].std() == pytest.approx(0.02, rel=0.1)
    table = angle_table(phen, s)
    each = np.stack([fitness(simulate(table + noise[k], s).com, s) for k in range(3)], axis=1)
    assert np.allclose(ens(phen), each.mean(axis=1))
    assert np.array_equal(one(phen), each[:, 0])
    assert np.array_equal(ens(phen), SnakeEvaluator(s, replicas=3, noise_rad=0.02)(phen))
    assert not np.allclose(each[:, 1], each[:, 0])  # the perturbation reaches the physics


def test_fitness_over_several_physics_steps_is_the_mean_of_their_trials():
    """fitness_substeps simulates every trial at the robot's own substeps and at each of them
    too (one launch each, each remembered apart); the fitness is the mean, with replicas the
    mean over both."""
    from snakewarp.config import EvolveConfig, merge
    from snakewarp.controller import angle_table
    from snakewarp.evaluate import SnakeEvaluator
    from snakewarp.physics import simulate

    s = SnakeConfig(n_steps=20)
    phen = ["(sin (+ (* time 6.0) segment_id)) ; (cos (+ (* time 6.0) segment_id))",
            "(sin (* time 9.0)) ; 0.5"]
    table = angle_table(phen, s)
    at = {n: fitness(simulate(table, s.model_copy(update={"substeps": n})).com, s)
          for n in (20, 7)}
    assert not np.allclose(at[20], at[7])  # the step reaches the fitness
    both = SnakeEvaluator(s, substeps_also=[7, 20])  # the robot's own count is not repeated
    assert both.substep_counts == (20, 7)
    assert np.allclose(both(phen), (at[20] + at[7]) / 2)
    assert both.simulated == 4
    assert np.allclose(both(phen), (at[20] + at[7]) / 2) and both.simulated == 4  # remembered
    ens = SnakeEvaluator(s, replicas=2, noise_rad=0.02, substeps_also=[7])
    noisy = table + ens.perturbations()[1]
    each = [fitness(simulate(t, s.model_copy(update={"substeps": n})).com, s)
            for t in (table, noisy) for n in (20, 7)]
    assert np.allclose(ens(phen), np.mean(each, axis=0))
    cfg = merge(EvolveConfig(), {"snake.n_steps": 20, "fitness_substeps": [7]})
    assert np.allclose(SnakeEvaluator.from_config(cfg)(phen), (at[20] + at[7]) / 2)


def test_genotypes_with_one_table_are_simulated_once_with_the_same_fitness():
    """fitness_of_trials simulates each distinct trial (byte for byte) once, in any call of
    the evaluator, and gives every trial its fitness: the same as simulating all of them."""
    from snakewarp.controller import angle_table
    from snakewarp.evaluate import SnakeEvaluator, distinct_trials
    from snakewarp.physics import simulate

    a, b, c = np.zeros(3), np.ones(3), -np.zeros(3)
    first, inverse = distinct_trials(np.stack([b, a, b, c, a]))
    assert first.tolist() == [0, 1, 3] and inverse.tolist() == [0, 1, 0, 2, 1]  # -0.0 is its own

    s = SnakeConfig(n_steps=20)
    wave = "(sin (+ (* time 6.0) segment_id)) ; (cos (+ (* time 6.0) segment_id))"
    # three phenotypes, two tables: "(* 2.0 1.5708)" and "3.1416" both clamp to the limit
    phen = [wave, "(* 2.0 1.5708) ; 0.0", wave, "3.1416 ; 0.0", "(sin (* time 9.0)) ; 0.5"]
    ev = SnakeEvaluator(s)
    fit = ev(phen)
    assert ev.simulated == 3
    table = angle_table(phen, s)
    assert np.array_equal(fit, fitness(simulate(table, s).com, s))
    assert fit[0] == fit[2] and fit[1] == fit[3]
    # a later call simulates only what this evaluator has not seen: nothing here
    assert np.array_equal(ev(phen[::-1]), fit[::-1]) and ev.simulated == 3
    assert np.array_equal(ev(phen[:2] + ["0.5 ; 0.5"]), [*fit[:2], ev(["0.5 ; 0.5"])[0]])
    assert ev.simulated == 4
    ens = SnakeEvaluator(s, replicas=2, noise_rad=0.02)
    assert np.array_equal(ens(phen)[[0, 1]], ens(phen[:2])) and ens.simulated == 6


def test_the_evaluator_forgets_its_oldest_trials_first(monkeypatch):
    """The evaluator's memory of simulated trials is bounded (MEMO_TRIALS): past it the oldest
    go, and a forgotten trial is simulated again, to the same fitness."""
    from snakewarp import evaluate

    monkeypatch.setattr(evaluate, "MEMO_TRIALS", 2)
    ev = evaluate.SnakeEvaluator(SnakeConfig(n_steps=5))
    phen = ["0.1 ; 0.0", "0.2 ; 0.0", "0.3 ; 0.0"]
    fit = ev(phen)
    assert ev.simulated == 3
    assert ev(phen[:1])[0] == fit[0] and ev.simulated == 4  # 0.1 was the oldest
    assert ev(phen[2:])[0] == fit[2] and ev.simulated == 4  # 0.3 is still known


def test_resampled_perturbations_depend_on_the_generation_only():
    """fitness_resample draws each generation's perturbations from its number: the same
    generation always gets the same ones (a resumed run repeats), another gets others."""
    from snakewarp.evaluate import SnakeEvaluator

    s = SnakeConfig(n_steps=20)
    ev = SnakeEvaluator(s, replicas=3, noise_rad=0.01, resample=True)
    assert np.array_equal(ev.perturbations(4), ev.perturbations(4))
    assert not np.allclose(ev.perturbations(4), ev.perturbations(5))
    assert not ev.perturbations(5)[0].any()
    phen = ["(sin (+ (* time 6.0) segment_id)) ; (cos (+ (* time 6.0) segment_id))"] * 2
    f = ev(phen, [4, 5])
    assert f[0] == ev(phen[:1], [4])[0] and f[1] == ev(phen[:1], [5])[0]
    assert f[0] != f[1]
    fixed = SnakeEvaluator(s, replicas=3, noise_rad=0.01)
    assert np.array_equal(fixed(phen, [4, 5]), fixed(phen))  # without resampling: generation 0


@pytest.mark.parametrize(("fields", "message"), [
    ({"fitness_resample": True, "fitness_replicas": 4}, "cache_fitness"),
    ({"fitness_resample": True, "gp": {"cache_fitness": False}}, "fitness_replicas > 1"),
])
def test_resampling_needs_replicas_and_no_fitness_cache(fields, message):
    from snakewarp.config import ConfigError, validate_config

    with pytest.raises(ConfigError, match=message):
        validate_config(fields)
    ok = validate_config({"fitness_resample": True, "fitness_replicas": 4,
                          "gp": {"cache_fitness": False}})
    assert ok.fitness_resample


def test_self_contact_share_counts_samples_where_non_neighbours_touch():
    from snakewarp.fitness import self_contact_share

    r = 0.05
    straight = np.zeros((1, 4, 15, 3))
    straight[..., 0] = np.arange(15) * 2 * r
    assert self_contact_share(straight, r)[0] == 0.0
    coiled = straight.copy()
    coiled[0, 1, 3] = coiled[0, 1, 0] + [0.0, 2 * r, 0.0]  # segment 3 beside the head
    coiled[0, 2, 2] = coiled[0, 2, 0] + [0.0, 2 * r, 0.0]  # two apart: not counted
    assert self_contact_share(coiled, r)[0] == pytest.approx(0.25)
    coiled[0, 3, 9] = coiled[0, 3, 14] + [0.0, 2.03 * r, 0.0]  # 1.5 % apart: touching
    assert self_contact_share(coiled, r)[0] == pytest.approx(0.5)


def test_reference_gaits_never_touch_themselves_and_the_upright_arc_does():
    from snakewarp import gaits
    from snakewarp.controller import joint_angles
    from snakewarp.fitness import self_contact_share
    from snakewarp.physics import simulate

    s = SnakeConfig()
    tabs = np.stack([g(s) for g in gaits.REFERENCE_GAITS.values()]
                    + [joint_angles("(- segment_id time) ; 3.1416", s)])
    share = self_contact_share(simulate(tabs, s, record="segments").segments, s.radius_m)
    assert np.all(share[:-1] == 0.0) and share[-1] > 0.2, share


def test_trials_that_touch_themselves_too_much_score_zero():
    """EvolveConfig.fitness_self_contact_max: a trial whose snake touches itself at more than
    that share of its control steps scores 0, the others as before (no reference gait touches
    itself; the upright arc leans its head on segment 7 at 88 % of them)."""
    from snakewarp import gaits
    from snakewarp.config import EvolveConfig
    from snakewarp.controller import joint_angles
    from snakewarp.evaluate import SnakeEvaluator

    s = SnakeConfig()
    tabs = np.stack([gaits.sidewinding(s), joint_angles("(- segment_id time) ; 3.1416", s)])
    free = SnakeEvaluator(s).fitness_of_trials(tabs)
    assert free.min() > 5.0
    for bound, arc in ((0.0, 0.0), (0.5, 0.0), (0.95, free[1]), (1.0, free[1])):
        ev = SnakeEvaluator.from_config(EvolveConfig(fitness_self_contact_max=bound))
        assert ev.fitness_of_trials(tabs).tolist() == [free[0], arc], bound
    with pytest.raises(ValueError, match="fitness_self_contact_max"):
        EvolveConfig(fitness_self_contact_max=1.5)
