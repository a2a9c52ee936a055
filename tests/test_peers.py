"""The peer benchmark against OMPL's RRT-Connect (ipoa.peers); skipped without ``ompl``."""

from __future__ import annotations

import json
import sys

import coal
import numpy as np
import pinocchio as pin
import pytest

pytest.importorskip("ompl")

import ipoa  # noqa: E402
from ipoa import peers  # noqa: E402
from ipoa.collision import reference  # noqa: E402


def _scene_data(problem: ipoa.Problem) -> tuple:
    return (problem.start.tolist(), problem.goal.tolist(), [o.to_data() for o in problem.obstacles], problem.floor)


@pytest.fixture(scope="module")
def ur5_scenes() -> list[ipoa.Problem]:
    return peers.peer_scenes("ur5", 4, seed=0)


def test_peer_scenes_are_deterministic_and_well_formed(ur5_scenes: list[ipoa.Problem]) -> None:
    again = peers.peer_scenes("ur5", 2, seed=0)
    assert [_scene_data(p) for p in again] == [_scene_data(p) for p in ur5_scenes[:2]]  # prefix-stable
    other = peers.peer_scenes("ur5", 2, seed=1)
    assert _scene_data(other[0]) != _scene_data(ur5_scenes[0])
    assert [len(p.obstacles) for p in ur5_scenes] == [1, 2, 3, 4]
    for problem in ur5_scenes:
        assert problem.floor == ipoa.Floor(-0.005)
        assert np.all(np.abs(problem.start) <= np.pi) and np.all(np.abs(problem.goal) <= np.pi)
        assert all(isinstance(o, ipoa.Sphere) and 0.05 <= o.radius <= 0.15 for o in problem.obstacles)
    with pytest.raises(ValueError):
        peers.peer_scenes("ipoa6", 1)


@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_direct_moves_collide_with_capsules_and_meshes(robot: str, ur5_scenes: list[ipoa.Problem]) -> None:
    scenes = ur5_scenes[:2] if robot == "ur5" else peers.peer_scenes(robot, 2)
    for problem in scenes:
        line = reference.densify(np.stack([problem.start, problem.goal]), 0.01)
        segments, _ = problem.arm.compute_body_points(line)
        assert problem.clearance_model.compute(segments).min() < 0
        checker = reference.MeshChecker.from_problem(problem)
        assert checker.is_valid(problem.start) and checker.is_valid(problem.goal)
        # every sphere is hit by the real meshes somewhere on the direct move
        for k, sphere in enumerate(problem.obstacles):
            alone = reference.MeshChecker(problem.arm, [sphere])
            assert any(alone.collides(q) for q in line), f"sphere {k} is not across the direct move"


def _direct_coal_collides(arm: ipoa.Arm, obstacles, floor, q: np.ndarray) -> bool:
    """The straightforward check: Pinocchio places the URDF geometry, Coal tests each pair
    (the floor as Coal's half-space)."""
    geometry = arm.collision_model
    data, gdata = arm.model.createData(), geometry.createData()
    pin.updateGeometryPlacements(arm.model, data, geometry, gdata, arm.to_pinocchio(q))
    request = coal.CollisionRequest()

    def hit(g1, p1, g2, p2) -> bool:
        return coal.collide(g1, p1, g2, p2, request, coal.CollisionResult()) > 0

    objects = list(geometry.geometryObjects)
    poses = [coal.Transform3s(gdata.oMg[k].rotation, gdata.oMg[k].translation) for k in range(len(objects))]
    for obj, pose in zip(objects, poses):
        for obstacle in obstacles:
            if hit(obj.geometry, pose, obstacle.to_coal(), obstacle.transform):
                return True
        if floor is not None and obj.parentJoint > 0 and hit(obj.geometry, pose, floor.to_coal(), floor.transform):
            return True
    link_of = [arm.model.frames[obj.parentFrame].name for obj in objects]
    for i, j in arm.self_collision_pairs:
        for a in range(len(objects)):
            for b in range(len(objects)):
                if link_of[a] == arm.capsules[i].name and link_of[b] == arm.capsules[j].name:
                    if hit(objects[a].geometry, poses[a], objects[b].geometry, poses[b]):
                        return True
    return False


