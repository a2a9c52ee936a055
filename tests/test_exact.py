"""The exact level (ipoa/exact.py): the URDF's own collision geometry where capsules are too coarse.

Held to an independent path (Pinocchio's geometry placements and Coal, one configuration at
a time), to the meshes themselves (Coal on the BVH meshes, densely), and used by the start and
goal checks, the pose goals, the fitness and the certificate. Two MotionBenchMaker Panda
scenes (tests/scenes/mbm, see its README) have goals that the capsules overlap and the
geometry clears (bookshelf_small 09 by 1.6 mm) or touches (cage 08).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest

import ipoa
from ipoa.collision.clearance import ClearanceModel
from ipoa.collision.exact import ExactGeometry, ExactModel, capsule_link, geometry_link
from ipoa.collision.reference import compute_mesh_clearance
from ipoa.errors import CollisionError, InvalidInputError
from ipoa.kernels.distances import compute_segment_point_distances
from ipoa.model.capsule_fit import geometry_points
from ipoa.model.kinematics import find_frame_id
from ipoa.planning.certificate import certify
from ipoa.planning.fitness import Fitness
from ipoa.planning.trajectory import Trajectory

MBM = Path(__file__).parent / "scenes" / "mbm"


def _scene(name: str) -> ipoa.Scene:
    return ipoa.load_scene(MBM / f"{name}.json")


@pytest.fixture(scope="module")
def shelf() -> ipoa.Problem:
    """bookshelf_small 09: the goal's capsules overlap the shelf, its geometry is clear."""
    return _scene("bookshelf_small_panda-09").to_problem()


def _panda() -> ipoa.Arm:
    return ipoa.load_arm({"name": "panda", "fixed": {"panda_finger_joint1": 0.04, "panda_finger_joint2": 0.04}})


def _mixed_obstacles(rng: np.random.Generator, n: int = 9, large: bool = False) -> list:
    """Spheres, boxes and cylinders within reach of a UR5 or a Panda (``large``: up to 25 cm
    spheres, 30 cm boxes and 15 cm cylinders, so that many overlap the arm)."""
    sphere, box, cylinder, length = (
        ((0.02, 0.25), (0.02, 0.3), (0.02, 0.15), (0.05, 0.4)) if large else ((0.02, 0.08), (0.02, 0.2), (0.02, 0.06), (0.05, 0.3))
    )
    out = []
    for k in range(n):
        center = rng.uniform([-0.6, -0.6, 0.0], [0.6, 0.6, 0.8])
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        if k % 3 == 0:
            out.append(ipoa.Sphere(center, rng.uniform(*sphere)))
        elif k % 3 == 1:
            out.append(ipoa.Box(center, rng.uniform(*box, 3), q))
        else:
            out.append(ipoa.Cylinder(center, rng.uniform(*cylinder), rng.uniform(*length), q))
    return out


@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_fitted_capsules_enclose_every_vertex_and_are_covered(robot):
    """The claim the lower bound rests on: every vertex (and primitive ball) of a link's
    collision geometry lies inside the link's capsule; so every capsule has an exact level."""
    arm = ipoa.load_arm(robot)
    model = arm.model
    capsule_of = {capsule_link(arm, c): c for c in range(len(arm.capsules))}
    checked = 0
    for obj in arm.collision_model.geometryObjects:
        c = capsule_of[geometry_link(model, obj)]
        capsule = arm.capsules[c]
        frame = model.frames[find_frame_id(model, capsule.frame)]
        to_frame = frame.placement.actInv(obj.placement)
        centres, radii = geometry_points(obj.geometry, obj.name)
        local = centres @ to_frame.rotation.T + to_frame.translation
        outside = compute_segment_point_distances(capsule.a[None], capsule.b[None], local)[0] + radii - capsule.radius
        assert outside.max() <= 1e-9, (obj.name, outside.max())
        checked += len(local)
    assert checked > 500
    geometry = ExactGeometry(arm)
    assert geometry.covered.all()
    assert np.all(geometry.rotation_lever <= arm.capsule_radii + 1e-12) and np.all(geometry.rotation_lever > 0)


def test_the_paper_arm_has_no_exact_level(one_obstacle):
    assert one_obstacle.exact_model is None
    assert not ExactGeometry(one_obstacle.arm).any_covered  # bare rods: the rods are the model
    with pytest.raises(InvalidInputError) as err:
        dataclasses.replace(one_obstacle, exact=True)
    assert err.value.field == "exact"
    with pytest.raises(InvalidInputError):
        dataclasses.replace(one_obstacle, exact="yes")


