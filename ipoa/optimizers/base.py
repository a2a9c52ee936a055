"""What every optimiser takes and returns.

An optimiser minimises a *batch* objective ``f(X) -> values`` with ``X`` of shape
``(B, n)`` inside box bounds, from a start point, under a seed, and returns an
:class:`OptimizeResult` with the per-generation history (best and mean fitness, the
paper's Figures 4 and 8).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol, TypeVar

import numpy as np

from ..errors import InvalidInputError, UnknownNameError

__all__ = ["BatchObjective", "History", "OptimizeResult", "Optimizer", "best_of", "parse_options", "Deadline", "StallDetector"]

BatchObjective = Callable[[np.ndarray], np.ndarray]
"""``f(X) -> values``: ``X`` of shape ``(B, n)``, values of shape ``(B,)``."""

_SCREEN_CHUNK = 8  # candidates best_of evaluates per call of the objective


@dataclass(frozen=True, eq=False)
class History:
    """Fitness per generation.

    Attributes:
        best: Best fitness found so far, after each generation (never increases).
        mean: Mean fitness of each generation's population; NaN for start points that
            were screened by lower bounds (:func:`best_of`: only the best of them is
            known).
        evaluations: Objective evaluations so far, after each generation.
    """

    best: np.ndarray
    mean: np.ndarray
    evaluations: np.ndarray

    @classmethod
    def from_lists(cls, best: list[float], mean: list[float], evaluations: list[int]) -> History:
        """Freeze lists collected during a run."""
        arrays = [np.array(best, dtype=float), np.array(mean, dtype=float), np.array(evaluations, dtype=int)]
        for a in arrays:
            a.setflags(write=False)
        return cls(*arrays)

    @property
    def generations(self) -> int:
        """Number of generations recorded."""
        return int(self.best.shape[0])


@dataclass(frozen=True, eq=False)
class OptimizeResult:
    """Outcome of one optimiser run.

    Attributes:
        x: Best point found, shape ``(n,)``.
        fun: Objective value at ``x``.
        evaluations: Objective evaluations used.
        history: Per-generation best and mean.
        stop_reason: Why the run ended (``"stall"``, ``"max_generations"``, ``"time_limit"``,
            ``"converged"``).
    """

    x: np.ndarray
    fun: float
    evaluations: int
    history: History
    stop_reason: str


class Optimizer(Protocol):
    """The signature shared by every optimiser back-end."""

    def __call__(
        self,
        objective: BatchObjective,
        lower: np.ndarray,
        upper: np.ndarray,
        x0: np.ndarray,
        seed: int | np.random.Generator,
        options: Mapping[str, Any] | None = None,
        deadline: Deadline | None = None,
        spread: float | None = None,
        offset: float = math.inf,
        lower_bound: BatchObjective | None = None,
    ) -> OptimizeResult:
        """Minimise ``objective`` in ``[lower, upper]``.

        ``x0`` is one start point ``(n,)`` or several ``(k, n)`` (all of them are tried).
        ``spread`` (a fraction of each variable's range) asks for a local search around
        the first start point instead of a global one: the initial population (GA) or step
        size (CMA-ES) is that wide. The planner uses it to refine a solution. ``offset``:
        values at or above it carry that constant, which the stall rule leaves out (see
        :class:`StallDetector`); the planner passes the fitness's collision offset.
        ``lower_bound``, if given, is a cheaper batch function at or below ``objective``
        everywhere: a back-end may use it to skip candidates that cannot be the best of a
        batch (:func:`best_of`), with the same result.
        """


T = TypeVar("T")


@functools.cache
def _defaults(cls: type[T]) -> T:
    """``cls()``, made and checked once: an options class is a frozen dataclass, so one
    instance serves every call that gives no options.
    """
    return cls()


def parse_options(cls: type[T], options: Mapping[str, Any] | None, optimizer: str) -> T:
    """Build the options dataclass ``cls`` from a mapping, naming unknown or bad keys.

    Raises:
        UnknownNameError: A key that ``cls`` does not have (the known ones are listed).
        InvalidInputError: A value of the wrong type.
    """
    if options is None:
        return _defaults(cls)
    if isinstance(options, cls):
        return options
    if not isinstance(options, Mapping):
        raise InvalidInputError("options", options, "must be an object of optimiser settings")
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    kwargs = {}
    for key, value in options.items():
        if key not in fields:
            raise UnknownNameError(f"options.{key}", key, sorted(fields), f"option of {optimizer!r}")
        default = getattr(cls(), key)
        if isinstance(default, bool):
            if not isinstance(value, bool):
                raise InvalidInputError(f"options.{key}", value, "must be true or false")
        elif isinstance(default, int) or (default is None and key.endswith(("size", "count", "generations"))):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise InvalidInputError(f"options.{key}", value, "must be an integer")
        elif isinstance(default, float):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise InvalidInputError(f"options.{key}", value, "must be a finite number")
            value = float(value)
        kwargs[key] = value
    return cls(**kwargs)


def best_of(objective: BatchObjective, lower_bound: BatchObjective, X: np.ndarray) -> tuple[int, float]:
    """``(k, objective(X)[k])`` with ``k = argmin(objective(X))`` (the first of equal values),
    evaluating only the candidates that can be it.

    ``lower_bound(X)`` is computed for all of ``X``; then ``objective`` for the candidates
    in increasing order of their bound, a few per call, until the next bound is above the
    best value found. The answer is the same as from evaluating all of ``X`` provided the
    bound is at or below the objective for every row, that the objective of a row does
    not depend on the others in its batch, and that no value is NaN.

    Args:
        objective: Batch objective, ``(B, n) -> (B,)``.
        lower_bound: Batch lower bound of ``objective``, ``(B, n) -> (B,)``.
        X: Candidates, shape ``(B, n)`` with ``B >= 1``.
    """
    bounds = np.asarray(lower_bound(X), dtype=float)
    order = np.argsort(bounds, kind="stable")
    best_index, best_value = -1, math.inf
    start = 0
    while start < len(order) and (best_index < 0 or bounds[order[start]] <= best_value):
        rows = order[start : start + _SCREEN_CHUNK]
        if best_index >= 0:
            rows = rows[bounds[rows] <= best_value]  # a prefix: the bounds increase along ``order``
        values = np.asarray(objective(X[rows]), dtype=float)
        for row, value in zip(rows.tolist(), values.tolist()):
            if best_index < 0 or value < best_value or (value == best_value and row < best_index):
                best_index, best_value = row, value
        start += _SCREEN_CHUNK
    return best_index, best_value


class Deadline:
    """A wall-clock limit: ``expired()`` turns true ``seconds`` after construction."""

    def __init__(self, seconds: float | None) -> None:
        self.seconds = seconds
        self._end = None if seconds is None else time.perf_counter() + seconds

    def expired(self) -> bool:
        """Whether the time is up."""
        return self._end is not None and time.perf_counter() >= self._end


class StallDetector:
    """MATLAB ``ga``'s stall rule: stop when the best value improved by less than
    ``tolerance * max(1, |best|)`` over the last ``generations`` generations.

    A best value at or above ``offset`` is taken to carry that constant (a feasibility
    offset, such as the fitness's collision offset), which is left out of ``|best|``: an
    offset of 170 would otherwise make a run among colliding candidates stop after
    improving by less than 0.17 per window, long before it is done. This assumes that
    values without the offset stay below it, as the fitness's default offset (a bound on
    ``J + w_L L``) ensures; a smaller ``Problem.collision_offset`` only tightens the rule.
    """

    def __init__(self, generations: int, tolerance: float, offset: float = math.inf) -> None:
        self.generations = generations
        self.tolerance = tolerance
        self.offset = offset

    def stalled(self, best: list[float]) -> bool:
        """Whether the run of best values has stalled."""
        g = self.generations
        if len(best) <= g:
            return False
        old, new = best[-g - 1], best[-1]
        scale = new - self.offset if new >= self.offset else new
        return old - new <= self.tolerance * max(1.0, abs(scale))

    def stop_reason(self, best: list[float], deadline: Deadline | None) -> str | None:
        """Why a run should stop before its next generation (``"stall"``, then
        ``"time_limit"``), or None to go on.
        """
        if self.stalled(best):
            return "stall"
        if deadline is not None and deadline.expired():
            return "time_limit"
        return None


def check_bounds(lower: np.ndarray, upper: np.ndarray, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validate and return float copies of the bounds and the start points (clipped).

    ``x0`` is one start point ``(n,)`` or several ``(k, n)``; it is returned as ``(k, n)``.
    """
    lower = np.array(lower, dtype=float)
    upper = np.array(upper, dtype=float)
    x0 = np.array(x0, dtype=float)
    if x0.ndim == 1:
        x0 = x0[None]
    if lower.ndim != 1 or lower.shape != upper.shape or x0.ndim != 2 or x0.shape[1:] != lower.shape or len(x0) == 0:
        raise InvalidInputError("x0", x0.shape, f"bounds must have shape {lower.shape} and start points ({lower.shape[0]},) or (k, {lower.shape[0]})")
    if not (lower < upper).all():
        raise InvalidInputError("bounds", (lower, upper), "every lower bound must be below its upper bound")
    return lower, upper, x0.clip(lower, upper)
