"""Batched forward kinematics of a serial chain, read from a Pinocchio model.

A planner evaluates thousands of configurations per optimiser generation. Calling
``pinocchio.forwardKinematics`` for each costs about half a microsecond in C++ but several
in Python, so the fitness instead computes the whole batch with a handful of numpy array
operations per joint. Joint placements and axes are read from the Pinocchio model, so this
works for any serial chain of one-degree-of-freedom revolute or prismatic joints (any axis,
any placement); tests pin it to ``pinocchio.forwardKinematics`` at 1e-9.

The trick: for a joint turning about unit axis ``u``, write ``Rot(u, q) = P Rz(q) P^T`` with
a fixed rotation ``P`` taking ``z`` to ``u``, and fold ``P`` and ``P^T`` into the neighbouring
fixed placements. Every joint is then a rotation about (or translation along) the local
z axis, which costs four products and two sums of ``(N, 3)`` arrays.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .errors import InvalidInputError, UnknownNameError

__all__ = ["ChainKinematics", "PointSpec", "rotation_taking_z_to", "find_frame_id"]

_ON_AXIS = 1e-12  # [m]: a point this close to a revolute axis is taken to lie on it


def rotation_taking_z_to(axis: np.ndarray) -> np.ndarray:
    """A rotation matrix whose third column is the unit vector ``axis``."""
    z = np.asarray(axis, dtype=float)
    z = z / np.linalg.norm(z)
    if abs(z[2]) > 1.0 - 1e-12:
        # z or -z: keep it exact (a half turn about x for -z).
        return np.eye(3) if z[2] > 0 else np.diag([1.0, -1.0, -1.0])
    helper = np.array([0.0, 0.0, 1.0]) if abs(z[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


def find_frame_id(model: pin.Model, name: str) -> int:
    """Index of the frame called ``name``, preferring the link (BODY) frame when a joint
    and a link share the name (as in some URDFs).

    Raises:
        UnknownNameError: No frame has that name (the message lists them).
    """
    matches = [i for i, f in enumerate(model.frames) if f.name == name]
    if not matches:
        raise UnknownNameError("frame", name, [f.name for f in model.frames], "frame")
    bodies = [i for i in matches if model.frames[i].type == pin.FrameType.BODY]
    return (bodies or matches)[0]


@dataclass(frozen=True)
class PointSpec:
    """A point rigidly attached to a frame of the model.

    Attributes:
        frame: Name of a Pinocchio frame (link, joint or fixed frame).
        local: Coordinates of the point in that frame [m].
    """

    frame: str
    local: tuple[float, float, float] = (0.0, 0.0, 0.0)


class ChainKinematics:
    """World positions of chosen points for a batch of configurations.

    Args:
        model: A Pinocchio model whose joints form one serial chain, each joint with one
            degree of freedom (revolute, possibly unbounded, or prismatic).
        points: The points to compute, each attached to a frame of ``model``.

    The model is read once, at construction; it is not kept or modified.
    """

    def __init__(self, model: pin.Model, points: Sequence[PointSpec]) -> None:
        self.n_joints = model.njoints - 1
        self.n_points = len(points)
        # Per joint (1-based in Pinocchio; 0-based here): folded placement and kind.
        data = model.createData()
        aligned = [np.eye(3)]  # P_k for k = 0 (universe) .. n
        placements_R: list[np.ndarray] = []
        placements_t: list[np.ndarray] = []
        prismatic: list[bool] = []
        for k in range(1, model.njoints):
            joint = model.joints[k]
            if joint.nv != 1:
                raise InvalidInputError(
                    f"model.joints[{model.names[k]}]", joint.shortname(), "batched kinematics takes one-DoF joints only"
                )
            if model.parents[k] != k - 1:
                raise InvalidInputError(f"model.joints[{model.names[k]}]", model.names[model.parents[k]], "the model is not one serial chain")
            jdata = joint.createData()
            joint.calc(jdata, pin.neutral(model)[joint.idx_q : joint.idx_q + joint.nq])
            S = np.array(jdata.S).reshape(6)
            linear, angular = S[:3], S[3:]
            is_prismatic = np.linalg.norm(angular) < 1e-12
            P = rotation_taking_z_to(linear if is_prismatic else angular)
            M = model.jointPlacements[k]
            P_parent = aligned[-1]
            placements_R.append(P_parent.T @ M.rotation @ P)
            placements_t.append(P_parent.T @ M.translation)
            prismatic.append(bool(is_prismatic))
            aligned.append(P)
        del data
        self._R_M = placements_R
        self._t_M = placements_t
        self._prismatic = prismatic
        # Points: (joint index 0..n, aligned local coordinates).
        self._point_joint = np.empty(len(points), dtype=int)
        local = np.empty((len(points), 3))
        for i, spec in enumerate(points):
            frame = model.frames[find_frame_id(model, spec.frame)]
            j = frame.parentJoint
            x = aligned[j].T @ frame.placement.act(np.asarray(spec.local, dtype=float))
            # Hoist the point to the shallowest joint frame it is rigid in: a point on the
            # axis of a revolute joint does not move when that joint turns.
            while j >= 1 and not prismatic[j - 1] and abs(x[0]) < _ON_AXIS and abs(x[1]) < _ON_AXIS:
                x = placements_t[j - 1] + placements_R[j - 1] @ x
                j -= 1
            self._point_joint[i] = j
            local[i] = x
        self._local = local
        self._depth = int(self._point_joint.max()) if len(points) else 0
        # Points grouped by the joint they ride on, for one product per joint.
        self._groups = [(j, np.flatnonzero(self._point_joint == j)) for j in np.unique(self._point_joint)]

    @property
    def depth(self) -> int:
        """How many joints, from the base, move any of the points; deeper joints are skipped.

        For the paper's arm the rods and the wrist centre depend on joints 1-3 only.
        """
        return self._depth

    @property
    def point_joints(self) -> np.ndarray:
        """For each point, the joint (1-based; 0 is the base) whose frame it is rigid in,
        after hoisting: the point moves with joints ``1..point_joints[i]`` only."""
        return self._point_joint

    @property
    def point_offsets(self) -> np.ndarray:
        """For each point, its distance from the origin of the joint it is rigid in [m]."""
        return np.linalg.norm(self._local, axis=1)

    @property
    def joint_offsets(self) -> np.ndarray:
        """For each joint, the (constant) distance of its origin from the previous joint's
        origin, prismatic travel excluded [m]."""
        return np.array([np.linalg.norm(t) for t in self._t_M])

    @property
    def prismatic(self) -> np.ndarray:
        """Mask of prismatic joints."""
        return np.array(self._prismatic, dtype=bool)

    def compute_points(self, q: np.ndarray) -> np.ndarray:
        """World positions of the points for configurations ``q``.

        Args:
            q: Joint positions, shape ``(..., n_joints)`` [rad or m].

        Returns:
            Array of shape ``(..., n_points, 3)`` [m].
        """
        return self._compute(q, with_joints=False)[0]

    def compute_points_and_axes(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Points, and the origin and unit axis of every joint up to :attr:`depth`.

        Returns:
            ``(points (..., n_points, 3), origins (..., depth, 3), axes (..., depth, 3))``
            in the world frame; ``axes[..., k, :]`` is the direction joint ``k + 1`` turns
            about (or slides along), ``origins[..., k, :]`` a point on that axis [m].
        """
        return self._compute(q, with_joints=True)

    def _compute(self, q: np.ndarray, with_joints: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q = np.asarray(q, dtype=float)
        batch_shape = q.shape[:-1]
        q = q.reshape(-1, q.shape[-1])
        N = q.shape[0]
        depth = self._depth
        out = np.empty((N, self.n_points, 3))
        origins = np.empty((N, depth, 3)) if with_joints else np.empty((0,))
        axes = np.empty((N, depth, 3)) if with_joints else np.empty((0,))
        groups = iter(self._groups)
        group = next(groups, None)
        if group is not None and group[0] == 0:  # points fixed to the base
            out[:, group[1]] = self._local[group[1]]
            group = next(groups, None)
        R = np.broadcast_to(np.eye(3), (N, 3, 3))
        p = np.zeros((N, 3))
        cos = np.cos(q[:, :depth])
        sin = np.sin(q[:, :depth])
        for k in range(depth):
            R_flat = R.reshape(N * 3, 3)
            p = p + (R_flat @ self._t_M[k]).reshape(N, 3)
            A = (R_flat @ self._R_M[k]).reshape(N, 3, 3)
            if with_joints:
                origins[:, k] = p
                axes[:, k] = A[:, :, 2]
            if self._prismatic[k]:
                p = p + A[:, :, 2] * q[:, k : k + 1]
                R = A
            else:
                c = cos[:, k : k + 1]
                s = sin[:, k : k + 1]
                R = np.empty((N, 3, 3))
                R[:, :, 0] = A[:, :, 0] * c + A[:, :, 1] * s
                R[:, :, 1] = A[:, :, 1] * c - A[:, :, 0] * s
                R[:, :, 2] = A[:, :, 2]
            if group is not None and group[0] == k + 1:
                idx = group[1]
                out[:, idx] = p[:, None, :] + (R.reshape(N * 3, 3) @ self._local[idx].T).reshape(N, 3, len(idx)).transpose(0, 2, 1)
                group = next(groups, None)
        points = out.reshape(*batch_shape, self.n_points, 3)
        if not with_joints:
            return points, origins, axes
        return points, origins.reshape(*batch_shape, depth, 3), axes.reshape(*batch_shape, depth, 3)
