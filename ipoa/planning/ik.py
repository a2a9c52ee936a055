"""Pose goals: joint values for an end-effector pose, by inverse kinematics.

A pose goal gives where the tip frame (:attr:`ipoa.Arm.tip`) should be: a position
[m] in the robot's base (world) frame and, optionally, an orientation as a unit quaternion
in ROS/MoveIt order ``(x, y, z, w)``. Without an orientation only the tip point's position
is constrained (the only meaningful goal for ``ipoa6``, whose tip is the wrist centre).

:func:`solve_pose` finds joint values for such a goal by damped least squares on the arm's
Pinocchio model, from several starts, and keeps the collision-free solution nearest to the
start configuration; :func:`goal_from_pose` reads the scene file's ``goal_pose`` key and
calls it. A pose that no start reaches, or reaches only in collision, raises
:class:`~ipoa.errors.UnreachablePoseError`.

Example::

    arm = ipoa.load_arm("ipoa6")
    goal = solve_pose(arm, [0.3, 0.2, 0.5], start=[-1.2, 0.5, -2.3, 0.3, 0.4, 0.0])
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..collision.clearance import ClearanceModel
from ..collision.exact import ExactModel
from ..errors import InvalidInputError, UnknownNameError, UnreachablePoseError, format_value
from ..model.arm import Arm
from ..model.kinematics import find_frame_id
from ..model.obstacles import Box, Cylinder, Floor, Obstacle, Sphere, quaternion_to_matrix, unit_quaternion
from ..robots.loading import load_arm
from ..validation import check_integer, check_positive, check_vector, is_number, make_rng

__all__ = [
    "PoseGoal",
    "solve_pose",
    "goal_from_pose",
    "GOAL_POSE_KEYS",
    "DEFAULT_ATTEMPTS",
    "DEFAULT_POSITION_TOLERANCE",
    "DEFAULT_ANGULAR_TOLERANCE",
    "DEFAULT_MAX_ITERATIONS",
    "DEFAULT_DAMPING",
    "DEFAULT_MAX_STEP",
]

GOAL_POSE_KEYS = ("position", "orientation")
"""The keys a scene's ``goal_pose`` object may have."""
DEFAULT_ATTEMPTS = 16
"""Starts tried by :func:`solve_pose`: the start configuration, then random ones."""
DEFAULT_POSITION_TOLERANCE = 1e-6
"""Position error at which a solution counts as converged [m]."""
DEFAULT_ANGULAR_TOLERANCE = 1e-5
"""Orientation error at which a solution counts as converged [rad]."""
DEFAULT_MAX_ITERATIONS = 200
"""Damped least-squares iterations per start."""
DEFAULT_DAMPING = 1e-2
"""Initial damping ``lambda`` of the least-squares step [m or rad, as the error]."""
DEFAULT_MAX_STEP = 0.5
"""Largest change of any joint in one iteration [rad or m]."""
_MIN_DAMPING = 1e-6  # damping never drops below this
_STALL_WINDOW = 10  # an attempt stops when, over this many iterations,
_STALL_DECREASE = 1e-3  # |e|^2 fell by less than this fraction
_MAX_DAMPING = 1e6  # an attempt stops when the damping has to grow beyond this
_AT_LIMIT = 1e-12  # [rad or m]: a joint this close to a limit counts as on it


