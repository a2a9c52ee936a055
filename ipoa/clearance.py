"""Clearance: signed distances between the arm's capsules and the scene.

The clearance of a pair is the exact distance between the two bodies, negative when they
overlap (then it is minus the penetration depth for the closed forms). For a capsule and an
obstacle the scene's ``margin`` (the paper's rod radius) is subtracted as well, which is the
paper's "expansion radius": a rod collides with a sphere when the distance from the sphere's
centre to the rod's axis is below ``sphere radius + capsule radius + margin``.

Two paths compute the same numbers:

- :meth:`ClearanceModel.compute` is batched over any number of configurations with closed
  forms in numpy (capsule-sphere, capsule-capsule, capsule-floor) and is what the optimiser
  uses;
- :meth:`ClearanceModel.compute_reference` places Coal shapes by Pinocchio forward kinematics
  and asks Coal, one configuration at a time. It is the exact reference; tests hold the
  closed forms to it at 1e-9, and boxes and cylinders are computed with Coal in both.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from .arm import Arm
from .obstacles import Box, Cylinder, Floor, Obstacle, Sphere

__all__ = [
    "ClearancePair",
    "ClearanceModel",
    "compute_segment_point_distances",
    "compute_segment_segment_distances",
    "capsule_to_coal",
]


@dataclass(frozen=True)
class ClearancePair:
    """A pair of bodies whose clearance is tracked.

    Attributes:
        body: Name of the arm capsule.
        other: Obstacle label, ``"floor"``, or the other capsule's name.
        kind: ``"obstacle"``, ``"floor"`` or ``"self"``.
    """

    body: str
    other: str
    kind: str

    def __str__(self) -> str:
        return f"{self.body}-{self.other}"


def compute_segment_point_distances(a: np.ndarray, b: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Distances from points to segments.

    Args:
        a: Segment starts, shape ``(..., C, 3)`` [m].
        b: Segment ends, same shape.
        p: Points, shape ``(O, 3)``.

    Returns:
        Distances of shape ``(..., C, O)`` [m]: ``|a + t (b - a) - p|`` with
        ``t = clamp(((p - a) . (b - a)) / |b - a|^2, 0, 1)``.
    """
    ab = b - a  # (..., C, 3)
    ap = p - a[..., None, :]  # (..., C, O, 3)
    ab2 = np.einsum("...k,...k->...", ab, ab)[..., None]  # (..., C, 1)
    dot = np.einsum("...ok,...k->...o", ap, ab)  # (..., C, O)
    t = np.clip(np.divide(dot, ab2, out=np.zeros_like(dot), where=ab2 > 0), 0.0, 1.0)
    diff = ap - t[..., None] * ab[..., None, :]
    return np.sqrt(np.einsum("...k,...k->...", diff, diff))


