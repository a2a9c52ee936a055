"""The exact level: distances of a URDF arm's own collision geometry, where capsules are too coarse.

A URDF arm has two levels of geometry. Its fitted capsules (:mod:`ipoa.capsule_fit`) enclose
every vertex of each link's collision geometry, so a capsule's clearance is a lower bound on
the clearance of the geometry inside it; the closed forms of :mod:`ipoa.clearance` compute
it fast, for whole populations. Where that bound is small (a grasp, a shelf, a box: the hand
within millimetres of an object), this module gives the distance of the link's collision
geometry itself, by GJK compiled (:mod:`ipoa.kernels.convex`, one numba call a batch) with
Coal where the shapes overlap and no cheap exact depth is known, or by Coal alone (the
reference, and the path without numba; ``ExactModel(backend=...)``):

- meshes as their convex hulls (``coal.Convex``, built once per arm): a hull encloses its
  mesh, so its distance is a lower bound on the mesh's (equal for convex meshes, such as the
  Panda's), and two convex bodies have a signed distance (negative: minus the penetration
  depth, by GJK/EPA) that changes no faster than the bodies move;
- primitives (boxes, spheres, capsules, cylinders, cones, ellipsoids) as themselves.

Which geometry belongs to which capsule: a geometry object belongs to the link of its
``parentFrame`` (the grouping of :func:`ipoa.capsule_fit.fit_link_capsules`), and a capsule
stands for the link it is named after (else the link of its frame). A capsule takes part in
the exact level only when its link has geometry and *every* vertex (and every ball of a
sphere or capsule primitive) of that geometry is inside the capsule, checked at
construction: the lower-bound argument above needs it. Capsules that fail the check (a
hand-made capsule file, the paper arm's bare rods, a tool added with ``add_capsules``) stand
for themselves, as a Coal capsule. So the paper arm (ipoa6), whose rods are its model, has no
exact level.

Pairs are those of a :class:`~ipoa.clearance.ClearanceModel`: each capsule's geometry with
each obstacle and with the floor (both less the scene's margin, the ``rod_radius``), and the
self-collision pairs (the SRDF's disabled pairs are not among them), each the smallest
distance over the two links' geometry objects.
"""

from __future__ import annotations

import importlib.util
import math
import os
import time
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import coal
import numpy as np
import pinocchio as pin

from ..errors import InvalidInputError
from ..kernels.distances import compute_segment_point_distances
from ..kernels.fitting import fibonacci_sphere
from ..model.arm import Arm
from ..model.capsule_fit import geometry_points
from ..model.kinematics import ChainKinematics, PointSpec, find_frame_id
from .clearance import ClearanceModel, capsule_to_coal

__all__ = [
    "ENCLOSURE_TOLERANCE",
    "EXACT_SLACK",
    "ExactContact",
    "ExactGeometry",
    "ExactModel",
    "capsule_link",
    "geometry_link",
]

ENCLOSURE_TOLERANCE = 1e-9
"""How far [m] a vertex may stick out of its capsule and still count as inside (rounding)."""
EXACT_SLACK = 1e-7
"""Rounding allowance [m] of the convex distances (GJK at a relative tolerance of 1e-10,
compiled or Coal's; Coal's EPA depths), subtracted by the certificate from every exact distance."""
_GJK_TOLERANCE = 1e-10
_BACKENDS = ("auto", "compiled", "coal")
_RINGS, _RING_POINTS, _CAP_POINTS = 16, 24, 120  # samples of a capsule's surface (ExactGeometry.looseness)


def geometry_link(model: pin.Model, obj: pin.GeometryObject) -> str:
    """Name of the link a geometry object belongs to (its ``parentFrame``, as capsule_fit does)."""
    frame_id = obj.parentFrame
    if 0 <= frame_id < model.nframes and model.frames[frame_id].parentJoint == obj.parentJoint:
        return model.frames[frame_id].name
    for frame in model.frames:
        if frame.parentJoint == obj.parentJoint and frame.type == pin.FrameType.BODY:
            return frame.name
    return model.names[obj.parentJoint]


def capsule_link(arm: Arm, index: int) -> str:
    """Name of the link a capsule stands for (its name if that is a link, else its frame)."""
    links = {f.name for f in arm.model.frames if f.type == pin.FrameType.BODY}
    capsule = arm.capsules[index]
    return capsule.name if capsule.name in links else capsule.frame


@dataclass(frozen=True)
class _Part:
    """One convex piece of a capsule's geometry, placed in the capsule's frame, with a ball
    (centre in the capsule frame, radius) that encloses it.
    """

    name: str
    shape: coal.CollisionGeometry
    rotation: np.ndarray  # (3, 3) part -> capsule frame
    translation: np.ndarray  # (3,)
    centre: np.ndarray  # (3,) [m]
    radius: float  # [m]


def _part(name: str, shape: coal.CollisionGeometry, rotation: np.ndarray, translation: np.ndarray, centres: np.ndarray, radii: np.ndarray) -> _Part:
    """A part whose enclosing ball is centred on the middle of its balls' bounding box;
    ``centres`` and ``radii`` are the balls of :func:`geometry_points`, in the capsule frame.
    """
    middle = 0.5 * (centres.min(axis=0) + centres.max(axis=0))
    radius = float((np.linalg.norm(centres - middle, axis=1) + radii).max()) + ENCLOSURE_TOLERANCE
    return _Part(name, shape, rotation, translation, middle, radius)


@dataclass(frozen=True)
class ExactContact:
    """The closest pair of geometry pieces of one clearance pair at one configuration.

    Attributes:
        distance: Their signed distance, less the scene's margin for obstacles and the
            floor [m] (negative: overlap).
        body: The link (capsule name) on the arm's side.
        part: Its geometry object (a URDF collision element) nearest the other body.
        other: The obstacle label, ``"floor"``, or the other link.
        other_part: The other link's geometry object (self-collision), else ``other``.
    """

    distance: float
    body: str
    part: str
    other: str
    other_part: str

    def describe(self) -> str:
        """``"panda_hand (panda_hand_0) and Can1 overlap by 2.3 mm"`` or ``"... are 4.0 mm apart"``."""
        first = self.body if self.part == self.body else f"{self.body} ({self.part})"
        second = self.other if self.other_part == self.other else f"{self.other} ({self.other_part})"
        if self.distance < 0:
            return f"{first} and {second} overlap by {-self.distance * 1000:.1f} mm"
        return f"{first} and {second} are {self.distance * 1000:.1f} mm apart"


