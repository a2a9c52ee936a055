"""Compiled convex distances: GJK on support functions, and the exact level's nearest-part search.

A shape is a *core* plus a swept radius ``r``: the set of points within ``r`` of the core.
Cores, in their local frame:

- ``POINT``: the origin (with ``r``, a sphere);
- ``SEGMENT``: ``z`` in ``[-h, h]`` on the local ``z`` axis, ``size = (h, 0, 0)`` (with ``r``,
  a capsule, as Coal's ``Capsule``);
- ``BOX``: half-extents ``size`` (Coal's ``Box``);
- ``CYLINDER``: radius ``size[0]``, half-length ``size[1]``, along local ``z`` (Coal's ``Cylinder``);
- ``HULL``: a convex polytope, its vertices (and the outward face planes ``n . x + o <= 0``
  that Coal's ``Convex`` keeps);
- ``REFERENCE``: a shape without a support function here (Coal's cones, ellipsoids, ...):
  every distance involving it is left to the caller.

Each shape is placed by a rotation and a translation (twelve numbers: the rotation row by
row, then the translation). :func:`_gjk` is the distance of two placed cores by GJK
(Gilbert-Johnson-Keerthi, with the closest-feature sub-algorithm of Ericson's "Real-Time
Collision Detection", 5.1.5 and 5.1.6; a hull's support found by climbing its edges),
stopped when ``|v|`` is within ``_GJK_RELATIVE * |v|`` of the best support-plane
separation ``v . w / |v|`` seen, a lower bound on the distance, which is returned (Coal's
``gjk_tolerance`` of the exact level is the same 1e-10). When rounding stalls it
first (a near-flat simplex, against a curved core), that lower bound is returned if it is
within ``_GJK_STALL`` of ``|v|``, else the element is left to the caller; a simplex that
seems to hold the origin while a separating plane is known counts as such a stall.

The signed distance of the swept shapes is the cores' less both radii (exact, also when
negative). When the cores overlap (or come within ``_TOUCH`` of each other), the depth is
computed only where it is cheap and exact: a point core inside a hull (the smallest
face-plane distance) and the half-space floor (the lowest point, by the support function);
otherwise the element is flagged for the caller (Coal's EPA). Arrays in, arrays out:
nothing here knows an ipoa type; the exact level packs itself
in :mod:`ipoa.collision.exact`.
"""

from __future__ import annotations

import math

import numpy as np

from .compiled import HAVE_NUMBA, _fill_sincos, _forward, _jit, _row_sincos, covered_below, place_axes

__all__ = [
    "BOX",
    "CYLINDER",
    "HAVE_NUMBA",
    "HULL",
    "POINT",
    "REFERENCE",
    "SEGMENT",
    "compute_candidates",
    "compute_closest",
    "compute_shape_distance",
    "is_cached",
    "warm_up",
]

POINT, SEGMENT, BOX, CYLINDER, HULL, REFERENCE = 0, 1, 2, 3, 4, 5
"""Core kinds, as the packed shape tables code them."""

_GJK_RELATIVE = 1e-10  # at the stop, |v| and the lower bound returned are this fraction of |v| apart
_GJK_ITERATIONS = 128  # a polytope pair converges in far fewer; curved cores stop on the gap
_TOUCH = 1e-12  # [m] cores closer than this count as touching: their depth needs the reference
_GJK_STALL = 1e-10  # [m] a stalled iteration whose bounds are further apart needs the reference
_FLAT = 1e-30  # squared lengths and determinants at or below this are degenerate


# --- support functions ---


@_jit(inline="always")
def _local_support(
    kind: int,
    size: np.ndarray,
    s: int,
    vertices: np.ndarray,
    neighbor_start: np.ndarray,
    neighbors: np.ndarray,
    start: int,
    dx: float,
    dy: float,
    dz: float,
) -> tuple[float, float, float, int]:
    """The point of core ``s`` farthest along local direction ``d`` [m], and for a hull its
    vertex, found by climbing the hull's edges from vertex ``start`` (a vertex of a convex
    polytope without a neighbour further along ``d`` is a farthest one).
    """
    if kind == SEGMENT:
        return 0.0, 0.0, (size[s, 0] if dz >= 0.0 else -size[s, 0]), 0
    if kind == BOX:
        return (size[s, 0] if dx >= 0.0 else -size[s, 0]), (size[s, 1] if dy >= 0.0 else -size[s, 1]), (size[s, 2] if dz >= 0.0 else -size[s, 2]), 0
    if kind == CYLINDER:
        radial = math.sqrt(dx * dx + dy * dy)
        z = size[s, 1] if dz >= 0.0 else -size[s, 1]
        if radial > 0.0:
            return size[s, 0] * dx / radial, size[s, 0] * dy / radial, z, 0
        return 0.0, 0.0, z, 0
    if kind == HULL:
        v = start
        best = vertices[v, 0] * dx + vertices[v, 1] * dy + vertices[v, 2] * dz
        moved = True
        while moved:
            moved = False
            for e in range(neighbor_start[v], neighbor_start[v + 1]):
                u = neighbors[e]
                dot = vertices[u, 0] * dx + vertices[u, 1] * dy + vertices[u, 2] * dz
                if dot > best:
                    best, v, moved = dot, u, True
        return vertices[v, 0], vertices[v, 1], vertices[v, 2], v
    return 0.0, 0.0, 0.0, 0


@_jit(inline="always")
def _support(
    pose: np.ndarray,
    i: int,
    kind: int,
    size: np.ndarray,
    s: int,
    vertices: np.ndarray,
    neighbor_start: np.ndarray,
    neighbors: np.ndarray,
    start: int,
    dx: float,
    dy: float,
    dz: float,
) -> tuple[float, float, float, int]:
    """The point of core ``s``, placed by ``pose[i]``, farthest along world direction ``d``
    [m], and its hull vertex (:func:`_local_support`).
    """
    lx = pose[i, 0] * dx + pose[i, 3] * dy + pose[i, 6] * dz
    ly = pose[i, 1] * dx + pose[i, 4] * dy + pose[i, 7] * dz
    lz = pose[i, 2] * dx + pose[i, 5] * dy + pose[i, 8] * dz
    sx, sy, sz, v = _local_support(kind, size, s, vertices, neighbor_start, neighbors, start, lx, ly, lz)
    return (
        pose[i, 0] * sx + pose[i, 1] * sy + pose[i, 2] * sz + pose[i, 9],
        pose[i, 3] * sx + pose[i, 4] * sy + pose[i, 5] * sz + pose[i, 10],
        pose[i, 6] * sx + pose[i, 7] * sy + pose[i, 8] * sz + pose[i, 11],
        v,
    )


