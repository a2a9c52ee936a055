"""The compiled path of the fitness and of the certificate: packs a :class:`~ipoa.planning.fitness.Fitness`
(its arm's chain, its clearance model, its settings) or a certificate's interval bounder into
the arrays of :mod:`ipoa.kernels.compiled`, once, and calls the kernels.

Without numba, :func:`evaluate_fitness` warns once and returns None, and the fitness takes
its numpy path; the certificate takes its own unless
:func:`~ipoa.planning.fitness.kernels_wanted`.
"""

from __future__ import annotations

import functools
import time
import warnings
import weakref
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..collision.exact import EXACT_SLACK
from ..errors import InvalidInputError
from ..kernels.compiled import (
    BOX,
    CYLINDER,
    HAVE_NUMBA,
    SPHERE,
    apply_exact_bounds,
    compute_body_points,
    compute_generation,
    compute_interval_bounds,
    compute_motion_candidates,
    compute_positions,
    compute_segment_clearances,
)
from .trajectory import compute_blend, sample_fractions

__all__ = [
    "KernelData",
    "MISSING_NUMBA",
    "body_points",
    "bound_intervals",
    "evaluate_fitness",
    "evaluate_waypoints",
    "exact_bounds",
    "exact_terms",
    "motion_candidates",
    "motion_samples",
    "segment_clearances",
]


MISSING_NUMBA = "numba is not installed: the fitness runs on its numpy path and the planner runs slower (pip install numba)"
"""The warning :func:`evaluate_fitness` gives, once per process, when numba is missing."""


_warned = False

_chains: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # Arm -> its packed chain
_limits: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # Arm -> its packed kinematic limits
_scenes: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # ClearanceModel -> its packed scene


def packed_chain(arm: Any) -> tuple:
    """:func:`_pack_chain` of ``arm``, packed once per arm (an Arm is frozen: every fitness,
    certificate and measurement of its plans shares the arrays, which no kernel writes).
    """
    chain = _chains.get(arm)
    if chain is None:
        chain = _chains[arm] = _pack_chain(arm)
    return chain