@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_mesh_checker_agrees_with_a_direct_coal_check(robot: str) -> None:
    arm = ipoa.load_arm(robot)
    floor = ipoa.Floor(-0.005)
    q = np.clip(np.array([0.3, -0.8, 0.9, -1.2, 0.4, 0.6, 0.2])[: arm.dof], arm.lower, arm.upper)
    data, gdata = arm.model.createData(), arm.collision_model.createData()
    pin.updateGeometryPlacements(arm.model, data, arm.collision_model, gdata, arm.to_pinocchio(q))
    # a sphere on a mesh vertex of the third link (known colliding), one far away (known free)
    vertex = gdata.oMg[3].act(np.asarray(arm.collision_model.geometryObjects[3].geometry.vertices())[0])
    near, far = [ipoa.Sphere(vertex, 0.05)], [ipoa.Sphere([2.0, 2.0, 2.0], 0.1)]
    hit, free = reference.MeshChecker(arm, near, floor), reference.MeshChecker(arm, far, floor)
    assert not free.collides(q) and not _direct_coal_collides(arm, far, floor, q)
    assert hit.collides(q) and _direct_coal_collides(arm, near, floor, q)
    assert {p.kind for p in hit.colliding_pairs(q)} == {"obstacle"}
    assert reference.MeshChecker(arm, far, floor, margin=2.0).collides(q)  # the margin is a security margin
    # random configurations in a peer scene: obstacles, floor (a box in the checker, a
    # half-space here) and self-collision pairs give the same verdicts
    scene = peers.peer_scenes(robot, 1)[0]
    checker = reference.MeshChecker.from_problem(scene)
    rng = np.random.default_rng(7)
    verdicts = []
    kinds = set()
    for q in rng.uniform(np.maximum(arm.lower, -np.pi), np.minimum(arm.upper, np.pi), (120, arm.dof)):
        mine = checker.collides(q)
        assert mine == _direct_coal_collides(arm, scene.obstacles, scene.floor, q), q
        verdicts.append(mine)
        if mine:
            kinds |= {p.kind for p in checker.colliding_pairs(q)}
    assert 0 < sum(verdicts) < len(verdicts)
    assert {"floor", "self"} <= kinds


def test_mesh_checker_counts_the_pairs_ipoa_checks() -> None:
    problem = peers.peer_scenes("ur5", 1)[0]
    checker = reference.MeshChecker.from_problem(problem)
    counts = checker.describe()["pairs"]
    n_geometry = len(problem.arm.collision_model.geometryObjects)
    assert counts["obstacle"] == n_geometry * len(problem.obstacles)
    assert counts["floor"] == n_geometry - 1  # not the base
    assert counts["self"] >= len(problem.arm.self_collision_pairs)


def test_rrt_connect_plans_and_is_reproducible(ur5_scenes: list[ipoa.Problem]) -> None:
    problem = ur5_scenes[0]
    first = peers.plan_rrt_connect(problem, time_limit=3.0, seed=4)
    assert first.success and first.reproducible
    assert np.allclose(first.waypoints[0], problem.start) and np.allclose(first.waypoints[-1], problem.goal)
    assert first.ee_path_length > 0 and first.dense["samples"] >= len(first.waypoints)
    assert first.longest_valid_segment == pytest.approx(0.01 * np.linalg.norm(problem.arm.upper - problem.arm.lower))
    again = peers.plan_rrt_connect(problem, time_limit=3.0, seed=4)
    assert np.array_equal(first.waypoints, again.waypoints)
    checker = reference.MeshChecker.from_problem(problem)
    assert all(checker.is_valid(q) for q in first.waypoints)


def test_dense_check_finds_a_collision_between_valid_waypoints(ur5_scenes: list[ipoa.Problem]) -> None:
    problem = ur5_scenes[0]
    line = np.stack([problem.start, problem.goal])  # both ends valid, the middle is not
    report = reference.MeshChecker.from_problem(problem).check_path(line)
    assert report["collides"] and report["colliding_samples"] > 0 and 0 < report["first_at"] < 1
    assert any("obstacle:" in pair for pair in report["first_pair"])
    samples = reference.densify(line)
    assert np.abs(np.diff(samples, axis=0)).max() <= peers.DENSE_STEP + 1e-12