def _independent_clearances(model: ClearanceModel, q: np.ndarray) -> np.ndarray:
    """Every pair's clearance on the link geometry, by Pinocchio's own geometry placements and
    Coal (meshes as their convex hulls): the smallest distance over the two links' objects."""
    arm = model.arm
    geometry = arm.collision_model
    data, gdata = arm.model.createData(), geometry.createData()
    pin.updateGeometryPlacements(arm.model, data, geometry, gdata, arm.to_pinocchio(q))
    objects: dict[str, list] = {}
    for g, obj in enumerate(geometry.geometryObjects):
        shape = obj.geometry
        if isinstance(shape, coal.BVHModelBase):
            shape = shape.convex  # its hull (built by ExactGeometry)
        pose = coal.Transform3s(gdata.oMg[g].rotation, gdata.oMg[g].translation)
        objects.setdefault(geometry_link(arm.model, obj), []).append((shape, pose))
    request = coal.DistanceRequest()
    request.gjk_tolerance = 1e-10

    def distance(a, b) -> float:
        return min(coal.distance(*x, *y, request, coal.DistanceResult()) for x in a for y in b)

    O = len(model.obstacles)
    out = []
    for k, pair in enumerate(model.pairs):
        first, second = model.pair_capsules[k]
        mine = objects[capsule_link(arm, first)]
        if pair.kind == "obstacle":
            obstacle = model.obstacles[k % O]
            out.append(distance(mine, [(obstacle.to_coal(), obstacle.transform)]) - model.margin)
        elif pair.kind == "floor":
            out.append(distance(mine, [(model.floor.to_coal(), model.floor.transform)]) - model.margin)
        else:
            out.append(distance(mine, objects[capsule_link(arm, second)]))
    return np.array(out)


@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_exact_distances_equal_an_independent_pinocchio_coal_path(robot, rng):
    """Batched frame placements (ChainKinematics) against Pinocchio's geometry placements, on
    obstacles of every type, the floor and the self-collision pairs; and the capsule
    clearance is a lower bound wherever the capsule is clear."""
    arm = ipoa.load_arm(robot) if robot == "ur5" else _panda()
    model = ClearanceModel(arm, _mixed_obstacles(rng), margin=0.01, floor=ipoa.Floor(-0.005))
    exact = ExactModel(model)
    assert exact.covered_pairs.all()
    qs = rng.uniform(np.maximum(arm.lower, -np.pi), np.minimum(arm.upper, np.pi), (6, arm.dof))
    P = model.n_pairs
    batched = exact.compute(np.repeat(qs, P, axis=0), np.tile(np.arange(P), len(qs))).reshape(len(qs), P)
    assert exact.elements == len(qs) * P and exact.seconds > 0
    for q, values in zip(qs, batched):
        np.testing.assert_allclose(values, _independent_clearances(model, q), atol=1e-7, rtol=0)
        capsule = model.compute_reference(q)
        clear = capsule > 0
        assert np.all(capsule[clear] <= values[clear] + 1e-9)
    assert (batched < 0).any() and (batched > 0).any()


@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_exact_distance_is_a_lower_bound_on_the_meshes_themselves(robot, rng):
    """A hull encloses its mesh: the exact level never claims more clearance than Coal finds
    on the BVH meshes (equal for the Panda's convex meshes)."""
    arm = ipoa.load_arm(robot) if robot == "ur5" else _panda()
    obstacles = _mixed_obstacles(rng, 6)
    model = ClearanceModel(arm, obstacles, cull_unreachable=False)
    exact = ExactModel(model)
    O = len(obstacles)
    geometry = arm.collision_model
    data, gdata = arm.model.createData(), geometry.createData()
    compared = 0
    for q in rng.uniform(np.maximum(arm.lower, -np.pi), np.minimum(arm.upper, np.pi), (4, arm.dof)):
        values = exact.compute(np.repeat(q[None], model.n_obstacle_pairs, 0), np.arange(model.n_obstacle_pairs)).reshape(-1, O)
        pin.updateGeometryPlacements(arm.model, data, geometry, gdata, arm.to_pinocchio(q))
        for g, obj in enumerate(geometry.geometryObjects):
            c = arm.capsule_names.index(geometry_link(arm.model, obj))
            pose = coal.Transform3s(gdata.oMg[g].rotation, gdata.oMg[g].translation)
            for o, obstacle in enumerate(obstacles):
                mesh = coal.distance(obj.geometry, pose, obstacle.to_coal(), obstacle.transform, coal.DistanceRequest(), coal.DistanceResult())
                if mesh > 0:  # (Coal's BVH distance is not a depth when they overlap)
                    assert values[c, o] <= mesh + 1e-7
                    compared += 1
    assert compared > 100


