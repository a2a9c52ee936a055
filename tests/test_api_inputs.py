"""Bad input to the Python API: each a one-line ipoa error naming the field, never a raw
numpy/Python exception from deep inside, never a silently wrong answer."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import ipoa
from ipoa.certificate import certify
from ipoa.optimizers import CMAESOptions, GAOptions
from ipoa.robots import example_robot_data_file, example_robot_data_package_dir
from ipoa.viewer import write_html

TOOL = {"name": "tool", "frame": "tool0", "a": [0, 0, 0], "b": [0, 0, 0.1], "radius": 0.02}


@pytest.fixture(scope="module")
def plan(one_obstacle):
    return ipoa.plan(one_obstacle, intermediate_points=1, seed=0)


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: CMAESOptions(function_tolerance=-1), "options.function_tolerance"),
        (lambda: CMAESOptions(x_tolerance=None), "options.x_tolerance"),
        (lambda: CMAESOptions(sigma0="3"), "options.sigma0"),
        (lambda: GAOptions(mutation_scale=math.nan), "options.mutation_scale"),
        (lambda: GAOptions(function_tolerance=math.nan), "options.function_tolerance"),
        (lambda: GAOptions(crossover_fraction=None), "options.crossover_fraction"),
        (lambda: GAOptions(mutation_shrink=2.5), "options.mutation_shrink"),
    ],
)
def test_optimiser_options_built_directly_are_checked(make, field):
    with pytest.raises(ipoa.InvalidInputError, match=f"^{field}: "):
        make()


def test_dict_options_reject_a_negative_tolerance(one_obstacle):
    with pytest.raises(ipoa.InvalidInputError, match=r"^options.function_tolerance: must be >= 0"):
        ipoa.plan(one_obstacle, options={"function_tolerance": -0.5})


@pytest.mark.parametrize(
    "kwargs, field",
    [({"tolerance": math.nan}, "tolerance"), ({"max_intervals": 0}, "max_intervals"), ({"initial_intervals_per_leg": -3}, "initial_intervals_per_leg"),
     ({"initial_intervals_per_leg": 0}, "initial_intervals_per_leg")],
)
def test_certify_checks_its_arguments(plan, kwargs, field):
    with pytest.raises(ipoa.InvalidInputError, match=f"^{field}: "):
        certify(plan.problem, plan.trajectory, **kwargs)
    with pytest.raises(ipoa.InvalidInputError, match=r"^trajectory: "):
        certify(plan.problem, "x")


@pytest.mark.parametrize(
    "data, field",
    [
        ({"capsules": 5}, "caps.json:capsules"),
        ({"capsules": {"a": 1}}, "caps.json:capsules"),
        ({"capsules": [dict(TOOL, radius="0.03")]}, r"caps.json:capsules\[0\].radius"),
        ({"capsules": [dict(TOOL, radius=True)]}, r"caps.json:capsules\[0\].radius"),
        ({"capsules": [dict(TOOL, radius=None)]}, r"caps.json:capsules\[0\].radius"),
        ({"capsules": [dict(TOOL, a=[True, 0, 0])]}, r"caps.json:capsules\[0\].a"),
        ({"capsules": [dict(TOOL, colour="red")]}, r"caps.json:capsules\[0\].colour"),
        ({"capsules": [{"name": "tool", "frame": "tool0", "a": [0, 0, 0]}]}, r"caps.json:capsules\[0\].b"),
        ({"capsules": [TOOL, TOOL]}, r"caps.json:capsules\[1\].name"),
        ({"capsules": [TOOL], "tool": 1}, "caps.json:tool"),
    ],
)
def test_capsule_files_are_read_strictly(tmp_path, data, field):
    path = tmp_path / "caps.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ipoa.InvalidInputError, match=f"^{field}: "):
        ipoa.load_capsules(path)


def test_capsule_file_key_given_twice_names_the_file(tmp_path):
    path = tmp_path / "caps.json"
    path.write_text('{"capsules": [], "capsules": []}')
    with pytest.raises(ipoa.InvalidInputError, match=r"^caps.json:capsules: this key appears twice"):
        ipoa.load_capsules(path)
    path.write_text(json.dumps({"capsules": [TOOL]}))
    assert ipoa.load_capsules(path)[0].radius == 0.02


@pytest.mark.parametrize(
    "call, field",
    [
        (lambda arm: arm.add_capsules(5), "capsules"),
        (lambda arm: arm.add_capsules("abc"), "capsules"),
        (lambda arm: arm.add_capsules([{"name": "x"}]), r"capsules\[0\]"),
        (lambda arm: arm.add_capsules([arm.capsules[0]]), r"capsules\[8\].name"),
        (lambda arm: ipoa.Capsule("t", "tool0", [0, 0, 0], [0, 0, 1], "x"), r"capsules\[t\].radius"),
    ],
)
def test_capsules_in_code_are_checked(call, field):
    with pytest.raises(ipoa.InvalidInputError, match=f"^{field}: "):
        call(ipoa.load_arm("ur5"))


def test_from_urdf_arguments():
    urdf = example_robot_data_file("ur_description/urdf/ur5_robot.urdf")
    with pytest.raises(ipoa.InvalidInputError, match=r"^fixed: must map joint names to values"):
        ipoa.Arm.from_urdf(urdf, fixed=["elbow_joint"])
    with pytest.raises(ipoa.InvalidInputError, match=r"^capsules: an arm needs at least one"):
        ipoa.Arm.from_urdf(urdf, capsules=[])
    with pytest.raises(ipoa.InvalidInputError, match=r"^package_dirs: "):
        ipoa.Arm.from_urdf(urdf, package_dirs=[3])
    one_folder = ipoa.Arm.from_urdf(urdf, package_dirs=str(example_robot_data_package_dir()))  # a single folder, not its letters
    assert one_folder.capsule_names == ipoa.load_arm("ur5").capsule_names


def test_problem_fitness_and_trajectory_arguments(arm, one_obstacle, plan):
    start, goal = one_obstacle.start, one_obstacle.goal
    with pytest.raises(ipoa.InvalidInputError, match=r"^joint_weights: "):
        ipoa.Problem(arm, start, goal, joint_weights="abc")
    with pytest.raises(ipoa.InvalidInputError, match=r"^samples_per_leg: must be an integer from 2 to 1000"):
        ipoa.Problem(arm, start, goal, samples_per_leg=10**7)
    with pytest.raises(ipoa.InvalidInputError, match=r"^problem: "):
        ipoa.Fitness("ipoa6", 1)
    for bad in (0, 2.7, "5"):
        with pytest.raises(ipoa.InvalidInputError, match=r"^samples_per_leg: "):
            ipoa.Fitness(one_obstacle, 1, samples_per_leg=bad)
    with pytest.raises(ipoa.InvalidInputError, match=r"^t: must be finite times"):
        plan.trajectory.evaluate(math.nan)
    with pytest.raises(ipoa.InvalidInputError, match=r"^t: "):
        plan.trajectory.evaluate("1")
    with pytest.raises(ipoa.InvalidInputError, match=r"^dt: would give .* samples"):
        plan.to_result(dt=1e-7)


def test_solve_pose_takes_a_robot_name_and_a_four_decimal_quaternion():
    q = ipoa.solve_pose("ur5", [0.4, 0.2, 0.3], [0.7071, 0.0, 0.0, 0.7071])
    arm = ipoa.load_arm("ur5")
    import pinocchio as pin

    data = arm.model.createData()
    pin.framesForwardKinematics(arm.model, data, arm.to_pinocchio(q))
    placement = data.oMf[arm.model.getFrameId(arm.tip)]
    np.testing.assert_allclose(placement.translation, [0.4, 0.2, 0.3], atol=1e-6)
    expected = pin.Quaternion(0.7071, 0.7071, 0.0, 0.0).normalized().toRotationMatrix()  # (w, x, y, z)
    np.testing.assert_allclose(placement.rotation, expected, atol=1e-4)


def test_write_html_arguments(plan, tmp_path):
    for kwargs, field in (({"fps": 0}, "fps"), ({"fps": -1}, "fps"), ({"show_capsules": "no"}, "show_capsules")):
        with pytest.raises(ipoa.InvalidInputError, match=f"^{field}: "):
            write_html(plan, tmp_path / "p.html", **kwargs)
    with pytest.raises(ipoa.InvalidInputError, match=r"^path: its folder .* does not exist"):
        write_html(plan, tmp_path / "no" / "p.html")
    with pytest.raises(ipoa.InvalidInputError, match=r"^plan: "):
        write_html("x", tmp_path / "p.html")
    assert not list(tmp_path.iterdir())


def test_a_scene_with_nothing_to_collide_with_says_so(arm, one_obstacle):
    plan = ipoa.plan(ipoa.Problem(arm, one_obstacle.start, one_obstacle.goal), seed=0)
    assert plan.success and "nothing to collide with" in plan.message and "inf" not in plan.message
    assert plan.to_result()["metrics"]["min_clearance"] is None  # JSON has no infinity
