"""Closed-form distances between segments and points, segments, boxes and cylinders.

Arrays in, arrays out, float64, batched over any number of elements; no ipoa types and no
Pinocchio or Coal. A capsule is a segment with a radius, so these are the capsule distances
of :class:`~ipoa.collision.clearance.ClearanceModel` before the radii are subtracted. The
Coal reference path (``ClearanceModel.compute_reference``) is what the tests hold them to.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "compute_segment_point_distances",
    "compute_segment_segment_distances",
    "compute_segment_box_distances",
    "compute_paired_segment_box_distances",
    "compute_segment_cylinder_distances",
    "compute_paired_segment_cylinder_distances",
]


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
    # Coordinate by coordinate on (..., C, O) arrays: no (..., C, O, 3) temporaries.
    abx, aby, abz = ab[..., 0, None], ab[..., 1, None], ab[..., 2, None]
    apx = p[:, 0] - a[..., 0, None]
    apy = p[:, 1] - a[..., 1, None]
    apz = p[:, 2] - a[..., 2, None]
    ab2 = abx * abx + aby * aby + abz * abz  # (..., C, 1)
    dot = apx * abx + apy * aby + apz * abz  # (..., C, O)
    t = np.clip(dot / np.where(ab2 > 0, ab2, 1.0), 0.0, 1.0)  # a point segment has dot = 0
    apx -= t * abx
    apy -= t * aby
    apz -= t * abz
    return np.sqrt(apx * apx + apy * apy + apz * apz)


def compute_segment_segment_distances(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Distances between segments ``p1 -> q1`` and ``p2 -> q2`` (element-wise, broadcasting).

    The closed form of Ericson, *Real-Time Collision Detection*, 5.1.9: minimise
    ``|p1 + s d1 - p2 - t d2|`` over ``s, t`` in [0, 1], clamping ``s`` and recomputing ``t``
    (and back) at the borders; degenerate (point) segments handled.

    Returns:
        Distances of the broadcast shape without the last axis [m].
    """
    # Component by component: (..., 3) arrays are strided along their last axis, where
    # numpy's reductions (and einsum) are slow; this is 1.2-1.6x faster for ~10^3 pairs.
    d1 = [q1[..., k] - p1[..., k] for k in range(3)]
    d2 = [q2[..., k] - p2[..., k] for k in range(3)]
    r = [p1[..., k] - p2[..., k] for k in range(3)]

    def dot(u: list[np.ndarray], v: list[np.ndarray]) -> np.ndarray:
        return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]

    a, e, f, c, b = dot(d1, d1), dot(d2, d2), dot(d2, r), dot(d1, r), dot(d1, d2)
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
    if point1.any() or point2.any():
        s = np.where(point1, 0.0, s)
        t = np.where(point1 & ~point2, np.clip(f / safe_e, 0.0, 1.0), t)
        s = np.where(point2 & ~point1, np.clip(-c / safe_a, 0.0, 1.0), s)
        t = np.where(point2, 0.0, t)
    diff = [r[k] + s * d1[k] - t * d2[k] for k in range(3)]
    return np.sqrt(dot(diff, diff))