def test_a_goal_the_capsules_overlap_but_the_geometry_clears_is_accepted(shelf):
    capsule = shelf.clearance_model.compute_reference(shelf.goal)
    assert capsule.min() < -1e-3  # the capsules overlap the shelf by millimetres
    exact = shelf.exact_model.compute_reference(shelf.goal)
    assert exact.min() > 0
    with pytest.raises(CollisionError) as err:
        dataclasses.replace(shelf, exact=False)
    assert "overlap by" in str(err.value)


def test_a_goal_whose_geometry_collides_is_refused_with_the_link_part_and_depth():
    """cage 08's goal: the capsules overlap the cube by 3 mm, the geometry clears it. Move
    the cube along the line between the nearest points until it overlaps the geometry by
    2 mm: then the goal is refused, with the link, its geometry object and the depth."""
    problem = _scene("cage_panda-08").to_problem()
    exact = problem.exact_model
    capsule = problem.clearance_model.compute_reference(problem.goal)
    everything = exact.refine(problem.goal[None], capsule[None], np.inf)[0]
    obstacle_pairs = np.arange(problem.clearance_model.n_obstacle_pairs)
    k = int(obstacle_pairs[np.argmin(everything[obstacle_pairs])])
    contact = exact.contact(problem.goal, k)
    assert 0 < contact.distance < 0.01 and capsule[k] < 0
    index = [o.label(i) for i, o in enumerate(problem.obstacles)].index(contact.other)
    cube = problem.obstacles[index]
    R, t = exact.geometry.frame_placements(problem.goal[None])
    c = problem.arm.capsule_names.index(contact.body)
    part = next(p for p in exact.geometry.parts[c] if p.name == contact.part)
    pose = coal.Transform3s(R[0, c] @ part.rotation, R[0, c] @ part.translation + t[0, c])
    result = coal.DistanceResult()
    coal.distance(part.shape, pose, cube.to_coal(), cube.transform, coal.DistanceRequest(), result)
    toward = result.getNearestPoint1() - result.getNearestPoint2()
    moved = dataclasses.replace(cube, center=cube.center + (contact.distance + 0.002) * toward / np.linalg.norm(toward))
    obstacles = list(problem.obstacles)
    obstacles[index] = moved
    with pytest.raises(CollisionError) as err:
        dataclasses.replace(problem, obstacles=obstacles)
    message = str(err.value)
    assert err.value.field == "goal"
    assert "the link geometry itself" in message and f"{contact.body} ({contact.part}) and {contact.other} overlap by" in message
    depth = float(message.split("overlap by ")[1].split(" mm")[0])
    assert 1.5 <= depth <= 2.5


def test_the_fitness_takes_exact_distances_below_the_margin(shelf):
    """Near a solved plan, the batched fitness replaces exactly the elements whose capsule
    clearance is below the margin (0) but within the pair's looseness of it, and their
    neighbours two samples either side, by the larger of the capsule's and the geometry's
    clearance, for every candidate that does not surely collide (a deeper element); samples
    the capsules alone would penalise become clear."""
    solved = ipoa.plan(shelf, seed=0)
    assert solved.success
    n = len(solved.intermediate_points)
    fitness = Fitness(shelf, n)
    rng = np.random.default_rng(3)
    X = np.concatenate([solved.intermediate_points[None] + rng.normal(0.0, 0.02, (5, n, shelf.dof)), shelf.straight_line_points(n)[None]])
    X = np.clip(X, shelf.arm.lower, shelf.arm.upper)
    exact = shelf.exact_model
    before = exact.elements
    fast = fitness.evaluate(X)
    q = fitness.sample_configurations(X)
    segments, tip = shelf.arm.compute_body_points(q)
    capsule = shelf.clearance_model.compute(segments)
    loose = capsule + exact.pair_looseness
    below = (capsule < 1e-9) & (loose >= 1e-9)
    surely = ((capsule < 1e-9) & (loose < 1e-9)).reshape(len(X), -1).any(axis=1)
    assert surely.any() and not surely.all()  # the straight line collides for sure
    chosen = below.copy()
    for shift in (1, 2):  # and the same pair's neighbours, two samples either side
        chosen[:, shift:] |= below[:, :-shift]
        chosen[:, :-shift] |= below[:, shift:]
    chosen[surely] = False
    assert exact.elements - before == chosen.sum() > 0
    expected = capsule.copy()
    b, k, p = np.nonzero(chosen)
    expected[b, k, p] = np.maximum(capsule[b, k, p], exact.compute(q[b, k], p))
    np.testing.assert_allclose(fast.total, fitness._terms(q, tip, segments, expected).total, atol=1e-9, rtol=0)
    assert (expected[below & chosen] > 0).any()  # samples the capsules alone would penalise are clear
    assert fast.penalty.min() < fitness._terms(q, tip, segments, capsule).penalty.min()


