"""ipoa's own CMA-ES (``"cmaes"``): determinism, bounds, convergence, stopping rules,
errors, and plans on real scenes held to those of the ``cma`` back-end.

The shared battery of ``tests/test_optimizers.py`` runs against it too (it is registered).
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

import ipoa
from ipoa.optimizers import Deadline, get_optimizer
from ipoa.optimizers.lean_cmaes import LeanStrategy, minimize_lean_cmaes, strategy_parameters


def sphere(X: np.ndarray) -> np.ndarray:
    return ((X - 0.3) ** 2).sum(axis=1)


def rosenbrock(X: np.ndarray) -> np.ndarray:
    return (100 * (X[:, 1:] - X[:, :-1] ** 2) ** 2 + (1 - X[:, :-1]) ** 2).sum(axis=1)


def ellipsoid(X: np.ndarray) -> np.ndarray:
    """Condition number 1e6, largest curvature 2 (the scale of the fixed bound penalty):
    solved quickly only when the covariance is learnt."""
    n = X.shape[1]
    return ((10 ** (-6 * np.arange(n) / (n - 1))) * (X - 0.1) ** 2).sum(axis=1)


def rastrigin(X: np.ndarray) -> np.ndarray:
    return 10 * X.shape[1] + (X**2 - 10 * np.cos(2 * np.pi * X)).sum(axis=1)


TIGHT = {"stall_generations": 30, "function_tolerance": 0.0, "x_tolerance": 1e-9, "max_generations": 3000, "initial_samples": 0}


def test_registered_under_its_name_with_the_cma_options():
    assert get_optimizer("cmaes") is minimize_lean_cmaes
    assert "cmaes" in ipoa.optimizer_names()


@pytest.mark.parametrize("options", [{}, {"restarts": 2}, {"population_size": 15, "sigma0": 0.5}])
def test_same_seed_same_bits_other_seed_other_bits_global_state_untouched(options):
    state = np.random.get_state()
    bounds = (-3 * np.ones(5), 3 * np.ones(5))
    a = minimize_lean_cmaes(rastrigin, *bounds, np.full(5, 1.3), 11, options)
    b = minimize_lean_cmaes(rastrigin, *bounds, np.full(5, 1.3), np.random.default_rng(11), options)
    c = minimize_lean_cmaes(rastrigin, *bounds, np.full(5, 1.3), 12, options)
    assert np.array_equal(a.x, b.x) and a.fun == b.fun and a.evaluations == b.evaluations and a.stop_reason == b.stop_reason
    for field in ("best", "mean", "evaluations"):
        assert np.array_equal(getattr(a.history, field), getattr(b.history, field))
    assert not np.array_equal(a.x, c.x)
    after = np.random.get_state()
    assert after[0] == state[0] and np.array_equal(after[1], state[1])


@pytest.mark.parametrize("seed", range(4))
def test_every_evaluated_point_and_the_result_lie_in_the_box(seed):
    """Optima beyond a corner, beyond a face and inside; ranges of very different sizes; a
    step size as wide as the box: nothing outside is ever evaluated, and an optimum on the
    boundary is found on it."""
    lower = np.array([-1.0, 0.0, 10.0, -1e-3])
    upper = np.array([1.0, 5.0, 10.5, 1e-3])
    target = np.array([3.0, -2.0, 10.2, 0.0])  # beyond the upper face of x0, the lower of x1
    seen = []

    def objective(X):
        seen.append(X.copy())
        return (((X - target) / (upper - lower)) ** 2).sum(axis=1)

    # A step size as wide as the box first shrinks for up to ~35 generations without a new
    # best (cma's search does the same on these seeds), so the stall window is 60, not 30.
    options = dict(TIGHT, sigma0=1.0, initial_samples=16, stall_generations=60)
    result = minimize_lean_cmaes(objective, lower, upper, np.array([0.0, 4.0, 10.1, 0.0]), seed, options)
    X = np.concatenate(seen)
    assert np.all(X >= lower) and np.all(X <= upper)
    assert np.all(result.x >= lower) and np.all(result.x <= upper)
    np.testing.assert_allclose(result.x[:2], [1.0, 0.0], atol=1e-9)  # exactly on the bounds
    assert abs(result.x[2] - 10.2) < 1e-5 and abs(result.x[3]) < 1e-8
    assert result.fun == float(objective(result.x[None])[0])


def test_converges_on_the_sphere_and_learns_an_ill_conditioned_ellipsoid():
    n = 10
    lower, upper = -np.ones(n), np.ones(n)
    s = minimize_lean_cmaes(sphere, lower, upper, np.full(n, -0.8), 0, TIGHT)
    assert s.fun < 1e-12 and np.max(np.abs(s.x - 0.3)) < 1e-5 and s.stop_reason == "converged"
    e = minimize_lean_cmaes(ellipsoid, lower, upper, np.full(n, -0.8), 0, TIGHT)
    assert e.fun < 1e-12 and np.all(np.abs(e.x - 0.1) < np.sqrt(1e-12 / 10 ** (-6 * np.arange(n) / (n - 1))))
    # Learning C is what makes the ellipsoid cheap: without it (isotropic sampling) it
    # would take orders of magnitude more evaluations than the sphere.
    assert e.evaluations < 4 * s.evaluations


@pytest.mark.parametrize("n", [2, 5])
def test_converges_on_rosenbrock(n):
    lower, upper = -2 * np.ones(n), 2 * np.ones(n)
    found = [minimize_lean_cmaes(rosenbrock, lower, upper, np.full(n, -1.0), seed, TIGHT) for seed in range(3)]
    # Rosenbrock in 4-7 dimensions has a second local minimum near x0 = -1; most runs find the global one.
    good = [r for r in found if r.fun < 1e-10]
    assert len(good) >= 2
    for r in good:
        np.testing.assert_allclose(r.x, 1.0, atol=1e-4)


def test_covariance_stays_symmetric_positive_definite_and_b_d_diagonalise_it():
    rng = np.random.default_rng(3)
    es = LeanStrategy(np.full(6, 0.5), 0.3, None, rng)
    for _ in range(200):
        Y = es.ask()
        assert Y.shape == (es.parameters.population_size, 6)
        es.tell(rosenbrock(4 * Y - 2))
        eigenvalues = np.linalg.eigvalsh((es.C + es.C.T) / 2)
        assert eigenvalues[0] > 0
    es._decompose()
    np.testing.assert_allclose(es.C, es.C.T, atol=0)
    np.testing.assert_allclose((es.B * es.D**2) @ es.B.T, es.C, atol=1e-12 * np.max(np.abs(es.C)))


@pytest.mark.parametrize("n", [2, 3, 6, 12, 21])
def test_population_weights_and_learning_rates_are_cmas_defaults(n):
    """Population size, parents, all the weights, mu_eff and the learning rates as ``cma`` sets them."""
    import warnings

    import cma

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        es = cma.CMAEvolutionStrategy(np.zeros(n), 0.1, {"verbose": -9, "seed": 1})
    p = strategy_parameters(n)
    assert p.population_size == es.popsize and p.mu == es.sp.weights.mu
    np.testing.assert_allclose(p.weights, np.asarray(es.sp.weights), rtol=1e-12)  # the negative ones too
    assert math.isclose(p.mu_eff, es.sp.weights.mueff, rel_tol=1e-12)
    for ours, theirs in (
        (p.c_sigma, es.adapt_sigma.cs),
        (p.d_sigma, es.adapt_sigma.damps),
        (p.c_c, es.sp.cc),
        (p.c_1, es.sp.c1),
        (p.c_mu, es.sp.cmu),
    ):
        assert math.isclose(ours, theirs, rel_tol=1e-12)
    assert math.isclose(p.weights[: p.mu].sum(), 1.0) and np.all(p.weights[p.mu :] <= 0)
    # The negative weights keep C positive definite (the tutorial's alpha_posdef bound).
    assert -p.weights[p.mu :].sum() * p.c_mu <= 1 - p.c_1 - p.c_mu + 1e-12


def test_stall_rule_stops_after_its_window():
    flat = minimize_lean_cmaes(lambda X: np.ones(len(X)), np.zeros(3), np.ones(3), np.full(3, 0.5), 0, {"stall_generations": 5, "initial_samples": 4})
    assert flat.stop_reason == "stall" and flat.history.generations == 1 + 5
    assert flat.evaluations == 5 + 5 * strategy_parameters(3).population_size  # x0 and 4 samples, then 5 generations


def test_max_generations_and_evaluation_counts():
    options = {"max_generations": 7, "stall_generations": 100, "initial_samples": 10, "population_size": 9}
    r = minimize_lean_cmaes(rastrigin, -3 * np.ones(4), 3 * np.ones(4), np.full(4, 2.0), 0, options)
    assert r.stop_reason == "max_generations" and r.history.generations == 1 + 7
    assert r.evaluations == 11 + 7 * 9 and r.history.evaluations.tolist() == [11 + 9 * g for g in range(8)]
    with_restarts = minimize_lean_cmaes(rastrigin, -3 * np.ones(4), 3 * np.ones(4), np.full(4, 2.0), 0, dict(options, restarts=2))
    assert with_restarts.history.generations == 3 * (1 + 7) and with_restarts.evaluations == 3 * 10 + 1 + 3 * 7 * 9
    assert with_restarts.fun <= r.fun and np.array_equal(with_restarts.history.best[:8], r.history.best)


def test_the_deadline_stops_a_run_and_its_restarts():
    expired = minimize_lean_cmaes(rastrigin, -3 * np.ones(4), 3 * np.ones(4), np.full(4, 2.0), 0, {"restarts": 5}, Deadline(0.0))
    assert expired.stop_reason == "time_limit" and expired.history.generations == 1  # the start points only

    def slow(X):
        time.sleep(0.01)
        return rastrigin(X)

    started = time.perf_counter()
    r = minimize_lean_cmaes(
        slow, -3 * np.ones(4), 3 * np.ones(4), np.full(4, 2.0), 0, {"stall_generations": 1000, "max_generations": 1000, "restarts": 3}, Deadline(0.2)
    )
    assert r.stop_reason == "time_limit" and r.history.generations < 40
    assert time.perf_counter() - started < 0.2 + 0.5  # at most one generation beyond the limit, plus slack for a loaded machine


def test_local_search_uses_the_spread_and_the_first_start_alone():
    x0 = np.array([[0.2, 0.2, 0.2], [0.3, 0.3, 0.3]])  # the second start is the optimum: a local search ignores it
    r = minimize_lean_cmaes(sphere, np.zeros(3), np.ones(3), x0, 0, {"max_generations": 1}, spread=1e-3)
    assert r.evaluations == 1 + strategy_parameters(3).population_size
    assert np.max(np.abs(r.x - 0.2)) < 0.01  # steps of 1e-3 of the range


@pytest.mark.parametrize(
    "options, error, field",
    [
        ({"sigma": 0.1}, ipoa.UnknownNameError, "options.sigma"),
        ({"sigma0": 2.0}, ipoa.InvalidInputError, "options.sigma0"),
        ({"population_size": 1}, ipoa.InvalidInputError, "options.population_size"),
        ({"max_generations": 0}, ipoa.InvalidInputError, "options.max_generations"),
        ({"stall_generations": 2.5}, ipoa.InvalidInputError, "options.stall_generations"),
        ({"function_tolerance": -1.0}, ipoa.InvalidInputError, "options.function_tolerance"),
        ({"restarts": -1}, ipoa.InvalidInputError, "options.restarts"),
    ],
)
def test_bad_options_are_named_errors(options, error, field, one_obstacle):
    with pytest.raises(error, match=f"^{field}"):
        minimize_lean_cmaes(sphere, np.zeros(3), np.ones(3), np.full(3, 0.5), 0, options)
    with pytest.raises(error, match=f"^{field}"):
        ipoa.plan(one_obstacle, intermediate_points=1, optimizer="cmaes", options=options)


def test_bad_bounds_and_seeds_are_named_errors():
    with pytest.raises(ipoa.InvalidInputError, match="^bounds"):
        minimize_lean_cmaes(sphere, np.ones(3), np.zeros(3), np.full(3, 0.5), 0)
    with pytest.raises(ipoa.InvalidInputError, match="^x0"):
        minimize_lean_cmaes(sphere, np.zeros(3), np.ones(3), np.full(4, 0.5), 0)
    with pytest.raises(ipoa.InvalidInputError, match="^seed"):
        minimize_lean_cmaes(sphere, np.zeros(3), np.ones(3), np.full(3, 0.5), 1.5)


@pytest.fixture(scope="module")
def plans_of_both_backends():
    """Paper-arm (one sphere and one IP; two spheres and two IPs) and UR5 (two spheres,
    "auto") benchmark scenes, seed 0, planned with each CMA-ES back-end."""
    from ipoa.bench import benchmark_cases

    cases = {case.name: case for case in benchmark_cases(8)}
    chosen = [(cases["paper-1obs-1ip"], 3), (cases["paper-2obs-2ip"], 2), (cases["ur5-2obs-auto"], 8)]
    return {
        optimizer: [
            ipoa.plan(problem, intermediate_points=case.intermediate_points, optimizer=optimizer, seed=0)
            for case, count in chosen
            for problem in case.problems[:count]
        ]
        for optimizer in ("pycma", "cmaes")
    }


def test_plans_on_real_scenes_as_good_as_with_cma(plans_of_both_backends):
    """As many certified plans as with ``cma``, and over the scenes both certify, a mean
    fitness at most 1 % above ``cma``'s on the paper arm; on the UR5's two-sphere scenes, at
    most 10 % (measured with the exact level on: 6.7 % over 16 plans, where ipoa's CMA-ES
    stops earlier and solves one more; see the README); every success is certified."""
    pycma, lean = plans_of_both_backends["pycma"], plans_of_both_backends["cmaes"]
    assert sum(p.success for p in lean) >= sum(p.success for p in pycma)
    for arm, limit in (("ipoa6", 1.01), ("ur5", 1.10)):
        both = [(a.metrics.fitness, b.metrics.fitness) for a, b in zip(pycma, lean) if a.success and b.success and a.problem.arm.name == arm]
        assert len(both) >= 2
        assert np.mean([f for _, f in both]) <= limit * np.mean([f for f, _ in both]), arm
    for p in lean:
        assert p.optimizer == "cmaes"
        if p.success:
            assert p.certificate.collision_free and p.certificate.min_clearance_lower_bound >= 0


def _run_strategy(compiled, n, generations, seed, population_size=None, objective=None):
    rng = np.random.default_rng(seed)
    es = LeanStrategy(np.full(n, 0.5), 0.2, population_size, rng, compiled=compiled)
    target = np.linspace(0.1, 0.9, n)
    stalled = 0  # generations where h_sigma stopped the rank-one path
    for _ in range(generations):
        Y = es.ask()
        es.tell(objective(Y) if objective else ((Y - target) ** 2).sum(axis=1) + 0.01 * np.abs(Y).sum(axis=1))
        p = es.parameters
        correction = math.sqrt(1 - (1 - p.c_sigma) ** (2 * es.generation))
        stalled += float(np.sqrt(np.add.accumulate(es.p_sigma**2)[-1])) / correction >= es._h_sigma_threshold
    return es, stalled


@pytest.mark.parametrize("n", [1, 2, 3, 6, 7, 21])
@pytest.mark.parametrize("population_size", [None, 2, 17])
def test_the_compiled_generation_is_the_numpy_one_bit_for_bit(n, population_size):
    """``ask`` and ``tell`` on :mod:`ipoa.kernels.cmaes` and on numpy: the same samples, mean,
    paths, covariance and step size, byte for byte, over 60 generations (the kernels sum in
    the numpy path's order)."""
    pytest.importorskip("numba")
    from ipoa.kernels import cmaes

    for seed in range(3):
        (numpy_es, _), (compiled_es, _) = (_run_strategy(compiled, n, 60, seed, population_size) for compiled in (False, True))
        assert not numpy_es.compiled and compiled_es.compiled
        for name in ("mean", "p_sigma", "p_c", "C", "B", "D", "_Z"):
            assert getattr(compiled_es, name).tobytes() == getattr(numpy_es, name).tobytes(), name
        assert compiled_es.sigma == numpy_es.sigma
    assert len(cmaes.sample_population.signatures) == len(cmaes.update_state.signatures) == len(cmaes.symmetrise.signatures) == 1  # warm_up's


def test_the_compiled_generation_follows_numpy_through_a_stalled_path_and_a_lifted_covariance():
    """A linear slope (large steps: h_sigma stalls the rank-one path), then a covariance of
    condition 1e15 (lifted to 1e14 as it decomposes) and more generations: the same bits on
    both paths."""
    pytest.importorskip("numba")

    def slope(Y):
        return Y.sum(axis=1)

    runs = [_run_strategy(compiled, 4, 40, 1, None, slope) for compiled in (False, True)]
    assert runs[0][1] > 0  # h_sigma stalled
    for es, _ in runs:
        es.C = np.diag(10.0 ** -np.arange(0.0, 20.0, 5.0))
        es._decompose()
        assert es.D[0] ** 2 == pytest.approx(es.D[-1] ** 2 * 1e-14, rel=1e-6)  # lifted
        for _ in range(30):
            Y = es.ask()
            es.tell(slope(Y) + ((Y - 0.3) ** 2).sum(axis=1))
    (numpy_es, _), (compiled_es, _) = runs
    for name in ("mean", "p_sigma", "p_c", "C", "B", "D"):
        assert getattr(compiled_es, name).tobytes() == getattr(numpy_es, name).tobytes(), name
    assert compiled_es.sigma == numpy_es.sigma


def test_plans_are_the_same_bits_whichever_path_the_generations_take(one_obstacle, monkeypatch):
    """A plan whose CMA-ES runs on the kernels (the default where numba is loaded) and one on
    numpy: the same intermediate points, history and fitness, byte for byte."""
    pytest.importorskip("numba")
    import ipoa.optimizers.lean_cmaes as lean

    compiled = ipoa.plan(one_obstacle, intermediate_points=1, optimizer="cmaes", seed=3)
    assert lean._compiled_kernels() is not None  # the fitness loaded numba
    monkeypatch.setattr(lean, "_compiled_kernels", lambda: None)
    on_numpy = ipoa.plan(one_obstacle, intermediate_points=1, optimizer="cmaes", seed=3)
    assert compiled.intermediate_points.tobytes() == on_numpy.intermediate_points.tobytes()
    for field in ("best", "mean", "evaluations"):
        assert getattr(compiled.history, field).tobytes() == getattr(on_numpy.history, field).tobytes()
    assert compiled.metrics.fitness == on_numpy.metrics.fitness and compiled.success and on_numpy.success


def test_compiled_generations_without_numba_are_a_named_error(monkeypatch):
    pytest.importorskip("numba")
    from ipoa.kernels import cmaes

    monkeypatch.setattr(cmaes, "HAVE_NUMBA", False)
    with pytest.raises(ipoa.InvalidInputError, match="^compiled.*needs numba"):
        LeanStrategy(np.zeros(2), 0.1, None, np.random.default_rng(0), compiled=True)
    assert not LeanStrategy(np.zeros(2), 0.1, None, np.random.default_rng(0)).compiled


def test_a_plan_is_reproduced_bit_for_bit(one_obstacle):
    a = ipoa.plan(one_obstacle, intermediate_points=1, optimizer="cmaes", seed=4)
    b = ipoa.plan(one_obstacle, intermediate_points=1, optimizer="cmaes", seed=4)
    assert np.array_equal(a.intermediate_points, b.intermediate_points) and a.metrics.fitness == b.metrics.fitness


def test_generation_overhead_times_both_backends_at_the_same_population():
    from ipoa.bench import generation_overhead
    from ipoa.optimizers.cmaes import evaluated_options

    o = generation_overhead(12, repeat=10)
    assert o["population"] == int(evaluated_options(12, None)["popsize"]) == strategy_parameters(12).population_size
    for key in ("cma_generation_s", "lean_generation_s", "cma_create_s", "lean_create_s"):
        assert 0 < o[key] < 1 and math.isfinite(o[key])


def test_backends_benchmark_plans_every_scene_with_both_and_computes_its_ratios(tmp_path, monkeypatch, capsys):
    """On a one-case, two-scene benchmark (to keep it cheap): the JSON is the table's, and
    the ratios are those of the rows, recomputed here from plans made again (same seeds,
    same bits)."""
    import json

    import ipoa.bench
    from ipoa.bench import CMAES_BACKENDS, Case, run_cmaes_backends_benchmark

    full = ipoa.bench.benchmark_cases(2)[0]
    case = Case(full.name, full.problems[:2], full.intermediate_points)
    monkeypatch.setattr(ipoa.bench, "benchmark_cases", lambda n: [case])
    out = tmp_path / "backends.json"
    results = run_cmaes_backends_benchmark(out, quick=True)
    assert json.loads(out.read_text()) == json.loads(json.dumps(results))
    rows = results["cases"][case.name]
    assert list(rows) == list(CMAES_BACKENDS) == ["pycma", "cmaes"]
    plans = {
        name: [ipoa.plan(p, intermediate_points=case.intermediate_points, optimizer=name, seed=0) for p in case.problems] for name in CMAES_BACKENDS
    }
    for name, row in rows.items():
        assert row["plans"] == 2 and row["success_rate"] == np.mean([p.success for p in plans[name]])
        assert row["median_fitness"] == float(np.median([p.metrics.fitness for p in plans[name]]))
        assert 0 < row["median_s"] <= row["p90_s"]
    lean = rows["cmaes"]
    assert math.isclose(lean["time_ratio"], lean["median_s"] / rows["pycma"]["median_s"])
    both = [(a.metrics.fitness, b.metrics.fitness) for a, b in zip(plans["pycma"], plans["cmaes"]) if a.success and b.success]
    assert lean["plans_both_certified"] == len(both) == 2
    assert math.isclose(lean["fitness_ratio"], np.mean([b for _, b in both]) / np.mean([a for a, _ in both]))
    assert set(results["overhead"]) == {"6", "12", "18"} and results["seeds"] == [0]
    printed = capsys.readouterr().out
    assert case.name in printed and "one generation's optimiser overhead" in printed
    twice = run_cmaes_backends_benchmark(tmp_path / "two.json", quick=True, echo=False, seeds=2)
    assert twice["seeds"] == [0, 1] and twice["cases"][case.name]["cmaes"]["plans"] == 4
    with pytest.raises(ipoa.InvalidInputError, match="^seeds"):
        run_cmaes_backends_benchmark(tmp_path / "bad.json", quick=True, echo=False, seeds=0)


def test_cli_bench_flag_runs_the_backends_benchmark_beside_the_main_one(tmp_path, monkeypatch):
    import ipoa.bench
    from ipoa.cli import main

    calls = []
    monkeypatch.setattr(ipoa.bench, "run_benchmark", lambda out, quick: calls.append(("main", out, quick)))
    monkeypatch.setattr(ipoa.bench, "run_cmaes_backends_benchmark", lambda out, quick, seeds: calls.append(("backends", out, quick, seeds)))
    assert main(["bench", "--quick", "--cmaes-backends", "--out", str(tmp_path / "b.json")]) == 0
    assert calls == [("main", tmp_path / "b.json", True), ("backends", tmp_path / "b-cmaes-backends.json", True, None)]
    calls.clear()
    assert main(["bench", "--cmaes-backends", "--cmaes-seeds", "6", "--out", str(tmp_path / "b.json")]) == 0
    assert calls[1] == ("backends", tmp_path / "b-cmaes-backends.json", False, 6)
    calls.clear()
    for bad in ("0", "two"):  # refused before anything runs, as the CLI's other bad options are
        with pytest.raises(SystemExit) as stop:
            main(["bench", "--cmaes-backends", "--cmaes-seeds", bad, "--out", str(tmp_path / "b.json")])
        assert stop.value.code == 2 and calls == []
    assert main(["bench", "--out", str(tmp_path / "b.json")]) == 0
    assert calls == [("main", tmp_path / "b.json", False)]
