"""ipoa's own CMA-ES: the standard (mu/mu_w, lambda) algorithm on whole-population arrays.

The algorithm is the one of N. Hansen, *The CMA Evolution Strategy: A Tutorial*
(arXiv:1604.00772, 2016), with that tutorial's default parameters (its Table 1) except two
learning rates, which are ``cma``'s (see :func:`strategy_parameters`):

- sampling ``y_k = B D z_k``, ``x_k = m + sigma y_k`` with ``z_k ~ N(0, I)``, the whole
  population in one ``(lambda, n)`` array and evaluated in one call of the batch objective;
- weighted recombination of the best ``mu = lambda // 2`` (weights ``ln((lambda + 1) / 2)
  - ln i``), learning rate ``c_m = 1`` for the mean;
- cumulative step-size adaptation (CSA) of ``sigma`` with ``cma``'s ``c_sigma`` and the
  tutorial's damping ``d_sigma`` (the change of ``ln sigma`` per generation capped at 1, as ``cma``
  does);
- the rank-one update (evolution path ``p_c`` with the ``h_sigma`` stall of its update) and
  the rank-mu update of ``C``, *active*: the worst ``lambda - mu`` candidates get negative
  weights, scaled by ``n / ||C^{-1/2} y||^2`` and capped so that ``C`` stays positive
  definite (the tutorial's ``alpha_mu^-``, ``alpha_mu_eff^-`` and ``alpha_posdef^-``); this
  is also ``cma``'s default (``CMA_active``);
- the eigendecomposition ``C = B D^2 B^T`` refreshed every
  ``max(1, floor(1 / (10 n (c_1 + c_mu))))`` generations (the tutorial's lazy update:
  sampling and ``C^{-1/2}`` use the last one in between).

Like :func:`~ipoa.optimizers.cmaes.minimize_cmaes` it searches in coordinates normalised
to the bounds (``y = (x - lower) / (upper - lower)``), so one step size fits joints of
different ranges.

**Bounds.** ``cma`` offers two boundary handlers: ``BoundTransform`` (its default) keeps the
search unbounded and evaluates every candidate at the image of a smooth, piecewise linear
and quadratic map into the box (periodic beyond it), and ``BoundPenalty`` evaluates the
candidate's projection onto the box plus a weighted quadratic penalty on its distance to
it (Hansen et al., IEEE TEC 2009). Here: the projection plus a fixed quadratic penalty
(the same as ``minimize_cmaes`` does around ``cma``). The objective is only ever evaluated
inside the box; the penalty orders candidates outside behind their projections, so the
mean is pulled back into the box instead of drifting beyond it (under the transform, a
mean far outside is as good as its image inside), and an optimum on a bound is reached
exactly (the transform's quadratic part flattens the objective near the bounds). The penalty's weight is fixed (100 per squared
fraction of the range) rather than adapted as ``BoundPenalty`` does: in normalised
coordinates one weight fits every variable, and it dominates objectives that change by
tens over the box, as ipoa's fitness does. An objective that changes by far more could
pull the mean outside the box (it is still only evaluated inside, and the search slows
down there): scale such an objective to that order first.

Randomness comes from the ``numpy.random.Generator`` it is given (one
``standard_normal((lambda, n))`` draw per generation), never the global state: a seed
reproduces a run bit for bit. ``cma`` is not needed.

**Two paths, the same bits.** A generation of a few variables costs numpy some fifty
microseconds, almost all of it per-call overhead on tiny arrays, as much as the fitness of
the paper arm's population. So where numba is loaded already (wherever the fitness runs on
its compiled kernels) ``ask`` and ``tell`` run on :mod:`ipoa.kernels.cmaes` instead, scalar
loops of a few microseconds. Both form every product alike and add every sum in index order
(:func:`_in_order` here, not BLAS), and both leave the eigendecomposition to numpy's LAPACK,
so a run is the same bits on either path: a process that plans once on numpy (``ipoa
plan``) and one on the kernels give the same plans.
"""

from __future__ import annotations

import functools
import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InvalidInputError
from .base import BatchObjective, Deadline, OptimizeResult
from .cmaes import CMAESOptions, run_cmaes

__all__ = ["LeanStrategy", "StrategyParameters", "default_population_size", "minimize_lean_cmaes", "strategy_parameters"]

