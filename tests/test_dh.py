"""The paper's arm: D-H table, generated URDF, Pinocchio FK against the D-H formulas."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import ipoa
from ipoa.robots.builtin import generate_builtin_robots, robots_dir
from ipoa.robots.dh import compute_dh_frames, generate_urdf, load_dh_arm, rod_endpoints_in_link


@pytest.fixture(scope="module")
def table():
    return load_dh_arm(robots_dir() / "ipoa6.json")


def test_committed_urdf_is_what_the_generator_makes(table, tmp_path):
    committed = (robots_dir() / "ipoa6.urdf").read_text()
    assert generate_urdf(table) == committed, "robots/ipoa6.urdf is stale: run `ipoa robots`"
    written = generate_builtin_robots(tmp_path)
    assert [p.name for p in written] == ["ipoa6.urdf"]
    assert written[0].read_text() == committed


def test_table_matches_the_paper_arm(table):
    # paper-arm.md: a2 = d4 = 0.4318, alphas +90, 0, -90, +90, -90, 0; limits in degrees.
    assert [j.a for j in table.joints] == [0, 0.4318, 0, 0, 0, 0]
    assert [j.d for j in table.joints] == [0, 0, 0, 0.4318, 0, 0]
    np.testing.assert_allclose(np.degrees([j.alpha for j in table.joints]), [90, 0, -90, 90, -90, 0])
    np.testing.assert_allclose(np.degrees([j.lower for j in table.joints]), [-160, -45, -225, -110, -100, -266])
    np.testing.assert_allclose(np.degrees([j.upper for j in table.joints]), [160, 225, 45, 170, 100, 266])


def test_zero_pose_geometry(table):
    frames = compute_dh_frames(table, np.zeros(6))
    np.testing.assert_allclose(frames[2][:3, 3], [0.4318, 0, 0], atol=1e-15)  # elbow
    np.testing.assert_allclose(frames[4][:3, 3], [0.4318, 0, 0.4318], atol=1e-15)  # wrist centre


def test_pinocchio_fk_from_urdf_matches_dh(table, arm, rng):
    model = pin.buildModelFromUrdf(str(robots_dir() / "ipoa6.urdf"))
    data = model.createData()
    ee = model.getFrameId("ee_link")
    for _ in range(200):
        q = rng.uniform(arm.lower, arm.upper)
        pin.framesForwardKinematics(model, data, q)
        frames = compute_dh_frames(table, q)
        np.testing.assert_allclose(data.oMf[ee].homogeneous, frames[6], atol=1e-9, rtol=0)
        for i in range(1, 6):  # D-H frame i sits at the origin of URDF link i+1
            np.testing.assert_allclose(data.oMi[i + 1].translation, frames[i][:3, 3], atol=1e-9, rtol=0)


def test_rods_are_the_papers_connecting_rods(table, arm, rng):
    for _ in range(50):
        q = rng.uniform(arm.lower, arm.upper)
        frames = compute_dh_frames(table, q)
        segments, tip = arm.compute_body_points(q)
        np.testing.assert_allclose(segments[0], [frames[1][:3, 3], frames[2][:3, 3]], atol=1e-9)  # shoulder -> elbow
        np.testing.assert_allclose(segments[1], [frames[3][:3, 3], frames[4][:3, 3]], atol=1e-9)  # elbow -> wrist
        np.testing.assert_allclose(tip, frames[6][:3, 3], atol=1e-9)
    link, a, b = rod_endpoints_in_link(table, table.rods[0])
    assert link == "link2" and np.allclose(b, [0.4318, 0, 0])


def test_urdf_limits_and_visuals(arm):
    np.testing.assert_allclose(arm.limits.velocity, [2, 2, 2, 4, 4, 4])
    np.testing.assert_allclose(arm.limits.acceleration, [4, 4, 4, 8, 8, 8])
    assert arm.visual_model is not None and len(arm.visual_model.geometryObjects) >= 8
    assert arm.joint_names == ("joint1", "joint2", "joint3", "joint4", "joint5", "joint6")
    assert arm.tip == "ee_link"


def test_bad_table_is_a_named_error(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text('{"name": "x", "joints": [{"name": "j"}]}')
    with pytest.raises(ipoa.RobotLoadError, match="broken.json"):
        load_dh_arm(path)
