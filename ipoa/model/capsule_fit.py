"""Capsules fitted to a URDF arm's collision geometry, and the self-collision pairs among them.

:func:`fit_link_capsules` gives every link that has collision geometry one capsule that
encloses all of it: every mesh vertex, every box corner, every sphere, capsule and cylinder
(the fitted capsule is convex, so enclosing the vertices encloses their convex hull, hence
the mesh). The fit, for one link, with the geometry expressed in the link's frame:

1. for an axis direction ``u``, the radius ``R`` is that of the smallest circle enclosing
   the points projected on the plane normal to ``u`` (Welzl's algorithm, on the points
   that may lie on the projection's convex hull), measured exactly from its centre;
2. the end caps are then the shortest segment: a point at axial coordinate ``t`` and
   radial distance ``r <= R`` is inside when the segment reaches into
   ``[t - sqrt(R^2 - r^2), t + sqrt(R^2 - r^2)]``, so the segment is
   ``[min(t + sqrt(R^2 - r^2)), max(t - sqrt(R^2 - r^2))]`` (one point, a sphere, when
   these cross);
3. the direction minimises the capsule's volume: the principal directions of the points
   (PCA) and the link frame's axes are tried, and a pattern search on the sphere of
   directions refines the best one (on the points extreme in 600 directions, for meshes
   of more than 5000 vertices); the sphere about the bounding box's centre is the
   fallback when it is smaller;
4. :data:`~ipoa.kernels.fitting.RADIUS_MARGIN` (1e-6 m) is added to the radius so that containment survives
   rounding.

Spheres and capsules enter exactly, as balls (a ball of radius ``s`` is inside when its
centre is inside the capsule shrunk by ``s``); cylinders and cones by the vertices of a
circumscribed 64-gon about their rims (the fitted radius may exceed the tightest by 0.12 %
of the cylinder's radius); ellipsoids by their bounding box; a shape's swept-sphere radius
(Coal's inflation) as a ball about every vertex. Meshes loaded by Pinocchio are already
scaled by their ``meshScale``, so their vertices are used as Coal holds them.

:func:`self_collision_pairs` pairs the capsules of non-adjacent links, less those an SRDF
disables and those that already overlap at the neutral configuration (reported in notes).
"""

from __future__ import annotations

import math

import coal
import numpy as np
import pinocchio as pin

from ..errors import RobotLoadError
from ..kernels.fitting import fit_capsule
from .capsules import Capsule

__all__ = ["fit_link_capsules", "link_frame_id", "geometry_points", "ROUND_SIDES"]

ROUND_SIDES = 64
"""Sides of the regular polygon circumscribed about a cylinder's or cone's rim."""


# --------------------------------------------------------------------------------------
# points of the collision geometry
# --------------------------------------------------------------------------------------


def _round_rim(radius: float, z: float) -> np.ndarray:
    """Vertices of the regular polygon circumscribed about the circle ``radius`` at height ``z``."""
    angles = 2 * math.pi * np.arange(ROUND_SIDES) / ROUND_SIDES
    reach = radius / math.cos(math.pi / ROUND_SIDES)
    return np.column_stack([reach * np.cos(angles), reach * np.sin(angles), np.full(ROUND_SIDES, z)])


def _box_corners(half: np.ndarray) -> np.ndarray:
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    return signs * np.asarray(half, dtype=float)


def geometry_points(geometry: coal.CollisionGeometry, name: str = "geometry") -> tuple[np.ndarray, np.ndarray]:
    """Balls whose convex hull encloses a Coal collision geometry, in its own frame.

    Args:
        geometry: A Coal mesh (``BVHModel*``), convex, box, sphere, capsule, cylinder, cone
            or ellipsoid. Meshes loaded by Pinocchio are already scaled by the
            ``meshScale`` of their geometry object, so their vertices are used as they are.
        name: Used in the error message.

    Returns:
        ``(centres, radii)``: centres of shape ``(n, 3)`` [m] and radii of shape ``(n,)``
        [m] (0 for a vertex). The geometry lies in the convex hull of these balls.

    Raises:
        RobotLoadError: The geometry is of a kind no capsule can enclose (a plane,
            half-space, height field or octree).
    """
    if isinstance(geometry, coal.BVHModelBase):
        points = np.array(geometry.vertices(), dtype=float, copy=True).reshape(-1, 3) if geometry.num_vertices else np.empty((0, 3))
    elif isinstance(geometry, coal.Sphere):
        return np.zeros((1, 3)), np.array([float(geometry.radius) + _swept(geometry)])
    elif isinstance(geometry, coal.Capsule):
        h = float(geometry.halfLength)
        return np.array([[0.0, 0.0, -h], [0.0, 0.0, h]]), np.full(2, float(geometry.radius) + _swept(geometry))
    elif isinstance(geometry, coal.Box):
        points = _box_corners(np.array(geometry.halfSide))
    elif isinstance(geometry, coal.Cylinder):
        h = float(geometry.halfLength)
        points = np.vstack([_round_rim(float(geometry.radius), -h), _round_rim(float(geometry.radius), h)])
    elif isinstance(geometry, coal.Cone):
        h = float(geometry.halfLength)  # base disk at -h, apex at +h (Coal's convention)
        points = np.vstack([_round_rim(float(geometry.radius), -h), [[0.0, 0.0, h]]])
    elif isinstance(geometry, coal.Ellipsoid):
        points = _box_corners(np.array(geometry.radii))
    elif isinstance(geometry, coal.ConvexBase):
        points = np.array(geometry.points(), dtype=float).reshape(-1, 3)
    else:
        raise RobotLoadError(
            f"collision geometry {name!r} is a {type(geometry).__name__}; capsules can be fitted to meshes, convex shapes, "
            "boxes, spheres, capsules, cylinders, cones and ellipsoids only (give the capsules explicitly)"
        )
    if not np.all(np.isfinite(points)):
        raise RobotLoadError(f"collision geometry {name!r} has vertices that are not finite numbers")
    return points, np.full(len(points), _swept(geometry))


