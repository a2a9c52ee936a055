"""A real-coded genetic algorithm modelled on MATLAB's ``ga``, the paper's optimiser.

The paper ran MATLAB's GADS toolbox ``ga``. Its defaults, and what we chose:

====================  ===================================  ===============================
setting               MATLAB ``ga`` default                here
====================  ===================================  ===============================
population            20 (GADS era); 50/200 since R2016    40: between the two, and one
                                                           numpy batch per generation
elite count           ceil(0.05 * population)              same (2)
crossover fraction    0.8                                  same
fitness scaling       rank (expectation ~ 1/sqrt(rank))    same
selection             stochastic uniform                   same
crossover             scattered (random gene mask)         same
mutation              Gaussian, shrinking to 0 (bounded    Gaussian, std 0.1 x bound range
                      problems: adaptive feasible)         shrinking linearly, clipped to
                                                           the bounds
initial population    uniform in the bounds                same, plus the start point
stopping              100 x nvars generations, or stall:   200 generations, or stall: less
                      < 1e-6 relative change over 50       than 3e-4 relative improvement
                                                           over 15 generations
====================  ===================================  ===============================

The stall rule is looser than MATLAB's because the paper reports convergence after about 30
generations and a planner should not pay 50 idle generations for every plan: it stops
long before a run to 1e-7, within a fraction of a percent of its fitness (``ipoa bench
--settings`` and the README have the numbers). Elitism makes the best fitness per
generation non-increasing.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InvalidInputError
from ..validation import check_integer, check_number, make_rng
from .base import BatchObjective, Deadline, History, OptimizeResult, StallDetector, check_bounds, parse_options

__all__ = ["GAOptions", "minimize_ga"]


@dataclass(frozen=True)
class GAOptions:
    """Settings of :func:`minimize_ga` (see the module docstring for the choices)."""

    population_size: int = 40
    elite_count: int | None = None
    crossover_fraction: float = 0.8
    mutation_scale: float = 0.1
    mutation_shrink: float = 1.0
    max_generations: int = 200
    stall_generations: int = 15
    function_tolerance: float = 3e-4

    def __post_init__(self) -> None:
        for name, minimum in (("population_size", 4), ("max_generations", 1), ("stall_generations", 1)):
            check_integer(getattr(self, name), f"options.{name}", minimum)
        if self.elite_count is not None:
            check_integer(self.elite_count, "options.elite_count")
        if self.elite_count is not None and not 0 <= self.elite_count < self.population_size:
            raise InvalidInputError("options.elite_count", self.elite_count, "must be in [0, population_size)")
        for name, low, high in (("crossover_fraction", 0.0, 1.0), ("mutation_shrink", 0.0, 1.0), ("function_tolerance", 0.0, math.inf)):
            value = check_number(getattr(self, name), f"options.{name}", low)
            if value > high:
                raise InvalidInputError(f"options.{name}", value, f"must be in [{low:g}, {high:g}]")
            object.__setattr__(self, name, value)
        object.__setattr__(
            self, "mutation_scale", check_number(self.mutation_scale, "options.mutation_scale", 0.0, strict=True, unit="fraction of the range")
        )

    @property
    def elites(self) -> int:
        """Number of elite individuals."""
        return self.elite_count if self.elite_count is not None else math.ceil(0.05 * self.population_size)


def _select_stochastic_uniform(scores: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """MATLAB's ``selectionstochunif`` on rank-scaled fitness: indices of ``count`` parents."""
    ranks = np.empty(len(scores))
    ranks[np.argsort(scores, kind="stable")] = np.arange(1, len(scores) + 1)
    expectation = 1.0 / np.sqrt(ranks)
    wheel = np.cumsum(expectation / expectation.sum())
    step = 1.0 / count
    pointers = rng.uniform(0.0, step) + step * np.arange(count)
    parents = np.minimum(np.searchsorted(wheel, pointers, side="right"), len(scores) - 1)
    return rng.permutation(parents)


