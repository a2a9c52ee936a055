"""The paper's fitness: batched against the Pinocchio + Coal reference, and its terms."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import ipoa
from ipoa.planning.fitness import Fitness


@pytest.mark.parametrize("n", [1, 2])
@pytest.mark.parametrize("density", [1, 3])
def test_batched_equals_reference(one_obstacle, rng, n, density):
    p = one_obstacle
    fitness = Fitness(p, n, collision_density=density)
    X = rng.uniform(p.arm.lower, p.arm.upper, (6, n, p.dof))
    fast, ref = fitness.evaluate(X), fitness.evaluate_reference(X)
    for term in ("total", "joint_variation", "path_length", "penalty", "min_clearance"):
        np.testing.assert_allclose(getattr(fast, term), getattr(ref, term), atol=1e-9, rtol=0, err_msg=term)


@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_culled_batched_fitness_equals_the_reference_on_urdf_arms(robot, rng):
    """Seven spheres (enough for the obstacles to be culled too), a floor and
    self-collision pairs, with candidates near and into them: the batched path computes
    exact distances only where a penalty can see them, and gets the same fitness as
    Pinocchio + Coal everywhere."""
    from ipoa.peers import peer_scenes

    p = peer_scenes(robot, 1)[0]  # a sphere across the direct move, and a floor
    while len(p.obstacles) < 7:  # more spheres around the arm, off its start and goal
        angle, height = rng.uniform(0, 2 * np.pi), rng.uniform(0.2, 0.9)
        try:
            p = dataclasses.replace(p, obstacles=[*p.obstacles, ipoa.Sphere([0.7 * np.cos(angle), 0.7 * np.sin(angle), height], 0.05)])
        except ipoa.CollisionError:
            continue
    fitness = Fitness(p, 1)
    padded = dataclasses.replace(p, obstacles=[ipoa.Sphere(o.center, o.radius + 0.02) for o in p.obstacles])
    solved = ipoa.plan(padded, intermediate_points=1, seed=0).intermediate_points  # clear by ~2 cm
    X = np.concatenate([solved + rng.normal(0.0, 0.01, (4, 1, p.dof)), p.straight_line_points(1) + rng.normal(0.0, 0.6, (4, 1, p.dof))])
    X = np.clip(X, p.arm.lower, p.arm.upper)
    fast, ref = fitness.evaluate(X), fitness.evaluate_reference(X)
    assert (ref.penalty > 0).any() and (ref.penalty == 0).any()
    for term in ("total", "penalty"):
        np.testing.assert_allclose(getattr(fast, term), getattr(ref, term), atol=1e-7, rtol=0, err_msg=term)
    assert np.all(fast.min_clearance <= ref.min_clearance + 1e-9)
    colliding = ref.min_clearance < 0
    np.testing.assert_allclose(fast.min_clearance[colliding], ref.min_clearance[colliding], atol=1e-9, rtol=0)


@pytest.mark.parametrize("robot", ["ur5", "panda"])
@pytest.mark.parametrize("settings", [{}, {"collision_density": 2}, {"safety_margin": 0.01}, {"samples_per_leg": 2}])
def test_culled_fitness_equals_the_exact_one(robot, settings, rng):
    """Tighter than against Coal, on boxes too: the batched fitness (culled) against the
    same terms from every clearance computed exactly, over near, far and colliding
    candidates, with 0-2 intermediate points."""
    from ipoa.peers import peer_scenes

    p = peer_scenes(robot, 4)[3]
    boxes = [ipoa.Box([0.5 * np.cos(a), 0.5 * np.sin(a), 0.3], [0.1, 0.2, 0.05]) for a in np.linspace(0.5, 5.5, 4)]
    for box in boxes:
        try:
            p = dataclasses.replace(p, obstacles=[*p.obstacles, box])
        except ipoa.CollisionError:
            continue
    assert len(p.obstacles) > 6  # obstacles are culled too
    from ipoa.planning.planner import search_box

    lower, upper = search_box(p)
    for n in (0, 1, 2):
        fitness = Fitness(p, n, **settings)
        line = p.straight_line_points(n)
        X = np.concatenate([line + rng.normal(0.0, scale, (6, n, p.dof)) for scale in (0.05, 0.3, 1.0)])
        X = np.clip(X, lower, upper) if n else X[:1]
        fast = fitness.evaluate(X)
        q = fitness.sample_configurations(X)
        segments, tip = p.arm.compute_body_points(q)
        exact = fitness._terms(q, tip, segments, fitness._exact_step(q, p.clearance_model.compute(segments)))
        np.testing.assert_allclose(fast.total, exact.total, atol=1e-9, rtol=0)
        np.testing.assert_allclose(fast.penalty, exact.penalty, atol=1e-9, rtol=0)


def test_between_sample_estimate_by_hand(one_obstacle):
    """e_k is the largest of the Lipschitz bound and the two secants (neighbours capped at
    their thresholds), on made-up clearances of one pair."""
    fitness = Fitness(one_obstacle, 0)
    K = 4
    q, tip, segments = np.zeros((1, K, 6)), np.zeros((1, K, 3)), np.zeros((1, K, 1, 2, 3))

    def terms(c, s):
        return fitness._terms(q, tip, segments, np.array(c, dtype=float).reshape(1, K, 1), np.array(s, dtype=float).reshape(1, K - 1, 1))

    # Passing at 5-6 cm in 13 cm steps: the Lipschitz bound alone says -1.5 cm, the
    # secants 4 cm (the smallest estimate).
    passing = terms([0.06, 0.05, 0.05, 0.06], [0.13, 0.13, 0.13])
    assert passing.penalty[0] == 0.0 and passing.min_clearance[0] == pytest.approx(0.04, abs=1e-12)
    # Into an obstacle: the sample at -2 cm, the estimates -8.5 cm (Lipschitz, step 1) and
    # -3.5 cm (Lipschitz, step 2; the secants are lower there); step 0 is clear (secant 5 cm).
    into = terms([0.2, 0.05, -0.02, 0.2], [0.2, 0.2, 0.25])
    w = one_obstacle.collision_weight
    assert into.penalty[0] == pytest.approx(w * (0.02 + 0.085 + 0.035) + fitness.collision_offset, abs=1e-9)
    assert into.min_clearance[0] == pytest.approx(-0.085, abs=1e-12)


@pytest.mark.parametrize("backend", ["compiled", "numpy"])
@pytest.mark.parametrize("robot", ["ipoa6", "ur5"])
def test_waypoints_give_the_terms_of_their_intermediate_points(robot, backend, one_obstacle, rng):
    """``evaluate_waypoints`` (the optimiser's objective, unchecked) is ``evaluate`` of the
    waypoints' intermediate points, bit for bit, on both back-ends (the UR5 with its exact level)."""
    if robot == "ipoa6":
        p = one_obstacle
    else:
        arm = ipoa.load_arm(robot)
        start, goal = np.array([0.8, -1.3, 1.8, -1.7, -1.6, 0.0]), np.array([-1.2, -1.6, 1.8, -1.7, -1.6, 0.0])
        middle = arm.compute_body_points(0.5 * (start + goal))[1]
        p = ipoa.Problem(arm, start, goal, [ipoa.Sphere(middle - [0.0, 0.0, 0.15], 0.08)], floor=ipoa.Floor(-0.005))
    for n, margin in ((1, 0.0), (2, 0.01)):
        fitness = Fitness(p, n, safety_margin=margin, backend=backend)
        ips = p.straight_line_points(n) + rng.normal(0.0, 0.4, (9, n, p.dof))
        waypoints = np.concatenate([np.broadcast_to(p.start, (9, 1, p.dof)), ips, np.broadcast_to(p.goal, (9, 1, p.dof))], axis=1)
        by_points, by_waypoints = fitness.evaluate(ips), fitness.evaluate_waypoints(waypoints)
        for field in dataclasses.fields(by_points):
            assert getattr(by_waypoints, field.name).tobytes() == getattr(by_points, field.name).tobytes(), field.name


def test_single_candidate_call_and_shapes(one_obstacle):
    p = one_obstacle
    fitness = Fitness(p, 1)
    ip = p.straight_line_points(1)
    value = fitness(ip)
    assert isinstance(value, float)
    assert fitness(ip[None]).shape == (1,)
    with pytest.raises(ipoa.InvalidInputError, match="intermediate_points"):
        fitness(np.zeros((2, p.dof)))


def test_direct_move_terms(one_obstacle):
    p = one_obstacle
    fitness = Fitness(p, 0)
    terms = fitness.evaluate(np.zeros((1, 0, p.dof)))
    # Straight joint-space line: J is exactly the summed |goal - start|.
    assert terms.joint_variation[0] == pytest.approx(np.abs(p.goal - p.start).sum(), abs=1e-12)
    # The demo obstacle sits across the direct move: penalised.
    assert terms.min_clearance[0] < 0 and terms.penalty[0] > fitness.collision_offset


def test_ip_on_the_straight_line_reproduces_the_direct_move(one_obstacle):
    p = one_obstacle
    direct = Fitness(p, 0).evaluate(np.zeros((1, 0, p.dof)))
    one = Fitness(p, 1).evaluate(p.straight_line_points(1)[None])
    assert one.joint_variation[0] == pytest.approx(direct.joint_variation[0], abs=1e-12)
    # Same path, sampled at other points: the polyline lengths agree closely.
    assert one.path_length[0] == pytest.approx(direct.path_length[0], rel=1e-2)


def test_penalty_grows_with_penetration(arm):
    start = np.array([-1.2, 0.5, -2.3, 0.3, 0.4, 0.0])
    goal = np.array([1.2, 0.9, -2.5, -0.3, -0.2, 0.5])
    values = []
    for radius in (0.02, 0.05, 0.08):
        p = ipoa.Problem(arm, start, goal, [ipoa.Sphere([0.544, 0.0, 0.25], radius)], rod_radius=0.01)
        values.append(Fitness(p, 0).evaluate(np.zeros((1, 0, 6))).penalty[0])
    assert values[0] < values[1] < values[2]


def test_collision_free_candidates_rank_above_colliding_ones(one_obstacle, rng):
    p = one_obstacle
    fitness = Fitness(p, 1)
    X = rng.uniform(p.arm.lower, p.arm.upper, (400, 1, p.dof))
    terms = fitness.evaluate(X)
    free = terms.min_clearance >= 0
    assert free.any() and (~free).any()
    assert terms.total[free].max() < terms.total[~free].min()
    np.testing.assert_array_equal(terms.penalty[free], 0.0)


def test_weights(one_obstacle):
    p = one_obstacle
    ip = p.straight_line_points(1)
    base = Fitness(p, 1).evaluate(ip)
    weights = np.arange(1.0, 7.0)
    weighted = ipoa.Problem(p.arm, p.start, p.goal, p.obstacles, p.rod_radius, joint_weights=weights, path_weight=3.0)
    t = Fitness(weighted, 1).evaluate(ip)
    per_joint = np.abs(ip[0] - p.start) + np.abs(p.goal - ip[0])
    assert t.joint_variation[0] == pytest.approx(per_joint @ weights)
    assert t.path_length[0] == pytest.approx(base.path_length[0])
    assert t.total[0] - t.penalty[0] == pytest.approx(per_joint @ weights + 3.0 * base.path_length[0])


def test_non_finite_candidates_are_refused(one_obstacle):
    fitness = ipoa.Fitness(one_obstacle, 1)
    candidate = np.full((1, one_obstacle.dof), 0.1)
    candidate[0, 2] = np.nan
    with pytest.raises(ipoa.InvalidInputError, match=r"^intermediate_points: must be finite numbers"):
        fitness(candidate)


def test_fitness_arguments_are_checked(one_obstacle):
    with pytest.raises(ipoa.InvalidInputError, match=r"^problem: "):
        ipoa.Fitness("ipoa6", 1)
    for bad in (0, 2.7, "5"):
        with pytest.raises(ipoa.InvalidInputError, match=r"^samples_per_leg: "):
            ipoa.Fitness(one_obstacle, 1, samples_per_leg=bad)


def _ur5_problem() -> ipoa.Problem:
    from ipoa.peers import peer_scenes

    return peer_scenes("ur5", 1)[0]  # a sphere across the direct move, a floor, self pairs, the exact level


def test_auto_takes_the_kernels_except_for_small_problems_planned_once(one_obstacle, monkeypatch):
    """``backend="auto"`` takes the kernels for every problem in the API; in a process that
    plans once (``one_shot``, as ``ipoa plan`` is) only where the work pays for their load:
    not for the paper's one-sphere scene (98 pair checks a candidate), but for a UR5 scene
    and for the paper scene checked at 5x the samples, and for every problem once the kernels
    are loaded; every fitness of a plan alike (a refinement's denser one too)."""
    import importlib.util
    import sys

    from ipoa.planning.fitness import KERNEL_WORK, kernel_work, kernels_pay_off, kernels_wanted, one_shot

    monkeypatch.delenv("IPOA_FITNESS_BACKEND", raising=False)
    ur5 = _ur5_problem()
    dense = dataclasses.replace(one_obstacle, collision_density=5)
    assert kernel_work(one_obstacle) == 98 <= KERNEL_WORK
    assert kernel_work(dense) == 482 > KERNEL_WORK
    assert kernel_work(ur5) == 1470 > KERNEL_WORK  # 30 pairs: 8 capsule-sphere, 6 floor, 16 self
    have_numba = importlib.util.find_spec("numba") is not None

    def check(*takes_kernels: bool) -> None:
        for problem, takes in zip((one_obstacle, dense, ur5), takes_kernels):
            assert Fitness(problem, 1).backend == "auto"
            assert Fitness(problem, 1).uses_kernels is takes
            assert Fitness(problem, 2, collision_density=8, safety_margin=0.01).uses_kernels is takes
            assert kernels_wanted(problem) is (takes and have_numba)

    check(True, True, True)
    monkeypatch.delitem(sys.modules, "ipoa.kernels.compiled", raising=False)  # as in a fresh process
    assert [kernels_pay_off(p) for p in (one_obstacle, dense, ur5)] == [False, True, True]
    with one_shot():
        check(False, True, True)
        monkeypatch.setitem(sys.modules, "ipoa.kernels.compiled", sys.modules["ipoa"])  # loaded: nothing left to pay
        assert kernels_pay_off(one_obstacle)
        check(True, True, True)
    monkeypatch.delitem(sys.modules, "ipoa.kernels.compiled")
    check(True, True, True)  # the scope ends with the block


def test_the_environment_and_the_argument_override_the_rule(one_obstacle, monkeypatch):
    import importlib.util

    from ipoa.planning.fitness import kernels_wanted, prepare_kernels

    ur5 = _ur5_problem()
    monkeypatch.setenv("IPOA_FITNESS_BACKEND", "numpy")
    assert not Fitness(ur5, 1).uses_kernels and not kernels_wanted(ur5)
    assert prepare_kernels(problem=ur5) == 0.0 and prepare_kernels() == 0.0 and not kernels_wanted()
    if importlib.util.find_spec("numba") is not None:
        assert Fitness(ur5, 1, backend="compiled").uses_kernels  # the argument before the environment
        monkeypatch.setenv("IPOA_FITNESS_BACKEND", "compiled")
        assert Fitness(one_obstacle, 1).uses_kernels and kernels_wanted(one_obstacle)
    assert not Fitness(one_obstacle, 1, backend="numpy").uses_kernels
    monkeypatch.setenv("IPOA_FITNESS_BACKEND", "auto")
    assert Fitness(one_obstacle, 1).uses_kernels and Fitness(ur5, 1).uses_kernels
    assert kernels_wanted() is (importlib.util.find_spec("numba") is not None)  # no problem: they may be used


@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_lower_bounds_stay_below_the_fitness_and_rule_out_most_start_points(robot, rng):
    """Fitness.compute_lower_bounds on start points as the planner draws them (uniform in its box,
    and near the straight line), on both paths and under margins, densities, the paper's
    fitness, pass-through legs and other sample counts: never above the fitness, above its
    best for some rows (most, under the planner's own settings), and at the collision
    offset for rows sure to collide."""
    from ipoa.peers import peer_scenes
    from ipoa.planning.planner import search_box

    base = peer_scenes(robot, 2)[1]
    for settings, style in (
        ({}, "stop"),
        ({"safety_margin": 0.01, "collision_density": 2}, "stop"),
        ({"between_samples": False}, "through"),
        ({"samples_per_leg": 13}, "stop"),
    ):
        p = dataclasses.replace(base, style=style)
        lower, upper = search_box(p)
        X = np.concatenate([rng.uniform(lower, upper, (60, 1, p.dof)), p.straight_line_points(1) + rng.normal(0.0, 0.05, (20, 1, p.dof))])
        for backend in ("numpy", "compiled"):
            fitness = Fitness(p, 1, backend=backend, **settings)
            waypoints = fitness.compute_waypoints(np.clip(X, p.arm.lower, p.arm.upper))
            bounds, total = fitness.compute_lower_bounds(waypoints), fitness.evaluate_waypoints(waypoints).total
            assert fitness.is_screening and np.all(bounds <= total), (settings, backend)
            assert np.sum(bounds > total.min()) > (len(X) / 2 if not settings else 0), (settings, backend)
            assert np.any(bounds >= fitness.collision_offset), (settings, backend)
    unscreened = Fitness(base, 1, samples_per_leg=24)  # 23 steps: no stride of 4, 3 or 2 divides them
    assert not unscreened.is_screening and np.all(unscreened.compute_lower_bounds(unscreened.compute_waypoints(X[:3])) == -np.inf)


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
@pytest.mark.parametrize("robot", ["paper", "ur5"])
def test_a_candidates_fitness_does_not_depend_on_its_batch(robot, backend, one_obstacle, rng):
    """Each candidate evaluated alone, in pairs and in the whole batch: the same totals bit for
    bit (best_of evaluates start points a few at a time and relies on it)."""
    from ipoa.peers import peer_scenes

    p = one_obstacle if robot == "paper" else peer_scenes(robot, 2)[1]
    fitness = Fitness(p, 1, backend=backend)
    X = rng.uniform(np.maximum(p.arm.lower, -np.pi), np.minimum(p.arm.upper, np.pi), (40, 1, p.dof))
    waypoints = fitness.compute_waypoints(X)
    whole = fitness.evaluate_waypoints(waypoints).total
    alone = np.concatenate([fitness.evaluate_waypoints(waypoints[i : i + 1]).total for i in range(len(X))])
    pairs = np.concatenate([fitness.evaluate_waypoints(waypoints[i : i + 2]).total for i in range(0, len(X), 2)])
    assert whole.tobytes() == alone.tobytes() == pairs.tobytes()
