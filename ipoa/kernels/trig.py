"""Sines and cosines of joint values: the same bits in numpy and in the compiled kernels.

The chain walk needs the sine and cosine of every revolute joint at every sample. Compiled
code called libm for each (numba has no vector math here), and those calls cost more than
the rest of the walk; a branch-free form vectorises instead. :func:`sincos` is that form in
numpy, and :func:`ipoa.kernels.compiled._sincos_scalar` is the same operations on one value
(keep the two in step), so the chain walk adds no difference between the numpy path and the
kernels: their forward kinematics are the same bits.

The form: a Cody-Waite reduction by pi/2 in two steps (the medium case of fdlibm's
``e_rem_pio2.c``: its second round always taken, its third, for cancellations beyond 49
bits, left out), then fdlibm's polynomial kernels ``__kernel_sin`` (in Horner form, with the
tail-free form where the tail is 0) and ``__kernel_cos`` (FreeBSD msun's ``k_cos.c``) on the
reduced argument and its tail. The result is within 1 ulp of libm's (97 % of values the same
bits). Values the reduction does not cover (``|q| >= SINCOS_RANGE``, inf, NaN) are libm's own.

The kernels read these constants when they are compiled, and numba's cache tracks
``compiled.py`` only: after editing this module, delete ``ipoa/kernels/__pycache__/*.nb[ic]``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["SINCOS_RANGE", "sincos"]

SINCOS_RANGE = 1e5
"""``|q|`` [rad] from which libm takes over. The two steps hold while ``fn * HALF_PI_1`` is
exact, ``|fn| < 2^20`` (about 1.6e6 rad); below 1e5, even the doubles nearest to multiples
of pi/2, where the reduction cancels most, come out within 0.6 ulp without the third round
(checked against a 90-digit reference). A joint value is a few radians."""

INVERSE_HALF_PI = 6.36619772367581382433e-01
HALF_PI_1 = 1.57079632673412561417e00  # the first 33 bits of pi / 2
HALF_PI_2 = 6.07710050630396597660e-11  # the next 33 bits
HALF_PI_2_TAIL = 2.02226624879595063154e-21  # pi / 2 - HALF_PI_1 - HALF_PI_2
# fdlibm's S1-S6 (__kernel_sin) and C1-C6 (__kernel_cos).
SIN_1, SIN_2, SIN_3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
SIN_4, SIN_5, SIN_6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
COS_1, COS_2, COS_3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
COS_4, COS_5, COS_6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
SIN_IS_ARGUMENT = 2.0**-27
"""Below this ``|q|``, ``sin q`` rounds to ``q``: it is kept exactly (the sign of zero too)."""


_CHUNK = 4096  # values per pass: the steps' temporaries stay in the cache


def sincos(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(sin q, cos q)`` of an array of joint values [rad], elementwise, by the steps of
    :func:`ipoa.kernels.compiled._sincos_scalar` (the same bits). About 30 array steps: a few
    times ``np.sin`` and ``np.cos``'s time on a batch of configurations, some 50 µs more on a
    single one.
    """
    x = np.asarray(q, dtype=float)
    if x.size <= _CHUNK:
        return _sincos_chunk(x)
    flat = x.reshape(-1)
    sines, cosines = np.empty(flat.shape), np.empty(flat.shape)
    for start in range(0, flat.size, _CHUNK):
        part = slice(start, start + _CHUNK)
        sines[part], cosines[part] = _sincos_chunk(flat[part])
    return sines.reshape(x.shape), cosines.reshape(x.shape)


def _sincos_chunk(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`sincos` of up to ``_CHUNK`` values; each step is one of
    :func:`ipoa.kernels.compiled._sincos_scalar`'s, in its order (keep the two in step).
    """
    with np.errstate(invalid="ignore", over="ignore"):  # values beyond the range are redone below
        fn = np.floor(x * INVERSE_HALF_PI + 0.5)  # the nearest multiple of pi / 2, a float
        t = x - fn * HALF_PI_1  # exact
        w = fn * HALF_PI_2
        r = t - w
        w = fn * HALF_PI_2_TAIL - ((t - r) - w)
        y0 = r - w  # x - fn pi / 2 = y0 + y1, |y0| <= pi / 4
        y1 = (r - y0) - w
        z = y0 * y0
        v = z * y0
        rs = SIN_2 + z * (SIN_3 + z * (SIN_4 + z * (SIN_5 + z * SIN_6)))
        sine = np.where(y1 == 0.0, y0 + v * (SIN_1 + z * rs), y0 - ((z * (0.5 * y1 - v * rs) - y1) - v * SIN_1))
        zz = z * z
        rc = z * (COS_1 + z * (COS_2 + z * COS_3)) + zz * zz * (COS_4 + z * (COS_5 + z * COS_6))
        hz = 0.5 * z
        w = 1.0 - hz
        cosine = w + (((1.0 - w) - hz) + (z * rc - y0 * y1))
        quadrant = fn - 4.0 * np.floor(0.25 * fn)  # fn mod 4: 0, 1, 2 or 3
    odd = (quadrant == 1.0) | (quadrant == 3.0)
    a = np.where(odd, cosine, sine)
    b = np.where(odd, sine, cosine)
    a = np.where(quadrant >= 2.0, -a, a)
    b = np.where((quadrant == 1.0) | (quadrant == 2.0), -b, b)
    a = np.where(np.abs(x) < SIN_IS_ARGUMENT, x, a)
    beyond = ~(np.abs(x) < SINCOS_RANGE)
    if beyond.any():
        with np.errstate(invalid="ignore"):
            a[beyond], b[beyond] = np.sin(x[beyond]), np.cos(x[beyond])
    return a, b
