"""The paper's fitness of a set of intermediate points, batched over candidates.

For intermediate points ``IP1..IPn`` the motion start -> IP1 -> ... -> IPn -> goal is sampled
at ``S = samples_per_leg`` interpolation points per leg (both ends included, paper: 25) and

    fitness = sum_j w_j J_j  +  w_L L  +  penalty

with ``J_j = sum_k |q_j(k+1) - q_j(k)|`` the variation of joint ``j`` over the samples [rad]
(paper: joint variations with equal weights), ``L = sum_k |p(k+1) - p(k)|`` the length of the
end-effector polyline [m], and the collision penalty

    penalty = collision_weight * sum max(0, m - c)  +  offset * [min c < m]

The sum and the minimum run over every tracked pair and over two kinds of clearance ``c``:

- ``c_k``, the clearance at sample ``k`` (negative inside an obstacle), as in the paper;
- ``e_k`` between samples ``k`` and ``k+1``, an estimate of the smallest clearance on that
  step: the largest of

  - ``(c_k + c_{k+1} - s_k) / 2``, where ``s_k`` is the largest distance a capsule end point
    travels from one sample to the next (for the floor: its largest change of height; for a
    self-collision pair: the sum of both capsules'). Distance is 1-Lipschitz, so were the
    bodies to move in straight lines this would bound the clearance on the whole step;
  - ``c_k + min(0, c_k - c_{k-1})`` and ``c_{k+1} + min(0, c_{k+1} - c_{k+2})`` (only one
    of them on the motion's first and last step): the lines through the
    neighbouring samples, extended into the step. The clearance of a body moving along a
    straight line at constant speed is convex in time, so these would bound it too. The
    samples are even in time, not in distance (the legs are quintic: consecutive steps
    differ, most near the waypoints), so this is an estimate like the first; a neighbour
    at or above its culling threshold (``Fitness._exact_below``) enters at that threshold,
    which keeps the value the same whether or not that neighbour was computed exactly.
    Without these lines a body passing an obstacle at a few centimetres in fast steps is
    taken for colliding: on the UR5 and Panda peer scenes (seeds 0 and 1) 76 of the 120
    CMA-ES runs the planner made never saw a candidate called free; with them, 21 of 99
    (fewer runs, as more scenes are solved at the first attempt). Of 4,800 candidates
    near the obstacles, the 204 they call free were all clear at 16 times the samples.

  It is not a proof (the certificate is), but it sees what the paper's 25 samples cannot: a
  rod that jumps over an obstacle thinner than its step. ``Fitness(...,
  between_samples=False)`` leaves it out: that is the paper's fitness, which plans report.

``m`` is the fitness's safety margin (0 unless the planner asks for one). The penalty grows
with the depth and the duration of the penetration, so the optimiser is pulled out of
collision; the offset (by default a bound on the largest ``J + w_L L`` possible) makes every
collision-free candidate rank above every colliding one.

With ``collision_density = d > 1`` the clearances are taken at ``d`` times as many samples
(``(S - 1) d + 1`` per leg, a superset of the ``S``), while ``J`` and ``L`` stay those of the
``S`` paper samples. The planner uses this to refine a plan that failed certification.

:meth:`Fitness.evaluate` does all this for a whole population at once, in one call of the
compiled kernels of :mod:`ipoa.kernels.compiled` or with numpy (the two agree to rounding;
``Fitness(..., backend=...)`` chooses; ``"auto"`` takes the kernels, but in a process that
plans once, :func:`one_shot`, only where :func:`kernels_pay_off`);
:meth:`Fitness.evaluate_reference` does the same one sample at a time with Pinocchio and
Coal, as a check and as the baseline the benchmark compares against.
"""

from __future__ import annotations

import contextlib
import functools
import importlib.util
import os
import sys
import weakref
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..collision.clearance import ClearanceModel
from ..errors import InvalidInputError, UnknownNameError
from ..model.arm import Arm
from ..model.kinematics import find_frame_id
from ..validation import check_integer, check_number
from .problem import Problem, check_samples_per_leg
from .trajectory import compute_leg_samples, sample_fractions

__all__ = [
    "Fitness",
    "FitnessTerms",
    "KERNEL_WORK",
    "default_backend",
    "kernel_work",
    "kernels_pay_off",
    "kernels_wanted",
    "one_shot",
    "prepare_kernels",
]


_BACKENDS = ("auto", "compiled", "numpy")
_SCREEN_STRIDES = (4, 3, 2)  # Fitness.compute_lower_bounds samples every 4th (else 3rd, 2nd) of the paper's samples

