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

from ..errors import InvalidInputError, UnknownNameError
from ..kernels.rotations import rotation_taking_z_to
from ..kernels.trig import sincos

__all__ = ["ChainKinematics", "PointSpec", "rotation_taking_z_to", "find_frame_id"]

_ON_AXIS = 1e-12  # [m]: a point this close to a revolute axis is taken to lie on it
_ZERO = 1e-15  # coefficients of folded placements below this are exact zeros (cos(pi/2))


def find_frame_id(model: pin.Model, name: str, field: str = "frame") -> int:
    """Index of the frame called ``name``, preferring the link (BODY) frame when a joint
    and a link share the name (as in some URDFs).

    Args:
        model: The Pinocchio model.
        name: The frame's name.
        field: How the caller's input names it, for the error.

    Raises:
        UnknownNameError: No frame has that name (the message lists them).
    """
    matches = [i for i, f in enumerate(model.frames) if f.name == name]
    if not matches:
        raise UnknownNameError(field, name, [f.name for f in model.frames], "frame")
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
                raise InvalidInputError(f"model.joints[{model.names[k]}]", joint.shortname(), "batched kinematics takes one-DoF joints only")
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
        # Distinct points (a capsule end is often another's start, or the tip), and for each
        # joint the sparse terms of its folded placement and of the points riding on it.
        keys = [(int(j), tuple(np.round(x, 15))) for j, x in zip(self._point_joint, local)]
        self._unique = list(dict.fromkeys(keys))
        self._unique_index = np.array([self._unique.index(k) for k in keys], dtype=int)
        self._point_terms: list[list[tuple[int, tuple[tuple[float, int], ...]]]] = [[] for _ in range(self._depth + 1)]
        for slot, (j, x) in enumerate(self._unique):
            self._point_terms[j].append((slot, tuple((float(x[i]), i) for i in range(3) if abs(x[i]) > _ZERO)))
        self._joint_terms = [
            (_terms(self._R_M[k]), tuple((float(self._t_M[k][i]), i) for i in range(3) if abs(self._t_M[k][i]) > _ZERO)) for k in range(self._depth)
        ]

    @property
    def depth(self) -> int:
        """How many joints, from the base, move any of the points; deeper joints are skipped.

        For the paper's arm the rods and the wrist centre depend on joints 1-3 only.
        """
        return self._depth

    @property
    def point_joints(self) -> np.ndarray:
        """For each point, the joint (1-based; 0 is the base) whose frame it is rigid in,
        after hoisting: the point moves with joints ``1..point_joints[i]`` only.
        """
        return self._point_joint

    @property
    def point_offsets(self) -> np.ndarray:
        """For each point, its distance from the origin of the joint it is rigid in [m]."""
        return np.linalg.norm(self._local, axis=1)

    @property
    def joint_offsets(self) -> np.ndarray:
        """For each joint, the (constant) distance of its origin from the previous joint's
        origin, prismatic travel excluded [m].
        """
        return np.array([np.linalg.norm(t) for t in self._t_M])

    @property
    def prismatic(self) -> np.ndarray:
        """Mask of prismatic joints."""
        return np.array(self._prismatic, dtype=bool)

    def packed(self) -> tuple[np.ndarray, ...]:
        """The folded placements and point slots as the compiled kernels' chain walk reads
        them: ``(fk_rotation (D, 3, 3), fk_translation (D, 3), fk_prismatic (D,),
        slot_start (D + 2,), slot_local (U, 3), point_slot (n_points,))``, with ``D`` the
        depth: the distinct points in joint order (``slot_start[k]`` to ``slot_start[k + 1]``
        ride on joint ``k``), and each point's slot. Fresh C-contiguous float64 / int64 /
        bool arrays (one numba signature).
        """
        depth = self._depth
        rotation = np.zeros((depth, 3, 3))
        translation = np.zeros((depth, 3))
        for k, (rotation_terms, translation_terms) in enumerate(self._joint_terms):
            for j, terms in enumerate(rotation_terms):
                for coefficient, row in terms:
                    rotation[k, row, j] = coefficient
            for coefficient, row in translation_terms:
                translation[k, row] = coefficient
        # Slots in joint order (the kernels walk them joint by joint); the points' slots follow.
        order = [slot for terms in self._point_terms for slot, _ in terms]
        renumber = np.empty(len(order), dtype=np.int64)
        renumber[order] = np.arange(len(order))
        local = np.zeros((len(order), 3))
        start = np.zeros(depth + 2, dtype=np.int64)
        for k, terms in enumerate(self._point_terms):
            start[k + 1] = start[k] + len(terms)
            for slot, coordinates in terms:
                for coefficient, row in coordinates:
                    local[renumber[slot], row] = coefficient
        point_slot = renumber[np.asarray(self._unique_index, dtype=np.int64)]
        return (
            rotation,
            translation,
            np.array(self._prismatic[:depth], dtype=np.bool_),
            start,
            local.reshape(-1, 3),
            np.ascontiguousarray(point_slot, dtype=np.int64),
        )

    def packed_with(self, other: ChainKinematics) -> tuple[np.ndarray, ...] | None:
        """One chain walk for the points of both: :meth:`packed`'s arrays with the slots of
        ``self`` and then of ``other`` on each joint, and each one's point slots:
        ``(fk_rotation, fk_translation, fk_prismatic, slot_start, slot_local, point_slot,
        other_point_slot)``. A walk over it computes every point as each one's own walk
        does (a slot's position depends on its joint's placement and its local coordinates
        alone), so the same bits. None when the two fold their joints differently (other
        models).
        """
        mine, theirs = self.packed(), other.packed()
        deep, shallow = (mine, theirs) if len(mine[0]) >= len(theirs[0]) else (theirs, mine)
        depth = len(shallow[0])
        for a, b in zip(deep[:3], shallow[:3]):
            if not np.array_equal(a[:depth], b):
                return None
        D = len(deep[0])
        starts = [np.concatenate([chain[3], np.full(D + 2 - len(chain[3]), chain[3][-1])]) for chain in (mine, theirs)]
        local = np.zeros((len(mine[4]) + len(theirs[4]), 3))
        renumber = [np.empty(len(chain[4]), dtype=np.int64) for chain in (mine, theirs)]
        start = np.zeros(D + 2, dtype=np.int64)
        u = 0
        for k in range(D + 1):
            for c, chain in enumerate((mine, theirs)):
                for slot in range(starts[c][k], starts[c][k + 1]):
                    local[u] = chain[4][slot]
                    renumber[c][slot] = u
                    u += 1
            start[k + 1] = u
        return (
            deep[0].copy(),
            deep[1].copy(),
            deep[2].copy(),
            start,
            local,
            np.ascontiguousarray(renumber[0][mine[5]]),
            np.ascontiguousarray(renumber[1][theirs[5]]),
        )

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
        """Walk the chain with the rotation kept as its three world-frame columns, each an
        ``(N, 3)`` array. The folded placements are mostly signed permutations (URDF joints
        sit at right angles), so each column of ``R_parent @ R_M`` is usually one parent
        column times +-1: the terms with zero coefficients are skipped (precomputed in
        ``_plan``), which is exact and saves most of the arithmetic.
        """
        q = np.asarray(q, dtype=float)
        batch_shape = q.shape[:-1]
        q = q.reshape(-1, q.shape[-1])
        N = q.shape[0]
        depth = self._depth
        out = np.empty((N, len(self._unique), 3))
        origins = np.empty((N, depth, 3)) if with_joints else np.empty((0,))
        axes = np.empty((N, depth, 3)) if with_joints else np.empty((0,))
        if depth:
            sin, cos = sincos(q[:, :depth])  # the kernels' sines and cosines, to the bit
        # World frame of the base: columns of the identity, origin 0 (as constants).
        columns: list[np.ndarray] = list(_BASE_COLUMNS)
        p: np.ndarray = _BASE_ORIGIN
        for k in range(depth + 1):
            for slot, terms in self._point_terms[k]:
                out[:, slot] = _combine(p, columns, terms)
            if k == depth:
                break
            rotation_terms, translation_terms = self._joint_terms[k]
            p = _combine(p, columns, translation_terms)
            a = [_combine(None, columns, terms) for terms in rotation_terms]
            if with_joints:
                origins[:, k] = p
                axes[:, k] = a[2]
            if self._prismatic[k]:
                p = p + a[2] * q[:, k : k + 1]
                columns = a
            else:
                c = cos[:, k : k + 1]
                s = sin[:, k : k + 1]
                columns = [a[0] * c + a[1] * s, a[1] * c - a[0] * s, a[2]]
        points = out[:, self._unique_index] if len(self._unique) != self.n_points else out
        points = points.reshape(*batch_shape, self.n_points, 3)
        if not with_joints:
            return points, origins, axes
        return points, origins.reshape(*batch_shape, depth, 3), axes.reshape(*batch_shape, depth, 3)


_BASE_COLUMNS = tuple(np.eye(3))  # the world frame's axes, constants of the chain walk
_BASE_ORIGIN = np.zeros(3)
for _constant in (*_BASE_COLUMNS, _BASE_ORIGIN):
    _constant.setflags(write=False)


def _terms(matrix: np.ndarray) -> list[tuple[tuple[float, int], ...]]:
    """For each column j of a constant 3x3 matrix, the non-zero (coefficient, row) pairs:
    column j of ``R @ matrix`` is ``sum coefficient * R[:, row]``.
    """
    return [tuple((float(matrix[i, j]), i) for i in range(3) if abs(matrix[i, j]) > _ZERO) for j in range(3)]


def _combine(origin: np.ndarray | None, columns: list[np.ndarray], terms: tuple[tuple[float, int], ...]) -> np.ndarray:
    """``origin + sum coefficient * columns[row]`` over ``terms`` (origin may be None)."""
    result = origin
    for coefficient, row in terms:
        term = columns[row] if coefficient == 1.0 else (-columns[row] if coefficient == -1.0 else coefficient * columns[row])
        result = term if result is None else result + term
    if result is None:
        return np.zeros(3) if origin is None else origin
    return result