@dataclass(frozen=True, eq=False)
class PoseGoal:
    """Where the arm's tip frame should be.

    Attributes:
        position: Position of the tip frame's origin in the world frame [m], shape ``(3,)``.
        orientation: Orientation of the tip frame as a unit quaternion ``(x, y, z, w)``
            (ROS order), normalised; None to constrain the position only.
    """

    position: np.ndarray
    orientation: np.ndarray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", check_vector(self.position, "position", 3))
        if self.orientation is not None:
            object.__setattr__(self, "orientation", unit_quaternion(self.orientation, "orientation"))

    @classmethod
    def from_data(cls, data: Any, field: str = "goal_pose") -> PoseGoal:
        """A pose goal from its scene-file form ``{"position": [x, y, z], "orientation":
        [qx, qy, qz, qw]}`` (``orientation`` optional; ``null`` means none).

        Raises:
            UnknownNameError: A key other than ``position`` and ``orientation``.
            InvalidInputError: Not an object, no ``position``, or a bad value; ``field``
                prefixes the name of the offending entry (``goal_pose.orientation``).
        """
        if not isinstance(data, Mapping):
            raise InvalidInputError(field, data, 'must be an object {"position": [x, y, z], "orientation": [qx, qy, qz, qw]}')
        for key in data:
            if key not in GOAL_POSE_KEYS:
                raise UnknownNameError(f"{field}.{key}", key, GOAL_POSE_KEYS, "key for goal_pose")
        if "position" not in data:
            raise InvalidInputError(f"{field}.position", None, "missing (a goal_pose needs a position [x, y, z] in metres)")
        try:
            return cls(data["position"], data.get("orientation"))
        except InvalidInputError as err:
            raise err.renamed(f"{field}.{err.field}") from None

    @property
    def rotation(self) -> np.ndarray | None:
        """Rotation matrix of the goal orientation in the world frame, or None."""
        return None if self.orientation is None else quaternion_to_matrix(self.orientation)

    def describe(self) -> str:
        """The pose in one short phrase, for messages."""
        text = f"position {format_value(np.round(self.position, 6))} m"
        if self.orientation is not None:
            text += f", orientation {format_value(np.round(self.orientation, 6))} (x, y, z, w)"
        return text


@dataclass(frozen=True)
class _Attempt:
    """The outcome of one damped least-squares run."""

    q: np.ndarray
    position_error: float  # [m]
    orientation_error: float  # [rad]
    converged: bool