def _to_frames(a: np.ndarray, b: np.ndarray, centers: np.ndarray, rotations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Segment starts and directions in every obstacle's frame.

    Args:
        a: Segment starts, shape ``(..., C, 3)`` [m].
        b: Segment ends, the same shape [m].
        centers: Frame origins, shape ``(O, 3)``.
        rotations: Frame rotations (columns: the frame's axes in the world), ``(O, 3, 3)``.

    Returns:
        ``(A, D)``, coordinates first, each of shape ``(3, ..., C, O)`` and C-contiguous:
        ``A = R^T (a - c)``, ``D = R^T (b - a)``.
    """
    O = len(centers)
    # One matmul for all obstacles: column j O + o is axis j of obstacle o.
    stacked = rotations.transpose(1, 2, 0).reshape(3, 3 * O)
    shape = a.shape[:-1] + (3, O)
    offset = np.einsum("ok,okj->jo", centers, rotations).reshape((3,) + (1,) * (a.ndim - 1) + (O,))
    A = np.moveaxis((a @ stacked).reshape(shape), -2, 0) - offset
    D = np.ascontiguousarray(np.moveaxis(((b - a) @ stacked).reshape(shape), -2, 0))
    return A, D


def compute_segment_box_distances(a: np.ndarray, b: np.ndarray, centers: np.ndarray, rotations: np.ndarray, half_sizes: np.ndarray) -> np.ndarray:
    """Signed distances from segments to oriented boxes, exact (closed form).

    Args:
        a: Segment starts, shape ``(..., C, 3)`` [m].
        b: Segment ends, same shape.
        centers: Box centres, shape ``(O, 3)`` [m].
        rotations: Box orientations as rotation matrices (box frame to world), ``(O, 3, 3)``.
        half_sizes: Half edge lengths, shape ``(O, 3)`` [m], > 0.

    Returns:
        Shape ``(..., C, O)`` [m]: the distance between segment and box when they are apart;
        otherwise ``min_t sd(a + t (b - a))`` <= 0 with ``sd(p) = max_i (|p_i| - h_i)`` the
        signed distance of a point inside the box (minus the depth of the segment's deepest
        point).

    Method, in the box frame with ``p(t) = A + t D``: the squared distance
    ``f(t) = sum_i max(|p_i(t)| - h_i, 0)^2`` is convex and continuously differentiable,
    and between the (up to six) parameters where a coordinate crosses ``+-h_i`` it is a
    single quadratic (the coordinates outside their slab, and on which side, do not change
    within a piece), so ``f'`` is continuous, nondecreasing and linear on every piece.
    ``f'`` is evaluated at the breakpoints and at 0 and 1: a minimiser lies between the
    last of them where ``f' < 0`` and the first where ``f' >= 0`` (at 0 or 1 when ``f'``
    has one sign), a single piece, on which the root of the linear ``f'`` is interpolated
    exactly. (Most pairs stop earlier: ``f'(0) >= 0`` or ``f'(1) <= 0`` puts the minimiser
    at an end.) The result is exact up to rounding (a few ulps of the coordinates), and is
    the distance of an actual point of the segment. When it is (numerically) zero, the depth
    ``min_t max_i (|p_i(t)| - h_i)`` -- the minimum of a maximum of six linear functions
    of ``t`` -- is found exactly by evaluating it at 0, 1 and the 15 pairwise crossings,
    and replaces the distance when it is negative.
    """
    A, D = _to_frames(a, b, centers, rotations)
    return _box_signed_distance_local(A, D, np.asarray(half_sizes, dtype=float).T)


def _paired_frames(a: np.ndarray, b: np.ndarray, centers: np.ndarray, rotations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Segment ``m``'s start and direction in obstacle ``m``'s frame, coordinates first:
    ``A = R^T (a - c)`` and ``D = R^T (b - a)``, each ``(3, M)`` (``a, b, centers (M, 3)``,
    ``rotations (M, 3, 3)``).
    """
    return np.einsum("mij,mi->jm", rotations, a - centers), np.einsum("mij,mi->jm", rotations, b - a)


def compute_paired_segment_box_distances(
    a: np.ndarray, b: np.ndarray, centers: np.ndarray, rotations: np.ndarray, half_sizes: np.ndarray
) -> np.ndarray:
    """:func:`compute_segment_box_distances` for pairs: segment ``m`` against box ``m``.

    Args:
        a: Segment starts, shape ``(M, 3)`` [m].
        b: Segment ends, ``(M, 3)`` [m].
        centers: Box centres, ``(M, 3)`` [m].
        rotations: Box orientations, ``(M, 3, 3)``.
        half_sizes: Half edge lengths, ``(M, 3)`` [m].

    Returns:
        Shape ``(M,)`` [m], signed as in :func:`compute_segment_box_distances`.
    """
    A, D = _paired_frames(a, b, centers, rotations)
    return _box_signed_distance_local(A, D, np.asarray(half_sizes, dtype=float).T)


def compute_paired_segment_cylinder_distances(
    a: np.ndarray, b: np.ndarray, centers: np.ndarray, rotations: np.ndarray, radii: np.ndarray, half_lengths: np.ndarray
) -> np.ndarray:
    """:func:`compute_segment_cylinder_distances` for pairs: segment ``m`` against cylinder ``m``.

    Args:
        a: Segment starts, shape ``(M, 3)`` [m].
        b: Segment ends, ``(M, 3)`` [m].
        centers: Cylinder centres, ``(M, 3)`` [m].
        rotations: Cylinder orientations, ``(M, 3, 3)``.
        radii: Radii, ``(M,)`` [m].
        half_lengths: Half lengths along the axis, ``(M,)`` [m].

    Returns:
        Shape ``(M,)`` [m], signed as in :func:`compute_segment_cylinder_distances`.
    """
    A, D = _paired_frames(a, b, centers, rotations)
    return _cylinder_signed_distance_local(A, D, np.asarray(radii, dtype=float), np.asarray(half_lengths, dtype=float))


_TOUCH = 1e-18
"""[m^2] Pairs with a squared distance up to this (1 nm, far above rounding) are checked for
overlap: where the segment passes through the box the minimiser found may be its entry point,
at a rounding-level distance. Exact either way: the depth replaces the distance only where it
is negative."""


_PAIRS_6 = np.array([(i, j) for i in range(6) for j in range(i + 1, 6)]).T


def _box_signed_distance_local(A: np.ndarray, D: np.ndarray, h: np.ndarray) -> np.ndarray:
    """:func:`compute_segment_box_distances` in the box frames, coordinates first:
    ``A, D (3, ..., O)``, ``h (3, O)`` (candidates go along a leading axis too: fast
    reductions).
    """
    shape = A.shape[1:]
    Ac, Dc = list(A), list(D)
    hc = [np.broadcast_to(x, shape) for x in h]
    # f' is nondecreasing: the minimiser is 0 if f'(0) >= 0, 1 if f'(1) <= 0 (most pairs).
    g0 = _box_slope(Ac, Dc, hc, 0.0)
    g1 = _box_slope(Ac, Dc, hc, 1.0)
    t_min = np.where(g0 >= 0.0, 0.0, 1.0)
    inner = (g0 < 0.0) & (g1 > 0.0)
    if inner.any():
        idx = np.nonzero(inner)
        t_min[idx] = _box_inner_minimiser([x[idx] for x in Ac], [x[idx] for x in Dc], [x[idx] for x in hc], g0[idx], g1[idx])
    f = np.zeros(shape)
    for i in range(3):
        e = np.abs(Ac[i] + t_min * Dc[i])
        e -= hc[i]
        np.maximum(e, 0.0, out=e)
        f += e * e
    out = np.sqrt(f)
    touch = f <= _TOUCH
    if touch.any():
        idx = np.nonzero(touch)
        depth = _box_depth(np.stack([x[idx] for x in Ac], -1), np.stack([x[idx] for x in Dc], -1), np.stack([x[idx] for x in hc], -1))
        out[idx] = np.where(depth < 0.0, depth, out[idx])
    return out


def _box_inner_minimiser(A: list[np.ndarray], D: list[np.ndarray], h: list[np.ndarray], g0: np.ndarray, g1: np.ndarray) -> np.ndarray:
    """The minimiser of ``f`` when ``f'(0) < 0 < f'(1)``; coordinates of shape ``(M,)``.

    It lies between the last breakpoint where ``f' < 0`` and the first where ``f' >= 0``, a
    single piece on which ``f'`` is linear: its root there is interpolated.
    """
    t = np.empty((6,) + g0.shape)
    for i in range(3):
        nonzero = D[i] != 0.0
        inverse = 1.0 / np.where(nonzero, D[i], 1.0)
        np.clip(np.where(nonzero, (-h[i] - A[i]) * inverse, 0.0), 0.0, 1.0, out=t[i])
        np.clip(np.where(nonzero, (h[i] - A[i]) * inverse, 0.0), 0.0, 1.0, out=t[3 + i])
    g = _box_slope(A, D, h, t)
    neg = g < 0.0
    lo = np.where(neg, t, 0.0)
    k_lo = lo.argmax(axis=0)[None]
    t_lo = np.take_along_axis(lo, k_lo, axis=0)[0]
    g_lo = np.where(t_lo > 0.0, np.take_along_axis(g, k_lo, axis=0)[0], g0)  # t_lo = 0: f'(0)
    hi = np.where(neg, 1.0, t)
    k_hi = hi.argmin(axis=0)[None]
    t_hi = np.take_along_axis(hi, k_hi, axis=0)[0]
    g_hi = np.where(t_hi < 1.0, np.take_along_axis(g, k_hi, axis=0)[0], g1)  # t_hi = 1: f'(1)
    rise = g_hi - g_lo
    crossing = (g_lo < 0.0) & (rise > 0.0)
    t_min = t_lo + np.where(crossing, (t_hi - t_lo) * (-g_lo / np.where(crossing, rise, 1.0)), 0.0)
    return np.minimum(t_min, t_hi)


def _box_slope(A: list[np.ndarray], D: list[np.ndarray], h: list[np.ndarray], t: np.ndarray) -> np.ndarray:
    """Half the derivative of the squared distance ``f`` at parameters ``t`` (a number, or
    shape ``(...)`` or ``(K, ...)``): ``sum_i e_i(t) sign(p_i) D_i`` with ``e_i = max(|p_i| - h_i, 0)``;
    ``A, D, h`` are the three coordinates, each of shape ``(...)``.
    """
    g = np.zeros(np.broadcast_shapes(np.shape(t), A[0].shape))
    for i in range(3):
        p = A[i] + t * D[i]
        e = np.abs(p)
        e -= h[i]
        np.maximum(e, 0.0, out=e)
        np.copysign(e, p, out=e)
        e *= D[i]
        g += e
    return g


def _box_depth(A: np.ndarray, D: np.ndarray, h: np.ndarray) -> np.ndarray:
    """``min_{t in [0, 1]} max_i (|A_i + t D_i| - h_i)`` for rows ``A, D, h`` of shape ``(M, 3)``.

    The objective is the maximum of the six lines ``+-(A_i + t D_i) - h_i``; its minimum over
    [0, 1] is at an end or where two lines cross, all of which are evaluated.
    """
    alpha = np.concatenate([A - h, -A - h], axis=-1)  # (M, 6)
    beta = np.concatenate([D, -D], axis=-1)
    i, j = _PAIRS_6
    slope = beta[:, i] - beta[:, j]
    crossing = np.divide(alpha[:, j] - alpha[:, i], slope, out=np.zeros_like(slope), where=slope != 0.0)
    t = np.concatenate([np.zeros((len(A), 1)), np.ones((len(A), 1)), np.clip(crossing, 0.0, 1.0)], axis=-1)  # (M, 17)
    g = (alpha[:, None, :] + t[:, :, None] * beta[:, None, :]).max(axis=-1)
    return g.min(axis=-1)


def compute_segment_cylinder_distances(
    a: np.ndarray, b: np.ndarray, centers: np.ndarray, rotations: np.ndarray, radii: np.ndarray, half_lengths: np.ndarray
) -> np.ndarray:
    """Signed distances from segments to solid finite cylinders (axis = local z).

    Args:
        a: Segment starts, shape ``(..., C, 3)`` [m].
        b: Segment ends, same shape.
        centers: Cylinder centres, shape ``(O, 3)`` [m].
        rotations: Orientations as rotation matrices (cylinder frame to world), ``(O, 3, 3)``.
        radii: Radii, shape ``(O,)`` [m].
        half_lengths: Half lengths along the axis, shape ``(O,)`` [m].

    Returns:
        Shape ``(..., C, O)`` [m]: ``min_t sd(a + t (b - a))`` with ``sd`` the signed distance
        of a point to the cylinder (``rho = |(x, y)|``, ``dr = rho - R``, ``dz = |z| - H``:
        ``sqrt(max(dr, 0)^2 + max(dz, 0)^2)`` outside, ``max(dr, dz)`` inside). It is the
        segment-cylinder distance when they are apart, else minus the depth of the segment's
        deepest point.

    Method, in the cylinder frame with ``phi(t) = sd(A + t D)``, which is convex (the signed
    distance to a convex set is) and 1-Lipschitz in the point:

    1. Segments that meet the cylinder (exact test: clip [0, 1] to the slab ``|z| <= H``,
       then compare the least ``rho`` there with ``R``): the minimum of
       ``psi = max(rho - R, |z| - H)``, the signed distance inside and a lower bound outside,
       in closed form (:func:`_cylinder_depth`).
    2. Segments apart from it: ``phi`` is then continuously differentiable (so is the
       distance to a convex set, outside it). Its minimiser is 0 if ``phi'(0) >= 0``, 1 if
       ``phi'(1) <= 0``, and the parameter where ``rho`` is least if that point is on the
       lateral side (``rho > R``, ``|z| <= H``), where ``phi = rho - R`` is stationary.
       Exact up to rounding.
    3. The rest (the nearest feature is a rim circle, where stationarity is a quartic):
       safeguarded Newton on ``phi'`` (:func:`_cylinder_newton`). It keeps a bracket
       ``[lo, hi]`` around a minimiser ``t*`` and stops at the first ``t`` with
       ``|phi'(t)| (hi - lo) <= 1e-13``: by convexity
       ``phi(t) - phi(t*) <= |phi'(t)| |t - t*|``, so the value is within 1e-13 m of the
       minimum. It takes about ten steps; any element still running after 40 goes to
       bisection on the sign of a subgradient (:func:`_cylinder_bisection`: 46 halvings,
       value within ``|b - a| * 2**-47`` of the minimum, ``phi`` being
       ``|b - a|``-Lipschitz in ``t``).

    Every value is that of an actual point of the segment, so none is below the minimum
    (but for rounding), and none is more than 1e-13 m above it (plus rounding, a few ulps
    of the coordinates; a sign of ``phi'`` that rounding flips is one whose magnitude is at
    rounding level, which the convexity bound turns into a rounding-level value error).
    Hence well within the 1e-9 m the certificate allows a closed form.
    """
    A, D = _to_frames(a, b, centers, rotations)
    return _cylinder_signed_distance_local(A, D, np.asarray(radii, dtype=float), np.asarray(half_lengths, dtype=float))


def _cylinder_signed_distance_local(A: np.ndarray, D: np.ndarray, R: np.ndarray, H: np.ndarray) -> np.ndarray:
    """:func:`compute_segment_cylinder_distances` in the cylinder frames, coordinates first:
    ``A, D (3, ..., O)``, ``R, H (O,)``.
    """
    shape = A.shape[1:]
    R = np.broadcast_to(R, shape)
    H = np.broadcast_to(H, shape)
    ax, ay, az = A
    dx, dy, dz = D
    c1 = ax * dx + ay * dy
    c2 = dx * dx + dy * dy
    radial = c2 > 0.0
    t_rho = np.where(radial, -c1 / np.where(radial, c2, 1.0), 0.0)  # where rho is least (unclipped)
    # Does the segment meet the (closed) cylinder? Clip [0, 1] to the slab |z| <= H, then
    # look at the smallest rho on what is left.
    axial = dz != 0.0
    inverse = 1.0 / np.where(axial, dz, 1.0)
    t1 = (-H - az) * inverse
    t2 = (H - az) * inverse
    lo = np.where(axial, np.maximum(np.minimum(t1, t2), 0.0), np.where(np.abs(az) <= H, 0.0, np.inf))
    hi = np.where(axial, np.minimum(np.maximum(t1, t2), 1.0), 1.0)
    t = np.minimum(np.maximum(t_rho, lo), hi)
    x = ax + t * dx
    y = ay + t * dy
    meets = (lo <= hi) & (x * x + y * y <= R * R)
    # Apart, phi is continuously differentiable: its minimiser is 0 if phi'(0) >= 0, 1 if
    # phi'(1) <= 0, and t_rho if that is a stationary point on the side (rho > R, |z| <= H).
    slope0 = _cylinder_outside_slope(ax, ay, az, dx, dy, dz, 0.0, R, H)
    slope1 = _cylinder_outside_slope(ax, ay, az, dx, dy, dz, 1.0, R, H)
    at_start = slope0 >= 0.0
    at_end = slope1 <= 0.0
    x = ax + t_rho * dx
    y = ay + t_rho * dy
    on_side = radial & (t_rho > 0.0) & (t_rho < 1.0) & (x * x + y * y > R * R) & (np.abs(az + t_rho * dz) <= H)
    t = np.where(at_start, 0.0, np.where(at_end, 1.0, t_rho))
    out = _cylinder_point_sd(ax, ay, az, dx, dy, dz, t, R, H)
    # Otherwise apart (mostly near a rim): safeguarded Newton, then bisection for any left.
    rest = ~(meets | at_start | at_end | on_side)
    if rest.any():
        idx = np.nonzero(rest)
        out[idx] = _cylinder_newton(ax[idx], ay[idx], az[idx], dx[idx], dy[idx], dz[idx], R[idx], H[idx], slope0[idx], slope1[idx])
    if meets.any():
        idx = np.nonzero(meets)
        out[idx] = _cylinder_depth(ax[idx], ay[idx], az[idx], dx[idx], dy[idx], dz[idx], R[idx], H[idx])
    return out


def _cylinder_depth(ax, ay, az, dx, dy, dz, R, H) -> np.ndarray:
    """``min_t psi(t)`` with ``psi = max(rho - R, |z| - H)``, in closed form.

    ``psi`` is the signed distance inside the cylinder and a lower bound of it outside, so
    where the segment meets the cylinder its minimum is the (non-positive) minimum of
    ``phi``. Both terms are convex, so the minimum is at 0 or 1, where ``rho`` is least,
    where ``z = 0``, or where the two terms are equal: ``rho = +-z + R - H``, the roots of
    a quadratic (squared; the extra roots are harmless, every candidate being an actual
    point of the segment). The minimiser is a crossing only when the two slopes have
    opposite signs there, where the root is well conditioned.
    """
    c0 = ax * ax + ay * ay
    c1 = ax * dx + ay * dy
    c2 = dx * dx + dy * dy
    candidates = [np.zeros(ax.shape), np.ones(ax.shape)]
    candidates.append(np.where(c2 > 0.0, -c1 / np.where(c2 > 0.0, c2, 1.0), 0.0))
    candidates.append(np.where(dz != 0.0, -az / np.where(dz != 0.0, dz, 1.0), 0.0))
    for sign in (1.0, -1.0):
        u = sign * az + R - H
        v = sign * dz
        qa = c2 - v * v
        qb = c1 - u * v  # half the linear coefficient
        qc = c0 - u * u
        disc = np.maximum(qb * qb - qa * qc, 0.0)
        q = -(qb + np.copysign(np.sqrt(disc), qb))
        candidates.append(np.where(qa != 0.0, q / np.where(qa != 0.0, qa, 1.0), np.where(qb != 0.0, -0.5 * qc / np.where(qb != 0.0, qb, 1.0), 0.0)))
        candidates.append(np.where(q != 0.0, qc / np.where(q != 0.0, q, 1.0), 0.0))
    t = np.clip(np.stack(candidates), 0.0, 1.0)  # (8, M)
    _, _, _, _, er, ez = _cylinder_local(ax, ay, az, dx, dy, dz, t, R, H)
    return np.maximum(er, ez).min(axis=0)


_CYLINDER_ITERATIONS = 46
"""Steps of :func:`_cylinder_bisection`, the capsule-cylinder fallback: the bracket on the
segment parameter ends ``2**-46 < 1.5e-14`` wide."""


_NEWTON_TOLERANCE = 1e-13
"""[m] Newton stops once convexity proves its value within this of the minimum."""


_NEWTON_ITERATIONS = 40


def _cylinder_newton(ax, ay, az, dx, dy, dz, R, H, slope0, slope1) -> np.ndarray:
    """``min_t phi(t)`` for segments apart from the cylinder with ``phi'(0) < 0 < phi'(1)``.

    ``phi`` is then continuously differentiable and convex. Each step evaluates ``g = phi'(t)``,
    moves the bracket ``[lo, hi]`` that holds a minimiser ``t*`` (``t`` becomes ``lo`` if
    ``g < 0``, else ``hi``), and takes a Newton step on ``phi'`` when it lands inside the
    bracket and is at most half the previous step, else bisects (``rtsafe``). By convexity
    ``phi(t) - phi(t*) <= |g| |t - t*| <= |g| (hi - lo)``; an element stops when that bound is below ``_NEWTON_TOLERANCE`` and its value
    ``phi(t)`` is returned. Elements not done after ``_NEWTON_ITERATIONS`` steps (none seen
    in practice) go to :func:`_cylinder_bisection`. ``slope0, slope1``: ``phi'(0) phi(0)``
    and ``phi'(1) phi(1)``; the first probe is the secant root of ``phi'`` on [0, 1].
    """
    M = ax.shape[0]
    best = np.empty(M)
    active = np.arange(M)
    lo = np.zeros(M)
    hi = np.ones(M)
    g0 = slope0 / _cylinder_point_sd(ax, ay, az, dx, dy, dz, 0.0, R, H)
    g1 = slope1 / _cylinder_point_sd(ax, ay, az, dx, dy, dz, 1.0, R, H)
    t = np.clip(g0 / (g0 - g1), 1e-3, 1.0 - 1e-3)
    step_size = np.full(M, 0.5)  # size of the last step
    c2 = dx * dx + dy * dy
    for _ in range(_NEWTON_ITERATIONS):
        x, y, z, rho, er, ez = _cylinder_local(ax, ay, az, dx, dy, dz, t, R, H)
        rim = er > 0.0
        cap = ez > 0.0
        rho_t = np.where(rim, (x * dx + y * dy) / np.where(rim, rho, 1.0), 0.0)  # d(rho)/dt
        zp = np.where(cap, np.where(z >= 0.0, dz, -dz), 0.0)  # d(max(|z| - H, 0))/dt
        erp = np.maximum(er, 0.0)
        ezp = np.maximum(ez, 0.0)
        phi = np.sqrt(erp * erp + ezp * ezp)
        apart = phi > 0.0
        safe_phi = np.where(apart, phi, 1.0)
        g = np.where(apart, (erp * rho_t + ezp * zp) / safe_phi, 0.0)
        right = g < 0.0
        lo = np.where(right, t, lo)
        hi = np.where(right, hi, t)
        done = np.abs(g) * (hi - lo) <= _NEWTON_TOLERANCE
        best[active[done]] = np.where(apart, phi, 0.0)[done]
        keep = ~done
        if not keep.any():
            return best
        # phi'' = ((phi^2)'' / 2 - phi'^2) / phi, with rho'' = (|D_xy|^2 - rho'^2) / rho.
        rho_tt = np.where(rim, (c2 - rho_t * rho_t) / np.where(rim, rho, 1.0), 0.0)
        curvature = (rho_t * rho_t + erp * rho_tt + zp * zp - g * g) / safe_phi
        newton = curvature > 0.0
        step = g / np.where(newton, curvature, 1.0)
        ok = newton & (t - step > lo) & (t - step < hi) & (2.0 * np.abs(step) <= step_size)
        t = np.where(ok, t - step, 0.5 * (lo + hi))
        step_size = np.where(ok, np.abs(step), 0.5 * (hi - lo))
        active, t, lo, hi, step_size = active[keep], t[keep], lo[keep], hi[keep], step_size[keep]
        ax, ay, az, dx, dy, dz, R, H, c2 = (v[keep] for v in (ax, ay, az, dx, dy, dz, R, H, c2))
    best[active] = _cylinder_bisection(ax, ay, az, dx, dy, dz, R, H)
    return best


def _cylinder_outside_slope(ax, ay, az, dx, dy, dz, t, R, H) -> np.ndarray:
    """``phi'(t)`` up to the positive factor ``1 / phi``, for a point outside the cylinder:
    ``max(dr, 0) rho' + max(dz, 0) |z|'``.
    """
    x, y, z, rho, er, ez = _cylinder_local(ax, ay, az, dx, dy, dz, t, R, H)
    outside = er > 0.0
    radial = np.where(outside, er * (x * dx + y * dy) / np.where(outside, rho, 1.0), 0.0)
    return radial + np.maximum(ez, 0.0) * np.where(z >= 0.0, dz, -dz)


def _cylinder_bisection(ax, ay, az, dx, dy, dz, R, H) -> np.ndarray:
    """``min_t phi(t)`` by bisection on the sign of a subgradient (any segment, any case)."""
    lo = np.zeros(ax.shape)
    hi = np.ones(ax.shape)
    for _ in range(_CYLINDER_ITERATIONS):
        t = 0.5 * (lo + hi)
        x, y, z, rho, er, ez = _cylinder_local(ax, ay, az, dx, dy, dz, t, R, H)
        w = x * dx + y * dy  # rho * d(rho)/dt
        zp = np.where(z >= 0.0, dz, -dz)  # a subgradient of |z|
        # A subgradient of phi, up to a positive factor, for each region.
        slope = np.where(
            er > 0.0,
            er * w + np.maximum(ez, 0.0) * zp * rho,  # (er w / rho + max(ez, 0) zp) / sd, times rho sd
            np.where((ez > 0.0) | (ez > er), zp, w),  # over a cap: |z|; inside: the larger of er, ez
        )
        right = slope < 0.0
        lo = np.where(right, t, lo)
        hi = np.where(right, hi, t)
    return np.minimum(_cylinder_point_sd(ax, ay, az, dx, dy, dz, lo, R, H), _cylinder_point_sd(ax, ay, az, dx, dy, dz, hi, R, H))


def _cylinder_local(ax, ay, az, dx, dy, dz, t, R, H) -> tuple[np.ndarray, ...]:
    """The point ``A + t D`` in the cylinder's frame: ``(x, y, z)``, its distance ``rho``
    from the axis, and its excess over the side (``rho - R``) and over the caps (``|z| - H``).
    """
    x = ax + t * dx
    y = ay + t * dy
    z = az + t * dz
    rho = np.sqrt(x * x + y * y)
    return x, y, z, rho, rho - R, np.abs(z) - H


def _cylinder_point_sd(ax, ay, az, dx, dy, dz, t, R, H) -> np.ndarray:
    """Signed distance of ``A + t D`` to the cylinder of radius ``R`` and half length ``H``."""
    _, _, _, _, er, ez = _cylinder_local(ax, ay, az, dx, dy, dz, t, R, H)
    outside = np.hypot(np.maximum(er, 0.0), np.maximum(ez, 0.0))
    return np.where((er > 0.0) | (ez > 0.0), outside, np.maximum(er, ez))
