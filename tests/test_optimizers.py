"""The optimiser back-ends: one signature, determinism, bounds, history, errors."""

from __future__ import annotations

import numpy as np
import pytest

import ipoa
from ipoa.optimizers import OPTIMIZERS, get_optimizer


def rastrigin(X: np.ndarray) -> np.ndarray:
    return 10 * X.shape[1] + (X**2 - 10 * np.cos(2 * np.pi * X)).sum(axis=1)


def sphere_shifted(X: np.ndarray) -> np.ndarray:
    return ((X - 0.7) ** 2).sum(axis=1)


@pytest.mark.parametrize("name", sorted(OPTIMIZERS))
def test_same_seed_same_bits_and_global_rng_untouched(name):
    state = np.random.get_state()
    minimize = get_optimizer(name)
    a = minimize(rastrigin, -np.ones(4) * 3, np.ones(4) * 3, np.full(4, 1.3), 7)
    b = minimize(rastrigin, -np.ones(4) * 3, np.ones(4) * 3, np.full(4, 1.3), 7)
    c = minimize(rastrigin, -np.ones(4) * 3, np.ones(4) * 3, np.full(4, 1.3), 8)
    assert np.array_equal(a.x, b.x) and a.fun == b.fun and a.evaluations == b.evaluations
    assert np.array_equal(a.history.best, b.history.best) and np.array_equal(a.history.mean, b.history.mean)
    assert not np.array_equal(a.x, c.x)
    after = np.random.get_state()
    assert after[0] == state[0] and np.array_equal(after[1], state[1]) and after[2] == state[2]


def test_cmaes_cached_options_give_the_bits_of_cmas_own_defaults():
    """The evaluated defaults are cached per dimension: a run from them is the run cma makes
    from its raw defaults, and no run changes the cache."""
    import copy
    import warnings

    import cma

    from ipoa.optimizers.cmaes import _QUIET, evaluated_options

    cached = copy.deepcopy(evaluated_options(4, None))
    get_optimizer("pycma")(rastrigin, -np.ones(4) * 3, np.ones(4) * 3, np.full(4, 1.3), 7)
    assert repr(evaluated_options(4, None)) == repr(cached)

    def run(options):
        rng = np.random.default_rng(1)
        options = dict(options, randn=lambda *shape: rng.standard_normal(shape))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            es = cma.CMAEvolutionStrategy(np.full(4, 0.5), 0.2, options)
        for _ in range(15):
            Y = np.array(es.ask())
            es.tell(list(Y), rastrigin(Y).tolist())
        return es.mean.copy()

    assert np.array_equal(run(copy.deepcopy(cached)), run(_QUIET))


@pytest.mark.parametrize("name", sorted(OPTIMIZERS))
def test_finds_a_simple_minimum_inside_the_bounds(name):
    tight = {"stall_generations": 20, "function_tolerance": 1e-9}
    result = get_optimizer(name)(sphere_shifted, np.zeros(3), np.ones(3), np.full(3, 0.1), 0, tight)
    assert result.fun < 1e-4
    np.testing.assert_allclose(result.x, 0.7, atol=1e-2)


@pytest.mark.parametrize("name", sorted(OPTIMIZERS))
def test_respects_bounds(name):
    seen = []

    def objective(X):
        seen.append(X.copy())
        return ((X - 5.0) ** 2).sum(axis=1)  # minimum outside the box

    result = get_optimizer(name)(objective, -np.ones(2), np.ones(2), np.zeros(2), 1)
    allx = np.concatenate(seen)
    assert np.all(allx >= -1) and np.all(allx <= 1)
    np.testing.assert_allclose(result.x, 1.0, atol=1e-3)


@pytest.mark.parametrize("name", sorted(OPTIMIZERS))
def test_history_is_recorded_and_best_never_increases(name):
    result = get_optimizer(name)(rastrigin, -np.ones(3) * 3, np.ones(3) * 3, np.full(3, 2.5), 3)
    h = result.history
    assert h.generations >= 2 and len(h.mean) == len(h.best) == len(h.evaluations)
    assert np.all(np.diff(h.best) <= 0)
    assert np.all(h.mean >= h.best - 1e-12)
    assert h.evaluations[-1] == result.evaluations and np.all(np.diff(h.evaluations) > 0)
    assert result.fun == h.best[-1]
    assert result.stop_reason in {"stall", "max_generations", "converged", "time_limit"}


