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
4. :data:`RADIUS_MARGIN` (1e-6 m) is added to the radius so that containment survives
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
import xml.etree.ElementTree as ET
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from .capsules import Capsule
from .clearance import compute_segment_segment_distances
from .errors import InvalidInputError, RobotLoadError, UnknownNameError

__all__ = [
    "fit_link_capsules",
    "fit_capsule",
    "self_collision_pairs",
    "read_disabled_collisions",
    "geometry_points",
    "RADIUS_MARGIN",
    "ROUND_SIDES",
]

RADIUS_MARGIN = 1e-6
"""Added to every fitted radius [m] so that containment survives rounding."""
ROUND_SIDES = 64
"""Sides of the regular polygon circumscribed about a cylinder's or cone's rim."""

_SEARCH_POINTS = 5000  # above this many balls, the direction search uses extreme ones only


def _fibonacci_sphere(count: int) -> np.ndarray:
    """``count`` nearly evenly spread unit vectors (a Fibonacci lattice)."""
    k = np.arange(count) + 0.5
    z = 1.0 - 2.0 * k / count
    phi = math.pi * (3.0 - math.sqrt(5.0)) * k
    r = np.sqrt(1.0 - z * z)
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


_SUPPORT_DIRECTIONS = _fibonacci_sphere(600)
_MAX_EVALUATIONS = 160  # direction evaluations of the pattern search, per link
_START_STEP = 0.2  # [rad] first step of the pattern search
_END_STEP = 2e-3  # [rad] the search stops below this step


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
# the fit
# --------------------------------------------------------------------------------------


_FILTER_DIRECTIONS = np.column_stack([np.cos(2 * np.pi * np.arange(16) / 16), np.sin(2 * np.pi * np.arange(16) / 16)])


def _drop_interior(points: np.ndarray) -> np.ndarray:
    """Indices of the 2-D points that may be vertices of their convex hull.

    The points extreme in 16 directions span a convex polygon (counter-clockwise) whose
    strict interior lies inside the hull, so no point there bears on the smallest
    enclosing circle (Akl-Toussaint). Points within rounding distance of an edge are kept.
    """
    if len(points) <= 16:
        return np.arange(len(points))
    poly = points[np.argmax(points @ _FILTER_DIRECTIONS.T, axis=0)]
    edges = np.roll(poly, -1, axis=0) - poly
    proper = np.hypot(edges[:, 0], edges[:, 1]) > 0
    poly, edges = poly[proper], edges[proper]
    if len(poly) < 3:
        return np.arange(len(points))
    scale = float(np.max(np.abs(points))) or 1.0
    cross = edges[:, 0] * (points[:, 1:2] - poly[:, 1]) - edges[:, 1] * (points[:, 0:1] - poly[:, 0])
    inside = np.all(cross > 1e-9 * scale * scale, axis=1)
    return np.flatnonzero(~inside)


def _circle_three(ax: float, ay: float, bx: float, by: float, px: float, py: float) -> tuple[float, float, float]:
    """``(centre x, centre y, squared radius)`` of the circle through three points; for
    (nearly) collinear ones, that of the widest pair."""
    ux, uy, vx, vy = bx - ax, by - ay, px - ax, py - ay
    uu, vv = ux * ux + uy * uy, vx * vx + vy * vy
    d = 2.0 * (ux * vy - uy * vx)
    if abs(d) > 1e-12 * max(uu, vv):
        cx = ax + (vy * uu - uy * vv) / d
        cy = ay + (ux * vv - vx * uu) / d
        return cx, cy, (ax - cx) ** 2 + (ay - cy) ** 2
    pairs = ((ax, ay, bx, by), (ax, ay, px, py), (bx, by, px, py))
    x0, y0, x1, y1 = max(pairs, key=lambda q: (q[0] - q[2]) ** 2 + (q[1] - q[3]) ** 2)
    return (x0 + x1) / 2, (y0 + y1) / 2, ((x0 - x1) ** 2 + (y0 - y1) ** 2) / 4