def packed_limits(arm: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``arm.limits``' velocity, acceleration and jerk limits as the kernels take them, packed
    once per arm (as :func:`packed_chain`).
    """
    limits = _limits.get(arm)
    if limits is None:
        kinematic = arm.limits
        limits = _limits[arm] = (_f64(kinematic.velocity, -1), _f64(kinematic.acceleration, -1), _f64(kinematic.jerk, -1))
    return limits


@functools.lru_cache(maxsize=64)
def _packed_fractions(samples_per_leg: int, collision_density: int) -> tuple[np.ndarray, np.ndarray]:
    """A fitness's leg fractions (``Fitness.taus``, which these two counts define) and their
    quintic blend, packed once per pair of counts.
    """
    taus = sample_fractions(samples_per_leg, collision_density)
    return _f64(taus, -1), _f64(compute_blend(taus), -1)


def packed_scene(model: Any) -> tuple:
    """:func:`_pack_scene` of a ClearanceModel, packed once per model (as :func:`packed_chain`)."""
    scene = _scenes.get(model)
    if scene is None:
        scene = _scenes[model] = _pack_scene(model)
    return scene


@dataclass(frozen=True, eq=False)
class KernelData:
    """What :func:`compute_generation` needs of a fitness besides the waypoints, packed once
    (contiguous float64 / int64 arrays, so numba compiles a single signature).

    Attributes:
        arguments: The arguments after ``waypoints``, in order.
    """

    arguments: tuple

    @classmethod
    def from_fitness(cls, fitness: Any) -> KernelData:
        """Pack an :class:`ipoa.Fitness` (its problem's arm, clearance model and settings)."""
        problem = fitness.problem
        chain, scene = packed_chain(problem.arm), packed_scene(problem.clearance_model)
        arguments = (
            problem.style == "through",
            *_packed_fractions(fitness.samples_per_leg, fitness.collision_density),
            *packed_limits(problem.arm),
            *chain,
            *scene,
            _f64(problem.joint_weights, -1),
            float(problem.path_weight),
            float(problem.collision_weight),
            float(fitness.collision_offset),
            float(fitness.safety_margin),
            int(fitness.collision_density),
            bool(fitness.between_samples),
            *_pack_exact(problem.exact_model),
        )
        return cls(arguments)


def _pack_exact(exact: Any) -> tuple[np.ndarray, np.ndarray]:
    """An ExactModel's per-pair looseness [m] and coverage, or two empty arrays without one
    (then no candidate is marked as one the exact level would change).
    """
    if exact is None:
        return np.zeros(0), np.zeros(0, dtype=np.bool_)
    return _f64(exact.pair_looseness, -1), np.array(exact.covered_pairs, dtype=np.bool_, order="C").reshape(-1)


def _f64(x: Any, shape: Any) -> np.ndarray:
    """A fresh, writable, C-contiguous float64 copy: a read-only or Fortran-ordered array
    (the arm's frozen limits, a transpose) is another numba type, and would compile a second
    signature.
    """
    return np.array(x, dtype=np.float64, order="C").reshape(shape)


def _i64(x: Any, shape: Any) -> np.ndarray:
    """As :func:`_f64`, int64."""
    return np.array(x, dtype=np.int64, order="C").reshape(shape)


def _pack_chain(arm: Any) -> tuple:
    """The folded placements and point slots of ``arm.kinematics`` (a ChainKinematics):
    ``(fk_rotation, fk_translation, fk_prismatic, slot_start, slot_local, point_slot)``
    (:meth:`~ipoa.model.kinematics.ChainKinematics.packed`).
    """
    return arm.kinematics.packed()


def _pack_scene(model: Any) -> tuple:
    """A ClearanceModel's capsules, obstacles, floor and self pairs: ``(radii, scene_margin,
    kinds, centers, rotations, sizes, bounding, floor_capsules, floor_height, self_pairs)``.
    """
    codes = {"sphere": SPHERE, "box": BOX, "cylinder": CYLINDER}
    kinds = [codes[kind] for kind in model._kinds]
    sizes, rotations = model._sizes, model._rotations  # radius; half sizes; radius and half length
    return (
        _f64(model.radii, -1),
        float(model.margin),
        _i64(kinds, -1),
        _f64(model._centers, (-1, 3)),
        _f64(rotations, (-1, 3, 3)),
        _f64(sizes, (-1, 3)),
        _f64(model._bounding, -1),
        _i64(model._floor_capsules, -1),
        float(model.floor.height) if model.floor is not None else 0.0,
        _i64(model._self_pairs, (-1, 2)),
    )


def segment_clearances(model: Any, segments: np.ndarray) -> np.ndarray:
    """``ClearanceModel.compute(segments)`` (exact, nothing culled) on the compiled path.

    Args:
        model: A :class:`~ipoa.collision.clearance.ClearanceModel` (packed once, see
            :func:`packed_scene`).
        segments: Capsule axes, shape ``(..., n_capsules, 2, 3)`` [m].

    Returns:
        Shape ``(..., n_pairs)`` [m].
    """
    scene = packed_scene(model)
    segments = np.asarray(segments, dtype=float)
    batch, C = segments.shape[:-3], segments.shape[-3]
    # Copied only when not C-ordered or read-only (another numba signature): body_points' are neither.
    clear = compute_segment_clearances(np.require(segments, np.float64, ("C", "W")).reshape(-1, C, 6), *scene)
    return clear.reshape(*batch, clear.shape[-1])


def motion_candidates(model: Any, segments: np.ndarray, covered: np.ndarray, looseness: np.ndarray, band: float, floor: float) -> tuple:
    """``ExactModel``'s candidates of a motion's capsule clearances (``ipoa.kernels.convex.
    compute_candidates`` of ``segment_clearances(model, segments)``, the same numbers)
    without computing the costly clearances that cannot change them
    (:func:`~ipoa.kernels.compiled.compute_motion_candidates`).

    Args:
        model: A :class:`~ipoa.collision.clearance.ClearanceModel` (packed once).
        segments: Capsule axes of the motion's configurations, in order, ``(N, n_capsules, 2, 3)`` [m].
        covered: Pairs with an exact level ``(P,)`` (bool; all False: no candidates, and
            ``rest`` is each pair's minimum).
        looseness: Per pair [m] (0 for pairs not covered).
        band: Added to the smallest clearance plus looseness [m].
        floor: The smallest bound [m].

    Returns:
        ``(bound, index, capsule, rest)``: the bound [m], the candidates' flat indices
        ``n * P + p`` (ascending) and capsule clearances [m], and each pair's minimum over
        its other elements ``(P,)`` [m].
    """
    segments = np.asarray(segments, dtype=float)
    C = segments.shape[-3]
    seg = np.require(segments, np.float64, ("C", "W")).reshape(-1, C, 6)
    return compute_motion_candidates(seg, *packed_scene(model), covered, looseness, float(band), float(floor))


def body_points(arm: Any, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``arm.compute_body_points(q)`` on the compiled path (the same bits: the kernel walks the
    chain in the numpy code's order of operations, with the same sines and cosines).

    Args:
        arm: An :class:`~ipoa.model.arm.Arm` (its chain packed once, see :func:`packed_chain`).
        q: Joint values, shape ``(N, dof)`` [rad or m].

    Returns:
        ``(segments (N, n_capsules, 2, 3), tip (N, 3))`` [m].
    """
    seg, tip = compute_body_points(_f64(q, (-1, arm.dof)), *packed_chain(arm))
    return seg.reshape(seg.shape[0], seg.shape[1], 2, 3), tip


def motion_samples(trajectory: Any, dt: float, samples_per_leg: int) -> tuple[np.ndarray, int]:
    """``trajectory.sample(dt)``'s positions followed by ``trajectory.leg_samples(samples_per_leg)``'s,
    in one kernel call (the same bits: Horner's rule in the same order), and the length of
    the grid: ``(q (N + L S, dof), N)`` [rad].
    """
    t = trajectory.sample_times(dt)
    starts = trajectory.leg_start_times
    L = trajectory.n_legs
    grid_leg = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, L - 1)
    taus = np.linspace(0.0, 1.0, samples_per_leg)
    leg = np.concatenate([grid_leg, np.repeat(np.arange(L), samples_per_leg)])
    local = np.concatenate([t - starts[grid_leg], (trajectory.durations[:, None] * taus).ravel()])
    q = compute_positions(_f64(trajectory.coefficients, trajectory.coefficients.shape), leg, local)
    q[0] = trajectory.waypoints[0]
    q[len(t) - 1] = trajectory.waypoints[-1]
    return q, len(t)


def evaluate_fitness(fitness: Any, intermediate_points: np.ndarray) -> tuple[np.ndarray, ...] | None:
    """``Fitness.evaluate``'s terms on the compiled path, or None without numba.

    Args:
        fitness: An :class:`ipoa.Fitness`; its packed :class:`KernelData` is kept on it.
        intermediate_points: Shape ``(B, n, dof)`` or ``(n, dof)`` [rad].

    Returns:
        ``(total, joint_variation, path_length, penalty, min_clearance, touched, clearance,
        travel, samples)``: the terms and ``touched`` each ``(B,)``, the clearances, travels
        and collision samples they came from (:func:`~ipoa.kernels.compiled.compute_generation`);
        None when numba is missing and the back-end is ``auto`` (warned once per process).

    Raises:
        InvalidInputError: The back-end is ``compiled`` and numba is missing, or the
            intermediate points are malformed.
    """
    global _warned
    if not HAVE_NUMBA:
        if fitness.backend == "compiled":
            raise InvalidInputError("backend", "compiled", "needs numba, which cannot be imported (pip install numba, or use backend='numpy')")
        if not _warned:
            _warned = True
            warnings.warn(MISSING_NUMBA, RuntimeWarning, stacklevel=3)
        return None
    return evaluate_waypoints(fitness, fitness.compute_waypoints(intermediate_points))


def evaluate_waypoints(fitness: Any, waypoints: np.ndarray) -> tuple[np.ndarray, ...]:
    """:func:`evaluate_fitness` of whole motions, checked by the caller (numba imports, and
    ``waypoints`` are ``Fitness.compute_waypoints``'s or as trusted: shape ``(B, n + 2, dof)``
    [rad], float64), for ``Fitness.evaluate_waypoints``.
    """
    if waypoints.shape[0] == 0:
        empty = np.empty(0)
        return empty, empty, empty, empty, empty, np.zeros(0, dtype=bool), np.empty((0, 0, 0)), np.empty((0, 0, 0)), np.empty((0, 0, 0))
    data = fitness.__dict__.get("_kernel_data")
    if data is None:
        data = KernelData.from_fitness(fitness)
        fitness._kernel_data = data
    return compute_generation(np.ascontiguousarray(waypoints), *data.arguments)


def exact_terms(
    fitness: Any, terms: Any, touched: np.ndarray, clearance: np.ndarray, travel: np.ndarray, samples: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The terms of the candidates the exact level changes, on the compiled path
    (:func:`~ipoa.kernels.exact_terms.compute_exact_terms`): their elements refined on the
    link geometry, their penalty and smallest clearance computed again. One kernel call; where
    it leaves rows to the reference (overlapping cores without a cheap exact depth), Coal
    measures them (:meth:`~ipoa.collision.exact.ExactModel.coal_distances`) and a second
    call finishes their candidates.

    Args:
        fitness: An :class:`ipoa.Fitness` whose problem has a compiled exact level; what the
            kernel needs of it is packed once and kept on it.
        terms: The kernel's :class:`~ipoa.planning.fitness.FitnessTerms`, ``(B,)`` each.
        touched: The candidates to refine ``(B,)``: what :func:`evaluate_fitness` returned
            with the terms, as the next three.
        clearance: Their clearances ``(B, K, P)`` [m].
        travel: Their travels ``(B, K - 1, P)`` [m].
        samples: Their collision samples ``(B, K, dof)`` [rad].

    Returns:
        ``(total, penalty, min_clearance, left)``: the terms with the refined candidates'
        replaced, and ``left (B,)`` the touched candidates not finished (none: the second
        call finishes every one the first leaves). The exact model counts the elements
        computed and the time (:meth:`~ipoa.collision.exact.ExactModel.record`).
    """
    from ..kernels.exact_terms import compute_exact_terms  # the exact level's kernels: only where one is used

    exact = fitness.problem.exact_model
    arguments = fitness.__dict__.get("_exact_arguments")
    if arguments is None:
        problem = fitness.problem
        arguments = (
            float(problem.path_weight),
            float(problem.collision_weight),
            float(fitness.collision_offset),
            float(fitness.safety_margin),
            bool(fitness.between_samples),
            np.array(exact.covered_pairs, dtype=np.bool_, order="C").reshape(-1),
            _f64(exact.pair_margin, -1),
            *exact.kernel_arguments,
        )
        fitness._exact_arguments = arguments
    started = time.perf_counter()
    jv, length = terms.joint_variation, terms.path_length
    total, penalty, min_clearance, left, elements, rows, poses, pairs = compute_exact_terms(
        samples, clearance, travel, touched, jv, length, terms.total, terms.penalty, terms.min_clearance, _NO_DISTANCES, *arguments
    )
    if left.any():
        coal = exact.coal_distances(rows, poses, pairs)
        total, penalty, min_clearance, left, more, _, _, _ = compute_exact_terms(
            samples, clearance, travel, left, jv, length, total, penalty, min_clearance, coal, *arguments
        )
        elements += more
    exact.record(elements, time.perf_counter() - started)
    return total, penalty, min_clearance, left


_NO_DISTANCES = np.zeros(0)  # compute_exact_terms' first call: no rows measured by Coal yet


def bound_intervals(
    bounder: Any, leg: np.ndarray, t0: np.ndarray, t1: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``certificate._Bounder.bound`` on the compiled path, before the exact level: per-interval
    lower bounds and midpoint clearances, both ``(M, n_pairs)`` [m], the midpoint
    configurations ``(M, dof)`` [rad] and joint variations ``(M, bounder.v_depth)`` [rad]
    (``_Bounder._midpoints_and_variation``, the same bits), and the flat indices of the
    elements the exact level is to bound (covered pairs whose bound is below
    ``bounder.exact_below``; :func:`~ipoa.kernels.compiled.compute_interval_bounds`). The
    certificate calls it only when :func:`~ipoa.planning.fitness.kernels_wanted`.

    Args:
        bounder: A ``certificate._Bounder``; its packed arguments are kept on it (the arm's
            and the clearance model's parts are packed once per model).
        leg: The intervals' legs ``(M,)``.
        t0: Their starts, leg-local ``(M,)`` [s].
        t1: Their ends ``(M,)`` [s].
    """
    data = bounder.__dict__.get("_kernel_arguments")
    if data is None:
        model = bounder.model
        data = (
            _f64(bounder.trajectory.coefficients, bounder.trajectory.coefficients.shape),
            _f64(bounder.turning, bounder.turning.shape),
            packed_chain(bounder.problem.arm),
            _packed_levers(bounder),
            packed_scene(model),
            int(bounder.v_depth),
            float(bounder.exact_below),
            np.array(bounder.exact.covered_pairs if bounder.exact is not None else np.zeros(len(model.pairs)), dtype=np.bool_, order="C").reshape(-1),
        )
        bounder._kernel_arguments = data
    coefficients, turning, chain, (lever, depends, pair_capsules), scene, v_depth, exact_below, covered = data
    return compute_interval_bounds(
        coefficients, turning, _i64(leg, -1), _f64(t0, -1), _f64(t1, -1), *chain, lever, depends, pair_capsules, *scene, v_depth, exact_below, covered
    )


def exact_bounds(bounder: Any, lower: np.ndarray, clearance: np.ndarray, elements: np.ndarray, distance: np.ndarray, spin: np.ndarray) -> None:
    """``certificate._Bounder._exact_bound``'s update of ``lower`` and ``clearance`` ``(M, P)``
    [m], in place, for the ``elements`` of :func:`bound_intervals` at exact distances
    ``distance`` [m], their capsules turning by ``spin (M, C)`` [m]
    (:func:`~ipoa.kernels.compiled.apply_exact_bounds`).
    """
    pair_capsules = _packed_levers(bounder)[2]
    apply_exact_bounds(lower, clearance, _i64(elements, -1), _f64(distance, -1), _f64(spin, spin.shape), pair_capsules, EXACT_SLACK)


_levers: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # ClearanceModel -> (lever, depends, pair_capsules)


def _packed_levers(bounder: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A bounder's ``lever`` and ``depends`` (its arm's, ``certificate._arm_levers``) and its
    clearance model's ``pair_capsules``, packed once per clearance model (which holds its arm).
    """
    model = bounder.model
    packed = _levers.get(model)
    if packed is None:
        packed = _levers[model] = (
            _f64(bounder.lever, bounder.lever.shape),
            _f64(bounder.depends, bounder.depends.shape),
            _i64(model.pair_capsules, (-1, 2)),
        )
    return packed
