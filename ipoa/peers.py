"""Peer benchmark: ipoa against OMPL's RRT-Connect, on seeded scenes for the UR5 and the Panda.

``python -m ipoa.peers [--scenes N] [--out FILE]`` runs it and prints a table.

Scenes (:func:`peer_scenes`): start and goal uniform in the joint limits (clipped to
``[-pi, pi]``), collision-free, a floor at ``z = -0.005`` m, and 1-4 spheres (the count cycles
1, 2, 3, 4 over the scenes) of radius 5-15 cm, each centred on the axis of a capsule of a moving
link at a configuration on the direct joint-space line (the ``k``-th of ``n`` spheres at a
fraction in ``[(k + 0.25) / n, (k + 0.75) / n]`` of the move); a sphere is kept only when it
also collides with the URDF's collision meshes there, so the direct move collides with the
capsules and with the real meshes.

The peer (:func:`plan_rrt_connect`) is OMPL's RRT-Connect as an OMPL user would set it up: a
``RealVectorStateSpace`` with the arm's joint limits, a state validity checker on the REAL
collision meshes (:class:`MeshChecker`), the motion check at OMPL's longest-valid-segment
resolution (``check_resolution`` x the space's maximum extent, 1 % by default, as OMPL's own
default), ``SimpleSetup.simplifySolution()``, and the path reported as joint waypoints joined by
straight joint-space segments (no time parametrisation).

The validity check (:class:`~ipoa.collision.reference.MeshChecker`), Pinocchio + Coal, a configuration ``q`` is valid
when none of these pairs collide (Coal ``collide`` through ``pin.computeCollisions`` after
``pin.updateGeometryPlacements`` with ``arm.to_pinocchio(q)``):

1. every geometry object of the arm's ``collision_model`` (the URDF's collision meshes and
   primitives of the chain, base included) with every obstacle (``obstacle.to_coal()`` at
   ``obstacle.transform``), with a security margin of the scene's ``rod_radius``;
2. every geometry object on a moving joint (``parentJoint > 0``; the base is not checked, as
   ipoa does not check the base capsule) with the floor, with the same margin. The floor is
   ``z <= floor.height``; it is checked as a box 100 m x 100 m x 50 m whose top face is at
   ``floor.height`` (identical for arms within 50 m of the base; Coal's mesh-halfspace test
   prunes nothing and costs ~50x more, the result is the same);
3. every geometry object of link ``A`` with every one of link ``B`` for each pair ``(i, j)`` of
   ``arm.self_collision_pairs`` (the non-adjacent link pairs ipoa checks, less those the SRDF
   disables and those overlapping at the neutral pose), where a capsule's link is the capsule's
   name when that is a link (BODY frame) and its frame otherwise, and a geometry object's link
   is its ``parentFrame`` (the grouping of :func:`ipoa.model.capsule_fit.fit_link_capsules`).

Joint limits are enforced by the state space. The dense check (:meth:`MeshChecker.check_path`)
resamples a joint-space polyline so that no joint moves more than ``DENSE_STEP`` (0.002 rad)
between samples and applies the same check at every sample; for ipoa, the polyline is the
trajectory sampled every 2 ms (``plan.trajectory.sample(0.002)``, subdivided further where a
joint moves more than 0.002 rad in 2 ms).

Seeding: OMPL has one process-wide seed, which only takes effect before OMPL's first random
number is drawn (``ompl.util.RNG.setSeed`` is ignored afterwards, and ignores 0). So each
RRT-Connect run is made in a forked child process (``isolate=True``, the default where
``os.fork`` exists) that seeds OMPL with ``seed + 1``: a run depends on the scene and the seed
alone, whatever ran before it. Its time is measured inside the child (not counting the fork).

The second peer (:func:`plan_roboplan`), when roboplan (pip ``roboplan``, a C++ core on
Pinocchio) imports, is roboplan's RRT-Connect followed by its path shortcutting, with roboplan's
own collision checking (Pinocchio + Coal on the same URDF and SRDF, loaded by roboplan) given
exactly the pairs, margin, obstacles and floor of :class:`MeshChecker`
(:func:`build_roboplan_scene`); its paths are checked by the same dense check. roboplan seeds
its planner and shortcutter per instance, so it runs in this process.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import pickle
import platform
import sys
import time
import warnings
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .collision.clearance import ClearanceModel
from .collision.exact import capsule_link, geometry_link
from .collision.reference import DENSE_STEP, FLOOR_DEPTH, FLOOR_HALF_EXTENT, MeshChecker, densify
from .errors import IpoaError
from .model.arm import Arm
from .model.kinematics import find_frame_id
from .model.obstacles import Box, Cylinder, Floor, Sphere
from .planning.problem import Problem
from .robots.loading import load_arm
from .validation import check_integer, check_positive

__all__ = [
    "PEER_ROBOTS",
    "DEFAULT_CHECK_RESOLUTION",
    "FLOOR_HEIGHT",
    "RRTResult",
    "peer_scenes",
    "plan_rrt_connect",
    "ee_path_length",
    "run_peer_benchmark",
    "ompl_available",
    "ROBOPLAN",
    "ROBOPLAN_CHECK_STEP",
    "ROBOPLAN_MAX_NODES",
    "RoboplanResult",
    "build_roboplan_scene",
    "plan_roboplan",
    "roboplan_available",
    "roboplan_full_positions",
    "roboplan_version",
    "main",
]

PEER_ROBOTS = ("ur5", "panda")
"""Robots :func:`peer_scenes` knows."""
DEFAULT_CHECK_RESOLUTION = 0.01
"""OMPL's longest valid segment as a fraction of the state space's maximum extent (OMPL's default)."""
FLOOR_HEIGHT = -0.005
"""Floor of the peer scenes [m]."""
SPHERE_RADII = (0.05, 0.15)
"""Range of the spheres' radii [m]."""
MAX_SPHERES = 4
_ROBOT_KEYS = {"ur5": 5, "panda": 7}  # mixed into the scene seeds


# --------------------------------------------------------------------------------------
# the validity check on the real meshes
# --------------------------------------------------------------------------------------


def ee_path_length(arm: Arm, waypoints: np.ndarray, step: float = DENSE_STEP) -> float:
    """Length [m] of the tip's path along the joint-space polyline through ``waypoints``,
    measured on :func:`densify` samples.
    """
    _, tips = arm.compute_body_points(densify(waypoints, step))
    return float(np.linalg.norm(np.diff(tips, axis=0), axis=1).sum())


# --------------------------------------------------------------------------------------
# scenes
# --------------------------------------------------------------------------------------


def peer_scenes(robot: str, n_scenes: int, seed: int = 0) -> list[Problem]:
    """Seeded scenes for ``robot`` (``"ur5"`` or ``"panda"``) whose direct moves collide.

    Scene ``i`` is drawn from ``np.random.default_rng([seed, robot key, i])`` alone, so the
    first scenes are the same for any ``n_scenes``. See the module docstring.

    Raises:
        ValueError: Unknown robot or ``n_scenes < 0``.
    """
    if robot not in _ROBOT_KEYS:
        raise ValueError(f"peer scenes exist for {', '.join(PEER_ROBOTS)}, not {robot!r}")
    check_integer(n_scenes, "n_scenes", minimum=0)
    arm = load_arm(robot)
    return [_scene(arm, np.random.default_rng([seed, _ROBOT_KEYS[robot], i]), i % MAX_SPHERES + 1) for i in range(n_scenes)]


def _scene(arm: Arm, rng: np.random.Generator, n_spheres: int) -> Problem:
    lower, upper = np.maximum(arm.lower, -math.pi), np.minimum(arm.upper, math.pi)
    floor = Floor(FLOOR_HEIGHT)
    moving = [i for i, c in enumerate(arm.capsules) if arm.model.frames[find_frame_id(arm.model, c.frame)].parentJoint > 0]
    free_of_floor = ClearanceModel(arm, [], 0.0, floor)
    while True:
        start, goal = rng.uniform(lower, upper), rng.uniform(lower, upper)
        # The batched clearances screen the candidates (Problem's own check, with Coal, is
        # ~50x slower); the Problem below is the judge.
        ends, _ = arm.compute_body_points(np.stack([start, goal]))
        if free_of_floor.compute(ends).min() < 0:
            continue
        spheres: list[Sphere] = []
        for k in range(n_spheres):
            for _ in range(20):
                f = (k + rng.uniform(0.25, 0.75)) / n_spheres
                q = start + f * (goal - start)
                segments, _ = arm.compute_body_points(q)
                a, b = segments[moving[int(rng.integers(len(moving)))]]
                sphere = Sphere(a + rng.uniform(0.0, 1.0) * (b - a), float(rng.uniform(*SPHERE_RADII)), f"ball{k + 1}")
                if ClearanceModel(arm, [sphere]).compute(ends).min() < 0:
                    continue  # the sphere touches the start or the goal
                if MeshChecker(arm, [sphere]).collides(q):  # across the real meshes too, not only the capsules
                    spheres.append(sphere)
                    break
            else:
                break
        if len(spheres) < n_spheres:
            continue
        try:
            Problem(arm, start, goal, spheres, 0.0, floor=floor, exact=False)  # chosen on the capsules, as before the exact level
            return Problem(arm, start, goal, spheres, 0.0, floor=floor)
        except IpoaError:
            continue


# --------------------------------------------------------------------------------------
# RRT-Connect
# --------------------------------------------------------------------------------------


@dataclass
class RRTResult:
    """One RRT-Connect run.

    Attributes:
        success: OMPL found an exact solution within the time limit.
        time_s: Wall time [s]: checker and OMPL set-up, solve and simplification.
        solve_time_s: Of which OMPL's solve [s].
        simplify_time_s: Of which ``simplifySolution`` [s].
        waypoints: The simplified path, joint waypoints, shape ``(n, dof)`` (empty on failure).
        ee_path_length: Tip path length of the straight joint-space segments [m] (nan on failure).
        joint_path_length: Sum over segments of the Euclidean joint-space length [rad].
        dense: :meth:`MeshChecker.check_path` of the path at ``DENSE_STEP`` (empty on failure).
        validity_checks: State validity checks OMPL made.
        check_resolution: Longest valid segment as a fraction of the maximum extent.
        longest_valid_segment: The same [rad, Euclidean in joint space].
        seed: The seed given; OMPL was seeded with ``seed + 1``.
        reproducible: Whether OMPL's seed took effect: the run was the first in its process
            (always, with ``isolate``) to draw OMPL random numbers, as far as this module knows.
        status: OMPL's planner status, or the error.
    """

    success: bool
    time_s: float
    solve_time_s: float
    simplify_time_s: float
    waypoints: np.ndarray
    ee_path_length: float
    joint_path_length: float
    dense: dict[str, Any] = field(default_factory=dict)
    validity_checks: int = 0
    check_resolution: float = DEFAULT_CHECK_RESOLUTION
    longest_valid_segment: float = math.nan
    seed: int = 0
    reproducible: bool = False
    status: str = ""

    def to_data(self, waypoints: bool = False) -> dict[str, Any]:
        """JSON-ready form (the waypoints only if asked)."""
        data = asdict(self)
        data["waypoints"] = self.waypoints.tolist() if waypoints else len(self.waypoints)
        return data


_OMPL_SEEDED_HERE = False  # whether this process has drawn OMPL random numbers


def _rrt_connect(problem: Problem, time_limit: float, seed: int, check_resolution: float, simplify: bool) -> RRTResult:
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    global _OMPL_SEEDED_HERE
    ou.setLogLevel(ou.LOG_ERROR)
    reproducible = not _OMPL_SEEDED_HERE  # as far as this module knows: nothing else drew OMPL numbers
    if not _OMPL_SEEDED_HERE:
        ou.RNG.setSeed(int(seed) + 1)
        _OMPL_SEEDED_HERE = True
    started = time.perf_counter()
    arm = problem.arm
    dof = arm.dof
    checker = MeshChecker.from_problem(problem)
    space = ob.RealVectorStateSpace(dof)
    bounds = ob.RealVectorBounds(dof)
    for j in range(dof):
        bounds.setLow(j, float(arm.lower[j]))
        bounds.setHigh(j, float(arm.upper[j]))
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    collides = checker.collides

    def valid(state: Any) -> bool:
        return not collides(np.array(state[0:dof]))

    setup.setStateValidityChecker(valid)
    si = setup.getSpaceInformation()
    si.setStateValidityCheckingResolution(float(check_resolution))
    start, goal = si.allocState(), si.allocState()
    for j in range(dof):
        start[j] = float(problem.start[j])
        goal[j] = float(problem.goal[j])
    setup.setStartAndGoalStates(start, goal)
    setup.setPlanner(og.RRTConnect(si))
    setup.setup()
    longest = float(si.getMaximumExtent() * si.getStateValidityCheckingResolution())
    solve_started = time.perf_counter()
    status = setup.solve(float(time_limit))
    solve_time = time.perf_counter() - solve_started
    success = bool(setup.haveExactSolutionPath())
    simplify_time = 0.0
    waypoints = np.empty((0, dof))
    if success:
        if simplify:
            simplify_started = time.perf_counter()
            setup.simplifySolution()
            simplify_time = time.perf_counter() - simplify_started
        path = setup.getSolutionPath()
        waypoints = np.array([state[0:dof] for state in path.getStates()], dtype=float)
    elapsed = time.perf_counter() - started
    return RRTResult(
        success=success,
        time_s=elapsed,
        solve_time_s=solve_time,
        simplify_time_s=simplify_time,
        waypoints=waypoints,
        ee_path_length=math.nan,
        joint_path_length=math.nan,
        validity_checks=checker.checks,
        check_resolution=float(check_resolution),
        longest_valid_segment=longest,
        seed=int(seed),
        reproducible=reproducible,
        status=str(status),
    )


def _in_child(fn: Any, *args: Any) -> Any:
    """``fn(*args)`` in a forked child process; its result comes back pickled."""
    read_end, write_end = os.pipe()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # Python >= 3.12 warns about fork with threads
        pid = os.fork()
    if pid == 0:  # the child: never return into the caller's code
        try:
            os.close(read_end)
            try:
                payload = pickle.dumps(("ok", fn(*args)))
            except BaseException as err:  # noqa: BLE001 - report anything to the parent
                payload = pickle.dumps(("error", f"{type(err).__name__}: {err}"))
            with os.fdopen(write_end, "wb") as pipe:
                pipe.write(payload)
        finally:
            os._exit(0)  # no interpreter teardown (and no nanobind leak report) in the child
    os.close(write_end)
    with os.fdopen(read_end, "rb") as pipe:
        payload = pipe.read()
    _, code = os.waitpid(pid, 0)
    if not payload:
        return ("error", f"the child process died (wait status {code})")
    return pickle.loads(payload)


def plan_rrt_connect(
    problem: Problem,
    time_limit: float = 5.0,
    seed: int = 0,
    check_resolution: float = DEFAULT_CHECK_RESOLUTION,
    simplify: bool = True,
    isolate: bool | None = None,
    dense_step: float | None = DENSE_STEP,
) -> RRTResult:
    """Plan ``problem`` with OMPL's RRT-Connect on the real collision meshes.

    Args:
        problem: The scene (its arm needs collision geometry).
        time_limit: OMPL's solve time [s].
        seed: Seed; OMPL is seeded with ``seed + 1`` (OMPL ignores 0).
        check_resolution: OMPL's state validity checking resolution: the longest segment
            checked as one motion, as a fraction of the state space's maximum extent.
        simplify: Run ``SimpleSetup.simplifySolution()`` (what OMPL users do).
        isolate: Run in a forked child so that the seed takes effect (default: where
            ``os.fork`` exists). Without it only the first run in a process is reproducible.
        dense_step: Check the returned path densely at this joint step [rad], and measure its
            tip path length; None skips both (not timed either way).

    Raises:
        ImportError: ``ompl`` is not installed.
        IpoaError: The arm has no collision geometry, or OMPL failed (the message says how).
    """
    import ompl.base  # noqa: F401 - fail here, in the caller, when OMPL is missing

    if isolate is None:
        isolate = hasattr(os, "fork")
    args = (problem, float(time_limit), int(seed), float(check_resolution), bool(simplify))
    if isolate:
        kind, value = _in_child(_rrt_connect, *args)
        if kind != "ok":
            raise IpoaError(f"RRT-Connect failed: {value}")
        result: RRTResult = value
    else:
        result = _rrt_connect(*args)
    if result.success:
        w = result.waypoints
        result.joint_path_length = float(np.linalg.norm(np.diff(w, axis=0), axis=1).sum())
        if dense_step is not None:
            result.ee_path_length = ee_path_length(problem.arm, w, dense_step)
            result.dense = MeshChecker.from_problem(problem).check_path(w, dense_step)
    return result


# --------------------------------------------------------------------------------------
# roboplan
# --------------------------------------------------------------------------------------

ROBOPLAN_CHECK_STEP = 0.05
"""roboplan's own default edge collision-check step (``RRTOptions.collision_check_step_size``
and ``PathShortcuttingOptions.max_step_size``) [rad, Euclidean in joint space]."""
ROBOPLAN_MAX_NODES = 10000
"""Node budget of roboplan's RRT-Connect (its default is 1000); the time limit is the binding
budget, as for OMPL."""
_ROBOPLAN_GROUP = "ipoa_chain"  # the joint group the peer plans (the arm's chain joints)


def roboplan_available() -> bool:
    """Whether roboplan's Python bindings (``roboplan.core``, ``roboplan.rrt``) import."""
    try:
        import roboplan.core  # noqa: F401
        import roboplan.rrt  # noqa: F401
    except ImportError:
        return False
    return True


def roboplan_version() -> str | None:
    """The installed roboplan distribution's version, or None."""
    import importlib.metadata

    try:
        return importlib.metadata.version("roboplan")
    except importlib.metadata.PackageNotFoundError:
        return None


_ROBOPLAN_DESCRIPTIONS: dict[str, Any] = {}  # robot name -> roboplan PinocchioSceneDescription


def _roboplan_description(robot: str) -> tuple[Any, str | None]:
    """The scene description roboplan loads for a built-in example-robot-data arm (URDF and
    its meshes, loaded once per process) and the arm's SRDF text.
    """
    from roboplan import core

    from .robots.builtin import BUILTIN_ROBOTS, example_robot_data_file, example_robot_data_package_dir

    entry = BUILTIN_ROBOTS.get(robot)
    if entry is None or entry.source != "example-robot-data":
        names = ", ".join(n for n, e in BUILTIN_ROBOTS.items() if e.source == "example-robot-data")
        raise IpoaError(f"the roboplan peer loads the built-in example-robot-data arms ({names}), not {robot!r}")
    srdf = example_robot_data_file(entry.srdf).read_text() if entry.srdf else None
    if robot not in _ROBOPLAN_DESCRIPTIONS:
        urdf = example_robot_data_file(entry.urdf)
        _ROBOPLAN_DESCRIPTIONS[robot] = core.loadUrdfSceneDescription(str(urdf), [str(example_robot_data_package_dir())])
    return _ROBOPLAN_DESCRIPTIONS[robot], srdf


def build_roboplan_scene(problem: Problem) -> Any:
    """A ``roboplan.core.Scene`` that checks exactly what :class:`MeshChecker` checks.

    The robot is the same URDF (its collision meshes, through Pinocchio and Coal) and SRDF as
    ``ipoa.load_arm`` reads for the built-in arm ``problem.arm.source``. Its robot-robot pairs
    are set to :attr:`MeshChecker.self_link_pairs` alone (every other link pair disabled, so
    the SRDF's own list does not differ from ipoa's); each sphere is added fixed to the world
    with its radius grown by the problem's ``rod_radius`` (exactly the checker's security
    margin for a sphere), boxes and cylinders as they are (only with ``rod_radius == 0``); the
    floor is the checker's 100 m x 100 m x 50 m box with its top at ``floor.height +
    rod_radius``, not checked against the base links; world objects are not checked against
    each other. Joints off the chain are held at the
    arm's ``fixed_joints`` values, and the group ``"ipoa_chain"`` holds the chain joints.

    Raises:
        ImportError: roboplan is not installed.
        IpoaError: The arm is not a built-in example-robot-data arm, or an obstacle is not a
            sphere while ``rod_radius > 0``.
    """
    from roboplan import core

    arm = problem.arm
    description, srdf = _roboplan_description(arm.source or arm.name)
    scene = core.Scene(f"ipoa-{arm.name}", description)
    if srdf is not None:
        scene.importSrdf(srdf)  # groups; its disabled pairs are overridden below
    margin = float(problem.rod_radius)
    objects = list(arm.collision_model.geometryObjects)
    links = sorted({geometry_link(arm.model, obj) for obj in objects})
    base_links = sorted({geometry_link(arm.model, obj) for obj in objects if obj.parentJoint == 0})
    wanted = {frozenset((capsule_link(arm, i), capsule_link(arm, j))) for i, j in arm.self_collision_pairs}
    link_pairs = [(a, b) for k, a in enumerate(links) for b in links[k + 1 :]]
    scene.setCollisions([p for p in link_pairs if frozenset(p) not in wanted], False)
    scene.setCollisions([p for p in link_pairs if frozenset(p) in wanted], True)
    color = np.array([0.8, 0.2, 0.2, 1.0])
    for k, obstacle in enumerate(problem.obstacles):
        transform = obstacle.transform
        pose = np.eye(4)
        pose[:3, :3] = np.array(transform.getRotation())
        pose[:3, 3] = np.array(transform.getTranslation())
        name = f"obstacle:{obstacle.label(k)}"
        if isinstance(obstacle, Sphere):
            scene.addSphereGeometry(name, "universe", core.Sphere(float(obstacle.radius) + margin), pose, color)
        elif margin > 0:
            kind = type(obstacle).__name__
            raise IpoaError(f"the roboplan peer grows only spheres by rod_radius = {margin} m, and obstacle {obstacle.label(k)!r} is a {kind}")
        elif isinstance(obstacle, Box):
            scene.addBoxGeometry(name, "universe", core.Box(*(float(s) for s in obstacle.size)), pose, color)
        elif isinstance(obstacle, Cylinder):
            scene.addCylinderGeometry(name, "universe", core.Cylinder(float(obstacle.radius), float(obstacle.length)), pose, color)
        else:
            raise IpoaError(f"the roboplan peer cannot add a {type(obstacle).__name__} obstacle")
    if problem.floor is not None:
        pose = np.eye(4)
        pose[2, 3] = problem.floor.height + margin - FLOOR_DEPTH / 2
        box = core.Box(2 * FLOOR_HALF_EXTENT, 2 * FLOOR_HALF_EXTENT, FLOOR_DEPTH)
        scene.addBoxGeometry("floor", "universe", box, pose, np.array([0.5, 0.5, 0.5, 1.0]))
        for link in base_links:
            scene.setCollisions(link, "floor", False)
    # roboplan also checks world objects against each other (overlapping spheres, a sphere
    # through the floor); the checker does not, and neither does ipoa
    world = [f"obstacle:{o.label(k)}" for k, o in enumerate(problem.obstacles)] + (["floor"] if problem.floor is not None else [])
    world_pairs = [(a, b) for k, a in enumerate(world) for b in world[k + 1 :]]
    if world_pairs:
        scene.setCollisions(world_pairs, False)
    scene.addGroup(_ROBOPLAN_GROUP, list(arm.joint_names))
    full = np.array(scene.getCurrentJointPositions(), dtype=float)
    for joint, value in arm.fixed_joints:
        indices = np.asarray(scene.getJointPositionIndices([joint]), dtype=int)
        full[indices] = value  # a mimic joint has no index of its own and follows its joint
    scene.setJointPositions(full)
    return scene


def roboplan_full_positions(scene: Any, q: np.ndarray) -> np.ndarray:
    """The full roboplan configuration vector for chain joint values ``q`` (the fixed joints at
    the scene's current values).
    """
    return np.asarray(scene.toFullJointPositions(_ROBOPLAN_GROUP, np.asarray(q, dtype=float)), dtype=float)


@dataclass
class RoboplanResult:
    """One roboplan run (RRT-Connect, then roboplan's path shortcutting).

    Attributes:
        success: roboplan returned a path.
        time_s: Wall time of planning [s]: ``RRT.plan`` and ``PathShortcutter.shortcut``.
        plan_time_s: Of which ``RRT.plan`` [s].
        shortcut_time_s: Of which the shortcutting [s].
        setup_time_s: Building the scene, the planner and the shortcutter [s] (not in
            ``time_s``; the URDF and its meshes are loaded once per process, before).
        waypoints: The shortcut path, joint waypoints, shape ``(n, dof)`` (empty on failure).
        raw_waypoints: Waypoints of the path before shortcutting.
        ee_path_length: Tip path length of the straight joint-space segments [m] (nan on failure).
        joint_path_length: Sum over segments of the Euclidean joint-space length [rad].
        dense: :meth:`MeshChecker.check_path` of the path at ``DENSE_STEP`` (empty on failure).
        check_step: Edge collision-check step [rad, Euclidean] of the planner and shortcutter.
        seed: Seed of the planner's and the shortcutter's generators.
        status: ``"ok"`` or roboplan's error message.
    """

    success: bool
    time_s: float
    plan_time_s: float
    shortcut_time_s: float
    setup_time_s: float
    waypoints: np.ndarray
    raw_waypoints: int
    ee_path_length: float
    joint_path_length: float
    dense: dict[str, Any] = field(default_factory=dict)
    check_step: float = ROBOPLAN_CHECK_STEP
    seed: int = 0
    status: str = ""

    def to_data(self, waypoints: bool = False) -> dict[str, Any]:
        """JSON-ready form (the waypoints only if asked)."""
        data = asdict(self)
        data["waypoints"] = self.waypoints.tolist() if waypoints else len(self.waypoints)
        return data


def plan_roboplan(
    problem: Problem,
    time_limit: float = 5.0,
    seed: int = 0,
    check_step: float = ROBOPLAN_CHECK_STEP,
    max_nodes: int = ROBOPLAN_MAX_NODES,
    shortcut: bool = True,
    dense_step: float | None = DENSE_STEP,
) -> RoboplanResult:
    """Plan ``problem`` with roboplan's RRT-Connect and shortcutting, on the real collision meshes.

    Set up as a roboplan user would (``RRTOptions(rrt_connect=True)``, ``RRT.plan``, then
    ``PathShortcutter.shortcut`` with its default options), on :func:`build_roboplan_scene`,
    whose check is :class:`MeshChecker`'s. The path is the joint waypoints joined by straight
    joint-space segments (no time parametrisation), like OMPL's.

    Args:
        problem: The scene (a built-in example-robot-data arm).
        time_limit: roboplan's ``max_planning_time`` [s] (the shortcutting is not limited).
        seed: Seed of the RRT's and the shortcutter's random generators.
        check_step: Edge collision-check step [rad, Euclidean in joint space].
        max_nodes: roboplan's node budget.
        shortcut: Shortcut the path (what roboplan users do).
        dense_step: Check the returned path densely at this joint step [rad], and measure its
            tip path length; None skips both (not timed either way).

    Raises:
        ImportError: roboplan is not installed.
        IpoaError: See :func:`build_roboplan_scene`.
        InvalidInputError: ``time_limit`` or ``check_step`` not > 0, ``max_nodes`` not >= 1.
    """
    from roboplan import core, rrt

    check_integer(max_nodes, "max_nodes", minimum=1)
    check_positive(time_limit, "time_limit", "s")  # roboplan reads 0 as no limit
    check_positive(check_step, "check_step", "rad")
    dof = problem.arm.dof
    started = time.perf_counter()
    scene = build_roboplan_scene(problem)
    options = rrt.RRTOptions(
        group_name=_ROBOPLAN_GROUP,
        rrt_connect=True,
        max_planning_time=float(time_limit),
        max_nodes=int(max_nodes),
        collision_check_step_size=float(check_step),
    )
    planner = rrt.RRT(scene, options)
    planner.setRngSeed(int(seed))
    shortcut_options = core.PathShortcuttingOptions(group_name=_ROBOPLAN_GROUP, max_step_size=float(check_step), seed=int(seed))
    shortcutter = core.PathShortcutter(scene, shortcut_options)
    names = list(problem.arm.joint_names)
    start = core.JointConfiguration(names, np.array(problem.start, dtype=float))
    goal = core.JointConfiguration(names, np.array(problem.goal, dtype=float))
    setup_time = time.perf_counter() - started
    waypoints, raw, status = np.empty((0, dof)), 0, "ok"
    plan_started = time.perf_counter()
    try:
        path = planner.plan(start, goal)
    except RuntimeError as err:  # roboplan raises its planning failures
        path, status = None, str(err)
    plan_time = time.perf_counter() - plan_started
    shortcut_time = 0.0
    if path is not None:
        raw = len(path.positions)
        if shortcut:
            shortcut_started = time.perf_counter()
            path = shortcutter.shortcut(path)
            shortcut_time = time.perf_counter() - shortcut_started
        waypoints = np.array(path.positions, dtype=float).reshape(-1, dof)
    result = RoboplanResult(
        success=path is not None,
        time_s=plan_time + shortcut_time,
        plan_time_s=plan_time,
        shortcut_time_s=shortcut_time,
        setup_time_s=setup_time,
        waypoints=waypoints,
        raw_waypoints=raw,
        ee_path_length=math.nan,
        joint_path_length=math.nan,
        check_step=float(check_step),
        seed=int(seed),
        status=status,
    )
    if result.success:
        result.joint_path_length = float(np.linalg.norm(np.diff(waypoints, axis=0), axis=1).sum())
        if dense_step is not None:
            result.ee_path_length = ee_path_length(problem.arm, waypoints, dense_step)
            result.dense = MeshChecker.from_problem(problem).check_path(waypoints, dense_step)
    return result


# --------------------------------------------------------------------------------------
# the benchmark
# --------------------------------------------------------------------------------------


def _ipoa_run(problem: Problem, optimizer: str, dense_step: float, time_limit: float | None = None, repeats: int = 1) -> dict[str, Any]:
    """One ipoa run record of ``problem`` (seed 0), planned ``repeats`` times in a row: the same plan each time
    (without a time limit), its time the median of the repeats (``times_s``: each; the first
    is the cold one, right after the peers' runs of the scene).
    """
    from .planning.planner import plan

    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        result = plan(problem, intermediate_points="auto", optimizer=optimizer, seed=0, time_limit=time_limit)
        times.append(time.perf_counter() - started)
    started = time.perf_counter()
    metrics = result.metrics  # measured on this first read, timed apart from the plan (roboplan measures nothing)
    out: dict[str, Any] = {
        "success": bool(result.success),
        "time_s": float(np.median(times)),
        "times_s": times,
        "metrics_s": time.perf_counter() - started,
        "plan_time_s": metrics.plan_time_s,
        "intermediate_points": len(result.intermediate_points),
        "message": result.message,
        "ee_path_length": math.nan,
        "dense": {},
    }
    if result.success:
        _, q = result.trajectory.sample(0.002)
        out["ee_path_length"] = ee_path_length(problem.arm, q, dense_step)
        out["ee_path_length_ipoa"] = metrics.ee_path_length
        out["joint_path_length"] = float(np.linalg.norm(np.diff(q, axis=0), axis=1).sum())
        out["dense"] = MeshChecker.from_problem(problem).check_path(q, dense_step)
    return out


def _nan_stat(values: Sequence[float], q: float) -> float | None:
    values = [v for v in values if v is not None and math.isfinite(v)]
    return float(np.percentile(values, q)) if values else None


def _summary(runs: list[dict[str, Any]]) -> dict[str, Any]:
    times = [r["time_s"] for r in runs]
    good = [r for r in runs if r["success"]]
    return {
        "runs": len(runs),
        "successes": len(good),
        "success_rate": len(good) / len(runs) if runs else None,
        "median_s": _nan_stat(times, 50),
        "p90_s": _nan_stat(times, 90),
        "median_success_s": _nan_stat([r["time_s"] for r in good], 50),
        "median_metrics_s": _nan_stat([r["metrics_s"] for r in runs if "metrics_s" in r], 50),
        "median_first_s": _nan_stat([r["times_s"][0] for r in runs if "times_s" in r], 50),
        "median_ee_path_length_m": _nan_stat([r["ee_path_length"] for r in good], 50),
        "median_joint_path_length_rad": _nan_stat([r.get("joint_path_length", math.nan) for r in good], 50),
        "dense_collision_fraction": (sum(bool(r["dense"].get("collides")) for r in good) / len(good)) if good else None,
        "dense_collisions": sum(bool(r["dense"].get("collides")) for r in good),
    }


PLANNERS = ("rrt_connect", "ipoa_cmaes", "ipoa_ga")
"""Planner keys of :func:`run_peer_benchmark`'s results."""
ROBOPLAN = "roboplan"
"""Planner key of roboplan in :func:`run_peer_benchmark`'s results (when it ran)."""


def _per_scene_median(runs: Sequence[dict[str, Any]], key: str) -> float:
    values = [r[key] for r in runs if r["success"] and r.get(key) is not None and math.isfinite(r[key])]
    return float(np.median(values)) if values else math.nan


def _comparison(record: dict[str, Any], planner: str, peer: str) -> dict[str, Any]:
    """``planner`` against ``peer`` in one robot's record: the ratio of their median times, and
    the medians over the scenes both solved of the per-scene ratios of their path lengths (a
    peer that ran several seeds counts by the median over its successful seeds).
    """
    rows = record["planners"]
    ratios: dict[str, list[float]] = {"ee_path_length": [], "joint_path_length": []}
    for scene in record["scenes"]:
        mine, theirs = scene[planner], scene[peer]
        mine = mine if isinstance(mine, list) else [mine]
        theirs = theirs if isinstance(theirs, list) else [theirs]
        for key, values in ratios.items():
            a, b = _per_scene_median(mine, key), _per_scene_median(theirs, key)
            if math.isfinite(a) and math.isfinite(b) and b > 0:
                values.append(a / b)
    a_s, b_s = rows[planner]["median_s"], rows[peer]["median_s"]
    return {
        "median_time_ratio": a_s / b_s if a_s is not None and b_s else None,
        "scenes_both_solved": len(ratios["ee_path_length"]),
        "median_ee_path_length_ratio": float(np.median(ratios["ee_path_length"])) if ratios["ee_path_length"] else None,
        "median_joint_path_length_ratio": float(np.median(ratios["joint_path_length"])) if ratios["joint_path_length"] else None,
    }


def run_peer_benchmark(
    robots: Sequence[str] = PEER_ROBOTS,
    n_scenes: int = 20,
    out: str | Path | None = None,
    echo: bool = True,
    rrt_seeds: Sequence[int] = (0, 1, 2),
    optimizers: Sequence[str] = ("cmaes", "ga"),
    time_limit: float = 5.0,
    check_resolution: float = DEFAULT_CHECK_RESOLUTION,
    scene_seed: int = 0,
    dense_step: float = DENSE_STEP,
    ipoa_time_limit: float | None = None,
    roboplan: bool | None = None,
) -> dict[str, Any]:
    """Run RRT-Connect, roboplan and ipoa on :func:`peer_scenes` and summarise.

    Every scene is planned by RRT-Connect once per seed of ``rrt_seeds`` and by ipoa
    (``ipoa.plan(problem, intermediate_points="auto", optimizer=..., seed=0)``) as many times
    per optimiser, timed each time (``ipoa_time_limit`` passed as its ``time_limit``; default
    none); every
    successful path is checked densely against the meshes. One untimed warm-up plan per
    robot and planner runs first. Runs are one after the other in this process (RRT-Connect
    in forked children, see :func:`plan_rrt_connect`).

    Returns:
        ``{"settings": {...}, "machine": {...}, "robots": {robot: {"check": {...},
        "longest_valid_segment_rad": float, "planners": {planner: summary}, "scenes":
        [...]}}}`` with planner keys ``"rrt_connect"``, ``"ipoa_cmaes"``, ``"ipoa_ga"`` (those
        of ``optimizers``), each summary holding ``runs``, ``successes``, ``success_rate``,
        ``median_s`` and ``p90_s`` (wall time of all runs, failures included),
        ``median_success_s``, ``median_ee_path_length_m`` (successes),
        ``dense_collision_fraction`` (share of the successes whose path collides with the meshes
        at the dense resolution) and ``dense_collisions``; RRT-Connect's also ``scenes_solved``
        (scenes that at least one seed solved) and ``scene_success_rate``; ipoa's also
        ``success_among_rrt_solved`` (share of the scenes RRT-Connect solved that ipoa solved),
        ``success_among_rrt_solved_clean`` (the same over the scenes where some RRT-Connect
        path is also clean at the dense resolution; RRT-Connect's ``scenes_solved_clean``
        counts them) and ``solved_not_by_rrt``, ``median_metrics_s`` (reading a plan's
        metrics, which measures its motion, after the timed planning call) and
        ``median_first_s`` (the first of its timed runs of each scene, the cold one). ipoa
        plans each scene once per seed of ``rrt_seeds`` too, with its seed 0 each time (the
        same plan): its time on a scene is the median of those runs, as a peer's is of its
        seeds'. ``"targets"`` (when CMA-ES ran) checks the
        issue's targets: ``cmaes_median_le_50ms``, ``cmaes_success_among_rrt_solved_ge_95pct``
        and ``every_ipoa_success_mesh_clean``. The per-scene records hold every run. Non-finite
        numbers are None. If ``out`` is given the same dictionary is written there as JSON.

        roboplan (``roboplan``: None runs it when it imports, True requires it, False skips it)
        plans every scene once per seed of ``rrt_seeds`` with :func:`plan_roboplan` (time limit
        ``time_limit``); its summary is under ``"roboplan"``, with ``scenes_solved`` and
        ``scene_success_rate``, ``median_plan_s`` and ``median_shortcut_s`` (its two stages),
        and each robot's ``"comparison"`` holds
        ``"ipoa_<optimizer>_vs_roboplan"`` and ``"ipoa_<optimizer>_vs_rrt_connect"``
        (:func:`_comparison`: ratio of the median times, medians of the per-scene path-length
        ratios). ``settings["roboplan"]`` says whether it ran and why not.

    Raises:
        ImportError: OMPL is missing, or roboplan is missing and ``roboplan`` is True.
    """
    import ompl.base  # noqa: F401 - fail early when OMPL is missing

    use_roboplan = roboplan_available() if roboplan is None else bool(roboplan)
    if use_roboplan and not roboplan_available():
        raise ImportError("roboplan was asked for but does not import: pip install roboplan")
    if use_roboplan:
        roboplan_settings: dict[str, Any] = {
            "ran": True,
            "version": roboplan_version(),
            "planner": "RRT-Connect, then PathShortcutter",
            "time_limit_s": float(time_limit),
            "check_step_rad": ROBOPLAN_CHECK_STEP,
            "max_nodes": ROBOPLAN_MAX_NODES,
            "seeds": [int(s) for s in rrt_seeds],
            "validity_check": "roboplan's own (Pinocchio + Coal on the same URDF meshes), set to MeshChecker's pairs and margin",
        }
    else:
        note = "skipped: not asked for" if roboplan is False else "skipped: roboplan does not import (pip install roboplan)"
        roboplan_settings = {"ran": False, "note": note}

    results: dict[str, Any] = {
        "settings": {
            "n_scenes": int(n_scenes),
            "scene_seed": int(scene_seed),
            "rrt_seeds": [int(s) for s in rrt_seeds],
            "optimizers": list(optimizers),
            "rrt_time_limit_s": float(time_limit),
            "check_resolution": float(check_resolution),
            "dense_step_rad": float(dense_step),
            "ipoa_sampling_dt_s": 0.002,
            "ipoa_time_limit_s": ipoa_time_limit,
            "roboplan": roboplan_settings,
            "validity_check": (
                "Pinocchio placement + Coal collide of the URDF collision geometry: every geometry object vs every "
                "obstacle, every geometry object on a moving joint vs the floor, and every geometry object of link A vs "
                "every one of link B for ipoa's self-collision link pairs; joint limits by the state space"
            ),
        },
        "machine": {
            "platform": platform.platform(),
            "processor": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
        },
        "robots": {},
    }
    lines: list[str] = []
    say = print if echo else (lambda *a, **k: None)
    for robot in robots:
        scenes = peer_scenes(robot, n_scenes, scene_seed)
        record: dict[str, Any] = {"scenes": []}
        if scenes:
            # untimed warm-up: imports, cached kinematics, first allocations
            plan_rrt_connect(scenes[0], time_limit=min(time_limit, 1.0), seed=0, check_resolution=check_resolution, dense_step=None)
            if use_roboplan:
                plan_roboplan(scenes[0], time_limit=min(time_limit, 1.0), seed=0, dense_step=None)
            from .planning.planner import plan

            for optimizer in optimizers:
                plan(scenes[0], intermediate_points="auto", optimizer=optimizer, seed=0)
            checker = MeshChecker.from_problem(scenes[0])
            record["check"] = checker.describe()
        for i, problem in enumerate(scenes):
            scene: dict[str, Any] = {
                "index": i,
                "spheres": len(problem.obstacles),
                "start": problem.start.tolist(),
                "goal": problem.goal.tolist(),
                "obstacles": [o.to_data() for o in problem.obstacles],
                "rrt_connect": [],
            }
            for seed in rrt_seeds:
                r = plan_rrt_connect(problem, time_limit=time_limit, seed=seed, check_resolution=check_resolution, dense_step=dense_step)
                record["longest_valid_segment_rad"] = r.longest_valid_segment
                scene["rrt_connect"].append(r.to_data())
            if use_roboplan:
                scene[ROBOPLAN] = [plan_roboplan(problem, time_limit=time_limit, seed=seed, dense_step=dense_step).to_data() for seed in rrt_seeds]
            for optimizer in optimizers:
                # As many timed runs as each peer gets (its seeds); ipoa's are the same plan, so their median is its time.
                scene[f"ipoa_{optimizer}"] = _ipoa_run(problem, optimizer, dense_step, ipoa_time_limit, repeats=len(rrt_seeds))
            record["scenes"].append(scene)
            say(_scene_line(robot, scene, optimizers), flush=True)
        planners: dict[str, Any] = {}
        rrt_runs = [r for s in record["scenes"] for r in s["rrt_connect"]]
        rrt = _summary(rrt_runs)
        solved = [any(r["success"] for r in s["rrt_connect"]) for s in record["scenes"]]
        clean = [any(r["success"] and not r["dense"].get("collides") for r in s["rrt_connect"]) for s in record["scenes"]]
        rrt["scenes_solved"] = int(sum(solved))
        rrt["scene_success_rate"] = sum(solved) / len(solved) if solved else None
        rrt["scenes_solved_clean"] = int(sum(clean))
        planners["rrt_connect"] = rrt
        for optimizer in optimizers:
            runs = [s[f"ipoa_{optimizer}"] for s in record["scenes"]]
            summary = _summary(runs)
            among = [r["success"] for r, ok in zip(runs, solved) if ok]
            among_clean = [r["success"] for r, ok in zip(runs, clean) if ok]
            summary["success_among_rrt_solved"] = sum(among) / len(among) if among else None
            summary["success_among_rrt_solved_clean"] = sum(among_clean) / len(among_clean) if among_clean else None
            summary["solved_not_by_rrt"] = int(sum(r["success"] and not ok for r, ok in zip(runs, solved)))
            planners[f"ipoa_{optimizer}"] = summary
        if use_roboplan:
            rp = _summary([r for s in record["scenes"] for r in s[ROBOPLAN]])
            rp_solved = [any(r["success"] for r in s[ROBOPLAN]) for s in record["scenes"]]
            rp["scenes_solved"] = int(sum(rp_solved))
            rp["scene_success_rate"] = sum(rp_solved) / len(rp_solved) if rp_solved else None
            rp_runs = [r for s in record["scenes"] for r in s[ROBOPLAN]]
            rp["median_plan_s"] = _nan_stat([r["plan_time_s"] for r in rp_runs], 50)  # RRT-Connect alone
            rp["median_shortcut_s"] = _nan_stat([r["shortcut_time_s"] for r in rp_runs if r["success"]], 50)
            planners[ROBOPLAN] = rp
        record["planners"] = planners
        if record["scenes"]:
            peers_run = ["rrt_connect"] + ([ROBOPLAN] if use_roboplan else [])
            record["comparison"] = {f"ipoa_{o}_vs_{p}": _comparison(record, f"ipoa_{o}", p) for o in optimizers for p in peers_run}
        if "ipoa_cmaes" in planners and planners["ipoa_cmaes"]["runs"]:
            cm = planners["ipoa_cmaes"]
            record["targets"] = {
                "cmaes_median_le_50ms": cm["median_s"] <= 0.050,
                "cmaes_success_among_rrt_solved_ge_95pct": cm["success_among_rrt_solved"] is not None and cm["success_among_rrt_solved"] >= 0.95,
                "every_ipoa_success_mesh_clean": all(planners[f"ipoa_{o}"]["dense_collisions"] == 0 for o in optimizers),
            }
        results["robots"][robot] = record
    results = _plain(results)
    lines += _table(results)
    if out is not None:
        Path(out).write_text(json.dumps(results, indent=2, allow_nan=False))
        lines.append(f"wrote {out}")
    say("\n".join(lines))
    return results


def _plain(value: Any) -> Any:
    """``value`` with numpy scalars and arrays as Python ones and non-finite floats as None."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer, int)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    return value


def _scene_line(robot: str, scene: dict[str, Any], optimizers: Sequence[str]) -> str:
    def rrt(r: dict[str, Any]) -> str:
        if not r["success"]:
            return "fail"
        return f"{r['time_s'] * 1000:.0f}ms{'*' if r['dense'].get('collides') else ''}"

    parts = [f"{robot} scene {scene['index']:>2} ({scene['spheres']} spheres): rrt " + " ".join(rrt(r) for r in scene["rrt_connect"])]
    if ROBOPLAN in scene:
        parts.append("roboplan " + " ".join(rrt(r) for r in scene[ROBOPLAN]))
    for optimizer in optimizers:
        r = scene[f"ipoa_{optimizer}"]
        state = f"{r['time_s'] * 1000:.0f}ms{'*' if r['dense'].get('collides') else ''}" if r["success"] else f"fail ({r['time_s'] * 1000:.0f}ms)"
        parts.append(f"{optimizer} {state}")
    return "; ".join(parts)


def _table(results: dict[str, Any]) -> list[str]:
    s = results["settings"]

    def fmt(x: float | None, scale: float = 1.0, digits: int = 0, suffix: str = "") -> str:
        return "-" if x is None else f"{x * scale:.{digits}f}{suffix}"

    lines = [
        "",
        f"peer benchmark: {s['n_scenes']} scenes per robot (seed {s['scene_seed']}), RRT-Connect seeds {s['rrt_seeds']} "
        f"(time limit {s['rrt_time_limit_s']:g} s, resolution {s['check_resolution'] * 100:g} % of the extent), "
        f"dense mesh check every {s['dense_step_rad']:g} rad; {results['machine']['cpus']} cores, times are wall time of one run "
        f"(ipoa's: the median of its {len(s['rrt_seeds'])} runs of a scene, the same plan each time)",
        f"{'robot':<6} {'planner':<12} {'runs':>4} {'success':>8} {'median ms':>10} {'p90 ms':>8} {'EE m':>6} {'joint rad':>9} "
        f"{'mesh hit':>9} {'of RRT-solved':>14}",
    ]
    for robot, record in results["robots"].items():
        for name, row in record["planners"].items():
            among = row.get("success_among_rrt_solved")
            extra = fmt(among, 100, 0, "%") if name not in ("rrt_connect", ROBOPLAN) else f"{row['scenes_solved']} scenes"
            lines.append(
                f"{robot:<6} {name:<12} {row['runs']:>4} {fmt(row['success_rate'], 100, 0, '%'):>8} {fmt(row['median_s'], 1000, 1):>10} "
                f"{fmt(row['p90_s'], 1000, 1):>8} {fmt(row['median_ee_path_length_m'], 1, 2):>6} "
                f"{fmt(row.get('median_joint_path_length_rad'), 1, 2):>9} "
                f"{fmt(row['dense_collision_fraction'], 100, 1, '%'):>9} {extra:>14}"
            )
        for name, row in record["planners"].items():
            if row.get("median_first_s") is not None:
                lines.append(f"{robot:<6} {name}: its first (cold) run of each scene, median {row['median_first_s'] * 1000:.1f} ms")
        if "longest_valid_segment_rad" in record:
            lines.append(f"{robot:<6} OMPL longest valid segment {record['longest_valid_segment_rad']:.4f} rad (Euclidean, joint space)")
        for key, c in record.get("comparison", {}).items():
            lines.append(
                f"{robot:<6} {key}: time x{fmt(c['median_time_ratio'], 1, 2)}, EE path x{fmt(c['median_ee_path_length_ratio'], 1, 2)}, "
                f"joint path x{fmt(c['median_joint_path_length_ratio'], 1, 2)} (medians, {c['scenes_both_solved']} scenes both solved)"
            )
        if "targets" in record:
            lines.append(f"{robot:<6} targets: " + ", ".join(f"{k} {'yes' if v else 'NO'}" for k, v in record["targets"].items()))
    lines.append("mesh hit: share of the successful paths that collide with the URDF meshes at the dense resolution")
    if not s["roboplan"]["ran"]:
        lines.append(f"roboplan {s['roboplan']['note']}")
    return lines


OMPL_MISSING = "the peer benchmark needs OMPL's Python bindings: pip install ompl"


def ompl_available() -> bool:
    """Whether OMPL's Python bindings import (the peer benchmark needs them)."""
    try:
        import ompl.base  # noqa: F401
    except ImportError:
        return False
    return True


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m ipoa.peers``: run :func:`run_peer_benchmark` from the command line."""
    parser = argparse.ArgumentParser(
        prog="python -m ipoa.peers", description="ipoa against OMPL's RRT-Connect and roboplan (when installed) on seeded UR5 and Panda scenes."
    )
    parser.add_argument("--scenes", type=int, default=20, help="scenes per robot (default 20)")
    parser.add_argument("--out", default=None, help="write the numbers to this JSON file")
    parser.add_argument("--robots", nargs="+", default=list(PEER_ROBOTS), choices=PEER_ROBOTS)
    parser.add_argument("--rrt-seeds", type=int, default=3, help="RRT-Connect runs per scene, seeds 0..N-1 (default 3)")
    parser.add_argument("--time-limit", type=float, default=5.0, help="RRT-Connect time limit [s] (default 5)")
    parser.add_argument("--resolution", type=float, default=DEFAULT_CHECK_RESOLUTION, help="OMPL validity checking resolution (default 0.01)")
    parser.add_argument("--seed", type=int, default=0, help="scene seed (default 0)")
    parser.add_argument("--ipoa-time-limit", type=float, default=None, help="time_limit [s] of ipoa.plan (default: none)")
    parser.add_argument("--quiet", action="store_true", help="print nothing")
    parser.add_argument("--no-roboplan", action="store_true", help="skip the roboplan peer (it runs when roboplan imports)")
    args = parser.parse_args(argv)
    if not ompl_available():
        print(OMPL_MISSING, file=sys.stderr)
        return 1
    if args.scenes < 0 or args.rrt_seeds < 1 or not args.time_limit > 0 or not args.resolution > 0:
        parser.error("--scenes >= 0, --rrt-seeds >= 1, --time-limit > 0 and --resolution > 0 please")
    run_peer_benchmark(
        robots=args.robots,
        n_scenes=args.scenes,
        out=args.out,
        echo=not args.quiet,
        rrt_seeds=tuple(range(args.rrt_seeds)),
        time_limit=args.time_limit,
        check_resolution=args.resolution,
        scene_seed=args.seed,
        ipoa_time_limit=args.ipoa_time_limit,
        roboplan=False if args.no_roboplan else None,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
