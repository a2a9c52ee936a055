"""Compiled CMA-ES generation: the lean CMA-ES's sampling and state update in scalar loops.

:class:`ipoa.optimizers.lean_cmaes.LeanStrategy` runs on numpy or, where numba is loaded
already, on these two kernels; both give the same bits, which tests hold them to:

- :func:`sample_population`: ``x_k = m + sum_j (sigma (z_kj d_j)) b_ij``, the population of
  ``ask``;
- :func:`update_state`: ``tell``'s update of the mean, the two evolution paths and the
  covariance (rank-one and active rank-mu), in place, returning ``||p_sigma||``;
- :func:`symmetrise`: ``0.5 (C + C^T)``, what ``tell`` decomposes.

Every product is formed as the numpy path forms it and every sum runs in index order from
its first term (numpy's ``add.accumulate``, which the numpy path sums with, adds in that
order too; numba fuses no multiply-add without ``fastmath``). What is left in Python on
both paths: the ranking (``argsort``), the scalar step-size update and the
eigendecomposition of ``C`` (numpy's LAPACK).

A generation costs a few microseconds here against about fifty on numpy for the paper
arm's three search variables (most of those are numpy's per-call overhead on arrays of a
few elements). Arrays in, arrays out: nothing here knows an ipoa type.
"""

from __future__ import annotations

import math
import time

import numpy as np

from .compiled import HAVE_NUMBA, _jit

__all__ = ["HAVE_NUMBA", "is_cached", "sample_population", "symmetrise", "update_state", "warm_up"]


@_jit
def sample_population(mean: np.ndarray, sigma: float, Z: np.ndarray, D: np.ndarray, B: np.ndarray, out: np.ndarray) -> None:
    """``out[k] = mean + B (sigma D z_k)`` for every row ``z_k`` of ``Z (lambda, n)``: each
    ``sigma (z_kj d_j)`` times ``B[i, j]``, summed over ``j`` in order.
    """
    lam, n = Z.shape
    for k in range(lam):
        for i in range(n):
            acc = (sigma * (Z[k, 0] * D[0])) * B[i, 0]
            for j in range(1, n):
                acc += (sigma * (Z[k, j] * D[j])) * B[i, j]
            out[k, i] = mean[i] + acc