def _convex(geometry: coal.CollisionGeometry) -> coal.CollisionGeometry:
    """A mesh's convex hull (Coal ``Convex``); any other shape as it is."""
    if isinstance(geometry, coal.BVHModelBase):
        if geometry.convex is None:
            geometry.buildConvexHull(True, "Qt")
        return geometry.convex
    return geometry


class ExactGeometry:
    """An arm's collision geometry, grouped by capsule, with batched frame placements.

    Built once per arm (:meth:`for_arm` caches it). Attributes, one entry per capsule:

    Attributes:
        covered: Whether the capsule's link geometry is inside it (then that geometry is
            the capsule's exact level); otherwise the capsule stands for itself.
        parts: The convex pieces of each capsule (its geometry objects, meshes as hulls;
            or the capsule itself when not covered), in the capsule frame.
        frame_joints: Each capsule frame's parent joint (1-based; 0 is the base): joints
            ``1..frame_joints[c]`` move capsule ``c``.
        rotation_lever: The largest distance of any point of the capsule's exact geometry
            from the capsule's axis [m] (at most the capsule's radius): how far a point
            moves per radian the link turns, beyond the axis' own motion.
    """

    def __init__(self, arm: Arm) -> None:
        model = arm.model
        n = len(arm.capsules)
        by_link: dict[str, list[pin.GeometryObject]] = {}
        if arm.collision_model is not None:
            for obj in arm.collision_model.geometryObjects:
                by_link.setdefault(geometry_link(model, obj), []).append(obj)
        covered, parts, levers = [], [], []
        frame_ids = [find_frame_id(model, c.frame) for c in arm.capsules]
        for c, capsule in enumerate(arm.capsules):
            objects = by_link.get(capsule_link(arm, c), []) if capsule.radius > 0 else []
            frame = model.frames[frame_ids[c]]
            pieces, inside, lever = [], bool(objects), 0.0
            for obj in objects:
                # geometry -> parent joint -> capsule frame (both placements on the same joint)
                if obj.parentJoint != frame.parentJoint:
                    inside = False
                    break
                to_frame = frame.placement.actInv(obj.placement)
                centres, radii = geometry_points(obj.geometry, obj.name)
                if len(centres) == 0:
                    continue
                local = centres @ to_frame.rotation.T + to_frame.translation
                axis = compute_segment_point_distances(capsule.a[None], capsule.b[None], local)[0] + radii
                if np.any(axis > capsule.radius + ENCLOSURE_TOLERANCE):
                    inside = False
                    break
                lever = max(lever, float(axis.max()))
                pieces.append(_part(obj.name, _convex(obj.geometry), np.array(to_frame.rotation), np.array(to_frame.translation), local, radii))
            if not inside or not pieces:
                shape, pose = capsule_to_coal(capsule.a, capsule.b, capsule.radius)
                ends = np.stack([capsule.a, capsule.b])
                pieces = [_part(capsule.name, shape, np.array(pose.getRotation()), np.array(pose.getTranslation()), ends, np.full(2, capsule.radius))]
                inside, lever = False, capsule.radius
            covered.append(inside)
            parts.append(tuple(pieces))
            levers.append(lever)
        self.covered = np.array(covered, dtype=bool)
        self.covered.setflags(write=False)
        self.parts: tuple[tuple[_Part, ...], ...] = tuple(parts)
        self.rotation_lever = np.array(levers)
        self.rotation_lever.setflags(write=False)
        self.frame_joints = np.array([model.frames[f].parentJoint for f in frame_ids], dtype=int)
        # Every part of every capsule in one list: its capsule, placement and enclosing ball.
        flat = [(c, part) for c, pieces in enumerate(self.parts) for part in pieces]
        self.part_capsule = np.array([c for c, _ in flat], dtype=int)
        self.part_rotation = np.array([part.rotation for _, part in flat]).reshape(-1, 3, 3)
        self.part_translation = np.array([part.translation for _, part in flat]).reshape(-1, 3)
        self.part_centre = np.array([part.centre for _, part in flat]).reshape(-1, 3)
        self.part_radius = np.array([part.radius for _, part in flat])
        self.part_shapes = [part.shape for _, part in flat]
        self.part_names = [part.name for _, part in flat]
        starts = np.cumsum([0] + [len(pieces) for pieces in self.parts])
        self.capsule_parts = tuple(np.arange(starts[c], starts[c + 1]) for c in range(n))
        # Batched placements of every capsule frame: its origin and the tips of its unit axes.
        tips = ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
        self._frame_specs = [[PointSpec(capsule.frame, p) for p in tips] for capsule in arm.capsules]
        self._kinematics = ChainKinematics(model, [spec for specs in self._frame_specs for spec in specs])
        self._arm = weakref.ref(arm)
        self._shared_chains: dict[tuple[int, ...], tuple | None] = {}
        self._n = n
        self._capsules = arm.capsules

    @cached_property
    def looseness(self) -> np.ndarray:
        """Per capsule, how far its surface can lie from its geometry [m]: the largest
        distance from a point of the capsule to the nearest part, over some 500 points of
        its surface plus their spacing (distance to a set is 1-Lipschitz). For a convex
        geometry inside the capsule, its signed distance to anything is at most the
        capsule's plus this (signed distances of convex sets drop by ``h`` when one is grown
        by a ball of radius ``h``); 0 for capsules that stand for themselves.
        """
        out = np.zeros(self._n)
        point = coal.Sphere(1e-9)
        request = coal.DistanceRequest()
        for c, capsule in enumerate(self._capsules):
            if not self.covered[c]:
                continue
            axis = capsule.b - capsule.a
            length = float(np.linalg.norm(axis))
            u = axis / length if length > 0 else np.array([0.0, 0.0, 1.0])
            e1 = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
            e1 /= np.linalg.norm(e1)
            e2 = np.cross(u, e1)
            r = capsule.radius
            phi = 2 * np.pi * np.arange(_RING_POINTS) / _RING_POINTS
            ring = r * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2)
            side = (capsule.a + np.linspace(0.0, 1.0, _RINGS)[:, None, None] * axis + ring[None]).reshape(-1, 3)
            directions = fibonacci_sphere(_CAP_POINTS)
            caps = np.concatenate([capsule.a + r * directions[directions @ u <= 0], capsule.b + r * directions[directions @ u >= 0]])
            spacing = max(math.hypot(0.5 * length / (_RINGS - 1), r * math.pi / _RING_POINTS), r * math.sqrt(4 * math.pi / _CAP_POINTS))
            poses = [coal.Transform3s(part.rotation, part.translation) for part in self.parts[c]]
            farthest = 0.0
            for x in np.concatenate([side, caps]):
                at = coal.Transform3s(np.eye(3), x)
                farthest = max(
                    farthest,
                    min(coal.distance(part.shape, pose, point, at, request, coal.DistanceResult()) for part, pose in zip(self.parts[c], poses)),
                )
            out[c] = farthest + spacing
        out.setflags(write=False)
        return out

    @cached_property
    def kernel_parts(self) -> tuple[tuple, tuple, tuple]:
        """The parts packed for :func:`ipoa.kernels.convex.compute_closest`, once per arm:
        the capsule frames' chain walk (:meth:`ChainKinematics.packed`), the parts'
        ``(capsule, rotation, translation, centre, radius)`` and their shape tables
        (:func:`_shape_tables`).
        """
        parts = (
            _i64(self.part_capsule),
            _f64(self.part_rotation, (-1, 3, 3)),
            _f64(self.part_translation, (-1, 3)),
            _f64(self.part_centre, (-1, 3)),
            _f64(self.part_radius, -1),
        )
        return self._kinematics.packed(), parts, _shape_tables(self.part_shapes)

    def shared_chain(self, capsules: tuple[int, ...]) -> tuple | None:
        """One chain walk for the arm's body points and the frames of ``capsules``
        (:meth:`ChainKinematics.packed_with`), made once per arm and set of capsules; None
        if the two chains cannot share it.
        """
        if capsules not in self._shared_chains:
            arm = self._arm()
            frames_of = ChainKinematics(arm.model, [spec for c in capsules for spec in self._frame_specs[c]])
            self._shared_chains[capsules] = arm.kinematics.packed_with(frames_of)
        return self._shared_chains[capsules]

    @property
    def any_covered(self) -> bool:
        """Whether any capsule has an exact level (False for the paper arm)."""
        return bool(self.covered.any())

    @classmethod
    def for_arm(cls, arm: Arm) -> ExactGeometry:
        """The arm's exact geometry, built on first use and kept as long as the arm lives."""
        key = id(arm)
        entry = _CACHE.get(key)
        if entry is not None and entry[0]() is arm:
            return entry[1]
        geometry = cls(arm)
        _CACHE[key] = (weakref.ref(arm, lambda _, key=key, cache=_CACHE: cache.pop(key, None)), geometry)
        return geometry

    def frame_placements(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World placements of every capsule frame for configurations ``q (M, dof)``:
        rotations ``(M, C, 3, 3)`` and origins ``(M, C, 3)`` [m].
        """
        points = self._kinematics.compute_points(q).reshape(len(q), self._n, 4, 3)
        origin = points[:, :, 0]
        rotation = np.stack([points[:, :, 1] - origin, points[:, :, 2] - origin, points[:, :, 3] - origin], axis=-1)
        return rotation, origin

    def part_placements(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World placements of every part for configurations ``q (M, dof)``: rotations
        ``(M, n_parts, 3, 3)``, translations ``(M, n_parts, 3)`` and the centres of their
        enclosing balls ``(M, n_parts, 3)`` [m].
        """
        R, t = self.frame_placements(q)
        Rc, tc = R[:, self.part_capsule], t[:, self.part_capsule]
        rotation = np.einsum("mpij,pjk->mpik", Rc, self.part_rotation)
        translation = np.einsum("mpij,pj->mpi", Rc, self.part_translation) + tc
        centre = np.einsum("mpij,pj->mpi", Rc, self.part_centre) + tc
        return rotation, translation, centre


_CACHE: dict[int, tuple[weakref.ref, ExactGeometry]] = {}


class ExactModel:
    """Exact clearances of a clearance model's pairs, for chosen (configuration, pair) elements.

    Args:
        model: The clearance model whose pairs (and margin, obstacles, floor) to use.
        geometry: The arm's :class:`ExactGeometry` (default: the cached one).
        backend: ``"compiled"``: GJK in one numba call per batch
            (:func:`ipoa.kernels.convex.compute_closest`), with Coal for the elements whose
            cores overlap where no cheap exact depth is known; ``"coal"``: Coal for every
            element (the reference); ``"auto"`` (default): compiled when numba imports and
            ``IPOA_FITNESS_BACKEND`` is not ``numpy``.

    Attributes:
        backend: The back-end in use, ``"compiled"`` or ``"coal"``.
        covered_pairs: Mask over ``model.pairs``: pairs with at least one covered capsule
            (the others are exactly their capsule clearance already).
        pair_margin: Per pair, what is subtracted from its geometry's signed distance [m]:
            the scene's margin for obstacles and the floor, 0 for self pairs.
        elements: How many (configuration, pair) elements were computed so far.
        seconds: Time spent computing them [s].
    """

    def __init__(self, model: ClearanceModel, geometry: ExactGeometry | None = None, backend: str = "auto") -> None:
        if backend not in _BACKENDS:
            raise InvalidInputError("backend", backend, f"expected one of {', '.join(_BACKENDS)}")
        have_numba = importlib.util.find_spec("numba") is not None
        if backend == "compiled" and not have_numba:
            raise InvalidInputError("backend", backend, "needs numba, which cannot be imported (pip install numba, or use backend='coal')")
        if backend == "auto":
            backend = "compiled" if os.environ.get("IPOA_FITNESS_BACKEND", "auto") != "numpy" and have_numba else "coal"
        self.backend = backend
        self.model = model
        self.geometry = ExactGeometry.for_arm(model.arm) if geometry is None else geometry
        covered = self.geometry.covered
        pc = model.pair_capsules
        self.covered_pairs = covered[pc[:, 0]] | np.where(pc[:, 1] >= 0, covered[np.maximum(pc[:, 1], 0)], False)
        self.covered_pairs.setflags(write=False)
        O = len(model.obstacles)
        # Per pair: the other body's label, Coal shape and pose, the margin, and a ball
        # around it (centre, radius; None for the floor and the other link's parts).
        targets: list[tuple] = []
        shapes = [(o.to_coal(), o.transform) for o in model.obstacles]
        for k, pair in enumerate(model.pairs):
            if pair.kind == "obstacle":
                obstacle = model.obstacles[k % O]
                targets.append((pair.other, *shapes[k % O], model.margin, np.asarray(obstacle.center, dtype=float), obstacle.bounding_radius))
            elif pair.kind == "floor":
                targets.append(("floor", model.floor.to_coal(), model.floor.transform, model.margin, None, 0.0))
            else:
                targets.append((pair.other, None, None, 0.0, None, 0.0))
        self._targets = targets
        self._poses = [coal.Transform3s() for _ in self.geometry.part_shapes]  # reused, one per part
        # Per pair, as arrays: kind (0 obstacle, 1 floor, 2 self), margin, the obstacle's
        # ball, and the candidate rows (part of the first body, part of the second or -1)
        # in one flat list (rows of pair k: _row_start[k] to _row_start[k + 1]).
        g = self.geometry
        self._kind = np.array([{"obstacle": 0, "floor": 1, "self": 2}[p.kind] for p in model.pairs], dtype=int)
        self.pair_margin = np.array([t[3] for t in targets])
        self.pair_margin.setflags(write=False)
        self._other_centre = np.array([t[4] if t[4] is not None else np.zeros(3) for t in targets]).reshape(-1, 3)
        self._other_radius = np.array([t[5] for t in targets])
        rows_a, rows_b, counts = [], [], []
        for k in range(len(model.pairs)):
            first, second = pc[k]
            mine = g.capsule_parts[first]
            theirs = g.capsule_parts[second] if second >= 0 else np.array([-1])
            rows_a.append(np.repeat(mine, len(theirs)))
            rows_b.append(np.tile(theirs, len(mine)))
            counts.append(len(mine) * len(theirs))
        self._row_a = np.concatenate(rows_a) if rows_a else np.empty(0, dtype=int)
        self._row_b = np.concatenate(rows_b) if rows_b else np.empty(0, dtype=int)
        self._row_count = np.array(counts, dtype=int)
        self._row_start = np.concatenate([[0], np.cumsum(counts)]).astype(int)
        self._floor_height = model.floor.height if model.floor is not None else 0.0
        self._request = coal.DistanceRequest()
        self._request.gjk_tolerance = _GJK_TOLERANCE
        self._result = coal.DistanceResult()
        self.elements = 0
        self.seconds = 0.0

    @classmethod
    def for_model(cls, model: ClearanceModel) -> ExactModel | None:
        """The exact level of ``model``'s arm, or None when it has none (the paper arm)."""
        geometry = ExactGeometry.for_arm(model.arm)
        return cls(model, geometry) if geometry.any_covered else None

    def _closest(self, q: np.ndarray, pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Signed distances (before the margin) of elements ``(q[m], pairs[m])``, and for
        each the nearest part of the first body and of the second (-1: the obstacle or
        floor itself); by the back-end's path (:meth:`_closest_compiled` or
        :meth:`_closest_coal`).
        """
        if self.backend == "compiled":
            return self._closest_compiled(q, pairs)
        return self._closest_coal(q, pairs)

    @cached_property
    def kernel_arguments(self) -> tuple:
        """What :func:`ipoa.kernels.convex.compute_closest` needs besides ``q`` and the pairs,
        packed once: the arm's part tables (:attr:`ExactGeometry.kernel_parts`) with this
        model's obstacles appended as shapes, the obstacles' poses and the pairs' rows.
        """
        g, model = self.geometry, self.model
        chain, parts, tables = g.kernel_parts
        # Obstacles are spheres, boxes and cylinders: no vertices, planes or neighbours to renumber.
        obstacles = _shape_tables([o.to_coal() for o in model.obstacles], vertex_offset=len(tables[4]), plane_offset=len(tables[8]))
        kind, size, sweep, vertex_start, vertices, neighbor_start, neighbors, plane_start, planes = (
            np.concatenate([x, y[1:] if k in (3, 5, 7) else y]) for k, (x, y) in enumerate(zip(tables, obstacles))
        )
        obstacle_pose = [np.concatenate([np.asarray(o.transform.getRotation()).reshape(9), o.transform.getTranslation()]) for o in model.obstacles]
        O = len(model.obstacles)
        return (
            *chain,
            *parts,
            _i64(kind),
            _f64(size, (-1, 3)),
            _f64(sweep, -1),
            _i64(vertex_start),
            _f64(vertices, (-1, 3)),
            _i64(neighbor_start),
            _i64(neighbors),
            _i64(plane_start),
            _f64(planes, (-1, 4)),
            _f64(obstacle_pose, (-1, 12)),
            _i64(self._kind),
            _i64([k % O if O else 0 for k in range(len(model.pairs))]),
            _f64(self._other_centre, (-1, 3)),
            _f64(self._other_radius, -1),
            _i64(self._row_start),
            _i64(self._row_a),
            _i64(self._row_b),
            float(self._floor_height),
        )

    def _closest_compiled(self, q: np.ndarray, pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`_closest` by GJK in one compiled call; the rows it leaves to the reference
        (overlapping cores without a cheap exact depth) are finished with Coal here.
        """
        from ..kernels.convex import compute_closest

        q = np.ascontiguousarray(q, dtype=np.float64)
        best, nearest, flag_element, flag_row, flag_pose, flags = compute_closest(
            q, np.ascontiguousarray(pairs, dtype=np.int64), *self.kernel_arguments
        )
        distances = self.coal_distances(flag_row[:flags], flag_pose[:flags], pairs[flag_element[:flags]])
        for m, r, d in zip(flag_element[:flags].tolist(), flag_row[:flags].tolist(), distances.tolist()):
            if d < best[m]:
                best[m] = d
                nearest[m] = r
        return best, self._row_a[nearest], self._row_b[nearest]

    def coal_distances(self, rows: np.ndarray, poses: np.ndarray, pairs: np.ndarray) -> np.ndarray:
        """Coal's signed distances (before the margin) of candidate rows the compiled search
        left to the reference (cores that overlap without a cheap exact depth), shape
        ``(F,)`` [m].

        Args:
            rows: The rows ``(F,)`` (indices into the pairs' candidate rows).
            poses: Their parts' placements ``(F, 24)``: the first part's rotation (row by
                row) and translation [m], then the second's (a self pair's other link).
            pairs: Their pairs ``(F,)``.
        """
        return np.array(
            [
                self._coal_row(pose[:9].reshape(3, 3), pose[9:12], pose[12:21].reshape(3, 3), pose[21:], int(self._row_a[r]), int(self._row_b[r]), k)
                for r, pose, k in zip(np.asarray(rows).tolist(), poses, np.asarray(pairs).tolist())
            ],
            dtype=float,
        )

    def _coal_row(
        self, rotation: np.ndarray, translation: np.ndarray, other_rotation: np.ndarray, other_translation: np.ndarray, a: int, b: int, k: int
    ) -> float:
        """Coal's signed distance of candidate row ``(a, b)`` of pair ``k``: part ``a`` placed
        by ``rotation`` and ``translation`` [m], part ``b`` (if not -1) by the other pair.
        """
        shapes, request = self.geometry.part_shapes, self._request
        first = coal.Transform3s(rotation, translation)
        if b >= 0:
            return coal.distance(shapes[a], first, shapes[b], coal.Transform3s(other_rotation, other_translation), request, coal.DistanceResult())
        target = self._targets[k]
        return coal.distance(shapes[a], first, target[1], target[2], request, coal.DistanceResult())

    def _closest_coal(self, q: np.ndarray, pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`_closest` with Coal, row by row (the reference).

        Every element is a few candidate rows (a part of its link against the obstacle,
        the floor, or a part of the other link), each with a lower bound from enclosing
        balls (it holds for depths too: a body inside another's ball penetrates no deeper
        than the balls do); rows are visited by configuration, then element, then bound,
        and one whose bound is not below the element's best distance so far is skipped.
        Each part's Coal pose is set once per configuration.
        """
        g = self.geometry
        M = len(pairs)
        unique, inverse = np.unique(q, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        rotation, translation, centre = g.part_placements(unique)
        counts = self._row_count[pairs]
        element = np.repeat(np.arange(M), counts)
        offset = np.arange(len(element)) - np.repeat(np.cumsum(counts) - counts, counts)
        rows = self._row_start[pairs][element] + offset
        a, b = self._row_a[rows], self._row_b[rows]
        u = inverse[element]
        k = pairs[element]
        kind = self._kind[k]
        ca = centre[u, a]
        ra = g.part_radius[a]
        gap = ca - np.where((kind == 2)[:, None], centre[u, np.maximum(b, 0)], self._other_centre[k])
        bound = np.sqrt((gap * gap).sum(axis=1)) - ra - np.where(kind == 2, g.part_radius[np.maximum(b, 0)], self._other_radius[k])
        bound = np.where(kind == 1, ca[:, 2] - ra - self._floor_height, bound)
        bound = np.where(counts[element] == 1, -np.inf, bound)  # a single candidate is always computed
        order = np.lexsort((bound, element, u))
        best = [math.inf] * M
        nearest = [-1] * M
        stamp = [-1] * len(self._poses)
        request, result, poses, shapes, targets = self._request, self._result, self._poses, g.part_shapes, self._targets
        for r, m, uu, pa, pb, kk, bb in zip(
            order.tolist(), element[order].tolist(), u[order].tolist(), a[order].tolist(), b[order].tolist(), k[order].tolist(), bound[order].tolist()
        ):
            if bb >= best[m]:
                continue
            if stamp[pa] != uu:
                poses[pa].setRotation(rotation[uu, pa])
                poses[pa].setTranslation(translation[uu, pa])
                stamp[pa] = uu
            result.clear()
            if pb >= 0:
                if stamp[pb] != uu:
                    poses[pb].setRotation(rotation[uu, pb])
                    poses[pb].setTranslation(translation[uu, pb])
                    stamp[pb] = uu
                d = coal.distance(shapes[pa], poses[pa], shapes[pb], poses[pb], request, result)
            else:
                target = targets[kk]
                d = coal.distance(shapes[pa], poses[pa], target[1], target[2], request, result)
            if d < best[m]:
                best[m] = d
                nearest[m] = r
        nearest_rows = np.array(nearest, dtype=int)
        return np.array(best), a[nearest_rows], b[nearest_rows]

    def compute(self, q: np.ndarray, pairs: np.ndarray) -> np.ndarray:
        """Exact clearances of elements: configuration ``q[m]`` (shape ``(M, dof)``) and pair
        index ``pairs[m]`` into ``model.pairs``, shape ``(M,)`` [m].
        """
        started = time.perf_counter()
        q = np.asarray(q, dtype=float).reshape(-1, self.model.arm.dof)
        pairs = np.asarray(pairs, dtype=int).reshape(-1)
        out = np.empty(len(pairs))
        if len(pairs):
            distance, _, _ = self._closest(q, pairs)
            out = distance - self.pair_margin[pairs]
        self.elements += len(pairs)
        self.seconds += time.perf_counter() - started
        return out

    def compute_at(self, frames: np.ndarray, frame_index: np.ndarray, rows: np.ndarray, pairs: np.ndarray) -> np.ndarray:
        """:meth:`compute` of elements whose capsules' frames are known
        (:meth:`body_points_and_frames`): element ``m`` at ``frames[rows[m]]``, pair
        ``pairs[m]`` (whose capsules all have frames: ``frame_index >= 0``); the same
        numbers (compiled back-end only), without walking the chain again. Shape ``(M,)`` [m].
        """
        from ..kernels.convex import compute_closest_at

        started = time.perf_counter()
        pairs = np.ascontiguousarray(pairs, dtype=np.int64).reshape(-1)
        rows = np.ascontiguousarray(rows, dtype=np.int64).reshape(-1)
        if len(rows) != len(pairs):
            raise InvalidInputError("rows", rows.shape, f"must hold one row per pair ({len(pairs)})")
        out = np.empty(len(pairs))
        if len(pairs):
            # The kernel does not check its indices: a pair without frames would read another's.
            if not self._served(frame_index, pairs).all():
                raise InvalidInputError("pairs", pairs.tolist(), "must have frames for all their capsules (frame_index >= 0); use compute()")
            if rows.min() < 0 or rows.max() >= len(frames):
                raise InvalidInputError("rows", rows.tolist(), f"must index the {len(frames)} configurations of frames")
            best, _, flag_element, flag_row, flag_pose, flags = compute_closest_at(frames, frame_index, rows, pairs, *self.kernel_arguments[6:])
            distances = self.coal_distances(flag_row[:flags], flag_pose[:flags], pairs[flag_element[:flags]])
            for m, d in zip(flag_element[:flags].tolist(), distances.tolist()):
                if d < best[m]:
                    best[m] = d
            out = best - self.pair_margin[pairs]
        self.elements += len(pairs)
        self.seconds += time.perf_counter() - started
        return out

    def body_points_and_frames(self, q: np.ndarray, capsules: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray, tuple] | None:
        """The arm's capsule axes ``(N, C, 2, 3)`` and tip ``(N, 3)`` (``Arm.compute_body_points``
        as the compiled kernels compute it, the same numbers) of configurations ``q (N, dof)``
        with the frames of ``capsules`` (what :meth:`pair_minima` and :meth:`compute_at` take
        as ``frames``: the frames, each capsule's index into them, and the pairs they serve),
        in one compiled chain walk; None on the Coal back-end.
        """
        if self.backend != "compiled":
            return None
        chain = self.geometry.shared_chain(tuple(capsules))
        if chain is None:
            return None
        from ..kernels.convex import compute_body_points_and_frames

        seg, tip, frames = compute_body_points_and_frames(np.array(q, dtype=np.float64, order="C").reshape(-1, self.model.arm.dof), *chain)
        frame_index = np.full(len(self.model.arm.capsules), -1, dtype=np.int64)
        frame_index[list(capsules)] = np.arange(len(capsules))
        served = self._served(frame_index, np.arange(len(self.model.pair_capsules)))
        return seg.reshape(seg.shape[0], seg.shape[1], 2, 3), tip, (frames, frame_index, served)

    def _served(self, frame_index: np.ndarray, pairs: np.ndarray) -> np.ndarray:
        """Whether each of ``pairs`` has frames for all its capsules (``frame_index >= 0``;
        an obstacle or floor pair has one capsule).
        """
        pc = self.model.pair_capsules[pairs]
        return (frame_index[pc[:, 0]] >= 0) & ((pc[:, 1] < 0) | (frame_index[np.maximum(pc[:, 1], 0)] >= 0))

    def record(self, elements: int, seconds: float) -> None:
        """Count ``elements`` computed, in ``seconds`` [s], outside :meth:`compute` (by the
        compiled fitness, :mod:`ipoa.kernels.exact_terms`, with :attr:`kernel_arguments`
        and :meth:`coal_distances`).
        """
        self.elements += int(elements)
        self.seconds += float(seconds)

    def contact(self, q: np.ndarray, pair: int) -> ExactContact:
        """The closest geometry pieces of pair ``pair`` at configuration ``q (dof,)``."""
        distance, part, other_part = self._closest(np.asarray(q, dtype=float).reshape(1, -1), np.array([int(pair)]))
        p = self.model.pairs[pair]
        names = self.geometry.part_names
        return ExactContact(
            float(distance[0] - self.pair_margin[pair]), p.body, names[part[0]], p.other, names[other_part[0]] if other_part[0] >= 0 else p.other
        )

    @cached_property
    def covered_looseness(self) -> np.ndarray:
        """:attr:`pair_looseness` for pairs with an exact level, 0 for the others."""
        return np.where(self.covered_pairs, self.pair_looseness, 0.0)

    @cached_property
    def pair_looseness(self) -> np.ndarray:
        """Per pair, how much more clearance its geometry can have than its capsules [m]
        (:attr:`ExactGeometry.looseness` of one capsule, or of both for a self pair).
        """
        loose = self.geometry.looseness
        pc = self.model.pair_capsules
        return loose[pc[:, 0]] + np.where(pc[:, 1] >= 0, loose[np.maximum(pc[:, 1], 0)], 0.0)

    def refine(self, q: np.ndarray, clearance: np.ndarray, below: float | np.ndarray, deep: bool = True, spread: int = 0) -> np.ndarray:
        """Clearances with the exact level wherever the capsule's is under ``below``.

        Args:
            q: Configurations, shape ``(..., dof)`` [rad].
            clearance: Capsule clearances at them, shape ``(..., n_pairs)`` [m].
            below: Threshold [m], a number or an array broadcastable to ``clearance``.
            deep: Also elements so deep that the geometry is below ``below`` too (capsule
                clearance plus :attr:`pair_looseness` under it); False keeps their capsule
                clearance, and computes nothing for a row (an index of the first axis: a
                candidate) that has such an element or one below ``below`` without an exact
                level, which is below it whatever the rest: for a penalty that only needs to
                know that they collide (exact for links of one convex piece, an estimate for
                links of several).
            spread: Also the elements of the same pair up to this many configurations
                before and after a chosen one along the second-to-last axis of ``q`` (the
                samples of a motion), so that differences between neighbouring samples (the
                fitness's secants) compare exact values with exact values.

        Returns:
            A copy of ``clearance`` in which every covered (configuration, pair) element
            below its threshold holds the exact clearance instead (all of them in one batch).
        """
        under = clearance < below
        if not under.any():
            return clearance
        mask = under & self.covered_pairs
        if not deep:
            # Surely below: deeper than the looseness, or without an exact level (looseness 0).
            certain = under & (clearance + self.covered_looseness < below)
            mask &= ~certain
            if mask.ndim >= 2:
                mask &= ~certain.reshape(len(mask), -1).any(axis=1).reshape((-1,) + (1,) * (mask.ndim - 1))
        if not mask.any():
            return clearance
        if spread and mask.ndim >= 2:
            rows = np.flatnonzero(mask.reshape(len(mask), -1).any(axis=1))  # dilate only the rows that need it
            part = mask[rows]
            grown = part.copy()
            for shift in range(1, spread + 1):
                grown[..., shift:, :] |= part[..., :-shift, :]
                grown[..., :-shift, :] |= part[..., shift:, :]
            mask[rows] = grown & self.covered_pairs
        out = np.array(clearance, dtype=float, copy=True)
        self._fill(q, out, mask)
        return out

    def _fill(self, q: np.ndarray, out: np.ndarray, mask: np.ndarray) -> None:
        """Write the exact clearances of the elements ``mask`` selects into ``out`` (both of
        shape ``(..., n_pairs)``; ``q`` of shape ``(..., dof)``).
        """
        index = np.nonzero(mask.reshape(-1, out.shape[-1]))
        flat_q = np.asarray(q, dtype=float).reshape(-1, np.shape(q)[-1])
        flat = out.reshape(-1, out.shape[-1])
        flat[index] = np.maximum(flat[index], self.compute(flat_q[index[0]], index[1]))

    def refine_minimum(self, q: np.ndarray, clearance: np.ndarray, band: float = 2e-3) -> np.ndarray:
        """Clearances whose overall minimum is exact: the exact level for every covered
        element below 0 and within ``band`` [m] of the running minimum, repeated until the
        smallest value is an exact one (or a pair's without an exact level). Every other
        element keeps its capsule clearance (a lower bound). Shapes as :meth:`refine`.
        """
        out = self.refine(q, clearance, 0.0)
        done = (clearance < 0.0) & self.covered_pairs
        while out.size:
            todo = (out < out.min() + band) & self.covered_pairs & ~done
            if not todo.any():
                break
            out = np.array(out, dtype=float, copy=True)
            self._fill(q, out, todo)
            done |= todo
        return out

    def pair_minima(
        self, q: np.ndarray, clearance: np.ndarray | None, band: float = 2e-3, scan: Callable[..., tuple] | None = None, frames: tuple | None = None
    ) -> np.ndarray:
        """Each pair's smallest clearance with the exact level where :meth:`refine_minimum`
        puts it: ``refine_minimum(q, clearance, band).min(axis=0)``, the same numbers, from
        the elements that search can change alone.

        :meth:`refine_minimum` refines the covered elements under a threshold ``theta``: 0,
        then the running minimum plus ``band`` (it never falls: a refined value is at least
        its capsule's), until none is left under it; the elements it changes are the
        covered ones under the last ``theta``. The running minimum stays under the smallest
        capsule clearance plus :attr:`pair_looseness` (no geometry is clearer than its
        capsule by more), so the candidates are the covered elements under that plus
        ``band`` (and under 0 whatever it is), found in one scan (:func:`ipoa.kernels.convex.compute_candidates` on the
        compiled back-end); every other element enters as its pair's minimum, and the
        search runs on the candidates alone. Should ``theta`` pass the bound all the same
        (the looseness is measured, not proven), it starts again with a larger one.

        Args:
            q: Configurations, shape ``(N, dof)`` [rad].
            clearance: Capsule clearances at them, shape ``(N, n_pairs)`` [m] (None with ``scan``).
            band: As :meth:`refine_minimum` [m].
            scan: What finds the candidates instead of a scan of ``clearance``:
                ``scan(covered, looseness, band, floor)`` returning ``(bound, index,
                capsule, rest)`` as :func:`ipoa.kernels.convex.compute_candidates` of the
                capsule clearances would, with the candidates' clearances ``capsule``
                (:func:`ipoa.planning.compiled.motion_candidates`, which computes only the
                clearances that can matter).
            frames: Capsule frames at ``q`` (:meth:`body_points_and_frames`): the elements
                of the pairs they serve need no chain walk of their own (the same numbers).

        Returns:
            Shape ``(n_pairs,)`` [m].
        """
        q = np.asarray(q, dtype=float).reshape(-1, self.model.arm.dof)
        P = len(self.model.pairs)
        if scan is None:
            clearance = np.asarray(clearance, dtype=float).reshape(len(q), P)
        floor = 0.0  # every covered element under 0 is refined
        while True:
            if scan is None:
                bound, index, rest = self._candidates(clearance, band, floor)
                capsule = clearance.reshape(-1)[index]
            else:
                bound, index, capsule, rest = scan(*self._candidate_arguments, band, floor)
            rows, cols = np.divmod(index, P)
            value = capsule.copy()  # the candidates' clearances as refined so far
            theta = 0.0
            filled = np.zeros(len(index), dtype=bool)
            while True:
                todo = np.flatnonzero(~filled & (capsule < theta))
                if len(todo):
                    value[todo] = np.maximum(capsule[todo], self._compute_elements(q, frames, rows[todo], cols[todo]))
                    filled[todo] = True
                lowest = min(float(rest.min()) if P else math.inf, float(value.min()) if len(value) else math.inf)
                theta_next = lowest + band
                if theta_next > bound:  # elements beyond the candidates may be under it
                    break
                if not np.any(~filled & (capsule < theta_next)):
                    if not len(index):
                        return rest
                    # Each pair's smallest candidate (a stable sort by pair, then a minimum per run).
                    order = np.argsort(cols, kind="stable")
                    pairs, starts = np.unique(cols[order], return_index=True)
                    out = rest.copy()
                    out[pairs] = np.minimum(out[pairs], np.minimum.reduceat(value[order], starts))
                    return out
                theta = theta_next
            floor = theta_next + band

    def _compute_elements(self, q: np.ndarray, frames: tuple | None, rows: np.ndarray, pairs: np.ndarray) -> np.ndarray:
        """:meth:`compute` of elements ``(q[rows[m]], pairs[m])``, by :meth:`compute_at` for
        the pairs ``frames`` serve.
        """
        if frames is None:
            return self.compute(q[rows], pairs)
        at = frames[2][pairs]
        if not at.any():
            return self.compute(q[rows], pairs)
        out = np.empty(len(pairs))
        out[at] = self.compute_at(frames[0], frames[1], rows[at], pairs[at])
        rest = ~at
        if rest.any():
            out[rest] = self.compute(q[rows[rest]], pairs[rest])
        return out

    @cached_property
    def covered_floor_pairs(self) -> np.ndarray:
        """Mask over ``model.pairs``: the floor pairs with an exact level."""
        mask = (self._kind == 1) & self.covered_pairs
        mask.setflags(write=False)
        return mask

    @cached_property
    def _candidate_arguments(self) -> tuple[np.ndarray, np.ndarray]:
        """:attr:`covered_pairs` and :attr:`covered_looseness` as :func:`~ipoa.kernels.convex.compute_candidates` takes them."""
        return np.array(self.covered_pairs, dtype=np.bool_), _f64(self.covered_looseness, -1)

    def _candidates(self, clearance: np.ndarray, band: float, floor: float) -> tuple[float, np.ndarray, np.ndarray]:
        """:func:`ipoa.kernels.convex.compute_candidates` of ``clearance (N, P)``, compiled
        or (back-end ``"coal"``) in numpy.
        """
        loose = self.covered_looseness
        if self.backend == "compiled":
            from ..kernels.convex import compute_candidates

            covered, loose = self._candidate_arguments  # writable copies: a read-only array is another numba signature
            return compute_candidates(np.require(clearance, np.float64, ("C", "W")), covered, loose, float(band), float(floor))
        low = float((clearance + loose).min()) if clearance.size else math.inf
        bound = max(floor, low + band)
        mask = (clearance < bound) & self.covered_pairs
        rest = np.where(mask, math.inf, clearance).min(axis=0) if len(clearance) else np.full(clearance.shape[1], math.inf)
        return bound, np.flatnonzero(mask), rest

    def compute_reference(self, q: np.ndarray, below: float = 0.0) -> np.ndarray:
        """Clearances at one configuration ``q (dof,)``: the capsules' by Coal
        (:meth:`ClearanceModel.compute_reference`), and the exact level's for covered pairs
        whose capsule clearance is under ``below`` [m] (default 0: wherever the capsules
        overlap). Shape ``(n_pairs,)`` [m].
        """
        clearance = self.model.compute_reference(q)
        return self.refine(np.asarray(q, dtype=float)[None], clearance[None], below)[0]

    def describe(self) -> dict:
        """Counts: covered capsules and pairs, elements computed and the time they took."""
        return {
            "covered_capsules": [c.name for c, on in zip(self.model.arm.capsules, self.geometry.covered) if on],
            "covered_pairs": int(self.covered_pairs.sum()),
            "pairs": len(self.model.pairs),
            "elements": self.elements,
            "seconds": self.seconds,
        }


def _f64(x: object, shape: object) -> np.ndarray:
    """A fresh C-contiguous float64 copy (one numba signature)."""
    return np.array(x, dtype=np.float64, order="C").reshape(shape)


def _i64(x: object, shape: object = -1) -> np.ndarray:
    """As :func:`_f64`, int64."""
    return np.array(x, dtype=np.int64, order="C").reshape(shape)


def _shape_tables(shapes: list, vertex_offset: int = 0, plane_offset: int = 0) -> tuple:
    """Coal shapes as the shape tables of :func:`ipoa.kernels.convex.compute_closest`:
    ``(kind, size, sweep, vertex_start, vertices, neighbor_start, neighbors, plane_start,
    planes)``, the starts counted from ``vertex_offset`` and ``plane_offset`` (for tables
    appended to others; the neighbours are global vertex indices).
    """
    from ..kernels import convex

    kind, size, sweep, vertex_start, plane_start, vertices, planes, adjacency = (
        [],
        [],
        [],
        [vertex_offset],
        [plane_offset],
        [np.zeros((0, 3))],
        [np.zeros((0, 4))],
        [],
    )
    for shape in shapes:
        k, dims, radius, points, faces, edges = _core(shape, convex)
        kind.append(k)
        size.append(dims)
        sweep.append(radius + shape.getSweptSphereRadius())
        vertices.append(points)
        planes.append(faces)
        adjacency += [[vertex_start[-1] + u for u in near] for near in edges]
        vertex_start.append(vertex_start[-1] + len(points))
        plane_start.append(plane_start[-1] + len(faces))
    neighbor_start = np.cumsum([0] + [len(near) for near in adjacency])
    return (
        _i64(kind),
        _f64(size, (-1, 3)),
        _f64(sweep, -1),
        _i64(vertex_start),
        _f64(np.concatenate(vertices), (-1, 3)),
        _i64(neighbor_start),
        _i64([u for near in adjacency for u in near]),
        _i64(plane_start),
        _f64(np.concatenate(planes), (-1, 4)),
    )


def _core(shape: coal.CollisionGeometry, convex: object) -> tuple[int, list[float], float, np.ndarray, np.ndarray, list[list[int]]]:
    """A Coal shape as a core of :mod:`ipoa.kernels.convex`: ``(kind, size, radius,
    vertices (V, 3), face planes (F, 4), each vertex's edge neighbours)``, the planes
    ``n . x + o <= 0`` inside (Coal's ``Convex.normals`` and ``offsets``), the edges those of
    its triangles. Shapes without a support function there (cones, ellipsoids, ...) are
    ``REFERENCE``: Coal computes their distances.
    """
    none3, none4 = np.zeros((0, 3)), np.zeros((0, 4))
    if isinstance(shape, coal.ConvexBase):
        points = np.array(shape.points(), dtype=float).reshape(-1, 3)
        faces = np.hstack([np.array(shape.normals(), dtype=float).reshape(-1, 3), np.array(shape.offsets(), dtype=float).reshape(-1, 1)])
        near: list[set[int]] = [set() for _ in range(len(points))]
        for f in range(shape.num_polygons):
            triangle = shape.polygons(f)
            corners = [int(triangle[i]) for i in range(3)]
            for i in range(3):
                near[corners[i]].update(corners[j] for j in range(3) if j != i)
        # Only the triangles' corners (a point on none is not a vertex of the hull, and an
        # edge climb could not leave it), renumbered.
        keep = [v for v in range(len(points)) if near[v]]
        index = {v: i for i, v in enumerate(keep)}
        return convex.HULL, [0.0, 0.0, 0.0], 0.0, points[keep].reshape(-1, 3), faces, [sorted(index[u] for u in near[v]) for v in keep]
    if isinstance(shape, coal.Sphere):
        return convex.POINT, [0.0, 0.0, 0.0], float(shape.radius), none3, none4, []
    if isinstance(shape, coal.Capsule):
        return convex.SEGMENT, [float(shape.halfLength), 0.0, 0.0], float(shape.radius), none3, none4, []
    if isinstance(shape, coal.Box):
        return convex.BOX, [float(x) for x in shape.halfSide], 0.0, none3, none4, []
    if isinstance(shape, coal.Cylinder):
        return convex.CYLINDER, [float(shape.radius), float(shape.halfLength), 0.0], 0.0, none3, none4, []
    return convex.REFERENCE, [0.0, 0.0, 0.0], 0.0, none3, none4, []
