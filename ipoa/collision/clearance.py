"""Clearance: signed distances between the arm's capsules and the scene.

The clearance of a pair is the exact distance between the two bodies, negative when they
overlap (then it is minus the penetration depth for the closed forms). For a capsule and an
obstacle the scene's ``margin`` (the paper's rod radius) is subtracted as well, which is the
paper's "expansion radius": a rod collides with a sphere when the distance from the sphere's
centre to the rod's axis is below ``sphere radius + capsule radius + margin``.

Two paths compute the same numbers:

- :meth:`ClearanceModel.compute` is batched over any number of configurations in numpy and
  is what the optimiser uses: closed forms for capsule-sphere, -capsule, -floor and -box
  (:func:`compute_segment_box_distances`), and for capsule-cylinder closed forms where they
  exist plus a safeguarded Newton iteration with a convexity certificate near the rims
  (:func:`compute_segment_cylinder_distances`, within 1e-13 m of the exact value);
- :meth:`ClearanceModel.compute_reference` places Coal shapes by Pinocchio forward kinematics
  and asks Coal, one configuration at a time. It is the reference; tests hold ``compute`` to
  it at 1e-9 wherever the bodies are apart.

When a capsule overlaps a box or a cylinder the two paths differ in magnitude but not in
sign: ``compute`` gives minus the depth of the axis' deepest point (plus the radii), Coal its
EPA penetration depth.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import coal
import numpy as np
import pinocchio as pin

from ..errors import InvalidInputError
from ..kernels.distances import (
    compute_paired_segment_box_distances,
    compute_paired_segment_cylinder_distances,
    compute_segment_box_distances,
    compute_segment_cylinder_distances,
    compute_segment_point_distances,
    compute_segment_segment_distances,
)
from ..kernels.rotations import rotation_taking_z_to
from ..model.arm import Arm
from ..model.kinematics import find_frame_id
from ..model.obstacles import Box, Cylinder, Floor, Obstacle
from .reach import capsules_changing_height, compute_reach

__all__ = ["ClearancePair", "ClearanceModel", "capsule_to_coal"]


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


_SQUARE_SLACK = 1e-13  # relative error allowance of squared distances computed by expansion (~450 ulps)
_POINT_SLACK = 1e-12  # [m] rounding allowance of a point-box or point-cylinder distance, for coordinates of order 1 m
_CULL_ABOVE = 6  # obstacles (or self-collision pairs) beyond which compute() culls
_DENSE_FRACTION = 0.5  # above this fraction of near elements, compute() computes every self pair
_REFERENCE_GJK_TOLERANCE = 1e-10
"""GJK tolerance of :meth:`ClearanceModel.compute_reference` (relative, Coal's default criterion)."""


def _capsule_pose(a: np.ndarray, b: np.ndarray) -> coal.Transform3s:
    """Pose of a Coal capsule (axis along its local z) spanning world points ``a`` -> ``b``."""
    axis = b - a
    rotation = rotation_taking_z_to(axis) if axis.any() else np.eye(3)
    return coal.Transform3s(rotation, 0.5 * (a + b))


def capsule_to_coal(a: np.ndarray, b: np.ndarray, radius: float) -> tuple[coal.Capsule, coal.Transform3s]:
    """A Coal capsule (axis along its local z) spanning world points ``a`` -> ``b``."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return coal.Capsule(radius, float(np.linalg.norm(b - a))), _capsule_pose(a, b)


class ClearanceModel:
    """All clearances the planner tracks, for an arm in a scene.

    Args:
        arm: The arm (its capsules and self-collision pairs).
        obstacles: Spheres, boxes and cylinders.
        margin: Extra distance kept from every obstacle and the floor [m] (the paper's rod
            radius, the scene's ``rod_radius``).
        floor: A floor to keep clear of, or None. Capsules whose height cannot change (on
            the base, or moved only by a first joint about a vertical axis) are not checked
            against it.
        cull_unreachable: Leave obstacles out of the arm's reach untracked (below); False
            tracks every obstacle.

    The pairs, in order (``self.pairs``): every capsule with every obstacle within the arm's
    reach (capsule-major), then every moving capsule with the floor, then the arm's
    self-collision pairs. Obstacles the arm cannot reach in any configuration (farther from
    its base than the chain is long, see :func:`compute_reach`) are not tracked: they are in
    ``self.unreachable`` with the clearance bound that proves it, so a scene with hundreds
    of distant obstacles costs little more than one without them.
    """

    def __init__(
        self, arm: Arm, obstacles: Sequence[Obstacle], margin: float = 0.0, floor: Floor | None = None, cull_unreachable: bool = True
    ) -> None:
        self.arm = arm
        self.margin = float(margin)
        self.floor = floor
        capsules = arm.capsules
        self.radii = np.array([c.radius for c in capsules])
        self._inflated_radii = self.radii + self.margin
        all_obstacles = tuple(obstacles)
        reach = compute_reach(arm)
        tracked, labels, unreachable, untracked = [], [], [], []
        for i, obstacle in enumerate(all_obstacles):
            bound = float(np.linalg.norm(obstacle.center)) - obstacle.bounding_radius - reach - self.margin
            if bound > 0 and cull_unreachable:
                unreachable.append((obstacle.label(i), bound))
                untracked.append(obstacle)
            else:
                tracked.append(obstacle)
                labels.append(obstacle.label(i))
        self.obstacles = tuple(tracked)
        self.unreachable: tuple[tuple[str, float], ...] = tuple(unreachable)
        """Obstacles out of reach: (label, proven lower bound on their clearance [m])."""
        self.unreachable_obstacles: tuple[Obstacle, ...] = tuple(untracked)
        """The obstacles of ``unreachable``, in its order."""
        pairs = [ClearancePair(c.name, label, "obstacle") for c in capsules for label in labels]
        # Every obstacle lies inside a ball around its centre: the cheap lower bounds of
        # compute(..., exact_below=...) use it. Each obstacle's kind, orientation and sizes
        # (a sphere's radius; a box's half sizes; a cylinder's radius and half length), and
        # the same by kind for the closed forms.
        self._centers = np.array([o.center for o in self.obstacles], dtype=float).reshape(-1, 3)
        self._bounding = np.array([o.bounding_radius for o in self.obstacles])
        self._kinds = np.array([_kind(o) for o in self.obstacles], dtype=str)
        self._rotations = np.array([o.rotation for o in self.obstacles], dtype=float).reshape(-1, 3, 3)
        self._sizes = np.array([_sizes(o) for o in self.obstacles], dtype=float).reshape(-1, 3)
        self._sphere_idx, self._box_idx, self._cylinder_idx = (np.flatnonzero(self._kinds == kind) for kind in ("sphere", "box", "cylinder"))
        self._sphere_centers = self._centers[self._sphere_idx]
        self._sphere_radii = self._sizes[self._sphere_idx, 0]
        self._box_centers = self._centers[self._box_idx]
        self._box_rotations = self._rotations[self._box_idx]
        self._box_half_sizes = self._sizes[self._box_idx]
        self._box_parameters = np.concatenate([self._box_centers, self._box_rotations.reshape(-1, 9), self._box_half_sizes], axis=1)
        self._cylinder_centers = self._centers[self._cylinder_idx]
        self._cylinder_rotations = self._rotations[self._cylinder_idx]
        self._cylinder_radii = self._sizes[self._cylinder_idx, 0]
        self._cylinder_half_lengths = self._sizes[self._cylinder_idx, 1]
        self._floor_capsules = np.array([], dtype=int)
        if floor is not None:
            moving = capsules_changing_height(arm)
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

    @property
    def n_pairs(self) -> int:
        """Number of tracked pairs."""
        return len(self.pairs)

    def compute(self, segments: np.ndarray, exact_below: float | np.ndarray | None = None) -> np.ndarray:
        """Clearances for a batch of capsule placements.

        Args:
            segments: Capsule axes in the world, shape ``(..., n_capsules, 2, 3)`` [m], as
                :meth:`Arm.compute_body_points` gives them.
            exact_below: If given [m]: a number, or an array broadcastable to the result's
                shape (one threshold per configuration and pair). Every value below its
                threshold stays exact, which is all a penalty that starts below it needs;
                a value whose cheap lower bound is at or above it may get that bound
                instead (itself at or above the threshold), so that far obstacles and
                self-collision pairs cost almost nothing. Self-collision pairs are decided
                for each configuration and pair against their own thresholds (unless most
                are near: then all are exact), boxes and cylinders (the costliest closed
                forms) for each configuration and capsule, spheres for the whole batch
                against the largest threshold. The bounds: for an obstacle, first its
                distance to the box around all capsule axes of the batch, then the distance
                between bounding balls (segment midpoint with half length plus radius,
                obstacle centre with its bounding radius), for a box or a cylinder raised to
                the distance from the segment's midpoint to the shape itself less the same
                half length and radius; for a self-collision pair, between the two
                capsules' balls.

        Returns:
            Clearances of shape ``(..., n_pairs)`` [m], in the order of ``self.pairs``.

        Raises:
            InvalidInputError: ``exact_below`` is NaN somewhere (nothing would be exact).
        """
        batch = segments.shape[:-3]
        C = segments.shape[-3]
        if segments.size == 0:
            return np.empty(batch + (self.n_pairs,))
        O = len(self.obstacles)
        a = segments[..., 0, :]
        b = segments[..., 1, :]
        # Culling pays for itself only beyond a handful of obstacles or pairs.
        cull_obstacles = exact_below is not None and O > _CULL_ABOVE
        cull_pairs = exact_below is not None and len(self._self_pairs) > _CULL_ABOVE
        thresholds = None  # per-element thresholds, when given as an array
        if cull_obstacles or cull_pairs:
            if np.ndim(exact_below):
                thresholds = np.broadcast_to(exact_below, batch + (self.n_pairs,))
                exact_below = float(thresholds.max())
            if math.isnan(exact_below):
                raise InvalidInputError("exact_below", exact_below, "must not be NaN")
            middle = 0.5 * (a + b)
            half = 0.5 * np.sqrt(((b - a) ** 2).sum(axis=-1))  # (..., C): half of each axis
            reach = half + self.radii
        parts = []
        if O:
            obstacle = np.empty(batch + (C, O))
            if not cull_obstacles:
                near = np.ones(O, dtype=bool)
            else:
                # Level 1, per obstacle: distance to the box around every capsule axis of the
                # batch (O(n_obstacles) work, so hundreds of far obstacles cost little).
                coordinates = np.ascontiguousarray(segments.reshape(-1, 3).T)  # fast reductions along rows
                lo, hi = coordinates.min(axis=1), coordinates.max(axis=1)
                outside = np.maximum(lo - self._centers, 0.0) + np.maximum(self._centers - hi, 0.0)
                coarse = np.sqrt((outside**2).sum(axis=-1)) - self._bounding - self.radii.max(initial=0.0) - self.margin
                near = coarse < exact_below
                obstacle[...] = coarse
                # Level 2, per configuration and capsule, for the obstacles level 1 kept.
                if near.any():
                    # |m - c|^2 = |m|^2 - 2 m.c + |c|^2 as one matmul (4x faster than the
                    # differences). Its rounding error is below a few ulps of |m|^2 + |c|^2,
                    # which _SQUARE_SLACK (relative) removes, so the bound stays a bound.
                    centers = self._centers[near]
                    lengths = (middle * middle).sum(axis=-1)[..., None] + (centers * centers).sum(axis=-1)
                    square = lengths - 2.0 * (middle @ centers.T)
                    gap = np.sqrt(np.maximum(square - _SQUARE_SLACK * lengths, 0.0)) - reach[..., None] - self._bounding[near] - self.margin
                    # Boxes and cylinders: the midpoint's own distance to the shape, far
                    # tighter than the balls for a shelf board or a long rod.
                    shaped = np.flatnonzero(self._kinds[near] != "sphere")
                    if shaped.size:
                        columns = np.flatnonzero(near)[shaped]
                        points = self._midpoint_distances(middle, columns)
                        # Only where the whole axis is outside the shape (see _midpoint_distances).
                        outside = np.where(points > half[..., None], points - reach[..., None] - self.margin, -np.inf)
                        gap[..., shaped] = np.maximum(gap[..., shaped], outside)
                    obstacle[..., near] = np.maximum(gap, coarse[near])
                    near[near] = (gap < exact_below).reshape(-1, int(near.sum())).any(axis=0)
            rc = self.radii[:, None] + self.margin
            for idx, kind in ((self._sphere_idx, "sphere"), (self._box_idx, "box"), (self._cylinder_idx, "cylinder")):
                keep = near[idx]
                if not keep.any():
                    continue
                cols = idx[keep]
                if kind == "sphere":
                    d = compute_segment_point_distances(a, b, self._sphere_centers[keep]) - self._sphere_radii[keep]
                elif cull_obstacles:
                    # Boxes and cylinders cost ~100 array operations each: exact only where needed.
                    below = exact_below if thresholds is None else thresholds[..., : C * O].reshape(batch + (C, O))[..., cols]
                    obstacle[..., cols] = self._near_clearances(kind, segments, obstacle[..., cols], keep, below)
                    continue
                elif kind == "box":
                    d = compute_segment_box_distances(a, b, self._box_centers[keep], self._box_rotations[keep], self._box_half_sizes[keep])
                else:
                    d = compute_segment_cylinder_distances(
                        a,
                        b,
                        self._cylinder_centers[keep],
                        self._cylinder_rotations[keep],
                        self._cylinder_radii[keep],
                        self._cylinder_half_lengths[keep],
                    )
                obstacle[..., cols] = d - rc
            parts.append(obstacle.reshape(batch + (C * O,)))
        if self._floor_capsules.size:
            z = np.minimum(a[..., self._floor_capsules, 2], b[..., self._floor_capsules, 2])
            parts.append(z - self.floor.height - self.radii[self._floor_capsules] - self.margin)
        if self._self_pairs.size:
            i, j = self._self_pairs[:, 0], self._self_pairs[:, 1]
            near = None
            if cull_pairs:
                gap = np.sqrt(((middle[..., i, :] - middle[..., j, :]) ** 2).sum(axis=-1)) - reach[..., i] - reach[..., j]
                near = gap < (exact_below if thresholds is None else thresholds[..., self.n_pairs - len(i) :])
                if np.count_nonzero(near) > _DENSE_FRACTION * near.size:
                    near = None  # gathering most elements costs more than computing them all
            if near is None:
                d = compute_segment_segment_distances(a[..., i, :], b[..., i, :], a[..., j, :], b[..., j, :]) - self.radii[i] - self.radii[j]
            else:
                # Exact only for the (configuration, pair) elements whose bound is near.
                d = gap
                n, k = np.nonzero(near.reshape(-1, len(i)))
                if len(n):
                    ends = segments.reshape(-1, C, 2, 3)
                    first, second = ends[n, i[k]], ends[n, j[k]]  # (M, 2, 3)
                    flat = d.reshape(-1, len(i))
                    flat[n, k] = (
                        compute_segment_segment_distances(first[:, 0], first[:, 1], second[:, 0], second[:, 1]) - self.radii[i[k]] - self.radii[j[k]]
                    )
            parts.append(d)
        if not parts:
            return np.empty(batch + (0,))
        return np.concatenate(parts, axis=-1)

    def _midpoint_distances(self, middle: np.ndarray, columns: np.ndarray) -> np.ndarray:
        """Lower bounds on the distances from the capsule axes' midpoints ``middle (..., C,
        3)`` to the boxes and cylinders at obstacle positions ``columns (k,)``, shape ``(...,
        C, k)`` [m], 0 inside a shape: the exact point distance in each shape's frame, less
        ``_POINT_SLACK`` for rounding (the kernels' ``_point_shape_distance``, term for
        term). Where it exceeds half an axis the whole axis is outside the shape; inside, a
        capsule's clearance is minus a depth that can exceed its half length, so
        :meth:`compute` bounds with it only outside.
        """
        R = self._rotations[columns]  # (k, 3, 3)
        u = middle[..., None, :] - self._centers[columns]  # (..., C, k, 3)
        local = [R[:, 0, i] * u[..., 0] + R[:, 1, i] * u[..., 1] + R[:, 2, i] * u[..., 2] for i in range(3)]
        sizes = self._sizes[columns]
        box = self._kinds[columns] == "box"
        radial = np.sqrt(local[0] * local[0] + local[1] * local[1])
        e0 = np.maximum(np.where(box, np.abs(local[0]), radial) - sizes[:, 0], 0.0)
        e1 = np.where(box, np.maximum(np.abs(local[1]) - sizes[:, 1], 0.0), 0.0)
        e2 = np.maximum(np.abs(local[2]) - np.where(box, sizes[:, 2], sizes[:, 1]), 0.0)
        return np.sqrt(e0 * e0 + e1 * e1 + e2 * e2) - _POINT_SLACK

    def _near_clearances(self, kind: str, segments: np.ndarray, bounds: np.ndarray, keep: np.ndarray, exact_below: float | np.ndarray) -> np.ndarray:
        """Clearances to the boxes or cylinders (``kind``) ``keep`` selects, exact for every
        (configuration, capsule, obstacle) whose lower bound in ``bounds`` (shape ``(..., C,
        k)``) is below ``exact_below`` (a number, or one per element); the others keep their
        bound.
        """
        C, k = bounds.shape[-2:]
        out = bounds.copy()
        flat = out.reshape(-1, C, k)
        n, c, j = np.nonzero(flat < (np.reshape(exact_below, (-1, C, k)) if np.ndim(exact_below) else exact_below))
        if len(n):
            ends = segments.reshape(-1, C, 2, 3)[n, c]  # (M, 2, 3)
            if kind == "box":
                box = self._box_parameters[np.flatnonzero(keep)[j]]  # (M, 15): centre, rotation, half sizes
                distance = compute_paired_segment_box_distances(ends[:, 0], ends[:, 1], box[:, :3], box[:, 3:12].reshape(-1, 3, 3), box[:, 12:])
            else:
                m = np.flatnonzero(keep)[j]
                cylinder = (self._cylinder_centers[m], self._cylinder_rotations[m], self._cylinder_radii[m], self._cylinder_half_lengths[m])
                distance = compute_paired_segment_cylinder_distances(ends[:, 0], ends[:, 1], *cylinder)
            flat[n, c, j] = distance - self._inflated_radii[c]
        return out

    @cached_property
    def _reference_shapes(self) -> tuple:
        """What compute_reference reuses: Pinocchio data, capsule frame ids, obstacle shapes
        and poses, and Coal capsules (with and without the margin).
        """
        arm, model = self.arm, self.arm.model
        return (
            model.createData(),
            [find_frame_id(model, c.frame) for c in arm.capsules],
            [(o.to_coal(), o.transform) for o in self.obstacles],
            [coal.Capsule(c.radius + self.margin, c.length) for c in arm.capsules],
            [coal.Capsule(c.radius, c.length) for c in arm.capsules],
        )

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
        data, frame_ids, shapes, inflated_shapes, bare_shapes = self._reference_shapes
        pin.framesForwardKinematics(model, data, arm.to_pinocchio(q))
        placed = []
        for capsule, frame_id in zip(arm.capsules, frame_ids):
            pose = data.oMf[frame_id]
            placed.append((pose.act(capsule.a), pose.act(capsule.b), capsule.radius))
        request = coal.DistanceRequest()
        # GJK's default tolerance (1e-6, relative) leaves capsule-cylinder distances up to
        # ~2.5e-6 m too large; 1e-10 brings them within ~3e-10 m (1e-12 and below make GJK
        # fail on some cylinders). Polytopes (boxes) are exact either way.
        request.gjk_tolerance = _REFERENCE_GJK_TOLERANCE
        result = coal.DistanceResult()

        def distance(shape1, pose1, shape2, pose2) -> float:
            result.clear()
            return coal.distance(shape1, pose1, shape2, pose2, request, result)

        poses = [_capsule_pose(a, b) for a, b, _ in placed]
        inflated = list(zip(inflated_shapes, poses))
        out = [distance(*inflated[i], shape, transform) for i in range(len(placed)) for shape, transform in shapes]
        if self.floor is not None:
            floor = (self.floor.to_coal(), self.floor.transform)
            out += [distance(*inflated[i], *floor) for i in self._floor_capsules]
        if self._self_pairs.size:
            bare = list(zip(bare_shapes, poses))
            out += [distance(*bare[i], *bare[j]) for i, j in self._self_pairs]
        return np.array(out)


def _kind(obstacle: Obstacle) -> str:
    """``"box"``, ``"cylinder"`` or ``"sphere"``."""
    return "box" if isinstance(obstacle, Box) else "cylinder" if isinstance(obstacle, Cylinder) else "sphere"


def _sizes(obstacle: Obstacle) -> tuple[float, float, float]:
    """A box's half sizes, a cylinder's radius and half length, a sphere's radius [m]."""
    if isinstance(obstacle, Box):
        return tuple(0.5 * np.asarray(obstacle.size, dtype=float))
    if isinstance(obstacle, Cylinder):
        return (obstacle.radius, 0.5 * obstacle.length, 0.0)
    return (obstacle.radius, 0.0, 0.0)
