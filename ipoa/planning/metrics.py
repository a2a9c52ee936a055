"""Measuring a motion: joint variation, end-effector path length, clearances, limits.

The fitness measures a motion at the paper's 25 interpolation points per leg; the numbers a
user reads off a plan (and the result file's ``metrics``) are measured here on a fine time
grid instead, so they describe the motion the robot will execute.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from ..collision.clearance import ClearanceModel
from .fitness import kernels_wanted
from .problem import Problem
from .trajectory import Trajectory

__all__ = ["MotionMetrics", "measure_motion", "DEFAULT_MEASURE_DT", "PLAN_MEASURE_DT"]

DEFAULT_MEASURE_DT = 1e-3
"""[s] Default grid of :func:`measure_motion`, and the grid ``ipoa verify`` checks a result
on (independently of the certificate)."""
PLAN_MEASURE_DT = 2.5e-3
"""[s] Grid a plan's metrics are measured on (plus the certificate's samples): coarser than
:data:`DEFAULT_MEASURE_DT`, as it is paid on every plan; the certificate, not this grid, is
what proves clearance."""
"""Time step [s] of the grid motions are measured on."""


@dataclass(frozen=True, eq=False)
class MotionMetrics:
    """What a motion does, measured on a fine time grid.

    Attributes:
        joint_variation: ``sum_j sum_k |dq_j|`` over the grid [rad] (unweighted, as the
            result file defines it).
        ee_path_length: Length of the end-effector path [m].
        min_clearance: Smallest clearance of any pair over the grid [m], obstacles out of
            the arm's reach included (+inf if the scene has nothing to collide with).
        pair_clearances: Smallest clearance of each tracked pair [m], keyed
            ``"<body>-<other>"`` in the order of ``problem.clearance_model.pairs``.
        duration: Duration of the motion [s].
        within_joint_limits: Whether every grid sample lies within the joint limits.
        dt: The grid's time step [s].
    """

    joint_variation: float
    ee_path_length: float
    min_clearance: float
    pair_clearances: Mapping[str, float]
    duration: float
    within_joint_limits: bool
    dt: float

    @property
    def collision_free(self) -> bool:
        """Whether no pair's clearance is negative on the grid."""
        return bool(self.min_clearance >= 0)


_PINNED_BELOW = 0.01  # [m] floor clearance of a capsule, at both ends of a motion, that _pinned_capsules picks


def _pinned_capsules(problem: Problem, ends: np.ndarray) -> tuple[int, ...]:
    """The capsules of the exact level's floor pairs whose capsule clearance is under
    ``_PINNED_BELOW`` at both configurations ``ends (2, dof)`` (a choice of speed alone:
    :func:`measure_motion`'s numbers are the same with any).
    """
    from .compiled import body_points, segment_clearances  # imports numba, so only here

    model, floor = problem.clearance_model, problem.exact_model.covered_floor_pairs
    if not floor.any():
        return ()
    near = floor & (segment_clearances(model, body_points(problem.arm, ends)[0]) < _PINNED_BELOW).all(axis=0)
    return tuple(sorted(set(model.pair_capsules[near, 0].tolist())))


def measure_motion(problem: Problem, trajectory: Trajectory, dt: float = DEFAULT_MEASURE_DT, kernels: bool | None = None) -> MotionMetrics:
    """Measure ``trajectory`` for ``problem`` on a grid of step ``dt`` [s] (the leg ends
    and the paper's interpolation points are added to the grid), on the compiled kernels
    if ``kernels`` (default: :func:`~ipoa.planning.fitness.kernels_wanted`), else with
    numpy: the same numbers to rounding.
    """
    model = problem.clearance_model
    exact = problem.exact_model
    if kernels_wanted(problem) if kernels is None else kernels:
        from .compiled import body_points, motion_candidates, motion_samples  # imports numba, so only here

        q_all, n_grid = motion_samples(trajectory, dt, problem.samples_per_leg)
        # A capsule near the floor at both ends of the motion (the UR5's upper arm on the benchmark's moves)
        # has its exact level computed at nearly every sample: its frames come with the body
        # points, in one chain walk, and those distances walk the chain no more.
        pinned = _pinned_capsules(problem, q_all[[0, n_grid - 1]]) if exact is not None else ()
        walked = exact.body_points_and_frames(q_all, pinned) if pinned else None
        segments, tips, frames = walked if walked is not None else (*body_points(problem.arm, q_all), None)
        # Each pair's minimum, with the link geometry where refine_minimum (below) puts
        # it, from the clearances that can matter alone.
        if exact is not None:
            pair = exact.pair_minima(q_all, None, scan=lambda *arguments: motion_candidates(model, segments, *arguments), frames=frames)
        else:
            P = model.n_pairs
            pair = motion_candidates(model, segments, np.zeros(P, dtype=bool), np.zeros(P), 0.0, 0.0)[3]
    else:
        _, q = trajectory.sample(dt)
        n_grid = len(q)
        q_all = np.concatenate([q, trajectory.leg_samples(problem.samples_per_leg).reshape(-1, problem.dof)])
        segments, tips = problem.arm.compute_body_points(q_all)
        clearance = model.compute(segments)
        if exact is not None:  # the link geometry itself where the capsules overlap (collision.exact)
            clearance = exact.refine_minimum(q_all, clearance)
        # Each pair's minimum over the samples, along contiguous rows (numpy is slow reducing
        # the first axis of a narrow array); a minimum is exact in any order.
        pair = np.ascontiguousarray(clearance.T).min(axis=1) if clearance.shape[-1] else np.empty(0)
    q, tip = q_all[:n_grid], tips[:n_grid]
    overall = float(pair.min()) if pair.size else float("inf")
    # Obstacles out of reach are not tracked; measure those whose bound could still be lowest.
    near = [o for o, (_, bound) in zip(model.unreachable_obstacles, model.unreachable) if bound < overall]
    if near:
        far = ClearanceModel(problem.arm, near, model.margin, cull_unreachable=False)
        overall = min(overall, float(far.compute(segments)[..., : far.n_obstacle_pairs].min()))
    arm = problem.arm
    by_joint = np.ascontiguousarray(q_all.T)
    within = bool((by_joint.min(axis=1) >= arm.lower - 1e-9).all() and (by_joint.max(axis=1) <= arm.upper + 1e-9).all()) if len(q_all) else True
    square = (tip[1:] - tip[:-1]) ** 2
    return MotionMetrics(
        joint_variation=float(np.abs(q[1:] - q[:-1]).sum()),
        # np.linalg.norm(step, axis=1): numpy sums three numbers in order (and slowly, row by row)
        ee_path_length=float(np.sqrt((square[:, 0] + square[:, 1]) + square[:, 2]).sum()),
        min_clearance=overall,
        pair_clearances=MappingProxyType({str(p): float(c) for p, c in zip(problem.clearance_model.pairs, pair)}),
        duration=trajectory.duration,
        within_joint_limits=within,
        dt=dt,
    )