def compute_segment_segment_distances(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Distances between segments ``p1 -> q1`` and ``p2 -> q2`` (element-wise, broadcasting).

    The closed form of Ericson, *Real-Time Collision Detection*, 5.1.9: minimise
    ``|p1 + s d1 - p2 - t d2|`` over ``s, t`` in [0, 1], clamping ``s`` and recomputing ``t``
    (and back) at the borders; degenerate (point) segments handled.

    Returns:
        Distances of the broadcast shape without the last axis [m].
    """
    d1 = q1 - p1
    d2 = q2 - p2
    r = p1 - p2
    a = np.einsum("...k,...k->...", d1, d1)
    e = np.einsum("...k,...k->...", d2, d2)
    f = np.einsum("...k,...k->...", d2, r)
    c = np.einsum("...k,...k->...", d1, r)
    b = np.einsum("...k,...k->...", d1, d2)
    eps = 1e-18
    denom = a * e - b * b
    # General case: s from the unclamped solution, clamped to [0, 1] (0 when parallel).
    s = np.where(denom > eps * np.maximum(a * e, eps), np.clip((b * f - c * e) / np.where(denom > 0, denom, 1.0), 0.0, 1.0), 0.0)
    safe_e = np.where(e > eps, e, 1.0)
    safe_a = np.where(a > eps, a, 1.0)
    t = (b * s + f) / safe_e
    # t outside [0, 1]: clamp it and recompute s.
    s = np.where(t < 0.0, np.clip(-c / safe_a, 0.0, 1.0), np.where(t > 1.0, np.clip((b - c) / safe_a, 0.0, 1.0), s))
    t = np.clip(t, 0.0, 1.0)
    # Degenerate segments.
    point1 = a <= eps
    point2 = e <= eps
    s = np.where(point1, 0.0, s)
    t = np.where(point1 & ~point2, np.clip(f / safe_e, 0.0, 1.0), t)
    s = np.where(point2 & ~point1, np.clip(-c / safe_a, 0.0, 1.0), s)
    t = np.where(point2, 0.0, t)
    diff = r + s[..., None] * d1 - t[..., None] * d2
    return np.sqrt(np.einsum("...k,...k->...", diff, diff))


def capsule_to_coal(a: np.ndarray, b: np.ndarray, radius: float) -> tuple[coal.Capsule, coal.Transform3s]:
    """A Coal capsule (axis along its local z) spanning world points ``a`` -> ``b``."""
    from .kinematics import rotation_taking_z_to

    axis = np.asarray(b, dtype=float) - np.asarray(a, dtype=float)
    length = float(np.linalg.norm(axis))
    rotation = rotation_taking_z_to(axis) if length > 0 else np.eye(3)
    return coal.Capsule(radius, length), coal.Transform3s(rotation, (np.asarray(a) + np.asarray(b)) / 2)


class ClearanceModel:
    """All clearances the planner tracks, for an arm in a scene.

    Args:
        arm: The arm (its capsules and self-collision pairs).
        obstacles: Spheres, boxes and cylinders.
        margin: Extra distance kept from every obstacle and the floor [m] (the paper's rod
            radius, the scene's ``rod_radius``).
        floor: A floor to keep clear of, or None. Capsules on links that the first joint
            does not move (the base) are not checked against it.

    The pairs, in order (``self.pairs``): every capsule with every obstacle
    (capsule-major), then every moving capsule with the floor, then the arm's
    self-collision pairs.
    """

    def __init__(self, arm: Arm, obstacles: Sequence[Obstacle], margin: float = 0.0, floor: Floor | None = None) -> None:
        self.arm = arm
        self.obstacles = tuple(obstacles)
        self.margin = float(margin)
        self.floor = floor
        capsules = arm.capsules
        self.radii = np.array([c.radius for c in capsules])
        labels = [o.label(i) for i, o in enumerate(self.obstacles)]
        pairs = [ClearancePair(c.name, label, "obstacle") for c in capsules for label in labels]
        self._sphere_idx = np.array([i for i, o in enumerate(self.obstacles) if isinstance(o, Sphere)], dtype=int)
        self._coal_idx = np.array([i for i, o in enumerate(self.obstacles) if not isinstance(o, Sphere)], dtype=int)
        self._sphere_centers = np.array([self.obstacles[i].center for i in self._sphere_idx]).reshape(-1, 3)
        self._sphere_radii = np.array([self.obstacles[i].radius for i in self._sphere_idx])
        self._coal_shapes = [(self.obstacles[i].to_coal(), self.obstacles[i].transform) for i in self._coal_idx]
        self._floor_capsules = np.array([], dtype=int)
        if floor is not None:
            moving = _capsules_moved_by_first_joint(arm)
            self._floor_capsules = np.flatnonzero(moving)
            pairs += [ClearancePair(capsules[i].name, "floor", "floor") for i in self._floor_capsules]
        self._self_pairs = np.array(arm.self_collision_pairs, dtype=int).reshape(-1, 2)
        pairs += [ClearancePair(capsules[i].name, capsules[j].name, "self") for i, j in self._self_pairs]
        self.pairs: tuple[ClearancePair, ...] = tuple(pairs)
        self.n_obstacle_pairs = len(capsules) * len(self.obstacles)
        # For each pair, the capsule(s) it involves (-1: not a capsule).
        body = [c for c in range(len(capsules)) for _ in self.obstacles] + list(self._floor_capsules) + list(self._self_pairs[:, 0])
        other = [-1] * (self.n_obstacle_pairs + len(self._floor_capsules)) + list(self._self_pairs[:, 1])
        self.pair_capsules = np.array([body, other], dtype=int).T.reshape(-1, 2)
        # Pairs whose distance comes from Coal's iterative solver rather than a closed form.
        coal_obstacles = np.zeros(len(self.obstacles), dtype=bool)
        coal_obstacles[self._coal_idx] = True
        self.pair_uses_coal = np.concatenate(
            [np.tile(coal_obstacles, len(capsules)), np.zeros(len(self._floor_capsules) + len(self._self_pairs), dtype=bool)]
        )

    @property
    def n_pairs(self) -> int:
        """Number of tracked pairs."""
        return len(self.pairs)

    def compute(self, segments: np.ndarray) -> np.ndarray:
        """Clearances for a batch of capsule placements.

        Args:
            segments: Capsule axes in the world, shape ``(..., n_capsules, 2, 3)`` [m], as
                :meth:`Arm.compute_body_points` gives them.

        Returns:
            Clearances of shape ``(..., n_pairs)`` [m], in the order of ``self.pairs``.
        """
        batch = segments.shape[:-3]
        C = segments.shape[-3]
        O = len(self.obstacles)
        a = segments[..., 0, :]
        b = segments[..., 1, :]
        parts = []
        if O:
            obstacle = np.empty(batch + (C, O))
            if self._sphere_idx.size:
                d = compute_segment_point_distances(a, b, self._sphere_centers)
                obstacle[..., self._sphere_idx] = d - self._sphere_radii - self.radii[:, None] - self.margin
            if self._coal_idx.size:
                obstacle[..., self._coal_idx] = self._compute_coal(a, b)
            parts.append(obstacle.reshape(batch + (C * O,)))
        if self._floor_capsules.size:
            z = np.minimum(a[..., self._floor_capsules, 2], b[..., self._floor_capsules, 2])
            parts.append(z - self.floor.height - self.radii[self._floor_capsules] - self.margin)
        if self._self_pairs.size:
            i, j = self._self_pairs[:, 0], self._self_pairs[:, 1]
            d = compute_segment_segment_distances(a[..., i, :], b[..., i, :], a[..., j, :], b[..., j, :])
            parts.append(d - self.radii[i] - self.radii[j])
        if not parts:
            return np.empty(batch + (0,))
        return np.concatenate(parts, axis=-1)

    def _compute_coal(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Capsule-box and capsule-cylinder clearances by Coal, shape ``(..., C, n_coal)``."""
        flat_a = a.reshape(-1, a.shape[-2], 3)
        flat_b = b.reshape(-1, b.shape[-2], 3)
        out = np.empty(flat_a.shape[:2] + (len(self._coal_shapes),))
        request = coal.DistanceRequest()
        result = coal.DistanceResult()
        for n in range(flat_a.shape[0]):
            for c in range(flat_a.shape[1]):
                capsule, pose = capsule_to_coal(flat_a[n, c], flat_b[n, c], self.radii[c] + self.margin)
                for k, (shape, transform) in enumerate(self._coal_shapes):
                    result.clear()
                    out[n, c, k] = coal.distance(capsule, pose, shape, transform, request, result)
        return out.reshape(a.shape[:-1] + (len(self._coal_shapes),))

    def compute_reference(self, q: np.ndarray) -> np.ndarray:
        """Clearances at one configuration, the straightforward way: Pinocchio forward
        kinematics places Coal capsules, Coal computes every distance.

        Args:
            q: Joint values, shape ``(dof,)``.

        Returns:
            Clearances of shape ``(n_pairs,)`` [m], in the order of ``self.pairs``.
        """
        arm = self.arm
        model = arm.model
        data = model.createData()
        pin.framesForwardKinematics(model, data, arm.to_pinocchio(q))
        placed = []
        for capsule in arm.capsules:
            pose = data.oMf[model.getFrameId(capsule.frame)]
            placed.append((pose.act(capsule.a), pose.act(capsule.b), capsule.radius))
        request = coal.DistanceRequest()
        result = coal.DistanceResult()

        def distance(shape1, pose1, shape2, pose2) -> float:
            result.clear()
            return coal.distance(shape1, pose1, shape2, pose2, request, result)

        out = []
        for a, b, r in placed:
            capsule, pose = capsule_to_coal(a, b, r + self.margin)
            for obstacle in self.obstacles:
                out.append(distance(capsule, pose, obstacle.to_coal(), obstacle.transform))
        if self.floor is not None:
            for i in self._floor_capsules:
                a, b, r = placed[i]
                capsule, pose = capsule_to_coal(a, b, r + self.margin)
                out.append(distance(capsule, pose, self.floor.to_coal(), self.floor.transform))
        for i, j in self._self_pairs:
            c1, p1 = capsule_to_coal(*placed[i])
            c2, p2 = capsule_to_coal(*placed[j])
            out.append(distance(c1, p1, c2, p2))
        return np.array(out)


def _capsules_moved_by_first_joint(arm: Arm) -> np.ndarray:
    """Mask of capsules on links that move with the chain (not fixed to the base)."""
    model = arm.model
    return np.array([model.frames[model.getFrameId(c.frame)].parentJoint > 0 for c in arm.capsules], dtype=bool)
