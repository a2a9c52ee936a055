"""Compiled kernels: a whole generation of :meth:`ipoa.Fitness.evaluate` in one numba call.

:func:`compute_generation` takes the waypoints of a population and returns its fitness terms,
doing in scalar loops what the numpy path does with array operations:

1. the collision samples of every leg (the closed form of the rest-to-rest quintic, or the
   pass-through quintic evaluated at ``tau T``), as ``Fitness.sample_configurations``;
2. the chain forward kinematics of every sample, read from the folded placements that
   :class:`ipoa.kinematics.ChainKinematics` prepares (a rotation kept as three columns,
   zero coefficients skipped), giving the capsule axes and the tip; the joints' sines and
   cosines come first, for all samples in one vectorised loop (:mod:`ipoa.kernels.trig`,
   as the numpy path takes them);
3. every clearance, in the order of ``ClearanceModel.pairs``: capsule-sphere, -box and
   -cylinder (the same closed forms and the same safeguarded Newton iteration as
   :mod:`ipoa.clearance`), the floor and the self-collision pairs, with the culling of
   ``ClearanceModel.compute(segments, exact_below=...)``: the same lower bounds, the same
   decisions (per batch, per obstacle, per element), so culled values are the same bounds;
4. the travel ``s_k`` of every pair, the thresholds ``Fitness._exact_below``, the
   between-sample estimates and the fitness terms of ``Fitness._terms``.

Every step follows the numpy code's order of operations, so the two agree to rounding
(tests hold them to 1e-12). One call covers the whole population; nothing is allocated
inside the loops (a rotation is nine scalars, a segment six).

The kernels are compiled with ``cache=True``: the first call after installation compiles
them (tens of seconds), later processes load numba's cache. Where the package folder is not
writable numba caches in the user's cache folder (or ``NUMBA_CACHE_DIR``, the user's
setting); where no folder is writable the kernels are compiled in memory, once per process.

numba is imported when this module is, which :class:`ipoa.Fitness` does on its first
evaluation (``import ipoa`` does not pay for it), through :mod:`ipoa.planning.compiled`,
which packs a fitness into these kernels' arrays. Arrays in, arrays out: nothing here knows
an ipoa type.

What a process pays for the kernels, loaded from the cache (2-core x86_64, numba 0.68):
importing numba 0.19 s, numba setting up its CPU target on the first call (its typing and
lowering registries) 0.15 s, loading the three kernels 0.04 s in all (no type inference: a
cached signature is looked up by the arguments' types), and, without
:func:`_defer_scipy_blas`, 0.2 s more for ``scipy.linalg``.
"""

from __future__ import annotations

import importlib.util
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from . import trig

try:
    import numba
except ImportError:  # the numpy path remains
    numba = None


def _defer_scipy_blas() -> None:
    """Set up numba's array implementations without importing ``scipy.linalg`` (0.2 s).

    numba's CPU target imports ``numba.np.arraymath`` when it is first used (even to load a
    cached kernel), and that module imports ``scipy.linalg.cython_blas`` at once, only to
    set ``_HAVE_BLAS``: whether ``np.correlate`` and ``np.convolve`` may call ``np.dot``.
    No kernel here uses BLAS. So the module is imported here with numba's BLAS check
    answering "no", under numba's compiler lock (nothing of numba compiles meanwhile; the
    real check is put back at once), and the flag is then set to what the check would
    have said when SciPy is installed: numba code that needs BLAS (``np.dot``, ``np.linalg``,
    ``np.correlate``) still gets it, and imports SciPy when it is compiled, as before.
    Nothing is done when the module or ``scipy.linalg`` is imported already, or when numba
    lays itself out otherwise (then numba imports SciPy as usual).
    """
    if "numba.np.arraymath" in sys.modules or "scipy.linalg" in sys.modules:
        return
    from numba.core.compiler_lock import global_compiler_lock
    from numba.np import linalg

    check = getattr(linalg, "ensure_blas", None)
    if check is None:
        return

    def no_blas() -> None:
        raise ImportError("deferred by ipoa")

    with global_compiler_lock:
        linalg.ensure_blas = no_blas
        try:
            from numba.np import arraymath
        finally:
            linalg.ensure_blas = check
        if getattr(arraymath, "ensure_blas", None) is no_blas:
            arraymath.ensure_blas = check
        if hasattr(arraymath, "_HAVE_BLAS"):
            arraymath._HAVE_BLAS = "scipy" in sys.modules or importlib.util.find_spec("scipy") is not None


if numba is not None:
    _defer_scipy_blas()

__all__ = [
    "BOX",
    "CYLINDER",
    "HAVE_NUMBA",
    "SPHERE",
    "apply_exact_bounds",
    "compute_body_points",
    "compute_generation",
    "compute_interval_bounds",
    "compute_motion_candidates",
    "compute_positions",
    "compute_segment_clearances",
    "covered_below",
    "is_cached",
    "place_axes",
    "prepare",
    "warm_up",
]

HAVE_NUMBA = numba is not None
"""Whether numba could be imported (else the planner takes its numpy path)."""


# Mirrors of ipoa.clearance's culling constants (a test keeps them equal): the kernels must
# take the same decisions as ClearanceModel.compute.
_CULL_ABOVE = 6
_DENSE_FRACTION = 0.5
_SQUARE_SLACK = 1e-13
_POINT_SLACK = 1e-12  # [m] rounding allowance of a point-box or point-cylinder distance, for coordinates of order 1 m
_TOUCH = 1e-18
_NEWTON_TOLERANCE = 1e-13
_NEWTON_ITERATIONS = 40
_CYLINDER_ITERATIONS = 46
_SLACK = 1e-9  # ipoa.certificate: rounding allowance of the closed-form distances [m]
_ZERO = 1e-15  # ipoa.kinematics: folded coefficients at or below this are exact zeros

SPHERE, BOX, CYLINDER = 0, 1, 2  # obstacle kinds, as the packed scene codes them


def _jit(function: Any = None, inline: str = "never", nrt: bool = True) -> Any:
    """``numba.njit(cache=True)``, or in memory where numba finds no writable cache folder
    (it raises RuntimeError at decoration then); the function itself without numba.

    ``inline="always"`` inlines a small helper into its callers at numba's level. That
    binds its array parameters to new variables, and numba counts each such reference
    with an atomic increment and decrement; its pruning pass removes the pairs in small
    functions but leaves many in the large kernels (a fifth of a UR5 plan's time was
    spent in them, measured by sampling). ``nrt=False`` compiles a function without numba's
    reference counting (its ``_nrt`` option, where this numba has it): for a function
    that allocates and returns no array, which only reads and writes the arrays it
    is passed (numba refuses to compile an allocation there). It may call kernels that
    do allocate: every kernel gets the option set, since a callee without it would take
    its caller's.
    """
    if function is None:
        return lambda f: _jit(f, inline, nrt)
    if numba is None:
        return function
    options: dict[str, Any] = {"inline": inline}
    if _HAS_NRT_OPTION:
        options["_nrt"] = nrt  # set on every kernel: a callee would take its caller's otherwise
    try:
        return numba.njit(cache=True, **options)(function)
    except RuntimeError:
        return numba.njit(cache=False, **options)(function)


def _has_nrt_option() -> bool:
    """Whether this numba takes the private ``_nrt`` option of :func:`_jit` (0.68 does)."""
    try:
        from numba.core.options import DefaultOptions
    except ImportError:
        return False
    return hasattr(DefaultOptions, "_nrt")


_HAS_NRT_OPTION = numba is not None and _has_nrt_option()


# --- distances (scalar; each is its numpy twin in ipoa.clearance, element by element) ---


@_jit(inline="always")
def _clip01(x: float) -> float:
    return min(max(x, 0.0), 1.0)


@_jit(inline="always")
def _segment_point(ax: float, ay: float, az: float, bx: float, by: float, bz: float, px: float, py: float, pz: float) -> float:
    """compute_segment_point_distances for one segment and point [m]."""
    abx, aby, abz = bx - ax, by - ay, bz - az
    apx, apy, apz = px - ax, py - ay, pz - az
    ab2 = abx * abx + aby * aby + abz * abz
    dot = apx * abx + apy * aby + apz * abz
    # t = clip(dot / scale, 0, 1), divided only where it is inside: at t = 0 the subtraction
    # leaves each coordinate (up to the sign of a zero, which squares away), at t = 1 it
    # subtracts ab itself (1.0 * ab is ab); the same bits as dividing everywhere.
    scale = ab2 if ab2 > 0 else 1.0
    if dot >= scale:
        apx, apy, apz = apx - abx, apy - aby, apz - abz
    elif dot > 0.0:
        t = dot / scale  # in (0, 1]: dot < scale
        apx -= t * abx
        apy -= t * aby
        apz -= t * abz
    return math.sqrt(apx * apx + apy * apy + apz * apz)


@_jit(inline="always")
def _segment_segment(
    p1x: float, p1y: float, p1z: float, q1x: float, q1y: float, q1z: float, p2x: float, p2y: float, p2z: float, q2x: float, q2y: float, q2z: float
) -> float:
    """compute_segment_segment_distances for one pair of segments (Ericson 5.1.9) [m]."""
    d1x, d1y, d1z = q1x - p1x, q1y - p1y, q1z - p1z
    d2x, d2y, d2z = q2x - p2x, q2y - p2y, q2z - p2z
    rx, ry, rz = p1x - p2x, p1y - p2y, p1z - p2z
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    c = d1x * rx + d1y * ry + d1z * rz
    b = d1x * d2x + d1y * d2y + d1z * d2z
    eps = 1e-18
    denom = a * e - b * b
    s = _clip01((b * f - c * e) / denom) if denom > eps * max(a * e, eps) else 0.0
    safe_e = e if e > eps else 1.0
    safe_a = a if a > eps else 1.0
    t = (b * s + f) / safe_e
    if t < 0.0:
        s = _clip01(-c / safe_a)
    elif t > 1.0:
        s = _clip01((b - c) / safe_a)
    t = _clip01(t)
    point1 = a <= eps
    point2 = e <= eps
    if point1:
        s = 0.0
        if not point2:
            t = _clip01(f / safe_e)
    if point2:
        if not point1:
            s = _clip01(-c / safe_a)
        t = 0.0
    x = rx + s * d1x - t * d2x
    y = ry + s * d1y - t * d2y
    z = rz + s * d1z - t * d2z
    return math.sqrt(x * x + y * y + z * z)


@_jit
def _box_slope(a0: float, a1: float, a2: float, d0: float, d1: float, d2: float, h0: float, h1: float, h2: float, t: float) -> float:
    """Half the derivative of the squared segment-box distance at ``t`` (box frame)."""
    g = 0.0
    p = a0 + t * d0
    g += math.copysign(max(abs(p) - h0, 0.0), p) * d0
    p = a1 + t * d1
    g += math.copysign(max(abs(p) - h1, 0.0), p) * d1
    p = a2 + t * d2
    g += math.copysign(max(abs(p) - h2, 0.0), p) * d2
    return g


@_jit
def _box_line(k: int, a0: float, a1: float, a2: float, d0: float, d1: float, d2: float, h0: float, h1: float, h2: float) -> tuple[float, float]:
    """Line ``k`` of the six whose maximum is the depth: ``(alpha_k, beta_k)``."""
    i = k % 3
    a = a0 if i == 0 else (a1 if i == 1 else a2)
    d = d0 if i == 0 else (d1 if i == 1 else d2)
    h = h0 if i == 0 else (h1 if i == 1 else h2)
    if k < 3:
        return a - h, d
    return -a - h, -d


@_jit
def _box_depth(a0: float, a1: float, a2: float, d0: float, d1: float, d2: float, h0: float, h1: float, h2: float) -> float:
    """``min_t max_i (|A_i + t D_i| - h_i)``: the six lines at 0, 1 and their 15 crossings."""
    best = np.inf
    for n in range(17):
        if n == 0:
            t = 0.0
        elif n == 1:
            t = 1.0
        else:
            m = n - 2  # the pairs (i, j), i < j, in numpy's order
            i = 0
            while m >= 5 - i:
                m -= 5 - i
                i += 1
            j = i + 1 + m
            alpha_i, beta_i = _box_line(i, a0, a1, a2, d0, d1, d2, h0, h1, h2)
            alpha_j, beta_j = _box_line(j, a0, a1, a2, d0, d1, d2, h0, h1, h2)
            slope = beta_i - beta_j
            t = _clip01((alpha_j - alpha_i) / slope) if slope != 0.0 else 0.0
        g = -np.inf
        for k in range(6):
            alpha, beta = _box_line(k, a0, a1, a2, d0, d1, d2, h0, h1, h2)
            g = max(g, alpha + t * beta)
        best = min(best, g)
    return best


