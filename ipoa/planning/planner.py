"""Planning: choose intermediate points that minimise the fitness, then prove the motion safe.

``plan(problem)`` runs ``Problem -> Fitness -> optimiser -> Trajectory -> certificate ->
Plan``. The optimiser works on the paper's sampled fitness; a plan is reported successful
only when :func:`ipoa.planning.certificate.certify` proves the continuous motion collision-free and
within limits. When the sampled optimum fails that proof (it touches an obstacle between
two of the paper's samples, as tangent optima do), the optimiser searches again around its
best point, with collisions checked at twice the density and a safety margin raised by the
shortfall (plus 1 mm), up to ``max_refinements`` times.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from ..collision.clearance import ClearancePair
from ..errors import InvalidInputError
from ..optimizers import Deadline, History, get_optimizer
from ..validation import make_rng
from .certificate import REACH_PAIR, Certificate, certify, collides_at_a_sample
from .fitness import Fitness, FitnessTerms, compute_configuration_clearances, kernels_wanted
from .metrics import PLAN_MEASURE_DT, MotionMetrics, measure_motion
from .problem import Problem
from .result import Plan, PlanMetrics
from .rrt import find_path, path_starts
from .settings import DEFAULT_MAX_INTERMEDIATE_POINTS, SEARCH_WIDENING, PlanSettings
from .trajectory import Trajectory

__all__ = ["plan", "plan_with", "search_box", "free_starts", "AUTO_TRIES", "AUTO_IMPROVEMENT"]

AUTO_TRIES = 2
"""Optimiser runs ``"auto"`` makes for each number of intermediate points before adding one:
a second run from other random starts solves more scenes than a further point, and faster
(the README's Performance section has the measurement)."""
AUTO_IMPROVEMENT = 1e-3
"""Relative fitness gain an intermediate point must bring over a collision-free direct move."""
_REFINEMENT_MARGIN = 1e-3  # [m] added to the shortfall when the margin is raised
_REFINEMENT_SPREAD = 0.03  # local search width of a refinement round (fraction of the range)
_SEED_SPREAD = 0.03  # local search width around a path's corners (fraction of the range)


@dataclass(frozen=True, eq=False)
class _Attempt:
    """One number of intermediate points, optimised and certified.

    ``valid`` is the certificate's; ``prove()`` makes the certificate, once, when
    :attr:`certificate` is first read. It is made at once but for a direct move that
    provably collides (:func:`~ipoa.planning.certificate.collides_at_a_sample`): its
    certificate is read only when the first attempt after it fails too (``_better``
    compares failures by their certificates) or it is the plan returned, and is then the
    same as one made at once.
    """

    n: int
    ips: np.ndarray
    trajectory: Trajectory
    valid: bool
    prove: Callable[[], Certificate]
    fitness: float
    history: History
    evaluations: int
    generations: int
    refinements: int
    seeded: bool = False  # a local search around an RRT-Connect path's corners

    @cached_property
    def certificate(self) -> Certificate:
        """The attempt's certificate (made on the first read)."""
        return self.prove()


def _attempt(
    problem: Problem,
    n: int,
    optimizer: str,
    options: Any,
    rng: np.random.Generator,
    deadline: Deadline,
    max_refinements: int,
    reference: bool,
    box: tuple[np.ndarray, np.ndarray],
    seed_ips: np.ndarray | None = None,
) -> _Attempt:
    """Optimise ``n`` intermediate points in ``box`` and certify the result, refining if needed.

    With ``seed_ips`` (shape ``(n, dof)``, from :func:`~ipoa.planning.rrt.find_path`) the
    search is local around them (step size :data:`_SEED_SPREAD`) instead of global from the
    straight line and :func:`free_starts`.
    """
    arm = problem.arm
    if n == 0:
        trajectory = Trajectory.from_waypoints(np.stack([problem.start, problem.goal]), arm.limits, problem.style)
        value = Fitness(problem, 0, between_samples=False)(np.zeros((0, problem.dof)))
        history = History.from_lists([value], [value], [1])
        if collides_at_a_sample(problem, trajectory):  # invalid: the certificate waits until it is read
            valid, prove = False, lambda: certify(problem, trajectory)
        else:
            certificate = certify(problem, trajectory)
            valid, prove = certificate.valid, lambda: certificate
        return _Attempt(0, np.zeros((0, problem.dof)), trajectory, valid, prove, value, history, 1, 0, 0)
    active = arm.active_joints
    base_ips = problem.straight_line_points(n)  # inactive joints stay on the straight line
    box_lower, box_upper = box
    lower = np.tile(box_lower[active], n)
    upper = np.tile(box_upper[active], n)

    k = int(active.sum())
    prefix = bool(active[:k].all())  # the active joints lead (as Arm.active_joints makes them): a slice
    line = np.concatenate([problem.start[None], base_ips, problem.goal[None]])  # (n + 2, dof)

    def to_waypoints(X: np.ndarray) -> np.ndarray:
        """Start, intermediate points and goal of search points ``X (B, n k)``: ``(B, n + 2, dof)``."""
        waypoints = np.empty((X.shape[0], n + 2, problem.dof))
        waypoints[:] = line
        if prefix:
            waypoints[:, 1:-1, :k] = X.reshape(X.shape[0], n, k)
        else:
            waypoints[:, 1:-1, active] = X.reshape(X.shape[0], n, k)
        return waypoints

    minimize = get_optimizer(optimizer)
    if seed_ips is None:
        x = np.concatenate([base_ips[:, active].ravel()[None], free_starts(problem, n, active, rng, box)])
        spread = None
    else:
        x = np.clip(seed_ips[:, active].ravel(), lower, upper)[None]
        spread = _SEED_SPREAD
    fitness = Fitness(problem, n, reference=reference)
    histories = []
    evaluations = generations = 0
    refinements = 0
    margin = 0.0
    while True:

        def objective(X: np.ndarray, evaluate: Callable[[np.ndarray], FitnessTerms] = fitness.evaluate_waypoints) -> np.ndarray:
            return evaluate(to_waypoints(X)).total  # this round's fitness (a refinement makes a new one)

        def lower_bound(X: np.ndarray, bound: Callable[[np.ndarray], np.ndarray] = fitness.compute_lower_bounds) -> np.ndarray:
            return bound(to_waypoints(X))  # this round's bounds on the objective

        screen = lower_bound if fitness.is_screening else None
        result = minimize(objective, lower, upper, x, rng, options, deadline, spread, offset=fitness.collision_offset, lower_bound=screen)
        histories.append(result.history)
        evaluations += result.evaluations
        generations += result.history.generations
        x = result.x[None]
        waypoints = to_waypoints(x)
        ips = waypoints[0, 1:-1]
        trajectory = Trajectory.from_waypoints(waypoints[0], arm.limits, problem.style)
        certificate = certify(problem, trajectory)
        if not certificate.collision_free and certificate.sampled_min_clearance > 0:
            # Clear wherever sampled, but the proof is short by less than its tolerance:
            # a finer proof is far cheaper than optimising again.
            certificate = certify(problem, trajectory, tolerance=0.25 * certificate.sampled_min_clearance)
        if certificate.collision_free or refinements >= max_refinements or deadline.expired():
            break
        if fitness.evaluate_waypoints(waypoints).min_clearance[0] < fitness.safety_margin:
            break  # the optimiser found no candidate clear even at its samples
        # The sampled optimum dips into an obstacle between samples: search again around
        # it, checking collisions at twice the density and keeping a margin of the
        # certificate's tolerance plus the shortfall.
        refinements += 1
        margin += max(-certificate.min_clearance_lower_bound, 0.0) + _REFINEMENT_MARGIN
        fitness = Fitness(problem, n, safety_margin=margin, collision_density=problem.collision_density * 2**refinements, reference=reference)
        spread = _REFINEMENT_SPREAD
    value = float(Fitness(problem, n, between_samples=False).evaluate_waypoints(waypoints).total[0])
    seeded = seed_ips is not None
    return _Attempt(n, ips, trajectory, certificate.valid, lambda: certificate, value, histories[0], evaluations, generations, refinements, seeded)


def _seeded_attempts(
    problem: Problem,
    max_intermediate_points: int,
    rng: np.random.Generator,
    deadline: Deadline,
    box: tuple[np.ndarray, np.ndarray],
    run: Callable[[int, np.ndarray], _Attempt],
) -> Iterator[_Attempt]:
    """Attempts seeded by RRT-Connect paths (:mod:`ipoa.planning.rrt`, each within its node
    budget and the deadline): ``run(n, seed_ips)`` for 2 up to ``max_intermediate_points``
    intermediate points, each a local search around the path's corners; up to ``AUTO_TRIES``
    paths, fewer when a search finds none.
    """
    if max_intermediate_points < 1:
        return
    for _ in range(AUTO_TRIES):
        path = find_path(problem, rng, box, deadline)
        if path is None:
            return
        for n in range(min(2, max_intermediate_points), max_intermediate_points + 1):
            if deadline.expired():
                return
            yield run(n, path_starts(problem, path, n))


def search_box(problem: Problem, widening: float = SEARCH_WIDENING) -> tuple[np.ndarray, np.ndarray]:
    """Where the optimiser looks for intermediate points: per joint, the span of the start
    and the goal widened by ``widening`` [rad] on each side, within the joint limits [rad].

    A joint that swings more than that beyond both ends of its move makes a detour no good
    plan takes; without the limit, an arm with +-2 pi joints (the URs) has the optimiser
    start with steps of 2.5 rad and sample intermediate points whose legs sweep the whole
    workspace.
    """
    arm = problem.arm
    low = np.minimum(problem.start, problem.goal) - widening
    high = np.maximum(problem.start, problem.goal) + widening
    return np.maximum(arm.lower, low), np.minimum(arm.upper, high)


_FREE_STARTS = 16  # start points made of collision-free configurations (see _free_starts)


def free_starts(problem: Problem, n: int, active: np.ndarray, rng: np.random.Generator, box: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """Start points for the optimiser whose intermediate points are collision-free
    configurations, drawn uniformly in the search ``box`` and ordered along the move.

    A straight-line start (and uniform samples) may all lie in a region where every motion
    collides; a start made of free configurations gives the search a foothold on the free
    side. Returns shape ``(k, n * n_active)``, ``k <= 16`` (fewer if few samples are free).
    """
    arm = problem.arm
    pool = rng.uniform(*box, (8 * _FREE_STARTS, arm.dof))
    pool[:, ~active] = problem.start[~active]
    if not problem.clearance_model.n_pairs:
        free = pool
    else:  # each sample's smallest clearance, pair by pair over the samples (numpy is slow on short rows)
        clearance = compute_configuration_clearances(problem, pool)
        free = pool[np.ascontiguousarray(clearance.T).min(axis=0) > 0]
    if len(free) < n:
        return np.empty((0, n * int(active.sum())))
    if n == 1:  # rng.choice(k, 1, replace=False) is rng.integers(k): the same draw, cheaper (16 at once: the same stream)
        return free[rng.integers(len(free), size=_FREE_STARTS)][:, active]
    direction = problem.goal - problem.start
    scale = float(direction @ direction) or 1.0
    chosen = free[np.array([rng.choice(len(free), n, replace=False) for _ in range(_FREE_STARTS)])]  # (16, n, dof)
    along = ((chosen - problem.start) @ direction) / scale  # where each point lies along the move
    order = np.argsort(along, axis=1)
    return np.take_along_axis(chosen, order[:, :, None], axis=1)[:, :, active].reshape(_FREE_STARTS, -1)


def _better(a: _Attempt, b: _Attempt) -> bool:
    """Whether attempt ``a`` is preferable to ``b``: valid first, then lower fitness; among
    failures, the one that collides least deeply (then the one closest to a proof).
    """
    if a.valid != b.valid:
        return a.valid
    if a.valid:
        return a.fitness < b.fitness
    ca, cb = a.certificate, b.certificate
    if min(ca.sampled_min_clearance, 0.0) != min(cb.sampled_min_clearance, 0.0):
        return ca.sampled_min_clearance > cb.sampled_min_clearance
    return ca.min_clearance_lower_bound > cb.min_clearance_lower_bound


def plan(
    problem: Problem,
    intermediate_points: int | str = "auto",
    optimizer: str = "cmaes",
    seed: int | np.random.Generator = 0,
    options: Mapping[str, Any] | None = None,
    time_limit: float | None = None,
    max_intermediate_points: int = DEFAULT_MAX_INTERMEDIATE_POINTS,
    max_refinements: int = 3,
    evaluation: str = "batched",
    search_widening: float = SEARCH_WIDENING,
) -> Plan:
    """Plan a collision-free, smooth and short motion for ``problem``.

    Args:
        problem: The planning problem.
        intermediate_points: How many intermediate points (0 to ``MAX_INTERMEDIATE_POINTS``),
            or ``"auto"``:

            - if the direct quintic move is certified collision-free, one intermediate
              point is optimised as well and kept only when it lowers the fitness by more
              than ``AUTO_IMPROVEMENT`` (relative); otherwise the plan has none;
            - otherwise 1, 1, 2, 2, ... intermediate points are tried in turn (two runs
              from different random starts per count, ``AUTO_TRIES``) until a certified
              collision-free plan is found or ``max_intermediate_points`` is reached; the
              first success is returned (more points cost time and rarely lower the
              fitness: see the paper's Tables 2 and 3);
            - when none succeeds (a narrow passage, such as a grasp inside a cage), a
              path from RRT-Connect (:mod:`ipoa.planning.rrt`, up to its node budget
              ``MAX_NODES``) seeds local searches with 2 up to ``max_intermediate_points``
              points at its corners, and then a second path does (``AUTO_TRIES``). When
              none succeeds, the attempt that collides least deeply is returned.
        optimizer: ``"cmaes"`` or ``"ga"``. It searches the intermediate points in the
            :func:`search_box` (see ``search_widening``).
        seed: Seed (or generator) for the optimiser; the same seed gives the same plan,
            bit for bit.
        options: Optimiser settings (:class:`~ipoa.optimizers.GAOptions` or
            :class:`~ipoa.optimizers.CMAESOptions` fields).
        time_limit: Wall-clock budget [s]; the optimiser stops when it is spent and the best
            attempt so far is returned.
        max_intermediate_points: Cap for ``"auto"``.
        max_refinements: Re-optimisation rounds with a raised safety margin when the
            sampled optimum fails certification.
        search_widening: How far beyond the span of its move each joint of an
            intermediate point may go [rad] (within the joint limits; ``math.inf``: the
            whole limits). Default ``SEARCH_WIDENING`` (1 rad).
        evaluation: ``"batched"`` (numpy over whole populations) or ``"reference"`` (one
            sample at a time with Pinocchio and Coal: the same fitness values, 100-1000x
            slower, except for candidates that overlap a box or cylinder, whose penetration
            Coal measures differently; for benchmarks and checks).

    Returns:
        A :class:`~ipoa.planning.result.Plan`; ``success`` is False (with the reason and the best
        attempt) when no certified collision-free motion was found.
    """
    started = time.perf_counter()
    if not isinstance(problem, Problem):
        raise InvalidInputError("problem", problem, "must be an ipoa.Problem")
    settings = PlanSettings(
        intermediate_points=intermediate_points,
        optimizer=optimizer,
        seed=seed,
        options=options,
        time_limit=time_limit,
        max_intermediate_points=max_intermediate_points,
        max_refinements=max_refinements,
        evaluation=evaluation,
        search_widening=search_widening,
    )
    return _plan(problem, settings, started)


def plan_with(problem: Problem, settings: PlanSettings) -> Plan:
    """:func:`plan` with its settings in one checked object (as a scene holds them)."""
    started = time.perf_counter()
    if not isinstance(problem, Problem):
        raise InvalidInputError("problem", problem, "must be an ipoa.Problem")
    if not isinstance(settings, PlanSettings):
        raise InvalidInputError("settings", settings, "must be an ipoa.PlanSettings")
    return _plan(problem, settings, started)


def _plan(problem: Problem, settings: PlanSettings, started: float) -> Plan:
    """The planning loop of :func:`plan` (``started``: its ``perf_counter`` at the call)."""
    s = settings
    n_spec, optimizer, seed, max_intermediate_points = s.intermediate_points, s.optimizer, s.seed, s.max_intermediate_points
    rng = make_rng(seed)
    deadline = Deadline(s.time_limit)

    box = search_box(problem, s.search_widening)

    def run(n: int, seed_ips: np.ndarray | None = None) -> _Attempt:
        return _attempt(problem, n, optimizer, s.options, rng, deadline, s.max_refinements, s.evaluation == "reference", box, seed_ips)

    def after_a_failed_direct_move() -> Iterator[_Attempt]:
        for n in [k for k in range(1, max_intermediate_points + 1) for _ in range(AUTO_TRIES)]:
            if deadline.expired():
                return
            yield run(n)
        if not deadline.expired():  # reached only when none of them was certified
            yield from _seeded_attempts(problem, max_intermediate_points, rng, deadline, box, run)

    attempts: list[_Attempt] = []
    if n_spec == "auto":
        direct = run(0)
        attempts.append(direct)
        if direct.valid:
            if not deadline.expired() and direct.fitness > 0:  # 0: start = goal, nothing to shorten
                one = run(1)
                attempts.append(one)
                if one.valid and one.fitness < direct.fitness * (1 - AUTO_IMPROVEMENT):
                    chosen = one
                else:
                    chosen = direct
            else:
                chosen = direct
        else:
            chosen = direct
            for attempt in after_a_failed_direct_move():
                attempts.append(attempt)
                if _better(attempt, chosen):
                    chosen = attempt
                if attempt.valid:
                    break
    else:
        chosen = run(n_spec)
        attempts.append(chosen)

    certificate = chosen.certificate  # made now if it waited (a direct move that collides, chosen when nothing is valid)
    evaluations, generations = sum(a.evaluations for a in attempts), sum(a.generations for a in attempts)
    kernels = kernels_wanted(problem)  # as now, whenever the metrics are read (one_shot may have ended)

    def metrics_of(measured: MotionMetrics, elapsed: float) -> PlanMetrics:
        return PlanMetrics(
            fitness=chosen.fitness,
            joint_variation=measured.joint_variation,
            ee_path_length=measured.ee_path_length,
            # The certificate samples densest where clearance is smallest: its minimum is
            # within its tolerance (1 mm) of the true one.
            min_clearance=min(measured.min_clearance, certificate.sampled_min_clearance),
            pair_clearances=measured.pair_clearances,
            duration_s=chosen.trajectory.duration,
            plan_time_s=elapsed,
            evaluations=evaluations,
            generations=generations,
        )

    def measure() -> MotionMetrics:
        return measure_motion(problem, chosen.trajectory, dt=PLAN_MEASURE_DT, kernels=kernels)

    success = certificate.valid
    pairs = problem.clearance_model.pairs
    if success:  # measured when the metrics are first read
        elapsed = time.perf_counter() - started
        message = _message(chosen, success, deadline, pairs, None)

        def measured_later() -> PlanMetrics:
            return metrics_of(measure(), elapsed)

    else:  # the message names the pair that collides: measured now
        measured = measure()
        message = _message(chosen, success, deadline, pairs, np.array(list(measured.pair_clearances.values())))
        metrics = metrics_of(measured, time.perf_counter() - started)

        def measured_later() -> PlanMetrics:
            return metrics

    return Plan(
        success=success,
        message=message,
        problem=problem,
        trajectory=chosen.trajectory,
        certificate=certificate,
        history=chosen.history,
        optimizer=optimizer,
        seed=int(seed) if not isinstance(seed, np.random.Generator) else None,
        refinements=chosen.refinements,
        _measure=measured_later,
    )


def _message(attempt: _Attempt, success: bool, deadline: Deadline, pairs: Sequence[ClearancePair], clearances: np.ndarray | None) -> str:
    """What happened, in one sentence (``clearances``: each pair's measured minimum [m], needed only
    for a failure).
    """
    c = attempt.certificate
    points = f"{attempt.n} intermediate point{'s' if attempt.n != 1 else ''}" + (" seeded by an RRT-Connect path" if attempt.seeded else "")
    if success and math.isinf(c.min_clearance_lower_bound):
        return f"collision-free with {points}: the scene has nothing to collide with (no obstacle, floor or self-collision pair)"
    if success:
        how = f"{c.intervals} intervals"
        if c.pair[0] == REACH_PAIR:  # the bound is the reach argument's (no interval needed for it)
            how = f"{c.pair[1]} is beyond the arm's reach" + (f"; {how}" if c.intervals else "")
        elif c.intervals == 0:  # nothing moves: the start's clearance
            how = "the arm does not move"
        return f"collision-free with {points}: clearance >= {c.min_clearance_lower_bound * 1000:.1f} mm proven over the whole motion ({how})"
    if not c.within_joint_limits:
        return f"no valid plan: the best attempt ({points}) leaves the joint limits"
    if not c.within_kinematic_limits:
        return f"no valid plan: the best attempt ({points}) exceeds the kinematic limits"
    reason = "time limit reached; " if deadline.expired() else ""
    if clearances is not None and len(clearances) and clearances.min() < 0:
        worst = pairs[int(np.argmin(clearances))]
        return (
            f"no collision-free plan found: {reason}the best attempt ({points}) collides: "
            f"{worst.body} and {worst.other} overlap by {-float(clearances.min()) * 1000:.1f} mm"
        )
    return (
        f"no certified plan found: {reason}the best attempt ({points}) could not be proven collision-free "
        f"(clearance bound {c.min_clearance_lower_bound * 1000:.1f} mm at {c.pair[0]}-{c.pair[1]})"
    )
