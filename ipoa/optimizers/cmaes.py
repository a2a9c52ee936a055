"""CMA-ES through the ``cma`` package, driven by ask/tell with whole populations.

The search runs in coordinates normalised to the bounds (``y = (x - lower) / (upper -
lower)``), so one step size fits joints of different ranges. Bounds are handled outside
``cma`` (its own bound handling costs about as much per generation as our whole fitness):
a candidate outside the box is evaluated at its projection onto the box, plus a quadratic
penalty on the distance to it, which keeps the ranking right and the optimum inside.

Randomness comes from a ``numpy.random.Generator`` handed to ``cma`` as its ``randn``
option, so the global numpy state is never touched and a seed reproduces a run bit for bit.
"""

from __future__ import annotations

import copy
import functools
import math
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from ..errors import InvalidInputError
from ..validation import check_integer, check_number, make_rng
from .base import BatchObjective, Deadline, History, OptimizeResult, StallDetector, best_of, check_bounds, parse_options

__all__ = ["CMAESOptions", "PycmaStrategy", "Strategy", "make_strategy", "minimize_cmaes", "run_cmaes"]

_BOUNDARY_WEIGHT = 100.0  # penalty per squared normalised distance outside the box


@dataclass(frozen=True)
class CMAESOptions:
    """Settings of :func:`minimize_cmaes`.

    Attributes:
        population_size: Candidates per generation; default ``cma``'s ``4 + 3 ln n``.
        sigma0: Initial step size, as a fraction of each variable's range.
        max_generations: Upper bound on generations.
        stall_generations: Stop when the best improved by less than ``function_tolerance``
            (relative) over this many generations. The defaults (8, 1e-3) trade a few
            percent of fitness for several times fewer generations than a run to 1e-7;
            ``ipoa bench --settings`` measures other windows and tolerances side by side.
        function_tolerance: See ``stall_generations``.
        x_tolerance: Stop when the search distribution's largest standard deviation falls
            below this fraction of the range.
        initial_samples: Uniform samples in the bounds evaluated (in one batch) before the
            run; the search starts from the best of them and ``x0``. CMA-ES is a local
            method; this makes it far less likely to settle on the wrong side of an
            obstacle (0 starts from ``x0``).
        restarts: Further runs after the first stops, each from the best of new uniform
            samples and the ``x0`` rows no run has started from (with ``initial_samples=0``
            and no such row left, there is nothing to start from and the restarts are
            skipped); the best point of all runs is returned. Each costs about as much as
            the first. A local method's result depends on the basin it starts in, so a
            restart usually lowers the fitness, at the price of a second run (``ipoa bench
            --settings`` measures it; under ``"auto"``, the later attempts draw other random
            numbers, so a plan may also come out longer).
    """

    population_size: int | None = None
    sigma0: float = 0.2
    max_generations: int = 300
    stall_generations: int = 8
    function_tolerance: float = 1e-3
    x_tolerance: float = 1e-4
    initial_samples: int = 64
    restarts: int = 0

    def __post_init__(self) -> None:
        for name, minimum in (("max_generations", 1), ("stall_generations", 1), ("initial_samples", 0), ("restarts", 0)):
            check_integer(getattr(self, name), f"options.{name}", minimum)
        if self.population_size is not None:
            check_integer(self.population_size, "options.population_size", 2)
        sigma0 = check_number(self.sigma0, "options.sigma0", 0.0, strict=True, unit="fraction of the range")
        if sigma0 > 1:
            raise InvalidInputError("options.sigma0", self.sigma0, "must be in (0, 1] (a fraction of the range)")
        object.__setattr__(self, "sigma0", sigma0)
        object.__setattr__(self, "function_tolerance", check_number(self.function_tolerance, "options.function_tolerance", 0.0, unit="relative"))
        object.__setattr__(self, "x_tolerance", check_number(self.x_tolerance, "options.x_tolerance", 0.0, unit="fraction of the range"))


_QUIET = {"seed": np.nan, "verbose": -9, "verb_log": 0, "verb_disp": 0, "verb_time": False}