# --- the closest point of a simplex to the origin (Ericson 5.1.5, 5.1.6) ---


@_jit(inline="always")
def _keep(W: np.ndarray, i: int, j: int) -> None:
    """Copy simplex vertex ``i`` to slot ``j``."""
    W[j, 0], W[j, 1], W[j, 2] = W[i, 0], W[i, 1], W[i, 2]


@_jit(nrt=False)
def _closest_on_triangle(W: np.ndarray, a: int, b: int, c: int) -> tuple[float, float, float, int]:
    """The point of triangle ``W[a] W[b] W[c]`` nearest the origin, and which vertices span
    its feature (bit 1: ``a``, 2: ``b``, 4: ``c``).
    """
    ax, ay, az = W[a, 0], W[a, 1], W[a, 2]
    abx, aby, abz = W[b, 0] - ax, W[b, 1] - ay, W[b, 2] - az
    acx, acy, acz = W[c, 0] - ax, W[c, 1] - ay, W[c, 2] - az
    apx, apy, apz = -ax, -ay, -az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        return ax, ay, az, 1
    bx, by, bz = W[b, 0], W[b, 1], W[b, 2]
    d3 = -(abx * bx + aby * by + abz * bz)
    d4 = -(acx * bx + acy * by + acz * bz)
    if d3 >= 0.0 and d4 <= d3:
        return bx, by, bz, 2
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        t = d1 / (d1 - d3)
        return ax + t * abx, ay + t * aby, az + t * abz, 3
    cx, cy, cz = W[c, 0], W[c, 1], W[c, 2]
    d5 = -(abx * cx + aby * cy + abz * cz)
    d6 = -(acx * cx + acy * cy + acz * cz)
    if d6 >= 0.0 and d5 <= d6:
        return cx, cy, cz, 4
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        t = d2 / (d2 - d6)
        return ax + t * acx, ay + t * acy, az + t * acz, 5
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return bx + t * (cx - bx), by + t * (cy - by), bz + t * (cz - bz), 6
    total = va + vb + vc
    if not total > _FLAT:  # a degenerate (flat) triangle: its nearest edge
        best, px, py, pz, mask = math.inf, 0.0, 0.0, 0.0, 0
        for e in range(3):
            i, j, bi, bj = (a, b, 1, 2) if e == 0 else ((b, c, 2, 4) if e == 1 else (a, c, 1, 4))
            ex, ey, ez = W[j, 0] - W[i, 0], W[j, 1] - W[i, 1], W[j, 2] - W[i, 2]
            ee = ex * ex + ey * ey + ez * ez
            t = -(W[i, 0] * ex + W[i, 1] * ey + W[i, 2] * ez) / ee if ee > _FLAT else 0.0
            t = min(max(t, 0.0), 1.0)
            x, y, z = W[i, 0] + t * ex, W[i, 1] + t * ey, W[i, 2] + t * ez
            dd = x * x + y * y + z * z
            if dd < best:
                best, px, py, pz = dd, x, y, z
                mask = bi if t == 0.0 else (bj if t == 1.0 else bi | bj)
        return px, py, pz, mask
    v = vb / total
    w = vc / total
    return ax + abx * v + acx * w, ay + aby * v + acy * w, az + abz * v + acz * w, 7


@_jit(inline="always")
def _triple(W: np.ndarray, a: int, b: int, c: int, px: float, py: float, pz: float) -> float:
    """``(W[b] - W[a]) x (W[c] - W[a]) . (p - W[a])``."""
    abx, aby, abz = W[b, 0] - W[a, 0], W[b, 1] - W[a, 1], W[b, 2] - W[a, 2]
    acx, acy, acz = W[c, 0] - W[a, 0], W[c, 1] - W[a, 1], W[c, 2] - W[a, 2]
    nx, ny, nz = aby * acz - abz * acy, abz * acx - abx * acz, abx * acy - aby * acx
    return nx * (px - W[a, 0]) + ny * (py - W[a, 1]) + nz * (pz - W[a, 2])


@_jit(nrt=False)
def _reduce(W: np.ndarray, n: int) -> tuple[float, float, float, int]:
    """The point of the simplex ``W[:n]`` nearest the origin; ``W`` is reduced in place to the
    vertices of its feature, whose count is returned (4: the origin is inside).
    """
    if n == 1:
        return W[0, 0], W[0, 1], W[0, 2], 1
    if n == 2:
        ax, ay, az = W[0, 0], W[0, 1], W[0, 2]
        ex, ey, ez = W[1, 0] - ax, W[1, 1] - ay, W[1, 2] - az
        ee = ex * ex + ey * ey + ez * ez
        t = -(ax * ex + ay * ey + az * ez) / ee if ee > _FLAT else 0.0
        if t <= 0.0:
            return ax, ay, az, 1
        if t >= 1.0:
            _keep(W, 1, 0)
            return W[0, 0], W[0, 1], W[0, 2], 1
        return ax + t * ex, ay + t * ey, az + t * ez, 2
    if n == 3:
        px, py, pz, mask = _closest_on_triangle(W, 0, 1, 2)
        m = 0
        for i in range(3):
            if mask & (1 << i):
                _keep(W, i, m)
                m += 1
        return px, py, pz, m
    # A tetrahedron: the nearest of the faces the origin is outside of (every face when flat).
    volume = _triple(W, 0, 1, 2, W[3, 0], W[3, 1], W[3, 2])
    flat = abs(volume) <= _FLAT
    best, bx, by, bz, bmask = math.inf, 0.0, 0.0, 0.0, 0
    for f in range(4):
        if f == 0:
            a, b, c, d = 0, 1, 2, 3
        elif f == 1:
            a, b, c, d = 0, 1, 3, 2
        elif f == 2:
            a, b, c, d = 0, 2, 3, 1
        else:
            a, b, c, d = 1, 2, 3, 0
        side_origin = _triple(W, a, b, c, 0.0, 0.0, 0.0)
        side_d = _triple(W, a, b, c, W[d, 0], W[d, 1], W[d, 2])
        if flat or side_origin * side_d < 0.0:
            px, py, pz, mask = _closest_on_triangle(W, a, b, c)
            dd = px * px + py * py + pz * pz
            if dd < best:
                best, bx, by, bz = dd, px, py, pz
                bmask = 0
                for bit in range(3):
                    if mask & (1 << bit):
                        bmask |= 1 << (a if bit == 0 else (b if bit == 1 else c))
    if bmask == 0:
        return 0.0, 0.0, 0.0, 4
    m = 0
    for i in range(4):
        if bmask & (1 << i):
            _keep(W, i, m)
            m += 1
    return bx, by, bz, m


