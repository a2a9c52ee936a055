"""Planning end to end on the paper's arm: success, independent checks, determinism."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
from independent import check_motion

import ipoa
from ipoa.planning.certificate import REACH_PAIR

SCENES = Path(__file__).parent / "scenes"
PAPER_SCENES = sorted(p.name for p in SCENES.glob("paper-arm-*.json"))


@pytest.mark.parametrize("optimizer", ["cmaes", "ga"])
@pytest.mark.parametrize("name", PAPER_SCENES)
def test_scenes_are_solved_and_independently_collision_free(name, optimizer):
    scene_path = SCENES / name
    scene = ipoa.load_scene(scene_path)
    plan = ipoa.plan(scene.to_problem(), intermediate_points=scene.intermediate_points, optimizer=optimizer, seed=0)
    assert plan.success, plan.message
    assert plan.certificate.valid and plan.certificate.min_clearance_lower_bound >= 0
    result = plan.to_result(dt=0.001)
    q = np.array(result["trajectory"]["q"])
    np.testing.assert_array_equal(q[0], scene.start)
    np.testing.assert_array_equal(q[-1], scene.goal)
    worst, within = check_motion(q, json.loads(scene_path.read_text()))
    assert within
    assert worst >= 0, f"independent check finds a collision: {worst * 1000:.2f} mm"
    # The certificate is a lower bound of what dense sampling sees.
    assert plan.certificate.min_clearance_lower_bound <= worst + 1e-9


@pytest.mark.parametrize("optimizer", ["cmaes", "ga"])
def test_same_seed_same_plan_bit_for_bit(one_obstacle, optimizer):
    a = ipoa.plan(one_obstacle, intermediate_points=1, optimizer=optimizer, seed=3)
    b = ipoa.plan(one_obstacle, intermediate_points=1, optimizer=optimizer, seed=3)
    assert np.array_equal(a.intermediate_points, b.intermediate_points)
    assert np.array_equal(a.history.best, b.history.best) and np.array_equal(a.history.mean, b.history.mean, equal_nan=True)
    assert a.metrics.fitness == b.metrics.fitness and a.metrics.evaluations == b.metrics.evaluations


def test_plan_is_frozen_and_carries_diagnostics(one_obstacle):
    plan = ipoa.plan(one_obstacle, intermediate_points=1, seed=0)
    assert plan.success
    with pytest.raises(AttributeError):
        plan.success = False  # type: ignore[misc]
    assert plan.intermediate_points.shape == (1, 6)
    assert not plan.intermediate_points.flags.writeable
    m = plan.metrics
    assert m.plan_time_s > 0 and m.evaluations > 0 and m.generations > 0 and m.duration_s == plan.trajectory.duration
    assert set(m.pair_clearances) == {"upper_arm-ball", "forearm-ball"}
    assert m.min_clearance <= min(m.pair_clearances.values()) <= m.min_clearance + 1e-3
    assert plan.min_clearance >= plan.certificate.min_clearance_lower_bound
    assert plan.history.generations >= 2 and np.all(np.diff(plan.history.best) <= 0)


def test_several_intermediate_points(one_obstacle):
    plan = ipoa.plan(one_obstacle, intermediate_points=3, optimizer="cmaes", seed=0)
    assert plan.success, plan.message
    assert plan.intermediate_points.shape == (3, 6) and plan.trajectory.n_legs == 4


def test_auto_uses_no_intermediate_point_for_a_free_direct_move_it_cannot_improve(arm):
    start = np.array([0.0, 0.5, -1.0, 0.0, 0.0, 0.0])
    goal = start.copy()
    goal[3:] = [1.0, 0.5, -1.0]  # only the wrist moves: nothing to shorten or avoid
    plan = ipoa.plan(ipoa.Problem(arm, start, goal), intermediate_points="auto", seed=0)
    assert plan.success and len(plan.intermediate_points) == 0
    assert "0 intermediate points" in plan.message


def test_auto_adds_points_until_collision_free(one_obstacle):
    plan = ipoa.plan(one_obstacle, intermediate_points="auto", seed=0)
    assert plan.success and len(plan.intermediate_points) >= 1


def test_start_equals_goal(arm):
    q = np.array([0.0, 0.5, -1.0, 0.0, 0.0, 0.0])
    plan = ipoa.plan(ipoa.Problem(arm, q, q, [ipoa.Sphere([0.5, 0.5, 0.5], 0.05)], 0.02), seed=0)
    assert plan.success and plan.trajectory.duration == 0.0
    assert plan.to_result()["trajectory"]["q"] == [q.tolist()]


def test_time_limit_returns_a_result(one_obstacle):
    plan = ipoa.plan(one_obstacle, intermediate_points=2, optimizer="ga", seed=0, time_limit=1e-4)
    assert isinstance(plan, ipoa.Plan)
    assert plan.metrics.plan_time_s < 5.0
    if not plan.success:
        assert plan.message


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"intermediate_points": -1}, "intermediate_points"),
        ({"intermediate_points": "many"}, "intermediate_points"),
        ({"optimizer": "pso"}, "optimizer"),
        ({"time_limit": 0}, "time_limit"),
        ({"seed": "x"}, "seed"),
        ({"search_widening": 0}, "search_widening"),
        ({"search_widening": 1e-19}, "search_widening"),
        ({"search_widening": "wide"}, "search_widening"),
        ({"intermediate_points": np.array([1, 2])}, "intermediate_points"),
        ({"intermediate_points": 10**30}, "intermediate_points"),
        ({"max_intermediate_points": 0}, "max_intermediate_points"),
        ({"max_refinements": -1}, "max_refinements"),
        ({"max_refinements": "3"}, "max_refinements"),
        ({"seed": True}, "seed"),
    ],
)
def test_bad_planner_arguments(one_obstacle, kwargs, field):
    with pytest.raises(ipoa.InvalidInputError, match=f"^{field}: "):
        ipoa.plan(one_obstacle, **kwargs)
    with pytest.raises(ipoa.InvalidInputError, match=r"^problem: must be an ipoa.Problem"):
        ipoa.plan(None)


def test_a_negative_seed_has_a_stream_of_its_own(one_obstacle):
    a, b, c = (ipoa.plan(one_obstacle, intermediate_points=1, seed=s) for s in (-7, -7, 7))
    np.testing.assert_array_equal(a.intermediate_points, b.intermediate_points)
    assert not np.array_equal(a.intermediate_points, c.intermediate_points)
    assert a.seed == -7 and ipoa.plan(one_obstacle, intermediate_points=1, seed=np.random.default_rng(0)).seed is None


def test_min_clearance_counts_obstacles_out_of_reach(arm):
    """An obstacle beyond the arm's reach is left out of the search (its bound is proven
    without work), but the reported clearance is still the real distance to it: here the
    smallest one, checked against Coal on a fine grid."""
    from ipoa.collision.clearance import ClearanceModel
    from ipoa.collision.reach import compute_reach

    start, goal = np.array([0.0, 0.5, -1.0, 0.0, 0.0, 0.0]), np.array([1.5, 0.3, -0.8, 0.0, 0.0, 0.0])
    reach = compute_reach(arm)
    problem = ipoa.Problem(arm, start, goal, [ipoa.Sphere([reach + 0.12, 0.0, 0.3], 0.05)], 0.02)
    assert len(problem.clearance_model.unreachable) == 1 and not problem.clearance_model.pairs
    plan = ipoa.plan(problem, seed=0)
    assert plan.success
    coal = ClearanceModel(arm, problem.obstacles, problem.rod_radius, cull_unreachable=False)
    _, q = plan.trajectory.sample(1e-3)
    truth = min(float(coal.compute_reference(x).min()) for x in q)  # Coal on a finer grid
    assert plan.metrics.min_clearance > 0 and abs(plan.metrics.min_clearance - truth) < 1e-3
    assert plan.to_result()["metrics"]["min_clearance"] == pytest.approx(plan.metrics.min_clearance)
    assert plan.certificate.min_clearance_lower_bound <= plan.metrics.min_clearance


def caged_goal_problem(arm) -> ipoa.Problem:
    """A goal whose forearm and outer upper arm sit in a sleeve of spheres: clear at the goal
    (4 mm) but closed, so no motion can reach it."""
    start = np.array([-1.2, 0.5, -2.3, 0.3, 0.4, 0.0])
    goal = np.array([1.2, 0.9, -2.5, -0.3, -0.2, 0.5])
    segments, _ = arm.compute_body_points(goal)
    rod, r, gap = 0.02, 0.03, 0.004
    obstacles = []
    for (a, b), fractions in zip(segments, [np.linspace(0.5, 0.85, 4), np.linspace(0.15, 1.0, 8)]):
        axis = (b - a) / np.linalg.norm(b - a)
        u = np.cross(axis, [0.0, 0.0, 1.0])
        u /= np.linalg.norm(u)
        v = np.cross(axis, u)
        for f in fractions:
            for angle in np.linspace(0, 2 * np.pi, 7)[:-1]:
                centre = a + f * (b - a) + (r + rod + gap) * (np.cos(angle) * u + np.sin(angle) * v)
                obstacles.append(ipoa.Sphere(centre, r))
    return ipoa.Problem(arm, start, goal, obstacles, rod)


@pytest.mark.parametrize("optimizer", ["cmaes", "ga"])
def test_unsolvable_problem_is_a_result_not_an_endless_search(arm, optimizer):
    problem = caged_goal_problem(arm)
    plan = ipoa.plan(problem, optimizer=optimizer, seed=0, time_limit=3.0)
    assert not plan.success
    assert plan.message.startswith("no collision-free plan found") and "collides" in plan.message
    assert plan.metrics.plan_time_s < 6.0
    assert plan.metrics.min_clearance < 0 and not plan.certificate.collision_free
    result = plan.to_result()
    assert result["success"] is False and len(result["trajectory"]["q"]) > 2


def test_hundreds_of_distant_obstacles_are_culled(one_obstacle):
    rng = np.random.default_rng(4)
    far = []
    while len(far) < 400:
        centre = rng.uniform(-3, 3, 3)
        if np.linalg.norm(centre) > 1.1:
            far.append(ipoa.Sphere(centre, 0.1))
    problem = ipoa.Problem(one_obstacle.arm, one_obstacle.start, one_obstacle.goal, list(one_obstacle.obstacles) + far, one_obstacle.rod_radius)
    model = problem.clearance_model
    assert len(model.obstacles) == 1 and len(model.unreachable) == 400
    assert all(bound > 0 for _, bound in model.unreachable)
    # The reach bound is sound: no capsule point ever gets that far.
    from ipoa.collision.reach import compute_reach

    q = rng.uniform(problem.arm.lower, problem.arm.upper, (2000, problem.dof))
    segments, _ = problem.arm.compute_body_points(q)
    assert np.linalg.norm(segments, axis=-1).max() <= compute_reach(problem.arm)
    plan = ipoa.plan(problem, intermediate_points=1, seed=0)
    base = ipoa.plan(one_obstacle, intermediate_points=1, seed=0)
    assert plan.success
    np.testing.assert_array_equal(plan.intermediate_points, base.intermediate_points)


def test_intermediate_points_stay_in_the_search_box():
    """The UR5's joints span +-2 pi; the optimiser looks only within SEARCH_WIDENING of the
    span of each joint's move (and within the limits), and the plan's intermediate points
    lie there."""
    from ipoa.peers import peer_scenes
    from ipoa.planning.planner import search_box
    from ipoa.planning.settings import SEARCH_WIDENING

    problem = peer_scenes("ur5", 1)[0]
    arm, start, goal = problem.arm, problem.start, problem.goal
    lower, upper = search_box(problem)
    assert np.all(lower >= arm.lower) and np.all(upper <= arm.upper)
    assert np.all(lower <= np.minimum(start, goal)) and np.all(upper >= np.maximum(start, goal))
    inside = (np.minimum(start, goal) - SEARCH_WIDENING > arm.lower) & (np.maximum(start, goal) + SEARCH_WIDENING < arm.upper)
    assert inside.sum() >= 4  # the +-2 pi joints
    np.testing.assert_allclose((upper - lower)[inside], (np.abs(goal - start) + 2 * SEARCH_WIDENING)[inside])
    p = ipoa.plan(problem, intermediate_points=1, seed=0)
    assert p.success
    assert np.all(p.intermediate_points >= lower - 1e-12) and np.all(p.intermediate_points <= upper + 1e-12)
    # A narrower box holds the plan too; math.inf is the whole joint limits.
    narrow_lower, narrow_upper = search_box(problem, 0.2)
    narrow = ipoa.plan(problem, intermediate_points=1, seed=0, search_widening=0.2)
    assert np.all(narrow.intermediate_points >= narrow_lower - 1e-12) and np.all(narrow.intermediate_points <= narrow_upper + 1e-12)
    np.testing.assert_array_equal(search_box(problem, math.inf), (arm.lower, arm.upper))
    direct = ipoa.plan(problem, intermediate_points=0, search_widening=np.int64(2))  # numpy numbers are accepted
    assert direct.intermediate_points.shape == (0, arm.dof)


def test_a_scene_with_nothing_to_collide_with_says_so(arm, one_obstacle):
    plan = ipoa.plan(ipoa.Problem(arm, one_obstacle.start, one_obstacle.goal), seed=0)
    assert plan.success and "nothing to collide with" in plan.message and "inf" not in plan.message
    assert plan.to_result()["metrics"]["min_clearance"] is None  # JSON has no infinity


def test_a_proof_by_reach_or_by_standing_still_says_so(arm, one_obstacle):
    """A clearance proven by the reach argument (the one obstacle beyond the arm's reach) or
    by a motion that does not move names why, not "0 intervals"."""
    far = ipoa.Problem(arm, one_obstacle.start, one_obstacle.goal, [ipoa.Sphere([5.0, 0.0, 0.0], 0.1, id="far ball")])
    plan = ipoa.plan(far, seed=0)
    assert plan.success and plan.certificate.pair == (REACH_PAIR, "far ball")
    assert plan.message.endswith("(far ball is beyond the arm's reach)"), plan.message
    still = ipoa.plan(dataclasses.replace(one_obstacle, goal=one_obstacle.start), seed=0)
    assert still.success and still.certificate.intervals == 0 and still.message.endswith("(the arm does not move)"), still.message


def _free_starts_one_draw_at_a_time(problem, n, active, rng, box):
    """The start points as drawn before they were batched: ``rng.choice`` per start."""
    arm = problem.arm
    pool = rng.uniform(*box, (128, arm.dof))
    pool[:, ~active] = problem.start[~active]
    clearance = problem.clearance_model.compute(arm.compute_body_points(pool)[0])
    free = pool[clearance.min(axis=-1) > 0]
    direction = problem.goal - problem.start
    starts = []
    for _ in range(16):
        chosen = free[rng.choice(len(free), n, replace=False)]
        order = np.argsort((chosen - problem.start) @ direction / float(direction @ direction))
        starts.append(chosen[order][:, active].ravel())
    return np.array(starts)


@pytest.mark.parametrize("n", [1, 2, 3])
@pytest.mark.parametrize("backend", ["numpy", "auto"])
def test_free_starts_are_those_drawn_one_at_a_time(one_obstacle, monkeypatch, n, backend):
    """Same generator, same start points (and the same state after them) as one
    ``rng.choice`` per start, on the numpy and the compiled clearances: free configurations
    ordered along the move."""
    from ipoa.planning.planner import free_starts, search_box

    monkeypatch.setenv("IPOA_FITNESS_BACKEND", backend)
    problem, active = one_obstacle, one_obstacle.arm.active_joints
    box = search_box(problem)
    rng, reference_rng = np.random.default_rng(n), np.random.default_rng(n)
    starts = free_starts(problem, n, active, rng, box)
    np.testing.assert_array_equal(starts, _free_starts_one_draw_at_a_time(problem, n, active, reference_rng, box))
    assert rng.random() == reference_rng.random()
    assert starts.shape == (16, n * int(active.sum()))
    points = np.broadcast_to(problem.start, (16, n, problem.dof)).copy()
    points[:, :, active] = starts.reshape(16, n, -1)
    assert problem.clearance_model.compute(problem.arm.compute_body_points(points)[0]).min() > 0
    along = (points - problem.start) @ (problem.goal - problem.start)
    assert np.all(np.diff(along, axis=1) >= 0)


def test_a_direct_move_proven_to_collide_gets_its_full_certificate_when_chosen():
    """The planner leaves the certificate of a direct move proven to collide until it is
    read; when the direct move is what the plan returns (here: the time limit stops the search
    after it), its certificate is the one ``certify`` makes, field for field."""
    from ipoa.peers import peer_scenes
    from ipoa.planning.certificate import certify, collides_at_a_sample

    problem = peer_scenes("ur5", 1)[0]
    direct = ipoa.Trajectory.from_waypoints(np.stack([problem.start, problem.goal]), problem.arm.limits, problem.style)
    assert collides_at_a_sample(problem, direct)
    plan = ipoa.plan(problem, seed=0, time_limit=1e-9)
    assert not plan.success and plan.trajectory.waypoints.tobytes() == direct.waypoints.tobytes()
    assert plan.certificate == certify(problem, direct)
    assert "collides" in plan.message


@pytest.mark.parametrize("robot, backend", [("ur5", "compiled"), ("panda", "compiled"), ("paper", "numpy"), ("paper", "compiled")])
def test_screening_the_start_points_changes_no_plan(robot, backend, one_obstacle, monkeypatch):
    """The start points' lower bounds (Fitness.compute_lower_bounds) only skip work: the same
    plan bit for bit with them as without, on either fitness path, and only the start
    points' mean goes unknown."""
    from ipoa.peers import peer_scenes
    from ipoa.planning.fitness import Fitness

    monkeypatch.setenv("IPOA_FITNESS_BACKEND", backend)
    problem = one_obstacle if robot == "paper" else peer_scenes(robot, 2)[1]
    runs = []
    for screening in (True, False):
        if not screening:
            monkeypatch.setattr(Fitness, "is_screening", property(lambda self: False))
        runs.append([ipoa.plan(problem, seed=seed) for seed in (0, 1, 2)])
    for screened, plain in zip(*runs):
        assert screened.success and screened.trajectory.waypoints.tobytes() == plain.trajectory.waypoints.tobytes()
        assert (screened.metrics.fitness, screened.metrics.evaluations) == (plain.metrics.fitness, plain.metrics.evaluations)
        assert screened.certificate.min_clearance_lower_bound == plain.certificate.min_clearance_lower_bound
        assert screened.history.best.tobytes() == plain.history.best.tobytes()
        assert np.isnan(screened.history.mean[0]) and np.isfinite(plain.history.mean).all()


def test_a_plan_measures_its_motion_once_when_its_metrics_are_first_read(one_obstacle, monkeypatch):
    """A successful plan leaves measuring to the first read of ``metrics`` (a caller that
    needs only the motion does not wait for it), measures once, and the numbers are the
    measurement's; a failed plan measures at once, for its message."""
    import ipoa.planning.planner as planner

    calls = []
    measure_motion = planner.measure_motion
    monkeypatch.setattr(planner, "measure_motion", lambda *a, **k: calls.append(1) or measure_motion(*a, **k))
    plan = ipoa.plan(one_obstacle, intermediate_points=1, seed=0)
    assert plan.success and calls == []
    metrics = plan.metrics
    assert plan.metrics is metrics and len(calls) == 1 and plan.min_clearance == metrics.min_clearance
    measured = measure_motion(one_obstacle, plan.trajectory, dt=planner.PLAN_MEASURE_DT)
    assert (metrics.ee_path_length, metrics.joint_variation) == (measured.ee_path_length, measured.joint_variation)
    failed = ipoa.plan(one_obstacle, intermediate_points=0, seed=0)  # the direct move runs through the sphere
    assert not failed.success and len(calls) == 2 and "overlap" in failed.message
