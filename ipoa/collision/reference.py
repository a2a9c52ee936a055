"""The Coal reference checks on the URDF's own collision geometry, independent of the capsules:
the mesh validity check of a configuration and of a joint-space path (:class:`MeshChecker`, as
a sampling-based peer planner would set it up), and the smallest mesh clearance over samples
(:func:`compute_mesh_clearance`, for ``ipoa verify``).

The floor is checked as a box 100 m x 100 m x 50 m whose top face is at the floor's height
(:func:`floor_box`): the same distance as Coal's half-space for anything within 50 m of the
base, and some 50x faster against meshes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from ..errors import IpoaError
from ..model.arm import Arm
from ..model.obstacles import Floor, Obstacle
from .exact import capsule_link, geometry_link

__all__ = ["DENSE_STEP", "FLOOR_DEPTH", "FLOOR_HALF_EXTENT", "MeshChecker", "PairInfo", "compute_mesh_clearance", "densify", "floor_box"]


DENSE_STEP = 0.002
"""Largest joint change between two samples of the dense check [rad]."""


FLOOR_HALF_EXTENT = 50.0  # [m] half the side of the box that stands for the floor


FLOOR_DEPTH = 50.0  # [m]


def floor_box(floor: Floor) -> tuple[coal.Box, coal.Transform3s]:
    """The box that stands for the floor ``z <= floor.height`` in the reference checks: 100 m
    x 100 m x 50 m, its top face at the floor's height (see the module docstring).
    """
    box = coal.Box(2 * FLOOR_HALF_EXTENT, 2 * FLOOR_HALF_EXTENT, FLOOR_DEPTH)
    return box, coal.Transform3s(np.eye(3), np.array([0.0, 0.0, floor.height - FLOOR_DEPTH / 2]))


@dataclass(frozen=True)
class PairInfo:
    """One checked pair of the mesh check: two geometry names and the kind of pair."""

    first: str
    second: str
    kind: str  # "obstacle", "floor" or "self"


class MeshChecker:
    """Collision check of an arm's URDF collision geometry for a problem's scene.

    See the module docstring for exactly what is checked. One instance holds a Pinocchio
    geometry model (the arm's collision model plus the obstacles and the floor, fixed to the
    world) with the checked pairs, and the data to evaluate it; it is not thread-safe.

    Args:
        arm: The arm (its ``collision_model`` and ``self_collision_pairs``).
        obstacles: Obstacles in the world frame.
        floor: The floor, or None.
        margin: Security margin [m] for the obstacle and floor pairs (a problem's
            ``rod_radius``); a pair closer than this counts as a collision.

    Attributes:
        pairs: What each collision pair of the geometry model stands for.
        checks: Configurations checked so far.
    """

    def __init__(self, arm: Arm, obstacles: Sequence[Obstacle] = (), floor: Floor | None = None, margin: float = 0.0) -> None:
        if arm.collision_model is None or len(arm.collision_model.geometryObjects) == 0:
            raise IpoaError(f"arm {arm.name!r} has no collision geometry to check")
        self.arm = arm
        self.obstacles = tuple(obstacles)
        self.floor = floor
        self.margin = float(margin)
        self.model = arm.model
        self.data = arm.model.createData()
        # What the arm's objects are, read before the copy grows (adding objects reallocates
        # the vector that Python wrappers of its elements point into).
        arm_objects = [(obj.parentJoint, geometry_link(arm.model, obj)) for obj in arm.collision_model.geometryObjects]
        n_arm = len(arm_objects)
        geometry = arm.collision_model.copy()
        pairs: list[tuple[int, int, str]] = []
        for k, obstacle in enumerate(self.obstacles):
            transform = obstacle.transform
            placement = pin.SE3(np.array(transform.getRotation()), np.array(transform.getTranslation()))
            index = geometry.addGeometryObject(pin.GeometryObject(f"obstacle:{obstacle.label(k)}", 0, 0, placement, obstacle.to_coal()))
            pairs += [(g, index, "obstacle") for g in range(n_arm)]
        if floor is not None:
            box, pose = floor_box(floor)
            placement = pin.SE3(np.array(pose.getRotation()), np.array(pose.getTranslation()))
            index = geometry.addGeometryObject(pin.GeometryObject("floor", 0, 0, placement, box))
            pairs += [(g, index, "floor") for g in range(n_arm) if arm_objects[g][0] > 0]
        by_link: dict[str, list[int]] = {}
        for g, (_, link) in enumerate(arm_objects):
            by_link.setdefault(link, []).append(g)
        self.self_link_pairs: tuple[tuple[str, str], ...] = tuple((capsule_link(arm, i), capsule_link(arm, j)) for i, j in arm.self_collision_pairs)
        for link_i, link_j in self.self_link_pairs:
            pairs += [(gi, gj, "self") for gi in by_link.get(link_i, ()) for gj in by_link.get(link_j, ())]
        for first, second, _ in pairs:
            geometry.addCollisionPair(pin.CollisionPair(first, second))
        self.geometry_model = geometry
        self.geometry_data = geometry.createData()
        for k, (_, _, kind) in enumerate(pairs):
            self.geometry_data.collisionRequests[k].security_margin = self.margin if kind != "self" else 0.0
        names = [obj.name for obj in geometry.geometryObjects]
        self.pairs: tuple[PairInfo, ...] = tuple(PairInfo(names[a], names[b], kind) for a, b, kind in pairs)
        self.checks = 0
        self._direct_q = arm.model.nq == arm.dof

    @classmethod
    def from_problem(cls, problem: Any) -> MeshChecker:
        """The check for a problem's arm, obstacles, floor and ``rod_radius`` (as margin)."""
        return cls(problem.arm, problem.obstacles, problem.floor, problem.rod_radius)

    def describe(self) -> dict[str, Any]:
        """Counts of the checked pairs, by kind, and the self-collision link pairs."""
        counts = {kind: sum(p.kind == kind for p in self.pairs) for kind in ("obstacle", "floor", "self")}
        return {"pairs": counts, "self_collision_links": [list(p) for p in self.self_link_pairs], "security_margin_m": self.margin}

    def _pin_q(self, q: np.ndarray) -> np.ndarray:
        return np.asarray(q, dtype=float) if self._direct_q else self.arm.to_pinocchio(q)

    def collides(self, q: np.ndarray) -> bool:
        """Whether configuration ``q`` (one value per chain joint) is in collision."""
        self.checks += 1
        return bool(pin.computeCollisions(self.model, self.data, self.geometry_model, self.geometry_data, self._pin_q(q), True))

    def is_valid(self, q: np.ndarray) -> bool:
        """``not collides(q)``."""
        return not self.collides(q)

    def colliding_pairs(self, q: np.ndarray) -> list[PairInfo]:
        """Every checked pair in collision at ``q``."""
        self.checks += 1
        pin.computeCollisions(self.model, self.data, self.geometry_model, self.geometry_data, self._pin_q(q), False)
        return [p for p, r in zip(self.pairs, self.geometry_data.collisionResults) if r.isCollision()]

    def check_path(self, waypoints: np.ndarray, step: float = DENSE_STEP) -> dict[str, Any]:
        """Dense check of the joint-space polyline through ``waypoints``.

        Returns:
            ``{"collides", "samples", "colliding_samples", "colliding_rad", "first_at",
            "first_pair"}``: whether any sample collides, the number of samples, how many
            collide, the joint-space length [rad, max-joint norm] of the colliding stretch
            (``colliding_samples x`` the sample spacing), where along the path the first
            collision is (fraction of the samples) and its pairs (``"a|b"`` strings).
        """
        samples = densify(waypoints, step)
        hits = np.fromiter((self.collides(q) for q in samples), dtype=bool, count=len(samples))
        out: dict[str, Any] = {"collides": bool(hits.any()), "samples": int(len(samples)), "colliding_samples": int(hits.sum())}
        if hits.any():
            spacing = np.abs(np.diff(samples, axis=0)).max(axis=1)
            k = int(np.argmax(hits))
            out["colliding_rad"] = float(spacing[hits[1:]].sum()) if len(spacing) else 0.0
            out["first_at"] = k / max(len(samples) - 1, 1)
            out["first_pair"] = [f"{p.first}|{p.second}" for p in self.colliding_pairs(samples[k])]
        else:
            out.update(colliding_rad=0.0, first_at=None, first_pair=[])
        return out