_MAX_CONDITION = 1e14  # largest condition number of C before its diagonal is lifted
_MAX_LOG_SIGMA_CHANGE = 1.0  # cap on |ln sigma_{g+1} - ln sigma_g| per generation (cma's value)


def _lapack_eigh() -> Any:
    """``np.linalg.eigh``'s LAPACK gufunc (``numpy.linalg._umath_linalg.eigh_lo``, private),
    or None where this numpy has none that answers as expected (then :func:`_eigh` calls
    ``np.linalg.eigh``).
    """
    gufunc = getattr(getattr(np.linalg, "_umath_linalg", None), "eigh_lo", None)
    if gufunc is None:
        return None
    try:
        probe = np.array([[2.0, 1.0], [1.0, 2.0]])
        eigenvalues, vectors = gufunc(probe, signature="d->dd")
        expected, expected_vectors = np.linalg.eigh(probe)
    except Exception:  # another signature or behaviour in another numpy: use the public call
        return None
    same = np.array_equal(eigenvalues, expected) and np.array_equal(vectors, expected_vectors)
    return gufunc if same else None


_EIGH_LO = _lapack_eigh()  # see _eigh


@dataclass(frozen=True, eq=False)
class StrategyParameters:
    """The tutorial's default strategy parameters for a dimension and population size.

    Attributes:
        dimension: Number of search variables ``n``.
        population_size: Candidates per generation ``lambda``.
        mu: Number of candidates recombined into the mean (``lambda // 2``).
        weights: Recombination weights, shape ``(lambda,)``: the first ``mu`` positive and
            summing to 1, the rest negative (active covariance update).
        weights_sum: Sum of all the weights (1 minus the negative ones' mass).
        mu_eff: Variance-effective selection mass of the positive weights.
        c_sigma: Learning rate of the step-size path.
        d_sigma: Damping of the step-size update.
        c_c: Learning rate of the rank-one path.
        c_1: Learning rate of the rank-one update.
        c_mu: Learning rate of the rank-mu update.
        chi_n: ``E||N(0, I)||``, approximated as in the tutorial.
        eigen_interval: Generations between two eigendecompositions of ``C``.
    """

    dimension: int
    population_size: int
    mu: int
    weights: np.ndarray
    weights_sum: float
    mu_eff: float
    c_sigma: float
    d_sigma: float
    c_c: float
    c_1: float
    c_mu: float
    chi_n: float
    eigen_interval: int


def default_population_size(dimension: int) -> int:
    """``4 + floor(3 ln n)``, the tutorial's (and ``cma``'s) default population size."""
    return 4 + int(3 * math.log(dimension))


@functools.lru_cache(maxsize=64)
def strategy_parameters(dimension: int, population_size: int | None = None) -> StrategyParameters:
    """The default strategy parameters for ``dimension`` variables and ``population_size``
    candidates per generation (default :func:`default_population_size`).

    They are Hansen's tutorial's (Table 1) but for two learning rates, taken from ``cma``
    (3.x, ``options_parameters.py`` and ``sigma_adaptation.py``): the step-size path's
    ``c_sigma = min(1/2, (mu_eff + 2) / (n + mu_eff + 3))`` (the tutorial has ``+ 5`` and
    no cap) and the rank-mu
    rate ``c_mu``, whose numerator ``mu_eff - 2 + 1 / mu_eff`` ``cma`` raises by 0.25. Both
    are a little larger, so the search adapts faster: with the tutorial's, plans on the
    benchmark's UR5 two-sphere scenes ended in worse local optima more often than with
    ``cma`` (the README's Performance section has the comparison).
    """
    n = dimension
    lam = default_population_size(n) if population_size is None else population_size
    mu = lam // 2
    raw = math.log((lam + 1) / 2) - np.log(np.arange(1, lam + 1))
    positive, negative = raw[:mu], raw[mu:]
    mu_eff = float(positive.sum() ** 2 / (positive**2).sum())
    c_sigma = min(0.5, (mu_eff + 2) / (n + mu_eff + 3))  # cma's (tutorial: + 5, no cap)
    d_sigma = 1 + 2 * max(0.0, math.sqrt((mu_eff - 1) / (n + 1)) - 1) + c_sigma
    c_c = (4 + mu_eff / n) / (n + 4 + 2 * mu_eff / n)
    alpha_cov = 2.0
    c_1 = alpha_cov / ((n + 1.3) ** 2 + mu_eff)
    c_mu = min(1 - c_1, alpha_cov * (0.25 + mu_eff - 2 + 1 / mu_eff) / ((n + 2) ** 2 + alpha_cov * mu_eff / 2))  # cma's 0.25
    weights = np.empty(lam)
    weights[:mu] = positive / positive.sum()
    if len(negative) and negative.sum() < 0:
        mu_eff_minus = float(negative.sum() ** 2 / (negative**2).sum())
        alpha_mu = 1 + c_1 / c_mu if c_mu > 0 else math.inf
        alpha_mu_eff = 1 + 2 * mu_eff_minus / (mu_eff + 2)
        alpha_posdef = (1 - c_1 - c_mu) / (n * c_mu) if c_mu > 0 else math.inf
        weights[mu:] = negative * min(alpha_mu, alpha_mu_eff, alpha_posdef) / -negative.sum()
    else:
        weights[mu:] = negative  # lambda odd and tiny: the one unselected weight is 0
    weights.setflags(write=False)
    chi_n = math.sqrt(n) * (1 - 1 / (4 * n) + 1 / (21 * n**2))
    eigen_interval = max(1, int(1 / (10 * n * (c_1 + c_mu))))
    return StrategyParameters(n, lam, mu, weights, float(weights.sum()), mu_eff, c_sigma, d_sigma, c_c, c_1, c_mu, chi_n, eigen_interval)