def _smallest_enclosing_circle(points: np.ndarray, order: np.ndarray) -> np.ndarray:
    """Centre of the smallest circle enclosing 2-D ``points`` (Welzl's algorithm, iterative).

    ``order`` is a fixed permutation of the points: the algorithm's expected linear time
    needs a random order, a fixed one keeps the result deterministic. Only the points that
    may lie on the convex hull take part (:func:`_drop_interior`). The radius is left to
    the caller, who measures it exactly; a centre off by rounding costs nothing but a
    slightly larger radius.
    """
    P = points[order]
    P = P[np.sort(_drop_interior(P))]
    xs, ys = P[:, 0].tolist(), P[:, 1].tolist()
    slack = 1e-24 * max(float(np.max(np.abs(P))), 1e-150) ** 2

    cx, cy, r2 = xs[0], ys[0], 0.0
    for i in range(1, len(xs)):
        xi, yi = xs[i], ys[i]
        if (xi - cx) ** 2 + (yi - cy) ** 2 <= r2 * (1 + 1e-12) + slack:
            continue
        cx, cy, r2 = xi, yi, 0.0
        for j in range(i):
            xj, yj = xs[j], ys[j]
            if (xj - cx) ** 2 + (yj - cy) ** 2 <= r2 * (1 + 1e-12) + slack:
                continue
            cx, cy = (xi + xj) / 2, (yi + yj) / 2
            r2 = (xi - cx) ** 2 + (yi - cy) ** 2
            for k in range(j):
                xk, yk = xs[k], ys[k]
                if (xk - cx) ** 2 + (yk - cy) ** 2 > r2 * (1 + 1e-12) + slack:
                    cx, cy, r2 = _circle_three(xi, yi, xj, yj, xk, yk)
    return np.array([cx, cy])


def _cross(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.array([x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2], x[0] * y[1] - x[1] * y[0]])