def _swept(geometry: coal.CollisionGeometry) -> float:
    """Coal's swept-sphere radius (inflation) of a shape [m], 0 when it has none."""
    getter = getattr(geometry, "getSweptSphereRadius", None)
    return max(float(getter()), 0.0) if getter is not None else 0.0


# --------------------------------------------------------------------------------------
# links, their frames and their capsules
# --------------------------------------------------------------------------------------


def link_frame_id(model: pin.Model, geometry_object: pin.GeometryObject) -> int:
    """The frame of the link a geometry object belongs to (its ``parentFrame``)."""
    joint = geometry_object.parentJoint
    frame_id = geometry_object.parentFrame
    if 0 <= frame_id < model.nframes and model.frames[frame_id].parentJoint == joint:
        return frame_id
    # No usable parent frame (a hand-made geometry model): the first link on the joint.
    for k, frame in enumerate(model.frames):
        if frame.parentJoint == joint and frame.type == pin.FrameType.BODY:
            return k
    raise RobotLoadError(f"collision geometry {geometry_object.name!r} hangs on joint {joint}, which carries no link")


def _attachment_frame_id(model: pin.Model, frame_id: int) -> int:
    """A frame rigid with ``frame_id`` whose name identifies it alone.

    Usually ``frame_id`` itself. A URDF may name a link like a joint (the Z1's fixed joint
    and link ``gripperStator``); Pinocchio then refuses to look the name up, so the capsule
    is attached to another frame of the same rigid body, preferably a link.
    """
    counts: dict[str, int] = {}
    for frame in model.frames:
        counts[frame.name] = counts.get(frame.name, 0) + 1
    if counts[model.frames[frame_id].name] == 1:
        return frame_id
    joint = model.frames[frame_id].parentJoint
    same_body = [k for k, f in enumerate(model.frames) if f.parentJoint == joint and counts[f.name] == 1]
    if not same_body:
        raise RobotLoadError(
            f"frame name {model.frames[frame_id].name!r} is not unique and no other frame on its joint "
            f"{model.names[joint]!r} has a unique name; cannot attach a capsule to it"
        )
    bodies = [k for k in same_body if model.frames[k].type == pin.FrameType.BODY]
    return (bodies or same_body)[0]


def fit_link_capsules(model: pin.Model, collision_model: pin.GeometryModel) -> tuple[Capsule, ...]:
    """One capsule per link that has collision geometry, enclosing all of that geometry.

    Args:
        model: The Pinocchio model of the arm (after locking joints, if any).
        collision_model: Its collision geometry (as built by
            ``pin.buildGeomFromUrdf(..., pin.GeometryType.COLLISION)`` and reduced with it).

    Returns:
        Capsules in the order of their links' frames in ``model`` (base to tip on a serial
        chain). Each is named after its link and attached to the link's BODY frame, with
        ``a`` and ``b`` in that frame's coordinates [m]; when the link's name is also used
        by another frame (so it cannot be looked up), to a uniquely named frame of the same
        rigid body instead. Links without collision geometry get none.

    Raises:
        RobotLoadError: A geometry cannot be enclosed (see :func:`geometry_points`).
    """
    groups: dict[int, list[tuple[np.ndarray, np.ndarray]]] = {}
    for geometry_object in collision_model.geometryObjects:
        frame_id = link_frame_id(model, geometry_object)
        points, radii = geometry_points(geometry_object.geometry, geometry_object.name)
        if len(points) == 0:
            continue
        # Both placements are relative to the parent joint: geometry -> joint -> link frame.
        to_link = model.frames[frame_id].placement.actInv(geometry_object.placement)
        groups.setdefault(frame_id, []).append((points @ to_link.rotation.T + to_link.translation, radii))
    capsules = []
    for frame_id in sorted(groups):
        points = np.vstack([p for p, _ in groups[frame_id]])
        radii = np.concatenate([r for _, r in groups[frame_id]])
        attach_id = _attachment_frame_id(model, frame_id)
        if attach_id != frame_id:
            to_attach = model.frames[attach_id].placement.actInv(model.frames[frame_id].placement)
            points = points @ to_attach.rotation.T + to_attach.translation
        a, b, radius = fit_capsule(points, radii)
        capsules.append(Capsule(model.frames[frame_id].name, model.frames[attach_id].name, a, b, radius))
    return tuple(capsules)