def test_peer_benchmark_smoke(tmp_path) -> None:
    out = tmp_path / "peers.json"
    results = peers.run_peer_benchmark(robots=("ur5",), n_scenes=2, out=out, echo=False, rrt_seeds=(0,), time_limit=2.0)
    assert set(results) == {"settings", "machine", "robots"}
    record = results["robots"]["ur5"]
    assert set(record) >= {"check", "longest_valid_segment_rad", "planners", "scenes"}
    with_roboplan = peers.roboplan_available()
    assert set(record["planners"]) == set(peers.PLANNERS) | ({peers.ROBOPLAN} if with_roboplan else set())
    assert results["settings"]["roboplan"]["ran"] is with_roboplan
    keys = {
        "runs",
        "successes",
        "success_rate",
        "median_s",
        "p90_s",
        "median_success_s",
        "median_ee_path_length_m",
        "dense_collision_fraction",
        "dense_collisions",
    }
    for name, row in record["planners"].items():
        assert keys <= set(row), name
        assert row["runs"] == 2
    assert {"scenes_solved", "scene_success_rate", "scenes_solved_clean"} <= set(record["planners"]["rrt_connect"])
    assert set(record["targets"]) == {"cmaes_median_le_50ms", "cmaes_success_among_rrt_solved_ge_95pct", "every_ipoa_success_mesh_clean"}
    for name in ("ipoa_cmaes", "ipoa_ga"):
        assert {"success_among_rrt_solved", "success_among_rrt_solved_clean", "solved_not_by_rrt"} <= set(record["planners"][name])
        # ipoa's certified successes are clean against the real meshes too
        assert record["planners"][name]["dense_collisions"] == 0
    assert len(record["scenes"]) == 2
    peers_run = ["rrt_connect"] + ([peers.ROBOPLAN] if with_roboplan else [])
    assert set(record["comparison"]) == {f"ipoa_{o}_vs_{p}" for o in ("cmaes", "ga") for p in peers_run}
    if with_roboplan:
        roboplan_keys = {"scenes_solved", "scene_success_rate", "median_joint_path_length_rad", "median_plan_s", "median_shortcut_s"}
        assert roboplan_keys <= set(record["planners"]["roboplan"])
        for scene in record["scenes"]:
            (run,) = scene["roboplan"]
            assert run["success"] and run["dense"]["samples"] >= run["waypoints"] >= 2
            assert run["time_s"] == pytest.approx(run["plan_time_s"] + run["shortcut_time_s"])
    assert json.loads(out.read_text())["robots"]["ur5"]["planners"]["rrt_connect"]["runs"] == 2


def test_cli_without_scenes(tmp_path, capsys) -> None:
    out = tmp_path / "empty.json"
    assert peers.main(["--scenes", "0", "--robots", "panda", "--out", str(out)]) == 0
    assert "peer benchmark" in capsys.readouterr().out
    assert json.loads(out.read_text())["robots"]["panda"]["planners"]["rrt_connect"]["runs"] == 0


# --------------------------------------------------------------------------------------
# roboplan
# --------------------------------------------------------------------------------------

needs_roboplan = pytest.mark.skipif(not peers.roboplan_available(), reason="roboplan is not installed (pip install roboplan)")


def test_roboplan_is_skipped_with_a_note_when_it_does_not_import(monkeypatch, capsys, ur5_scenes: list[ipoa.Problem]) -> None:
    for name in ("roboplan", "roboplan.core", "roboplan.rrt"):
        monkeypatch.setitem(sys.modules, name, None)  # import raises ImportError
    assert not peers.roboplan_available()
    results = peers.run_peer_benchmark(robots=("ur5",), n_scenes=0)
    assert results["settings"]["roboplan"] == {"ran": False, "note": "skipped: roboplan does not import (pip install roboplan)"}
    assert peers.ROBOPLAN not in results["robots"]["ur5"]["planners"]
    assert "roboplan skipped: roboplan does not import" in capsys.readouterr().out
    with pytest.raises(ImportError):
        peers.run_peer_benchmark(robots=("ur5",), n_scenes=0, echo=False, roboplan=True)
    with pytest.raises(ImportError):
        peers.plan_roboplan(ur5_scenes[0])


@needs_roboplan
@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_roboplan_scene_checks_what_the_mesh_checker_checks(robot: str) -> None:
    from roboplan import core

    problem = peers.peer_scenes(robot, 1)[0]
    arm = problem.arm
    context = core.SceneContext(peers.build_roboplan_scene(problem))
    checker = peers.MeshChecker.from_problem(problem)
    rng = np.random.default_rng(11)
    verdicts, kinds = [], set()
    for q in rng.uniform(np.maximum(arm.lower, -np.pi), np.minimum(arm.upper, np.pi), (150, arm.dof)):
        full = peers.roboplan_full_positions(context.getScene(), q)
        assert np.array_equal(full[: arm.dof], q)
        mine = checker.collides(q)
        assert context.hasCollisions(full) == mine, q
        verdicts.append(mine)
        if mine:
            kinds |= {p.kind for p in checker.colliding_pairs(q)}
    assert 0 < sum(verdicts) < len(verdicts)
    # along the direct move, which crosses the spheres
    for q in peers.densify(np.stack([problem.start, problem.goal]), 0.02):
        mine = checker.collides(q)
        assert context.hasCollisions(peers.roboplan_full_positions(context.getScene(), q)) == mine
        if mine:
            kinds |= {p.kind for p in checker.colliding_pairs(q)}
    assert {"obstacle", "floor", "self"} <= kinds


