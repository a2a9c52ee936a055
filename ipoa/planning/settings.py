"""Planning settings: every choice :func:`~ipoa.planning.planner.plan` makes besides the
problem, in one frozen value, checked once.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InvalidInputError, UnknownNameError
from ..optimizers import parse_optimizer_options
from ..validation import check_integer, check_positive, is_number

__all__ = [
    "PlanSettings",
    "check_intermediate_points",
    "check_search_widening",
    "DEFAULT_MAX_INTERMEDIATE_POINTS",
    "MAX_INTERMEDIATE_POINTS",
    "SEARCH_WIDENING",
    "EVALUATIONS",
]

DEFAULT_MAX_INTERMEDIATE_POINTS = 3
"""Cap on the number of intermediate points ``"auto"`` tries."""


MAX_INTERMEDIATE_POINTS = 50
"""Most intermediate points a plan may have (the paper uses 1-3; every point adds a leg and
``dof`` search variables, and 50 already make a search of hundreds of dimensions)."""


SEARCH_WIDENING = 1.0
"""How far beyond the span of its move a joint of an intermediate point may go [rad]."""


_MIN_WIDENING = 1e-3  # [rad] smallest search_widening: a joint that does not move keeps a box to search


def check_intermediate_points(value: Any, field: str = "intermediate_points", minimum: int = 0) -> int | str:
    """``value`` as a number of intermediate points (``minimum`` to
    ``MAX_INTERMEDIATE_POINTS``, or ``"auto"`` for ``intermediate_points``), or a named error.
    """
    if isinstance(value, str) and value == "auto" and field == "intermediate_points":
        return "auto"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or not minimum <= value <= MAX_INTERMEDIATE_POINTS:
        also = ' or "auto"' if field == "intermediate_points" else ""
        raise InvalidInputError(field, value, f"must be an integer from {minimum} to {MAX_INTERMEDIATE_POINTS}{also}")
    return int(value)


def check_search_widening(value: Any) -> float:
    """``value`` as a search widening [rad], or a named error: a real number of at least
    1 mrad (``math.inf``: the whole joint limits).
    """
    if not is_number(value) or not value >= _MIN_WIDENING:
        raise InvalidInputError(
            "search_widening", value, f"must be at least {_MIN_WIDENING} rad (math.inf, or any large number, for the whole joint limits)"
        )
    return float(value)


EVALUATIONS = ("batched", "reference")
"""How the fitness is evaluated: numpy over whole populations, or one sample at a time with
Pinocchio and Coal (for benchmarks and checks)."""


@dataclass(frozen=True, eq=False)
class PlanSettings:
    """How to plan: everything :func:`~ipoa.planning.planner.plan` takes besides the problem.

    Every field is checked once, here, and named in the error; ``options`` is stored as the
    optimiser's options object (:class:`~ipoa.optimizers.CMAESOptions` or
    :class:`~ipoa.optimizers.GAOptions`).

    Attributes:
        intermediate_points: How many intermediate points (0 to
            :data:`MAX_INTERMEDIATE_POINTS`), or ``"auto"`` (see
            :func:`~ipoa.planning.planner.plan`).
        optimizer: A name of :func:`~ipoa.optimizers.optimizer_names`.
        seed: Seed (or generator) of the optimiser; the same seed gives the same plan.
        options: Optimiser settings: a mapping of the options class's fields, an options
            object, or None for the defaults.
        time_limit: Wall-clock budget [s], or None.
        max_intermediate_points: Cap for ``"auto"``.
        max_refinements: Re-optimisation rounds with a raised safety margin when the sampled
            optimum fails certification.
        evaluation: One of :data:`EVALUATIONS`.
        search_widening: How far beyond the span of its move each joint of an intermediate
            point may go [rad] (``math.inf``: the whole joint limits).
    """

    intermediate_points: int | str = "auto"
    optimizer: str = "cmaes"
    seed: int | np.random.Generator = 0
    options: Any = None
    time_limit: float | None = None
    max_intermediate_points: int = DEFAULT_MAX_INTERMEDIATE_POINTS
    max_refinements: int = 3
    evaluation: str = "batched"
    search_widening: float = SEARCH_WIDENING

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "intermediate_points", check_intermediate_points(self.intermediate_points))
        set_(self, "options", parse_optimizer_options(self.optimizer, self.options))  # the name too
        if self.time_limit is not None:
            set_(self, "time_limit", check_positive(self.time_limit, "time_limit", unit="s"))
        set_(self, "max_intermediate_points", check_intermediate_points(self.max_intermediate_points, "max_intermediate_points", 1))
        set_(self, "max_refinements", check_integer(self.max_refinements, "max_refinements", 0))
        set_(self, "search_widening", check_search_widening(self.search_widening))
        if self.evaluation not in EVALUATIONS:
            raise UnknownNameError("evaluation", self.evaluation, EVALUATIONS, "evaluation")
        if not isinstance(self.seed, np.random.Generator):
            check_integer(self.seed, "seed")