def _cma() -> Any:
    """The ``cma`` module, imported on first use: it imports ``scipy.stats``, which
    ``import ipoa`` should not pay for when this back-end is not used.
    """
    with warnings.catch_warnings():
        # cma warns on import when matplotlib is missing (for its own plots, which ipoa never uses).
        warnings.simplefilter("ignore")
        import cma

    return cma


@functools.lru_cache(maxsize=64)
def evaluated_options(dimension: int, population_size: int | None) -> dict[str, Any]:
    """``cma``'s options for a dimension and population size, every default evaluated.

    ``cma`` keeps its defaults as expressions (``"4 + 3 * log(N)"``) and evaluates them all
    on every construction, a large part of its start-up. They depend on the
    dimension and the population size alone (checked: a run from these gives the same bits
    as one from the raw defaults), so they are evaluated once per pair.
    """
    options: dict[str, Any] = dict(_QUIET)
    if population_size is not None:
        options["popsize"] = population_size
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        evaluated = dict(_cma().CMAEvolutionStrategy(np.full(dimension, 0.5), 0.1, options).opts)
    evaluated.pop("randn", None)
    return evaluated


def make_strategy(y0: np.ndarray, sigma0: float, population_size: int | None, rng: np.random.Generator) -> Any:
    """A quiet ``cma.CMAEvolutionStrategy`` at ``y0`` (normalised coordinates) with step
    ``sigma0``, drawing its normal samples from ``rng``.
    """
    options = copy.deepcopy(evaluated_options(len(y0), population_size))  # cma may edit its lists
    options["randn"] = lambda *shape: rng.standard_normal(shape)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return _cma().CMAEvolutionStrategy(y0, sigma0, options)


class Strategy(Protocol):
    """A CMA-ES search in normalised coordinates (the box is ``[0, 1]^n``): what
    :func:`run_cmaes` drives.
    """

    def ask(self) -> np.ndarray:
        """The next population, shape ``(lambda, n)``."""

    def tell(self, values: np.ndarray) -> None:
        """The (penalised) values of the population :meth:`ask` returned last."""

    @property
    def max_std(self) -> float:
        """The largest standard deviation of the search distribution (normalised)."""


class PycmaStrategy:
    """``cma``'s ask/tell behind :class:`Strategy` (see :func:`make_strategy`)."""

    def __init__(self, y0: np.ndarray, sigma0: float, population_size: int | None, rng: np.random.Generator) -> None:
        self._es = make_strategy(y0, sigma0, population_size, rng)
        self._population: np.ndarray = np.empty((0, len(y0)))

    def ask(self) -> np.ndarray:
        """The next population from ``cma``."""
        self._population = np.array(self._es.ask())
        return self._population

    def tell(self, values: np.ndarray) -> None:
        """Pass the values of the last population to ``cma``."""
        self._es.tell(list(self._population), values.tolist())

    @property
    def max_std(self) -> float:
        """``sigma`` times the largest standard deviation of ``cma``'s covariance."""
        return self._es.sigma * float(np.max(np.sqrt(self._es.sm.variances)))