@pytest.mark.parametrize("name", ["cmaes", "pycma"])
def test_cmaes_restarts_continue_the_first_run_and_keep_the_best(name):
    """A restart begins where a run with no restarts ends (the same bits up to there) and
    never returns a worse point; on Rastrigin, whose basins trap a local method, the
    restarts find a better one for most seeds (6 and 7 of these 10 when written)."""
    bounds = (-np.ones(4) * 3, np.ones(4) * 3)
    minimize = get_optimizer(name)
    improved = 0
    for seed in range(10):
        one = minimize(rastrigin, *bounds, np.full(4, 1.3), seed)
        more = minimize(rastrigin, *bounds, np.full(4, 1.3), seed, {"restarts": 3})
        g = one.history.generations
        assert np.array_equal(more.history.best[:g], one.history.best) and np.array_equal(more.history.mean[:g], one.history.mean)
        assert more.evaluations > one.evaluations and more.fun <= one.fun
        assert more.fun == more.history.best[-1] == float(rastrigin(more.x[None])[0])
        improved += more.fun < one.fun
    assert improved >= 5
    with pytest.raises(ipoa.InvalidInputError, match="options.restarts"):
        minimize(rastrigin, *bounds, np.full(4, 1.3), 5, {"restarts": -1})


def test_stall_rule_leaves_a_feasibility_offset_out_of_its_tolerance():
    from ipoa.optimizers.base import StallDetector

    colliding = [105.0 - 0.005 * k for k in range(12)]  # 0.005 better per generation, offset 100 included
    assert StallDetector(10, 1e-3).stalled(colliding)  # 0.05 per window < 1e-3 * 104.9
    assert not StallDetector(10, 1e-3, offset=100.0).stalled(colliding)  # 0.05 > 1e-3 * 4.9
    free = [5.0 - 1e-4 * k for k in range(12)]  # below the offset: the plain rule
    assert StallDetector(10, 1e-3, offset=100.0).stalled(free) == StallDetector(10, 1e-3).stalled(free) is True


@pytest.mark.parametrize("name", sorted(OPTIMIZERS))
def test_planner_hands_the_collision_offset_to_the_optimizer(name, one_obstacle, monkeypatch):
    import ipoa.planning.planner

    seen = []
    real = get_optimizer(name)

    def spy(*args, **kwargs):
        seen.append(kwargs["offset"])
        return real(*args, **kwargs)

    monkeypatch.setattr(ipoa.planning.planner, "get_optimizer", lambda _: spy)
    ipoa.plan(one_obstacle, intermediate_points=1, optimizer=name, seed=0)
    assert seen and all(o == ipoa.Fitness(one_obstacle, 1).collision_offset for o in seen)


def test_ga_elitism_keeps_the_start_point_when_it_is_best():
    result = get_optimizer("ga")(sphere_shifted, np.zeros(2), np.ones(2), np.full(2, 0.7), 0, {"max_generations": 5})
    assert result.fun == 0.0 and np.array_equal(result.x, [0.7, 0.7])


def test_unknown_optimizer_lists_the_known_ones():
    with pytest.raises(ipoa.UnknownNameError, match="'cmaes'.*'ga'|'ga'.*'cmaes'"):
        get_optimizer("pso")


@pytest.mark.parametrize("name, bad", [("ga", {"populationsize": 10}), ("cmaes", {"sigma": 0.1})])
def test_unknown_option_is_named(name, bad, one_obstacle):
    with pytest.raises(ipoa.UnknownNameError, match=f"options.{next(iter(bad))}"):
        ipoa.plan(one_obstacle, intermediate_points=1, optimizer=name, options=bad)


@pytest.mark.parametrize("name, bad", [("ga", {"population_size": "big"}), ("cmaes", {"sigma0": 2.0}), ("ga", {"crossover_fraction": 1.5})])
def test_bad_option_value_is_named(name, bad, one_obstacle):
    with pytest.raises(ipoa.InvalidInputError, match=f"options.{next(iter(bad))}"):
        ipoa.plan(one_obstacle, intermediate_points=1, optimizer=name, options=bad)


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: ipoa.CMAESOptions(function_tolerance=-1), "options.function_tolerance"),
        (lambda: ipoa.CMAESOptions(x_tolerance=None), "options.x_tolerance"),
        (lambda: ipoa.CMAESOptions(sigma0="3"), "options.sigma0"),
        (lambda: ipoa.GAOptions(mutation_scale=float("nan")), "options.mutation_scale"),
        (lambda: ipoa.GAOptions(function_tolerance=float("nan")), "options.function_tolerance"),
        (lambda: ipoa.GAOptions(crossover_fraction=None), "options.crossover_fraction"),
        (lambda: ipoa.GAOptions(mutation_shrink=2.5), "options.mutation_shrink"),
    ],
)
def test_options_built_directly_are_checked(make, field):
    with pytest.raises(ipoa.InvalidInputError, match=f"^{field}: "):
        make()