def minimize_ga(
    objective: BatchObjective,
    lower: np.ndarray,
    upper: np.ndarray,
    x0: np.ndarray,
    seed: int | np.random.Generator,
    options: Mapping[str, Any] | GAOptions | None = None,
    deadline: Deadline | None = None,
    spread: float | None = None,
    offset: float = math.inf,
    lower_bound: BatchObjective | None = None,
) -> OptimizeResult:
    """Minimise ``objective`` in the box ``[lower, upper]`` with the genetic algorithm.

    Args:
        objective: Batch objective, ``(B, n) -> (B,)``.
        lower: Lower bounds, shape ``(n,)``.
        upper: Upper bounds.
        x0: A start point ``(n,)`` or several ``(k, n)``, put into the initial population.
        seed: Seed or generator; the same seed gives the same result bit for bit.
        options: :class:`GAOptions` or a mapping of its fields.
        deadline: Optional wall-clock limit.
        spread: If given, search locally: the initial population is Gaussian around ``x0``
            with this standard deviation (fraction of the range), and so is the mutation.
        offset: Values at or above it carry that constant; the stall rule leaves it out
            (see :class:`~ipoa.optimizers.base.StallDetector`).
        lower_bound: Accepted for the shared signature and not used: selection ranks every
            candidate of a generation, so each needs its value.
    """
    opts = parse_options(GAOptions, options, "ga")
    lower, upper, x0 = check_bounds(lower, upper, x0)
    rng = make_rng(seed)
    n = lower.shape[0]
    span = upper - lower
    P, E = opts.population_size, opts.elites
    if spread is None:
        population = lower + rng.random((P, n)) * span
        mutation_scale = opts.mutation_scale
    else:
        population = np.clip(x0[0] + rng.standard_normal((P, n)) * (spread * span), lower, upper)
        mutation_scale = min(opts.mutation_scale, spread)
    population[: min(len(x0), P)] = x0[:P]
    scores = np.asarray(objective(population), dtype=float)
    evaluations = P
    best_x, best_f = population[int(np.argmin(scores))].copy(), float(scores.min())
    best, mean, evals = [best_f], [float(scores.mean())], [evaluations]
    stall = StallDetector(opts.stall_generations, opts.function_tolerance, offset)
    n_children = P - E
    n_cross = int(round(opts.crossover_fraction * n_children))
    n_mutants = n_children - n_cross
    stop_reason = "max_generations"
    for generation in range(1, opts.max_generations + 1):
        reason = stall.stop_reason(best, deadline)
        if reason is not None:
            stop_reason = reason
            break
        order = np.argsort(scores, kind="stable")
        elites, elite_scores = population[order[:E]], scores[order[:E]]
        parents = _select_stochastic_uniform(scores, 2 * n_cross + n_mutants, rng)
        first, second = population[parents[:n_cross]], population[parents[n_cross : 2 * n_cross]]
        mask = rng.random((n_cross, n)) < 0.5
        crossed = np.where(mask, first, second)
        sigma = mutation_scale * (1.0 - opts.mutation_shrink * (generation - 1) / opts.max_generations) * span
        mutants = population[parents[2 * n_cross :]] + rng.standard_normal((n_mutants, n)) * sigma
        children = np.clip(np.concatenate([crossed, mutants]), lower, upper)
        child_scores = np.asarray(objective(children), dtype=float)
        evaluations += n_children
        population = np.concatenate([elites, children])
        scores = np.concatenate([elite_scores, child_scores])
        k = int(np.argmin(scores))
        if scores[k] < best_f:
            best_f, best_x = float(scores[k]), population[k].copy()
        best.append(best_f)
        mean.append(float(scores.mean()))
        evals.append(evaluations)
    best_x.setflags(write=False)
    return OptimizeResult(best_x, best_f, evaluations, History.from_lists(best, mean, evals), stop_reason)