# --- GJK ---


@_jit(nrt=False)
def _gjk(
    pose: np.ndarray,
    i: int,
    ka: int,
    sa: int,
    j: int,
    kb: int,
    sb: int,
    size: np.ndarray,
    vertex_start: np.ndarray,
    vertices: np.ndarray,
    neighbor_start: np.ndarray,
    neighbors: np.ndarray,
    W: np.ndarray,
) -> tuple[float, float, bool]:
    """Distance of core ``sa`` placed by ``pose[i]`` and core ``sb`` placed by ``pose[j]`` [m]:
    ``(distance, upper, refer)``. ``refer`` when the cores overlap or touch (closer than
    ``_TOUCH``; then ``upper`` is 0), or when rounding stalls the iteration with its bounds
    more than ``_GJK_STALL`` apart or without a separating plane (then ``upper`` is ``|v|``):
    the caller asks the reference; ``upper`` bounds the distance from above. ``W (4, 3)`` is scratch space for
    the simplex.
    """
    va, vb = vertex_start[sa], vertex_start[sb]  # the climbs start where the last one ended
    vx, vy, vz = pose[i, 9] - pose[j, 9], pose[i, 10] - pose[j, 10], pose[i, 11] - pose[j, 11]
    if vx * vx + vy * vy + vz * vz <= _FLAT:
        vx, vy, vz = 1.0, 0.0, 0.0
    px, py, pz, va = _support(pose, i, ka, size, sa, vertices, neighbor_start, neighbors, va, -vx, -vy, -vz)
    qx, qy, qz, vb = _support(pose, j, kb, size, sb, vertices, neighbor_start, neighbors, vb, vx, vy, vz)
    vx, vy, vz = px - qx, py - qy, pz - qz
    W[0, 0], W[0, 1], W[0, 2] = vx, vy, vz
    n = 1
    vv = vx * vx + vy * vy + vz * vz
    lower = 0.0  # the best lower bound so far: the support planes' separation
    for _ in range(_GJK_ITERATIONS):
        if vv <= _TOUCH * _TOUCH:
            return 0.0, 0.0, True
        px, py, pz, va = _support(pose, i, ka, size, sa, vertices, neighbor_start, neighbors, va, -vx, -vy, -vz)
        qx, qy, qz, vb = _support(pose, j, kb, size, sb, vertices, neighbor_start, neighbors, vb, vx, vy, vz)
        wx, wy, wz = px - qx, py - qy, pz - qz
        vw = vx * wx + vy * wy + vz * wz
        norm = math.sqrt(vv)
        if vw > 0.0:
            lower = max(lower, vw / norm)
        if norm - lower <= _GJK_RELATIVE * norm:
            return lower, norm, False
        W[n, 0], W[n, 1], W[n, 2] = wx, wy, wz
        n += 1
        x, y, z, n = _reduce(W, n)
        if n == 4:
            if lower > 0.0:  # a separating plane is known: a flat simplex misread by rounding
                break
            return 0.0, 0.0, True
        nv = x * x + y * y + z * z
        if nv >= vv:  # no progress (rounding)
            break
        vx, vy, vz, vv = x, y, z, nv
    norm = math.sqrt(vv)
    if lower <= 0.0:  # no separating plane found: |v| bounds the distance from above
        return 0.0, norm, True
    if norm - lower <= _GJK_STALL:
        return lower, norm, False  # the support planes' separation: a lower bound, close enough
    return lower, norm, True


@_jit(inline="always")
def _point_in_hull(pose: np.ndarray, i: int, s: int, plane_start: np.ndarray, planes: np.ndarray, x: float, y: float, z: float) -> float:
    """Largest face-plane distance ``n . p + o`` of world point ``p`` from hull ``s`` placed by
    ``pose[i]`` [m]: at most 0 when it is inside, and then minus its depth.
    """
    tx, ty, tz = x - pose[i, 9], y - pose[i, 10], z - pose[i, 11]
    lx = pose[i, 0] * tx + pose[i, 3] * ty + pose[i, 6] * tz
    ly = pose[i, 1] * tx + pose[i, 4] * ty + pose[i, 7] * tz
    lz = pose[i, 2] * tx + pose[i, 5] * ty + pose[i, 8] * tz
    most = -math.inf
    for f in range(plane_start[s], plane_start[s + 1]):
        most = max(most, planes[f, 0] * lx + planes[f, 1] * ly + planes[f, 2] * lz + planes[f, 3])
    return most


@_jit(nrt=False)
def _shape_distance(
    pose: np.ndarray,
    i: int,
    sa: int,
    j: int,
    sb: int,
    kind: np.ndarray,
    size: np.ndarray,
    sweep: np.ndarray,
    vertex_start: np.ndarray,
    vertices: np.ndarray,
    neighbor_start: np.ndarray,
    neighbors: np.ndarray,
    plane_start: np.ndarray,
    planes: np.ndarray,
    W: np.ndarray,
) -> tuple[float, bool]:
    """Signed distance of shapes ``sa`` (placed by ``pose[i]``) and ``sb`` (``pose[j]``) [m],
    or ``(upper, True)`` when it needs the reference: then ``upper`` is an upper bound on it
    (``inf`` when none is known).
    """
    ka, kb = kind[sa], kind[sb]
    radii = sweep[sa] + sweep[sb]
    if ka == REFERENCE or kb == REFERENCE:
        return math.inf, True
    distance, upper, refer = _gjk(pose, i, ka, sa, j, kb, sb, size, vertex_start, vertices, neighbor_start, neighbors, W)
    if refer and (kb == POINT and ka == HULL or ka == POINT and kb == HULL):
        # A point in a hull: minus its nearest face plane (outside, that is only a lower bound).
        if kb == POINT:
            inside = _point_in_hull(pose, i, sa, plane_start, planes, pose[j, 9], pose[j, 10], pose[j, 11])
        else:
            inside = _point_in_hull(pose, j, sb, plane_start, planes, pose[i, 9], pose[i, 10], pose[i, 11])
        if inside <= 0.0:
            return inside - radii, False
    if refer:
        return upper - radii, True
    return distance - radii, False


