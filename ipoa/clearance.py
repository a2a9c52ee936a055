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

from .arm import Arm
from .errors import InvalidInputError
from .kinematics import find_frame_id
from .obstacles import Box, Cylinder, Floor, Obstacle, Sphere

__all__ = [
    "ClearancePair",
    "ClearanceModel",
    "compute_segment_point_distances",
    "compute_segment_segment_distances",
    "compute_segment_box_distances",
    "compute_paired_segment_box_distances",
    "compute_segment_cylinder_distances",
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
        a, b: Segment ends, shape ``(..., C, 3)``.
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


def compute_paired_segment_box_distances(a: np.ndarray, b: np.ndarray, centers: np.ndarray, rotations: np.ndarray, half_sizes: np.ndarray) -> np.ndarray:
    """:func:`compute_segment_box_distances` for pairs: segment ``m`` against box ``m``.

    Args:
        a, b: Segment ends, shape ``(M, 3)`` [m].
        centers: Box centres, ``(M, 3)`` [m].
        rotations: Box orientations, ``(M, 3, 3)``.
        half_sizes: Half edge lengths, ``(M, 3)`` [m].

    Returns:
        Shape ``(M,)`` [m], signed as in :func:`compute_segment_box_distances`.
    """
    A = np.einsum("mij,mi->jm", rotations, a - centers)  # R^T (a - c), coordinates first
    D = np.einsum("mij,mi->jm", rotations, b - a)
    return _box_signed_distance_local(A, D, np.asarray(half_sizes, dtype=float).T)


_TOUCH = 1e-18
"""[m^2] Pairs with a squared distance up to this (1 nm, far above rounding) are checked for
overlap: where the segment passes through the box the minimiser found may be its entry point,
at a rounding-level distance. Exact either way: the depth replaces the distance only where it
is negative."""


def _box_signed_distance_local(A: np.ndarray, D: np.ndarray, h: np.ndarray) -> np.ndarray:
    """:func:`compute_segment_box_distances` in the box frames, coordinates first:
    ``A, D (3, ..., O)``, ``h (3, O)`` (candidates go along a leading axis too: fast
    reductions)."""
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
    ``A, D, h`` are the three coordinates, each of shape ``(...)``."""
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


_PAIRS_6 = np.array([(i, j) for i in range(6) for j in range(i + 1, 6)]).T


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
    ``A, D (3, ..., O)``, ``R, H (O,)``."""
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
    ``max(dr, 0) rho' + max(dz, 0) |z|'``."""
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
    from the axis, and its excess over the side (``rho - R``) and over the caps (``|z| - H``)."""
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


_SQUARE_SLACK = 1e-13  # relative error allowance of squared distances computed by expansion (~450 ulps)
_CULL_ABOVE = 6  # obstacles (or self-collision pairs) beyond which compute() culls
_DENSE_FRACTION = 0.5  # above this fraction of near elements, compute() computes every self pair
_REFERENCE_GJK_TOLERANCE = 1e-10
"""GJK tolerance of :meth:`ClearanceModel.compute_reference` (relative, Coal's default criterion)."""


def _capsule_pose(a: np.ndarray, b: np.ndarray) -> coal.Transform3s:
    """Pose of a Coal capsule (axis along its local z) spanning world points ``a`` -> ``b``."""
    from .kinematics import rotation_taking_z_to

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

    def __init__(self, arm: Arm, obstacles: Sequence[Obstacle], margin: float = 0.0, floor: Floor | None = None, cull_unreachable: bool = True) -> None:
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
        self._sphere_idx = _indices(self.obstacles, Sphere)
        self._box_idx = _indices(self.obstacles, Box)
        self._cylinder_idx = _indices(self.obstacles, Cylinder)
        spheres = [self.obstacles[i] for i in self._sphere_idx]
        boxes = [self.obstacles[i] for i in self._box_idx]
        cylinders = [self.obstacles[i] for i in self._cylinder_idx]
        self._sphere_centers = np.array([o.center for o in spheres]).reshape(-1, 3)
        self._sphere_radii = np.array([o.radius for o in spheres])
        self._box_centers = np.array([o.center for o in boxes]).reshape(-1, 3)
        self._box_rotations = np.array([o.rotation for o in boxes]).reshape(-1, 3, 3)
        self._box_half_sizes = np.array([0.5 * o.size for o in boxes]).reshape(-1, 3)
        self._box_parameters = np.concatenate([self._box_centers, self._box_rotations.reshape(-1, 9), self._box_half_sizes], axis=1)
        self._cylinder_centers = np.array([o.center for o in cylinders]).reshape(-1, 3)
        self._cylinder_rotations = np.array([o.rotation for o in cylinders]).reshape(-1, 3, 3)
        self._cylinder_radii = np.array([o.radius for o in cylinders])
        self._cylinder_half_lengths = np.array([0.5 * o.length for o in cylinders])
        self._floor_capsules = np.array([], dtype=int)
        if floor is not None:
            moving = _capsules_changing_height(arm)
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
        # Every obstacle lies inside a ball around its centre: the cheap lower bounds of
        # compute(..., exact_below=...) use it.
        self._centers = np.array([o.center for o in self.obstacles]).reshape(-1, 3)
        self._bounding = np.array([o.bounding_radius for o in self.obstacles])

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
                are near: then all are exact), boxes (the costliest closed form) for each
                configuration and capsule, other obstacles for the whole batch against the
                largest threshold. The bounds: for an obstacle, first its distance to the
                box around all capsule axes of the batch, then the distance between
                bounding balls (segment midpoint with half length plus radius, obstacle
                centre with its bounding radius); for a self-collision pair, between the
                two capsules' balls.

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
            reach = 0.5 * np.sqrt(((b - a) ** 2).sum(axis=-1)) + self.radii  # (..., C)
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
                elif kind == "box" and cull_obstacles:
                    # Boxes cost ~100 array operations each: exact only where needed.
                    below = exact_below if thresholds is None else thresholds[..., : C * O].reshape(batch + (C, O))[..., cols]
                    obstacle[..., cols] = self._near_box_clearances(segments, obstacle[..., cols], keep, below)
                    continue
                elif kind == "box":
                    d = compute_segment_box_distances(a, b, self._box_centers[keep], self._box_rotations[keep], self._box_half_sizes[keep])
                else:
                    d = compute_segment_cylinder_distances(
                        a, b, self._cylinder_centers[keep], self._cylinder_rotations[keep], self._cylinder_radii[keep], self._cylinder_half_lengths[keep]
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
                    flat[n, k] = compute_segment_segment_distances(first[:, 0], first[:, 1], second[:, 0], second[:, 1]) - self.radii[i[k]] - self.radii[j[k]]
            parts.append(d)
        if not parts:
            return np.empty(batch + (0,))
        return np.concatenate(parts, axis=-1)

    def _near_box_clearances(self, segments: np.ndarray, bounds: np.ndarray, keep: np.ndarray, exact_below: float | np.ndarray) -> np.ndarray:
        """Clearances to the boxes ``keep`` selects, exact for every (configuration,
        capsule, box) whose lower bound in ``bounds`` (shape ``(..., C, k)``) is below
        ``exact_below`` (a number, or one per element); the others keep their bound."""
        C, k = bounds.shape[-2:]
        out = bounds.copy()
        flat = out.reshape(-1, C, k)
        n, c, j = np.nonzero(flat < (np.reshape(exact_below, (-1, C, k)) if np.ndim(exact_below) else exact_below))
        if len(n):
            ends = segments.reshape(-1, C, 2, 3)[n, c]  # (M, 2, 3)
            box = self._box_parameters[np.flatnonzero(keep)[j]]  # (M, 15): centre, rotation, half sizes
            distance = compute_paired_segment_box_distances(ends[:, 0], ends[:, 1], box[:, :3], box[:, 3:12].reshape(-1, 3, 3), box[:, 12:])
            flat[n, c, j] = distance - self._inflated_radii[c]
        return out

    @cached_property
    def _reference_shapes(self) -> tuple:
        """What compute_reference reuses: Pinocchio data, capsule frame ids, obstacle shapes
        and poses, and Coal capsules (with and without the margin)."""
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


def _indices(obstacles: Sequence[Obstacle], kind: type) -> np.ndarray:
    """Positions of the obstacles of one type."""
    return np.array([i for i, o in enumerate(obstacles) if isinstance(o, kind)], dtype=int)


def compute_reach(arm: Arm) -> float:
    """An upper bound on the distance from the world origin of any point of any capsule, in
    any configuration [m]: the fixed distances between consecutive joint origins down to the
    capsule's joint, plus prismatic travel, plus the point's offset there, plus the radius
    (triangle inequality)."""
    kin = arm.kinematics
    depth = kin.depth
    links = kin.joint_offsets[:depth] + np.where(kin.prismatic[:depth], np.maximum(np.abs(arm.lower[:depth]), np.abs(arm.upper[:depth])), 0.0)
    C = len(arm.capsules)
    reach = 0.0
    for e in range(2 * C):
        joint = int(kin.point_joints[e])
        reach = max(reach, float(links[:joint].sum() + kin.point_offsets[e] + arm.capsules[e % C].radius))
    return reach


def _capsules_changing_height(arm: Arm) -> np.ndarray:
    """Mask of capsules whose height above the floor can change: not those fixed to the base,
    nor those moved only by a first joint turning about a vertical axis (a UR's shoulder),
    whose clearance to the floor is the same in every configuration (and, for a robot
    mounted on the floor, may be ~0 by construction)."""
    kin = arm.kinematics
    C = len(arm.capsules)
    joints = np.maximum(kin.point_joints[:C], kin.point_joints[C : 2 * C])
    if kin.depth:
        _, _, axes = kin.compute_points_and_axes(np.zeros(arm.dof))
        vertical_first = not kin.prismatic[0] and abs(abs(axes[0, 2]) - 1.0) < 1e-12
    else:
        vertical_first = False
    return (joints > 1) | ((joints == 1) & (not vertical_first))
