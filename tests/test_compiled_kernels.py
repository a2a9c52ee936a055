"""The compiled fitness kernels (ipoa.kernels.compiled) against the numpy path they mirror.

numba compiles the kernels once per process (and loads them from its cache in later
processes): the tests group their calls so that happens once.
"""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import ipoa
from ipoa import Fitness, Problem
from ipoa.errors import InvalidInputError, IpoaError, UnknownNameError
from ipoa.model.obstacles import Box, Cylinder, Floor, Sphere
from ipoa.robots.loading import load_arm

compiled = pytest.importorskip("ipoa.kernels.compiled")
from ipoa.planning import compiled as compiled_path  # noqa: E402 - after the skip

pytestmark = pytest.mark.skipif(not compiled.HAVE_NUMBA, reason="numba is not installed")

TERMS = ("total", "joint_variation", "path_length", "penalty", "min_clearance")


def _random_unit_quaternion(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def _scene(name: str | ipoa.Arm, seed: int, copies: int = 1, rod_radius: float = 0.0, style: str = "stop") -> Problem:
    """``copies`` spheres, boxes and cylinders (turned at random) along the arm's capsules
    halfway between a random start and goal (each kept only if start and goal stay free),
    a floor, and the arm's self-collision pairs."""
    arm = name if isinstance(name, ipoa.Arm) else load_arm(name)
    rng = np.random.default_rng([seed, 14])
    lower, upper = np.maximum(arm.lower, -np.pi), np.minimum(arm.upper, np.pi)
    for _ in range(100):
        start, goal = rng.uniform(lower, upper), rng.uniform(lower, upper)
        try:
            problem = Problem(arm, start, goal, [], rod_radius, floor=Floor(-0.02), style=style)
        except IpoaError:
            continue
        segments, _ = arm.compute_body_points(0.5 * (start + goal))
        obstacles: list = []
        for _ in range(20 * copies):
            kind = (Sphere, Box, Cylinder)[len(obstacles) % 3]
            a, b = segments[rng.integers(len(arm.capsules))]
            centre = a + rng.uniform(0, 1) * (b - a) + rng.normal(0, 0.05, 3)
            size = float(rng.uniform(0.03, 0.1))
            if kind is Sphere:
                obstacle = Sphere(centre, size)
            elif kind is Box:
                obstacle = Box(centre, rng.uniform(0.03, 0.15, 3), _random_unit_quaternion(rng))
            else:
                obstacle = Cylinder(centre, size, float(rng.uniform(0.05, 0.3)), _random_unit_quaternion(rng))
            try:
                problem = Problem(arm, start, goal, obstacles + [obstacle], rod_radius, floor=Floor(-0.02), style=style)
            except IpoaError:
                continue
            obstacles.append(obstacle)
            if len(obstacles) == 3 * copies:
                return problem
    raise AssertionError(f"no free start and goal for {name}")


def _batch(problem: Problem, n: int, B: int, seed: int) -> np.ndarray:
    """Candidates across the joint range and near the straight line (most collide)."""
    rng = np.random.default_rng(seed)
    far = rng.uniform(problem.arm.lower, problem.arm.upper, (B // 2, n, problem.dof))
    near = problem.straight_line_points(n) + rng.normal(0.0, 0.3, (B - B // 2, n, problem.dof))
    return np.concatenate([far, np.clip(near, problem.arm.lower, problem.arm.upper)])


def _assert_same_terms(problem: Problem, n: int, X: np.ndarray, **settings) -> tuple:
    numpy_terms = Fitness(problem, n, backend="numpy", **settings).evaluate(X)
    compiled_terms = Fitness(problem, n, backend="compiled", **settings).evaluate(X)
    for name in TERMS:
        # Relative 1e-12 on the totals (they reach ~10^3 with the offset), absolute 1e-12 m
        # on clearances near zero.
        np.testing.assert_allclose(getattr(compiled_terms, name), getattr(numpy_terms, name), rtol=1e-12, atol=1e-12, err_msg=f"{name}, {settings}")
    return numpy_terms, compiled_terms


@pytest.mark.parametrize("name", ipoa.builtin_robot_names())
def test_compiled_terms_equal_numpy_for_every_builtin_arm_obstacle_type_and_setting(name: str) -> None:
    collided = free = 0
    for style, n, rod_radius, margin, density, between in (
        ("stop", 1, 0.0, 0.0, 1, True),
        ("stop", 2, 0.01, 0.02, 1, True),
        ("through", 3, 0.0, 0.01, 2, True),
        ("through", 1, 0.01, 0.0, 1, False),
        ("stop", 0, 0.0, 0.03, 1, True),
    ):
        problem = _scene(name, n, rod_radius=rod_radius, style=style)
        X = _batch(problem, n, 12, seed=n)
        terms, _ = _assert_same_terms(problem, n, X, safety_margin=margin, collision_density=density, between_samples=between)
        collided += int(np.sum(terms.penalty > 0))
        free += int(np.sum(terms.penalty == 0))
    assert collided > 0  # the penalty was exercised, with its depths


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_compiled_culling_equals_numpy_with_many_obstacles(name: str) -> None:
    """Beyond six obstacles ClearanceModel.compute culls (bounds for far pairs, exact boxes
    only where needed): the kernels take the same decisions and report the same bounds."""
    problem = _scene(name, 3, copies=4, rod_radius=0.005)
    assert len(problem.clearance_model.obstacles) > 6
    for n, between in ((1, True), (2, False)):
        X = _batch(problem, n, 16, seed=7)
        terms, _ = _assert_same_terms(problem, n, X, safety_margin=0.01, between_samples=between)
        assert np.any(terms.penalty > 0)


def test_compiled_clearances_cover_penetration_and_touching() -> None:
    """Candidates through the obstacles (negative clearances: the box and cylinder depths)
    and exactly at the start (a free motion): the same terms."""
    problem = _scene("ur5", 5, copies=2)
    n = 1
    rng = np.random.default_rng(3)
    X = problem.straight_line_points(n)[None] + rng.normal(0.0, 0.05, (10, n, problem.dof))
    X[0] = problem.start
    terms, _ = _assert_same_terms(problem, n, X)
    assert np.any(terms.min_clearance < -0.01)


def test_compiled_kernels_compile_one_signature_and_handle_one_candidate_and_none(one_obstacle) -> None:
    fitness = Fitness(one_obstacle, 1, backend="compiled")
    reference = Fitness(one_obstacle, 1, backend="numpy")
    x = one_obstacle.straight_line_points(1)
    assert fitness(x) == pytest.approx(reference(x), rel=1e-12)
    empty = fitness.evaluate(np.zeros((0, 1, one_obstacle.dof)))
    assert all(getattr(empty, name).shape == (0,) for name in TERMS)
    with pytest.raises(InvalidInputError, match="intermediate_points"):
        fitness.evaluate(np.zeros((2, 2, one_obstacle.dof)))
    with pytest.raises(InvalidInputError, match="intermediate_points"):
        fitness.evaluate(np.full((1, one_obstacle.dof), np.nan))
    # Every fitness of this process, and the warm-up, went through one compiled signature,
    # now in numba's cache.
    compiled.warm_up()
    assert compiled.is_cached() == (type(compiled.compute_generation._cache).__name__ == "FunctionCache")
    assert len(compiled.compute_generation.signatures) == 1


def test_plans_on_every_arm_use_the_warm_up_signatures_alone() -> None:
    """The warm-up compiles exactly what real plans call (a second signature would compile
    again, for tens of seconds, in the middle of a user's first plan)."""
    from ipoa.kernels import convex
    from ipoa.planning.certificate import certify
    from ipoa.planning.metrics import measure_motion
    from ipoa.planning.trajectory import Trajectory

    compiled.warm_up()
    convex.warm_up()
    for name in ("ipoa6", "ur5", "panda"):
        problem = _scene(name, 3, copies=2)
        fitness = Fitness(problem, 1, backend="compiled")
        fitness(problem.straight_line_points(1))
        waypoints = np.stack([problem.start, problem.straight_line_points(1)[0], problem.goal])
        certify(problem, Trajectory.from_waypoints(waypoints, problem.arm.limits, problem.style))
        measure_motion(problem, Trajectory.from_waypoints(waypoints, problem.arm.limits, problem.style))
    assert len(compiled.compute_generation.signatures) == 1
    assert len(compiled.compute_interval_bounds.signatures) == 1
    assert len(compiled.apply_exact_bounds.signatures) == 1
    assert len(compiled.refine_intervals.signatures) == len(compiled.joint_limits_hold.signatures) == 1
    assert len(compiled.compute_segment_clearances.signatures) == 1
    assert len(compiled.compute_body_points.signatures) == 1
    assert len(compiled.compute_positions.signatures) == 1
    assert len(compiled.compute_motion_candidates.signatures) == 1
    assert len(convex.compute_candidates.signatures) == 1
    assert len(convex.compute_closest_at.signatures) == len(convex.compute_body_points_and_frames.signatures) == 1


@pytest.mark.parametrize("name", ipoa.builtin_robot_names())
def test_segment_clearances_equal_the_clearance_model(name) -> None:
    """The metrics' clearances on the compiled path: every pair of every obstacle type, the
    floor and the self pairs, nothing culled, as ``ClearanceModel.compute``."""
    problem = _scene(name, 5, copies=2, rod_radius=0.01)
    rng = np.random.default_rng(1)
    q = rng.uniform(np.maximum(problem.arm.lower, -np.pi), np.minimum(problem.arm.upper, np.pi), (200, problem.dof))
    segments, _ = problem.arm.compute_body_points(q)
    expected = problem.clearance_model.compute(segments)
    got = compiled_path.segment_clearances(problem.clearance_model, segments)
    assert got.shape == expected.shape and expected.shape[1] > 10
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)
    assert np.any(expected < 0) and np.any(expected > 0)


def test_the_kernels_sines_and_cosines_are_numpys_to_the_bit() -> None:
    """The chain walk's sines and cosines in the kernels (all values at once, vectorised, and
    one row at a time) are ipoa.kernels.trig.sincos's, which the numpy path takes, to the bit
    (NaN included), on the values its test holds to libm's."""
    from test_trig import joint_values

    from ipoa.kernels.trig import sincos

    q = joint_values()
    q = np.concatenate([q, np.zeros(-len(q) % 7)]).reshape(-1, 7)
    sines, cosines = sincos(q)
    kernel_sines, kernel_cosines = np.empty_like(q), np.empty_like(q)
    compiled._fill_sincos(q, kernel_sines, kernel_cosines)
    np.testing.assert_array_equal(kernel_sines, sines)
    np.testing.assert_array_equal(kernel_cosines, cosines)
    np.testing.assert_array_equal(np.signbit(kernel_sines), np.signbit(sines))
    row_sines, row_cosines = np.empty((1, 7)), np.empty((1, 7))
    for m in range(0, len(q), 7):
        compiled._row_sincos(q, m, row_sines, row_cosines)
        np.testing.assert_array_equal(row_sines[0], sines[m])
        np.testing.assert_array_equal(row_cosines[0], cosines[m])


@pytest.mark.parametrize("name", ipoa.builtin_robot_names())
def test_body_points_equal_the_arms_numpy_kinematics(name) -> None:
    """The metrics' and start points' forward kinematics on the compiled path: every
    capsule's axis and the tip, as ``Arm.compute_body_points``, to the bit."""
    arm = load_arm(name)
    rng = np.random.default_rng(2)
    q = rng.uniform(np.maximum(arm.lower, -np.pi), np.minimum(arm.upper, np.pi), (300, arm.dof))
    expected_segments, expected_tip = arm.compute_body_points(q)
    segments, tip = compiled_path.body_points(arm, q)
    assert segments.shape == expected_segments.shape == (300, len(arm.capsules), 2, 3)
    np.testing.assert_array_equal(segments, expected_segments)
    np.testing.assert_array_equal(tip, expected_tip)
    assert compiled_path.packed_chain(arm) is compiled_path.packed_chain(arm)  # packed once
    assert compiled_path.body_points(arm, q[:0])[0].shape == (0, len(arm.capsules), 2, 3)


@pytest.mark.parametrize("name", ["ipoa6", "ur5", "panda"])
def test_motion_candidates_skip_only_clearances_that_cannot_matter(name) -> None:
    """The metrics' candidates and pair minima, computed where a clearance can matter alone
    (the costly pairs bounded by how far their capsules travel), are those of every
    clearance computed, to the bit: spheres, boxes and cylinders across the motion, the
    floor and the self pairs; the exact level's pairs, none, or all covered; several
    bands and floors; a motion of one configuration."""
    from ipoa.kernels.convex import compute_candidates
    from ipoa.planning.trajectory import Trajectory

    problem = _scene(name, 9, copies=2, rod_radius=0.01)
    model = problem.clearance_model
    ips = problem.straight_line_points(1) + np.random.default_rng(5).normal(0.0, 0.3, (1, problem.dof))
    waypoints = np.vstack([problem.start, np.clip(ips, problem.arm.lower, problem.arm.upper), problem.goal])
    q, _ = compiled_path.motion_samples(Trajectory.from_waypoints(waypoints, problem.arm.limits, "stop"), 2.5e-3, 25)
    segments, _ = compiled_path.body_points(problem.arm, q)
    clearance = compiled_path.segment_clearances(model, segments)
    P = clearance.shape[1]
    assert np.any(clearance < 0) and P > 10
    exact = np.zeros(P, dtype=bool) if problem.exact_model is None else np.array(problem.exact_model.covered_pairs)
    looseness = np.random.default_rng(6).uniform(0.0, 0.02, P)
    for covered in (exact, np.zeros(P, dtype=bool), np.ones(P, dtype=bool)):
        for band, floor in ((2e-3, 0.0), (0.05, 0.0), (0.0, 0.03), (2e-3, -1.0)):
            for rows in (slice(None), slice(0, 1)):
                expected = compute_candidates(np.ascontiguousarray(clearance[rows]), covered, looseness * covered, band, floor)
                bound, index, capsule, rest = compiled_path.motion_candidates(model, segments[rows], covered, looseness * covered, band, floor)
                assert bound == expected[0]
                np.testing.assert_array_equal(index, expected[1])
                np.testing.assert_array_equal(capsule, clearance[rows].reshape(-1)[index])
                np.testing.assert_array_equal(rest, expected[2])
    np.testing.assert_array_equal(compiled_path.motion_candidates(model, segments, exact * False, looseness * 0, 0.0, 0.0)[3], clearance.min(axis=0))


@pytest.mark.parametrize("style", ["stop", "through"])
@pytest.mark.parametrize("name", ["ipoa6", "ur5"])
def test_motion_samples_are_the_trajectorys_own_bit_for_bit(name, style) -> None:
    """The metrics' grid and the paper's samples in one kernel call: the same bits as
    ``Trajectory.sample`` and ``Trajectory.leg_samples`` (a leg that does not move included)."""
    from ipoa.planning.trajectory import Trajectory

    arm = load_arm(name)
    rng = np.random.default_rng(4)
    waypoints = rng.uniform(np.maximum(arm.lower, -np.pi), np.minimum(arm.upper, np.pi), (4, arm.dof))
    waypoints[2] = waypoints[1]
    trajectory = Trajectory.from_waypoints(waypoints, arm.limits, style)
    for dt in (2.5e-3, 0.01):
        q, n_grid = compiled_path.motion_samples(trajectory, dt, 25)
        t, grid = trajectory.sample(dt)
        assert n_grid == len(t)
        np.testing.assert_array_equal(q, np.concatenate([grid, trajectory.leg_samples(25).reshape(-1, arm.dof)]))


@pytest.mark.parametrize("name", ["ipoa6", "ur5"])
def test_motion_metrics_are_those_of_the_numpy_path(name, monkeypatch) -> None:
    """A plan's metrics measured with the kernels (samples, kinematics, clearances) and
    with numpy: the same joint variation, path length and limits, bit for bit, and the
    same clearances to rounding."""
    from ipoa.planning.metrics import PLAN_MEASURE_DT, measure_motion
    from ipoa.planning.trajectory import Trajectory

    problem = _scene(name, 6, copies=2, rod_radius=0.01)
    ips = problem.straight_line_points(2) + np.random.default_rng(8).normal(0.0, 0.3, (2, problem.dof))
    waypoints = np.vstack([problem.start, np.clip(ips, problem.arm.lower, problem.arm.upper), problem.goal])
    trajectory = Trajectory.from_waypoints(waypoints, problem.arm.limits, problem.style)
    measured = {}
    for backend in ("numpy", "compiled"):
        monkeypatch.setenv("IPOA_FITNESS_BACKEND", backend)
        measured[backend] = measure_motion(problem, trajectory, dt=PLAN_MEASURE_DT)
    a, b = measured["numpy"], measured["compiled"]
    assert (a.joint_variation, a.ee_path_length, a.within_joint_limits, a.duration) == (
        b.joint_variation,
        b.ee_path_length,
        b.within_joint_limits,
        b.duration,
    )
    assert list(a.pair_clearances) == list(b.pair_clearances) and len(a.pair_clearances) > 5
    np.testing.assert_allclose(list(b.pair_clearances.values()), list(a.pair_clearances.values()), rtol=0, atol=1e-12)
    assert b.min_clearance == pytest.approx(a.min_clearance, abs=1e-12)


def test_backend_is_checked_and_read_from_the_environment(one_obstacle, monkeypatch) -> None:
    with pytest.raises(UnknownNameError, match="backend"):
        Fitness(one_obstacle, 1, backend="fast")
    monkeypatch.setenv("IPOA_FITNESS_BACKEND", "numpy")
    assert Fitness(one_obstacle, 1).backend == "numpy"
    assert Fitness(one_obstacle, 1, backend="compiled").backend == "compiled"
    monkeypatch.setenv("IPOA_FITNESS_BACKEND", "gpu")
    with pytest.raises(UnknownNameError, match="IPOA_FITNESS_BACKEND|backend"):
        Fitness(one_obstacle, 1)
    monkeypatch.delenv("IPOA_FITNESS_BACKEND")
    assert Fitness(one_obstacle, 1).backend == "auto"


def _ur5_problem() -> Problem:
    from ipoa.peers import peer_scenes

    return peer_scenes("ur5", 1)[0]  # a sphere across the direct move, a floor, self pairs: "auto" takes the kernels


def test_without_numba_the_numpy_path_runs_after_one_warning(one_obstacle, monkeypatch) -> None:
    """Where "auto" takes the kernels (the API) and numba is missing: numpy, after one
    warning; where it takes numpy anyway (the paper's scene planned once), no warning."""
    import sys

    from ipoa.planning.fitness import one_shot

    monkeypatch.setattr(compiled_path, "HAVE_NUMBA", False)
    monkeypatch.setattr(compiled_path, "_warned", False)
    monkeypatch.delenv("IPOA_FITNESS_BACKEND", raising=False)
    monkeypatch.delitem(sys.modules, "ipoa.kernels.compiled", raising=False)  # as in a fresh process
    x = one_obstacle.straight_line_points(1)
    with one_shot(), warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert Fitness(one_obstacle, 1)(x) == Fitness(one_obstacle, 1, backend="numpy")(x)
    assert caught == []
    ur5 = _ur5_problem()
    x = ur5.straight_line_points(1)
    expected = Fitness(ur5, 1, backend="numpy")(x)
    fitness = Fitness(ur5, 1)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        values = [
            fitness(x),
            fitness(x),
            Fitness(ur5, 2)(ur5.straight_line_points(2)),
            Fitness(one_obstacle, 1)(one_obstacle.straight_line_points(1)),
        ]
    assert values[0] == values[1] == expected
    assert [str(w.message) for w in caught] == [compiled_path.MISSING_NUMBA]
    assert "slower" in compiled_path.MISSING_NUMBA
    with pytest.raises(InvalidInputError, match="numba"):
        Fitness(one_obstacle, 1, backend="compiled")(one_obstacle.straight_line_points(1))


def test_without_numba_importable_ipoa_plans_on_numpy_with_one_warning(tmp_path: Path) -> None:
    """A real interpreter where ``import numba`` fails: the planner still plans, the paper's
    scene planned once without a word (it takes numpy anyway), the UR5 after one warning."""
    script = (
        "import sys, warnings; sys.modules['numba'] = None\n"
        "import ipoa\n"
        "from pathlib import Path\n"
        "from ipoa.peers import peer_scenes\n"
        "from ipoa.planning.fitness import one_shot\n"
        "problem = ipoa.load_scene(Path(ipoa.__file__).parent / 'scenes' / 'paper-one.json').to_problem()\n"
        "with warnings.catch_warnings(record=True) as caught:\n"
        "    warnings.simplefilter('always')\n"
        "    with one_shot():\n"
        "        result = ipoa.plan(problem, intermediate_points=1, seed=0)\n"
        "    paper_warnings = sum('numba' in str(w.message) for w in caught)\n"
        "    ur5 = ipoa.plan(peer_scenes('ur5', 1)[0], intermediate_points=1, seed=0)\n"
        "numba_warnings = [w for w in caught if 'numba' in str(w.message)]\n"
        "print(result.success, paper_warnings, type(ur5).__name__, len(numba_warnings))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
        check=False,
        env={**__import__("os").environ, "PYTHONPATH": str(Path(ipoa.__file__).parent.parent)},
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["True", "0", "Plan", "1"]


def test_a_fresh_ipoa_plan_of_the_paper_scene_loads_no_numba_and_plans_as_the_kernels_do(tmp_path: Path, monkeypatch) -> None:
    """``ipoa plan`` on the paper's one-obstacle benchmark scene, in a new interpreter with
    the default back-end: numba is never imported (nor SciPy's linear algebra), and the
    result file is the one the compiled kernels give, but for the plan time."""
    from ipoa.bench import benchmark_cases, scene_data
    from ipoa.io.scene import load_scene, write_result
    from ipoa.planning.planner import plan_with

    case = next(case for case in benchmark_cases(1) if case.name == "paper-1obs-1ip")
    scene_path = tmp_path / "paper-1obs-1ip-00-cmaes-s0.json"
    scene_path.write_text(__import__("json").dumps(scene_data(case.problems[0], case.intermediate_points)))
    script = (
        "import sys\n"
        "from ipoa.cli import main\n"
        f"code = main(['plan', {str(scene_path)!r}, '-o', {str(tmp_path / 'fresh.json')!r}])\n"
        "print(code, 'numba' in sys.modules, 'scipy.linalg' in sys.modules)\n"
    )
    env = {**__import__("os").environ, "PYTHONPATH": str(Path(ipoa.__file__).parent.parent)}
    env.pop("IPOA_FITNESS_BACKEND", None)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=600, cwd=tmp_path, env=env, check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["0", "False", "False"]
    monkeypatch.setenv("IPOA_FITNESS_BACKEND", "compiled")
    scene = load_scene(scene_path)
    write_result(plan_with(scene.to_problem(), scene.settings), tmp_path / "compiled.json")

    def untimed(path: Path) -> Any:
        data = __import__("json").loads(path.read_text())
        data["metrics"].pop("plan_time_s")
        return data

    fresh, kernels = untimed(tmp_path / "fresh.json"), untimed(tmp_path / "compiled.json")
    assert fresh["success"] and fresh == kernels


def test_loading_the_kernels_imports_no_scipy_linalg_and_blas_still_compiles(tmp_path: Path) -> None:
    """The kernels' first use sets up numba's CPU target without ``scipy.linalg`` (0.2 s);
    numba code that needs BLAS still compiles, and imports it then."""
    pytest.importorskip("scipy")
    script = (
        "import sys, numpy as np, numba\n"
        "from ipoa.kernels import compiled\n"
        "compiled.warm_up()\n"
        "before = 'scipy.linalg' in sys.modules\n"
        "dot = numba.njit(lambda a, b: np.dot(a, b))\n"
        "correlate = numba.njit(lambda a, b: np.correlate(a, b))\n"
        "a, b = np.arange(4.0), np.array([0.5, -1.0, 2.0, 3.0])\n"
        "same = dot(a, b) == np.dot(a, b) and np.allclose(correlate(a, b), np.correlate(a, b), rtol=1e-15)\n"
        "print(before, same, 'scipy.linalg' in sys.modules)\n"
    )
    env = {**__import__("os").environ, "PYTHONPATH": str(Path(ipoa.__file__).parent.parent)}
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=600, cwd=tmp_path, env=env, check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["False", "True", "True"]


def test_plans_with_the_compiled_path_are_those_of_the_numpy_path(monkeypatch) -> None:
    """Same scenes, same seeds: the same success and fitness (the terms agree to rounding,
    so the optimiser takes the same decisions)."""
    from ipoa.bench import benchmark_cases

    cases = {case.name: case for case in benchmark_cases(2)}
    for name in ("paper-1obs-1ip", "ur5-2obs-auto"):
        case = cases[name]
        for problem in case.problems:
            results = {}
            for backend in ("numpy", "compiled"):
                monkeypatch.setenv("IPOA_FITNESS_BACKEND", backend)
                results[backend] = ipoa.plan(problem, intermediate_points=case.intermediate_points, seed=0)
            a, b = results["numpy"], results["compiled"]
            assert a.success == b.success
            assert b.metrics.fitness == pytest.approx(a.metrics.fitness, rel=1e-9)
            if b.success:
                assert b.min_clearance >= 0


def test_kernel_constants_mirror_the_numpy_path() -> None:
    from ipoa.collision import clearance
    from ipoa.kernels import distances
    from ipoa.model import kinematics
    from ipoa.planning import certificate

    assert compiled._CULL_ABOVE == clearance._CULL_ABOVE
    assert compiled._DENSE_FRACTION == clearance._DENSE_FRACTION
    assert compiled._SQUARE_SLACK == clearance._SQUARE_SLACK
    assert compiled._POINT_SLACK == clearance._POINT_SLACK
    assert compiled._TOUCH == distances._TOUCH
    assert compiled._NEWTON_TOLERANCE == distances._NEWTON_TOLERANCE
    assert compiled._NEWTON_ITERATIONS == distances._NEWTON_ITERATIONS
    assert compiled._CYLINDER_ITERATIONS == distances._CYLINDER_ITERATIONS
    assert compiled._ZERO == kinematics._ZERO
    assert compiled._SLACK == certificate._SLACK


def test_kernels_without_reference_counting_get_numbas_option_and_cannot_allocate() -> None:
    """``_jit(nrt=False)`` reaches numba: the private option exists in this numba (without
    it those kernels would count references again, silently) and is set on them, and a
    function compiled so cannot allocate an array (numba refuses to type it)."""
    import numba

    assert compiled._HAS_NRT_OPTION
    for kernel in (compiled._forward_samples, compiled._sphere_clearances):
        assert kernel.targetoptions.get("_nrt") is False
    assert compiled.compute_generation.targetoptions.get("_nrt") is True  # it allocates: set, not inherited

    def allocates(n: int) -> np.ndarray:
        return np.zeros(n)

    with pytest.raises(numba.core.errors.TypingError):
        numba.njit(_nrt=False)(allocates)(3)


def test_an_edit_of_any_kernel_module_drops_the_cached_kernels_of_all(tmp_path: Path) -> None:
    """numba checks a cached kernel against its own file only; the stamp of all kernel
    sources makes an edit of one module drop every module's cached kernels, and nothing
    else in the folder."""
    sources = []
    for name in ("compiled.py", "convex.py"):
        (tmp_path / name).write_text("# a kernel module\n")
        sources.append(tmp_path / name)
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    kernels = ["compiled.compute_generation-1.py311.nbi", "compiled.compute_generation-1.py311.1.nbc", "convex._gjk-2.py311.nbi"]
    others = ["compiled.cpython-311.pyc", "distances.f-1.py311.nbi", "notes.txt"]
    for name in kernels + others:
        (cache / name).write_text("x")
    assert compiled.drop_stale_caches(cache, sources)  # no stamp yet: dropped
    assert sorted(p.name for p in cache.iterdir()) == sorted(others + [compiled._STAMP])
    for name in kernels:
        (cache / name).write_text("x")
    assert not compiled.drop_stale_caches(cache, sources)  # the same sources: kept
    assert all((cache / name).exists() for name in kernels)
    (tmp_path / "convex.py").write_text("# a kernel module, edited\n")
    assert compiled.drop_stale_caches(cache, sources)  # one module edited: every module's dropped
    assert not any((cache / name).exists() for name in kernels)
    assert all((cache / name).exists() for name in others)
    assert compiled._cache_folder() is None or compiled._STAMP in {p.name for p in compiled._cache_folder().iterdir()}


def test_a_read_only_install_caches_in_the_user_folder_or_compiles_in_memory(tmp_path: Path) -> None:
    """Where the package folder is not writable numba caches in the user's cache folder;
    where no folder is, the kernels still load, without a cache (compiled in memory)."""
    script = (
        "import sys, numba.core.caching as caching\n"
        "def refuse(self):\n"
        "    raise PermissionError('read-only')\n"
        "original = caching._CacheLocator.ensure_cache_path\n"
        "caching.InTreeCacheLocator.ensure_cache_path = refuse\n"
        "if sys.argv[1] == 'nowhere':\n"
        "    caching._CacheLocator.ensure_cache_path = refuse\n"
        "from ipoa.kernels import compiled\n"
        "cache = compiled.compute_generation._cache\n"
        "print(type(cache).__name__, getattr(cache, '_cache_path', '-'), compiled.is_cached())\n"
    )
    env = {**__import__("os").environ, "PYTHONPATH": str(Path(ipoa.__file__).parent.parent), "XDG_CACHE_HOME": str(tmp_path)}
    env.pop("NUMBA_CACHE_DIR", None)
    lines = {}
    for where in ("user", "nowhere"):
        out = subprocess.run([sys.executable, "-c", script, where], capture_output=True, text=True, timeout=300, cwd=tmp_path, env=env, check=False)
        assert out.returncode == 0, out.stderr
        lines[where] = out.stdout.split()
    assert lines["user"][0] == "FunctionCache" and lines["user"][1].startswith(str(tmp_path))
    assert lines["user"][2] == "False"  # an empty cache folder: the first call would compile
    assert lines["nowhere"] == ["NullCache", "-", "False"]


@pytest.mark.parametrize("gaps, kinds", [((0.2, 0.5), (0, 1, 2)), ((0.1, 0.2), (1,))])
def test_compiled_culled_bounds_equal_numpy_where_every_obstacle_is_far(gaps: tuple, kinds: tuple) -> None:
    """The paper arm (no self pairs, no floor) among eight obstacles kept clear of its
    motion (all kinds 20-50 cm away, or boxes 10-20 cm away, near enough for the per-element
    box culling; centre distances, both): the smallest clearance is a culled lower bound, the same in both paths."""
    from ipoa.experiments.ip_count import random_on_path_problem

    base = random_on_path_problem(0, 1)
    rng = np.random.default_rng(8)
    n = 1
    X = base.straight_line_points(n)[None] + rng.normal(0.0, 0.02, (8, n, base.dof))
    probe = Fitness(Problem(base.arm, base.start, base.goal, []), n)
    segments, _ = base.arm.compute_body_points(probe.sample_configurations(X))
    points = (
        (segments[..., 0, :, None] * np.linspace(0, 1, 20) + segments[..., 1, :, None] * (1 - np.linspace(0, 1, 20))).swapaxes(-1, -2).reshape(-1, 3)
    )
    obstacles: list = []
    while len(obstacles) < 8:
        centre = rng.uniform(-0.8, 0.8, 3)
        gap = np.min(np.linalg.norm(points - centre, axis=1))
        if not gaps[0] < gap < gaps[1]:
            continue
        kind = kinds[len(obstacles) % len(kinds)]
        size = 0.05
        obstacles.append(
            Sphere(centre, size)
            if kind == 0
            else Box(centre, [size] * 3, _random_unit_quaternion(rng))
            if kind == 1
            else Cylinder(centre, size, 0.1, _random_unit_quaternion(rng))
        )
    problem = Problem(base.arm, base.start, base.goal, obstacles, base.rod_radius)
    assert len(problem.clearance_model.obstacles) > 6
    for between in (False, True):
        terms, _ = _assert_same_terms(problem, n, X, between_samples=between)
        exact = Fitness(problem, n).compute_clearances(X).min(axis=(1, 2))
        assert np.all(terms.min_clearance < exact - 1e-3)  # bounds, not the exact values
        assert np.all(terms.penalty == 0)


@pytest.mark.parametrize("name", ["ipoa6", "ur5", "panda", "z1"])
def test_compiled_interval_bounds_equal_the_certificates_numpy_bounds(name: str, monkeypatch) -> None:
    """certificate._Bounder.bound on random intervals of both styles' trajectories, with
    every obstacle type, the floor and self pairs: the same bounds and midpoint clearances;
    and certify() gives the same certificate."""
    from ipoa.planning.certificate import _Bounder, certify
    from ipoa.planning.trajectory import Trajectory

    for style, n in (("stop", 1), ("through", 2)):
        problem = _scene(name, 11, copies=1 if name != "ur5" else 3, rod_radius=0.01, style=style)
        rng = np.random.default_rng(4)
        ips = problem.straight_line_points(n) + rng.normal(0.0, 0.2, (n, problem.dof))
        trajectory = Trajectory.from_waypoints(np.vstack([problem.start, ips, problem.goal]), problem.arm.limits, style)
        bounder = _Bounder(problem, trajectory)
        if style == "through":
            assert np.any(bounder.turning != 0)  # the variation's roots are exercised
        M = 200
        leg = rng.integers(0, trajectory.n_legs, M)
        T = trajectory.durations[leg]
        t0 = rng.uniform(0, 1, M) * T
        t1 = np.minimum(t0 + rng.uniform(0, 0.3, M) * T, T)
        results = {}
        for backend in ("numpy", "compiled"):
            monkeypatch.setenv("IPOA_FITNESS_BACKEND", backend)
            results[backend] = (bounder.bound(leg, t0, t1), certify(problem, trajectory))
        (lb, clearance), certificate = results["numpy"]
        (lb_c, clearance_c), certificate_c = results["compiled"]
        # The midpoints and variations the exact level is given come from the kernel, to the
        # bit, and so do the elements it is to bound (covered, capsule bound below exact_below).
        q_mid, variation = bounder._midpoints_and_variation(leg, t0, t1)
        capsule_lb, _, q_mid_c, variation_c, elements = compiled_path.bound_intervals(bounder, leg, t0, t1)
        np.testing.assert_array_equal(q_mid_c, q_mid)
        np.testing.assert_array_equal(variation_c, variation)
        assert variation.shape == (M, bounder.v_depth)
        covered = problem.exact_model.covered_pairs if problem.exact_model is not None else np.zeros(capsule_lb.shape[1], dtype=bool)
        np.testing.assert_array_equal(elements, np.flatnonzero((capsule_lb < bounder.exact_below) & covered))
        assert (len(elements) > 0) == (name != "ipoa6")
        np.testing.assert_allclose(lb_c, lb, rtol=0, atol=1e-12)
        np.testing.assert_allclose(clearance_c, clearance, rtol=0, atol=1e-12)
        assert np.any(clearance < 0)  # penetrations too
        assert certificate_c.intervals == certificate.intervals and certificate_c.pair == certificate.pair
        assert certificate_c.min_clearance_lower_bound == pytest.approx(certificate.min_clearance_lower_bound, abs=1e-12)


def test_bench_compares_the_two_paths_side_by_side() -> None:
    from ipoa.bench import benchmark_cases, compare_backends, format_backends

    cases = benchmark_cases(1)
    results = compare_backends([cases[0], cases[3]], (0,), repeat=3)
    assert set(results["generations"]) == {"ipoa6, 1 sphere, 1 IP", "ur5, 2 spheres + floor, 1 IP"}
    for row in results["generations"].values():
        assert row["configurations"] == row["population"] * (2 * 24 + 1)  # one IP: two legs of 25 samples
        assert row["numpy_s"] > 0 and row["compiled_s"] > 0 and row["ratio"] == pytest.approx(row["numpy_s"] / row["compiled_s"])
    for row in results["plans"].values():
        assert row["numpy"]["success_rate"] == row["compiled"]["success_rate"]
        assert row["largest_fitness_difference"] < 1e-9
    text = "\n".join(format_backends(results))
    assert "paper-1obs-1ip" in text and "ur5-2obs-auto" in text and "us/cfg" in text


def _prismatic_arm() -> ipoa.Arm:
    """A four-joint chain no built-in arm has: an unaligned revolute base joint, an
    unaligned prismatic joint, then RY and RZ, with four capsules and two self pairs."""
    import pinocchio as pin

    from ipoa.model.arm import Arm
    from ipoa.model.capsules import Capsule
    from ipoa.model.limits import KinematicLimits

    model = pin.Model()
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    j1 = model.addJoint(0, pin.JointModelRevoluteUnaligned(axis), pin.SE3(pin.utils.rpyToMatrix(0.1, 0.2, 0.3), np.array([0.0, 0, 0.2])), "r")
    j2 = model.addJoint(j1, pin.JointModelPrismaticUnaligned(np.array([1.0, 1.0, 0.0]) / np.sqrt(2)), pin.SE3(np.eye(3), np.array([0, 0.3, 0])), "p")
    j3 = model.addJoint(j2, pin.JointModelRY(), pin.SE3(pin.utils.rpyToMatrix(-0.4, 0.0, 1.0), np.array([0.2, 0, 0])), "ry")
    j4 = model.addJoint(j3, pin.JointModelRZ(), pin.SE3(np.eye(3), np.array([0.0, 0, 0.25])), "rz")
    for k, joint in enumerate((j1, j2, j3, j4), 1):
        model.addFrame(pin.Frame(f"l{k}", joint, 0, pin.SE3.Identity(), pin.FrameType.BODY))
    capsules = (
        Capsule("c1", "l1", np.zeros(3), np.array([0.0, 0.3, 0.0]), 0.03),
        Capsule("c2", "l2", np.zeros(3), np.array([0.2, 0.0, 0.0]), 0.03),
        Capsule("c3", "l3", np.zeros(3), np.array([0.0, 0.0, 0.25]), 0.02),
        Capsule("c4", "l4", np.zeros(3), np.array([0.15, 0.0, 0.0]), 0.02),
    )
    lower, upper = np.array([-np.pi, -0.2, -2.0, -2.0]), np.array([np.pi, 0.3, 2.0, 2.0])
    return Arm("prismatic4", model, ("r", "p", "ry", "rz"), lower, upper, KinematicLimits.from_velocity(np.ones(4)), "l4", capsules, ((0, 2), (0, 3)))


def test_compiled_paths_equal_numpy_on_a_chain_with_a_prismatic_joint(monkeypatch) -> None:
    from ipoa.planning.certificate import _Bounder
    from ipoa.planning.trajectory import Trajectory

    arm = _prismatic_arm()
    assert arm.kinematics.prismatic.any() and arm.kinematics.depth == 4
    for style, n in (("stop", 1), ("through", 2)):
        problem = _scene(arm, 2, rod_radius=0.01, style=style)
        X = _batch(problem, n, 12, seed=3)
        terms, _ = _assert_same_terms(problem, n, X, safety_margin=0.01)
        assert np.any(terms.penalty > 0)
        ips = problem.straight_line_points(n) + np.random.default_rng(5).normal(0.0, 0.2, (n, problem.dof))
        trajectory = Trajectory.from_waypoints(np.vstack([problem.start, np.clip(ips, arm.lower, arm.upper), problem.goal]), arm.limits, style)
        bounder = _Bounder(problem, trajectory)
        rng = np.random.default_rng(6)
        leg = rng.integers(0, trajectory.n_legs, 100)
        t0 = rng.uniform(0, 1, 100) * trajectory.durations[leg]
        t1 = np.minimum(t0 + 0.2 * trajectory.durations[leg], trajectory.durations[leg])
        bounds = {}
        for backend in ("numpy", "compiled"):
            monkeypatch.setenv("IPOA_FITNESS_BACKEND", backend)
            bounds[backend] = bounder.bound(leg, t0, t1)
        for computed, expected in zip(bounds["compiled"], bounds["numpy"]):
            np.testing.assert_allclose(computed, expected, rtol=0, atol=1e-12)
        q = np.clip(problem.straight_line_points(40) + rng.normal(0.0, 0.3, (40, problem.dof)), arm.lower, arm.upper)
        for computed, expected in zip(compiled_path.body_points(arm, q), arm.compute_body_points(q)):
            np.testing.assert_allclose(computed, expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_candidates_the_exact_level_changes_get_the_numpy_terms(name: str) -> None:
    """The candidates the kernel marks as touched by the exact level (their samples under the
    safety margin, none surely so) are finished from the kernel's own clearances, refined on
    the link geometry: the same terms as the numpy path, which refines its own (peer scenes:
    spheres across the move and a floor; candidates scattered about the straight line)."""
    from ipoa.peers import peer_scenes

    touched = 0
    for k, problem in enumerate(peer_scenes(name, 2)):
        assert problem.exact_model is not None
        X = problem.straight_line_points(1) + np.random.default_rng(k).normal(0.0, 0.6, (48, 1, problem.dof))
        X = np.clip(X, problem.arm.lower, problem.arm.upper)
        for margin in (0.0, 0.02):
            _assert_same_terms(problem, 1, X, safety_margin=margin)
            touched += int(compiled_path.evaluate_fitness(Fitness(problem, 1, backend="compiled", safety_margin=margin), X)[5].sum())
    assert touched > 0


def _exact_level_scenes() -> dict[str, Problem]:
    """The UR5 and Panda peer scenes 0 and 1 (spheres, the floor, self pairs; meshes as
    hulls) and a MotionBenchMaker bookshelf (boxes about the Panda's hand), by name."""
    from ipoa.peers import peer_scenes

    shelf = ipoa.load_scene(Path(__file__).parent / "scenes" / "mbm" / "bookshelf_small_panda-09.json").to_problem()
    return {"ur5": peer_scenes("ur5", 2), "panda": peer_scenes("panda", 2), "mbm": [shelf]}


def _candidates(problem: Problem, n: int, seed: int) -> np.ndarray:
    """48 candidates scattered about the straight line (many touch something)."""
    X = problem.straight_line_points(n) + np.random.default_rng(seed).normal(0.0, 0.6, (48, n, problem.dof))
    return np.clip(X, problem.arm.lower, problem.arm.upper)


@pytest.mark.parametrize("scene", ["ur5", "panda", "mbm"])
def test_the_compiled_exact_level_gives_the_terms_of_the_numpy_glue(scene: str, monkeypatch) -> None:
    """The touched candidates, refined in the kernel (ipoa.kernels.exact_terms, with Coal for
    the rows it leaves to the reference), get the terms the numpy glue gives them
    (Fitness._exact_rows: sampled again, ExactModel.refine with the compiled GJK and Coal,
    Fitness._penalty) to 1e-12, with the same elements counted; the untouched ones keep the
    capsules' terms; rest-to-rest samples of the kernel are sample_configurations' to the
    bit (pass-through ones are taken from it); one compiled signature."""
    import dataclasses

    from ipoa.kernels import exact_terms
    from ipoa.planning.fitness import FitnessTerms

    exact_terms.warm_up()
    refined = measured = 0
    for k, stopping in enumerate(_exact_level_scenes()[scene]):
        for n, margin, between, style in ((1, 0.0, True, "stop"), (2, 0.02, True, "stop"), (1, 0.01, False, "stop"), (2, 0.01, True, "through")):
            problem = stopping if style == "stop" else dataclasses.replace(stopping, style=style)
            exact = problem.exact_model
            assert exact is not None and exact.backend == "compiled"
            fitness = Fitness(problem, n, backend="compiled", safety_margin=margin, between_samples=between)
            X = _candidates(problem, n, seed=10 * k + n)
            out = compiled_path.evaluate_fitness(fitness, X)
            terms, (touched, clearance, travel, samples) = FitnessTerms(*out[:5]), out[5:]
            if style == "stop":
                np.testing.assert_array_equal(samples, fitness.sample_configurations(X))
            before, by_coal, asked = exact.elements, exact.coal_distances, []

            def counted_coal(rows: np.ndarray, *rest: Any, by_coal: Any = by_coal, asked: list = asked) -> np.ndarray:
                asked.append(len(rows))
                return by_coal(rows, *rest)

            with monkeypatch.context() as patch:
                patch.setattr(exact, "coal_distances", counted_coal)
                ours = fitness._with_exact_level(X, terms, touched, clearance, travel, samples)
            counted = exact.elements - before
            measured += sum(asked)
            for name in TERMS:
                np.testing.assert_array_equal(getattr(ours, name)[~touched], getattr(terms, name)[~touched])
            if touched.any():
                numpy_glue = fitness._exact_rows(X, terms, np.flatnonzero(touched), clearance, travel)
                assert exact.elements - before - counted == counted  # the glue refined as many elements
                for name in TERMS:
                    np.testing.assert_allclose(getattr(ours, name), getattr(numpy_glue, name), rtol=1e-12, atol=1e-12, err_msg=name)
            # And the whole evaluation is the numpy back-end's.
            _assert_same_terms(problem, n, X, safety_margin=margin, between_samples=between)
            refined += int(touched.sum())
    assert refined > 0
    if scene == "mbm":
        assert measured > 0  # Coal's EPA measured overlaps of the hand's hulls and the shelf's boxes
    assert len(exact_terms.compute_exact_terms.signatures) == 1


def test_the_exact_levels_sums_are_numpys_to_the_bit() -> None:
    """The kernel sums depths in numpy's pairwise order (blocks of 128 with eight running
    sums, halves split at multiples of eight), so its penalties are the numpy path's bits."""
    from ipoa.kernels import exact_terms

    rng = np.random.default_rng(3)
    for n in (1, 7, 8, 9, 16, 127, 128, 129, 136, 255, 256, 257, 1000, 4099, 70001):
        x = np.maximum(rng.normal(size=n) * 10.0 ** rng.uniform(-6, 3, size=n), 0.0)
        assert exact_terms._numpy_sum(x, n) == x.sum(), n


@pytest.mark.parametrize("scene", ["ur5", "panda", "mbm"])
def test_the_compiled_exact_level_agrees_with_the_coal_back_end(scene: str, monkeypatch) -> None:
    """The fitness with the compiled exact level against the same fitness whose exact level is
    Coal's alone (ExactModel(backend="coal"), the reference, through the numpy glue): the
    same candidates collide, the smallest clearances agree within test_convex_kernels'
    OVERLAP (1e-6 m: Coal's EPA against an exact depth; separated shapes within 1e-9 m), and
    the penalties within the penalty weight times that for each element refined (each enters
    the sums at most five times: its sample and four between-sample estimates)."""
    import dataclasses

    elements = 0
    for k, problem in enumerate(_exact_level_scenes()[scene]):
        monkeypatch.setenv("IPOA_FITNESS_BACKEND", "numpy")
        by_coal = dataclasses.replace(problem)  # its exact level built on Coal
        monkeypatch.delenv("IPOA_FITNESS_BACKEND")
        assert by_coal.exact_model.backend == "coal" and problem.exact_model.backend == "compiled"
        for n, margin, between in ((1, 0.0, True), (2, 0.02, True), (1, 0.01, False)):
            X = _candidates(problem, n, seed=10 * k + n)
            before = problem.exact_model.elements
            ours = Fitness(problem, n, backend="compiled", safety_margin=margin, between_samples=between).evaluate(X)
            refined = problem.exact_model.elements - before
            reference = Fitness(by_coal, n, backend="compiled", safety_margin=margin, between_samples=between).evaluate(X)
            np.testing.assert_array_equal(ours.min_clearance < margin, reference.min_clearance < margin)
            np.testing.assert_allclose(ours.min_clearance, reference.min_clearance, rtol=0, atol=1e-6)
            np.testing.assert_allclose(ours.penalty, reference.penalty, rtol=0, atol=problem.collision_weight * 5e-6 * max(refined, 1))
            elements += refined
    assert elements > 0


def test_a_first_compile_says_so_before_and_how_long_it_took_after(monkeypatch) -> None:
    """Where numba's cache lacks the kernels, ``prepare`` tells the user before compiling
    and how long it took after; with them cached, it says nothing."""
    said: list[str] = []
    compiled.prepare(said.append)  # compiled (and cached) here if no test did before
    said.clear()
    assert compiled.prepare(said.append) >= 0.0 and said == []
    monkeypatch.setattr(compiled, "is_cached", lambda: False)
    seconds = compiled.prepare(said.append)
    assert len(said) == 2 and said[0].startswith("compiling kernels (once")
    assert said[1] == f"compiled the kernels in {seconds:.0f} s"