def _in_order(terms: np.ndarray, axis: int = -1) -> np.ndarray:
    """The sum of ``terms`` along ``axis``, added in index order from the first term (no
    pairwise summation, no BLAS): as :mod:`ipoa.kernels.cmaes` adds, so the two paths of
    :class:`LeanStrategy` give the same bits.
    """
    return np.add.accumulate(terms, axis=axis).take(-1, axis=axis)


def _eigh(C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.linalg.eigh(C)`` of a finite, symmetric float64 ``(n, n)`` array: the LAPACK call
    (numpy's ``eigh_lo``) that ``np.linalg.eigh`` makes, the same bits, without its checks and
    error-state set-up (some 7 of its 11 microseconds for six variables, each generation).
    Should LAPACK fail (it returns NaN then, with numpy's RuntimeWarning), ``np.linalg.eigh``
    itself runs again and raises its LinAlgError as before.
    """
    if _EIGH_LO is None:
        return np.linalg.eigh(C)
    eigenvalues, B = _EIGH_LO(C, signature="d->dd")
    if not math.isfinite(float(eigenvalues[-1])):  # did not converge: np.linalg.eigh raises LinAlgError
        return np.linalg.eigh(C)
    return eigenvalues, B


def _compiled_kernels() -> Any:
    """:mod:`ipoa.kernels.cmaes` when numba is loaded already (a process whose fitness runs
    on the compiled kernels: it adds no import), else None (numpy).
    """
    if sys.modules.get("numba") is None:  # not imported (or blocked: None)
        return None
    from ..kernels import cmaes

    return cmaes if cmaes.HAVE_NUMBA else None


class LeanStrategy:
    """The state of one CMA-ES run (mean, step size, covariance, paths), updated in place.

    ``ask`` draws a population, ``tell`` updates the state from its values. The state is
    mutable on purpose: it changes every generation and never leaves
    :func:`minimize_lean_cmaes` (or a benchmark).

    Every sum over candidates or coordinates (the matrix products of the module docstring)
    is added in index order (:func:`_in_order`), so that the compiled twin of ``ask`` and
    ``tell`` (:mod:`ipoa.kernels.cmaes`, scalar loops, a few microseconds a generation
    against some fifty here for a handful of variables) gives the same bits: which of the two
    runs is a matter of speed alone, never of the result.

    Args:
        mean: Start of the search, shape ``(n,)`` (normalised coordinates).
        sigma: Initial step size (normalised coordinates: a fraction of each range).
        population_size: Candidates per generation (default ``4 + floor(3 ln n)``).
        rng: Source of the normal samples.
        compiled: Sample and update with :mod:`ipoa.kernels.cmaes` (True; needs numba), with
            numpy (False), or (None, the default) with the kernels where numba is loaded
            already, as it is wherever the fitness runs on its compiled kernels.
    """

    def __init__(self, mean: np.ndarray, sigma: float, population_size: int | None, rng: np.random.Generator, compiled: bool | None = None) -> None:
        self.mean = np.array(mean, dtype=float)
        n = self.mean.shape[0]
        self.parameters = p = strategy_parameters(n, population_size)
        self.sigma = float(sigma)
        self.rng = rng
        self.C = np.eye(n)
        self.B = np.eye(n)
        self.D = np.ones(n)
        self.p_sigma = np.zeros(n)
        self.p_c = np.zeros(n)
        self.generation = 0
        self._Z = np.empty((0, n))
        # Per-run constants of tell (the same numbers it would compute every generation).
        self._positive_weights = p.weights[: p.mu]
        self._sigma_path_rate = math.sqrt(p.c_sigma * (2 - p.c_sigma) * p.mu_eff)
        self._c_path_rate = math.sqrt(p.c_c * (2 - p.c_c) * p.mu_eff)
        self._h_sigma_threshold = (1.4 + 2 / (n + 1)) * p.chi_n
        # The factor C keeps before the rank-one and rank-mu terms, 1 + c_1 delta_h - c_1 -
        # c_mu sum w, with delta_h = 0 while h_sigma is set and c_c (2 - c_c) when it stalls.
        self._c_decay = {
            True: 1 + p.c_1 * 0.0 - p.c_1 - p.c_mu * p.weights_sum,
            False: 1 + p.c_1 * (p.c_c * (2 - p.c_c)) - p.c_1 - p.c_mu * p.weights_sum,
        }
        self._sigma_rate = p.c_sigma / p.d_sigma
        if compiled is None:
            self._kernels = _compiled_kernels()
        elif compiled:
            from ..kernels import cmaes

            if not cmaes.HAVE_NUMBA:
                raise InvalidInputError("compiled", compiled, "needs numba, which cannot be imported (pip install numba, or use compiled=False)")
            self._kernels = cmaes
        else:
            self._kernels = None
        self._weights = np.array(p.weights)  # writable, as the kernels' one signature takes it
        self._rates = np.array(
            [
                1 - p.c_sigma,
                self._sigma_path_rate,
                self._h_sigma_threshold,
                1 - p.c_c,
                self._c_path_rate,
                self._c_decay[True],
                self._c_decay[False],
                p.c_1,
                p.c_mu,
            ]
        )

    @property
    def compiled(self) -> bool:
        """Whether ``ask`` and ``tell`` run on the compiled kernels."""
        return self._kernels is not None

    @property
    def max_std(self) -> float:
        """Largest standard deviation of the search distribution along a coordinate
        (normalised coordinates).
        """
        return self.sigma * math.sqrt(float(self.C.diagonal().max()))

    def ask(self) -> np.ndarray:
        """A new population, shape ``(lambda, n)``: ``m + sigma B D z`` for standard normal ``z``."""
        p = self.parameters
        self._Z = Z = self.rng.standard_normal((p.population_size, p.dimension))
        if self._kernels is not None:
            X = np.empty_like(Z)
            self._kernels.sample_population(self.mean, self.sigma, Z, self.D, self.B, X)
            return X
        steps = self.sigma * (Z * self.D)  # sigma D z, then B times it:
        return self.mean + _in_order(steps[:, None, :] * self.B)

    def tell(self, values: np.ndarray) -> None:
        """Update the state from the values (lower is better) of the last population asked."""
        p = self.parameters
        order = values.argsort(kind="stable")
        self.generation += 1
        correction = math.sqrt(1 - (1 - p.c_sigma) ** (2 * self.generation))
        if self._kernels is not None:
            norm_p_sigma = self._kernels.update_state(
                self._Z, order, self.D, self.B, self._weights, p.mu, self.sigma, correction, self._rates, self.mean, self.p_sigma, self.p_c, self.C
            )
        else:
            norm_p_sigma = self._update(order, correction)
        change = self._sigma_rate * (norm_p_sigma / p.chi_n - 1)
        self.sigma *= math.exp(min(_MAX_LOG_SIGMA_CHANGE, max(-_MAX_LOG_SIGMA_CHANGE, change)))
        if self.generation % p.eigen_interval == 0:
            self._decompose()

    def _update(self, order: np.ndarray, correction: float) -> float:
        """``tell``'s update of the mean, the paths and ``C`` on numpy (``order``: the
        candidates best first; ``correction``: ``sqrt(1 - (1 - c_sigma)^(2 g))``); returns
        ``||p_sigma||``.
        """
        p = self.parameters
        n, mu = p.dimension, p.mu
        Z = self._Z[order]
        Y = _in_order((Z * self.D)[:, None, :] * self.B)  # steps y = B D z, best first
        w = self._positive_weights[:, None]
        y_w = _in_order(w * Y[:mu], axis=0)
        z_w = _in_order(w * Z[:mu], axis=0)
        self.mean = self.mean + self.sigma * y_w  # c_m = 1
        # Step-size path and CSA; C^{-1/2} y_w = B z_w.
        self.p_sigma = (1 - p.c_sigma) * self.p_sigma + self._sigma_path_rate * _in_order(self.B * z_w)
        norm_p_sigma = math.sqrt(float(_in_order(self.p_sigma * self.p_sigma)))
        h_sigma = norm_p_sigma / correction < self._h_sigma_threshold
        # Rank-one path, then C with the rank-one and the active rank-mu updates.
        self.p_c = p_c = (1 - p.c_c) * self.p_c + (self._c_path_rate if h_sigma else 0.0) * y_w
        w_circ = p.weights.copy()  # the unselected weights scaled by n / ||C^{-1/2} y||^2 = n / ||z||^2
        unselected = Z[mu:]
        w_circ[mu:] *= n / np.maximum(_in_order(unselected * unselected), 1e-300)
        C = self._c_decay[h_sigma] * self.C
        C += p.c_1 * (p_c[:, None] * p_c)  # the rank-one update, c_1 p_c p_c^T
        C += _in_order((p.c_mu * (Y * w_circ[:, None]))[:, :, None] * Y[:, None, :], axis=0)  # active rank mu, c_mu Y^T W Y
        self.C = C
        return norm_p_sigma

    def _decompose(self) -> None:
        """Refresh ``B`` and ``D`` from ``C`` (symmetrised), keeping ``C`` well conditioned."""
        if self._kernels is not None:
            C = np.empty_like(self.C)
            finite = self._kernels.symmetrise(self.C, C)
        else:
            C = 0.5 * (self.C + self.C.T)
            finite = bool(np.isfinite(C).all())  # else np.linalg.eigh itself, as before
        eigenvalues, B = _eigh(C) if finite else np.linalg.eigh(C)
        largest = float(eigenvalues[-1])
        if not largest > 0 or not math.isfinite(largest):  # numerically broken: start C afresh
            C, eigenvalues, B = np.eye(len(C)), np.ones(len(C)), np.eye(len(C))
        elif eigenvalues[0] < largest / _MAX_CONDITION:
            lift = largest / _MAX_CONDITION - min(float(eigenvalues[0]), 0.0)
            C = C + lift * np.eye(len(C))
            eigenvalues = eigenvalues + lift
        self.C, self.B, self.D = C, np.ascontiguousarray(B), np.sqrt(eigenvalues)  # contiguous: the kernels' one signature


def minimize_lean_cmaes(
    objective: BatchObjective,
    lower: np.ndarray,
    upper: np.ndarray,
    x0: np.ndarray,
    seed: int | np.random.Generator,
    options: Mapping[str, Any] | CMAESOptions | None = None,
    deadline: Deadline | None = None,
    spread: float | None = None,
    offset: float = math.inf,
    lower_bound: BatchObjective | None = None,
) -> OptimizeResult:
    """Minimise ``objective`` in the box ``[lower, upper]`` with ipoa's own CMA-ES, from ``x0``
    (the ``"cmaes"`` back-end; the arguments and the result are
    :func:`~ipoa.optimizers.cmaes.run_cmaes`'s).

    The same options, start points, restarts, stall rule and stop reasons as the ``"pycma"``
    back-end; only the search (:class:`LeanStrategy` instead of ``cma``'s) differs.
    """
    return run_cmaes("cmaes", LeanStrategy, objective, lower, upper, x0, seed, options, deadline, spread, offset, lower_bound)
