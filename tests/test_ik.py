"""Pose goals: inverse kinematics (ipoa.ik) on the real robot models.

Every solution is checked with Pinocchio forward kinematics written out here (the tip's
BODY frame, ``framesForwardKinematics``), not with the solver's own residual.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import ipoa
from ipoa.collision.clearance import ClearanceModel
from ipoa.planning.ik import DEFAULT_ANGULAR_TOLERANCE, DEFAULT_POSITION_TOLERANCE, PoseGoal, goal_from_pose, solve_pose

START = np.array([-1.2, 0.5, -2.3, 0.3, 0.4, 0.0])  # ipoa6, as in the demo scenes
ROBOTS = ("ipoa6", "ur5", "panda")
# Rounding between the solver's FK and the one here, on top of the tolerance.
SLACK = 1e-12


def _load(name: str) -> ipoa.Arm:
    try:
        return ipoa.load_arm(name)
    except (ipoa.IpoaError, ImportError) as err:
        pytest.skip(f"ipoa.load_arm({name!r}) fails, so its IK is not tested: {err}")


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request) -> ipoa.Arm:
    return _load(request.param)


@pytest.fixture(scope="module", params=("ur5", "panda"))
def urdf_robot(request) -> ipoa.Arm:
    return _load(request.param)


def tip_pose(arm: ipoa.Arm, q: np.ndarray) -> pin.SE3:
    model = arm.model
    frame = model.getFrameId(arm.tip, pin.FrameType.BODY)
    assert frame < model.nframes
    data = model.createData()
    pin.framesForwardKinematics(model, data, arm.to_pinocchio(np.asarray(q, dtype=float)))
    return data.oMf[frame].copy()


def quaternion(rotation: np.ndarray) -> np.ndarray:
    """(x, y, z, w) of a rotation matrix."""
    return pin.Quaternion(rotation).coeffs().copy()


def free_configurations(arm: ipoa.Arm, n: int, seed: int) -> list[np.ndarray]:
    """``n`` random configurations inside the limits without self-collision."""
    rng = np.random.default_rng(seed)
    model = ClearanceModel(arm, ())
    out = []
    while len(out) < n:
        q = rng.uniform(arm.lower, arm.upper)
        c = model.compute_reference(q)
        if c.size == 0 or c.min() > 0.01:
            out.append(q)
    return out


def start_of(arm: ipoa.Arm) -> np.ndarray:
    return START if arm.name == "ipoa6" else free_configurations(arm, 1, seed=7)[0]


def assert_solves(arm: ipoa.Arm, q: np.ndarray, target: pin.SE3, orientation: bool) -> None:
    assert q.shape == (arm.dof,)
    assert np.all(q >= arm.lower) and np.all(q <= arm.upper)
    reached = tip_pose(arm, q)
    assert np.linalg.norm(reached.translation - target.translation) <= DEFAULT_POSITION_TOLERANCE + SLACK
    if orientation:
        angle = np.linalg.norm(pin.log3(target.rotation.T @ reached.rotation))
        assert angle <= DEFAULT_ANGULAR_TOLERANCE + SLACK


def assert_collision_free(arm: ipoa.Arm, q: np.ndarray, obstacles=(), rod_radius: float = 0.0) -> None:
    c = ClearanceModel(arm, obstacles, rod_radius).compute_reference(q)
    assert c.size == 0 or c.min() >= 0


# --------------------------------------------------------------------------------------
# solved poses
# --------------------------------------------------------------------------------------


def test_position_goals_made_by_fk_are_solved(robot):
    start = start_of(robot)
    for target_q in free_configurations(robot, 4, seed=1):
        target = tip_pose(robot, target_q)
        q = solve_pose(robot, target.translation, start=start)
        assert_solves(robot, q, target, orientation=False)
        assert_collision_free(robot, q)


def test_full_pose_goals_made_by_fk_are_solved(robot):
    # ipoa6's tip is the wrist centre, so for planning only its position matters; its
    # frame still has an orientation, which exercises the 6-D solver on that arm too.
    start = start_of(robot)
    for target_q in free_configurations(robot, 4, seed=2):
        target = tip_pose(robot, target_q)
        q = solve_pose(robot, target.translation, quaternion(target.rotation), start=start)
        assert_solves(robot, q, target, orientation=True)
        assert_collision_free(robot, q)


def test_either_sign_of_the_quaternion_is_the_same_goal(arm):
    target = tip_pose(arm, free_configurations(arm, 1, seed=3)[0])
    xyzw = quaternion(target.rotation)
    for sign in (1.0, -1.0):
        assert_solves(arm, solve_pose(arm, target.translation, sign * xyzw, start=START), target, orientation=True)


def test_the_same_seed_gives_the_same_solution(robot):
    start = start_of(robot)
    target = tip_pose(robot, free_configurations(robot, 1, seed=4)[0])
    for orientation in (None, quaternion(target.rotation)):
        a = solve_pose(robot, target.translation, orientation, start=start, seed=11)
        b = solve_pose(robot, target.translation, orientation, start=start, seed=11)
        c = solve_pose(robot, target.translation, orientation, start=start, seed=np.random.default_rng(11))
        assert np.array_equal(a, b) and np.array_equal(a, c)


def test_a_start_that_reaches_the_pose_is_returned(robot):
    start = start_of(robot)
    pose = tip_pose(robot, start)
    for orientation in (None, quaternion(pose.rotation)):
        q = solve_pose(robot, pose.translation, orientation, start=start)
        assert np.max(np.abs(q - start)) <= 1e-6


def test_the_solution_is_the_one_near_the_start(robot):
    # A goal reached by a small move of every joint: the solution is at most that far from
    # the start (other IK branches are far away in joint space).
    start = start_of(robot)
    delta = np.random.default_rng(5).uniform(-0.1, 0.1, robot.dof)
    near = np.clip(start + delta, robot.lower, robot.upper)
    target = tip_pose(robot, near)
    for orientation in (None, quaternion(target.rotation)):
        q = solve_pose(robot, target.translation, orientation, start=start)
        assert np.linalg.norm(q - start) <= np.linalg.norm(near - start) + 1e-6


def test_ipoa6_keeps_the_start_wrist_for_a_position(arm):
    # The wrist joints do not move ipoa6's tip point: they stay at the start's values.
    target_q = np.array([1.2, 0.9, -2.5, -0.3, -0.2, 0.5])
    q = solve_pose(arm, tip_pose(arm, target_q).translation, start=START)
    assert np.array_equal(q[3:], START[3:])
    assert np.allclose(q[:3], target_q[:3], atol=1e-5)


def test_without_a_start_the_middle_of_the_limits_is_the_reference(arm):
    target = tip_pose(arm, free_configurations(arm, 1, seed=6)[0])
    q = solve_pose(arm, target.translation)
    assert_solves(arm, q, target, orientation=False)
    assert np.array_equal(q[3:], ((arm.lower + arm.upper) / 2)[3:])


# --------------------------------------------------------------------------------------
# unreachable poses
# --------------------------------------------------------------------------------------


def test_a_position_5_m_away_is_unreachable(robot):
    start = start_of(robot)
    with pytest.raises(ipoa.UnreachablePoseError, match=r"unreachable: .*smallest residual (\d+\.\d) mm") as info:
        solve_pose(robot, [5.0, 0.0, 0.5], start=start)
    message = str(info.value)
    assert "\n" not in message and "[5.0, 0.0, 0.5]" in message and robot.name in message
    residual_mm = float(message.split("smallest residual ")[1].split(" mm")[0])
    assert 3000 < residual_mm < 5000  # the arms reach about 1 m


def test_an_unreachable_pose_reports_the_orientation_error_in_degrees(arm):
    with pytest.raises(ipoa.UnreachablePoseError, match=r"smallest residual \d+\.\d mm and \d+\.\d\d deg"):
        solve_pose(arm, [5.0, 0.0, 0.5], [0.0, 0.0, 0.0, 1.0], start=START, attempts=4)


def test_a_pose_reachable_only_in_collision_raises(arm):
    # A sphere on the wrist centre: every solution's forearm ends inside it.
    tip = tip_pose(arm, START).translation
    ball = ipoa.Sphere(tip, 0.05)
    with pytest.raises(ipoa.UnreachablePoseError, match=r"reachable only in collision: .* forearm and sphere0 overlap by 5\d\.\d mm"):
        solve_pose(arm, tip, start=START, obstacles=[ball])
    # ... also through the scene file, with the rod radius as margin.
    data = {
        "robot": "ipoa6",
        "start": START.tolist(),
        "goal_pose": {"position": tip.tolist()},
        "obstacles": [{"type": "sphere", "center": tip.tolist(), "radius": 0.05}],
        "rod_radius": 0.01,
    }
    with pytest.raises(ipoa.UnreachablePoseError, match=r"overlap by 60\.0 mm"):
        ipoa.scene_from_data(data)


def test_a_position_under_the_floor_is_reachable_only_in_collision_with_it(arm):
    target = tip_pose(arm, np.array([0.5, -0.7, -1.0, 0.0, 0.0, 0.0])).translation
    assert target[2] < -0.1
    assert_solves(arm, solve_pose(arm, target, start=START), pin.SE3(np.eye(3), target), orientation=False)
    with pytest.raises(ipoa.UnreachablePoseError, match=r"reachable only in collision: .* forearm and floor overlap"):
        solve_pose(arm, target, start=START, floor=ipoa.Floor(0.0))


def test_a_pose_reachable_only_in_self_collision_names_the_pair(urdf_robot):
    # A configuration in self-collision as the start and the only IK start: the one
    # solution found is the start itself, which collides.
    arm = urdf_robot
    assert arm.self_collision_pairs
    rng = np.random.default_rng(8)
    model = ClearanceModel(arm, ())
    while True:
        q = rng.uniform(arm.lower, arm.upper)
        c = model.compute_reference(q)
        if c.min() < -0.01:
            break
    pair = model.pairs[int(np.argmin(c))]
    pose = tip_pose(arm, q)
    pattern = (
        rf"reachable only in self-collision: all 1 inverse-kinematics solutions found from 1 starts collide; "
        rf".*{pair.body} and {pair.other} overlap by"
    )
    with pytest.raises(ipoa.UnreachablePoseError, match=pattern):
        solve_pose(arm, pose.translation, quaternion(pose.rotation), start=q, attempts=1)


def test_a_collision_free_solution_is_chosen_over_a_nearer_colliding_one(arm):
    # The goal configuration's elbow is inside a sphere; the other elbow branch is free.
    target_q = np.array([1.0, 1.2, -1.0, 0.0, 0.0, 0.0])
    segments, tip = arm.compute_body_points(target_q)
    ball = ipoa.Sphere(segments[0, 1], 0.05)  # on the elbow
    q = solve_pose(arm, tip, start=target_q, obstacles=[ball], rod_radius=0.01)
    assert_solves(arm, q, tip_pose(arm, target_q), orientation=False)
    assert_collision_free(arm, q, [ball], 0.01)
    assert np.linalg.norm(q - target_q) > 0.5


# --------------------------------------------------------------------------------------
# malformed goal_pose values
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "value, error, field",
    [
        ([0.3, 0.0, 0.3], ipoa.InvalidInputError, "goal_pose"),
        ("here", ipoa.InvalidInputError, "goal_pose"),
        ({}, ipoa.InvalidInputError, "goal_pose.position"),
        ({"orientation": [0, 0, 0, 1]}, ipoa.InvalidInputError, "goal_pose.position"),
        ({"position": [0.3, 0.0]}, ipoa.InvalidInputError, "goal_pose.position"),
        ({"position": [0.3, 0.0, 0.3, 1.0]}, ipoa.InvalidInputError, "goal_pose.position"),
        ({"position": "0.3 0 0.3"}, ipoa.InvalidInputError, "goal_pose.position"),
        ({"position": [0.3, True, 0.3]}, ipoa.InvalidInputError, "goal_pose.position"),
        ({"position": [0.3, "0", 0.3]}, ipoa.InvalidInputError, "goal_pose.position"),
        ({"position": [0.3, math.nan, 0.3]}, ipoa.InvalidInputError, "goal_pose.position[1]"),
        ({"position": [0.3, 0.0, math.inf]}, ipoa.InvalidInputError, "goal_pose.position[2]"),
        ({"position": [0.3, 0.0, 0.3], "orientation": [0, 0, 1]}, ipoa.InvalidInputError, "goal_pose.orientation"),
        ({"position": [0.3, 0.0, 0.3], "orientation": [0, 0, 0, 1.01]}, ipoa.InvalidInputError, "goal_pose.orientation"),
        ({"position": [0.3, 0.0, 0.3], "orientation": [0, 0, 0, 0]}, ipoa.InvalidInputError, "goal_pose.orientation"),
        ({"position": [0.3, 0.0, 0.3], "orientation": [0, 0, 0, math.nan]}, ipoa.InvalidInputError, "goal_pose.orientation[3]"),
        ({"position": [0.3, 0.0, 0.3], "orientation": {"w": 1}}, ipoa.InvalidInputError, "goal_pose.orientation"),
        ({"position": [0.3, 0.0, 0.3], "frame": "world"}, ipoa.UnknownNameError, "goal_pose.frame"),
        ({"position": [0.3, 0.0, 0.3], "rotation": [0, 0, 0, 1]}, ipoa.UnknownNameError, "goal_pose.rotation"),
    ],
)
def test_malformed_goal_pose_values_name_the_field(arm, value, error, field):
    with pytest.raises(error) as info:
        goal_from_pose(arm, value, START)
    assert info.value.field == field
    assert str(info.value).startswith(f"{field}: ")


def test_a_quaternion_off_by_less_than_1e_6_is_accepted_and_normalised():
    goal = PoseGoal.from_data({"position": [0.3, 0.0, 0.3], "orientation": [0, 0, 0, 1 + 5e-7]})
    assert goal.orientation is not None and np.linalg.norm(goal.orientation) == pytest.approx(1.0, abs=1e-15)
    assert PoseGoal.from_data({"position": [0.3, 0.0, 0.3], "orientation": None}).orientation is None


def test_an_unknown_key_lists_the_known_ones(arm):
    with pytest.raises(ipoa.UnknownNameError, match=r"known: 'position', 'orientation'"):
        goal_from_pose(arm, {"position": [0.3, 0.0, 0.3], "orientatoin": [0, 0, 0, 1]}, START)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"tolerance": 0.0}, "tolerance"),
        ({"angular_tolerance": -1e-5}, "angular_tolerance"),
        ({"attempts": 0}, "attempts"),
        ({"attempts": 2.0}, "attempts"),
        ({"max_iterations": 0}, "max_iterations"),
        ({"damping": math.nan}, "damping"),
        ({"max_step": 0}, "max_step"),
        ({"seed": "zero"}, "seed"),
        ({"rod_radius": -0.01}, "rod_radius"),
        ({"obstacles": ["ball"]}, "obstacles[0]"),
        ({"floor": 0.0}, "floor"),
        ({"start": [0.0] * 5}, "start"),
        ({"start": [3.0, 0.5, -2.3, 0.3, 0.4, 0.0]}, "start[0]"),
    ],
)
def test_bad_solver_arguments_name_the_field(arm, kwargs, field):
    with pytest.raises(ipoa.InvalidInputError) as info:
        solve_pose(arm, [0.3, 0.0, 0.3], **kwargs)
    assert info.value.field == field


# --------------------------------------------------------------------------------------
# scene files
# --------------------------------------------------------------------------------------


def test_a_scene_with_a_goal_pose(arm):
    other = np.array([1.2, 0.9, -2.5, -0.3, -0.2, 0.5])
    position = tip_pose(arm, other).translation
    data = {
        "robot": "ipoa6",
        "start": START.tolist(),
        "goal_pose": {"position": position.tolist()},
        "obstacles": [{"type": "sphere", "center": [0.544, 0.0, 0.25], "radius": 0.05}],
        "rod_radius": 0.03,
    }
    scene = ipoa.scene_from_data(data)
    assert_solves(arm, scene.goal, tip_pose(arm, other), orientation=False)
    assert np.all(scene.goal >= arm.lower) and np.all(scene.goal <= arm.upper)
    problem = scene.to_problem()  # checks the goal against the scene: collision-free
    assert np.array_equal(problem.goal, scene.goal)
    # Deterministic: reading the scene again gives the same goal.
    assert np.array_equal(ipoa.scene_from_data(data).goal, scene.goal)


def test_a_scene_with_an_unreachable_goal_pose(arm):
    data = {"robot": "ipoa6", "start": START.tolist(), "goal_pose": {"position": [0.0, 0.0, 5.0]}}
    with pytest.raises(ipoa.UnreachablePoseError, match=r"goal .*position \[0.0, 0.0, 5.0\] m.* unreachable"):
        ipoa.scene_from_data(data)


def test_a_scene_with_a_malformed_goal_pose(arm):
    data = {"robot": "ipoa6", "start": START.tolist(), "goal_pose": {"position": [0.3, 0.0, 0.3], "orientation": [1, 1, 0, 0]}}
    with pytest.raises(ipoa.InvalidInputError, match=r"^goal_pose\.orientation: must be a unit quaternion"):
        ipoa.scene_from_data(data)


def test_solve_pose_takes_a_robot_name_and_a_four_decimal_quaternion():
    q = solve_pose("ur5", [0.4, 0.2, 0.3], [0.7071, 0.0, 0.0, 0.7071])
    arm = ipoa.load_arm("ur5")
    data = arm.model.createData()
    pin.framesForwardKinematics(arm.model, data, arm.to_pinocchio(q))
    placement = data.oMf[arm.model.getFrameId(arm.tip)]
    np.testing.assert_allclose(placement.translation, [0.4, 0.2, 0.3], atol=1e-6)
    expected = pin.Quaternion(0.7071, 0.7071, 0.0, 0.0).normalized().toRotationMatrix()  # (w, x, y, z)
    np.testing.assert_allclose(placement.rotation, expected, atol=1e-4)
    with pytest.raises(ipoa.InvalidInputError, match=r"^arm: "):
        solve_pose(None, [0.4, 0.2, 0.3])