def _perpendicular_basis(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors that make ``(v, w, u)`` a right-handed orthonormal basis."""
    v = _cross(u, np.eye(3)[int(np.argmin(np.abs(u)))])
    v /= np.linalg.norm(v)
    return v, _cross(u, v)


def _fit_along(points: np.ndarray, radii: np.ndarray, u: np.ndarray, order: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, float]:
    """The smallest capsule with axis direction ``u`` enclosing the balls, before the margin.

    Returns:
        ``(volume [m^3], a, b, radius [m])``.
    """
    v, w = _perpendicular_basis(u)
    t = points @ u
    flat = np.column_stack([points @ v, points @ w])
    centre2 = _smallest_enclosing_circle(flat, order)
    radial = np.hypot(flat[:, 0] - centre2[0], flat[:, 1] - centre2[1])
    R = float(np.max(radial + radii))
    reach = np.sqrt(np.clip((R - radii) ** 2 - radial**2, 0.0, None))
    lo = float(np.min(t + reach))
    hi = float(np.max(t - reach))
    if lo > hi:  # every ball fits in a sphere on the axis: any point of [hi, lo] is its centre
        lo = hi = (lo + hi) / 2
    axis_point = centre2[0] * v + centre2[1] * w
    volume = math.pi * R * R * (hi - lo) + 4.0 / 3.0 * math.pi * R**3
    return volume, axis_point + lo * u, axis_point + hi * u, R


def _canonical(u: np.ndarray) -> np.ndarray:
    """``u`` normalised, and flipped so that its largest component is positive."""
    u = u / np.linalg.norm(u)
    return -u if u[int(np.argmax(np.abs(u)))] < 0 else u


def fit_capsule(points: np.ndarray, radii: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """A small capsule enclosing points (or balls).

    Args:
        points: Points (ball centres), shape ``(n, 3)`` [m], ``n >= 1``.
        radii: Ball radii, shape ``(n,)`` [m]; default all 0 (bare points).

    Returns:
        ``(a, b, radius)``: the axis end points [m] and the radius [m], which includes
        :data:`RADIUS_MARGIN`. Every ball is inside the capsule. ``a == b`` (a sphere)
        when no segment is needed.

    Raises:
        InvalidInputError: No points, non-finite values, or radii not one per point.

    The result depends on the input alone (no global random state is used).
    """
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    radii = np.zeros(len(points)) if radii is None else np.asarray(radii, dtype=float).reshape(-1)
    if len(points) == 0 or not np.all(np.isfinite(points)):
        raise InvalidInputError("points", points, "expected at least one point of 3 finite coordinates")
    if radii.shape != (len(points),) or not np.all(np.isfinite(radii)) or np.any(radii < 0):
        raise InvalidInputError("radii", radii, f"expected {len(points)} finite radii >= 0, one per point")
    # Duplicate balls change nothing; keep the largest radius per centre.
    keyed = np.column_stack([points, -radii])
    keyed = keyed[np.lexsort(keyed.T[::-1])]
    keep = np.ones(len(keyed), dtype=bool)
    keep[1:] = np.any(keyed[1:, :3] != keyed[:-1, :3], axis=1)
    points, radii = keyed[keep, :3], -keyed[keep, 3]
    order = np.random.default_rng(0).permutation(len(points))
    # The direction search runs on the balls extreme in a few hundred directions when there
    # are many (a fine mesh); the capsule for the direction found encloses all of them.
    if len(points) > _SEARCH_POINTS:
        proxy = np.unique(np.argmax(points @ _SUPPORT_DIRECTIONS.T + radii[:, None], axis=0))
        search_points, search_radii = points[proxy], radii[proxy]
        search_order = np.random.default_rng(0).permutation(len(proxy))
    else:
        search_points, search_radii, search_order = points, radii, order

    centred = points - points.mean(axis=0)
    _, vectors = np.linalg.eigh(centred.T @ centred)
    candidates = [vectors[:, k] for k in (2, 1, 0)] + list(np.eye(3))
    evaluations = 0

    def evaluate(u: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, float]:
        nonlocal evaluations
        evaluations += 1
        return _fit_along(search_points, search_radii, u, search_order)

    best_u = _canonical(candidates[0])
    best = evaluate(best_u)
    for u in candidates[1:]:
        u = _canonical(u)
        fit = evaluate(u)
        if fit[0] < best[0]:
            best, best_u = fit, u
    step = _START_STEP
    while step >= _END_STEP and evaluations < _MAX_EVALUATIONS:
        v, w = _perpendicular_basis(best_u)
        for tangent in (v, -v, w, -w):
            u = _canonical(math.cos(step) * best_u + math.sin(step) * tangent)
            fit = evaluate(u)
            if fit[0] < best[0] * (1.0 - 1e-9):
                best, best_u = fit, u
                break
        else:
            step /= 2
    if search_points is not points:
        best = _fit_along(points, radii, best_u, order)
    # Never worse than the sphere about the centre of the bounding box.
    centre = (points.min(axis=0) + points.max(axis=0)) / 2
    sphere_radius = float(np.max(np.linalg.norm(points - centre, axis=1) + radii))
    if 4.0 / 3.0 * math.pi * sphere_radius**3 < best[0]:
        best = (4.0 / 3.0 * math.pi * sphere_radius**3, centre, centre.copy(), sphere_radius)
    _, a, b, radius = best
    return a, b, radius + RADIUS_MARGIN


def _link_frame_id(model: pin.Model, geometry_object: pin.GeometryObject) -> int:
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
        frame_id = _link_frame_id(model, geometry_object)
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


# --------------------------------------------------------------------------------------
# self-collision pairs
# --------------------------------------------------------------------------------------


def read_disabled_collisions(srdf: str | Path) -> set[frozenset[str]]:
    """The link pairs an SRDF's ``<disable_collisions link1=... link2=.../>`` elements name.

    Raises:
        RobotLoadError: The file cannot be read, is not well-formed XML, has no ``<robot>``
            root, or a ``disable_collisions`` element lacks ``link1`` or ``link2``.
    """
    path = Path(srdf)
    try:
        root = ET.parse(path).getroot()
    except OSError as err:
        raise RobotLoadError(f"cannot read the SRDF: {err.strerror or err}", str(path)) from err
    except ET.ParseError as err:
        raise RobotLoadError(f"not a well-formed SRDF (XML): {err}", str(path)) from err
    if root.tag != "robot":
        raise RobotLoadError(f"not an SRDF: the root element is <{root.tag}>, expected <robot>", str(path))
    pairs = set()
    for element in root.iter("disable_collisions"):
        link1, link2 = element.get("link1"), element.get("link2")
        if not link1 or not link2:
            raise RobotLoadError(f"<disable_collisions> needs link1 and link2 (got attributes {dict(element.attrib)})", str(path))
        pairs.add(frozenset((link1, link2)))
    return pairs


def _frame_id(model: pin.Model, name: str, field: str) -> int:
    """The frame called ``name``; of several, the link (BODY) one."""
    matches = [k for k, f in enumerate(model.frames) if f.name == name]
    if not matches:
        raise UnknownNameError(field, name, [f.name for f in model.frames], "frame")
    bodies = [k for k in matches if model.frames[k].type == pin.FrameType.BODY]
    return (bodies or matches)[0]


def self_collision_pairs(
    model: pin.Model, capsules: tuple[Capsule, ...], srdf: str | Path | None = None
) -> tuple[tuple[tuple[int, int], ...], list[str]]:
    """The capsule pairs to check against each other for self-collision.

    A pair is checked unless

    - both capsules ride on the same joint (one rigid body), or on a joint and its parent
      (adjacent links always touch at the joint);
    - the SRDF disables the pair of their links (``disable_collisions``); a capsule's link
      is the link named like the capsule, or else its frame (for fitted capsules both are
      the link's name);
    - they already touch or overlap at the neutral configuration ``pin.neutral(model)``
      (clipped to the joint limits), as MoveIt's setup assistant disables pairs that
      collide in the default pose:
      such a pair would put every configuration near it in collision; a note names it.

    Args:
        model: The Pinocchio model the capsules' frames belong to.
        capsules: The capsules.
        srdf: Path of an SRDF, or None.

    Returns:
        ``(pairs, notes)``: index pairs ``(i, j)``, ``i < j``, into ``capsules``, and
        human-readable notes (the overlapping pairs, and a summary of the counts).

    Raises:
        RobotLoadError: The SRDF cannot be read or is malformed (the path is named).
        UnknownNameError: A capsule's frame is not a frame of ``model``.
    """
    disabled = read_disabled_collisions(srdf) if srdf is not None else set()
    frame_ids = [_frame_id(model, c.frame, f"capsules[{c.name}].frame") for c in capsules]
    joints = [model.frames[k].parentJoint for k in frame_ids]
    link_names = {f.name for f in model.frames if f.type == pin.FrameType.BODY}
    links = [c.name if c.name in link_names else c.frame for c in capsules]

    data = model.createData()
    # The neutral configuration, moved inside the joint limits where it lies outside them
    # (the Panda's neutral has joint 4 at 0, outside [-3.07, -0.07]).
    reference = np.clip(pin.neutral(model), model.lowerPositionLimit, model.upperPositionLimit)
    pin.framesForwardKinematics(model, data, reference)
    ends = np.array([[data.oMf[k].act(c.a), data.oMf[k].act(c.b)] for k, c in zip(frame_ids, capsules)]).reshape(-1, 2, 3)

    adjacent = n_disabled = 0
    candidates = []
    for i in range(len(capsules)):
        for j in range(i + 1, len(capsules)):
            ji, jj = joints[i], joints[j]
            if ji == jj or model.parents[jj] == ji or model.parents[ji] == jj:
                adjacent += 1
            elif frozenset((links[i], links[j])) in disabled:
                n_disabled += 1
            else:
                candidates.append((i, j))
    notes = []
    pairs = []
    if candidates:
        index = np.array(candidates)
        first, second = ends[index[:, 0]], ends[index[:, 1]]
        distance = compute_segment_segment_distances(first[:, 0], first[:, 1], second[:, 0], second[:, 1])
        radii = np.array([c.radius for c in capsules])
        clearance = distance - radii[index[:, 0]] - radii[index[:, 1]]
        for (i, j), gap in zip(candidates, clearance):
            if gap <= 0.0:
                notes.append(
                    f"self-collision pair {capsules[i].name!r}-{capsules[j].name!r} overlaps by {-gap * 1000:.1f} mm "
                    "at the neutral pose; not checked"
                )
            else:
                pairs.append((i, j))
    overlapping = len(candidates) - len(pairs)
    srdf_part = f"{n_disabled} disabled by the SRDF" if srdf is not None else "no SRDF"
    notes.append(
        f"self-collision: {len(pairs)} capsule pairs checked ({adjacent} on the same or adjacent joints skipped, "
        f"{srdf_part}, {overlapping} overlapping at the neutral pose)"
    )
    return tuple(pairs), notes