KERNEL_WORK = 400
"""The :func:`kernel_work` above which ``backend="auto"`` takes the compiled kernels in a
process that plans once (:func:`one_shot`: ``ipoa plan``, ``ipoa demo``); elsewhere
``"auto"`` takes them whenever numba imports.

Importing numba and loading the kernels costs a process a few tenths of a second; at or
below this work (the paper arm with up to four spheres) one plan saves less than that, above
it (the paper arm checked densely, every URDF arm) the kernels are kept. The README's
Performance section has the measurements behind it.
"""


def kernel_work(problem: Problem) -> int:
    """How much collision work one candidate of ``problem`` costs, the measure
    ``backend="auto"`` decides by: the collision samples of a motion through one
    intermediate point (``2 (S - 1) d + 1``, with the problem's samples per leg ``S`` and
    collision density ``d``) times the pairs the clearance model tracks (capsule-obstacle,
    floor and self pairs).
    """
    samples = 2 * (problem.samples_per_leg - 1) * problem.collision_density + 1
    return samples * problem.clearance_model.n_pairs


def kernels_pay_off(problem: Problem) -> bool:
    """Whether the compiled kernels pay for their load on ``problem`` in a process that plans it
    once: its :func:`kernel_work` is above :data:`KERNEL_WORK`, or they are loaded already.
    """
    return kernel_work(problem) > KERNEL_WORK or "ipoa.kernels.compiled" in sys.modules


_one_shot = False  # inside one_shot(): "auto" asks kernels_pay_off


@contextlib.contextmanager
def one_shot() -> Iterator[None]:
    """A scope for a process that plans once (``ipoa plan``, ``ipoa demo``): in it,
    ``backend="auto"`` takes the compiled kernels only where :func:`kernels_pay_off`, so that a
    small problem does not pay about 0.4 s for numba's import and the kernels' load (the two
    paths give the same terms to rounding, and the same plans on every scene checked: see the
    tests). Outside it (the API, ``ipoa batch``), ``"auto"`` takes them whenever numba imports.
    """
    global _one_shot
    previous, _one_shot = _one_shot, True
    try:
        yield
    finally:
        _one_shot = previous


def _check_backend(backend: object) -> str:
    """A fitness back-end name, checked (``IPOA_FITNESS_BACKEND`` goes through here too)."""
    if backend not in _BACKENDS:
        raise UnknownNameError("backend", backend, _BACKENDS, "fitness backend")
    if backend == "compiled" and importlib.util.find_spec("numba") is None:
        raise InvalidInputError("backend", backend, "needs numba, which is not installed (pip install numba, or use backend='numpy')")
    return str(backend)


def default_backend() -> str:
    """The fitness back-end when none is given: ``IPOA_FITNESS_BACKEND``, else ``"auto"``."""
    return _check_backend(os.environ.get("IPOA_FITNESS_BACKEND", "auto"))


def _takes_kernels(problem: Problem, backend: str) -> bool:
    """Whether a checked back-end name sends ``problem`` to the compiled kernels."""
    return backend == "compiled" or (backend == "auto" and (not _one_shot or kernels_pay_off(problem)))


def kernels_wanted(problem: Problem | None = None) -> bool:
    """Whether the compiled kernels are to be used for ``problem`` (by the certificate, the
    metrics, and every fitness that is not given a back-end): numba is installed and
    ``IPOA_FITNESS_BACKEND`` is ``compiled``, or ``auto`` (the default), inside
    :func:`one_shot` only where :func:`kernels_pay_off`; without a problem, whether they may
    be used at all (numba is installed and the variable is not ``numpy``). Asks without
    importing numba.
    """
    backend = default_backend()
    wanted = backend != "numpy" if problem is None else _takes_kernels(problem, backend)
    return wanted and importlib.util.find_spec("numba") is not None


def compute_configuration_clearances(problem: Problem, q: np.ndarray, exact_below: float | None = None) -> np.ndarray:
    """Clearances of every pair of ``problem`` at configurations ``q (M, dof)``, shape
    ``(M, n_pairs)`` [m]: the capsules' (on the compiled path when the kernels are wanted,
    the same numbers to rounding), with the exact level wherever they are under
    ``exact_below`` [m] (None: the capsules alone).
    """
    arm, model = problem.arm, problem.clearance_model
    if not model.n_pairs:
        return np.zeros((len(q), 0))
    if kernels_wanted(problem):
        from .compiled import body_points, segment_clearances  # imports numba, so only here

        clearance = segment_clearances(model, body_points(arm, q)[0])
    else:
        clearance = model.compute(arm.compute_body_points(q)[0])
    exact = problem.exact_model
    if exact_below is not None and exact is not None:
        clearance = exact.refine(q, clearance, exact_below)
    return clearance


