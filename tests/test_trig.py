"""The chain walk's sines and cosines (ipoa.kernels.trig) against libm's."""

from __future__ import annotations

import numpy as np

from ipoa.kernels.trig import SINCOS_RANGE, sincos


def joint_values() -> np.ndarray:
    """Joint values [rad] within a turn and far beyond it; tiny ones; the doubles nearest
    to multiples of pi/2 and their neighbours (where the reduction cancels most), up to the
    range and past it; values beyond the range, inf and NaN."""
    rng = np.random.default_rng(0)
    k = np.unique(np.concatenate([np.arange(-64, 65), np.geomspace(65, SINCOS_RANGE / (np.pi / 2), 1000).astype(int)]))
    k = np.concatenate([k, -k]) * (np.pi / 2)
    tiny = np.geomspace(1e-12, 1e-2, 200)
    special = [0.0, -0.0, 5e-324, -1e-300, 2.0**-28, -(2.0**-26), 2.0**-27]
    beyond = [np.nextafter(SINCOS_RANGE, 0), SINCOS_RANGE, 3e7, 1e300, np.inf, -np.inf, np.nan]
    return np.concatenate(
        [
            rng.uniform(-7, 7, 20000),
            rng.uniform(-1e4, 1e4, 4000),
            k,
            np.nextafter(k, np.inf),
            np.nextafter(k, -np.inf),
            tiny,
            -tiny,
            special,
            np.geomspace(1.1e5, 2e7, 50),
            beyond,
        ]
    )


def test_sines_and_cosines_are_libms_to_one_ulp() -> None:
    """Within 1 ulp of libm's (np.sin, np.cos) wherever the reduction covers; most the same
    bits; tiny values keep sin q = q (the sign of zero too); beyond the range (1e5 rad and
    more, inf, NaN) libm's own; any shape."""
    q = joint_values()
    sines, cosines = sincos(q)
    with np.errstate(invalid="ignore"):
        libm = ((sines, np.sin(q)), (cosines, np.cos(q)))
    covered = np.abs(q) < SINCOS_RANGE
    assert covered.sum() > 30000 and (~covered).sum() > 50
    for got, want in libm:
        assert np.all(np.abs(got[covered] - want[covered]) <= np.spacing(np.abs(want[covered])))
        np.testing.assert_array_equal(got[~covered], want[~covered])  # NaN where libm's is
        assert np.mean(got == want) > 0.9
    small = np.abs(q) < 2.0**-27
    np.testing.assert_array_equal(sines[small], q[small])
    np.testing.assert_array_equal(np.signbit(sines[q == 0]), np.signbit(q[q == 0]))
    grid = q[: 7 * 3000].reshape(3000, 7)
    for whole, part in zip(sincos(grid), sincos(grid[:, :4])):  # chunked, and a non-contiguous view
        np.testing.assert_array_equal(whole[:, :4], part)
    assert sincos(np.zeros((0, 7)))[0].shape == (0, 7) and sincos(np.float64(0.5))[1] == np.cos(0.5)