@_jit
def _box_distance(a0: float, a1: float, a2: float, d0: float, d1: float, d2: float, h0: float, h1: float, h2: float) -> float:
    """Signed segment-box distance in the box frame, as ``_box_signed_distance_local`` [m]."""
    g0 = _box_slope(a0, a1, a2, d0, d1, d2, h0, h1, h2, 0.0)
    g1 = _box_slope(a0, a1, a2, d0, d1, d2, h0, h1, h2, 1.0)
    t_min = 0.0 if g0 >= 0.0 else 1.0
    if g0 < 0.0 and g1 > 0.0:
        # The piece between the last breakpoint with f' < 0 and the first with f' >= 0.
        t_lo, g_lo_at, t_hi, g_hi_at = 0.0, 0.0, 1.0, 0.0
        for k in range(6):
            i = k % 3
            a = a0 if i == 0 else (a1 if i == 1 else a2)
            d = d0 if i == 0 else (d1 if i == 1 else d2)
            h = h0 if i == 0 else (h1 if i == 1 else h2)
            bound = -h if k < 3 else h
            t = _clip01((bound - a) * (1.0 / d)) if d != 0.0 else 0.0
            g = _box_slope(a0, a1, a2, d0, d1, d2, h0, h1, h2, t)
            lo = t if g < 0.0 else 0.0
            hi = 1.0 if g < 0.0 else t
            if k == 0 or lo > t_lo:
                t_lo, g_lo_at = lo, g
            if k == 0 or hi < t_hi:
                t_hi, g_hi_at = hi, g
        g_lo = g_lo_at if t_lo > 0.0 else g0
        g_hi = g_hi_at if t_hi < 1.0 else g1
        rise = g_hi - g_lo
        step = (t_hi - t_lo) * (-g_lo / rise) if (g_lo < 0.0 and rise > 0.0) else 0.0
        t_min = min(t_lo + step, t_hi)
    f = 0.0
    e = max(abs(a0 + t_min * d0) - h0, 0.0)
    f += e * e
    e = max(abs(a1 + t_min * d1) - h1, 0.0)
    f += e * e
    e = max(abs(a2 + t_min * d2) - h2, 0.0)
    f += e * e
    out = math.sqrt(f)
    if f <= _TOUCH:
        depth = _box_depth(a0, a1, a2, d0, d1, d2, h0, h1, h2)
        if depth < 0.0:
            out = depth
    return out


@_jit
def _cylinder_local(
    ax: float, ay: float, az: float, dx: float, dy: float, dz: float, t: float, R: float, H: float
) -> tuple[float, float, float, float, float, float]:
    x = ax + t * dx
    y = ay + t * dy
    z = az + t * dz
    rho = math.sqrt(x * x + y * y)
    return x, y, z, rho, rho - R, abs(z) - H


@_jit
def _cylinder_point_sd(ax: float, ay: float, az: float, dx: float, dy: float, dz: float, t: float, R: float, H: float) -> float:
    _, _, _, _, er, ez = _cylinder_local(ax, ay, az, dx, dy, dz, t, R, H)
    if er > 0.0 or ez > 0.0:
        return math.hypot(max(er, 0.0), max(ez, 0.0))
    return max(er, ez)


@_jit
def _cylinder_outside_slope(ax: float, ay: float, az: float, dx: float, dy: float, dz: float, t: float, R: float, H: float) -> float:
    x, y, z, rho, er, ez = _cylinder_local(ax, ay, az, dx, dy, dz, t, R, H)
    radial = er * (x * dx + y * dy) / rho if er > 0.0 else 0.0
    return radial + max(ez, 0.0) * (dz if z >= 0.0 else -dz)


@_jit
def _cylinder_depth(ax: float, ay: float, az: float, dx: float, dy: float, dz: float, R: float, H: float) -> float:
    """``min_t max(rho - R, |z| - H)`` over the eight candidates of ``_cylinder_depth``."""
    c0 = ax * ax + ay * ay
    c1 = ax * dx + ay * dy
    c2 = dx * dx + dy * dy
    best = np.inf
    for n in range(8):
        if n == 0:
            t = 0.0
        elif n == 1:
            t = 1.0
        elif n == 2:
            t = -c1 / c2 if c2 > 0.0 else 0.0
        elif n == 3:
            t = -az / dz if dz != 0.0 else 0.0
        else:
            sign = 1.0 if n < 6 else -1.0
            u = sign * az + R - H
            v = sign * dz
            qa = c2 - v * v
            qb = c1 - u * v
            qc = c0 - u * u
            disc = max(qb * qb - qa * qc, 0.0)
            q = -(qb + math.copysign(math.sqrt(disc), qb))
            if n % 2 == 0:
                t = q / qa if qa != 0.0 else (-0.5 * qc / qb if qb != 0.0 else 0.0)
            else:
                t = qc / q if q != 0.0 else 0.0
        _, _, _, _, er, ez = _cylinder_local(ax, ay, az, dx, dy, dz, _clip01(t), R, H)
        best = min(best, max(er, ez))
    return best


@_jit
def _cylinder_bisection(ax: float, ay: float, az: float, dx: float, dy: float, dz: float, R: float, H: float) -> float:
    lo, hi = 0.0, 1.0
    for _ in range(_CYLINDER_ITERATIONS):
        t = 0.5 * (lo + hi)
        x, y, z, rho, er, ez = _cylinder_local(ax, ay, az, dx, dy, dz, t, R, H)
        w = x * dx + y * dy
        zp = dz if z >= 0.0 else -dz
        if er > 0.0:
            slope = er * w + max(ez, 0.0) * zp * rho
        elif ez > 0.0 or ez > er:
            slope = zp
        else:
            slope = w
        if slope < 0.0:
            lo = t
        else:
            hi = t
    return min(_cylinder_point_sd(ax, ay, az, dx, dy, dz, lo, R, H), _cylinder_point_sd(ax, ay, az, dx, dy, dz, hi, R, H))


@_jit
def _cylinder_newton(ax: float, ay: float, az: float, dx: float, dy: float, dz: float, R: float, H: float, slope0: float, slope1: float) -> float:
    """Safeguarded Newton on ``phi'`` (``_cylinder_newton``), bisection if it runs out."""
    lo, hi = 0.0, 1.0
    g0 = slope0 / _cylinder_point_sd(ax, ay, az, dx, dy, dz, 0.0, R, H)
    g1 = slope1 / _cylinder_point_sd(ax, ay, az, dx, dy, dz, 1.0, R, H)
    t = min(max(g0 / (g0 - g1), 1e-3), 1.0 - 1e-3)
    step_size = 0.5
    c2 = dx * dx + dy * dy
    for _ in range(_NEWTON_ITERATIONS):
        x, y, z, rho, er, ez = _cylinder_local(ax, ay, az, dx, dy, dz, t, R, H)
        rim = er > 0.0
        rho_t = (x * dx + y * dy) / rho if rim else 0.0
        zp = (dz if z >= 0.0 else -dz) if ez > 0.0 else 0.0
        erp = max(er, 0.0)
        ezp = max(ez, 0.0)
        phi = math.sqrt(erp * erp + ezp * ezp)
        apart = phi > 0.0
        safe_phi = phi if apart else 1.0
        g = (erp * rho_t + ezp * zp) / safe_phi if apart else 0.0
        if g < 0.0:
            lo = t
        else:
            hi = t
        if abs(g) * (hi - lo) <= _NEWTON_TOLERANCE:
            return phi if apart else 0.0
        rho_tt = (c2 - rho_t * rho_t) / rho if rim else 0.0
        curvature = (rho_t * rho_t + erp * rho_tt + zp * zp - g * g) / safe_phi
        newton = curvature > 0.0
        step = g / (curvature if newton else 1.0)
        if newton and t - step > lo and t - step < hi and 2.0 * abs(step) <= step_size:
            t = t - step
            step_size = abs(step)
        else:
            t = 0.5 * (lo + hi)
            step_size = 0.5 * (hi - lo)
    return _cylinder_bisection(ax, ay, az, dx, dy, dz, R, H)


@_jit
def _cylinder_distance(ax: float, ay: float, az: float, dx: float, dy: float, dz: float, R: float, H: float) -> float:
    """Signed segment-cylinder distance in the cylinder frame (``_cylinder_signed_distance_local``) [m]."""
    c1 = ax * dx + ay * dy
    c2 = dx * dx + dy * dy
    radial = c2 > 0.0
    t_rho = -c1 / c2 if radial else 0.0
    if dz != 0.0:
        inverse = 1.0 / dz
        t1 = (-H - az) * inverse
        t2 = (H - az) * inverse
        lo = max(min(t1, t2), 0.0)
        hi = min(max(t1, t2), 1.0)
    else:
        lo = 0.0 if abs(az) <= H else np.inf
        hi = 1.0
    t = min(max(t_rho, lo), hi)
    x = ax + t * dx
    y = ay + t * dy
    if lo <= hi and x * x + y * y <= R * R:
        return _cylinder_depth(ax, ay, az, dx, dy, dz, R, H)
    slope0 = _cylinder_outside_slope(ax, ay, az, dx, dy, dz, 0.0, R, H)
    slope1 = _cylinder_outside_slope(ax, ay, az, dx, dy, dz, 1.0, R, H)
    if slope0 >= 0.0:
        return _cylinder_point_sd(ax, ay, az, dx, dy, dz, 0.0, R, H)
    if slope1 <= 0.0:
        return _cylinder_point_sd(ax, ay, az, dx, dy, dz, 1.0, R, H)
    x = ax + t_rho * dx
    y = ay + t_rho * dy
    if radial and t_rho > 0.0 and t_rho < 1.0 and x * x + y * y > R * R and abs(az + t_rho * dz) <= H:
        return _cylinder_point_sd(ax, ay, az, dx, dy, dz, t_rho, R, H)
    return _cylinder_newton(ax, ay, az, dx, dy, dz, R, H, slope0, slope1)


@_jit(inline="always")
def _obstacle_distance(
    kind: int, rotations: np.ndarray, sizes: np.ndarray, centers: np.ndarray, o: int, seg: np.ndarray, b: int, k: int, cap: int
) -> float:
    """Distance from segment ``seg[b, k, cap]`` (a xyz, b xyz) to obstacle ``o``, before the
    radii [m]. (Indices, not array views: a view costs two reference counts in numba.)
    """
    cx, cy, cz = centers[o, 0], centers[o, 1], centers[o, 2]
    ax, ay, az = seg[b, k, cap, 0], seg[b, k, cap, 1], seg[b, k, cap, 2]
    bx, by, bz = seg[b, k, cap, 3], seg[b, k, cap, 4], seg[b, k, cap, 5]
    if kind == SPHERE:
        return _segment_point(ax, ay, az, bx, by, bz, cx, cy, cz) - sizes[o, 0]
    # R^T (a - c) and R^T (b - a).
    ux, uy, uz = ax - cx, ay - cy, az - cz
    vx, vy, vz = bx - ax, by - ay, bz - az
    a0 = rotations[o, 0, 0] * ux + rotations[o, 1, 0] * uy + rotations[o, 2, 0] * uz
    a1 = rotations[o, 0, 1] * ux + rotations[o, 1, 1] * uy + rotations[o, 2, 1] * uz
    a2 = rotations[o, 0, 2] * ux + rotations[o, 1, 2] * uy + rotations[o, 2, 2] * uz
    d0 = rotations[o, 0, 0] * vx + rotations[o, 1, 0] * vy + rotations[o, 2, 0] * vz
    d1 = rotations[o, 0, 1] * vx + rotations[o, 1, 1] * vy + rotations[o, 2, 1] * vz
    d2 = rotations[o, 0, 2] * vx + rotations[o, 1, 2] * vy + rotations[o, 2, 2] * vz
    if kind == BOX:
        return _box_distance(a0, a1, a2, d0, d1, d2, sizes[o, 0], sizes[o, 1], sizes[o, 2])
    return _cylinder_distance(a0, a1, a2, d0, d1, d2, sizes[o, 0], sizes[o, 1])


@_jit(nrt=False)
def _sphere_clearances(
    seg: np.ndarray,
    b: int,
    clear: np.ndarray,
    row: int,
    radii: np.ndarray,
    scene_margin: float,
    kinds: np.ndarray,
    centers: np.ndarray,
    sizes: np.ndarray,
    near: np.ndarray,
    axes: np.ndarray,
    column: np.ndarray,
) -> None:
    """The clearances of every capsule of ``seg[b] (K, C, 6)`` to every sphere ``near`` says
    to compute, into ``clear[row] (K, P)`` [m]: ``_obstacle_distance`` less the radii, the
    same operations, each (capsule, sphere) column of samples in one loop that LLVM
    vectorises (2.5x as fast as one element at a time, the copy included; it if-converts
    ``_segment_point``'s branches). For that the axes are copied into ``axes (C, 6, K)``,
    samples innermost (with the samples outermost, as in ``seg``, the loop stays scalar),
    each column is computed into ``column (K,)``, and then written into ``clear``, whose
    rows are samples.
    """
    K, C, O = seg.shape[1], seg.shape[2], kinds.shape[0]
    for k in range(K):
        for cap in range(C):
            for e in range(6):
                axes[cap, e, k] = seg[b, k, cap, e]
    for cap in range(C):
        for o in range(O):
            if not near[o] or kinds[o] != SPHERE:
                continue
            px, py, pz = centers[o, 0], centers[o, 1], centers[o, 2]
            radius, inflation = sizes[o, 0], radii[cap] + scene_margin
            for k in range(K):
                ax, ay, az = axes[cap, 0, k], axes[cap, 1, k], axes[cap, 2, k]
                distance = _segment_point(ax, ay, az, axes[cap, 3, k], axes[cap, 4, k], axes[cap, 5, k], px, py, pz)
                column[k] = (distance - radius) - inflation
            for k in range(K):
                clear[row, k, cap * O + o] = column[k]


@_jit(inline="always")
def _point_shape_distance(
    kind: int, rotations: np.ndarray, sizes: np.ndarray, cx: float, cy: float, cz: float, o: int, mx: float, my: float, mz: float
) -> float:
    """A lower bound on the distance from point ``m`` to box or cylinder ``o`` (centre
    ``c``) [m], 0 inside it: the exact distance in its frame, less ``_POINT_SLACK`` for
    rounding. Where it exceeds half a capsule axis whose midpoint is ``m``, the whole axis is
    outside the shape, and the capsule's clearance is at least this less its half length
    and radius; for a flat box (a shelf board) or a long cylinder that is far tighter than
    the bounding balls. (Inside, the clearance is minus a depth that can exceed the half
    length: the bound is not used there.)
    """
    ux, uy, uz = mx - cx, my - cy, mz - cz
    l0 = rotations[o, 0, 0] * ux + rotations[o, 1, 0] * uy + rotations[o, 2, 0] * uz
    l1 = rotations[o, 0, 1] * ux + rotations[o, 1, 1] * uy + rotations[o, 2, 1] * uz
    l2 = rotations[o, 0, 2] * ux + rotations[o, 1, 2] * uy + rotations[o, 2, 2] * uz
    if kind == BOX:
        e0 = max(abs(l0) - sizes[o, 0], 0.0)
        e1 = max(abs(l1) - sizes[o, 1], 0.0)
        e2 = max(abs(l2) - sizes[o, 2], 0.0)
    else:
        e0 = max(math.sqrt(l0 * l0 + l1 * l1) - sizes[o, 0], 0.0)
        e1 = 0.0
        e2 = max(abs(l2) - sizes[o, 1], 0.0)
    return math.sqrt(e0 * e0 + e1 * e1 + e2 * e2) - _POINT_SLACK