def prepare_kernels(notify: Callable[[str], None] | None = None, problem: Problem | None = None) -> float:
    """Have the compiled kernels ready before planning (see
    :func:`ipoa.kernels.compiled.prepare`: loaded from numba's cache, or compiled once with
    ``notify`` told first; the CMA-ES's, :mod:`ipoa.kernels.cmaes`, likewise; the exact
    level's, :mod:`ipoa.kernels.convex` and :mod:`ipoa.kernels.exact_terms`, compiled here
    when numba's cache lacks them, else loaded when an arm with an exact level first needs
    them); nothing when the numpy back-end is chosen, when numba is missing, or when ``problem`` is
    given and does not take the kernels (:func:`kernels_wanted`), so that numba is not
    imported for nothing.

    Returns:
        The time it took [s].
    """
    if not kernels_wanted(problem):
        return 0.0
    from ..kernels import cmaes, convex, exact_terms
    from ..kernels.compiled import prepare  # imports numba (a few hundred ms): only here

    seconds = prepare(notify)
    if not cmaes.is_cached() and notify is not None:  # the CMA-ES's (seconds), then loaded from the cache
        notify("compiling the CMA-ES kernels (once)")
    seconds += cmaes.warm_up()
    if not (convex.is_cached() and exact_terms.is_cached()):  # the exact level's kernels: compiled here once, else loaded on first use
        if notify is not None:
            notify("compiling the exact level's kernels (once, about as long again)")
        exact_seconds = convex.warm_up() + exact_terms.warm_up()
        if notify is not None:
            notify(f"compiled the exact level's kernels in {exact_seconds:.0f} s")
        seconds += exact_seconds
    return seconds


_reaches: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # Arm -> _reach(arm)
_leg_bounds: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # Problem -> its bound on J + w_L L per leg
_pair_roles: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # ClearanceModel -> (floor pairs, self pairs)


def _roles(model: ClearanceModel) -> tuple[np.ndarray, np.ndarray]:
    """The indices of ``model``'s floor pairs and of its self-collision pairs, found once per
    model (it is frozen).
    """
    roles = _pair_roles.get(model)
    if roles is None:
        floor = np.flatnonzero([pair.kind == "floor" for pair in model.pairs])
        self_pairs = np.flatnonzero(model.pair_capsules[:, 1] >= 0)
        for array in (floor, self_pairs):
            array.setflags(write=False)
        roles = _pair_roles[model] = (floor, self_pairs)
    return roles


def _reach(arm: Arm) -> float:
    """The length of ``arm``'s chain to the tip [m]: every joint's offset, the tip's from its
    joint and the prismatic joints' travel (computed once per arm, which is frozen).
    """
    reach = _reaches.get(arm)
    if reach is None:
        kin = arm.kinematics
        span = arm.upper - arm.lower
        reach = _reaches[arm] = float(
            kin.joint_offsets.sum() + kin.point_offsets[-1] + np.sum(np.where(kin.prismatic, np.abs(span[: len(kin.prismatic)]), 0.0))
        )
    return reach


_kernel_call: list = []  # [compiled.evaluate_waypoints, or None without numba], once imported


def _compiled_path() -> Callable | None:
    """:func:`ipoa.planning.compiled.evaluate_waypoints` (importing numba on the first call,
    not with ipoa), or None when numba cannot be imported.
    """
    if not _kernel_call:
        from .compiled import HAVE_NUMBA, evaluate_waypoints

        _kernel_call.append(evaluate_waypoints if HAVE_NUMBA else None)
    return _kernel_call[0]


@dataclass(frozen=True, eq=False)
class FitnessTerms:
    """The fitness of a batch of candidates, term by term (arrays of shape ``(B,)``).

    Attributes:
        total: The fitness (to be minimised).
        joint_variation: Weighted joint variation ``sum_j w_j J_j`` [rad].
        path_length: End-effector path length ``L`` [m] (unweighted).
        penalty: Collision penalty.
        min_clearance: Smallest clearance over all pairs, at the samples and (unless
            ``between_samples`` is off) between them (``e_k``) [m]; +inf without pairs.
            Exact whenever it is small enough to be penalised; above that, pairs far from
            everything may report a lower bound (see ``ClearanceModel.compute``).
    """

    total: np.ndarray
    joint_variation: np.ndarray
    path_length: np.ndarray
    penalty: np.ndarray
    min_clearance: np.ndarray