def densify(waypoints: np.ndarray, step: float = DENSE_STEP) -> np.ndarray:
    """Samples of the joint-space polyline through ``waypoints`` with no joint moving more than
    ``step`` [rad] between neighbours; every waypoint is a sample. Shape ``(N, dof)``.
    """
    waypoints = np.asarray(waypoints, dtype=float)
    if len(waypoints) < 2:
        return waypoints.copy()
    parts = [waypoints[:1]]
    for a, b in zip(waypoints[:-1], waypoints[1:]):
        n = max(int(math.ceil(float(np.max(np.abs(b - a))) / step - 1e-9)), 1)
        s = np.arange(1, n + 1)[:, None] / n
        parts.append(a + s * (b - a))
    return np.concatenate(parts)


def compute_mesh_clearance(arm: Arm, obstacles: Sequence[Obstacle], floor: Floor | None, margin: float, q_samples: np.ndarray) -> float:
    """Smallest distance between the URDF's collision geometry and the obstacles (and the
    floor) over the samples [m], by Pinocchio placement and Coal distance, less ``margin``
    (a scene's ``rod_radius``, as for the capsules). ``nan`` if the arm has no collision
    geometry or there is nothing to collide with.

    Args:
        arm: The arm (its ``collision_model``).
        obstacles: Obstacles in the world frame.
        floor: The floor, or None (checked against the geometry on moving joints).
        margin: Subtracted from every distance [m].
        q_samples: Configurations, shape ``(N, dof)`` [rad].
    """
    geometry = arm.collision_model
    if geometry is None or len(geometry.geometryObjects) == 0 or (not obstacles and floor is None):
        return math.nan
    model, data = arm.model, arm.model.createData()
    gdata = geometry.createData()
    others = [(o.to_coal(), o.transform) for o in obstacles]
    ground = floor_box(floor) if floor is not None else None
    request, result = coal.DistanceRequest(), coal.DistanceResult()
    worst = math.inf
    for q in q_samples:
        pin.updateGeometryPlacements(model, data, geometry, gdata, arm.to_pinocchio(q))
        for g, obj in enumerate(geometry.geometryObjects):
            pose = coal.Transform3s(gdata.oMg[g].rotation, gdata.oMg[g].translation)
            targets = others + [ground] if ground is not None and obj.parentJoint > 0 else others
            for shape, transform in targets:
                result.clear()
                worst = min(worst, coal.distance(obj.geometry, pose, shape, transform, request, result) - margin)
    return worst
