"""Batched forward kinematics against pinocchio.forwardKinematics, on every built-in arm."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ipoa.kernels.rotations import rotation_taking_z_to
from ipoa.model.kinematics import ChainKinematics, PointSpec
from ipoa.robots.builtin import BUILTIN_ROBOTS, example_robot_data_file, robots_dir


def chain_model(name: str) -> pin.Model:
    entry = BUILTIN_ROBOTS[name]
    path = robots_dir() / entry.urdf if entry.source == "ipoa" else example_robot_data_file(entry.urdf)
    model = pin.buildModelFromUrdf(str(path))
    # Lock every joint that is not on the serial chain (the Panda's fingers).
    children = {j: [k for k in range(1, model.njoints) if model.parents[k] == j] for j in range(model.njoints)}
    chain, j = set(), 0
    while len(children[j]) == 1:
        j = children[j][0]
        chain.add(j)
    locked = [k for k in range(1, model.njoints) if k not in chain]
    return pin.buildReducedModel(model, locked, pin.neutral(model)) if locked else model


@pytest.mark.parametrize("name", sorted(BUILTIN_ROBOTS))
def test_points_match_pinocchio(name, rng):
    model = chain_model(name)
    data = model.createData()
    offset = (0.05, -0.1, 0.2)
    points = [PointSpec(f.name, offset) for f in model.frames]
    kin = ChainKinematics(model, points)
    q = rng.uniform(np.maximum(model.lowerPositionLimit, -4), np.minimum(model.upperPositionLimit, 4), (64, model.nq))
    batched = kin.compute_points(q)
    _, origins, axes = kin.compute_points_and_axes(q)
    for n in range(len(q)):
        pin.framesForwardKinematics(model, data, q[n])
        expected = np.array([data.oMf[i].act(np.array(offset)) for i in range(len(model.frames))])
        np.testing.assert_allclose(batched[n], expected, atol=1e-9, rtol=0)
        for k in range(kin.depth):
            jdata = model.joints[k + 1].createData()
            model.joints[k + 1].calc(jdata, q[n][k : k + 1])
            S = np.array(jdata.S).reshape(6)
            axis = S[3:] if np.linalg.norm(S[3:]) > 0 else S[:3]
            np.testing.assert_allclose(origins[n, k], data.oMi[k + 1].translation, atol=1e-9)
            np.testing.assert_allclose(axes[n, k], data.oMi[k + 1].rotation @ axis, atol=1e-9)


def test_batch_shapes_and_depth(arm, rng):
    kin = arm.kinematics
    q = rng.uniform(arm.lower, arm.upper, (3, 4, arm.dof))
    assert kin.compute_points(q).shape == (3, 4, kin.n_points, 3)
    # The paper's rods and wrist centre depend on joints 1-3 only (hoisting along axes).
    assert kin.depth == 3
    q2 = q.copy()
    q2[..., 3:] = rng.uniform(arm.lower[3:], arm.upper[3:], q2[..., 3:].shape)
    np.testing.assert_array_equal(kin.compute_points(q), kin.compute_points(q2))
    assert list(arm.active_joints) == [True, True, True, False, False, False]


def test_prismatic_and_unaligned_axes():
    model = pin.Model()
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    j1 = model.addJoint(0, pin.JointModelRevoluteUnaligned(axis), pin.SE3(pin.utils.rpyToMatrix(0.1, 0.2, 0.3), np.array([0.1, 0, 0.2])), "r")
    j2 = model.addJoint(j1, pin.JointModelPrismaticUnaligned(np.array([1.0, 1.0, 0.0]) / np.sqrt(2)), pin.SE3(np.eye(3), np.array([0, 0.3, 0])), "p")
    j3 = model.addJoint(j2, pin.JointModelRY(), pin.SE3(pin.utils.rpyToMatrix(-0.4, 0.0, 1.0), np.array([0.2, 0, 0])), "ry")
    model.addFrame(pin.Frame("tool", j3, 0, pin.SE3(np.eye(3), np.array([0.0, 0.1, 0.3])), pin.FrameType.OP_FRAME))
    kin = ChainKinematics(model, [PointSpec("tool", (0.01, 0.02, 0.03))])
    data = model.createData()
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(-2, 2, 3)
        pin.framesForwardKinematics(model, data, q)
        np.testing.assert_allclose(kin.compute_points(q)[0], data.oMf[model.getFrameId("tool")].act(np.array([0.01, 0.02, 0.03])), atol=1e-12)


@pytest.mark.parametrize("axis", [[0, 0, 1], [0, 0, -1], [1, 0, 0], [0.2, 0.3, -0.9]])
def test_rotation_taking_z_to(axis):
    R = rotation_taking_z_to(np.array(axis, dtype=float))
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R[:, 2], np.array(axis) / np.linalg.norm(axis), atol=1e-12)