def _dense_exact_minimum(problem: ipoa.Problem, trajectory: Trajectory, dt: float, band: float) -> float:
    """Smallest clearance over the motion sampled every ``dt`` [s]: the exact level for
    every element whose capsule clearance is under ``band`` (elsewhere the capsule's, which
    the geometry's is at least)."""
    _, q = trajectory.sample(dt)
    capsule = problem.clearance_model.compute(problem.arm.compute_body_points(q)[0])
    return float(problem.exact_model.refine(q, capsule, band).min())


def test_certificate_is_never_above_dense_sampling_near_a_tight_goal(shelf):
    """Motions into the goal from nearby: the capsules overlap the shelf at the goal, the
    certificate proves the geometry clear and never claims more than 0.1 ms sampling finds
    on it, nor than Coal finds on the BVH meshes."""
    rng = np.random.default_rng(0)
    proven = 0
    for _ in range(3):
        near = np.clip(shelf.goal + rng.normal(0.0, 0.01, shelf.dof), shelf.arm.lower, shelf.arm.upper)
        trajectory = Trajectory.from_waypoints(np.stack([near, shelf.goal]), shelf.arm.limits, "stop")
        certificate = certify(shelf, trajectory)
        assert certificate.geometry == "capsules+meshes"
        dense = _dense_exact_minimum(shelf, trajectory, 1e-4, certificate.min_clearance_lower_bound + 0.01)
        assert certificate.min_clearance_lower_bound <= dense + 1e-9
        assert certificate.sampled_min_clearance >= dense - 1e-9
        _, q = trajectory.sample(1e-3)
        assert (
            certificate.min_clearance_lower_bound <= compute_mesh_clearance(shelf.arm, shelf.obstacles, shelf.floor, shelf.rod_radius, q[-50:]) + 1e-9
        )
        proven += certificate.collision_free
    assert proven >= 2


@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_plans_are_certified_on_the_geometry_and_clear_of_the_meshes(robot, shelf):
    """A planned motion (a UR5 peer scene; the shelf grasp): the bound is never above dense
    exact sampling, and Coal finds the BVH meshes clear at every 1 ms sample near an obstacle
    (elsewhere the capsules, which enclose the meshes, are clear by 5 mm)."""
    from ipoa.peers import peer_scenes

    problem = peer_scenes("ur5", 1)[0] if robot == "ur5" else shelf
    plan = ipoa.plan(problem, seed=0)
    assert plan.success, plan.message
    bound = plan.certificate.min_clearance_lower_bound
    assert bound <= _dense_exact_minimum(problem, plan.trajectory, 1e-3, bound + 0.01) + 1e-9
    assert plan.metrics.min_clearance >= bound - 1e-9
    _, q = plan.trajectory.sample(1e-3)
    capsule = problem.clearance_model.compute(problem.arm.compute_body_points(q)[0])
    near = capsule.min(axis=1) < 0.005
    assert compute_mesh_clearance(problem.arm, problem.obstacles, problem.floor, problem.rod_radius, q[near]) >= 0 if near.any() else True


def test_refine_minimum_gives_the_exact_minimum(shelf):
    _, q = Trajectory.from_waypoints(np.stack([shelf.start, shelf.goal]), shelf.arm.limits, "stop").sample(0.05)
    capsule = shelf.clearance_model.compute(shelf.arm.compute_body_points(q)[0])
    exact = shelf.exact_model
    refined = exact.refine_minimum(q, capsule)
    everything = exact.refine(q, capsule, np.inf)
    assert refined.min() == pytest.approx(everything.min(), abs=1e-12)
    assert np.all(refined >= capsule - 1e-9) and np.all(refined <= everything + 1e-12)