def test_a_negative_tolerance_is_refused_not_a_disabled_stall_rule(one_obstacle):
    with pytest.raises(ipoa.InvalidInputError, match=r"^options.function_tolerance: must be >= 0"):
        ipoa.plan(one_obstacle, options={"function_tolerance": -0.5})


def test_every_64_bit_seed_has_a_stream_of_its_own():
    from ipoa.validation import make_rng

    draws = {seed: make_rng(seed).random(4).tolist() for seed in (-7, 7, 2**32 + 7, 2**64 - 7 - 2**63, -(2**63), 2**63 - 1)}
    assert len({tuple(d) for d in draws.values()}) == len(draws)
    assert make_rng(-7).random(4).tolist() == draws[-7]  # and the same one every time
    for seed in (2**63, -(2**63) - 1):
        with pytest.raises(ipoa.InvalidInputError, match=r"^seed: must be a 64-bit integer"):
            make_rng(seed)


def test_best_of_finds_the_first_smallest_value_and_skips_what_its_bounds_rule_out():
    """Against argmin over random values with ties, bounds from exact to loose (and -inf):
    the same index and value, each row evaluated at most once; with tight bounds most rows
    are never evaluated."""
    from ipoa.optimizers.base import best_of

    def table(values: np.ndarray, seen: list[int]):
        """An objective that looks row ``i`` (X = [[i]]) up in ``values`` and records it."""

        def objective(X: np.ndarray) -> np.ndarray:
            rows = X[:, 0].astype(int)
            seen.extend(rows.tolist())
            return values[rows]

        return objective

    rng = np.random.default_rng(5)
    for trial in range(200):
        B = int(rng.integers(1, 90))
        values = rng.choice([1.0, 2.0, 3.0, 5.0], B) + rng.integers(0, 2, B) * rng.random(B)  # many ties
        bounds = values - rng.choice([0.0, 0.5, np.inf]) * rng.random(B)
        seen: list[int] = []
        X = np.arange(B, dtype=float)[:, None]
        assert best_of(table(values, seen), table(bounds, []), X) == (int(np.argmin(values)), float(values.min())), trial
        assert len(seen) == len(set(seen))
    falling = np.linspace(2.0, 1.0, 81)
    seen = []
    assert best_of(table(falling, seen), table(falling, []), np.arange(81, dtype=float)[:, None]) == (80, 1.0)
    assert len(seen) <= 8  # one call: every other bound is above the best value


@pytest.mark.parametrize("name", ["cmaes", "pycma"])
def test_a_lower_bound_screens_the_start_points_without_changing_the_run(name):
    """CMA-ES with a valid lower bound: the same point, value, evaluations and best
    history bit for bit; the start points' mean is NaN (only their best is known), and
    fewer objective rows are computed."""
    minimize = get_optimizer(name)
    rows = {"plain": 0, "screened": 0}

    def counted(key):
        def objective(X):
            rows[key] += len(X)
            return rastrigin(X)

        return objective

    bounds = (-3 * np.ones(4), 3 * np.ones(4))
    plain = minimize(counted("plain"), *bounds, np.full(4, 1.3), 7, {"restarts": 1})
    screened = minimize(counted("screened"), *bounds, np.full(4, 1.3), 7, {"restarts": 1}, lower_bound=lambda X: rastrigin(X) - 1.0)
    assert plain.x.tobytes() == screened.x.tobytes() and plain.fun == screened.fun and plain.evaluations == screened.evaluations
    assert plain.history.best.tobytes() == screened.history.best.tobytes()
    starts = np.flatnonzero(np.isnan(screened.history.mean))
    assert len(starts) == 2 and np.all(np.isfinite(plain.history.mean))  # one entry per run's start points
    np.testing.assert_array_equal(np.delete(screened.history.mean, starts), np.delete(plain.history.mean, starts))
    assert rows["screened"] < rows["plain"] - 64
