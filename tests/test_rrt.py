"""RRT-Connect seeds (ipoa.planning.rrt): paths whose edges are clear, and the cage they open."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_planner import caged_goal_problem

import ipoa
from ipoa.collision.reference import MeshChecker
from ipoa.planning.planner import search_box
from ipoa.planning.rrt import CHECK_STEP, find_path, path_starts

MBM = Path(__file__).parent / "scenes" / "mbm"


def _edge_samples(path: np.ndarray) -> np.ndarray:
    """Every edge at the check step, both ends included."""
    out = [path[:1]]
    for a, b in zip(path[:-1], path[1:]):
        count = max(1, int(np.ceil(float(np.abs(b - a).max()) / CHECK_STEP)))
        out.append(a + (np.arange(1, count + 1) / count)[:, None] * (b - a))
    return np.concatenate(out)


@pytest.mark.parametrize("robot", ["ipoa6", "ur5"])
def test_path_joins_start_and_goal_and_coal_finds_its_edge_samples_clear(robot, one_obstacle):
    if robot == "ipoa6":
        problem = one_obstacle
    else:
        from ipoa.peers import peer_scenes

        problem = peer_scenes("ur5", 1)[0]
    path = find_path(problem, np.random.default_rng(0), search_box(problem))
    assert path is not None and len(path) >= 2
    np.testing.assert_array_equal(path[0], problem.start)
    np.testing.assert_array_equal(path[-1], problem.goal)
    lower, upper = search_box(problem)
    assert np.all(path >= lower - 1e-12) and np.all(path <= upper + 1e-12)
    # The reference (Coal on the capsules, and on the meshes where the capsules touch) at
    # every sample the search checked.
    exact = problem.exact_model
    for q in _edge_samples(path):
        clearance = problem.clearance_model.compute_reference(q) if exact is None else exact.compute_reference(q)
        assert clearance.min() > 0


def test_same_generator_same_path_other_seed_other_path(one_obstacle):
    box = search_box(one_obstacle)
    a = find_path(one_obstacle, np.random.default_rng(4), box)
    b = find_path(one_obstacle, np.random.default_rng(4), box)
    c = find_path(one_obstacle, np.random.default_rng(5), box)
    assert np.array_equal(a, b)
    assert c is not None and not (a.shape == c.shape and np.array_equal(a, c))


def test_an_enclosed_goal_has_no_path_within_the_node_budget(arm):
    problem = caged_goal_problem(arm)
    assert find_path(problem, np.random.default_rng(0), search_box(problem), max_nodes=300) is None


def test_path_starts_keep_corners_thin_them_or_split_the_longest_pieces(one_obstacle):
    start, goal = one_obstacle.start, one_obstacle.goal
    corners = np.stack([start + [0.5, 0, 0, 0, 0, 0], start + [0.5, 0.8, 0, 0, 0, 0], goal + [0, 0.3, 0, 0, 0, 0]])
    path = np.concatenate([start[None], corners, goal[None]])
    np.testing.assert_array_equal(path_starts(one_obstacle, path, 3), corners)
    np.testing.assert_array_equal(path_starts(one_obstacle, path, 2), corners[[0, 2]])  # first and last corner kept
    five = path_starts(one_obstacle, path, 5)
    assert five.shape == (5, 6)
    for corner in corners:  # every corner is still there, and the new points lie on the polyline's pieces
        assert any(np.array_equal(corner, p) for p in five)
    for p in five:
        if any(np.array_equal(p, c) for c in corners):
            continue
        on_a_piece = False
        for a, b in zip(path[:-1], path[1:]):
            t = float((p - a) @ (b - a) / ((b - a) @ (b - a)))
            on_a_piece |= 0 < t < 1 and np.allclose(a + t * (b - a), p, atol=1e-12)
        assert on_a_piece


def test_cage_grasp_is_planned_from_an_rrt_seed_and_clear_of_the_meshes():
    """cage 08: a cube reached between two bars of a cage. The optimiser's own starts all
    fail; the RRT-Connect path's corners seed a local search that is certified, and Coal
    finds the motion clear of the URDF's meshes when sampled densely."""
    problem = ipoa.load_scene(MBM / "cage_panda-08.json").to_problem()
    plan = ipoa.plan(problem, seed=0)
    assert plan.success, plan.message
    assert "seeded by an RRT-Connect path" in plan.message
    assert plan.certificate.valid and plan.certificate.min_clearance_lower_bound >= 0
    waypoints = plan.trajectory.sample(0.002)[1]
    dense = MeshChecker.from_problem(problem).check_path(waypoints)
    assert not dense["collides"], dense


def test_an_edge_is_cut_at_the_sample_refining_all_of_it_would_cut_it_at():
    """_first_blocked hands the exact level only the samples up to the first blocked one:
    on edges through the cage (the Panda's link geometry, Coal's depths where the links
    overlap), the same first blocked sample as refining every sample, and fewer exact
    elements."""
    from ipoa.planning.fitness import compute_configuration_clearances
    from ipoa.planning.rrt import _first_blocked

    problem = ipoa.load_scene(MBM / "cage_panda-08.json").to_problem()
    exact = problem.exact_model
    rng = np.random.default_rng(4)
    lower, upper = search_box(problem)
    cut = whole = blocked_edges = 0
    for _ in range(30):
        a, b = problem.goal + rng.normal(0.0, 0.3, problem.dof), rng.uniform(lower, upper)
        q = a + np.linspace(0.0, 1.0, 25)[1:, None] * (b - a)
        before = exact.elements
        first = _first_blocked(problem, q)
        cut += exact.elements - before
        before = exact.elements
        clear = compute_configuration_clearances(problem, q, exact_below=0.0).min(axis=1) > 0
        whole += exact.elements - before
        expected = int(np.argmin(clear)) if not clear.all() else len(q)
        assert first == expected
        blocked_edges += first < len(q)
    assert blocked_edges >= 10 and cut < whole