def minimize_cmaes(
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
    """Minimise ``objective`` in the box ``[lower, upper]`` with ``cma``'s CMA-ES, from ``x0``
    (the ``"pycma"`` back-end; the arguments are :func:`run_cmaes`'s).
    """
    return run_cmaes("pycma", PycmaStrategy, objective, lower, upper, x0, seed, options, deadline, spread, offset, lower_bound)


def run_cmaes(
    name: str,
    strategy: Callable[[np.ndarray, float, int | None, np.random.Generator], Strategy],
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
    """Minimise ``objective`` in the box ``[lower, upper]`` with a CMA-ES ``strategy``, from ``x0``.

    Both CMA-ES back-ends run here, so they share the start points, restarts, stall rule,
    bound handling and stop reasons; only the search differs. The search runs in
    normalised coordinates; a candidate outside the box is evaluated at its projection onto
    the box plus a quadratic penalty (``_BOUNDARY_WEIGHT`` per squared fraction of the
    range), so no point outside the box is ever evaluated.

    Args:
        name: The back-end's name (for errors).
        strategy: Builds the search from a start (normalised), a step size, a population
            size (None: the default) and the generator.
        objective: Batch objective, ``(B, n) -> (B,)``; called once per generation with the
            whole population.
        lower: Lower bounds, shape ``(n,)``.
        upper: Upper bounds.
        x0: Start point ``(n,)`` or several ``(k, n)``: the search starts from the best of
            them and the initial samples.
        seed: Seed or generator; the same seed gives the same result bit for bit.
        options: :class:`CMAESOptions` or a mapping of its fields.
        deadline: Optional wall-clock limit.
        spread: If given, search locally: start from ``x0`` alone with this step size
            (fraction of the range) instead of ``sigma0`` and the initial samples (and
            without restarts).
        offset: Values at or above it carry that constant; the stall rule leaves it out
            (see :class:`~ipoa.optimizers.base.StallDetector`).
        lower_bound: A batch function at or below ``objective`` everywhere, or None. A run
            starts from the best of its start points alone, so with a bound only those
            that can be the best are evaluated (:func:`~ipoa.optimizers.base.best_of`):
            the same run, but the history's mean of those start points is NaN. The start
            points still count as evaluations.

    Returns:
        The best point evaluated (inside the box), its value, the evaluations used, the
        history (one entry for each run's start points, then one per generation) and why
        the last run stopped (``"stall"``, ``"max_generations"``, ``"time_limit"`` or
        ``"converged"``: the largest standard deviation below ``x_tolerance``).
    """
    opts = parse_options(CMAESOptions, options, name)
    lower, upper, x0 = check_bounds(lower, upper, x0)
    rng = make_rng(seed)
    span = upper - lower
    local = spread is not None
    n_samples = 0 if local else opts.initial_samples
    sigma0 = float(spread) if local else opts.sigma0

    def evaluate(Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        inside = Y.clip(0.0, 1.0)
        values = np.asarray(objective(lower + inside * span), dtype=float)
        outside = Y - inside
        if not outside.any():  # the whole population inside the box: no penalty (adding 0 changes no value)
            return values, values
        return values, values + _BOUNDARY_WEIGHT * (outside**2).sum(axis=1)

    best_x, best_f = x0[0].copy(), np.inf
    best: list[float] = []
    mean: list[float] = []
    evals: list[int] = []
    evaluations = 0
    unused = x0[:1] if local else x0  # x0 rows no run has started from
    stop_reason = "max_generations"
    for _ in range(1 if local else 1 + opts.restarts):
        if best and deadline is not None and deadline.expired():
            stop_reason = "time_limit"
            break
        starts = np.concatenate([unused, lower + rng.random((n_samples, x0.shape[1])) * span])
        if not len(starts):
            break
        if lower_bound is not None and len(starts) > 1:
            k0, start_best = best_of(objective, lower_bound, starts)
            start_mean = math.nan
        else:
            start_values = np.asarray(objective(starts), dtype=float)
            k0 = int(np.argmin(start_values))
            start_best, start_mean = float(start_values[k0]), float(start_values.mean())
        evaluations += len(starts)
        if start_best < best_f:
            best_x, best_f = starts[k0].copy(), start_best
        unused = np.delete(unused, k0, axis=0) if k0 < len(unused) else unused
        best.append(best_f)
        mean.append(start_mean)
        evals.append(evaluations)
        es = strategy((starts[k0] - lower) / span, sigma0, opts.population_size, rng)
        run_best = [start_best]  # this run's best, for its stall rule
        stall = StallDetector(opts.stall_generations, opts.function_tolerance, offset)
        stop_reason = "max_generations"
        for _ in range(opts.max_generations):
            reason = stall.stop_reason(run_best, deadline)
            if reason is not None:
                stop_reason = reason
                break
            Y = es.ask()
            values, ranked = evaluate(Y)
            evaluations += len(Y)
            es.tell(ranked)
            k = int(values.argmin())
            value = float(values[k])
            run_best.append(min(run_best[-1], value))
            if value < best_f:
                best_f = value
                best_x = lower + Y[k].clip(0.0, 1.0) * span
            best.append(best_f)
            mean.append(float(np.add.reduce(values)) / len(values))  # values.mean(), without its wrappers
            evals.append(evaluations)
            if es.max_std < opts.x_tolerance:
                stop_reason = "converged"
                break
    best_x = np.array(best_x)
    best_x.setflags(write=False)
    return OptimizeResult(best_x, best_f, evaluations, History.from_lists(best, mean, evals), stop_reason)
