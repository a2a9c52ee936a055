"""Optimiser back-ends behind one signature (see :class:`~ipoa.optimizers.base.Optimizer`).

One registry, :data:`OPTIMIZERS`: each name maps to its :class:`Backend`, the function and
its options class. ``get_optimizer(name)`` returns the function and
``parse_optimizer_options(name, options)`` its checked options; an unknown name raises an
error that lists the known ones.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..errors import UnknownNameError
from .base import BatchObjective, Deadline, History, Optimizer, OptimizeResult, parse_options
from .cmaes import CMAESOptions, minimize_cmaes
from .ga import GAOptions, minimize_ga
from .lean_cmaes import minimize_lean_cmaes

__all__ = [
    "OPTIMIZERS",
    "Backend",
    "get_backend",
    "get_optimizer",
    "parse_optimizer_options",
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


@dataclass(frozen=True)
class Backend:
    """An optimiser back-end.

    Attributes:
        minimize: The optimiser function.
        options: Its options class (a frozen dataclass with defaults).
    """

    minimize: Optimizer
    options: type


OPTIMIZERS: dict[str, Backend] = {
    "ga": Backend(minimize_ga, GAOptions),
    "cmaes": Backend(minimize_lean_cmaes, CMAESOptions),
    "pycma": Backend(minimize_cmaes, CMAESOptions),
}
"""The back-ends: the paper's GA; ``"cmaes"``, ipoa's own vectorised CMA-ES (the default);
``"pycma"``, the same algorithm through the ``cma`` package's ask/tell (the reference the
benchmark compares against; ``cma`` is imported on first use)."""


def optimizer_names() -> tuple[str, ...]:
    """Names of the available optimisers."""
    return tuple(OPTIMIZERS)


def get_backend(name: str) -> Backend:
    """The back-end called ``name``.

    Raises:
        UnknownNameError: No back-end has that name (the message lists them).
    """
    try:
        return OPTIMIZERS[name]
    except (KeyError, TypeError):
        raise UnknownNameError("optimizer", name, optimizer_names(), "optimizer") from None


def get_optimizer(name: str) -> Optimizer:
    """The optimiser function called ``name`` (see :func:`get_backend`)."""
    return get_backend(name).minimize


def parse_optimizer_options(name: str, options: Mapping[str, Any] | Any | None) -> Any:
    """The options of optimiser ``name``, checked (see :func:`~ipoa.optimizers.base.parse_options`)."""
    return parse_options(get_backend(name).options, options, name)