@_jit
def update_state(
    Z: np.ndarray,
    order: np.ndarray,
    D: np.ndarray,
    B: np.ndarray,
    weights: np.ndarray,
    mu: int,
    sigma: float,
    correction: float,
    rates: np.ndarray,
    mean: np.ndarray,
    p_sigma: np.ndarray,
    p_c: np.ndarray,
    C: np.ndarray,
) -> float:
    """``LeanStrategy.tell`` on the arrays: ``mean``, ``p_sigma``, ``p_c`` and ``C`` updated
    in place from the samples ``Z (lambda, n)`` ranked by ``order`` (best first).

    Args:
        Z: The population's standard normal samples, as ``ask`` drew them.
        order: Their ranks (``argsort`` of the values, stable).
        D: Square roots of ``C``'s eigenvalues.
        B: ``C``'s eigenvectors (columns).
        weights: Recombination weights ``(lambda,)``, the last ``lambda - mu`` negative.
        mu: Number of positive weights.
        sigma: The step size (before this generation's update).
        correction: ``sqrt(1 - (1 - c_sigma)^(2 g))`` for this generation ``g``.
        rates: ``(1 - c_sigma, sqrt(c_sigma (2 - c_sigma) mu_eff), h_sigma threshold,
            1 - c_c, sqrt(c_c (2 - c_c) mu_eff), C's factor with h_sigma set, C's factor with
            it stalled, c_1, c_mu)``.
        mean: The mean ``(n,)``, updated in place.
        p_sigma: The step-size path ``(n,)``, updated in place.
        p_c: The rank-one path ``(n,)``, updated in place.
        C: The covariance ``(n, n)``, updated in place (not symmetrised: ``tell`` does that
            before each eigendecomposition).

    Returns:
        ``||p_sigma||`` after the update.
    """
    lam, n = Z.shape
    sigma_keep, sigma_rate, threshold, c_keep, c_rate, decay_set, decay_stalled, c_1, c_mu = (
        rates[0],
        rates[1],
        rates[2],
        rates[3],
        rates[4],
        rates[5],
        rates[6],
        rates[7],
        rates[8],
    )
    ranked = np.empty((lam, n))  # z, best first
    Y = np.empty((lam, n))  # y = B D z, best first
    for k in range(lam):
        for j in range(n):
            ranked[k, j] = Z[order[k], j]
        for i in range(n):
            acc = (ranked[k, 0] * D[0]) * B[i, 0]
            for j in range(1, n):
                acc += (ranked[k, j] * D[j]) * B[i, j]
            Y[k, i] = acc
    y_w = np.empty(n)
    z_w = np.empty(n)
    for i in range(n):
        y = weights[0] * Y[0, i]
        z = weights[0] * ranked[0, i]
        for k in range(1, mu):
            y += weights[k] * Y[k, i]
            z += weights[k] * ranked[k, i]
        y_w[i] = y
        z_w[i] = z
        mean[i] = mean[i] + sigma * y
    for i in range(n):  # C^{-1/2} y_w = B z_w
        acc = B[i, 0] * z_w[0]
        for j in range(1, n):
            acc += B[i, j] * z_w[j]
        p_sigma[i] = sigma_keep * p_sigma[i] + sigma_rate * acc
    square = p_sigma[0] * p_sigma[0]
    for i in range(1, n):
        square += p_sigma[i] * p_sigma[i]
    norm = math.sqrt(square)
    h_sigma = norm / correction < threshold
    rate = c_rate if h_sigma else 0.0
    for i in range(n):
        p_c[i] = c_keep * p_c[i] + rate * y_w[i]
    w = np.empty(lam)  # the unselected weights scaled by n / ||z||^2
    for k in range(lam):
        if k < mu:
            w[k] = weights[k]
        else:
            acc = ranked[k, 0] * ranked[k, 0]
            for j in range(1, n):
                acc += ranked[k, j] * ranked[k, j]
            w[k] = weights[k] * (n / max(acc, 1e-300))
    decay = decay_set if h_sigma else decay_stalled
    for i in range(n):
        for j in range(n):
            acc = (c_mu * (Y[0, i] * w[0])) * Y[0, j]
            for k in range(1, lam):
                acc += (c_mu * (Y[k, i] * w[k])) * Y[k, j]
            C[i, j] = (decay * C[i, j] + c_1 * (p_c[i] * p_c[j])) + acc
    return norm


@_jit
def symmetrise(C: np.ndarray, out: np.ndarray) -> bool:
    """``out = 0.5 (C + C^T)`` (``C (n, n)``; numpy's bits: each ``0.5 (c_ij + c_ji)``);
    returns whether every entry is finite.
    """
    n = C.shape[0]
    finite = True
    for i in range(n):
        for j in range(n):
            x = 0.5 * (C[i, j] + C[j, i])
            out[i, j] = x
            finite = finite and math.isfinite(x)
    return finite


def is_cached() -> bool:
    """Whether numba's cache holds the three kernels for this source (False without numba, or
    when they are compiled in memory).
    """
    if not HAVE_NUMBA:
        return False
    try:
        return all(bool(kernel._cache._cache_file._load_index()) for kernel in (sample_population, update_state, symmetrise))
    except AttributeError:  # no cache (compiled in memory), or numba's internals moved
        return False


def warm_up() -> float:
    """Compile (or load from numba's cache) the three kernels, on a one-variable problem of the
    argument types every real call has; returns the time it took [s] (0 without numba).
    """
    if not HAVE_NUMBA:
        return 0.0
    started = time.perf_counter()
    one, vector, matrix = np.ones((2, 1)), np.ones(1), np.eye(1)
    sample_population(vector, 0.1, one, vector, matrix, np.empty((2, 1)))
    update_state(one, np.arange(2), vector, matrix, np.array([1.0, -0.5]), 1, 0.1, 1.0, np.ones(9), np.ones(1), np.zeros(1), np.zeros(1), np.eye(1))
    symmetrise(np.eye(1), np.empty((1, 1)))
    return time.perf_counter() - started
