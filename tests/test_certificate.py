"""The clearance certificate: a lower bound over continuous time, tight, and honest."""

from __future__ import annotations

import numpy as np
import pytest

import ipoa
from ipoa.planning.certificate import certify
from ipoa.planning.metrics import measure_motion


def random_problem(arm, rng, n_obstacles=2):
    while True:
        start, goal = rng.uniform(arm.lower, arm.upper, (2, arm.dof))
        obstacles = [ipoa.Sphere(rng.uniform([-0.6, -0.6, -0.2], [0.6, 0.6, 0.8]), rng.uniform(0.03, 0.1)) for _ in range(n_obstacles)]
        try:
            return ipoa.Problem(arm, start, goal, obstacles, rng.uniform(0.0, 0.04))
        except ipoa.CollisionError:
            continue


@pytest.mark.parametrize("style", ["stop", "through"])
def test_bound_never_exceeds_densely_sampled_clearance(arm, style):
    rng = np.random.default_rng(7)
    for _ in range(12):
        problem = random_problem(arm, rng)
        ips = rng.uniform(arm.lower, arm.upper, (rng.integers(0, 3), arm.dof))
        trajectory = ipoa.Trajectory.from_waypoints(np.concatenate([problem.start[None], ips, problem.goal[None]]), arm.limits, style)
        certificate = certify(problem, trajectory)
        dense = measure_motion(problem, trajectory, dt=2e-4).min_clearance
        assert certificate.min_clearance_lower_bound <= dense + 1e-9
        assert certificate.min_clearance_lower_bound <= certificate.sampled_min_clearance
        if certificate.sampled_min_clearance >= 0:
            # Refined to the tolerance: the bound is within 1 mm of what was sampled.
            assert certificate.gap <= 1e-3 + 1e-9
            assert certificate.collision_free == (certificate.min_clearance_lower_bound >= 0)
        else:
            assert not certificate.collision_free


def test_certificate_of_a_plan_is_tight_on_the_paper_scenes(one_obstacle):
    plan = ipoa.plan(one_obstacle, intermediate_points=1, seed=0)
    dense = measure_motion(one_obstacle, plan.trajectory, dt=1e-4).min_clearance
    c = plan.certificate
    assert c.valid and 0 <= c.min_clearance_lower_bound <= dense
    assert dense - c.min_clearance_lower_bound < 2e-3  # "within a few millimetres"
    lo, hi = c.interval
    assert 0 <= lo < hi <= plan.trajectory.duration and c.intervals > 0
    assert c.pair[0] in {"upper_arm", "forearm"} and c.pair[1] == "ball"
    assert set(c.to_data()) == {"min_clearance_lower_bound", "pair", "leg", "interval", "intervals"}


def test_a_colliding_motion_is_not_certified(one_obstacle):
    direct = ipoa.Trajectory.from_waypoints(np.stack([one_obstacle.start, one_obstacle.goal]), one_obstacle.arm.limits)
    c = certify(one_obstacle, direct)
    assert not c.collision_free and not c.valid and c.sampled_min_clearance < 0


def test_through_style_overshoot_beyond_a_joint_limit_is_caught(arm):
    start = np.zeros(arm.dof)
    start[1] = 1.0
    upper = arm.upper[1]
    ip, goal = start.copy(), start.copy()
    ip[1], goal[1] = upper - 0.002, upper - 0.001
    trajectory = ipoa.Trajectory.from_waypoints(np.stack([start, ip, goal]), arm.limits, "through")
    t = np.linspace(0, trajectory.duration, 20001)
    overshoots = trajectory.evaluate(t)[0][:, 1].max() > upper
    c = certify(ipoa.Problem(arm, start, goal), trajectory)
    assert c.within_joint_limits == (not overshoots)
    assert overshoots  # the heuristic via velocity carries the joint past the limit here
    stop = ipoa.Trajectory.from_waypoints(np.stack([start, ip, goal]), arm.limits, "stop")
    assert certify(ipoa.Problem(arm, start, goal), stop).within_joint_limits


def test_kinematic_limits_hold_for_both_styles(arm, rng):
    for style in ("stop", "through"):
        w = rng.uniform(arm.lower, arm.upper, (4, arm.dof))
        c = certify(ipoa.Problem(arm, w[0], w[-1]), ipoa.Trajectory.from_waypoints(w, arm.limits, style))
        assert c.within_kinematic_limits


def test_max_intervals_reports_an_incomplete_but_sound_bound(one_obstacle):
    plan = ipoa.plan(one_obstacle, intermediate_points=1, seed=0)
    c = certify(one_obstacle, plan.trajectory, max_intervals=30)
    assert not c.complete
    assert c.min_clearance_lower_bound <= plan.certificate.min_clearance_lower_bound + 1e-12


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"tolerance": float("nan")}, "tolerance"),
        ({"max_intervals": 0}, "max_intervals"),
        ({"initial_intervals_per_leg": -3}, "initial_intervals_per_leg"),
        ({"initial_intervals_per_leg": 0}, "initial_intervals_per_leg"),
    ],
)
def test_certify_checks_its_arguments(one_obstacle, kwargs, field):
    trajectory = ipoa.plan(one_obstacle, intermediate_points=1, seed=0).trajectory
    with pytest.raises(ipoa.InvalidInputError, match=f"^{field}: "):
        certify(one_obstacle, trajectory, **kwargs)
    with pytest.raises(ipoa.InvalidInputError, match=r"^trajectory: "):
        certify(one_obstacle, "x")