class Fitness:
    """The fitness of ``n_intermediate`` intermediate points for ``problem``.

    Args:
        problem: The planning problem.
        n_intermediate: Number of intermediate points (0 evaluates the direct move).
        samples_per_leg: Interpolation points per leg; default ``problem.samples_per_leg``.
        safety_margin: Clearance [m] below which the penalty starts (default 0).
        collision_density: Clearances are taken at this many times the samples (>= 1);
            default ``problem.collision_density``.
        between_samples: Also penalise the between-sample estimates ``e_k`` (default);
            False gives the paper's fitness, with clearances at the samples only.
        reference: Evaluate with :meth:`evaluate_reference` (one sample at a time with
            Pinocchio and Coal) instead of the batched path: the same numbers, slowly, for
            benchmarks and checks (except where a capsule overlaps a box or cylinder:
            there the two measure penetration differently, see :mod:`ipoa.collision.clearance`).
        backend: How :meth:`evaluate` runs: ``"compiled"`` (numba kernels, one call per
            batch, :mod:`ipoa.kernels.compiled`), ``"numpy"`` (batched numpy), or
            ``"auto"``: compiled when numba imports, else numpy with one warning; inside
            :func:`one_shot` (a process that plans once) numpy where the kernels would not
            pay for their load (:func:`kernels_pay_off`). Default: the environment
            variable ``IPOA_FITNESS_BACKEND``, else ``"auto"``. Both give the same terms to
            rounding (tests hold them to 1e-12). The fitness
            keeps the name as ``backend``, and which path it takes as ``uses_kernels``.

    Call it on an array of intermediate points, ``(n, dof)`` for one candidate (returns a
    float) or ``(B, n, dof)`` for a batch (returns ``(B,)``).
    """

    def __init__(
        self,
        problem: Problem,
        n_intermediate: int,
        samples_per_leg: int | None = None,
        safety_margin: float = 0.0,
        collision_density: int | None = None,
        between_samples: bool = True,
        reference: bool = False,
        backend: str | None = None,
    ) -> None:
        if not isinstance(problem, Problem):
            raise InvalidInputError("problem", problem, "must be an ipoa.Problem")
        n_intermediate = check_integer(n_intermediate, "intermediate_points", minimum=0)
        if collision_density is None:
            collision_density = problem.collision_density
        collision_density = check_integer(collision_density, "collision_density", minimum=1)
        self.problem = problem
        self.n_intermediate = int(n_intermediate)
        self.samples_per_leg = problem.samples_per_leg if samples_per_leg is None else check_samples_per_leg(samples_per_leg)
        self.safety_margin = check_number(safety_margin, "safety_margin", unit="m")
        self.collision_density = int(collision_density)
        self.taus = sample_fractions(self.samples_per_leg, self.collision_density)  # read-only, shared
        model = problem.clearance_model
        self.between_samples = bool(between_samples)
        self.reference = bool(reference)
        self._pair_capsules = model.pair_capsules  # (P, 2): each pair's capsule, and its second capsule or -1
        self._floor_pairs, self._self_pairs = _roles(model)
        self.collision_offset = problem.collision_offset if problem.collision_offset is not None else self._largest_objective()
        self.backend = default_backend() if backend is None else _check_backend(backend)
        self.uses_kernels = _takes_kernels(problem, self.backend)  # for "auto": the problem's work decides

    def _largest_objective(self) -> float:
        """An upper bound on ``J + w_L L`` for any motion through ``n`` intermediate points.

        Each leg changes joint ``j`` by at most its range, so ``J <= (n + 1) sum_j w_j
        range_j``; the tip moves at most ``reach`` per radian of any joint, so
        ``L <= reach * (n + 1) sum_j range_j`` (``reach``: the chain's length to the tip).
        """
        p = self.problem
        per_leg = _leg_bounds.get(p)
        if per_leg is None:  # once per problem (it is frozen)
            span = p.arm.upper - p.arm.lower
            per_leg = _leg_bounds[p] = span @ p.joint_weights + p.path_weight * _reach(p.arm) * span.sum()
        return float((self.n_intermediate + 1) * per_leg + 1.0)

    @property
    def n_legs(self) -> int:
        """Legs of the motion (intermediate points + 1)."""
        return self.n_intermediate + 1

    def compute_waypoints(self, intermediate_points: np.ndarray) -> np.ndarray:
        """Start, intermediate points and goal of a batch of candidates, checked.

        Args:
            intermediate_points: Shape ``(B, n, dof)`` or ``(n, dof)`` [rad].

        Returns:
            Shape ``(B, n + 2, dof)`` [rad].

        Raises:
            InvalidInputError: Another shape, or values that are not finite.
        """
        p = self.problem
        ips = np.asarray(intermediate_points, dtype=float)
        if ips.ndim == 2:
            ips = ips[None]
        if ips.ndim != 3 or ips.shape[1:] != (self.n_intermediate, p.dof):
            raise InvalidInputError(
                "intermediate_points", ips.shape, f"expected shape ({self.n_intermediate}, {p.dof}) or (B, {self.n_intermediate}, {p.dof})"
            )
        if not np.isfinite(ips).all():
            raise InvalidInputError("intermediate_points", ips[~np.isfinite(ips)][0], "must be finite numbers [rad]")
        waypoints = np.empty((ips.shape[0], self.n_intermediate + 2, p.dof))
        waypoints[:, 0] = p.start
        waypoints[:, 1:-1] = ips
        waypoints[:, -1] = p.goal
        return waypoints

    def sample_configurations(self, intermediate_points: np.ndarray) -> np.ndarray:
        """The collision samples of each candidate's motion, without repeats.

        Returns:
            Array of shape ``(B, n_legs * (S' - 1) + 1, dof)`` with ``S' = (S - 1) d + 1``:
            the start, then samples ``1..S'-1`` of every leg (sample 0 of a leg is the last
            of the previous one). Every ``d``-th of them is one of the paper's samples.
        """
        waypoints = self.compute_waypoints(intermediate_points)
        legs = compute_leg_samples(waypoints, self.taus, self.problem.arm.limits, self.problem.style)
        B = legs.shape[0]
        body = legs[:, :, 1:, :].reshape(B, -1, self.problem.dof)
        return np.concatenate([waypoints[:, :1, :], body], axis=1)

    def compute_clearances(self, intermediate_points: np.ndarray) -> np.ndarray:
        """Clearances at every collision sample, shape ``(B, n_samples, n_pairs)`` [m]."""
        q = self.sample_configurations(intermediate_points)
        segments, _ = self.problem.arm.compute_body_points(q)
        return self.problem.clearance_model.compute(segments)

    def evaluate(self, intermediate_points: np.ndarray) -> FitnessTerms:
        """The fitness of a batch of candidates, computed by the compiled kernels or with
        batched numpy (see ``backend``).

        Args:
            intermediate_points: Shape ``(B, n, dof)`` or ``(n, dof)`` [rad].
        """
        if self.reference:
            return self.evaluate_reference(intermediate_points)
        if self.uses_kernels:
            from .compiled import evaluate_fitness  # imports numba: on the first evaluation, not with ipoa

            terms = evaluate_fitness(self, intermediate_points)  # None: numba is missing
            if terms is not None:
                return self._with_exact_level(intermediate_points, FitnessTerms(*terms[:5]), *terms[5:])
        return self._evaluate_numpy(intermediate_points)

    def evaluate_waypoints(self, waypoints: np.ndarray) -> FitnessTerms:
        """:meth:`evaluate` of whole motions, for an optimiser's inner loop: the same terms as
        ``evaluate(waypoints[:, 1:-1])``, without its checks and copies.

        Args:
            waypoints: Shape ``(B, n + 2, dof)`` [rad], float64: the start, each candidate's
                intermediate points, the goal. Not checked: the caller builds them (the
                planner, from its optimiser's search variables, which the box keeps finite),
                with the problem's start and goal as the first and last rows.
        """
        if self.uses_kernels and not self.reference:
            kernel = _compiled_path()
            if kernel is not None:
                terms = kernel(self, waypoints)
                return self._with_exact_level(waypoints[:, 1:-1], FitnessTerms(*terms[:5]), *terms[5:])
        return self.evaluate(waypoints[:, 1:-1])  # the numpy path, or evaluate's warning or error without numba

    def _with_exact_level(
        self,
        intermediate_points: np.ndarray,
        terms: FitnessTerms,
        touched: np.ndarray,
        clearance: np.ndarray,
        travel: np.ndarray,
        samples: np.ndarray,
    ) -> FitnessTerms:
        """The compiled terms, with the exact level applied to the candidates it changes.

        ``touched`` (from the kernel) marks them: a candidate with a sample under the safety
        margin on a pair that has an exact level, and none surely under it (deeper than the
        pair's looseness, or on a pair without one), exactly the rows
        ``ExactModel.refine(deep=False)`` changes. The others have the same terms either way.
        With the compiled exact level (``ExactModel.backend == "compiled"``) one more kernel
        call refines them from the kernel's own samples, clearances and travels and computes
        their penalty and smallest clearance again (:func:`~ipoa.planning.compiled.exact_terms`,
        the numpy path's numbers to the bit); the candidates with an element that needs Coal
        (overlapping cores without a cheap exact depth), and all of them with Coal as the
        back-end, are finished by :meth:`_exact_rows`. Their joint variation and path length
        are the kernel's.
        """
        exact = self.problem.exact_model
        if exact is None or not touched.any():
            return terms
        if exact.backend == "compiled":
            from .compiled import exact_terms  # imports numba, loaded already by the generation's kernel

            if self.problem.style != "stop":
                # The kernel's pass-through samples are numpy's to ~1e-14 rad, not to the bit:
                # the exact level takes numpy's, as the numpy path does.
                rows = np.flatnonzero(touched)
                ips = np.asarray(intermediate_points, dtype=float).reshape(len(terms.total), self.n_intermediate, self.problem.dof)
                samples = samples.copy()
                samples[rows] = self.sample_configurations(ips[rows])
            total, penalty, min_clearance, touched = exact_terms(self, terms, touched, clearance, travel, samples)
            terms = FitnessTerms(total, terms.joint_variation, terms.path_length, penalty, min_clearance)
            if not touched.any():
                return terms
        return self._exact_rows(intermediate_points, terms, np.flatnonzero(touched), clearance, travel)

    def _exact_rows(
        self, intermediate_points: np.ndarray, terms: FitnessTerms, rows: np.ndarray, clearance: np.ndarray, travel: np.ndarray
    ) -> FitnessTerms:
        """``terms`` with the exact level applied to candidates ``rows`` on the numpy path:
        :meth:`_exact_step` refines the kernel's clearances (and travels) at their samples,
        sampled again, and the penalty and smallest clearance are computed again from them
        (:meth:`_penalty`, as on the numpy path).
        """
        ips = np.asarray(intermediate_points, dtype=float).reshape(len(terms.total), self.n_intermediate, self.problem.dof)
        q = self.sample_configurations(ips[rows])
        refined = self._exact_step(q, clearance[rows])
        if self.between_samples:
            moved = travel[rows]
            penalty, min_clearance = self._penalty(refined, moved, self._exact_below(moved))
        else:
            penalty, min_clearance = self._penalty(refined)
        merged = {name: getattr(terms, name).copy() for name in ("total", "joint_variation", "path_length", "penalty", "min_clearance")}
        merged["penalty"][rows] = penalty
        merged["min_clearance"][rows] = min_clearance
        merged["total"][rows] = terms.joint_variation[rows] + self.problem.path_weight * terms.path_length[rows] + penalty
        return FitnessTerms(**merged)

    def _evaluate_numpy(self, intermediate_points: np.ndarray) -> FitnessTerms:
        """:meth:`evaluate` on the batched numpy path."""
        p = self.problem
        if np.ndim(intermediate_points) == 3 and len(intermediate_points) == 0:
            self.compute_waypoints(intermediate_points)  # checks the shape
            empty = np.empty(0)
            return FitnessTerms(empty, empty, empty, empty, empty)
        q = self.sample_configurations(intermediate_points)
        segments, tip = p.arm.compute_body_points(q)
        # A clearance needs to be exact only below its threshold (see _exact_below): at or
        # above it, the culled value (a lower bound, itself at or above the threshold)
        # gives the same penalty, to rounding (~1e-12).
        if not self.between_samples:
            clearance = p.clearance_model.compute(segments, exact_below=self.safety_margin + 1e-9)
            return self._terms(q, tip, segments, self._exact_step(q, clearance))
        travel = self._travel(segments)
        thresholds = self._exact_below(travel)
        clearance = p.clearance_model.compute(segments, exact_below=thresholds)
        return self._terms(q, tip, segments, self._exact_step(q, clearance), travel, thresholds)

    def _exact_step(self, q: np.ndarray, clearance: np.ndarray) -> np.ndarray:
        """Clearances with the exact level (:mod:`ipoa.collision.exact`, the link geometry itself) for
        every (sample, pair) element whose capsule clearance is below the safety margin (the
        ones the capsules would penalise) but not so far below that the geometry must be too
        (``ExactModel.refine(deep=False)``), and their neighbours up to two samples away
        (the between-sample secants then compare exact values), all of a batch in one call;
        unchanged without one.
        """
        exact = self.problem.exact_model
        return clearance if exact is None else exact.refine(q, clearance, self.safety_margin + 1e-9, deep=False, spread=2)

    def _exact_below(self, travel: np.ndarray) -> np.ndarray:
        """Per sample and pair, the clearance at or above which its value does not change
        the penalty, shape ``(B, K, P)`` [m]: the margin plus the pair's travel on the
        steps before and after the sample (plus 1 nm). A clearance at or above it is clear
        of the margin, and so are both between-sample estimates next to it
        (``|c_k - c_{k+1}| <= s_k``, so ``e_k >= m``); as a neighbour in the secants it
        enters at this threshold.
        """
        near = np.concatenate([travel[:, :1], np.maximum(travel[:, 1:], travel[:, :-1]), travel[:, -1:]], axis=1)
        return self.safety_margin + near + 1e-9

    def _travel(self, segments: np.ndarray) -> np.ndarray:
        """``s_k`` of every pair: how much its clearance can change from sample ``k`` to
        ``k+1``, shape ``(B, K-1, P)`` [m]. A capsule's travel is the larger of its two end
        points' (every axis point is their convex combination); for the floor, the larger
        change of height; for a self-collision pair, the sum of both capsules' travels.
        """
        squares = (segments[:, 1:] - segments[:, :-1]) ** 2  # (B, K-1, C, 2, 3)
        lengths = squares[..., 0] + squares[..., 1] + squares[..., 2]
        step = np.sqrt(np.maximum(lengths[..., 0], lengths[..., 1]))
        first = self._pair_capsules[:, 0]
        travel = step[..., first]  # a new array
        if self._floor_pairs.size:
            rise = np.sqrt(np.maximum(squares[..., 0, 2], squares[..., 1, 2]))
            travel[..., self._floor_pairs] = rise[..., first[self._floor_pairs]]
        if self._self_pairs.size:
            travel[..., self._self_pairs] += step[..., self._pair_capsules[self._self_pairs, 1]]
        return travel

    def _terms(
        self,
        q: np.ndarray,
        tip: np.ndarray,
        segments: np.ndarray,
        clearance: np.ndarray,
        travel: np.ndarray | None = None,
        thresholds: np.ndarray | None = None,
    ) -> FitnessTerms:
        """Fitness terms from the samples: ``q (B, K, dof)``, ``tip (B, K, 3)``, capsule
        ``segments (B, K, C, 2, 3)``, ``clearance (B, K, P)``, and optionally the
        precomputed :meth:`_travel` and :meth:`_exact_below`.
        """
        p = self.problem
        d = self.collision_density
        paper_q, paper_tip = q[:, ::d], tip[:, ::d]  # the paper's samples
        # Weighted in index order, row by row (a matrix product sums one row differently from several).
        joint_variation = (np.abs(paper_q[:, 1:] - paper_q[:, :-1]).sum(axis=1) * p.joint_weights).sum(axis=1)
        step = paper_tip[:, 1:] - paper_tip[:, :-1]
        path_length = np.sqrt(step[..., 0] ** 2 + step[..., 1] ** 2 + step[..., 2] ** 2).sum(axis=1)
        if self.between_samples and clearance.shape[-1] and travel is None:
            travel = self._travel(segments)
        penalty, min_clearance = self._penalty(clearance, travel, thresholds)
        total = joint_variation + p.path_weight * path_length + penalty
        return FitnessTerms(total, joint_variation, path_length, penalty, min_clearance)

    def _penalty(
        self, clearance: np.ndarray, travel: np.ndarray | None = None, thresholds: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """The collision penalty and the smallest clearance (samples and, with
        ``between_samples``, the between-sample estimates) of each candidate, from its
        ``clearance (B, K, P)`` and :meth:`_travel` ``(B, K - 1, P)`` [m] (needed with
        ``between_samples``; ``thresholds`` default to :meth:`_exact_below` of it).
        """
        B = clearance.shape[0]
        if not clearance.shape[-1]:
            return np.zeros(B), np.full(B, np.inf)
        m = self.safety_margin
        depth = np.maximum(m - clearance, 0.0).reshape(B, -1).sum(axis=1)
        min_clearance = clearance.reshape(B, -1).min(axis=1)
        if self.between_samples:
            if thresholds is None:
                thresholds = self._exact_below(travel)
            between = 0.5 * (clearance[:, :-1] + clearance[:, 1:] - travel)
            if clearance.shape[1] > 2:
                # The secants through the neighbouring samples, extended into the step:
                # from samples k-1, k into step k, and from k+2, k+1 into step k.
                inner, capped = clearance[:, 1:-1], np.minimum(clearance, thresholds)
                np.maximum(between[:, 1:], inner + np.minimum(inner - capped[:, :-2], 0.0), out=between[:, 1:])
                np.maximum(between[:, :-1], inner + np.minimum(inner - capped[:, 2:], 0.0), out=between[:, :-1])
            depth = depth + np.maximum(m - between, 0.0).reshape(B, -1).sum(axis=1)
            min_clearance = np.minimum(min_clearance, between.reshape(B, -1).min(axis=1))
        penalty = self.problem.collision_weight * depth + self.collision_offset * (min_clearance < m)
        return penalty, min_clearance

    @functools.cached_property
    def _screen(self) -> Fitness | None:
        """The fitness :meth:`compute_lower_bounds` samples: every ``_SCREEN_STRIDES``-th of the
        paper's samples of a leg (the first stride that divides ``S - 1``), at collision
        density 1, without the between-sample estimates; None where no stride divides it,
        or for a reference fitness (whose values are not the batched path's where a capsule
        overlaps a box or cylinder).
        """
        gaps = self.samples_per_leg - 1
        stride = next((s for s in _SCREEN_STRIDES if gaps % s == 0), None)
        if stride is None or self.reference:
            return None
        return Fitness(
            self.problem,
            self.n_intermediate,
            samples_per_leg=gaps // stride + 1,
            safety_margin=self.safety_margin,
            collision_density=1,
            between_samples=False,
            backend=self.backend,
        )

    @property
    def is_screening(self) -> bool:
        """Whether :meth:`compute_lower_bounds` gives bounds (else they are all -inf)."""
        return self._screen is not None

    def compute_lower_bounds(self, waypoints: np.ndarray) -> np.ndarray:
        """Lower bounds on ``evaluate_waypoints(waypoints).total``, about a quarter of its cost,
        shape ``(B,)``: for :func:`~ipoa.optimizers.base.best_of`, to skip start points of a
        search that cannot be the best.

        They come from a subset of the paper's samples (:attr:`_screen`):

        - its joint variation and path length are at most the whole motion's (the triangle
          inequality: they are sums over coarser steps between the same samples);
        - its collision penalty counts only for a candidate with an element sure to
          collide (capsule clearance plus the pair's looseness, 0 without an exact level,
          under the margin): such a candidate is not refined by the exact level
          (``ExactModel.refine(deep=False)``), so its penalty is the capsules', which has
          every term of this one and more. Any other candidate's penalty may be lowered by
          the exact level, and counts as 0.

        Less ``1e-9`` relative (and absolute) for rounding, and the margin tested 1 nm
        lower; all -inf where :attr:`is_screening` is false.

        Args:
            waypoints: As :meth:`evaluate_waypoints` takes them, ``(B, n + 2, dof)`` [rad].
        """
        screen = self._screen
        if screen is None or not len(waypoints):
            return np.full(len(waypoints), -np.inf)
        p = self.problem
        kernel = _compiled_path() if screen.uses_kernels else None
        if kernel is not None:  # the capsules' terms, without the exact level
            _, joint_variation, path_length, penalty, _, _, clearance, _, _ = kernel(screen, waypoints)
        else:
            q = screen.sample_configurations(waypoints[:, 1:-1])
            segments, tip = p.arm.compute_body_points(q)
            clearance = p.clearance_model.compute(segments, exact_below=self.safety_margin + 1e-9)
            raw = screen._terms(q, tip, segments, clearance)
            joint_variation, path_length, penalty = raw.joint_variation, raw.path_length, raw.penalty
        exact = p.exact_model
        loose = exact.covered_looseness if exact is not None else 0.0
        sure = (clearance + loose < self.safety_margin - 1e-9).reshape(len(clearance), -1).any(axis=1)
        bound = joint_variation + p.path_weight * path_length + np.where(sure, penalty, 0.0)
        return bound - 1e-9 * (1.0 + np.abs(bound))

    def __call__(self, intermediate_points: np.ndarray) -> float | np.ndarray:
        """The fitness alone: a float for one candidate ``(n, dof)``, else ``(B,)``."""
        single = np.asarray(intermediate_points).ndim == 2
        total = self.evaluate(intermediate_points).total
        return float(total[0]) if single else total

    def evaluate_reference(self, intermediate_points: np.ndarray) -> FitnessTerms:
        """The same fitness, one sample at a time with Pinocchio forward kinematics and Coal
        distances (the straightforward implementation; slow, for checks and benchmarks).
        """
        p = self.problem
        arm = p.arm
        model, data = arm.model, arm.model.createData()
        tip_id = find_frame_id(model, arm.tip)
        frame_ids = [find_frame_id(model, c.frame) for c in arm.capsules]
        q_all = self.sample_configurations(intermediate_points)
        tips, segments, clearances = [], [], []
        for q in q_all:
            for qk in q:
                pin.framesForwardKinematics(model, data, arm.to_pinocchio(qk))
                tips.append(data.oMf[tip_id].translation.copy())
                segments.append([[data.oMf[f].act(c.a), data.oMf[f].act(c.b)] for f, c in zip(frame_ids, arm.capsules)])
                clearances.append(p.clearance_model.compute_reference(qk))
        B, K = q_all.shape[:2]
        C = len(arm.capsules)
        return self._terms(
            q_all,
            np.array(tips).reshape(B, K, 3),
            np.array(segments).reshape(B, K, C, 2, 3),
            self._exact_step(q_all, np.array(clearances).reshape(B, K, -1)),
        )