class _Solver:
    """Damped least squares for one arm and one pose goal (see :func:`solve_pose`)."""

    def __init__(
        self, arm: Arm, goal: PoseGoal, tolerance: float, angular_tolerance: float, max_iterations: int, damping: float, max_step: float
    ) -> None:
        self.arm = arm
        self.model = arm.model
        self.data = arm.model.createData()
        self.frame = find_frame_id(arm.model, arm.tip)
        self.position = np.array(goal.position)
        self.rotation = goal.rotation
        self.tolerance = tolerance
        self.angular_tolerance = angular_tolerance
        self.max_iterations = max_iterations
        self.damping = damping
        self.max_step = max_step
        self.lower = np.array(arm.lower)
        self.upper = np.array(arm.upper)
        # One Pinocchio coordinate per joint (no cos/sin pairs): joint values are the configuration.
        self.direct = arm.model.nq == arm.dof

    def configuration(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio configuration of joint values ``q``."""
        return q if self.direct else self.arm.to_pinocchio(q)

    def residual(self, q: np.ndarray) -> tuple[np.ndarray, float, float, np.ndarray | None]:
        """Error vector ``goal - current`` (position [m], then rotation vector [rad] in the
        world frame), its position and angle norms, and the rotation error matrix.
        """
        pin.forwardKinematics(self.model, self.data, self.configuration(q))
        placement = pin.updateFramePlacement(self.model, self.data, self.frame)
        e_position = self.position - placement.translation
        if self.rotation is None:
            return e_position, math.sqrt(float(e_position @ e_position)), 0.0, None
        r_error = self.rotation @ placement.rotation.T  # takes the current orientation to the goal
        e_rotation = pin.log3(r_error)
        position_error = math.sqrt(float(e_position @ e_position))
        orientation_error = math.sqrt(float(e_rotation @ e_rotation))
        return np.concatenate([e_position, e_rotation]), position_error, orientation_error, r_error

    def jacobian(self, q: np.ndarray, r_error: np.ndarray | None) -> np.ndarray:
        """Derivative of the error's negative, ``-d e / d q``, shape ``(3 or 6, dof)``."""
        J = pin.computeFrameJacobian(self.model, self.data, self.configuration(q), self.frame, pin.LOCAL_WORLD_ALIGNED)
        if r_error is None:
            return J[:3]
        # R_err = R_goal R^T; turning the tip by a world rotation d_theta moves R_err by
        # exp(-d_theta) on its right, so d log3(R_err) = -Jlog3(R_err) d_theta.
        return np.vstack([J[:3], pin.Jlog3(r_error) @ J[3:]])

    def converged(self, position_error: float, orientation_error: float) -> bool:
        return position_error <= self.tolerance and orientation_error <= self.angular_tolerance

    def step(self, J: np.ndarray, e: np.ndarray, lam: float) -> np.ndarray:
        """The damped least-squares step ``argmin |J dq - e|^2 + lam^2 |dq|^2``."""
        m, n = J.shape
        try:
            if m <= n:  # J^T (J J^T + lam^2 I)^-1 e
                return J.T @ np.linalg.solve(J @ J.T + lam * lam * np.eye(m), e)
            return np.linalg.solve(J.T @ J + lam * lam * np.eye(n), J.T @ e)
        except np.linalg.LinAlgError:  # singular J and a damping too small to help
            return np.linalg.lstsq(np.vstack([J, lam * np.eye(n)]), np.concatenate([e, np.zeros(n)]), rcond=None)[0]

    def run(self, q0: np.ndarray) -> _Attempt:
        """Levenberg-Marquardt style damped least squares from ``q0``, clamped to the limits."""
        q = np.clip(np.array(q0, dtype=float), self.lower, self.upper)
        e, ep, er, r_error = self.residual(q)
        cost = float(e @ e)
        lam = self.damping
        checkpoint = cost
        for iteration in range(1, self.max_iterations + 1):
            if self.converged(ep, er):
                break
            J = self.jacobian(q, r_error)
            free = np.ones(len(q), dtype=bool)
            dq = self.step(J, e, lam)
            # Joints on a limit that the step would push further are taken out of the
            # least-squares problem, so that the others make up for them.
            blocked = ((q <= self.lower + _AT_LIMIT) & (dq < 0)) | ((q >= self.upper - _AT_LIMIT) & (dq > 0))
            while blocked.any() and blocked.sum() < free.sum():
                free &= ~blocked
                dq = np.zeros(len(q))
                dq[free] = self.step(J[:, free], e, lam)
                blocked = free & (((q <= self.lower + _AT_LIMIT) & (dq < 0)) | ((q >= self.upper - _AT_LIMIT) & (dq > 0)))
            largest = float(np.max(np.abs(dq)))
            if largest > self.max_step:
                dq *= self.max_step / largest
            q_new = np.clip(q + dq, self.lower, self.upper)
            e_new, ep_new, er_new, r_new = self.residual(q_new)
            cost_new = float(e_new @ e_new)
            if cost_new < cost:
                q, e, ep, er, r_error, cost = q_new, e_new, ep_new, er_new, r_new, cost_new
                lam = max(lam / 3.0, _MIN_DAMPING)
            else:
                lam *= 4.0
                if lam > _MAX_DAMPING:
                    break
            if iteration % _STALL_WINDOW == 0:
                if cost > (1.0 - _STALL_DECREASE) * checkpoint:
                    break  # stuck in a local minimum (or against the limits) away from the goal
                checkpoint = cost
        return _Attempt(q, ep, er, self.converged(ep, er))


def _revolute(arm: Arm) -> np.ndarray:
    """Mask of the chain joints that turn (adding 2 pi to them changes no pose)."""
    model = arm.model
    return np.array([model.joints[j].shortname().startswith("JointModelR") for j in range(1, model.njoints)], dtype=bool)


def _idle_joints(arm: Arm, goal: PoseGoal) -> np.ndarray:
    """Mask of the joints that move neither the tip point nor, for a goal with an
    orientation, the tip frame: those after the tip's joint, and, for a position alone,
    those whose axis the tip point lies on (the three wrist joints of ipoa6).
    """
    model = arm.model
    moving = model.frames[find_frame_id(model, arm.tip)].parentJoint
    if goal.orientation is None:
        moving = min(moving, int(arm.kinematics.point_joints[-1]))  # the tip is the last point
    return np.arange(1, arm.dof + 1) > moving


def _nearest_equivalent(q: np.ndarray, reference: np.ndarray, arm: Arm, revolute: np.ndarray) -> np.ndarray:
    """``q`` with each revolute joint moved by a whole number of turns, within the limits,
    to the value nearest ``reference`` (joints with a range over 2 pi have several).
    """
    out = np.array(q)
    turn = 2.0 * math.pi
    for i in np.flatnonzero(revolute):
        k = np.round((reference[i] - q[i]) / turn)
        for candidate in (k, k - 1, k + 1):
            value = q[i] + candidate * turn
            if arm.lower[i] <= value <= arm.upper[i] and abs(value - reference[i]) < abs(out[i] - reference[i]):
                out[i] = value
    return out


def _count(value: Any, field: str) -> int:
    return check_integer(value, field, minimum=1)


def solve_pose(
    arm: Arm,
    position: Sequence[float] | np.ndarray,
    orientation: Sequence[float] | np.ndarray | None = None,
    start: Sequence[float] | np.ndarray | None = None,
    obstacles: Sequence[Obstacle] = (),
    rod_radius: float = 0.0,
    floor: Floor | None = None,
    seed: int | np.random.Generator = 0,
    attempts: int = DEFAULT_ATTEMPTS,
    tolerance: float = DEFAULT_POSITION_TOLERANCE,
    angular_tolerance: float = DEFAULT_ANGULAR_TOLERANCE,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
    damping: float = DEFAULT_DAMPING,
    max_step: float = DEFAULT_MAX_STEP,
) -> np.ndarray:
    """Joint values that put the arm's tip frame at a pose, collision-free, near ``start``.

    Method: damped least squares (Levenberg-Marquardt) on the arm's Pinocchio model
    (:attr:`Arm.model`, the chain alone). The error is ``e = (p* - p, log3(R* R^T))``:
    the tip position error [m] and, when an orientation is given, the rotation vector
    [rad] taking the tip's orientation to the goal's, both in the world frame; without an
    orientation only the three position rows are used. Its Jacobian is the tip frame's
    ``LOCAL_WORLD_ALIGNED`` frame Jacobian (``pin.computeFrameJacobian``), the angular
    rows multiplied by ``pin.Jlog3`` of the rotation error. Each iteration takes the step
    ``dq = J^T (J J^T + lambda^2 I)^-1 e``, with joints on a limit that the step would
    push further taken out of the problem, scales it so that no joint moves more than
    ``max_step``, and clamps ``q + dq`` to the joint limits; a step that lowers ``|e|``
    is taken and ``lambda`` divided by 3, else ``lambda`` is multiplied by 4. Metres and
    radians are weighed alike in ``|e|``. A start has converged when the position error
    is at most ``tolerance`` and the orientation error (the angle of ``R* R^T``) at most
    ``angular_tolerance``; it is given up after ``max_iterations``, when ``|e|^2`` fell by
    less than 0.1 % over 10 iterations (a local minimum or the joint limits), or when
    ``lambda`` exceeds 1e6.

    The starts are ``start`` itself, then ``attempts - 1`` configurations drawn uniformly
    inside the joint limits from ``numpy.random.default_rng(seed)``. Of the converged
    solutions (each revolute joint first moved by whole turns, within its limits, nearest
    ``start``; joints that move neither the tip point nor, with an orientation, the tip
    frame, such as ipoa6's wrist for a position, set to their ``start`` values unless
    that collides), those with every clearance >= 0 (obstacles grown by ``rod_radius``,
    the floor, the arm's self-collision pairs; :meth:`ClearanceModel.compute_reference`,
    and for URDF arms the link geometry itself wherever a capsule overlaps,
    :meth:`ipoa.collision.exact.ExactModel.compute_reference`) are kept, and the one nearest
    ``start`` in the Euclidean norm of joint space is returned (the earlier start's when
    there is a tie). A collision-free ``start`` that
    already reaches the pose is returned unchanged, without trying other starts. The
    result depends only on the arguments (same seed, same answer).

    Args:
        arm: The arm, or the name of a built-in one.
        position: Goal position of the tip frame's origin in the world frame [m].
        orientation: Goal orientation of the tip frame, a unit quaternion ``(x, y, z, w)``;
            None (default) constrains the position only.
        start: Joint values [rad or m] the solution should be near and the first start;
            default the middle of the joint limits.
        obstacles: Spheres, boxes and cylinders the solution must be clear of.
        rod_radius: Margin kept from every obstacle and the floor [m] (the scene's
            ``rod_radius``).
        floor: A floor to keep clear of, or None.
        seed: Seed (or generator) of the random starts.
        attempts: Number of starts, >= 1 (default 16).
        tolerance: Position tolerance [m] (default 1e-6).
        angular_tolerance: Orientation tolerance [rad] (default 1e-5).
        max_iterations: Iterations per start (default 200).
        damping: Initial damping ``lambda`` (default 1e-2).
        max_step: Largest joint change per iteration [rad or m] (default 0.5).

    Returns:
        Joint values, shape ``(arm.dof,)``, within the joint limits (read-only).

    Raises:
        InvalidInputError: A bad argument (the field is named); ``JointLimitError`` for a
            ``start`` outside the limits.
        UnreachablePoseError: No start converged (the message gives the smallest residual:
            position error [mm] and orientation error [deg]), or every converged solution
            collides (the message names the pair that collides at the nearest one).
    """
    if not isinstance(arm, Arm):
        if not isinstance(arm, (str, Mapping)):
            raise InvalidInputError("arm", arm, "must be an ipoa.Arm or the name of a built-in robot")
        arm = load_arm(arm)  # a built-in name (or a robot object), as Problem takes it
    goal = PoseGoal(position, orientation)
    tolerance = check_positive(tolerance, "tolerance")
    angular_tolerance = check_positive(angular_tolerance, "angular_tolerance")
    damping = check_positive(damping, "damping")
    max_step = check_positive(max_step, "max_step")
    attempts = _count(attempts, "attempts")
    max_iterations = _count(max_iterations, "max_iterations")
    rng = make_rng(seed)
    if start is None:
        reference = (np.asarray(arm.lower) + np.asarray(arm.upper)) / 2
    else:
        reference = np.array(arm.check_configuration(start, "start"))
    if isinstance(obstacles, (str, bytes)) or not isinstance(obstacles, (Sequence, np.ndarray)):
        raise InvalidInputError("obstacles", obstacles, "must be a list of obstacles")
    for i, obstacle in enumerate(obstacles):
        if not isinstance(obstacle, (Sphere, Box, Cylinder)):
            raise InvalidInputError(f"obstacles[{i}]", obstacle, "must be a Sphere, Box or Cylinder")
    if not is_number(rod_radius) or not math.isfinite(float(rod_radius)) or rod_radius < 0:
        raise InvalidInputError("rod_radius", rod_radius, "must be a number >= 0 [m]")
    if floor is not None and not isinstance(floor, Floor):
        raise InvalidInputError("floor", floor, "must be a Floor or None")

    solver = _Solver(arm, goal, tolerance, angular_tolerance, max_iterations, damping, max_step)
    clearance = ClearanceModel(arm, tuple(obstacles), float(rod_radius), floor)
    checker = ExactModel.for_model(clearance) or clearance  # the link geometry itself where capsules overlap (URDF arms)
    revolute = _revolute(arm)
    idle = _idle_joints(arm, goal)
    starts = [reference] + [rng.uniform(arm.lower, arm.upper) for _ in range(attempts - 1)]
    best: _Attempt | None = None  # smallest residual, for the error message
    free: tuple[float, np.ndarray] | None = None  # (distance, q) of the nearest free solution
    colliding: tuple[float, np.ndarray, np.ndarray] | None = None  # (distance, q, clearances)
    n_converged = 0
    for q0 in starts:
        attempt = solver.run(q0)
        if best is None or _score(attempt) < _score(best):
            best = attempt
        if not attempt.converged:
            continue
        n_converged += 1
        shifted = _nearest_equivalent(attempt.q, reference, arm, revolute)
        candidates = [shifted]
        if idle.any() and np.any(shifted[idle] != reference[idle]):
            # Joints that do not move the goal (the wrist of ipoa6 for a position): the
            # start's values first, the solver's (a random start's) if those collide.
            candidates.insert(0, np.where(idle, reference, shifted))
        for q in candidates:
            if not solver.converged(*solver.residual(q)[1:3]):
                continue
            distance = float(np.linalg.norm(q - reference))
            clearances = checker.compute_reference(q)
            if clearances.size == 0 or clearances.min() >= 0:
                if free is None or distance < free[0]:
                    free = (distance, q)
                break
            if colliding is None or distance < colliding[0]:
                colliding = (distance, q, clearances)
        if free is not None and free[0] == 0.0:
            break  # nothing can be nearer than the start itself
    if free is not None:
        q = np.clip(free[1], arm.lower, arm.upper)
        q.setflags(write=False)
        return q
    assert best is not None
    where = f"the pose goal ({goal.describe()}) of {arm.name}"
    if colliding is None:
        residual = f"{best.position_error * 1000:.1f} mm"
        if goal.orientation is not None:
            residual += f" and {math.degrees(best.orientation_error):.2f} deg"
        raise UnreachablePoseError(
            f"{where} is unreachable: inverse kinematics converged from none of {attempts} starts; "
            f"smallest residual {residual} (tolerances {tolerance * 1000:g} mm"
            + (f", {math.degrees(angular_tolerance):.2g} deg)" if goal.orientation is not None else ")")
        )
    _, q, clearances = colliding
    k = int(np.argmin(clearances))
    pair = clearance.pairs[k]
    what = "self-collision" if pair.kind == "self" else "collision"
    raise UnreachablePoseError(
        f"{where} is reachable only in {what}: all {n_converged} inverse-kinematics solutions found "
        f"from {attempts} starts collide; at the one nearest the start, {pair.body} and {pair.other} "
        f"overlap by {-clearances[k] * 1000:.1f} mm (q = {format_value(np.round(q, 4))})"
    )


def _score(attempt: _Attempt) -> float:
    """Size of an attempt's residual (metres and radians alike), to pick the best one."""
    return math.hypot(attempt.position_error, attempt.orientation_error)


def goal_from_pose(
    arm: Arm,
    data: Any,
    start: np.ndarray,
    obstacles: Sequence[Obstacle] = (),
    rod_radius: float = 0.0,
    floor: Floor | None = None,
    seed: int | np.random.Generator = 0,
) -> np.ndarray:
    """Goal joint values for a scene's ``goal_pose`` value (see :func:`solve_pose`).

    Args:
        arm: The scene's arm.
        data: The parsed ``goal_pose`` value, ``{"position": [x, y, z], "orientation":
            [qx, qy, qz, qw]}`` (world frame, metres; orientation optional, ROS order).
        start: The scene's start joint values [rad]; the solution is the collision-free
            one nearest it.
        obstacles: The scene's obstacles.
        rod_radius: The scene's ``rod_radius`` [m].
        floor: The scene's floor, or None.
        seed: Seed of the random IK starts (default 0).

    Returns:
        Joint values, shape ``(arm.dof,)``, within the joint limits.

    Raises:
        UnknownNameError: ``goal_pose`` has a key other than ``position`` and ``orientation``.
        InvalidInputError: A malformed value, named ``goal_pose.position`` or
            ``goal_pose.orientation`` (which must be a unit quaternion within 1e-6).
        UnreachablePoseError: See :func:`solve_pose`.
    """
    goal = PoseGoal.from_data(data, "goal_pose")
    return solve_pose(arm, goal.position, goal.orientation, start, obstacles, rod_radius, floor, seed=seed)