@_jit(nrt=False)
def _floor_distance(
    pose: np.ndarray,
    i: int,
    s: int,
    kind: np.ndarray,
    size: np.ndarray,
    sweep: np.ndarray,
    vertex_start: np.ndarray,
    vertices: np.ndarray,
    neighbor_start: np.ndarray,
    neighbors: np.ndarray,
    height: float,
) -> tuple[float, bool]:
    """Signed distance of shape ``s`` placed by ``pose[i]`` to the half-space ``z <= height``
    (its lowest point's height above it, less its radius) [m]; ``(inf, True)`` for a
    ``REFERENCE`` shape.
    """
    k = kind[s]
    if k == REFERENCE:
        return math.inf, True
    _, _, z, _ = _support(pose, i, k, size, s, vertices, neighbor_start, neighbors, vertex_start[s], 0.0, 0.0, -1.0)
    return z - height - sweep[s], False


@_jit
def compute_shape_distance(
    pose: np.ndarray,
    sa: int,
    sb: int,
    kind: np.ndarray,
    size: np.ndarray,
    sweep: np.ndarray,
    vertex_start: np.ndarray,
    vertices: np.ndarray,
    neighbor_start: np.ndarray,
    neighbors: np.ndarray,
    plane_start: np.ndarray,
    planes: np.ndarray,
) -> tuple[float, bool]:
    """Signed distance of shape ``sa`` placed by ``pose[0]`` and shape ``sb`` placed by
    ``pose[1]`` [m], and whether it needs the reference (then the distance is an upper bound,
    or ``inf``); ``sb = -1`` is the floor ``z <= pose[1, 11]``. The shape tables are those of
    :func:`compute_closest`.
    """
    if sb < 0:
        return _floor_distance(pose, 0, sa, kind, size, sweep, vertex_start, vertices, neighbor_start, neighbors, pose[1, 11])
    W = np.empty((4, 3))
    return _shape_distance(pose, 0, sa, 1, sb, kind, size, sweep, vertex_start, vertices, neighbor_start, neighbors, plane_start, planes, W)


# --- the exact level's nearest-part search ---


@_jit(inline="always")
def place_frames(
    q: np.ndarray,
    m: int,
    fk_rotation: np.ndarray,
    fk_translation: np.ndarray,
    fk_prismatic: np.ndarray,
    slot_start: np.ndarray,
    slot_local: np.ndarray,
    point_slot: np.ndarray,
    slots: np.ndarray,
    sines: np.ndarray,
    cosines: np.ndarray,
    frame: np.ndarray,
) -> None:
    """The world placement of every capsule frame at configuration ``q[m]`` [rad], into
    ``frame (C, 12)`` (rotation row by row, then the origin [m]), by the chain walk of the
    packed kinematics (four points a capsule: its origin and the tips of its unit axes,
    ``point_slot``); ``slots (U, 3)`` is scratch space for the walk's points, ``sines`` and
    ``cosines`` ``(1, dof)`` for the joints'.
    """
    _row_sincos(q, m, sines, cosines)
    _forward(q, m, sines, cosines, 0, fk_rotation, fk_translation, fk_prismatic, slot_start, slot_local, slots, False, slots, slots)
    frames_from_points(slots, point_slot, frame)


