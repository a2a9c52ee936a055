"""Optimiser back-ends behind one signature (see :class:`~ipoa.optimizers.base.Optimizer`).

``get_optimizer(name)`` returns the function; an unknown name raises an error that lists
the known ones.
"""

from __future__ import annotations

from .base import BatchObjective, Deadline, History, OptimizeResult, Optimizer
from .cmaes import CMAESOptions, minimize_cmaes
from .ga import GAOptions, minimize_ga
from .lean_cmaes import minimize_lean_cmaes
from ..errors import UnknownNameError

__all__ = [
    "OPTIMIZERS",
    "get_optimizer",
    "optimizer_names",
    "BatchObjective",
    "Deadline",
    "History",
    "OptimizeResult",
    "Optimizer",
    "GAOptions",
    "CMAESOptions",
    "minimize_ga",
    "minimize_cmaes",
    "minimize_lean_cmaes",
]

OPTIMIZERS: dict[str, Optimizer] = {"ga": minimize_ga, "cmaes": minimize_cmaes, "lean-cmaes": minimize_lean_cmaes}


def optimizer_names() -> tuple[str, ...]:
    """Names of the available optimisers."""
    return tuple(OPTIMIZERS)


def get_optimizer(name: str) -> Optimizer:
    """The optimiser called ``name`` (``"ga"``, ``"cmaes"`` or ``"lean-cmaes"``)."""
    try:
        return OPTIMIZERS[name]
    except (KeyError, TypeError):
        raise UnknownNameError("optimizer", name, optimizer_names(), "optimizer") from None