@pytest.mark.parametrize("backend", ["compiled", "coal"])
def test_pair_minima_are_refine_minimums_bit_for_bit(shelf, backend, monkeypatch):
    """The metrics' exact minimum per pair, searched on the candidates alone, is
    refine_minimum's to the bit: on a motion through the shelf (capsules and geometry
    overlap it) and on a UR5 plan (clear; its upper arm's capsule dips towards the floor on
    every sample, its geometry does not), with a wide band too; and from a first bound far
    too low (a looseness of -1 m), where the clear motion's search outgrows it and starts
    again."""
    from ipoa.peers import peer_scenes

    ur5 = peer_scenes("ur5", 1)[0]
    ips = shelf.straight_line_points(1) + np.random.default_rng(3).normal(0.0, 0.2, (1, shelf.dof))
    waypoints = np.vstack([shelf.start, np.clip(ips, shelf.arm.lower, shelf.arm.upper), shelf.goal])
    through_shelf = Trajectory.from_waypoints(waypoints, shelf.arm.limits, "stop")
    for problem, trajectory in ((shelf, through_shelf), (ur5, ipoa.plan(ur5, seed=0).trajectory)):
        _, q = trajectory.sample(0.01)
        capsule = problem.clearance_model.compute(problem.arm.compute_body_points(q)[0])
        for band in (2e-3, 0.05):
            exact = ExactModel(problem.clearance_model, backend=backend)
            expected = exact.refine_minimum(q, capsule, band).min(axis=0)
            before = exact.elements
            np.testing.assert_array_equal(exact.pair_minima(q, capsule, band), expected)
            assert 0 < exact.elements - before <= before  # only elements refine_minimum refined too
            low = ExactModel(problem.clearance_model, backend=backend)
            low.__dict__["covered_looseness"] = np.full(len(problem.clearance_model.pairs), -1.0)
            scans: list = []
            monkeypatch.setattr(low, "_candidates", lambda *args, scans=scans, scan=low._candidates: scans.append(args) or scan(*args))
            np.testing.assert_array_equal(low.pair_minima(q, capsule, band), expected)
            assert (len(scans) > 1) == (problem is ur5)  # the colliding motion's search stays under 0
    assert expected.min() > 0 and np.any(capsule[:, ur5.exact_model.covered_pairs] < 0.01)
    empty = ur5.exact_model.pair_minima(q[:0], capsule[:0])
    assert empty.shape == (capsule.shape[1],) and np.all(empty == np.inf)


def test_a_pose_goal_inside_the_capsules_but_clear_of_the_geometry_is_solved(shelf):
    arm = shelf.arm
    data = arm.model.createData()
    pin.framesForwardKinematics(arm.model, data, arm.to_pinocchio(shelf.goal))
    pose = data.oMf[find_frame_id(arm.model, arm.tip)]
    quaternion = pin.Quaternion(pose.rotation).coeffs()  # (x, y, z, w)
    q = ipoa.solve_pose(arm, pose.translation, quaternion, start=shelf.goal, obstacles=shelf.obstacles)
    np.testing.assert_allclose(q, shelf.goal, atol=1e-9)
    assert shelf.clearance_model.compute_reference(q).min() < 0  # the capsules alone would refuse it