# --- sines and cosines of joint values, many at a time ---


@_jit(inline="always")
def _sincos_scalar(x: float) -> tuple[float, float]:
    """``(sin x, cos x)`` for ``|x| < trig.SINCOS_RANGE`` [rad]: :func:`ipoa.kernels.trig.sincos`
    on one value, the same operations in the same order (the same bits; keep the two in
    step). It has no call and no branch, so a loop of it is vectorised: a third of libm's
    time on a candidate's 343 values.
    """
    fn = np.floor(x * trig.INVERSE_HALF_PI + 0.5)  # a float: no conversion to an integer, here or below
    t = x - fn * trig.HALF_PI_1  # exact
    w = fn * trig.HALF_PI_2
    r = t - w
    w = fn * trig.HALF_PI_2_TAIL - ((t - r) - w)
    y0 = r - w  # x - fn pi / 2 = y0 + y1, |y0| <= pi / 4
    y1 = (r - y0) - w
    z = y0 * y0
    v = z * y0
    rs = trig.SIN_2 + z * (trig.SIN_3 + z * (trig.SIN_4 + z * (trig.SIN_5 + z * trig.SIN_6)))
    sine = y0 + v * (trig.SIN_1 + z * rs) if y1 == 0.0 else y0 - ((z * (0.5 * y1 - v * rs) - y1) - v * trig.SIN_1)
    zz = z * z
    rc = z * (trig.COS_1 + z * (trig.COS_2 + z * trig.COS_3)) + zz * zz * (trig.COS_4 + z * (trig.COS_5 + z * trig.COS_6))
    hz = 0.5 * z
    w = 1.0 - hz
    cosine = w + (((1.0 - w) - hz) + (z * rc - y0 * y1))
    quadrant = fn - 4.0 * np.floor(0.25 * fn)  # fn mod 4: 0, 1, 2 or 3
    odd = quadrant == 1.0 or quadrant == 3.0
    a = cosine if odd else sine
    b = sine if odd else cosine
    a = -a if quadrant >= 2.0 else a
    b = -b if quadrant == 1.0 or quadrant == 2.0 else b
    return (x if abs(x) < trig.SIN_IS_ARGUMENT else a), b


@_jit(inline="always")
def _sincos_into(values: np.ndarray, s: np.ndarray, c: np.ndarray) -> None:
    """The sine and cosine of every value of the 1-d ``values`` into ``s`` and ``c`` [rad]:
    first in one loop the compiler vectorises, then libm's for the values beyond
    ``trig.SINCOS_RANGE``.
    """
    for i in range(values.shape[0]):
        s[i], c[i] = _sincos_scalar(values[i])
    for i in range(values.shape[0]):
        if not abs(values[i]) < trig.SINCOS_RANGE:
            s[i], c[i] = math.sin(values[i]), math.cos(values[i])


@_jit(inline="always")
def _fill_sincos(q: np.ndarray, sines: np.ndarray, cosines: np.ndarray) -> None:
    """The sine and cosine of every value of ``q`` into ``sines`` and ``cosines`` [rad]: all
    three C-contiguous and of one shape (the two are the caller's scratch arrays, written
    through ``ravel()``, which is a view only of a contiguous array). Not in a kernel
    compiled without reference counting (``ravel`` returns an array): there, row by row
    with :func:`_sincos_into`.
    """
    _sincos_into(q.ravel(), sines.ravel(), cosines.ravel())


@_jit(inline="always")
def _row_sincos(q: np.ndarray, row: int, sines: np.ndarray, cosines: np.ndarray) -> None:
    """The sine and cosine of every value of ``q[row]`` into ``sines[0]`` and ``cosines[0]`` [rad]."""
    for j in range(q.shape[1]):
        x = q[row, j]
        sines[0, j], cosines[0, j] = _sincos_scalar(x) if abs(x) < trig.SINCOS_RANGE else (math.sin(x), math.cos(x))


# --- the generation ---


@_jit(inline="always")
def _forward(
    q: np.ndarray,
    row_q: int,
    sines: np.ndarray,
    cosines: np.ndarray,
    row_sincos: int,
    fk_rotation: np.ndarray,
    fk_translation: np.ndarray,
    fk_prismatic: np.ndarray,
    slot_start: np.ndarray,
    slot_local: np.ndarray,
    slots: np.ndarray,
    record: bool,
    origins: np.ndarray,
    axes: np.ndarray,
) -> None:
    """The chain walk of ``ChainKinematics._compute`` for configuration ``q[row_q]``: every
    distinct point into ``slots (U, 3)``, and if ``record`` each joint's origin and axis
    (up to the depth) into ``origins`` and ``axes`` ``(D, 3)`` [m]. The rotation is kept
    as its three world-frame columns (nine scalars); zero coefficients are skipped. A
    revolute joint's sine and cosine are read from ``sines[row_sincos]`` and ``cosines[row_sincos]``
    (:func:`_fill_sincos` or :func:`_row_sincos` of ``q``).
    """
    depth = fk_rotation.shape[0]
    px = py = pz = 0.0
    xx, xy, xz = 1.0, 0.0, 0.0
    yx, yy, yz = 0.0, 1.0, 0.0
    zx, zy, zz = 0.0, 0.0, 1.0
    for n in range(depth + 1):
        for u in range(slot_start[n], slot_start[n + 1]):
            ox, oy, oz = px, py, pz
            cx, cy, cz = slot_local[u, 0], slot_local[u, 1], slot_local[u, 2]
            if cx != 0.0:
                ox, oy, oz = ox + cx * xx, oy + cx * xy, oz + cx * xz
            if cy != 0.0:
                ox, oy, oz = ox + cy * yx, oy + cy * yy, oz + cy * yz
            if cz != 0.0:
                ox, oy, oz = ox + cz * zx, oy + cz * zy, oz + cz * zz
            slots[u, 0], slots[u, 1], slots[u, 2] = ox, oy, oz
        if n == depth:
            break
        tx, ty, tz = fk_translation[n, 0], fk_translation[n, 1], fk_translation[n, 2]
        if tx != 0.0:
            px, py, pz = px + tx * xx, py + tx * xy, pz + tx * xz
        if ty != 0.0:
            px, py, pz = px + ty * yx, py + ty * yy, pz + ty * yz
        if tz != 0.0:
            px, py, pz = px + tz * zx, py + tz * zy, pz + tz * zz
        # The three columns of R @ R_M (zero coefficients skipped, as in numpy).
        a0x = a0y = a0z = a1x = a1y = a1z = a2x = a2y = a2z = 0.0
        for row in range(3):
            if row == 0:
                ex, ey, ez = xx, xy, xz
            elif row == 1:
                ex, ey, ez = yx, yy, yz
            else:
                ex, ey, ez = zx, zy, zz
            m = fk_rotation[n, row, 0]
            if m != 0.0:
                a0x, a0y, a0z = a0x + m * ex, a0y + m * ey, a0z + m * ez
            m = fk_rotation[n, row, 1]
            if m != 0.0:
                a1x, a1y, a1z = a1x + m * ex, a1y + m * ey, a1z + m * ez
            m = fk_rotation[n, row, 2]
            if m != 0.0:
                a2x, a2y, a2z = a2x + m * ex, a2y + m * ey, a2z + m * ez
        if record:
            origins[n, 0], origins[n, 1], origins[n, 2] = px, py, pz
            axes[n, 0], axes[n, 1], axes[n, 2] = a2x, a2y, a2z
        if fk_prismatic[n]:
            s = q[row_q, n]
            px, py, pz = px + a2x * s, py + a2y * s, pz + a2z * s
            xx, xy, xz, yx, yy, yz = a0x, a0y, a0z, a1x, a1y, a1z
        else:
            c = cosines[row_sincos, n]
            s = sines[row_sincos, n]
            xx, xy, xz = a0x * c + a1x * s, a0y * c + a1y * s, a0z * c + a1z * s
            yx, yy, yz = a1x * c - a0x * s, a1y * c - a0y * s, a1z * c - a0z * s
        zx, zy, zz = a2x, a2y, a2z


@_jit(inline="always")
def _add_along(
    ox: np.ndarray,
    oy: np.ndarray,
    oz: np.ndarray,
    cx: float,
    cy: float,
    cz: float,
    xx: np.ndarray,
    xy: np.ndarray,
    xz: np.ndarray,
    yx: np.ndarray,
    yy: np.ndarray,
    yz: np.ndarray,
    zx: np.ndarray,
    zy: np.ndarray,
    zz: np.ndarray,
) -> None:
    """``o += cx x + cy y + cz z`` for every configuration ``k`` of the arrays: the local
    offset ``c`` [m] along the rotation's columns ``x``, ``y``, ``z``, term by term in that
    order, a zero coefficient skipped (as :func:`_forward` adds).
    """
    K = ox.shape[0]
    if cx != 0.0:
        for k in range(K):
            ox[k], oy[k], oz[k] = ox[k] + cx * xx[k], oy[k] + cx * xy[k], oz[k] + cx * xz[k]
    if cy != 0.0:
        for k in range(K):
            ox[k], oy[k], oz[k] = ox[k] + cy * yx[k], oy[k] + cy * yy[k], oz[k] + cy * yz[k]
    if cz != 0.0:
        for k in range(K):
            ox[k], oy[k], oz[k] = ox[k] + cz * zx[k], oy[k] + cz * zy[k], oz[k] + cz * zz[k]


@_jit(nrt=False)
def _forward_samples(
    q: np.ndarray,
    sines: np.ndarray,
    cosines: np.ndarray,
    fk_rotation: np.ndarray,
    fk_translation: np.ndarray,
    fk_prismatic: np.ndarray,
    slot_start: np.ndarray,
    slot_local: np.ndarray,
    points: np.ndarray,
    state: np.ndarray,
) -> None:
    """:func:`_forward` for many configurations at once, the configurations innermost: every
    distinct point of configuration ``k`` into ``points[:, :, k] (U, 3, K)`` [m], the same
    operations in the same order (the same bits), each step a loop over the configurations.

    ``q (dof, K)`` holds the joint values column by column, ``sines`` and ``cosines`` ``(dof,
    K)`` their sines and cosines (:func:`_sincos_into` of each row of ``q``); ``state (21, K)`` is scratch
    space for the walk's position, rotation columns and the next joint's. Whether a
    coefficient is zero is the model's, the same for every configuration: the test is made
    once per step, not once per configuration. Measured on the UR5's 49 samples of a
    candidate: 1.5x as fast as a walk per configuration (the loops carry no dependence from
    one configuration to the next, so their latencies overlap). LLVM does not vectorise these
    loops yet (their assembly is scalar), though simple loops of the same form vectorise on
    their own: the next lever here.
    """
    K = q.shape[1]
    depth = fk_rotation.shape[0]
    px, py, pz = state[0], state[1], state[2]
    xx, xy, xz, yx, yy, yz, zx, zy, zz = state[3], state[4], state[5], state[6], state[7], state[8], state[9], state[10], state[11]
    a0x, a0y, a0z, a1x, a1y, a1z = state[12], state[13], state[14], state[15], state[16], state[17]
    a2x, a2y, a2z = state[18], state[19], state[20]
    for k in range(K):
        px[k] = py[k] = pz[k] = 0.0
        xx[k], xy[k], xz[k] = 1.0, 0.0, 0.0
        yx[k], yy[k], yz[k] = 0.0, 1.0, 0.0
        zx[k], zy[k], zz[k] = 0.0, 0.0, 1.0
    for n in range(depth + 1):
        for u in range(slot_start[n], slot_start[n + 1]):
            cx, cy, cz = slot_local[u, 0], slot_local[u, 1], slot_local[u, 2]
            ox, oy, oz = points[u, 0], points[u, 1], points[u, 2]
            for k in range(K):
                ox[k], oy[k], oz[k] = px[k], py[k], pz[k]
            _add_along(ox, oy, oz, cx, cy, cz, xx, xy, xz, yx, yy, yz, zx, zy, zz)
        if n == depth:
            break
        _add_along(px, py, pz, fk_translation[n, 0], fk_translation[n, 1], fk_translation[n, 2], xx, xy, xz, yx, yy, yz, zx, zy, zz)
        # The three columns of R @ R_M (zero coefficients skipped, as in numpy).
        for k in range(K):
            a0x[k] = a0y[k] = a0z[k] = a1x[k] = a1y[k] = a1z[k] = a2x[k] = a2y[k] = a2z[k] = 0.0
        for row in range(3):
            if row == 0:
                ex, ey, ez = xx, xy, xz
            elif row == 1:
                ex, ey, ez = yx, yy, yz
            else:
                ex, ey, ez = zx, zy, zz
            m = fk_rotation[n, row, 0]
            if m != 0.0:
                for k in range(K):
                    a0x[k], a0y[k], a0z[k] = a0x[k] + m * ex[k], a0y[k] + m * ey[k], a0z[k] + m * ez[k]
            m = fk_rotation[n, row, 1]
            if m != 0.0:
                for k in range(K):
                    a1x[k], a1y[k], a1z[k] = a1x[k] + m * ex[k], a1y[k] + m * ey[k], a1z[k] + m * ez[k]
            m = fk_rotation[n, row, 2]
            if m != 0.0:
                for k in range(K):
                    a2x[k], a2y[k], a2z[k] = a2x[k] + m * ex[k], a2y[k] + m * ey[k], a2z[k] + m * ez[k]
        if fk_prismatic[n]:
            for k in range(K):
                d = q[n, k]
                px[k], py[k], pz[k] = px[k] + a2x[k] * d, py[k] + a2y[k] * d, pz[k] + a2z[k] * d
                xx[k], xy[k], xz[k], yx[k], yy[k], yz[k] = a0x[k], a0y[k], a0z[k], a1x[k], a1y[k], a1z[k]
        else:
            c, s = cosines[n], sines[n]
            for k in range(K):
                xx[k], xy[k], xz[k] = a0x[k] * c[k] + a1x[k] * s[k], a0y[k] * c[k] + a1y[k] * s[k], a0z[k] * c[k] + a1z[k] * s[k]
                yx[k], yy[k], yz[k] = a1x[k] * c[k] - a0x[k] * s[k], a1y[k] * c[k] - a0y[k] * s[k], a1z[k] * c[k] - a0z[k] * s[k]
        for k in range(K):
            zx[k], zy[k], zz[k] = a2x[k], a2y[k], a2z[k]


