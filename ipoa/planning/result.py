"""The result of planning: a frozen :class:`Plan` that carries its own diagnostics."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from ..errors import InvalidInputError
from ..optimizers import History
from .certificate import Certificate
from .problem import Problem
from .trajectory import KinematicPeaks, Trajectory

__all__ = ["Plan", "PlanMetrics", "RESULT_FORMAT"]

RESULT_FORMAT = 1
"""Version of the result file format (``docs/scene-format.md``)."""


@dataclass(frozen=True, eq=False)
class PlanMetrics:
    """Numbers that describe a plan.

    Attributes:
        fitness: The paper's fitness of the intermediate points: clearances checked at the
            ``samples_per_leg`` interpolation points per leg only (no between-sample
            estimate), no safety margin; for a certified plan it is ``J + w_L L``.
        joint_variation: ``sum_j sum_t |dq_j|`` over the executed motion [rad] (2.5 ms grid).
        ee_path_length: End-effector path length of the executed motion [m] (2.5 ms grid).
        min_clearance: Smallest clearance of any pair over the motion [m] (negative when
            bodies intersect), measured on a 2.5 ms grid and at the certificate's sample
            times (densest where clearance is smallest, so within its 1 mm tolerance of
            the true minimum); obstacles out of the arm's reach, which the planner does
            not track, count too (+inf when the scene has nothing to collide with).
        pair_clearances: Smallest clearance of each tracked pair (rod/obstacle, rod/floor,
            rod/rod) over the 2.5 ms grid [m], keyed ``"<body>-<other>"``; obstacles out
            of reach are not among them (so ``min_clearance`` may be below all of these).
        duration_s: Duration of the motion [s].
        plan_time_s: Wall time of the planning call [s]. A successful plan's call does not
            measure its motion (that happens on the first read of :attr:`Plan.metrics`); a
            failed plan's does, for its message.
        evaluations: Fitness evaluations used (a start point screened by its lower bound
            counts as one).
        generations: Optimiser generations used.
    """

    fitness: float
    joint_variation: float
    ee_path_length: float
    min_clearance: float
    pair_clearances: Mapping[str, float]
    duration_s: float
    plan_time_s: float
    evaluations: int
    generations: int


@dataclass(frozen=True, eq=False)
class Plan:
    """A planned motion, or the best attempt when none was found.

    Attributes:
        success: True only when the certificate proves the whole motion collision-free and
            within the joint and kinematic limits.
        message: What happened, in one sentence.
        problem: The problem that was solved.
        trajectory: The motion (start -> intermediate points -> goal).
        certificate: The continuous-time proof (or the failed attempt at one).
        history: Best and mean fitness per generation of the main optimisation run.
        optimizer: Name of the optimiser used.
        seed: The seed used (None when a ``numpy.random.Generator`` was passed).
        refinements: Re-optimisation rounds with a safety margin that certification needed.

    Plans are made by :func:`~ipoa.planning.planner.plan`, which gives each the function
    that measures its motion (``_measure``, called on the first read of :attr:`metrics`).
    """

    success: bool
    message: str
    problem: Problem
    trajectory: Trajectory
    certificate: Certificate
    history: History
    optimizer: str
    seed: int | None
    refinements: int = 0
    _measure: Callable[[], PlanMetrics] | None = field(default=None, repr=False, compare=False)

    @cached_property
    def metrics(self) -> PlanMetrics:
        """Fitness, joint variation, path length, clearances, times, counts: the motion is
        measured on a 2.5 ms grid on the first read (a few milliseconds for a URDF arm), not
        by the planning call, which a caller that needs only the motion does not wait for.
        """
        if self._measure is None:
            raise InvalidInputError("Plan._measure", None, "is needed to measure the motion: plans are made by ipoa.plan")
        return self._measure()

    @property
    def intermediate_points(self) -> np.ndarray:
        """The intermediate points, shape ``(n, dof)`` [rad]."""
        return self.trajectory.intermediate_points

    @property
    def peaks(self) -> KinematicPeaks:
        """Peak |velocity|, |acceleration|, |jerk| per joint over the motion (closed form),
        with whether they stay within ``problem.arm.limits``.
        """
        return self.trajectory.peaks()

    @property
    def min_clearance(self) -> float:
        """Smallest clearance over the motion [m] (see :class:`PlanMetrics`)."""
        return self.metrics.min_clearance

    def to_result(self, dt: float = 0.01) -> dict[str, Any]:
        """The result file (``docs/scene-format.md``), with the motion sampled every ``dt`` [s]."""
        t, q = self.trajectory.sample(dt)
        m = self.metrics

        def finite(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        return {
            "format": RESULT_FORMAT,
            "success": bool(self.success),
            "message": self.message,
            "intermediate_points": self.intermediate_points.tolist(),
            "trajectory": {"t": t.tolist(), "q": q.tolist()},
            "metrics": {
                "fitness": finite(m.fitness),
                "joint_variation": m.joint_variation,
                "ee_path_length": m.ee_path_length,
                "min_clearance": finite(m.min_clearance),
                "plan_time_s": m.plan_time_s,
                "evaluations": m.evaluations,
            },
            "certificate": self.certificate.to_data(),
            "kinematics": self._kinematics_data(),
        }

    def _kinematics_data(self) -> dict[str, Any]:
        """Optional result entry: the motion's duration and peaks beside the limits."""
        peaks, limits = self.peaks, self.problem.arm.limits
        return {
            "style": self.trajectory.style,
            "duration_s": self.trajectory.duration,
            "peak_velocity": peaks.velocity.tolist(),
            "velocity_limit": limits.velocity.tolist(),
            "peak_acceleration": peaks.acceleration.tolist(),
            "acceleration_limit": limits.acceleration.tolist(),
            "peak_jerk": peaks.jerk.tolist(),
            "jerk_limit": limits.jerk.tolist(),
            "within_limits": peaks.within_limits,
        }