@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_looseness_bounds_how_much_clearer_the_geometry_is(robot, rng):
    """The fitness skips elements so deep that the geometry must collide too: for links of
    one convex piece, geometry clearance <= capsule clearance + looseness, overlapping or not
    (small spheres scattered around each link, most inside its capsule)."""
    arm = ipoa.load_arm(robot) if robot == "ur5" else _panda()
    geometry = ExactGeometry.for_arm(arm)
    assert np.all(geometry.looseness[geometry.covered] > 0)
    checked = 0
    for q in rng.uniform(np.maximum(arm.lower, -np.pi), np.minimum(arm.upper, np.pi), (3, arm.dof)):
        _, origins = geometry.frame_placements(q[None])
        spheres = [ipoa.Sphere(o + rng.uniform(-0.08, 0.08, 3), rng.uniform(0.005, 0.03)) for o in origins[0] for _ in range(3)]
        model = ClearanceModel(arm, spheres, cull_unreachable=False)
        exact = ExactModel(model)
        single = np.array([len(geometry.parts[c]) == 1 for c in model.pair_capsules[:, 0]])
        pairs = np.flatnonzero(single[: model.n_obstacle_pairs])
        capsule = model.compute_reference(q)[pairs]
        values = exact.compute(np.repeat(q[None], len(pairs), 0), pairs)
        assert np.all(values <= capsule + exact.pair_looseness[pairs] + 1e-7)
        checked += int((capsule < 0).sum())
    assert checked > 10
    deep = np.full((1, model.n_pairs), -1.0)  # a metre deep: nothing to compute
    assert np.array_equal(exact.refine(np.zeros((1, arm.dof)), deep, 0.0, deep=False), deep)


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_the_shared_chain_walk_gives_the_body_points_and_the_exact_distances_bit_for_bit(name):
    """``ExactModel.body_points_and_frames`` (one chain walk for the arm's body points and
    some capsules' frames, ``ChainKinematics.packed_with``) gives the compiled body points
    to the bit, and ``compute_at`` on those frames the distances ``compute`` gives walking
    the chain itself; ``pair_minima`` with the frames, refine_minimum's minima."""
    pytest.importorskip("numba")
    from ipoa.peers import peer_scenes
    from ipoa.planning.compiled import body_points

    problem = peer_scenes(name, 1)[0]
    exact = ExactModel(problem.clearance_model, backend="compiled")
    trajectory = ipoa.plan(problem, seed=0).trajectory
    _, q = trajectory.sample(0.005)
    C = len(problem.arm.capsules)
    expected_segments, expected_tip = body_points(problem.arm, q)
    for capsules in (tuple(range(C)), (2,), (1, C - 1)):
        segments, tip, frames = exact.body_points_and_frames(q, capsules)
        assert segments.tobytes() == expected_segments.tobytes() and tip.tobytes() == expected_tip.tobytes()
        served = np.flatnonzero(frames[2])
        assert len(served) and np.all(frames[1][list(capsules)] >= 0)
        rows = np.repeat(np.arange(len(q)), len(served))
        pairs = np.tile(served, len(q))
        assert exact.compute_at(frames[0], frames[1], rows, pairs).tobytes() == exact.compute(q[rows], pairs).tobytes()
        capsule = problem.clearance_model.compute(segments)
        expected = exact.refine_minimum(q, capsule, 2e-3).min(axis=0)
        np.testing.assert_array_equal(exact.pair_minima(q, capsule, 2e-3, frames=frames), expected)
    assert ExactModel(problem.clearance_model, backend="coal").body_points_and_frames(q, (2,)) is None
    # compute_at refuses what its kernel would read out of place: a pair without frames, a
    # row beyond the configurations, rows and pairs of different lengths.
    unserved = int(np.flatnonzero(~frames[2])[0])
    for rows, pairs, field in (([0], [unserved], "pairs"), ([len(q)], [int(served[0])], "rows"), ([0, 1], [int(served[0])], "rows")):
        with pytest.raises(InvalidInputError, match=field):
            exact.compute_at(frames[0], frames[1], np.array(rows), np.array(pairs))


def test_measuring_a_ur5_motion_walks_the_upper_arm_frames_with_the_body_points(monkeypatch):
    """The UR5's upper arm sits within 1 cm of the floor at both ends of every peer move: the
    metrics take its frames with the body points (``metrics._pinned_capsules``), and measure
    the same numbers as without."""
    pytest.importorskip("numba")
    import ipoa.planning.metrics as metrics
    from ipoa.peers import peer_scenes

    problem = peer_scenes("ur5", 1)[0]
    trajectory = ipoa.plan(problem, seed=0).trajectory
    upper_arm = [c.name for c in problem.arm.capsules].index("upper_arm_link")
    assert metrics._pinned_capsules(problem, np.stack([problem.start, problem.goal])) == (upper_arm,)
    shared = metrics.measure_motion(problem, trajectory, dt=2.5e-3)
    monkeypatch.setattr(metrics, "_pinned_capsules", lambda problem, ends: ())
    alone = metrics.measure_motion(problem, trajectory, dt=2.5e-3)
    assert dict(shared.pair_clearances) == dict(alone.pair_clearances)
    assert (shared.min_clearance, shared.ee_path_length, shared.joint_variation) == (alone.min_clearance, alone.ee_path_length, alone.joint_variation)