@_jit(inline="always")
def _threshold(travel: np.ndarray, b: int, k: int, p: int, K: int, safety_margin: float) -> float:
    """``Fitness._exact_below`` of sample ``k`` and pair ``p`` [m]."""
    if k == 0:
        near = travel[b, 0, p]
    elif k == K - 1:
        near = travel[b, K - 2, p]
    else:
        near = max(travel[b, k, p], travel[b, k - 1, p])
    return safety_margin + near + 1e-9


@_jit(inline="always")
def _completed_estimate(clear: np.ndarray, travel: np.ndarray, b: int, k: int, p: int, m: float, e: float) -> float:
    """The between-sample estimate of pair ``p`` from sample ``k`` to ``k + 1`` of candidate
    ``b`` [m], from its first secant ``e``: with more than two samples, raised to the secants
    through the neighbouring samples extended into the step, each neighbour capped at its
    threshold (``Fitness._exact_below``, margin ``m``). ``clear (K, P)``: the candidate's
    clearances [m]; ``travel (B, K - 1, P)``: every candidate's travels [m].
    """
    K = clear.shape[0]
    if K > 2:
        if k >= 1:
            inner = clear[k, p]
            capped = min(clear[k - 1, p], _threshold(travel, b, k - 1, p, K, m))
            e = max(e, inner + min(inner - capped, 0.0))
        if k <= K - 3:
            inner = clear[k + 1, p]
            capped = min(clear[k + 2, p], _threshold(travel, b, k + 2, p, K, m))
            e = max(e, inner + min(inner - capped, 0.0))
    return e


# The steps of compute_generation for one candidate, inlined into its workers: as calls (arrays as
# arguments, not the kernel's own) the paper arm's small generations ran 4-6 % slower.


@_jit(inline="always")
def _candidate_samples(
    waypoints: np.ndarray,
    b: int,
    through: bool,
    taus: np.ndarray,
    blend: np.ndarray,
    velocity: np.ndarray,
    acceleration: np.ndarray,
    jerk: np.ndarray,
    q: np.ndarray,
    durations: np.ndarray,
    via: np.ndarray,
) -> None:
    """Step 1 for candidate ``b``: its collision samples into ``q (K, dof)`` [rad]."""
    W, dof = waypoints.shape[1], waypoints.shape[2]
    L = W - 1
    S = taus.shape[0]
    for j in range(dof):
        q[0, j] = waypoints[b, 0, j]
    if not through:
        for leg in range(L):
            for i in range(1, S):
                for j in range(dof):
                    q0 = waypoints[b, leg, j]
                    q[leg * (S - 1) + i, j] = q0 + (waypoints[b, leg + 1, j] - q0) * blend[i]
        return
    for leg in range(L):
        longest = -np.inf
        for j in range(dof):
            d = abs(waypoints[b, leg + 1, j] - waypoints[b, leg, j])
            by_velocity = 15.0 / 8.0 * d / velocity[j]
            by_acceleration = math.sqrt(10.0 * math.sqrt(3.0) / 3.0 * d / acceleration[j])
            by_jerk = np.cbrt(60.0 * d / jerk[j])
            longest = max(longest, max(max(by_velocity, by_acceleration), by_jerk))
        durations[leg] = longest
    for w in range(1, W - 1):
        for j in range(dof):
            left = (waypoints[b, w, j] - waypoints[b, w - 1, j]) / durations[w - 1] if durations[w - 1] > 0 else 0.0
            right = (waypoints[b, w + 1, j] - waypoints[b, w, j]) / durations[w] if durations[w] > 0 else 0.0
            via[w, j] = 0.5 * (left + right) if np.sign(left) * np.sign(right) > 0 else 0.0
    for leg in range(L):
        T = durations[leg]
        safe = T if T > 0 else 1.0
        for j in range(dof):
            q0 = waypoints[b, leg, j]
            h = waypoints[b, leg + 1, j] - q0
            v0, v1 = via[leg, j], via[leg + 1, j]
            if T > 0:
                c1 = v0
                c3 = (20 * h - (8 * v1 + 12 * v0) * safe) / (2 * safe**3)
                c4 = (-30 * h + (14 * v1 + 16 * v0) * safe) / (2 * safe**4)
                c5 = (12 * h - 6 * (v1 + v0) * safe) / (2 * safe**5)
            else:
                c1 = c3 = c4 = c5 = 0.0
            for i in range(1, S):
                t = taus[i] * T
                value = ((((c5 * t + c4) * t + c3) * t + 0.0) * t + c1) * t + q0
                q[leg * (S - 1) + i, j] = value


@_jit(inline="always")
def _candidate_bodies(
    q: np.ndarray,
    seg: np.ndarray,
    row: int,
    fk_rotation: np.ndarray,
    fk_translation: np.ndarray,
    fk_prismatic: np.ndarray,
    slot_start: np.ndarray,
    slot_local: np.ndarray,
    point_slot: np.ndarray,
    points: np.ndarray,
    columns: np.ndarray,
    sines: np.ndarray,
    cosines: np.ndarray,
    state: np.ndarray,
    density: int,
    weights: np.ndarray,
    variation: np.ndarray,
) -> tuple[float, float]:
    """Step 2 for the samples ``q (K, dof)`` of one candidate: the capsule axes of every
    sample into ``seg[row] (K, C, 6)`` [m]; returns its joint variation and path length.
    ``points (U, 3, K)``, ``columns``, ``sines``, ``cosines`` ``(dof, K)`` and ``state (21,
    K)`` are scratch space for :func:`_forward_samples`.
    """
    K, dof = q.shape
    C = seg.shape[2]
    tip = 2 * C
    for j in range(dof):
        variation[j] = 0.0
    length = 0.0
    tx0 = ty0 = tz0 = 0.0
    for k in range(K):
        for j in range(dof):
            columns[j, k] = q[k, j]
    for j in range(dof):
        _sincos_into(columns[j], sines[j], cosines[j])
    _forward_samples(columns, sines, cosines, fk_rotation, fk_translation, fk_prismatic, slot_start, slot_local, points, state)
    st = point_slot[tip]
    for k in range(K):
        for cap in range(C):
            sa, sb = point_slot[cap], point_slot[C + cap]
            for i in range(3):
                seg[row, k, cap, i] = points[sa, i, k]
                seg[row, k, cap, 3 + i] = points[sb, i, k]
        if k % density == 0:
            tx, ty, tz = points[st, 0, k], points[st, 1, k], points[st, 2, k]
            if k > 0:
                dx, dy, dz = tx - tx0, ty - ty0, tz - tz0
                length += math.sqrt(dx * dx + dy * dy + dz * dz)
                for j in range(dof):
                    variation[j] += abs(q[k, j] - q[k - density, j])
            tx0, ty0, tz0 = tx, ty, tz
    jv = 0.0
    for j in range(dof):
        jv += variation[j] * weights[j]
    return jv, length


@_jit(inline="always")
def _candidate_travel(
    seg: np.ndarray,
    row: int,
    travel: np.ndarray,
    b: int,
    O: int,
    floor_capsules: np.ndarray,
    self_pairs: np.ndarray,
    step: np.ndarray,
    rise: np.ndarray,
) -> None:
    """Step 3 for one candidate: the travel of every pair from sample k to k + 1, from the
    axes ``seg[row]`` into ``travel[b] (K - 1, P)`` [m].
    """
    K, C = seg.shape[1], seg.shape[2]
    F = floor_capsules.shape[0]
    Q = self_pairs.shape[0]
    for k in range(K - 1):
        for cap in range(C):
            dx, dy, dz = (
                seg[row, k + 1, cap, 0] - seg[row, k, cap, 0],
                seg[row, k + 1, cap, 1] - seg[row, k, cap, 1],
                seg[row, k + 1, cap, 2] - seg[row, k, cap, 2],
            )
            ex, ey, ez = (
                seg[row, k + 1, cap, 3] - seg[row, k, cap, 3],
                seg[row, k + 1, cap, 4] - seg[row, k, cap, 4],
                seg[row, k + 1, cap, 5] - seg[row, k, cap, 5],
            )
            step[cap] = math.sqrt(max(dx * dx + dy * dy + dz * dz, ex * ex + ey * ey + ez * ez))
            rise[cap] = math.sqrt(max(dz * dz, ez * ez))
        for cap in range(C):
            for o in range(O):
                travel[b, k, cap * O + o] = step[cap]
        for f in range(F):
            travel[b, k, C * O + f] = rise[floor_capsules[f]]
        for n in range(Q):
            travel[b, k, C * O + F + n] = step[self_pairs[n, 0]] + step[self_pairs[n, 1]]


@_jit(inline="always")
def _candidate_terms(
    clear: np.ndarray,
    travel: np.ndarray,
    b: int,
    safety_margin: float,
    between: bool,
    collision_weight: float,
    collision_offset: float,
    pair_looseness: np.ndarray,
    pair_covered: np.ndarray,
) -> tuple[float, float, bool]:
    """Steps 5 and 6 for candidate ``b`` from its clearances ``clear[b] (K, P)`` and travels
    ``travel[b]`` [m]: ``(penalty, min_clearance, touched)``.

    5. A depth term max(m - c, 0) is added only where it is not 0, and an estimate e_k is
    completed only where it can count: its first secant bounds it from below, and one at
    or above both the margin and the smallest value so far changes neither the sum nor the
    minimum (adding 0 and skipping are exact: the same bits).
    6. Whether the exact level would change the candidate (ExactModel.refine(deep=False) at
    the safety margin): an element under the margin on a covered pair, and none surely
    under it (deeper than the pair's looseness, or on a pair without an exact level).
    """
    K, P = clear.shape[1], clear.shape[2]
    m = safety_margin
    exact = pair_covered.shape[0] == P
    below = safety_margin + 1e-9
    needs = False
    certain = False
    depth_sum = 0.0
    lowest = np.inf
    for k in range(K):
        for p in range(P):
            c = clear[b, k, p]
            if c < m:
                depth_sum += m - c
            if c < lowest:
                lowest = c
            if exact and c < below:
                if c + (pair_looseness[p] if pair_covered[p] else 0.0) < below:
                    certain = True
                elif pair_covered[p]:
                    needs = True
    touched = needs and not certain
    if P == 0:
        return 0.0, np.inf, touched
    if between:
        extra = 0.0
        candidate = clear[b]
        for k in range(K - 1):
            for p in range(P):
                e = 0.5 * (candidate[k, p] + candidate[k + 1, p] - travel[b, k, p])
                if e >= m and e >= lowest:
                    continue
                e = _completed_estimate(candidate, travel, b, k, p, m, e)
                if e < m:
                    extra += m - e
                if e < lowest:
                    lowest = e
        depth_sum = depth_sum + extra
    penalty = collision_weight * depth_sum + collision_offset * (1.0 if lowest < m else 0.0)
    return penalty, lowest, touched


# compute_generation's loops over the candidates, compiled without reference counting (see
# _jit): the steps they inline bind many arrays, and numba's counts of them were a fifth of a
# plan's time. The arguments come grouped as compute_generation packs them.


@_jit(inline="always")
def _candidate_motion(
    waypoints: np.ndarray, b: int, row: int, legs: tuple, chain: tuple, scene: tuple, settings: tuple, out: tuple, scratch: tuple, seg: np.ndarray
) -> None:
    """Steps 1-3 for candidate ``b``: its samples, its capsule axes into ``seg[row]``, its
    joint variation and path length, and (with between) its travels; the arguments grouped
    as compute_generation packs them.
    """
    through, taus, blend, velocity, acceleration, jerk = legs
    fk_rotation, fk_translation, fk_prismatic, slot_start, slot_local, point_slot = chain
    _, _, kinds, _, _, _, _, floor_capsules, _, self_pairs = scene
    weights, _, _, _, density, between, _, _ = settings
    samples, _, travel, joint_variation, path_length, _, _, _ = out
    points, columns, sines, cosines, state, variation, durations, via, step, rise = scratch
    _candidate_samples(waypoints, b, through, taus, blend, velocity, acceleration, jerk, samples[b], durations, via)
    joint_variation[b], path_length[b] = _candidate_bodies(
        samples[b],
        seg,
        row,
        fk_rotation,
        fk_translation,
        fk_prismatic,
        slot_start,
        slot_local,
        point_slot,
        points,
        columns,
        sines,
        cosines,
        state,
        density,
        weights,
        variation,
    )
    if between:
        _candidate_travel(seg, row, travel, b, kinds.shape[0], floor_capsules, self_pairs, step, rise)


