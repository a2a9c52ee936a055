"""Capsule fits to points and balls: smallest enclosing circles (Welzl) and a volume-minimising
search over axis directions. Arrays in, arrays out; no ipoa types, no Pinocchio or Coal.

For an axis direction ``u``, the radius ``R`` is that of the smallest circle enclosing the
points projected on the plane normal to ``u``; the end caps are then the shortest segment
that keeps every ball inside; the direction minimises the capsule's volume (see
:func:`fit_capsule`). :data:`RADIUS_MARGIN` is added to the radius so that containment
survives rounding.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InvalidInputError

__all__ = ["RADIUS_MARGIN", "fibonacci_sphere", "fit_capsule"]

RADIUS_MARGIN = 1e-6
"""Added to every fitted radius [m] so that containment survives rounding."""


_SEARCH_POINTS = 5000  # above this many balls, the direction search uses extreme ones only


def fibonacci_sphere(count: int) -> np.ndarray:
    """``count`` nearly evenly spread unit vectors (a Fibonacci lattice)."""
    k = np.arange(count) + 0.5
    z = 1.0 - 2.0 * k / count
    phi = math.pi * (3.0 - math.sqrt(5.0)) * k
    r = np.sqrt(1.0 - z * z)
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


_SUPPORT_DIRECTIONS = fibonacci_sphere(600)


_MAX_EVALUATIONS = 160  # direction evaluations of the pattern search, per link


_START_STEP = 0.2  # [rad] first step of the pattern search


_END_STEP = 2e-3  # [rad] the search stops below this step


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
    (nearly) collinear ones, that of the widest pair.
    """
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