@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_a_move_proven_to_collide_has_no_valid_certificate(robot, arm):
    """``collides_at_a_sample`` (what lets the planner leave a colliding direct move's
    certificate until it is read): whenever it says a move collides, the certificate is
    invalid with a negative bound; it says so for the peer scenes' direct moves (a sphere
    across each), and not for moves whose certificate is valid."""
    from ipoa.peers import peer_scenes
    from ipoa.planning.certificate import PROVEN_OVERLAP, collides_at_a_sample

    proven = 0
    for problem in peer_scenes(robot, 6):
        direct = ipoa.Trajectory.from_waypoints(np.stack([problem.start, problem.goal]), problem.arm.limits, problem.style)
        plan = ipoa.plan(problem, seed=0)
        for trajectory in (direct, plan.trajectory):
            if collides_at_a_sample(problem, trajectory):
                proven += 1
                certificate = certify(problem, trajectory)
                assert not certificate.valid and certificate.min_clearance_lower_bound < 0
                assert certificate.sampled_min_clearance < 0
        assert not (plan.success and collides_at_a_sample(problem, plan.trajectory))
    assert proven >= 5
    rng = np.random.default_rng(3)  # the paper arm: no exact level, the capsules are the geometry
    for _ in range(8):
        problem = random_problem(arm, rng, 4)
        trajectory = ipoa.Trajectory.from_waypoints(np.stack([problem.start, problem.goal]), arm.limits)
        if collides_at_a_sample(problem, trajectory):
            assert not certify(problem, trajectory).valid
        elif certify(problem, trajectory).sampled_min_clearance < -10 * PROVEN_OVERLAP:
            pytest.fail("a move 1 cm deep in an obstacle at the certificate's samples was not proven to collide")


def test_the_compiled_refinement_rounds_are_the_numpy_ones_bit_for_bit(monkeypatch):
    """``kernels.compiled.refine_intervals`` (a round of the branch and bound in one call)
    against the numpy loop it replaces: the same certificate, field for field, on the peer
    scenes' plans and direct moves, the paper arm's, through the ``max_intervals`` stop and
    at a tighter tolerance."""
    pytest.importorskip("numba")
    import ipoa.kernels.compiled as kernels
    from ipoa.peers import peer_scenes

    cases = []
    for robot in ("ur5", "panda"):
        for problem in peer_scenes(robot, 2):
            plan = ipoa.plan(problem, seed=0)
            direct = ipoa.Trajectory.from_waypoints(np.stack([problem.start, problem.goal]), problem.arm.limits, problem.style)
            cases += [(problem, plan.trajectory), (problem, direct)]
    rng = np.random.default_rng(11)
    arm = ipoa.load_arm("ipoa6")
    for _ in range(4):
        problem = random_problem(arm, rng, 3)
        ips = rng.uniform(arm.lower, arm.upper, (rng.integers(1, 3), arm.dof))
        cases.append((problem, ipoa.Trajectory.from_waypoints(np.concatenate([problem.start[None], ips, problem.goal[None]]), arm.limits)))
    settings = [{}, {"tolerance": 1e-4}, {"max_intervals": 60}]
    compiled = [[certify(p, t, **s) for s in settings] for p, t in cases]
    monkeypatch.setattr(kernels, "refine_intervals", None)  # certify's numpy loop
    on_numpy = [[certify(p, t, **s) for s in settings] for p, t in cases]
    assert compiled == on_numpy
    assert any(not c.complete for row in compiled for c in row) and any(c.valid for row in compiled for c in row)


@pytest.mark.parametrize("style", ["stop", "through"])
def test_the_compiled_joint_limit_check_answers_as_numpy(arm, style):
    """``kernels.compiled.joint_limits_hold`` against the numpy check: the same answer for
    motions inside the limits, through them, and just past them (by more and by less than
    the 1e-9 rad allowance)."""
    pytest.importorskip("numba")
    from ipoa.planning.certificate import _limits_hold, _turning_points

    rng = np.random.default_rng(5)
    problem = random_problem(arm, rng)
    answers = []
    for spread in (0.1, 1.0, 3.0):
        for _ in range(6):
            waypoints = np.clip(problem.start + rng.normal(0, spread, (4, arm.dof)), arm.lower - 0.2, arm.upper + 0.2)
            for push in (0.0, 5e-10, 2e-9):  # a waypoint on a limit, within the allowance, past it
                moved = waypoints.copy()
                moved[1, 0] = arm.upper[0] + push
                trajectory = ipoa.Trajectory.from_waypoints(moved, arm.limits, style)
                turning = _turning_points(trajectory)
                answer = _limits_hold(problem, trajectory, turning)
                assert _limits_hold(problem, trajectory, turning, compiled=True) == answer
                answers.append(answer)
    assert any(answers) and not all(answers)