@needs_roboplan
def test_roboplan_scene_grows_the_spheres_and_floor_by_the_margin() -> None:
    from roboplan import core

    base = peers.peer_scenes("panda", 1)[0]
    problem = ipoa.Problem(base.arm, base.start, base.goal, base.obstacles, 0.03, floor=base.floor)
    context = core.SceneContext(peers.build_roboplan_scene(problem))
    checker, bare = peers.MeshChecker.from_problem(problem), peers.MeshChecker.from_problem(base)
    line = peers.densify(np.stack([problem.start, problem.goal]), 0.01)
    only_with_margin = 0
    for q in line:
        mine = checker.collides(q)
        assert context.hasCollisions(peers.roboplan_full_positions(context.getScene(), q)) == mine
        only_with_margin += mine and not bare.collides(q)
    assert only_with_margin > 0  # the margin mattered somewhere on the line


@needs_roboplan
def test_roboplan_scene_does_not_check_obstacles_against_each_other(ur5_scenes: list[ipoa.Problem]) -> None:
    from roboplan import core

    base = ur5_scenes[0]
    # far from the arm: two overlapping spheres, and one through the floor
    extra = [ipoa.Sphere([3.0, 3.0, 1.0], 0.3, "a"), ipoa.Sphere([3.2, 3.0, 1.0], 0.3, "b"), ipoa.Sphere([-3.0, 3.0, 0.0], 0.2, "c")]
    problem = ipoa.Problem(base.arm, base.start, base.goal, list(base.obstacles) + extra, 0.0, floor=base.floor)
    scene = peers.build_roboplan_scene(problem)
    context = core.SceneContext(scene)
    checker = peers.MeshChecker.from_problem(problem)
    for q in (problem.start, problem.goal):
        assert not checker.collides(q)
        assert not context.hasCollisions(peers.roboplan_full_positions(scene, q))
    assert peers.plan_roboplan(problem, time_limit=3.0, seed=0).success


@needs_roboplan
def test_roboplan_refuses_an_arm_it_cannot_load() -> None:
    problem = ipoa.Problem("ipoa6", start=[-1.2, 0.5, -2.3, 0.3, 0.4, 0.0], goal=[1.2, 0.9, -2.5, -0.3, -0.2, 0.5])
    with pytest.raises(ipoa.IpoaError, match="example-robot-data"):
        peers.build_roboplan_scene(problem)


@needs_roboplan
@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_roboplan_paths_go_from_start_to_goal_clear_of_the_meshes(robot: str, ur5_scenes: list[ipoa.Problem]) -> None:
    problem = ur5_scenes[0] if robot == "ur5" else peers.peer_scenes(robot, 1)[0]
    result = peers.plan_roboplan(problem, time_limit=3.0, seed=0)
    assert result.success, result.status
    w = result.waypoints
    assert w.shape[1] == problem.arm.dof and len(w) >= 2
    assert np.allclose(w[0], problem.start, atol=1e-9) and np.allclose(w[-1], problem.goal, atol=1e-9)
    checker = peers.MeshChecker.from_problem(problem)
    assert all(checker.is_valid(q) for q in w)  # roboplan checked these with the same pairs
    assert result.dense["samples"] >= len(w) and not result.dense["collides"]
    assert result.joint_path_length == pytest.approx(float(np.linalg.norm(np.diff(w, axis=0), axis=1).sum()))
    assert result.joint_path_length >= np.linalg.norm(problem.goal - problem.start) - 1e-9
    assert result.ee_path_length == pytest.approx(peers.ee_path_length(problem.arm, w))
    assert result.time_s == pytest.approx(result.plan_time_s + result.shortcut_time_s)
    assert result.raw_waypoints >= len(w)
    again = peers.plan_roboplan(problem, time_limit=3.0, seed=0)
    assert np.array_equal(again.waypoints, w)  # seeded per instance


@needs_roboplan
def test_roboplan_failure_is_a_result(ur5_scenes: list[ipoa.Problem]) -> None:
    result = peers.plan_roboplan(ur5_scenes[0], max_nodes=2)  # the direct move collides: 2 nodes cannot do
    assert not result.success and result.status and result.waypoints.shape == (0, ur5_scenes[0].arm.dof)
    assert result.dense == {} and np.isnan(result.ee_path_length)
    with pytest.raises(ipoa.InvalidInputError):
        peers.plan_roboplan(ur5_scenes[0], max_nodes=0)
    with pytest.raises(ipoa.InvalidInputError):
        peers.plan_roboplan(ur5_scenes[0], time_limit=0.0)
