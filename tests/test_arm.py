"""Loading arms: built-in names, URDF objects in scenes, tools, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

import ipoa
from ipoa.robots.builtin import BUILTIN_ROBOTS, example_robot_data_file, example_robot_data_package_dir, robots_dir


@pytest.mark.parametrize("name", sorted(BUILTIN_ROBOTS))
def test_every_builtin_arm_loads_and_plans_an_unobstructed_move(name):
    arm = ipoa.load_arm(name)
    assert arm.dof == len(arm.joint_names) >= 6 and arm.capsules
    assert np.all(arm.lower < arm.upper)
    rng = np.random.default_rng(0)
    for _ in range(50):
        start, goal = rng.uniform(np.maximum(arm.lower, -2), np.minimum(arm.upper, 2), (2, arm.dof))
        try:
            problem = ipoa.Problem(arm, start, goal)
            break
        except ipoa.CollisionError:
            continue
    plan = ipoa.plan(problem, intermediate_points=0, seed=0)
    assert plan.certificate.within_joint_limits and plan.certificate.within_kinematic_limits


def test_panda_chain_stops_before_the_fingers():
    arm = ipoa.load_arm("panda")
    assert arm.dof == 7 and arm.tip == "panda_hand_tcp"
    held = dict(arm.fixed_joints)
    assert set(held) == {"panda_finger_joint1", "panda_finger_joint2"}
    assert any("held fixed" in note for note in arm.notes)


def test_tip_must_be_a_frame_and_fixed_must_be_a_joint():
    urdf = example_robot_data_file("ur_description/urdf/ur5_robot.urdf")
    with pytest.raises(ipoa.UnknownNameError, match=r"tip: unknown frame; known: .*'tool0'"):
        ipoa.Arm.from_urdf(urdf, tip="flange")
    with pytest.raises(ipoa.UnknownNameError, match="fixed"):
        ipoa.Arm.from_urdf(urdf, fixed={"elbow": 0.1})
    with pytest.raises(ipoa.JointLimitError, match="fixed.elbow_joint"):
        ipoa.Arm.from_urdf(urdf, fixed={"elbow_joint": 99.0})
    arm = ipoa.Arm.from_urdf(urdf, fixed={"wrist_3_joint": 0.5})
    assert arm.dof == 5 and "wrist_3_joint" not in arm.joint_names


def test_unreadable_urdf_and_srdf(tmp_path):
    with pytest.raises(ipoa.RobotLoadError, match="nope.urdf"):
        ipoa.Arm.from_urdf(tmp_path / "nope.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/><joint")
    with pytest.raises(ipoa.RobotLoadError, match="bad.urdf"):
        ipoa.Arm.from_urdf(bad)
    srdf = tmp_path / "bad.srdf"
    srdf.write_text("<robot><disable_collisions link1='a'/>")
    with pytest.raises(ipoa.RobotLoadError, match="bad.srdf"):
        ipoa.Arm.from_urdf(example_robot_data_file("ur_description/urdf/ur5_robot.urdf"), srdf=srdf)


def test_a_tool_capsule_is_added_and_checked_for_self_collision():
    arm = ipoa.load_arm("ur5")
    tool = ipoa.Capsule("tool", "tool0", [0, 0, 0], [0, 0, 0.15], 0.03)
    with_tool = arm.add_capsules([tool])
    assert with_tool.capsule_names[-1] == "tool"
    t = len(with_tool.capsules) - 1
    tool_pairs = [pair for pair in with_tool.self_collision_pairs if t in pair]
    assert tool_pairs and len(with_tool.self_collision_pairs) > len(arm.self_collision_pairs)
    names = {with_tool.capsules[i if j == t else j].name for i, j in tool_pairs}
    assert "upper_arm_link" in names and "wrist_3_link" not in names  # not its own link or neighbours


def test_scene_robot_objects(tmp_path):
    urdf = example_robot_data_file("ur_description/urdf/ur5_robot.urdf")
    tool = tmp_path / "tool.json"
    tool.write_text(json.dumps({"capsules": [{"name": "tool", "frame": "tool0", "a": [0, 0, 0], "b": [0, 0, 0.1], "radius": 0.02}]}))
    base = {"format": 1, "start": [0.0, -1.5, 1.0, -1.0, -1.5, 0.0], "goal": [1.0, -1.2, 1.2, -1.2, -1.5, 0.0]}
    for robot in (
        {"urdf": str(urdf), "package_dirs": [str(urdf.parents[4])], "extra_capsules": "tool.json"},
        {"name": "ur5", "extra_capsules": "tool.json"},
    ):
        (tmp_path / "s.json").write_text(json.dumps(dict(base, robot=robot)))
        scene = ipoa.load_scene(tmp_path / "s.json")
        assert scene.arm.capsule_names[-1] == "tool"
    (tmp_path / "s.json").write_text(json.dumps(dict(base, robot={"name": "ur5", "tool": "x"})))
    with pytest.raises(ipoa.UnknownNameError, match="robot"):
        ipoa.load_scene(tmp_path / "s.json")
    (tmp_path / "s.json").write_text(json.dumps(dict(base, robot={"name": "ur5"}, start=base["start"][:5])))
    with pytest.raises(ipoa.InvalidInputError, match="start: expected 6 joint values"):
        ipoa.load_scene(tmp_path / "s.json")


def test_start_in_self_collision_is_named():
    arm = ipoa.load_arm("ur5")
    q = np.array([0.0, -1.5, 3.0, -1.3, 0.0, 0.0])  # elbow folded onto the upper arm (the meshes overlap)
    clearances = ipoa.Problem(
        arm, np.array([0.0, -1.5, 1.0, -1.0, -1.5, 0.0]), np.array([0.0, -1.5, 1.0, -1.0, -1.5, 0.0])
    ).clearance_model.compute_reference(q)
    if clearances.min() >= 0:
        pytest.skip("this configuration is not self-colliding for the fitted capsules")
    with pytest.raises(
        ipoa.CollisionError,
        match=r"start: the start configuration is in self-collision: upper_arm_link \(upper_arm_link_0\) and wrist_1_link \(wrist_1_link_0\) "
        r"overlap by \d+\.\d mm \(the link geometry itself",
    ):
        ipoa.Problem(arm, q, np.array([0.0, -1.5, 1.0, -1.0, -1.5, 0.0]))
    with pytest.raises(ipoa.CollisionError, match="start: the start configuration is in self-collision"):
        ipoa.Problem(arm, q, np.array([0.0, -1.5, 1.0, -1.0, -1.5, 0.0]), exact=False)
    # Folded less, only the capsules overlap (by 4.6 mm) and the meshes are 3 cm apart: accepted.
    ipoa.Problem(arm, np.array([0.0, -1.5, 2.8, -1.3, 0.0, 0.0]), np.array([0.0, -1.5, 1.0, -1.0, -1.5, 0.0]))


def test_an_arm_without_collision_geometry_is_refused(tmp_path):
    """No capsules would make every motion look collision-free: an error, not a "proof"."""
    urdf = robots_dir() / "ipoa6.urdf"  # visual geometry only: the paper's rods come from robots/ipoa6.json
    with pytest.raises(ipoa.RobotLoadError, match=r"ipoa6.urdf: no collision geometry on the arm's links"):
        ipoa.Arm.from_urdf(urdf)
    with pytest.raises(ipoa.InvalidInputError, match=r"^capsules: an arm needs at least one collision capsule"):
        ipoa.load_arm("ipoa6").with_capsules([])
    tool = ipoa.Capsule("tool", "ee_link", [0.0, 0.0, 0.0], [0.0, 0.0, 0.1], 0.02)
    assert ipoa.Arm.from_urdf(urdf, extra_capsules=[tool]).capsule_names == ("tool",)


def test_a_link_with_visual_but_no_collision_geometry_is_noted(tmp_path):
    import re

    text = example_robot_data_file("ur_description/urdf/ur5_robot.urdf").read_text()
    link = re.search(r'<link name="forearm_link">.*?</link>', text, re.S).group(0)
    stripped = re.sub(r"<collision>.*?</collision>", "", link, flags=re.S)
    assert stripped != link and "<visual>" in stripped
    path = tmp_path / "ur5_no_forearm_collision.urdf"
    path.write_text(text.replace(link, stripped))
    arm = ipoa.Arm.from_urdf(path, package_dirs=[example_robot_data_package_dir()])
    assert "forearm_link" not in arm.capsule_names and "upper_arm_link" in arm.capsule_names
    assert any("forearm_link" in note and "not checked for collisions" in note for note in arm.notes), arm.notes
    assert not any("visual but no collision" in note for note in ipoa.load_arm("ur5").notes)


def test_from_urdf_argument_types():
    urdf = example_robot_data_file("ur_description/urdf/ur5_robot.urdf")
    with pytest.raises(ipoa.InvalidInputError, match=r"^fixed: must map joint names to values"):
        ipoa.Arm.from_urdf(urdf, fixed=["elbow_joint"])
    with pytest.raises(ipoa.InvalidInputError, match=r"^capsules: an arm needs at least one"):
        ipoa.Arm.from_urdf(urdf, capsules=[])
    with pytest.raises(ipoa.InvalidInputError, match=r"^package_dirs: "):
        ipoa.Arm.from_urdf(urdf, package_dirs=[3])
    one_folder = ipoa.Arm.from_urdf(urdf, package_dirs=str(example_robot_data_package_dir()))  # a folder, not its letters
    assert one_folder.capsule_names == ipoa.load_arm("ur5").capsule_names


def test_scene_robot_fields_are_named_as_the_scene_names_them(tmp_path):
    urdf = example_robot_data_file("ur_description/urdf/ur5_robot.urdf")
    with pytest.raises(ipoa.UnknownNameError, match=r"^robot.name: unknown robot"):
        ipoa.load_arm({"name": "ur55"})
    with pytest.raises(ipoa.UnknownNameError, match=r"^robot.tip: unknown frame"):
        ipoa.load_arm({"urdf": str(urdf), "tip": "flange"})
    (tmp_path / "tool.json").write_text(json.dumps({"capsules": [{"name": "tool", "frame": "tool0", "a": [0, 0, 0], "b": [0, 0, 1], "radius": -1}]}))
    with pytest.raises(ipoa.InvalidInputError, match=r"^tool.json:capsules\[0\].radius: "):  # the file's own place, not robot.*
        ipoa.load_arm({"name": "ur5", "extra_capsules": "tool.json"}, base_dir=tmp_path)
    # A fallback package folder missing on this machine is no error (meshes are found in the others).
    arm = ipoa.load_arm({"urdf": str(urdf), "package_dirs": [str(example_robot_data_package_dir()), "/no/such/ros/share"]})
    assert arm.capsule_names == ipoa.load_arm("ur5").capsule_names
