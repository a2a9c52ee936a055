"""A clearance certificate: a proven lower bound on clearance over continuous time.

Sampled checks (the paper's 25 points per leg, or any planner's collision checks at
discrete configurations) say nothing about the motion between samples. This module proves
a lower bound on every tracked clearance over the whole trajectory.

The argument, for one time interval ``I = [t0, t1]`` with midpoint ``tm``:

1. *Distance is 1-Lipschitz in the bodies' motion.* If every point of capsule ``A``'s axis
   moves by at most ``delta_A`` between ``tm`` and any ``t`` in ``I`` (and ``B``'s by at most
   ``delta_B``; 0 for a static obstacle), then for the clearance ``c`` of the pair
   ``c(t) >= c(tm) - delta_A - delta_B``. (The capsule is its axis swept by a ball, so its
   distance to anything changes no faster than its axis points move.)

2. *How far an axis point moves.* A point ``x`` on a link moves with the joints between the
   base and that link: ``xdot = sum_j qdot_j w_j x (x - o_j)`` (revolute ``j`` with unit axis
   ``w_j`` through ``o_j``) ``+ sum_j qdot_j w_j`` (prismatic). So
   ``|x(t) - x(tm)| <= sum_j V_j * max_{s in I} rho_j(s)`` (+ ``V_j`` for prismatic joints),
   where ``V_j = int_I |qdot_j|`` is joint ``j``'s total variation on ``I`` and ``rho_j(s)`` the
   distance of ``x`` from axis ``j`` at time ``s``. Joints ``1..j`` move axis ``j`` and ``x``
   together (joint ``j`` turns ``x`` about that very axis), so ``rho_j`` changes only through
   the joints after ``j``: ``rho_j(s) <= rho_j(tm) + sum_{i > j} V_i G_i``, where ``G_i`` bounds
   the distance from ``o_i`` to ``x`` in every configuration (the sum of the fixed distances
   between consecutive joint origins from ``i`` to ``x``'s link, plus ``x``'s offset in that
   link, plus the full travel of prismatic joints in between; triangle inequality).
   Every point of a segment moves at most as much as one of its two end points (it is their
   convex combination), so ``delta_A`` is the larger of the two end points' bounds.

3. ``V_j`` is exact: each leg is a polynomial, so ``V_j`` is the sum of ``|q_j|`` differences
   between the interval's ends and the roots of ``qdot_j`` inside it.

The clearance at ``tm`` comes from the closed forms of :mod:`ipoa.collision.clearance` (capsule-sphere,
-box, -capsule and -floor exact; capsule-cylinder certified to 1e-13 m); 1e-9 m is subtracted
for rounding.

4. *The link geometry itself (the exact level, URDF arms).* Where a pair's capsule bound is
   below ``EXACT_BELOW`` (1 cm) on an interval, the proof also bounds the clearance of the link's own
   collision geometry (:mod:`ipoa.collision.exact`: meshes as convex hulls, primitives as themselves),
   and keeps the larger of the two bounds. Any point ``x`` of that geometry is ``p + u``
   with ``p`` a point of the capsule's axis fixed in the link and ``|u| <= r_G``, the
   largest distance of the geometry from the axis (at most the capsule's radius: every
   vertex is inside the capsule, checked when the arm is loaded). Then
   ``|x(t) - x(tm)| <= |p(t) - p(tm)| + |u| theta``, where ``theta``, the angle the link
   turns between ``tm`` and ``t``, is at most ``sum_j V_j`` over the revolute joints between
   the base and the link (the link's angular velocity is ``sum_j qdot_j w_j``). So the
   geometry moves by at most ``delta_A + r_G sum_j V_j``, and its clearance at ``t`` is at
   least its exact distance at ``tm`` (Coal, GJK/EPA on convex shapes) minus that (minus the
   other body's, for a self-collision pair) minus ``EXACT_SLACK`` (1e-7 m) for GJK's
   rounding. Assumptions: the kinematic model is exact (the Pinocchio model is the robot),
   the collision geometry is rigid in its link, and a mesh stands for its convex hull (a
   hull encloses its mesh, so the mesh is at least as clear). The sampled clearance of such
   a pair is its exact distance.

Branch and bound: each leg starts as ``samples_per_leg - 1`` intervals; every interval whose
bound is more than ``tolerance`` below the smallest clearance sampled so far is split (into
2 to 16 pieces, as many as its motion bound suggests are needed), until none is (then the
certified minimum is within ``tolerance`` of the sampled one), a sample is found in
collision (then no bound >= 0 can exist), or ``max_intervals`` is reached. The certificate also
checks the joint limits over continuous time (exact, from the
same roots) and the kinematic limits (closed-form peaks).
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np

from ..collision.exact import EXACT_SLACK, ExactModel
from ..errors import InvalidInputError
from ..model.arm import Arm
from ..model.kinematics import ChainKinematics
from ..validation import check_integer, check_positive
from .fitness import compute_configuration_clearances, kernels_wanted
from .problem import Problem
from .trajectory import Trajectory, sample_fractions

__all__ = [
    "Certificate",
    "certify",
    "collides_at_a_sample",
    "DEFAULT_GAP_TOLERANCE",
    "DEFAULT_MAX_INTERVALS",
    "EXACT_BELOW",
    "PROVEN_OVERLAP",
    "REACH_PAIR",
]

DEFAULT_GAP_TOLERANCE = 1e-3
"""Largest accepted gap [m] between the certified and the sampled minimum clearance."""
DEFAULT_MAX_INTERVALS = 200_000
"""Most intervals the proof may use before it reports the bound it has."""

_SLACK = 1e-9  # [m] rounding allowance of the closed-form distances
PROVEN_OVERLAP = 1e-3
"""Overlap [m] of the link geometry at one configuration of a motion that
:func:`collides_at_a_sample` takes as proof that the motion collides (far beyond the
rounding of any distance here, and of Coal's depths)."""
REACH_PAIR = "any capsule (reach)"
"""``Certificate.pair[0]`` when the bound is the reach argument's: an obstacle beyond the
arm's reach (``ClearanceModel.unreachable``, ``pair[1]`` its label) is clear of every
configuration, and is the closest thing to the motion."""
EXACT_BELOW = 0.01
"""Capsule bound [m] under which an (interval, pair) element also gets the exact level's
bound (URDF arms): the sampled minimum is then the link geometry's wherever it is below this."""


@dataclass(frozen=True)
class Certificate:
    """A proof about a trajectory's continuous-time clearance and limits.

    Attributes:
        min_clearance_lower_bound: Proven lower bound on every tracked clearance over the
            whole motion [m] (+inf when nothing is tracked).
        pair: The pair of bodies where the bound is smallest.
        leg: The leg (0-based) where it is smallest.
        interval: The time interval [s], from the start of the motion, where it is smallest.
        intervals: How many time intervals the proof used.
        sampled_min_clearance: Smallest clearance actually observed at the intervals'
            midpoints [m]: the true minimum lies between the two numbers (with the exact
            level, the link geometry's wherever a capsule's bound is under ``EXACT_BELOW``).
        within_joint_limits: The motion stays inside the joint limits at every instant.
        within_kinematic_limits: Peak velocity, acceleration and jerk stay within limits.
        complete: False when ``max_intervals`` stopped the refinement early.
        geometry: What the bound is about: ``"capsules"``, or ``"capsules+meshes"`` when the
            exact level (the URDF's collision geometry, :mod:`ipoa.collision.exact`) was used where the
            capsules were too coarse.
    """

    min_clearance_lower_bound: float
    pair: tuple[str, str]
    leg: int
    interval: tuple[float, float]
    intervals: int
    sampled_min_clearance: float
    within_joint_limits: bool
    within_kinematic_limits: bool
    complete: bool = True
    geometry: str = "capsules"

    @property
    def collision_free(self) -> bool:
        """Whether clearance is proven non-negative over the whole motion."""
        return self.min_clearance_lower_bound >= 0.0

    @property
    def valid(self) -> bool:
        """Collision-free and within joint and kinematic limits, all proven."""
        return self.collision_free and self.within_joint_limits and self.within_kinematic_limits

    @property
    def gap(self) -> float:
        """Sampled minus certified minimum clearance [m]."""
        return self.sampled_min_clearance - self.min_clearance_lower_bound

    def to_data(self) -> dict:
        """The result file's ``certificate`` entry (see ``docs/scene-format.md``)."""
        bound = self.min_clearance_lower_bound
        geometry = {} if self.geometry == "capsules" else {"geometry": self.geometry}  # read by the preview's legend
        return {
            "min_clearance_lower_bound": bound if math.isfinite(bound) else None,
            "pair": list(self.pair),
            "leg": self.leg,
            "interval": list(self.interval),
            "intervals": self.intervals,
            **geometry,
        }


def _turning_points(trajectory: Trajectory) -> np.ndarray:
    """Roots of each leg's joint velocities inside the leg, shape ``(legs, dof, 4)``,
    padded with 0 (a padded entry clips to an interval end and adds nothing). Rest-to-rest
    legs are monotone in every joint: no roots inside.
    """
    legs, _, dof = trajectory.coefficients.shape
    out = np.zeros((legs, dof, 4))
    if trajectory.style == "stop":
        return out
    for k in range(legs):
        T = float(trajectory.durations[k])
        for j in range(dof):
            c = trajectory.coefficients[k, :, j]
            velocity = np.array([c[1], 2 * c[2], 3 * c[3], 4 * c[4], 5 * c[5]])
            if np.all(np.abs(velocity) < 1e-300):
                continue
            roots = np.polynomial.Polynomial(velocity).roots()
            real = sorted(r.real for r in roots if abs(r.imag) < 1e-9 and 0.0 < r.real < T)
            out[k, j, : len(real)] = real[:4]
    return out


def _evaluate(coefficients: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Joint values of legs with ``coefficients (M, 6, dof)`` at local times ``t (M, K)``,
    shape ``(M, K, dof)``.
    """
    c = coefficients[:, None, :, :]
    tt = t[..., None]
    q = c[:, :, 5]
    for k in (4, 3, 2, 1, 0):
        q = q * tt + c[:, :, k]
    return q


def _evaluate_per_joint(coefficients: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Joint ``j`` of legs ``(M, 6, dof)`` at per-joint times ``t (M, dof, K)``, shape ``(M, dof, K)``."""
    c = coefficients.transpose(0, 2, 1)[:, :, None, :]  # (M, dof, 1, 6)
    q = c[..., 5]
    for k in (4, 3, 2, 1, 0):
        q = q * t + c[..., k]
    return q


_levers: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # Arm -> _arm_levers(arm)


def _arm_levers(arm: Arm) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """What the motion bounds need of the arm alone, computed once per arm (it is frozen):
    ``(point_joint (2C,), depends (2C, depth), prismatic (depth,), lever (2C, depth))``.

    End points ``0..C-1`` are the capsules' a, ``C..2C-1`` their b (the arm's point order);
    ``point_joint[e]`` is the joint end point ``e`` is rigid in, ``depends[e, j]`` whether
    it moves with joint ``j`` (0-based), and ``lever[e, j]`` how far one unit of joint
    ``j``'s motion can move it: ``G[e, j]`` (a bound on ``|x_e - o_j|`` over all
    configurations) for a revolute joint, 1 for a prismatic one, 0 for joints that do not
    move it.
    """
    levers = _levers.get(arm)
    if levers is None:
        kin = arm.kinematics
        depth = kin.depth
        C = len(arm.capsules)
        point_joint = kin.point_joints[: 2 * C]
        depends = np.arange(depth)[None, :] < point_joint[:, None]
        offsets = kin.joint_offsets[:depth]
        travel = np.where(kin.prismatic[:depth], np.maximum(np.abs(arm.lower[:depth]), np.abs(arm.upper[:depth])), 0.0)
        link = offsets + travel
        G = np.zeros((2 * C, depth))
        local = kin.point_offsets[: 2 * C]
        for e in range(2 * C):
            m = point_joint[e]
            for i in range(m):
                G[e, i] = link[i + 1 : m].sum() + local[e]
        prismatic = kin.prismatic[:depth]
        lever = np.where(prismatic[None, :], 1.0, G) * depends
        for array in (point_joint, depends, prismatic, lever):
            array.setflags(write=False)
        levers = _levers[arm] = (point_joint, depends, prismatic, lever)
    return levers


_turns: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # ExactModel -> _exact_levers(...)


def _exact_levers(exact: ExactModel, kin: ChainKinematics) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """What step 4 needs of an exact level alone, once per exact model: ``(v_depth, turns
    (C, v_depth), rotation_lever (C,), pair_capsules (P, 2))``: how many joints' variations
    it reads, which revolute joints turn each capsule's link, how far (per radian) its
    geometry lies from the capsule's axis [m], and each pair's capsules.
    """
    levers = _turns.get(exact)
    if levers is None:
        geometry = exact.geometry
        v_depth = max(kin.depth, int(geometry.frame_joints.max()))
        turns = (np.arange(v_depth)[None, :] < geometry.frame_joints[:, None]) & ~kin.prismatic[None, :v_depth]
        turns.setflags(write=False)
        levers = _turns[exact] = (v_depth, turns, geometry.rotation_lever, exact.model.pair_capsules)
    return levers


class _Bounder:
    """Everything about the problem and trajectory that does not change between intervals."""

    def __init__(self, problem: Problem, trajectory: Trajectory, exact_below: float = 0.0) -> None:
        self.problem = problem
        self.trajectory = trajectory
        arm = problem.arm
        self.model = problem.clearance_model
        kin = arm.kinematics
        self.kin = kin
        self.depth = kin.depth
        self.n_capsules = len(arm.capsules)
        self.point_joint, self.depends, self.prismatic, self.lever = _arm_levers(arm)
        self.turning = _turning_points(trajectory)
        # The exact level: which revolute joints turn each capsule's link, and how far
        # (per radian) its geometry lies from the capsule's axis.
        self.exact = problem.exact_model
        self.exact_below = float(exact_below)
        self.v_depth = self.depth
        if self.exact is not None:
            self.v_depth, self.turns, self.rotation_lever, self.pair_capsules = _exact_levers(self.exact, kin)

    def bound(self, leg: np.ndarray, t0: np.ndarray, t1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-interval lower bounds and midpoint clearances, both of shape ``(M, n_pairs)``."""
        if kernels_wanted(self.problem):
            from .compiled import bound_intervals, exact_bounds  # the same numbers from numba; imports numba, so only here

            lower, clearance, q_mid, V_all, elements = bound_intervals(self, leg, t0, t1)
            if self.exact is not None and len(elements):  # the link geometry where the capsule bound is low
                m, k = np.divmod(elements, lower.shape[1])
                exact_bounds(self, lower, clearance, elements, self.exact.compute(q_mid[m], k), self._spin(V_all))
            return lower, clearance
        q_mid, V_all = self._midpoints_and_variation(leg, t0, t1)
        V = V_all[:, : self.depth]
        points, origins, axes = self.kin.compute_points_and_axes(q_mid)
        C = self.n_capsules
        ends = points[:, : 2 * C]  # (M, 2C, 3)
        segments = np.stack([ends[:, :C], ends[:, C:]], axis=2)
        clearance = self.model.compute(segments)  # (M, P)
        # Distance of every end point from every joint axis at tm: |(x_e - o_j) x w_j|,
        # component by component (shape (M, 2C, depth); np.cross is 2.4x slower).
        rx, ry, rz = (ends[:, :, None, i] - origins[:, None, :, i] for i in range(3))
        wx, wy, wz = (axes[:, None, :, i] for i in range(3))
        cx, cy, cz = ry * wz - rz * wy, rz * wx - rx * wz, rx * wy - ry * wx
        rho = np.sqrt(cx * cx + cy * cy + cz * cz)
        # Growth of rho_j through the joints after j: sum_{i > j, i moves e} V_i G[e, i].
        growth = V[:, None, :] * self.lever[None]  # (M, 2C, depth)
        after = np.cumsum(growth[:, :, ::-1], axis=2)[:, :, ::-1] - growth
        lever = np.where(self.prismatic[None, None, :], 1.0, rho + after)
        delta_end = (V[:, None, :] * lever * self.depends[None]).sum(axis=2)  # (M, 2C)
        delta = np.maximum(delta_end[:, :C], delta_end[:, C:])  # (M, C)
        pc = self.model.pair_capsules
        delta_pair = np.where(pc[:, 0] >= 0, delta[:, np.maximum(pc[:, 0], 0)], 0.0)
        delta_pair = delta_pair + np.where(pc[:, 1] >= 0, delta[:, np.maximum(pc[:, 1], 0)], 0.0)
        lower = clearance - delta_pair - _SLACK
        if self.exact is not None:
            self._exact_bound(q_mid, V_all, delta_pair, lower, clearance)
        return lower, clearance

    def _midpoints_and_variation(self, leg: np.ndarray, t0: np.ndarray, t1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The configurations at the intervals' midpoints ``(M, dof)`` [rad] and the total
        variation of every joint the bounds use on ``[t0, t1]`` ``(M, v_depth)`` [rad] (exact:
        the legs are polynomials, split at their velocity roots).
        """
        coefficients = self.trajectory.coefficients[leg]  # (M, 6, dof)
        tm = 0.5 * (t0 + t1)
        q_mid = _evaluate(coefficients, tm[:, None])[:, 0]
        v_depth = self.v_depth
        breaks = np.concatenate(
            [
                np.broadcast_to(t0[:, None, None], (len(t0), v_depth, 1)),
                np.clip(self.turning[leg, :v_depth], t0[:, None, None], t1[:, None, None]),
                np.broadcast_to(t1[:, None, None], (len(t0), v_depth, 1)),
            ],
            axis=2,
        )
        breaks.sort(axis=2)
        values = _evaluate_per_joint(coefficients[:, :, :v_depth], breaks)
        return q_mid, np.abs(np.diff(values, axis=2)).sum(axis=2)

    def _exact_bound(self, q_mid: np.ndarray, V: np.ndarray, delta_pair: np.ndarray, lower: np.ndarray, clearance: np.ndarray) -> None:
        """Step 4 of the module docstring, in place: for every (interval, pair) element
        whose capsule bound in ``lower`` is below ``exact_below`` and whose pair has an exact
        level, the exact distance at the midpoint goes into ``clearance`` and the larger of
        the two bounds into ``lower`` (all elements in one batch). The compiled path does
        the same in :func:`~ipoa.planning.compiled.bound_intervals` and
        :func:`~ipoa.planning.compiled.exact_bounds`.
        """
        m, k = np.nonzero((lower < self.exact_below) & self.exact.covered_pairs)
        if not len(m):
            return
        distance = self.exact.compute(q_mid[m], k)
        spin = self._spin(V)
        pc = self.pair_capsules[k]
        extra = spin[m, pc[:, 0]] + np.where(pc[:, 1] >= 0, spin[m, np.maximum(pc[:, 1], 0)], 0.0)
        bound = distance - delta_pair[m, k] - extra - EXACT_SLACK
        lower[m, k] = np.maximum(lower[m, k], bound)
        clearance[m, k] = distance

    def _spin(self, V: np.ndarray) -> np.ndarray:
        """How far each capsule's geometry can move beyond its axis on each interval, ``(M, C)``
        [m]: r_G times the angle its link can turn (the sum of its revolute joints'
        variations ``V (M, v_depth)`` [rad]).
        """
        return (V @ self.turns.T) * self.rotation_lever


def _limits_hold(problem: Problem, trajectory: Trajectory, turning: np.ndarray, compiled: bool = False) -> bool:
    """Joint limits over continuous time: extremes at leg ends and velocity roots (with
    ``compiled``, :func:`~ipoa.kernels.compiled.joint_limits_hold`: the same values, one call).
    """
    arm = problem.arm
    if compiled:
        from ..kernels.compiled import joint_limits_hold  # imports numba, so only here

        # Writable copies: a read-only array (the frozen trajectory's, the arm's) is another numba signature.
        arrays = (np.array(x, dtype=np.float64, order="C") for x in (trajectory.coefficients, turning, trajectory.durations, arm.lower, arm.upper))
        return bool(joint_limits_hold(*arrays))
    legs = trajectory.coefficients.shape[0]
    times = np.concatenate([np.zeros((legs, arm.dof, 1)), turning, trajectory.durations[:, None, None] * np.ones((legs, arm.dof, 1))], axis=2)
    values = _evaluate_per_joint(trajectory.coefficients, times)
    lower = arm.lower[None, :, None] - 1e-9
    upper = arm.upper[None, :, None] + 1e-9
    return bool(np.all(values >= lower) and np.all(values <= upper))


def collides_at_a_sample(problem: Problem, trajectory: Trajectory) -> bool:
    """Whether ``trajectory`` provably collides: at the paper's sample (``samples_per_leg``
    a leg) where the capsules overlap most, some pair's clearance (the link geometry's
    where the exact level covers the pair, else the capsules') is below
    ``-PROVEN_OVERLAP``.

    Then no certificate of it is valid: every interval's bound is at most the clearance
    anywhere in it (the module docstring), the intervals cover the motion however far
    :func:`certify` refines them, so its bound is negative. A cheap test (one batch of
    capsule clearances and one or a few exact distances at one configuration); False says
    nothing.
    """
    model = problem.clearance_model
    duration = trajectory.duration
    if not model.n_pairs or not duration > 0:
        return False
    local = trajectory.durations[:, None] * sample_fractions(problem.samples_per_leg)  # (legs, samples) [s]
    q = _evaluate(trajectory.coefficients, local).reshape(-1, problem.dof)
    capsules = compute_configuration_clearances(problem, q)
    s = int(np.argmin(capsules.min(axis=1)))
    clearance = capsules[s]
    exact = problem.exact_model
    if exact is None:  # the capsules are the geometry
        return bool(clearance.min() < -PROVEN_OVERLAP)
    # The geometry lies inside its capsules: only pairs whose capsules overlap can overlap;
    # uncovered pairs are their capsules. The deepest covered pair first, then the others.
    uncovered = clearance[~exact.covered_pairs]
    if len(uncovered) and uncovered.min() < -PROVEN_OVERLAP:
        return True
    pairs = np.flatnonzero((clearance < -PROVEN_OVERLAP) & exact.covered_pairs)
    pairs = pairs[np.argsort(clearance[pairs], kind="stable")]
    for chosen in (pairs[:1], pairs[1:]):
        if len(chosen) and exact.compute(np.repeat(q[s : s + 1], len(chosen), axis=0), chosen).min() < -PROVEN_OVERLAP:
            return True
    return False


def certify(
    problem: Problem,
    trajectory: Trajectory,
    tolerance: float = DEFAULT_GAP_TOLERANCE,
    max_intervals: int = DEFAULT_MAX_INTERVALS,
    initial_intervals_per_leg: int | None = None,
) -> Certificate:
    """Prove a lower bound on the clearance of ``trajectory`` over continuous time.

    Args:
        problem: The problem (arm, obstacles, margins) the trajectory is for.
        trajectory: The motion.
        tolerance: Refine until the certified minimum is within this of the sampled
            minimum [m].
        max_intervals: Stop refining (``complete=False``) beyond this many intervals.
        initial_intervals_per_leg: Starting partition; default ``samples_per_leg - 1``.

    Obstacles out of the arm's reach are not tracked by the clearance model; their bound
    from the reach argument (``ClearanceModel.unreachable``) holds for every configuration,
    and the certificate reports it when it is the smallest.
    """
    import dataclasses

    if not isinstance(problem, Problem):
        raise InvalidInputError("problem", problem, "must be an ipoa.Problem")
    if not isinstance(trajectory, Trajectory):
        raise InvalidInputError("trajectory", trajectory, "must be an ipoa.Trajectory (a plan's .trajectory)")
    tolerance = check_positive(tolerance, "tolerance", unit="m")
    max_intervals = check_integer(max_intervals, "max_intervals", 1)
    if initial_intervals_per_leg is not None:
        initial_intervals_per_leg = check_integer(initial_intervals_per_leg, "initial_intervals_per_leg", 1)
    certificate = _certify_tracked(problem, trajectory, tolerance, max_intervals, initial_intervals_per_leg)
    unreachable = problem.clearance_model.unreachable
    if unreachable:
        label, bound = min(unreachable, key=lambda item: item[1])
        if bound < certificate.min_clearance_lower_bound:
            certificate = dataclasses.replace(
                certificate, min_clearance_lower_bound=bound, pair=(REACH_PAIR, label), leg=0, interval=(0.0, trajectory.duration)
            )
    return certificate


def _certify_tracked(
    problem: Problem, trajectory: Trajectory, tolerance: float, max_intervals: int, initial_intervals_per_leg: int | None
) -> Certificate:
    """:func:`certify` for the pairs the clearance model tracks."""
    bounder = _Bounder(problem, trajectory, exact_below=max(EXACT_BELOW, tolerance))
    pairs = problem.clearance_model.pairs
    geometry = "capsules" if problem.exact_model is None else "capsules+meshes"
    compiled = kernels_wanted(problem)
    within_joint = _limits_hold(problem, trajectory, bounder.turning, compiled)
    within_kinematic = trajectory.peaks().within_limits
    starts = trajectory.leg_start_times
    moving_legs = [k for k in range(trajectory.n_legs) if trajectory.durations[k] > 0]
    if not pairs or not moving_legs:
        if pairs:  # nothing moves: the clearance is that of the start
            exact = problem.exact_model
            c = (problem.clearance_model if exact is None else exact).compute_reference(trajectory.waypoints[0])
            k = int(np.argmin(c))
            return Certificate(
                float(c[k]), (pairs[k].body, pairs[k].other), 0, (0.0, 0.0), 0, float(c[k]), within_joint, within_kinematic, True, geometry
            )
        return Certificate(math.inf, ("", ""), 0, (0.0, trajectory.duration), 0, math.inf, within_joint, within_kinematic, True, geometry)
    n0 = initial_intervals_per_leg or max(problem.samples_per_leg - 1, 1)
    leg = np.repeat(moving_legs, n0)
    fractions = np.tile(np.arange(n0), len(moving_legs))
    T = trajectory.durations[leg]
    t0, t1 = fractions * T / n0, (fractions + 1) * T / n0
    worst = None  # (bound, pair, leg, t0, t1) of the kept interval with the smallest bound (the first of equals)
    done = 0  # intervals kept so far
    sampled_min = math.inf
    complete = True
    rounds = None
    if compiled:
        from ..kernels.compiled import refine_intervals as rounds  # the loop below, one kernel call a round (the same bits)
    while len(leg):
        lb, clearance = bounder.bound(leg, t0, t1)
        sampled_min = min(sampled_min, float(clearance.min()))
        if rounds is not None:
            pieces, kept, i, interval_bound, pair_index, next_leg, next_t0, next_t1 = rounds(
                lb, clearance, leg, t0, t1, sampled_min, tolerance, max_intervals - done
            )
            if i >= 0 and (worst is None or interval_bound < worst[0]):
                worst = (float(interval_bound), int(pair_index), int(leg[i]), float(t0[i]), float(t1[i]))
            done += kept
            complete = complete and pieces >= 0
            if pieces <= 0:
                break
            leg, t0, t1 = next_leg, next_t0, next_t1
            continue
        rows = np.arange(len(leg))
        pair_idx = lb.argmin(axis=1)
        interval_lb = lb[rows, pair_idx]
        target = sampled_min - tolerance
        refine = interval_lb < target
        if sampled_min < 0:  # a sample collides: no non-negative bound exists, stop here
            refine[:] = False
        n_refine = int(np.count_nonzero(refine))
        if n_refine:
            # Pieces per refined interval: the motion bound shrinks about linearly with the
            # width, so aim each piece's bound at the room between its clearance and the target.
            interval_clearance = clearance[rows, pair_idx][refine]
            motion = interval_clearance - interval_lb[refine]
            room = np.maximum(interval_clearance - target, 1e-12)
            counts = np.clip(np.ceil(1.5 * motion / room), 2, 16).astype(int)
            if done + len(leg) + int(counts.sum()) - n_refine > max_intervals:
                complete = False
                n_refine = 0
        if n_refine:
            kept = np.flatnonzero(~refine)
            i = int(kept[interval_lb[kept].argmin()]) if len(kept) else -1
        else:
            kept, i = leg, int(interval_lb.argmin())
        if i >= 0 and (worst is None or interval_lb[i] < worst[0]):
            worst = (float(interval_lb[i]), int(pair_idx[i]), int(leg[i]), float(t0[i]), float(t1[i]))
        done += len(kept)
        if not n_refine:  # every interval is kept: this round is the last
            break
        parent = np.repeat(np.arange(n_refine), counts)  # index of each piece's interval
        index = np.arange(len(parent)) - np.repeat(np.cumsum(counts) - counts, counts)  # piece number within it
        lo, hi = t0[refine][parent], t1[refine][parent]
        leg = leg[refine][parent]
        t0 = lo + (hi - lo) * index / counts[parent]
        t1 = np.where(index == counts[parent] - 1, hi, lo + (hi - lo) * (index + 1) / counts[parent])
    bound, worst_pair, k, worst_t0, worst_t1 = worst
    pair = pairs[worst_pair]
    return Certificate(
        min_clearance_lower_bound=bound,
        pair=(pair.body, pair.other),
        leg=k,
        interval=(float(starts[k] + worst_t0), float(starts[k] + worst_t1)),
        intervals=done,
        sampled_min_clearance=sampled_min,
        within_joint_limits=within_joint,
        within_kinematic_limits=within_kinematic,
        complete=complete,
        geometry=geometry,
    )