@_jit(nrt=False)
def _generation_one_by_one(
    waypoints: np.ndarray, legs: tuple, chain: tuple, scene: tuple, settings: tuple, out: tuple, scratch: tuple, seg: np.ndarray
) -> int:
    """Every candidate from its samples to its terms, one at a time, its axes in ``seg (1,
    K, C, 6)`` (the obstacles all exact, so the threshold the batch's largest travel sets
    is not read; without between it is the margin's); returns the near self-pair elements
    counted (:func:`_clearances_counted`).
    """
    radii, scene_margin, kinds, centers, rotations, sizes, bounding, floor_capsules, floor_height, self_pairs = scene
    _, collision_weight, collision_offset, safety_margin, _, between, pair_looseness, pair_covered = settings
    _, clear, travel, _, _, penalty, min_clearance, touched = out
    P = clear.shape[2]
    near = 0
    for b in range(waypoints.shape[0]):
        _candidate_motion(waypoints, b, 0, legs, chain, scene, settings, out, scratch, seg)
        if P:
            near += _clearances_counted(
                seg,
                clear,
                travel,
                radii,
                scene_margin,
                kinds,
                centers,
                rotations,
                sizes,
                bounding,
                floor_capsules,
                floor_height,
                self_pairs,
                safety_margin,
                between,
                safety_margin + 1e-9,
                True,
                False,
                b,
            )
        penalty[b], min_clearance[b], touched[b] = _candidate_terms(
            clear, travel, b, safety_margin, between, collision_weight, collision_offset, pair_looseness, pair_covered
        )
    return near


@_jit(nrt=False)
def _generation_motions(
    waypoints: np.ndarray, legs: tuple, chain: tuple, scene: tuple, settings: tuple, out: tuple, scratch: tuple, seg: np.ndarray
) -> float:
    """The batch path's first step: every candidate's samples, capsule axes (into ``seg (B,
    K, C, 6)``) and travels; returns the largest travel written (a maximum: the same in any
    order) [m].
    """
    between = settings[5]
    travel = out[2]
    largest_travel = 0.0
    for b in range(waypoints.shape[0]):
        _candidate_motion(waypoints, b, b, legs, chain, scene, settings, out, scratch, seg)
        if between:
            for k in range(travel.shape[1]):
                for p in range(travel.shape[2]):
                    largest_travel = max(largest_travel, travel[b, k, p])
    return largest_travel


@_jit(nrt=False)
def _generation_terms(settings: tuple, out: tuple) -> None:
    """The batch path's last step: every candidate's terms from its clearances."""
    _, collision_weight, collision_offset, safety_margin, _, between, pair_looseness, pair_covered = settings
    _, clear, travel, _, _, penalty, min_clearance, touched = out
    for b in range(clear.shape[0]):
        penalty[b], min_clearance[b], touched[b] = _candidate_terms(
            clear, travel, b, safety_margin, between, collision_weight, collision_offset, pair_looseness, pair_covered
        )