@_jit(inline="always")
def frames_from_points(slots: np.ndarray, frame_slot: np.ndarray, frame: np.ndarray) -> None:
    """Capsule frames ``frame (H, 12)`` (rotation row by row, then the origin [m]) from the
    points ``slots (U, 3)`` of a chain walk: ``frame_slot (4H,)`` holds each frame's origin
    and the tips of its unit axes.
    """
    for c in range(len(frame_slot) // 4):
        u = frame_slot[4 * c]
        ox, oy, oz = slots[u, 0], slots[u, 1], slots[u, 2]
        for col in range(3):
            v = frame_slot[4 * c + 1 + col]
            frame[c, col] = slots[v, 0] - ox
            frame[c, 3 + col] = slots[v, 1] - oy
            frame[c, 6 + col] = slots[v, 2] - oz
        frame[c, 9], frame[c, 10], frame[c, 11] = ox, oy, oz


@_jit(inline="always")
def bound_rows(
    k: int,
    configuration: int,
    frame: np.ndarray,
    pose: np.ndarray,
    centre: np.ndarray,
    stamp: np.ndarray,
    order: np.ndarray,
    bounds: np.ndarray,
    part_capsule: np.ndarray,
    part_rotation: np.ndarray,
    part_translation: np.ndarray,
    part_centre: np.ndarray,
    part_radius: np.ndarray,
    pair_kind: np.ndarray,
    pair_centre: np.ndarray,
    pair_radius: np.ndarray,
    row_start: np.ndarray,
    row_a: np.ndarray,
    row_b: np.ndarray,
    floor_height: float,
) -> int:
    """The candidate rows of pair ``k`` at the configuration whose capsule frames are
    ``frame (C, 12)`` [m], sorted by their enclosing-ball bounds [m] (-inf when the pair
    has a single row; ties in row order) into ``order`` and ``bounds`` (scratch space for as
    many rows as a pair has); returns how many rows. The parts they need are placed into
    ``pose`` (and their balls' centres into ``centre``) unless ``stamp`` says they were at
    this ``configuration`` (a number that changes with the frames) already. The tables as
    :func:`compute_closest`'s.
    """
    r0, r1 = row_start[k], row_start[k + 1]
    count = r1 - r0
    for r in range(r0, r1):
        for p in (row_a[r], row_b[r]):
            if p < 0 or stamp[p] == configuration:
                continue
            stamp[p] = configuration
            c = part_capsule[p]
            for row in range(3):
                f0, f1, f2 = frame[c, 3 * row], frame[c, 3 * row + 1], frame[c, 3 * row + 2]
                for col in range(3):
                    pose[p, 3 * row + col] = f0 * part_rotation[p, 0, col] + f1 * part_rotation[p, 1, col] + f2 * part_rotation[p, 2, col]
                pose[p, 9 + row] = f0 * part_translation[p, 0] + f1 * part_translation[p, 1] + f2 * part_translation[p, 2] + frame[c, 9 + row]
                centre[p, row] = f0 * part_centre[p, 0] + f1 * part_centre[p, 1] + f2 * part_centre[p, 2] + frame[c, 9 + row]
        a, b = row_a[r], row_b[r]
        if count == 1:
            bound = -math.inf
        elif pair_kind[k] == 1:
            bound = centre[a, 2] - part_radius[a] - floor_height
        elif pair_kind[k] == 2:
            gx, gy, gz = centre[a, 0] - centre[b, 0], centre[a, 1] - centre[b, 1], centre[a, 2] - centre[b, 2]
            bound = math.sqrt(gx * gx + gy * gy + gz * gz) - part_radius[a] - part_radius[b]
        else:
            gx, gy, gz = centre[a, 0] - pair_centre[k, 0], centre[a, 1] - pair_centre[k, 1], centre[a, 2] - pair_centre[k, 2]
            bound = math.sqrt(gx * gx + gy * gy + gz * gz) - part_radius[a] - pair_radius[k]
        # Insertion into the rows sorted by bound (stable: ties keep row order).
        n = r - r0
        while n > 0 and bounds[n - 1] > bound:
            bounds[n] = bounds[n - 1]
            order[n] = order[n - 1]
            n -= 1
        bounds[n] = bound
        order[n] = r
    return count


@_jit(inline="always")
def nearest_row(
    k: int,
    count: int,
    order: np.ndarray,
    bounds: np.ndarray,
    pose: np.ndarray,
    W: np.ndarray,
    n_parts: int,
    kind: np.ndarray,
    size: np.ndarray,
    sweep: np.ndarray,
    vertex_start: np.ndarray,
    vertices: np.ndarray,
    neighbor_start: np.ndarray,
    neighbors: np.ndarray,
    plane_start: np.ndarray,
    planes: np.ndarray,
    pair_kind: np.ndarray,
    pair_obstacle: np.ndarray,
    row_a: np.ndarray,
    row_b: np.ndarray,
    floor_height: float,
    flag_row: np.ndarray,
    flag_pose: np.ndarray,
    flags: int,
) -> tuple[float, int, int]:
    """The smallest signed distance (before the margin) over the ``count`` rows of pair
    ``k`` that :func:`bound_rows` sorted into ``order`` and ``bounds`` [m], its parts placed
    by ``pose`` (the obstacles after the ``n_parts`` parts): a row whose bound is not below
    the best distance so far (or an upper bound of a row left to the reference) is skipped,
    the decisions of the Coal loop. Rows left to the reference are appended to
    ``flag_row`` and ``flag_pose`` (the first part's twelve numbers, then the second's,
    zeros for an obstacle or the floor) from index ``flags``. ``W (4, 3)`` is the GJK's
    scratch space; the tables as :func:`compute_closest`'s.

    Returns:
        ``(best, nearest, flags)``: the smallest distance over the rows computed (``inf``
        when none was), its row (-1 if none), and the count of flagged rows after these.
    """
    best = math.inf
    nearest = -1
    skip_at = math.inf
    for n in range(count):
        if bounds[n] >= min(best, skip_at):
            continue
        r = order[n]
        a, b = row_a[r], row_b[r]
        if pair_kind[k] == 1:
            d, refer = _floor_distance(pose, a, a, kind, size, sweep, vertex_start, vertices, neighbor_start, neighbors, floor_height)
        elif pair_kind[k] == 2:
            d, refer = _shape_distance(pose, a, a, b, b, kind, size, sweep, vertex_start, vertices, neighbor_start, neighbors, plane_start, planes, W)
        else:
            o = n_parts + pair_obstacle[k]
            d, refer = _shape_distance(pose, a, a, o, o, kind, size, sweep, vertex_start, vertices, neighbor_start, neighbors, plane_start, planes, W)
        if refer:
            flag_row[flags] = r
            for e in range(12):
                flag_pose[flags, e] = pose[a, e]
                flag_pose[flags, 12 + e] = pose[b, e] if b >= 0 else 0.0
            flags += 1
            skip_at = min(skip_at, d)
        elif d < best:
            best = d
            nearest = r
    return best, nearest, flags


@_jit(inline="always")
def most_rows(row_start: np.ndarray) -> int:
    """The most candidate rows any pair has (the size of :func:`bound_rows`' scratch)."""
    most = 0
    for k in range(len(row_start) - 1):
        most = max(most, row_start[k + 1] - row_start[k])
    return most


@_jit(inline="always")
def nearest_part(
    k: int,
    configuration: int,
    frame: np.ndarray,
    parts: tuple,
    shapes: tuple,
    pair_tables: tuple,
    search: tuple,
    flag_row: np.ndarray,
    flag_pose: np.ndarray,
    flags: int,
) -> tuple[float, int, int]:
    """:func:`nearest_row` of pair ``k`` after :func:`bound_rows`, for the capsule frames
    ``frame`` of configuration number ``configuration``: the tables grouped as
    :func:`_closest_elements` packs them, ``search = (pose, centre, stamp, W, order,
    bounds)`` their scratch space; rows left to the reference go to ``flag_row`` and
    ``flag_pose`` from index ``flags``. Returns :func:`nearest_row`'s ``(best, nearest,
    flags)``.
    """
    part_capsule, part_rotation, part_translation, part_centre, part_radius = parts
    kind, size, sweep, vertex_start, vertices, neighbor_start, neighbors, plane_start, planes = shapes
    pair_kind, pair_obstacle, pair_centre, pair_radius, row_start, row_a, row_b, floor_height = pair_tables
    pose, centre, stamp, W, order, bounds = search
    count = bound_rows(
        k,
        configuration,
        frame,
        pose,
        centre,
        stamp,
        order,
        bounds,
        part_capsule,
        part_rotation,
        part_translation,
        part_centre,
        part_radius,
        pair_kind,
        pair_centre,
        pair_radius,
        row_start,
        row_a,
        row_b,
        floor_height,
    )
    return nearest_row(
        k,
        count,
        order,
        bounds,
        pose,
        W,
        len(part_capsule),
        kind,
        size,
        sweep,
        vertex_start,
        vertices,
        neighbor_start,
        neighbors,
        plane_start,
        planes,
        pair_kind,
        pair_obstacle,
        row_a,
        row_b,
        floor_height,
        flag_row,
        flag_pose,
        flags,
    )


@_jit
def _closest_elements(
    q: np.ndarray,
    frames: np.ndarray,
    frame_index: np.ndarray,
    rows: np.ndarray,
    pairs: np.ndarray,
    fk_rotation: np.ndarray,
    fk_translation: np.ndarray,
    fk_prismatic: np.ndarray,
    slot_start: np.ndarray,
    slot_local: np.ndarray,
    point_slot: np.ndarray,
    part_capsule: np.ndarray,
    part_rotation: np.ndarray,
    part_translation: np.ndarray,
    part_centre: np.ndarray,
    part_radius: np.ndarray,
    kind: np.ndarray,
    size: np.ndarray,
    sweep: np.ndarray,
    vertex_start: np.ndarray,
    vertices: np.ndarray,
    neighbor_start: np.ndarray,
    neighbors: np.ndarray,
    plane_start: np.ndarray,
    planes: np.ndarray,
    obstacle_pose: np.ndarray,
    pair_kind: np.ndarray,
    pair_obstacle: np.ndarray,
    pair_centre: np.ndarray,
    pair_radius: np.ndarray,
    row_start: np.ndarray,
    row_a: np.ndarray,
    row_b: np.ndarray,
    floor_height: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """:func:`compute_closest` and :func:`compute_closest_at`: with ``rows`` (one an element),
    element ``m``'s capsule frames are ``frames[rows[m], frame_index[c]]`` (the capsules
    ``c`` with ``frame_index[c] >= 0``); without (empty ``rows``), they are placed from
    ``q[m]`` by the chain walk.
    """
    M = len(pairs)
    P = len(part_capsule)
    given = len(rows) > 0
    C = len(frame_index) if given else len(point_slot) // 4
    slots = np.empty((slot_local.shape[0], 3))
    sines, cosines = np.empty((1, q.shape[1])), np.empty((1, q.shape[1]))
    frame = np.empty((C, 12))
    pose = np.empty((P + len(obstacle_pose), 12))
    centre = np.empty((P, 3))
    stamp = np.full(P, -1, dtype=np.int64)
    W = np.empty((4, 3))
    most = most_rows(row_start)
    order = np.empty(most, dtype=np.int64)
    bounds = np.empty(most)
    total = 0
    for m in range(M):
        total += row_start[pairs[m] + 1] - row_start[pairs[m]]
    flag_element = np.empty(total, dtype=np.int64)
    flag_row = np.empty(total, dtype=np.int64)
    flag_pose = np.empty((total, 24))
    best = np.full(M, math.inf)
    nearest = np.full(M, -1, dtype=np.int64)
    for o in range(len(obstacle_pose)):
        for e in range(12):
            pose[P + o, e] = obstacle_pose[o, e]
    shapes = (kind, size, sweep, vertex_start, vertices, neighbor_start, neighbors, plane_start, planes)
    parts = (part_capsule, part_rotation, part_translation, part_centre, part_radius)
    pair_tables = (pair_kind, pair_obstacle, pair_centre, pair_radius, row_start, row_a, row_b, floor_height)
    chain = (fk_rotation, fk_translation, fk_prismatic, slot_start, slot_local, point_slot)
    out = (best, nearest, flag_element, flag_row, flag_pose)
    scratch = (slots, sines, cosines, frame, pose, centre, stamp, W, order, bounds)
    flags = _closest_loop(q, frames, frame_index, rows, pairs, chain, parts, shapes, pair_tables, out, scratch)
    return best, nearest, flag_element, flag_row, flag_pose, flags


@_jit(nrt=False)
def _closest_loop(
    q: np.ndarray,
    frames: np.ndarray,
    frame_index: np.ndarray,
    rows: np.ndarray,
    pairs: np.ndarray,
    chain: tuple,
    parts: tuple,
    shapes: tuple,
    pair_tables: tuple,
    out: tuple,
    scratch: tuple,
) -> int:
    """:func:`_closest_elements`' loop over the elements, compiled without reference counting
    (see ``compiled._jit``), the arguments grouped as it packs them; returns the count of
    flagged rows.
    """
    fk_rotation, fk_translation, fk_prismatic, slot_start, slot_local, point_slot = chain
    best, nearest, flag_element, flag_row, flag_pose = out
    slots, sines, cosines, frame, pose, centre, stamp, W, order, bounds = scratch
    search = (pose, centre, stamp, W, order, bounds)
    M = len(pairs)
    given = len(rows) > 0
    C = frame.shape[0]
    flags = 0
    configuration = -1
    dof = q.shape[1]
    for m in range(M):
        same = m > 0
        if given:
            same = same and rows[m] == rows[m - 1]
        elif same:
            for d in range(dof):
                if q[m, d] != q[m - 1, d]:
                    same = False
                    break
        if not same:
            configuration += 1
            if given:
                for c in range(C):
                    if frame_index[c] >= 0:
                        for e in range(12):
                            frame[c, e] = frames[rows[m], frame_index[c], e]
            else:
                place_frames(q, m, fk_rotation, fk_translation, fk_prismatic, slot_start, slot_local, point_slot, slots, sines, cosines, frame)
        before = flags
        best[m], nearest[m], flags = nearest_part(pairs[m], configuration, frame, parts, shapes, pair_tables, search, flag_row, flag_pose, flags)
        for f in range(before, flags):
            flag_element[f] = m
    return flags


@_jit
def compute_closest(
    q: np.ndarray,
    pairs: np.ndarray,
    fk_rotation: np.ndarray,
    fk_translation: np.ndarray,
    fk_prismatic: np.ndarray,
    slot_start: np.ndarray,
    slot_local: np.ndarray,
    point_slot: np.ndarray,
    part_capsule: np.ndarray,
    part_rotation: np.ndarray,
    part_translation: np.ndarray,
    part_centre: np.ndarray,
    part_radius: np.ndarray,
    kind: np.ndarray,
    size: np.ndarray,
    sweep: np.ndarray,
    vertex_start: np.ndarray,
    vertices: np.ndarray,
    neighbor_start: np.ndarray,
    neighbors: np.ndarray,
    plane_start: np.ndarray,
    planes: np.ndarray,
    obstacle_pose: np.ndarray,
    pair_kind: np.ndarray,
    pair_obstacle: np.ndarray,
    pair_centre: np.ndarray,
    pair_radius: np.ndarray,
    row_start: np.ndarray,
    row_a: np.ndarray,
    row_b: np.ndarray,
    floor_height: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """``ExactModel._closest``: the signed distances (before the margin) of elements
    ``(q[m], pairs[m])`` [m], the rows that give them, and the rows left to the reference.

    The capsule frames come from the chain walk of the packed kinematics (four points a
    capsule: its origin and the tips of its unit axes, ``point_slot``), the parts
    (``P`` of them, shapes ``0..P-1``; the obstacles are shapes ``P..P+O-1``, placed by
    ``obstacle_pose (O, 12)``) from their frames. An element's candidate rows (pair ``k``:
    ``row_start[k]`` to ``row_start[k + 1]``; part ``row_a`` against part ``row_b``, or the
    pair's obstacle or the floor where ``row_b`` is -1) are visited by their enclosing-ball
    bound (-inf when the pair has a single row), ties in row order, and a row whose bound
    is not below the element's best so far (or an upper bound of a row left to the
    reference) is skipped: the decisions of the Coal loop. Consecutive elements at the same
    configuration share its placements.

    Args:
        q: Configurations, one an element ``(M, dof)`` [rad].
        pairs: The elements' pair indices ``(M,)``.
        fk_rotation: Chain walk (``ChainKinematics.packed``): folded joint rotations.
        fk_translation: Folded joint translations [m].
        fk_prismatic: Which joints are prismatic.
        slot_start: Where each joint's point slots start.
        slot_local: The slots' local coordinates [m].
        point_slot: Each point's slot: four a capsule frame (origin, unit x, y, z tips).
        part_capsule: Per part, its capsule (frame).
        part_rotation: Per part, its rotation in the capsule frame ``(P, 3, 3)``.
        part_translation: Per part, its translation in the capsule frame ``(P, 3)`` [m].
        part_centre: Per part, its enclosing ball's centre in the capsule frame [m].
        part_radius: Per part, that ball's radius [m].
        kind: Per shape, its core (``POINT`` ... ``REFERENCE``).
        size: Per shape, its core's dimensions ``(S, 3)`` [m] (see the module).
        sweep: Per shape, its swept radius [m].
        vertex_start: Per shape, where its hull's vertices start in ``vertices``
            (``vertex_start[s + 1]`` ends them).
        vertices: Hull vertices, each in its shape's frame ``(V, 3)`` [m].
        neighbor_start: Per vertex, where its edge neighbours start in ``neighbors``.
        neighbors: Edge neighbours (vertex indices into ``vertices``).
        plane_start: Per shape, where its hull's face planes start in ``planes``.
        planes: Face planes ``(n, o)``, inside where ``n . x + o <= 0`` ``(F, 4)``.
        obstacle_pose: Per obstacle, its placement ``(O, 12)``.
        pair_kind: Per pair, 0 obstacle, 1 floor, 2 self.
        pair_obstacle: Per pair, its obstacle's index (obstacle pairs).
        pair_centre: Per pair, the centre of its obstacle's enclosing ball ``(K, 3)`` [m].
        pair_radius: Per pair, that ball's radius [m].
        row_start: Per pair, where its candidate rows start (``K + 1`` entries).
        row_a: Per row, the part on the first body.
        row_b: Per row, the part on the second body (self pairs), else -1.
        floor_height: The floor's height [m].

    Returns:
        ``(best, nearest, flag_element, flag_row, flag_pose, flags)``: per element its
        smallest distance over the rows computed (``inf`` when none was) and that row (-1 if
        none); rows ``flag_row[:flags]`` of elements ``flag_element[:flags]`` need the
        reference, their parts placed by ``flag_pose[:flags]`` (the first part's twelve
        numbers, then the second's, zeros for an obstacle or the floor).
    """
    return _closest_elements(
        q,
        np.empty((0, 0, 12)),
        np.empty(0, dtype=np.int64),
        np.empty(0, dtype=np.int64),
        pairs,
        fk_rotation,
        fk_translation,
        fk_prismatic,
        slot_start,
        slot_local,
        point_slot,
        part_capsule,
        part_rotation,
        part_translation,
        part_centre,
        part_radius,
        kind,
        size,
        sweep,
        vertex_start,
        vertices,
        neighbor_start,
        neighbors,
        plane_start,
        planes,
        obstacle_pose,
        pair_kind,
        pair_obstacle,
        pair_centre,
        pair_radius,
        row_start,
        row_a,
        row_b,
        floor_height,
    )


@_jit
def compute_closest_at(
    frames: np.ndarray,
    frame_index: np.ndarray,
    rows: np.ndarray,
    pairs: np.ndarray,
    part_capsule: np.ndarray,
    part_rotation: np.ndarray,
    part_translation: np.ndarray,
    part_centre: np.ndarray,
    part_radius: np.ndarray,
    kind: np.ndarray,
    size: np.ndarray,
    sweep: np.ndarray,
    vertex_start: np.ndarray,
    vertices: np.ndarray,
    neighbor_start: np.ndarray,
    neighbors: np.ndarray,
    plane_start: np.ndarray,
    planes: np.ndarray,
    obstacle_pose: np.ndarray,
    pair_kind: np.ndarray,
    pair_obstacle: np.ndarray,
    pair_centre: np.ndarray,
    pair_radius: np.ndarray,
    row_start: np.ndarray,
    row_a: np.ndarray,
    row_b: np.ndarray,
    floor_height: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """:func:`compute_closest` of elements at configurations whose capsule frames are known
    already: element ``m`` at the frames ``frames[rows[m]]`` ``(N, H, 12)``
    (:func:`compute_body_points_and_frames`' of ``q``; capsule ``c``'s is number
    ``frame_index[c]``, ``(C,)``, -1 for capsules without, which no element's pair may
    have), the same numbers as ``compute_closest(q[rows], pairs, ...)`` without walking the
    chain again (the arguments after ``pairs``: ``compute_closest``'s after ``point_slot``).
    """
    return _closest_elements(
        np.empty((0, 0)),
        frames,
        frame_index,
        rows,
        pairs,
        np.empty((0, 3, 3)),
        np.empty((0, 3)),
        np.empty(0, dtype=np.bool_),
        np.empty(0, dtype=np.int64),
        np.empty((0, 3)),
        np.empty(0, dtype=np.int64),
        part_capsule,
        part_rotation,
        part_translation,
        part_centre,
        part_radius,
        kind,
        size,
        sweep,
        vertex_start,
        vertices,
        neighbor_start,
        neighbors,
        plane_start,
        planes,
        obstacle_pose,
        pair_kind,
        pair_obstacle,
        pair_centre,
        pair_radius,
        row_start,
        row_a,
        row_b,
        floor_height,
    )


@_jit
def compute_body_points_and_frames(
    q: np.ndarray,
    fk_rotation: np.ndarray,
    fk_translation: np.ndarray,
    fk_prismatic: np.ndarray,
    slot_start: np.ndarray,
    slot_local: np.ndarray,
    point_slot: np.ndarray,
    frame_slot: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``compute_body_points`` of ``ipoa.kernels.compiled`` (the capsule axes ``(N, C, 6)``
    and the tip ``(N, 3)`` [m], ``point_slot (2C + 1,)``) and :func:`place_frames`' frames
    ``(N, H, 12)`` of ``H`` capsules (``frame_slot (4H,)``: each one's origin and unit axis
    tips) of the configurations ``q (N, dof)``, in one chain walk over a table that holds
    both sets of points (``ChainKinematics.packed_with``): the same numbers as the two walks.
    """
    N = q.shape[0]
    C = (point_slot.shape[0] - 1) // 2
    H = frame_slot.shape[0] // 4
    seg = np.empty((N, C, 6))
    tip = np.empty((N, 3))
    frames = np.empty((N, H, 12))
    slots = np.empty((slot_local.shape[0], 3))
    sines, cosines = np.empty((N, q.shape[1])), np.empty((N, q.shape[1]))
    _fill_sincos(q, sines, cosines)
    for k in range(N):
        _forward(q, k, sines, cosines, k, fk_rotation, fk_translation, fk_prismatic, slot_start, slot_local, slots, False, slots, slots)
        place_axes(slots, point_slot, seg, tip, k)
        frames_from_points(slots, frame_slot, frames[k])
    return seg, tip, frames


# --- the candidates of a motion's exact minimum (ExactModel.pair_minima) ---


@_jit
def compute_candidates(
    clearance: np.ndarray, covered: np.ndarray, looseness: np.ndarray, band: float, floor: float
) -> tuple[float, np.ndarray, np.ndarray]:
    """The elements of ``clearance (N, P)`` [m] that the exact level may change in a search
    for the smallest clearance: those of covered pairs (``covered (P,)``) under a bound.

    The bound is the larger of ``floor`` and ``min(clearance + looseness) + band`` (the
    smallest clearance the geometry can have, per :attr:`ExactModel.pair_looseness`, plus
    ``band``) [m].

    Returns:
        ``(bound, index, rest)``: the bound [m]; the flat indices (``n * P + k``, ascending)
        of the covered elements under it; per pair, the smallest clearance of its other
        elements ``(P,)`` [m] (``inf`` if none).
    """
    N, P = clearance.shape
    low = math.inf
    for n in range(N):
        for k in range(P):
            low = min(low, clearance[n, k] + looseness[k])
    bound = max(floor, low + band)
    rest = np.full(P, math.inf)
    for n in range(N):
        for k in range(P):
            c = clearance[n, k]
            if not (covered[k] and c < bound) and c < rest[k]:
                rest[k] = c
    return bound, covered_below(clearance, covered, bound), rest


def is_cached() -> bool:
    """Whether numba's cache holds :func:`compute_closest`, :func:`compute_closest_at`,
    :func:`compute_body_points_and_frames`, :func:`compute_shape_distance` and
    :func:`compute_candidates` for this source (False without numba, or when they are
    compiled in memory).
    """
    if not HAVE_NUMBA:
        return False
    try:
        return all(
            bool(kernel._cache._cache_file._load_index())
            for kernel in (compute_closest, compute_closest_at, compute_body_points_and_frames, compute_shape_distance, compute_candidates)
        )
    except AttributeError:  # no cache (compiled in memory), or numba's internals moved
        return False


def warm_up() -> float:
    """Compile (or load from numba's cache) the kernels :func:`is_cached` names on a tiny
    problem; the time it took [s] (0 without numba).
    """
    import time

    if not HAVE_NUMBA:
        return 0.0
    started = time.perf_counter()
    i64 = np.int64
    kind = np.array([HULL, POINT], dtype=i64)
    size = np.zeros((2, 3))
    sweep = np.array([0.0, 0.1])
    vertex_start = np.array([0, 4, 4], dtype=i64)
    vertices = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    neighbor_start = np.array([0, 3, 6, 9, 12], dtype=i64)  # a tetrahedron: every vertex sees the others
    neighbors = np.array([1, 2, 3, 0, 2, 3, 0, 1, 3, 0, 1, 2], dtype=i64)
    plane_start = np.array([0, 0, 0], dtype=i64)
    planes = np.zeros((0, 4))
    pose = np.zeros((2, 12))
    pose[:, 0] = pose[:, 4] = pose[:, 8] = 1.0
    pose[1, 9] = 2.0
    compute_shape_distance(pose, 0, 1, kind, size, sweep, vertex_start, vertices, neighbor_start, neighbors, plane_start, planes)
    chain = (np.zeros((1, 3, 3)), np.zeros((1, 3)), np.zeros(1, dtype=np.bool_), np.array([0, 4, 4], dtype=i64), np.eye(4, 3))
    parts_and_pairs = (
        np.zeros(1, dtype=i64),
        np.eye(3)[None].copy(),
        np.zeros((1, 3)),
        np.zeros((1, 3)),
        np.ones(1),
        kind,
        size,
        sweep,
        vertex_start,
        vertices,
        neighbor_start,
        neighbors,
        plane_start,
        planes,
        pose[1:].copy(),
        np.zeros(1, dtype=i64),
        np.zeros(1, dtype=i64),
        np.zeros((1, 3)),
        np.ones(1),
        np.array([0, 1], dtype=i64),
        np.zeros(1, dtype=i64),
        np.full(1, -1, dtype=i64),
        0.0,
    )
    compute_closest(np.zeros((1, 1)), np.zeros(1, dtype=i64), *chain, np.arange(4, dtype=i64), *parts_and_pairs)
    _, _, frames = compute_body_points_and_frames(np.zeros((1, 1)), *chain, np.zeros(3, dtype=i64), np.arange(4, dtype=i64))
    compute_closest_at(frames, np.zeros(1, dtype=i64), np.zeros(1, dtype=i64), np.zeros(1, dtype=i64), *parts_and_pairs)
    compute_candidates(np.zeros((1, 1)), np.ones(1, dtype=np.bool_), np.zeros(1), 0.0, 0.0)
    return time.perf_counter() - started