@_jit
def compute_generation(
    waypoints: np.ndarray,
    through: bool,
    taus: np.ndarray,
    blend: np.ndarray,
    velocity: np.ndarray,
    acceleration: np.ndarray,
    jerk: np.ndarray,
    fk_rotation: np.ndarray,
    fk_translation: np.ndarray,
    fk_prismatic: np.ndarray,
    slot_start: np.ndarray,
    slot_local: np.ndarray,
    point_slot: np.ndarray,
    radii: np.ndarray,
    scene_margin: float,
    kinds: np.ndarray,
    centers: np.ndarray,
    rotations: np.ndarray,
    sizes: np.ndarray,
    bounding: np.ndarray,
    floor_capsules: np.ndarray,
    floor_height: float,
    self_pairs: np.ndarray,
    weights: np.ndarray,
    path_weight: float,
    collision_weight: float,
    collision_offset: float,
    safety_margin: float,
    density: int,
    between: bool,
    pair_looseness: np.ndarray,
    pair_covered: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The fitness terms of a population, in one call.

    Without batch-wide culling of the obstacles (at most ``_CULL_ABOVE`` of them), a
    candidate's clearances depend on the rest of the batch only through the self pairs'
    dense decision (exact everywhere when more than half the batch's elements are near), so
    the candidates are taken one at a time, each from its samples to its terms while its
    arrays are in the cache, counting the near self-pair elements. With more obstacles the
    batch is computed step by step, as ``ClearanceModel.compute`` culls it; so is, again,
    the rare batch the candidates showed to be dense (the same numbers either way).

    Args:
        waypoints: Start, intermediate points, goal of each candidate, ``(B, W, dof)`` [rad].
        through: Pass-through legs (else rest-to-rest).
        taus: Fractions of a leg at the collision samples, ``(S',)``; ``blend`` is
            ``compute_blend(taus)``.
        velocity, acceleration, jerk: Joint limits ``(dof,)`` (pass-through legs only).
        fk_rotation, fk_translation, fk_prismatic: Folded placement of every joint up to the
            chain's depth, ``(D, 3, 3)``, ``(D, 3)``, ``(D,)``, zero coefficients exact.
        slot_start: Distinct points rigid in joint frame ``k`` are slots
            ``slot_start[k]:slot_start[k + 1]``, ``(D + 2,)``; ``slot_local (U, 3)`` their
            coordinates there; ``point_slot (2C + 1,)`` the slot of each capsule start, end
            and the tip.
        radii: Capsule radii ``(C,)`` [m]; ``scene_margin`` the scene's rod radius [m].
        kinds: Obstacle types (0 sphere, 1 box, 2 cylinder), ``(O,)``; ``centers (O, 3)``,
            ``rotations (O, 3, 3)``, ``sizes (O, 3)`` (radius; half sizes; radius and half
            length) and ``bounding (O,)`` radii [m].
        floor_capsules: Capsules checked against the floor at ``floor_height`` [m].
        self_pairs: Self-collision pairs ``(Q, 2)``.
        weights, path_weight, collision_weight, collision_offset, safety_margin, density,
            between: The fitness's settings.

    Returns:
        ``(total, joint_variation, path_length, penalty, min_clearance, touched)``, each
        ``(B,)`` (``touched``: the candidates the exact level would change, see
        :func:`_candidate_terms`), then the clearances ``(B, K, P)`` [m] (culled ones are
        lower bounds at or above their threshold), the travels ``(B, K - 1, P)`` [m] (when
        ``between``) and the collision samples ``(B, K, dof)`` [rad]
        (``Fitness.sample_configurations``, the same bits for rest-to-rest legs) the terms
        were computed from.
    """
    B, W, dof = waypoints.shape
    K = (W - 1) * (taus.shape[0] - 1) + 1
    C = radii.shape[0]
    O = kinds.shape[0]
    Q = self_pairs.shape[0]
    P = C * O + floor_capsules.shape[0] + Q
    clear = np.empty((B, K, P))
    travel = np.empty((B, K - 1, P))
    samples = np.empty((B, K, dof))
    total = np.empty(B)
    joint_variation = np.empty(B)
    path_length = np.empty(B)
    penalty = np.empty(B)
    min_clearance = np.empty(B)
    touched = np.zeros(B, dtype=np.bool_)
    # The steps' arguments, grouped for the workers (compiled without reference counting).
    legs = (through, taus, blend, velocity, acceleration, jerk)
    chain = (fk_rotation, fk_translation, fk_prismatic, slot_start, slot_local, point_slot)
    scene = (radii, scene_margin, kinds, centers, rotations, sizes, bounding, floor_capsules, floor_height, self_pairs)
    settings = (weights, collision_weight, collision_offset, safety_margin, density, between, pair_looseness, pair_covered)
    out = (samples, clear, travel, joint_variation, path_length, penalty, min_clearance, touched)
    scratch = (
        np.empty((slot_local.shape[0], 3, K)),  # points
        np.empty((dof, K)),  # columns
        np.empty((dof, K)),  # sines
        np.empty((dof, K)),  # cosines
        np.empty((21, K)),  # state
        np.empty(dof),  # variation
        np.empty(W - 1),  # durations
        np.zeros((W, dof)),  # via: rows 0 and W - 1 stay zero (rest at the ends)
        np.empty(C),  # step
        np.empty(C),  # rise
    )
    one_by_one = O <= _CULL_ABOVE
    if one_by_one:
        near = _generation_one_by_one(waypoints, legs, chain, scene, settings, out, scratch, np.empty((1, K, C, 6)))
        one_by_one = not (Q > _CULL_ABOVE and near > _DENSE_FRACTION * (B * K * Q))
    if not one_by_one:
        # The batch step by step: every candidate's axes, then the clearances culled as
        # ClearanceModel.compute(segments, exact_below=...) does, then the terms.
        seg = np.empty((B, K, C, 6))
        largest_travel = _generation_motions(waypoints, legs, chain, scene, settings, out, scratch, seg)
        exact_below = safety_margin + largest_travel + 1e-9 if between else safety_margin + 1e-9
        if P:
            _clearances(
                seg,
                clear,
                travel,
                radii,
                scene_margin,
                kinds,
                centers,
                rotations,
                sizes,
                bounding,
                floor_capsules,
                floor_height,
                self_pairs,
                safety_margin,
                between,
                exact_below,
                True,
            )
        _generation_terms(settings, out)
    for b in range(B):
        total[b] = joint_variation[b] + path_weight * path_length[b] + penalty[b]
    return total, joint_variation, path_length, penalty, min_clearance, touched, clear, travel, samples


@_jit
def _clearances_counted(
    seg: np.ndarray,
    clear: np.ndarray,
    travel: np.ndarray,
    radii: np.ndarray,
    scene_margin: float,
    kinds: np.ndarray,
    centers: np.ndarray,
    rotations: np.ndarray,
    sizes: np.ndarray,
    bounding: np.ndarray,
    floor_capsules: np.ndarray,
    floor_height: float,
    self_pairs: np.ndarray,
    safety_margin: float,
    between: bool,
    exact_below: float,
    cull: bool,
    decide: bool,
    row: int,
) -> int:
    """Fill ``clear (B, K, P)`` from ``seg (B, K, C, 6)`` as ``ClearanceModel.compute``
    (with ``exact_below`` if ``cull``, else every value exact); returns the number of near
    self-pair elements (bound under their threshold, computed exactly) when the self pairs
    are culled. Without ``decide`` the dense decision (every self pair exact when more than
    half the elements are near) is left to the caller, who counts over a whole batch.
    The axes ``seg[b]`` are those of the rows ``row + b`` of ``clear`` and ``travel``.
    """
    B, K, C, _ = seg.shape
    O = kinds.shape[0]
    F = floor_capsules.shape[0]
    Q = self_pairs.shape[0]
    cull_obstacles = cull and O > _CULL_ABOVE
    cull_pairs = cull and Q > _CULL_ABOVE
    # Level 1 of the culling, per obstacle: its distance to the box around every capsule
    # axis of the batch.
    coarse = np.zeros(O)
    near = np.ones(O, dtype=np.bool_)
    if cull_obstacles:
        lo0 = lo1 = lo2 = np.inf
        hi0 = hi1 = hi2 = -np.inf
        for b in range(B):
            for k in range(K):
                for cap in range(C):
                    s0, s1, s2 = seg[b, k, cap, 0], seg[b, k, cap, 1], seg[b, k, cap, 2]
                    s3, s4, s5 = seg[b, k, cap, 3], seg[b, k, cap, 4], seg[b, k, cap, 5]
                    lo0, hi0 = min(lo0, min(s0, s3)), max(hi0, max(s0, s3))
                    lo1, hi1 = min(lo1, min(s1, s4)), max(hi1, max(s1, s4))
                    lo2, hi2 = min(lo2, min(s2, s5)), max(hi2, max(s2, s5))
        largest_radius = 0.0
        for cap in range(C):
            largest_radius = max(largest_radius, radii[cap])
        for o in range(O):
            x = max(lo0 - centers[o, 0], 0.0) + max(centers[o, 0] - hi0, 0.0)
            y = max(lo1 - centers[o, 1], 0.0) + max(centers[o, 1] - hi1, 0.0)
            z = max(lo2 - centers[o, 2], 0.0) + max(centers[o, 2] - hi2, 0.0)
            outside2 = x * x + y * y + z * z
            coarse[o] = math.sqrt(outside2) - bounding[o] - largest_radius - scene_margin
            near[o] = coarse[o] < exact_below
        # Level 2, per configuration and capsule, for the obstacles level 1 kept: bounding
        # balls, and for boxes and cylinders the midpoint's distance to the shape. One pass
        # with the obstacles innermost, so that each row of ``clear`` is written once (for
        # a start batch on a shelf scene the array is megabytes: a pass per obstacle was
        # most of the generation's time).
        kept = np.zeros(O, dtype=np.bool_)
        center2 = np.empty(O)
        for o in range(O):
            center2[o] = centers[o, 0] * centers[o, 0] + centers[o, 1] * centers[o, 1] + centers[o, 2] * centers[o, 2]
        for b in range(B):
            for k in range(K):
                for cap in range(C):
                    s0, s1, s2 = seg[b, k, cap, 0], seg[b, k, cap, 1], seg[b, k, cap, 2]
                    s3, s4, s5 = seg[b, k, cap, 3], seg[b, k, cap, 4], seg[b, k, cap, 5]
                    mx, my, mz = 0.5 * (s0 + s3), 0.5 * (s1 + s4), 0.5 * (s2 + s5)
                    ux, uy, uz = s3 - s0, s4 - s1, s5 - s2
                    half = 0.5 * math.sqrt(ux * ux + uy * uy + uz * uz)
                    reach = half + radii[cap]
                    middle2 = mx * mx + my * my + mz * mz
                    for o in range(O):
                        if not near[o]:
                            clear[row + b, k, cap * O + o] = coarse[o]
                            continue
                        cx, cy, cz = centers[o, 0], centers[o, 1], centers[o, 2]
                        lengths = middle2 + center2[o]
                        square = lengths - 2.0 * (mx * cx + my * cy + mz * cz)
                        gap = math.sqrt(max(square - _SQUARE_SLACK * lengths, 0.0)) - reach - bounding[o] - scene_margin
                        if kinds[o] != SPHERE:
                            point = _point_shape_distance(kinds[o], rotations, sizes, cx, cy, cz, o, mx, my, mz)
                            if point > half:  # the whole axis is outside the shape, at least point - half from it
                                gap = max(gap, point - reach - scene_margin)
                        clear[row + b, k, cap * O + o] = max(gap, coarse[o])
                        if gap < exact_below:
                            kept[o] = True
        near = kept
    # The exact values: every element of a kept sphere (all samples at once, below), and of
    # a kept box or cylinder those whose bound is below their threshold.
    spheres = False
    for o in range(O):
        spheres |= near[o] and kinds[o] == SPHERE
    if spheres:
        axes, column = np.empty((C, 6, K)), np.empty(K)
        for b in range(B):
            _sphere_clearances(seg, b, clear, row + b, radii, scene_margin, kinds, centers, sizes, near, axes, column)
    for b in range(B):
        for k in range(K):
            for cap in range(C):
                for o in range(O):
                    if not near[o] or kinds[o] == SPHERE:
                        continue
                    column = cap * O + o
                    kind = kinds[o]
                    if kind != SPHERE and cull_obstacles:
                        below = _threshold(travel, row + b, k, column, K, safety_margin) if between else exact_below
                        if not clear[row + b, k, column] < below:
                            continue
                    clear[row + b, k, column] = _obstacle_distance(kind, rotations, sizes, centers, o, seg, b, k, cap) - (radii[cap] + scene_margin)
    for f in range(F):
        cap = floor_capsules[f]
        for b in range(B):
            for k in range(K):
                z = min(seg[b, k, cap, 2], seg[b, k, cap, 5])
                clear[row + b, k, C * O + f] = z - floor_height - radii[cap] - scene_margin
    first = C * O + F
    count = 0
    if cull_pairs:
        middle = np.empty((C, 3))
        reach = np.empty(C)
        for b in range(B):
            for k in range(K):
                # Each capsule's bounding ball (its axis' midpoint; half its length plus its
                # radius), once per sample for all its pairs.
                for cap in range(C):
                    s0, s1, s2 = seg[b, k, cap, 0], seg[b, k, cap, 1], seg[b, k, cap, 2]
                    s3, s4, s5 = seg[b, k, cap, 3], seg[b, k, cap, 4], seg[b, k, cap, 5]
                    middle[cap, 0], middle[cap, 1], middle[cap, 2] = 0.5 * (s0 + s3), 0.5 * (s1 + s4), 0.5 * (s2 + s5)
                    ux, uy, uz = s3 - s0, s4 - s1, s5 - s2
                    reach[cap] = 0.5 * math.sqrt(ux * ux + uy * uy + uz * uz) + radii[cap]
                for n in range(Q):
                    i, j = self_pairs[n, 0], self_pairs[n, 1]
                    dx = middle[i, 0] - middle[j, 0]
                    dy = middle[i, 1] - middle[j, 1]
                    dz = middle[i, 2] - middle[j, 2]
                    gap = math.sqrt(dx * dx + dy * dy + dz * dz) - reach[i] - reach[j]
                    below = _threshold(travel, row + b, k, first + n, K, safety_margin) if between else exact_below
                    if gap < below:
                        count += 1
                        gap = _self_clearance(seg, b, k, i, j, radii)
                    clear[row + b, k, first + n] = gap
        if not decide or count <= _DENSE_FRACTION * (B * K * Q):
            return count
    for b in range(B):
        for k in range(K):
            for n in range(Q):
                clear[row + b, k, first + n] = _self_clearance(seg, b, k, self_pairs[n, 0], self_pairs[n, 1], radii)
    return count


@_jit
def _clearances(
    seg: np.ndarray,
    clear: np.ndarray,
    travel: np.ndarray,
    radii: np.ndarray,
    scene_margin: float,
    kinds: np.ndarray,
    centers: np.ndarray,
    rotations: np.ndarray,
    sizes: np.ndarray,
    bounding: np.ndarray,
    floor_capsules: np.ndarray,
    floor_height: float,
    self_pairs: np.ndarray,
    safety_margin: float,
    between: bool,
    exact_below: float,
    cull: bool,
) -> None:
    """Fill ``clear (B, K, P)`` from ``seg (B, K, C, 6)`` as ``ClearanceModel.compute``
    (with ``exact_below`` if ``cull``, else every value exact).
    """
    _clearances_counted(
        seg,
        clear,
        travel,
        radii,
        scene_margin,
        kinds,
        centers,
        rotations,
        sizes,
        bounding,
        floor_capsules,
        floor_height,
        self_pairs,
        safety_margin,
        between,
        exact_below,
        cull,
        True,
        0,
    )


@_jit(inline="always")
def _self_clearance(seg: np.ndarray, b: int, k: int, i: int, j: int, radii: np.ndarray) -> float:
    """The clearance of capsules ``i`` and ``j`` at ``seg[b, k]`` [m]."""
    d = _segment_segment(
        seg[b, k, i, 0],
        seg[b, k, i, 1],
        seg[b, k, i, 2],
        seg[b, k, i, 3],
        seg[b, k, i, 4],
        seg[b, k, i, 5],
        seg[b, k, j, 0],
        seg[b, k, j, 1],
        seg[b, k, j, 2],
        seg[b, k, j, 3],
        seg[b, k, j, 4],
        seg[b, k, j, 5],
    )
    return d - radii[i] - radii[j]


# --- the certificate's interval bounds ---


@_jit
def _horner(c: np.ndarray, leg: int, j: int, t: float) -> float:
    """Joint ``j`` of leg ``leg`` (coefficients ``c (legs, 6, dof)``) at local time ``t``."""
    q = c[leg, 5, j]
    for k in range(4, -1, -1):
        q = q * t + c[leg, k, j]
    return q


@_jit
def covered_below(values: np.ndarray, covered: np.ndarray, threshold: float) -> np.ndarray:
    """The flat indices ``n * P + p`` (ascending) of the elements of ``values (N, P)`` [m] on
    covered pairs (``covered (P,)``) under ``threshold`` [m]: the elements an exact level is
    to compute (the certificate's, and ``ipoa.kernels.convex.compute_candidates``').
    """
    N, P = values.shape
    count = 0
    for n in range(N):
        for p in range(P):
            if covered[p] and values[n, p] < threshold:
                count += 1
    index = np.empty(count, dtype=np.int64)
    count = 0
    for n in range(N):
        for p in range(P):
            if covered[p] and values[n, p] < threshold:
                index[count] = n * P + p
                count += 1
    return index


@_jit
def compute_interval_bounds(
    coefficients: np.ndarray,
    turning: np.ndarray,
    leg: np.ndarray,
    t0: np.ndarray,
    t1: np.ndarray,
    fk_rotation: np.ndarray,
    fk_translation: np.ndarray,
    fk_prismatic: np.ndarray,
    slot_start: np.ndarray,
    slot_local: np.ndarray,
    point_slot: np.ndarray,
    lever: np.ndarray,
    depends: np.ndarray,
    pair_capsules: np.ndarray,
    radii: np.ndarray,
    scene_margin: float,
    kinds: np.ndarray,
    centers: np.ndarray,
    rotations: np.ndarray,
    sizes: np.ndarray,
    bounding: np.ndarray,
    floor_capsules: np.ndarray,
    floor_height: float,
    self_pairs: np.ndarray,
    variation_depth: int,
    exact_below: float,
    covered: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``certificate._Bounder.bound`` for ``M`` intervals ``[t0, t1]`` of legs ``leg``.

    Args:
        coefficients: The trajectory's ``(legs, 6, dof)``; ``turning (legs, dof, 4)`` the
            roots of the joint velocities inside each leg (padded with 0).
        leg, t0, t1: The intervals ``(M,)`` [s, leg-local].
        lever: ``_Bounder.lever (2C, D)``; ``depends`` its mask as 0/1 ``(2C, D)``.
        pair_capsules: ``ClearanceModel.pair_capsules (P, 2)``.
        variation_depth: How many joints' total variations to return (``_Bounder.v_depth``,
            at most ``dof``).
        exact_below: ``_Bounder.exact_below`` [m]; ``covered (P,)`` the pairs with an exact
            level (``ExactModel.covered_pairs``; all False without one).
        The others: as :func:`compute_generation`.

    Returns:
        ``(lower bounds, midpoint clearances, midpoint configurations, variations,
        elements)``: the first two ``(M, P)`` [m], then ``(M, dof)`` [rad] and
        ``(M, variation_depth)`` [rad], ``_Bounder._midpoints_and_variation`` to the bit
        (the same Horner steps, the same breaks, summed in the same order), and the flat
        indices ``m * P + p`` (ascending) of the covered elements whose bound is below
        ``exact_below``: those the exact level bounds (:func:`apply_exact_bounds`).
    """
    M = leg.shape[0]
    depth = fk_rotation.shape[0]
    C = radii.shape[0]
    P = pair_capsules.shape[0]
    dof = coefficients.shape[2]
    seg = np.empty((M, 1, C, 6))
    clear = np.empty((M, 1, P))
    slots = np.empty((slot_local.shape[0], 3))
    origins = np.empty((max(depth, 1), 3))
    axes = np.empty((max(depth, 1), 3))
    breaks = np.empty(6)
    joints = max(depth, variation_depth)
    V = np.empty(max(joints, 1))
    q_mid = np.empty((M, dof))
    variation = np.empty((M, variation_depth))
    after = np.empty(max(depth, 1))
    delta_end = np.empty(2 * C)
    bound = np.empty((M, P))
    moved = np.empty((M, C))
    for m in range(M):
        tm = 0.5 * (t0[m] + t1[m])
        for j in range(dof):
            q_mid[m, j] = _horner(coefficients, leg[m], j, tm)
    sines, cosines = np.empty((M, dof)), np.empty((M, dof))
    _fill_sincos(q_mid, sines, cosines)
    for m in range(M):
        lm = leg[m]
        a, b = t0[m], t1[m]
        # Total variation of every joint on [t0, t1]: its values at the sorted breaks.
        for j in range(joints):
            breaks[0] = a
            for r in range(4):
                breaks[1 + r] = min(max(turning[leg[m], j, r], a), b)
            breaks[5] = b
            for r in range(1, 6):  # insertion sort of six numbers
                x = breaks[r]
                i = r - 1
                while i >= 0 and breaks[i] > x:
                    breaks[i + 1] = breaks[i]
                    i -= 1
                breaks[i + 1] = x
            total = 0.0
            previous = _horner(coefficients, lm, j, breaks[0])
            for r in range(1, 6):
                if breaks[r] == breaks[r - 1]:  # the same value again: it adds 0 (a padded or clipped root)
                    continue
                value = _horner(coefficients, lm, j, breaks[r])
                total += abs(value - previous)
                previous = value
            V[j] = total
        for j in range(variation_depth):
            variation[m, j] = V[j]
        _forward(q_mid, m, sines, cosines, m, fk_rotation, fk_translation, fk_prismatic, slot_start, slot_local, slots, True, origins, axes)
        for cap in range(C):
            for i in range(3):
                seg[m, 0, cap, i] = slots[point_slot[cap], i]
                seg[m, 0, cap, 3 + i] = slots[point_slot[C + cap], i]
        # How far each end point can move on the interval: sum_j V_j (rho_j + growth after j).
        for e in range(2 * C):
            u = point_slot[e]
            running = 0.0  # numpy's reversed cumsum of the growths V_i lever[e, i]
            for j in range(depth - 1, -1, -1):
                growth = V[j] * lever[e, j]
                running += growth
                after[j] = running - growth
            total = 0.0
            for j in range(depth):
                if depends[e, j] == 0.0:  # a joint after the point's link: its term is 0
                    continue
                rx, ry, rz = slots[u, 0] - origins[j, 0], slots[u, 1] - origins[j, 1], slots[u, 2] - origins[j, 2]
                wx, wy, wz = axes[j, 0], axes[j, 1], axes[j, 2]
                cx, cy, cz = ry * wz - rz * wy, rz * wx - rx * wz, rx * wy - ry * wx
                rho = math.sqrt(cx * cx + cy * cy + cz * cz)
                arm = 1.0 if fk_prismatic[j] else rho + after[j]
                total += V[j] * arm * depends[e, j]
            delta_end[e] = total
        for cap in range(C):
            moved[m, cap] = max(delta_end[cap], delta_end[C + cap])
    _clearances(
        seg,
        clear,
        np.empty((M, 0, P)),
        radii,
        scene_margin,
        kinds,
        centers,
        rotations,
        sizes,
        bounding,
        floor_capsules,
        floor_height,
        self_pairs,
        0.0,
        False,
        0.0,
        False,
    )
    midpoint = np.empty((M, P))
    for m in range(M):
        for p in range(P):
            d = moved[m, pair_capsules[p, 0]] if pair_capsules[p, 0] >= 0 else 0.0
            d = d + (moved[m, pair_capsules[p, 1]] if pair_capsules[p, 1] >= 0 else 0.0)
            midpoint[m, p] = clear[m, 0, p]
            bound[m, p] = clear[m, 0, p] - d - _SLACK
    return bound, midpoint, q_mid, variation, covered_below(bound, covered, exact_below)


@_jit
def apply_exact_bounds(
    lower: np.ndarray,
    clearance: np.ndarray,
    elements: np.ndarray,
    distance: np.ndarray,
    spin: np.ndarray,
    pair_capsules: np.ndarray,
    exact_slack: float,
) -> None:
    """Step 4 of ``ipoa.planning.certificate``, in place, for the elements of
    :func:`compute_interval_bounds`: element ``elements[i]`` (interval ``m``, pair ``p``)
    at exact distance ``distance[i]`` [m] has the bound ``distance - moved - extra -
    exact_slack``, ``moved`` the pair's motion bound as the kernel made it (``clearance -
    lower - _SLACK``) and ``extra`` its capsules' ``spin (M, C)`` [m] (the geometry's turn
    beyond the axes); ``lower`` keeps the larger bound and ``clearance`` takes the distance
    (``_Bounder._exact_bound``'s operations, in its order).
    """
    P = lower.shape[1]
    for i in range(elements.shape[0]):
        m, p = elements[i] // P, elements[i] % P
        a, b = pair_capsules[p, 0], pair_capsules[p, 1]
        extra = spin[m, a] + (spin[m, b] if b >= 0 else 0.0)
        moved = clearance[m, p] - lower[m, p] - _SLACK
        bound = distance[i] - moved - extra - exact_slack
        lower[m, p] = max(lower[m, p], bound)
        clearance[m, p] = distance[i]


@_jit(inline="always")
def _first_minimum(values: np.ndarray, start: int, stop: int) -> int:
    """``start + argmin(values[start:stop])`` as numpy finds it: the first of equal minima,
    the first NaN if there is one.
    """
    best = start
    if math.isnan(values[start]):
        return start
    for k in range(start + 1, stop):
        x = values[k]
        if math.isnan(x):
            return k
        if x < values[best]:
            best = k
    return best


@_jit
def refine_intervals(
    lower: np.ndarray,
    clearance: np.ndarray,
    leg: np.ndarray,
    t0: np.ndarray,
    t1: np.ndarray,
    sampled_min: float,
    tolerance: float,
    room_left: int,
) -> tuple[int, int, int, float, int, np.ndarray, np.ndarray, np.ndarray]:
    """One round of ``certificate._certify_tracked``'s branch and bound after the bounds of
    its ``M`` intervals, the numpy code's operations in its order (the same bits): which
    intervals to split and into how many pieces, the smallest bound of those kept, and the
    next round's intervals.

    Args:
        lower: The intervals' bounds ``(M, P)`` [m].
        clearance: Their midpoint clearances ``(M, P)`` [m].
        leg, t0, t1: The intervals ``(M,)`` [s, leg-local].
        sampled_min: The smallest clearance sampled so far, this round's included [m].
        tolerance: The certificate's gap tolerance [m].
        room_left: ``max_intervals`` less the intervals kept before this round.

    Returns:
        ``(pieces, kept, i, bound, pair, leg, t0, t1)``: how many intervals the next round
        has (0: this round is the last), how many of this round's are kept, the kept one
        with the smallest bound (-1 if none), that bound [m] and its pair, and the next
        round's intervals. ``pieces < 0`` says the refinement stopped at ``max_intervals``
        (the round is the last, every interval kept).
    """
    M, P = lower.shape
    pair_index = np.empty(M, dtype=np.int64)
    interval_lower = np.empty(M)
    for m in range(M):
        p = _first_minimum(lower[m], 0, P)
        pair_index[m] = p
        interval_lower[m] = lower[m, p]
    target = sampled_min - tolerance
    refine = np.zeros(M, dtype=np.bool_)
    counts = np.zeros(M, dtype=np.int64)
    n_refine = 0
    pieces = 0
    if not sampled_min < 0:  # a sample collides: no non-negative bound exists, stop here
        for m in range(M):
            if interval_lower[m] < target:
                refine[m] = True
                n_refine += 1
                c = clearance[m, pair_index[m]]
                motion = c - interval_lower[m]
                room = c - target
                if not (room > 1e-12 or math.isnan(room)):  # np.maximum(room, 1e-12)
                    room = 1e-12
                counts[m] = int(min(max(np.ceil(1.5 * motion / room), 2.0), 16.0))  # np.clip(ceil, 2, 16)
                pieces += counts[m]
    stopped = False
    if n_refine and M + pieces - n_refine > room_left:
        stopped = True
        n_refine = 0
    if n_refine:
        kept = M - n_refine
        i = -1
        for m in range(M):  # argmin over the kept: the first of equal minima, the first NaN
            if refine[m]:
                continue
            if i < 0:
                i = m
            elif math.isnan(interval_lower[i]):
                break
            elif math.isnan(interval_lower[m]) or interval_lower[m] < interval_lower[i]:
                i = m
    else:
        kept = M
        i = _first_minimum(interval_lower, 0, M) if M else -1
        pieces = 0
    bound = interval_lower[i] if i >= 0 else math.inf
    pair = pair_index[i] if i >= 0 else -1
    next_leg = np.empty(pieces, dtype=np.int64)
    next_t0 = np.empty(pieces)
    next_t1 = np.empty(pieces)
    if n_refine:
        n = 0
        for m in range(M):
            if not refine[m]:
                continue
            lo, hi, count = t0[m], t1[m], counts[m]
            for index in range(count):
                next_leg[n] = leg[m]
                next_t0[n] = lo + (hi - lo) * float(index) / float(count)
                next_t1[n] = hi if index == count - 1 else lo + (hi - lo) * float(index + 1) / float(count)
                n += 1
    return (-1 if stopped else pieces), kept, i, bound, pair, next_leg, next_t0, next_t1


@_jit
def joint_limits_hold(coefficients: np.ndarray, turning: np.ndarray, durations: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> bool:
    """``certificate._limits_hold``: every leg of ``coefficients (legs, 6, dof)`` within
    ``[lower - 1e-9, upper + 1e-9]`` [rad] at its ends and at its velocity roots ``turning
    (legs, dof, 4)`` (durations ``(legs,)`` [s]), by Horner's rule as the numpy code (the
    same values, so the same answer).
    """
    legs, _, dof = coefficients.shape
    for k in range(legs):
        for j in range(dof):
            low, high = lower[j] - 1e-9, upper[j] + 1e-9
            for r in range(6):
                t = 0.0 if r == 0 else (durations[k] if r == 5 else turning[k, j, r - 1])
                v = _horner(coefficients, k, j, t)
                if not (v >= low and v <= high):
                    return False
    return True


# --- packing and dispatch ---


@_jit
def compute_segment_clearances(
    seg: np.ndarray,
    radii: np.ndarray,
    scene_margin: float,
    kinds: np.ndarray,
    centers: np.ndarray,
    rotations: np.ndarray,
    sizes: np.ndarray,
    bounding: np.ndarray,
    floor_capsules: np.ndarray,
    floor_height: float,
    self_pairs: np.ndarray,
) -> np.ndarray:
    """Every clearance of ``ClearanceModel.compute(segments)`` (exact, nothing culled) for
    the capsule axes ``seg (N, C, 6)`` (start, end) [m], in the order of the model's pairs:
    shape ``(N, P)``.
    """
    N, C = seg.shape[0], seg.shape[1]
    P = C * kinds.shape[0] + floor_capsules.shape[0] + self_pairs.shape[0]
    clear = np.empty((N, 1, P))
    _clearances(
        seg.reshape((N, 1, C, 6)),
        clear,
        np.empty((N, 0, P)),
        radii,
        scene_margin,
        kinds,
        centers,
        rotations,
        sizes,
        bounding,
        floor_capsules,
        floor_height,
        self_pairs,
        0.0,
        False,
        0.0,
        False,
    )
    return clear.reshape((N, P))


# --- the metrics: each pair's minimum over a motion, and the exact level's candidates ---

_MOTION_SLACK = 1e-9  # [m] margin on the motion bounds below, far above the closed forms' rounding (1e-13 m)
_MOTION_STRIDE = 16  # the costly pairs: every 16th configuration computed first, bounding those between


@_jit(inline="always")
def _costly_clearance(
    seg: np.ndarray,
    seg4: np.ndarray,
    n: int,
    a: int,
    b: int,
    o: int,
    radii: np.ndarray,
    scene_margin: float,
    kinds: np.ndarray,
    centers: np.ndarray,
    rotations: np.ndarray,
    sizes: np.ndarray,
) -> float:
    """Clearance of capsule ``a`` and capsule ``b`` (self pair), else obstacle ``o``, at
    configuration ``n`` of ``seg (N, C, 6)`` (``seg4`` the same as ``(N, 1, C, 6)``) [m], as
    :func:`_clearances` computes it.
    """
    if b >= 0:
        d = _segment_segment(
            seg[n, a, 0], seg[n, a, 1], seg[n, a, 2], seg[n, a, 3], seg[n, a, 4], seg[n, a, 5],
            seg[n, b, 0], seg[n, b, 1], seg[n, b, 2], seg[n, b, 3], seg[n, b, 4], seg[n, b, 5],
        )  # fmt: skip
        return d - radii[a] - radii[b]
    return _obstacle_distance(kinds[o], rotations, sizes, centers, o, seg4, n, 0, a) - (radii[a] + scene_margin)


@_jit
def compute_motion_candidates(
    seg: np.ndarray,
    radii: np.ndarray,
    scene_margin: float,
    kinds: np.ndarray,
    centers: np.ndarray,
    rotations: np.ndarray,
    sizes: np.ndarray,
    bounding: np.ndarray,
    floor_capsules: np.ndarray,
    floor_height: float,
    self_pairs: np.ndarray,
    covered: np.ndarray,
    looseness: np.ndarray,
    band: float,
    floor: float,
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """``ipoa.kernels.convex.compute_candidates`` of ``compute_segment_clearances(seg, ...)``
    (the same bound, elements and numbers) for the configurations of a motion, without
    the costly distances that cannot matter.

    Along a motion a capsule moves little from one configuration to the next, and a
    clearance changes no faster than its bodies move (a segment's points are convex
    combinations of its ends): ``c(n) >= c(m) - s_A(m, n) - s_B(m, n)``, ``s_A(m, n)`` the
    path capsule ``A``'s ends travel between ``m`` and ``n`` (the sum of the steps' larger
    end displacement; 0 for an obstacle). The costly pairs (two capsules, a capsule and a
    box or a cylinder) are computed at every ``_MOTION_STRIDE``-th configuration (and the
    last), then between them only where that bound from the computed ones on either side
    (less ``_MOTION_SLACK``) is below the pair's running minimum (so its minimum is exact;
    a stretch whose weakest bound, from the travel over all of it, is not below that
    minimum is skipped whole, its elements taking that weakest bound as their values),
    and last, for a covered pair, where it is below the candidates' bound or the running
    minimum of the pair's other elements. Every element skipped is surely above both: it
    changes neither the candidates nor any minimum. The others (spheres, the floor) cost
    less than the bound and are all computed.

    Args:
        seg: Capsule axes of the motion's configurations, in order ``(N, C, 6)`` [m].
        radii ... self_pairs: The packed scene (``planning.compiled.packed_scene``;
            ``bounding`` unused).
        covered, looseness, band, floor: As ``compute_candidates``.

    Returns:
        ``(bound, index, capsule, rest)``: as ``compute_candidates``, and the candidates'
        clearances ``capsule`` [m].
    """
    N, C = seg.shape[0], seg.shape[1]
    O = kinds.shape[0]
    F = floor_capsules.shape[0]
    Q = self_pairs.shape[0]
    P = C * O + F + Q
    seg4 = seg.reshape((N, 1, C, 6))
    # The costly pairs: their index, capsules and obstacle (-1: the second capsule's pair).
    n_costly = Q
    for o in range(O):
        if kinds[o] != SPHERE:
            n_costly += C
    costly = np.empty(n_costly, dtype=np.int64)
    costly_a = np.empty(n_costly, dtype=np.int64)
    costly_b = np.full(n_costly, -1, dtype=np.int64)
    costly_o = np.full(n_costly, -1, dtype=np.int64)
    k = 0
    for cap in range(C):
        for o in range(O):
            if kinds[o] != SPHERE:
                costly[k], costly_a[k], costly_o[k] = cap * O + o, cap, o
                k += 1
    for q in range(Q):
        costly[k], costly_a[k], costly_b[k] = C * O + F + q, self_pairs[q, 0], self_pairs[q, 1]
        k += 1
    value = np.empty((N, P))  # the clearance where known, else a lower bound on it
    known = np.ones((N, P), dtype=np.bool_)
    minimum = np.full(P, math.inf)
    for n in range(N):  # the spheres and the floor, everywhere
        for cap in range(C):
            for o in range(O):
                if kinds[o] == SPHERE:
                    c = _obstacle_distance(SPHERE, rotations, sizes, centers, o, seg4, n, 0, cap) - (radii[cap] + scene_margin)
                    value[n, cap * O + o] = c
                    minimum[cap * O + o] = min(minimum[cap * O + o], c)
        for f in range(F):
            cap = floor_capsules[f]
            z = min(seg[n, cap, 2], seg[n, cap, 5])
            c = z - floor_height - radii[cap] - scene_margin
            value[n, C * O + f] = c
            minimum[C * O + f] = min(minimum[C * O + f], c)
    if n_costly and N:
        travel = np.zeros((N, C))  # each capsule's path: cumulative sums of its ends' larger step
        for n in range(1, N):
            for c in range(C):
                ax, ay, az = seg[n, c, 0] - seg[n - 1, c, 0], seg[n, c, 1] - seg[n - 1, c, 1], seg[n, c, 2] - seg[n - 1, c, 2]
                bx, by, bz = seg[n, c, 3] - seg[n - 1, c, 3], seg[n, c, 4] - seg[n - 1, c, 4], seg[n, c, 5] - seg[n - 1, c, 5]
                travel[n, c] = travel[n - 1, c] + math.sqrt(max(ax * ax + ay * ay + az * az, bx * bx + by * by + bz * bz))
        for k in range(n_costly):
            p, a, b, o = costly[k], costly_a[k], costly_b[k], costly_o[k]
            for n in range(0, N, _MOTION_STRIDE):
                c = _costly_clearance(seg, seg4, n, a, b, o, radii, scene_margin, kinds, centers, rotations, sizes)
                value[n, p] = c
                minimum[p] = min(minimum[p], c)
            c = _costly_clearance(seg, seg4, N - 1, a, b, o, radii, scene_margin, kinds, centers, rotations, sizes)
            value[N - 1, p] = c
            minimum[p] = min(minimum[p], c)
        for k in range(n_costly):
            p, a, b, o = costly[k], costly_a[k], costly_b[k], costly_o[k]
            for left in range(0, N - 1, _MOTION_STRIDE):
                right = min(left + _MOTION_STRIDE, N - 1)
                # The whole stretch at once where even its weakest bound (the travel over all of
                # it) clears the running minimum: each of its elements would be skipped below.
                span_behind = value[left, p] - (travel[right, a] - travel[left, a])
                span_ahead = value[right, p] - (travel[right, a] - travel[left, a])
                if b >= 0:
                    span_behind -= travel[right, b] - travel[left, b]
                    span_ahead -= travel[right, b] - travel[left, b]
                weakest = max(span_behind, span_ahead) - _MOTION_SLACK
                if weakest >= minimum[p]:
                    for n in range(left + 1, right):
                        value[n, p] = weakest
                        known[n, p] = False
                    continue
                m = left  # the configuration computed last in this stretch
                for n in range(left + 1, right):
                    behind = value[m, p] - (travel[n, a] - travel[m, a])
                    ahead = value[right, p] - (travel[right, a] - travel[n, a])
                    if b >= 0:
                        behind -= travel[n, b] - travel[m, b]
                        ahead -= travel[right, b] - travel[n, b]
                    low = max(behind, ahead) - _MOTION_SLACK
                    if low >= minimum[p]:
                        value[n, p] = low
                        known[n, p] = False
                        continue
                    c = _costly_clearance(seg, seg4, n, a, b, o, radii, scene_margin, kinds, centers, rotations, sizes)
                    value[n, p] = c
                    m = n
                    minimum[p] = min(minimum[p], c)
    loosest = math.inf  # the smallest clearance + looseness, as compute_candidates finds it
    for p in range(P):
        loosest = min(loosest, minimum[p] + looseness[p])
    bound = max(floor, loosest + band)
    # The covered pairs' candidates, and the minimum of their other elements (the known
    # clearances first: they tighten that minimum for free).
    rest = minimum.copy()
    any_covered = False
    for p in range(P):
        if covered[p]:
            rest[p] = math.inf
            any_covered = True
    if not any_covered:  # no candidates: every pair's minimum is its own
        return bound, np.empty(0, dtype=np.int64), np.empty(0), rest
    candidate = np.zeros((N, P), dtype=np.bool_)
    count = 0
    for n in range(N):
        for p in range(P):
            if covered[p] and known[n, p]:
                if value[n, p] < bound:
                    candidate[n, p] = True
                    count += 1
                else:
                    rest[p] = min(rest[p], value[n, p])
    for k in range(n_costly):
        p, a, b, o = costly[k], costly_a[k], costly_b[k], costly_o[k]
        if not covered[p]:
            continue
        for n in range(N):
            if known[n, p] or (value[n, p] >= bound and value[n, p] >= rest[p]):
                continue
            c = _costly_clearance(seg, seg4, n, a, b, o, radii, scene_margin, kinds, centers, rotations, sizes)
            value[n, p] = c
            if c < bound:
                candidate[n, p] = True
                count += 1
            else:
                rest[p] = min(rest[p], c)
    index = np.empty(count, dtype=np.int64)
    capsule = np.empty(count)
    count = 0
    for n in range(N):
        for p in range(P):
            if candidate[n, p]:
                index[count] = n * P + p
                capsule[count] = value[n, p]
                count += 1
    return bound, index, capsule, rest


@_jit
def compute_body_points(
    q: np.ndarray,
    fk_rotation: np.ndarray,
    fk_translation: np.ndarray,
    fk_prismatic: np.ndarray,
    slot_start: np.ndarray,
    slot_local: np.ndarray,
    point_slot: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """``Arm.compute_body_points`` of the configurations ``q (N, dof)`` [rad or m] by the
    chain walk of :func:`compute_generation` (the packed chain as there; ``point_slot``
    ``(2C + 1,)``): the capsule axes ``(N, C, 6)`` (start, end) and the tip ``(N, 3)`` [m].
    """
    N = q.shape[0]
    C = (point_slot.shape[0] - 1) // 2
    seg = np.empty((N, C, 6))
    tip = np.empty((N, 3))
    slots = np.empty((slot_local.shape[0], 3))
    sines, cosines = np.empty((N, q.shape[1])), np.empty((N, q.shape[1]))
    _fill_sincos(q, sines, cosines)
    for k in range(N):
        _forward(q, k, sines, cosines, k, fk_rotation, fk_translation, fk_prismatic, slot_start, slot_local, slots, False, slots, slots)
        place_axes(slots, point_slot, seg, tip, k)
    return seg, tip


@_jit(inline="always")
def place_axes(slots: np.ndarray, point_slot: np.ndarray, seg: np.ndarray, tip: np.ndarray, k: int) -> None:
    """Configuration ``k``'s capsule axes into ``seg[k] (C, 6)`` (start, end) and its tip
    into ``tip[k] (3,)`` [m], from the points ``slots (U, 3)`` of its chain walk
    (``point_slot (2C + 1,)``: each capsule's start, then each one's end, then the tip).
    """
    C = seg.shape[1]
    for cap in range(C):
        sa, sb = point_slot[cap], point_slot[C + cap]
        for i in range(3):
            seg[k, cap, i] = slots[sa, i]
            seg[k, cap, 3 + i] = slots[sb, i]
    st = point_slot[2 * C]
    for i in range(3):
        tip[k, i] = slots[st, i]


@_jit
def compute_positions(coefficients: np.ndarray, leg: np.ndarray, local: np.ndarray) -> np.ndarray:
    """Positions of piecewise quintics at leg-local times: sample ``i`` is leg ``leg[i]``
    ``(N,)`` at time ``local[i]`` [s], by Horner's rule as ``Trajectory.evaluate`` (the same
    operations, so the same bits); ``coefficients (L, 6, dof)``. Returns ``(N, dof)``.
    """
    N, dof = leg.shape[0], coefficients.shape[2]
    q = np.empty((N, dof))
    for i in range(N):
        k, x = leg[i], local[i]
        for j in range(dof):
            value = coefficients[k, 5, j] * x + coefficients[k, 4, j]
            value = value * x + coefficients[k, 3, j]
            value = value * x + coefficients[k, 2, j]
            value = value * x + coefficients[k, 1, j]
            q[i, j] = value * x + coefficients[k, 0, j]
    return q


def is_cached() -> bool:
    """Whether numba's cache holds the kernels for this source (False without numba, or
    when they are compiled in memory): if not, the first evaluation compiles them, which
    takes tens of seconds, and a command can say so first ("compiling kernels (once)").
    """
    if not HAVE_NUMBA:
        return False
    try:
        return all(
            bool(kernel._cache._cache_file._load_index())
            for kernel in (
                compute_generation,
                compute_interval_bounds,
                apply_exact_bounds,
                refine_intervals,
                joint_limits_hold,
                compute_segment_clearances,
                compute_motion_candidates,
                compute_body_points,
                compute_positions,
            )
        )
    except AttributeError:  # no cache (compiled in memory), or numba's internals moved
        return False


def warm_up() -> float:
    """Compile (or load from numba's cache) the kernels, by calling them on a tiny problem
    (what is compiled depends on the argument types only, which are those of every real
    call); returns the time it took [s]. A no-op without numba.
    """
    import time

    if not HAVE_NUMBA:
        return 0.0
    started = time.perf_counter()
    waypoints = np.zeros((1, 2, 1))
    empty3 = np.zeros((0, 3))
    compute_generation(
        waypoints,
        False,
        np.array([0.0, 1.0]),
        np.array([0.0, 1.0]),
        np.ones(1),
        np.ones(1),
        np.ones(1),
        np.zeros((1, 3, 3)),
        np.zeros((1, 3)),
        np.zeros(1, dtype=np.bool_),
        np.array([0, 0, 1], dtype=np.int64),
        np.zeros((1, 3)),
        np.zeros(3, dtype=np.int64),
        np.ones(1),
        0.0,
        np.zeros(0, dtype=np.int64),
        empty3,
        np.zeros((0, 3, 3)),
        empty3,
        np.zeros(0),
        np.zeros(0, dtype=np.int64),
        0.0,
        np.zeros((0, 2), dtype=np.int64),
        np.ones(1),
        1.0,
        100.0,
        1.0,
        0.0,
        1,
        True,
        np.zeros(0),
        np.zeros(0, dtype=np.bool_),
    )
    compute_interval_bounds(
        np.zeros((1, 6, 1)),
        np.zeros((1, 1, 4)),
        np.zeros(1, dtype=np.int64),
        np.zeros(1),
        np.ones(1),
        np.zeros((1, 3, 3)),
        np.zeros((1, 3)),
        np.zeros(1, dtype=np.bool_),
        np.array([0, 0, 1], dtype=np.int64),
        np.zeros((1, 3)),
        np.zeros(3, dtype=np.int64),
        np.zeros((2, 1)),
        np.zeros((2, 1)),
        np.zeros((0, 2), dtype=np.int64),
        np.ones(1),
        0.0,
        np.zeros(0, dtype=np.int64),
        empty3,
        np.zeros((0, 3, 3)),
        empty3,
        np.zeros(0),
        np.zeros(0, dtype=np.int64),
        0.0,
        np.zeros((0, 2), dtype=np.int64),
        1,
        0.0,
        np.zeros(0, dtype=np.bool_),
    )
    apply_exact_bounds(
        np.zeros((1, 1)), np.zeros((1, 1)), np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros((1, 1)), np.zeros((1, 2), dtype=np.int64), 0.0
    )
    refine_intervals(np.zeros((1, 1)), np.zeros((1, 1)), np.zeros(1, dtype=np.int64), np.zeros(1), np.ones(1), 0.0, 1e-3, 10)
    joint_limits_hold(np.zeros((1, 6, 1)), np.zeros((1, 1, 4)), np.ones(1), np.zeros(1), np.ones(1))
    compute_segment_clearances(
        np.zeros((1, 1, 6)),
        np.ones(1),
        0.0,
        np.zeros(0, dtype=np.int64),
        empty3,
        np.zeros((0, 3, 3)),
        empty3,
        np.zeros(0),
        np.zeros(0, dtype=np.int64),
        0.0,
        np.zeros((0, 2), dtype=np.int64),
    )
    compute_body_points(
        np.zeros((1, 1)),
        np.zeros((1, 3, 3)),
        np.zeros((1, 3)),
        np.zeros(1, dtype=np.bool_),
        np.array([0, 0, 1], dtype=np.int64),
        np.zeros((1, 3)),
        np.zeros(3, dtype=np.int64),
    )
    compute_positions(np.zeros((1, 6, 1)), np.zeros(1, dtype=np.int64), np.zeros(1))
    compute_motion_candidates(
        np.zeros((1, 1, 6)),
        np.ones(1),
        0.0,
        np.zeros(0, dtype=np.int64),
        empty3,
        np.zeros((0, 3, 3)),
        empty3,
        np.zeros(0),
        np.zeros(0, dtype=np.int64),
        0.0,
        np.zeros((0, 2), dtype=np.int64),
        np.zeros(0, dtype=np.bool_),
        np.zeros(0),
        0.0,
        0.0,
    )
    return time.perf_counter() - started


def prepare(notify: Callable[[str], None] | None = None) -> float:
    """Have the kernels ready before planning: load them from numba's cache, or compile them
    (tens of seconds, once after installation), saying so first through ``notify``.

    Returns:
        The time it took [s]; 0 without numba.
    """
    if not HAVE_NUMBA:
        return 0.0
    if notify is None or is_cached():
        return warm_up()
    notify("compiling kernels (once, a minute or two: later runs load them from numba's cache)")
    seconds = warm_up()
    notify(f"compiled the kernels in {seconds:.0f} s")
    return seconds


# --- numba's cache, kept fresh across the kernel modules ---

_STAMP = "ipoa-kernels.stamp"
"""The file, in numba's cache folder of this package, that records the kernel sources its
cached kernels were compiled from."""


def drop_stale_caches(folder: Path, sources: list[Path]) -> bool:
    """Remove this package's cached kernels from ``folder`` when they may be stale; returns
    whether it removed them.

    numba checks a cached kernel against its own source file only (its time stamp and size).
    A kernel inlines and calls kernels of the other modules here and reads their constants
    (``trig``'s), so after an edit of ``convex.py`` the kernels of ``exact_terms.py`` would
    still load code compiled from the old one. Here ``folder`` holds a stamp of all
    ``sources`` (name, size and modification time, as numba's own check): where it differs,
    the ``.nbi`` and ``.nbc`` files of these modules are removed (numba then compiles them
    again) and the new stamp is written. Nothing else in the folder is touched; a folder
    that cannot be read or written is left as it is.
    """
    lines = []
    for path in sorted(sources):
        info = path.stat()
        lines.append(f"{path.name} {info.st_size} {info.st_mtime_ns}")
    stamp = "\n".join(lines)
    record = folder / _STAMP
    try:
        if record.read_text() == stamp:
            return False
    except OSError:
        pass
    modules = {path.stem for path in sources}
    try:
        for cached in folder.iterdir():
            if cached.suffix in (".nbi", ".nbc") and cached.name.split(".", 1)[0] in modules:
                cached.unlink(missing_ok=True)
        record.write_text(stamp)
    except OSError:
        return False
    return True


def _cache_folder() -> Path | None:
    """The folder numba caches this module's kernels in, or None (no numba, compiled in
    memory, or numba's internals moved).
    """
    try:
        return Path(compute_generation._cache._cache_path)
    except (AttributeError, TypeError):
        return None


_folder = _cache_folder() if HAVE_NUMBA else None
if _folder is not None and _folder.is_dir():
    drop_stale_caches(_folder, sorted(Path(__file__).parent.glob("*.py")))
del _folder
