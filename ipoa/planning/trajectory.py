"""Quintic joint-space trajectories through intermediate points.

A motion goes start -> IP1 -> ... -> IPn -> goal; each leg is a quintic polynomial in time
(paper, section "Motion trajectory planning"). Two styles:

``"stop"`` (the paper's): zero velocity and acceleration at both ends of every leg. With
``tau = t / T`` the leg is ``q(t) = q0 + (q1 - q0) s(tau)``, ``s = 10 tau^3 - 15 tau^4 +
6 tau^5``, so every leg is a straight line in joint space and its peaks are closed-form::

    max |qd|   = 15/8        |dq| / T       (at tau = 1/2)
    max |qdd|  = 10 sqrt(3)/3 |dq| / T^2    (at tau = (3 -+ sqrt 3)/6)
    max |qddd| = 60          |dq| / T^3     (at tau = 0 and 1)

The leg duration is the shortest ``T`` for which all three stay within the joint limits.

``"through"``: the arm passes the intermediate points without stopping. Velocities at the
intermediate points follow the usual heuristic (mean of the neighbouring legs' average
velocities where they have the same sign, else zero), accelerations there are zero, so
velocity and acceleration are continuous. The leg durations start from the stop-style ones
and the whole motion is then uniformly time-scaled to the shortest duration within the
limits (uniform scaling keeps the path and the via velocities consistent).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..errors import InvalidInputError, UnknownNameError
from ..model.limits import KinematicLimits

__all__ = [
    "Style",
    "STYLES",
    "check_style",
    "PEAK_VELOCITY",
    "PEAK_ACCELERATION",
    "PEAK_JERK",
    "MAX_SAMPLES",
    "compute_blend",
    "sample_fractions",
    "compute_rest_to_rest_duration",
    "compute_quintic_coefficients",
    "compute_rest_to_rest_coefficients",
    "compute_leg_samples",
    "Trajectory",
    "KinematicPeaks",
]

Style = Literal["stop", "through"]
STYLES: tuple[str, ...] = ("stop", "through")


def check_style(style: object, field: str = "style") -> str:
    """``style`` if it is one of :data:`STYLES`, else a named error listing them."""
    if style not in STYLES:
        raise UnknownNameError(field, style, STYLES, "trajectory style")
    return style


PEAK_VELOCITY = 15.0 / 8.0
"""max ds/dtau of the rest-to-rest quintic blend."""
PEAK_ACCELERATION = 10.0 * math.sqrt(3.0) / 3.0
"""max |d2s/dtau2| of the rest-to-rest quintic blend."""
PEAK_JERK = 60.0
"""max |d3s/dtau3| of the rest-to-rest quintic blend."""
MAX_SAMPLES = 1_000_000
"""Most samples :meth:`Trajectory.sample` gives (a result file at ``--dt`` holds them)."""


@functools.lru_cache(maxsize=64)
def sample_fractions(samples_per_leg: int, density: int = 1) -> np.ndarray:
    """The fractions of a leg the fitness samples: ``(samples_per_leg - 1) density + 1``
    evenly from 0 to 1, made once per pair of counts and shared, read-only.
    """
    taus = np.linspace(0.0, 1.0, (samples_per_leg - 1) * density + 1)
    taus.setflags(write=False)
    return taus


def compute_blend(tau: np.ndarray) -> np.ndarray:
    """The rest-to-rest quintic ``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5`` for tau in [0, 1]."""
    tau = np.asarray(tau, dtype=float)
    return tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau))


def compute_rest_to_rest_duration(delta: np.ndarray, limits: KinematicLimits) -> np.ndarray:
    """Shortest duration [s] of rest-to-rest quintic legs that respects the limits.

    Args:
        delta: Joint displacements of the legs, shape ``(..., dof)`` [rad].
        limits: Velocity, acceleration and jerk limits.

    Returns:
        Durations of shape ``delta.shape[:-1]``; zero for a leg that does not move.
    """
    d = np.abs(np.asarray(delta, dtype=float))
    by_velocity = PEAK_VELOCITY * d / limits.velocity
    by_acceleration = np.sqrt(PEAK_ACCELERATION * d / limits.acceleration)
    by_jerk = np.cbrt(PEAK_JERK * d / limits.jerk)
    return np.maximum(np.maximum(by_velocity, by_acceleration), by_jerk).max(axis=-1)


def compute_quintic_coefficients(
    q0: np.ndarray, q1: np.ndarray, v0: np.ndarray, v1: np.ndarray, a0: np.ndarray, a1: np.ndarray, T: np.ndarray
) -> np.ndarray:
    """Coefficients ``c_0..c_5`` of ``q(t) = sum c_k t^k`` meeting position, velocity and
    acceleration at both ends of ``[0, T]``.

    All arguments broadcast; ``T`` has the shape of the others without the last (joint)
    axis. A leg with ``T == 0`` gets the constant polynomial ``q0``.

    Returns:
        Array of shape ``(..., 6, dof)``.
    """
    T = np.asarray(T, dtype=float)[..., None]
    h = q1 - q0
    safe = np.where(T > 0, T, 1.0)
    c3 = (20 * h - (8 * v1 + 12 * v0) * safe - (3 * a0 - a1) * safe**2) / (2 * safe**3)
    c4 = (-30 * h + (14 * v1 + 16 * v0) * safe + (3 * a0 - 2 * a1) * safe**2) / (2 * safe**4)
    c5 = (12 * h - 6 * (v1 + v0) * safe + (a1 - a0) * safe**2) / (2 * safe**5)
    moving = T > 0
    coefficients = np.stack(
        np.broadcast_arrays(
            q0,
            np.where(moving, v0, 0.0),
            np.where(moving, a0 / 2, 0.0),
            np.where(moving, c3, 0.0),
            np.where(moving, c4, 0.0),
            np.where(moving, c5, 0.0),
        ),
        axis=-2,
    )
    return coefficients


def compute_rest_to_rest_coefficients(q0: np.ndarray, delta: np.ndarray, T: np.ndarray) -> np.ndarray:
    """:func:`compute_quintic_coefficients` of legs that start and end at rest (``v0 = v1 =
    a0 = a1 = 0``: the stop style's), the same numbers bit for bit (their zero terms are
    added as the general formula adds them, so even the sign of a zero is the same), in a
    third of its array operations.

    Args:
        q0: Start of each leg, shape ``(..., dof)`` [rad].
        delta: ``q1 - q0`` of each leg, same shape [rad].
        T: Leg durations, shape ``(...)`` [s].

    Returns:
        Array of shape ``(..., 6, dof)``.
    """
    T = np.asarray(T, dtype=float)[..., None]
    moving = T > 0
    safe = np.where(moving, T, 1.0)
    coefficients = np.zeros(delta.shape[:-1] + (6, delta.shape[-1]))
    coefficients[..., 0, :] = q0
    coefficients[..., 3, :] = np.where(moving, 20 * delta / (2 * safe**3), 0.0)
    coefficients[..., 4, :] = np.where(moving, (-30 * delta + 0.0) / (2 * safe**4), 0.0)  # + 0.0: as the general formula's zero terms
    coefficients[..., 5, :] = np.where(moving, (12 * delta + 0.0) / (2 * safe**5), 0.0)
    return coefficients


def _via_velocities(waypoints: np.ndarray, durations: np.ndarray) -> np.ndarray:
    """Heuristic velocities at every waypoint (zero at start and goal), shape like waypoints."""
    delta = np.diff(waypoints, axis=-2)
    safe = np.where(durations > 0, durations, 1.0)[..., None]
    slope = np.where(durations[..., None] > 0, delta / safe, 0.0)
    velocity = np.zeros_like(waypoints)
    left, right = slope[..., :-1, :], slope[..., 1:, :]
    same_sign = np.sign(left) * np.sign(right) > 0
    velocity[..., 1:-1, :] = np.where(same_sign, 0.5 * (left + right), 0.0)
    return velocity


def compute_boundary_conditions(waypoints: np.ndarray, limits: KinematicLimits, style: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Leg durations and waypoint velocities and accelerations, before time scaling.

    Args:
        waypoints: Shape ``(..., n_waypoints, dof)`` [rad].
        limits: The joint limits the rest-to-rest durations respect.
        style: ``"stop"`` (rest at every waypoint) or ``"through"``.

    Returns:
        ``(durations (..., n_legs), velocities (..., n_waypoints, dof), accelerations (same))``.
    """
    durations = compute_rest_to_rest_duration(np.diff(waypoints, axis=-2), limits)
    if style == "stop":
        velocities = np.zeros_like(waypoints)
    else:
        velocities = _via_velocities(waypoints, durations)
    return durations, velocities, np.zeros_like(waypoints)


def compute_leg_samples(waypoints: np.ndarray, taus: np.ndarray, limits: KinematicLimits, style: str = "stop") -> np.ndarray:
    """Joint values at fractions ``taus`` of every leg, for a batch of waypoint sequences.

    This is what the fitness evaluates: the paper's interpolation points. For the stop style
    the samples are ``q0 + (q1 - q0) s(tau)`` (the closed form of the rest-to-rest quintic);
    for the pass-through style the quintic of each leg is evaluated at ``tau * T`` (uniform
    time scaling does not move these samples, so it is not needed here).

    Args:
        waypoints: Shape ``(..., n_waypoints, dof)``: start, IPs, goal [rad].
        taus: Fractions of a leg in [0, 1], shape ``(S,)``.
        limits: The joint limits (the pass-through style's velocities depend on them).
        style: ``"stop"`` or ``"through"``.

    Returns:
        Array of shape ``(..., n_legs, S, dof)``.
    """
    waypoints = np.asarray(waypoints, dtype=float)
    q0 = waypoints[..., :-1, :]
    q1 = waypoints[..., 1:, :]
    if style == "stop":
        s = compute_blend(taus)[:, None]
        return q0[..., None, :] + (q1 - q0)[..., None, :] * s
    durations, v, a = compute_boundary_conditions(waypoints, limits, style)
    c = compute_quintic_coefficients(q0, q1, v[..., :-1, :], v[..., 1:, :], a[..., :-1, :], a[..., 1:, :], durations)
    t = np.asarray(taus)[:, None] * durations[..., None, None]  # (..., legs, S, 1)
    out = c[..., None, 5, :]
    for k in (4, 3, 2, 1, 0):
        out = out * t + c[..., None, k, :]
    return out


@dataclass(frozen=True, eq=False)
class KinematicPeaks:
    """Largest |velocity|, |acceleration|, |jerk| per joint over the whole motion.

    Attributes:
        velocity: [rad/s], shape ``(dof,)``.
        acceleration: [rad/s^2].
        jerk: [rad/s^3].
        within_limits: True when every peak is within its limit (to 1e-9 relative).
    """

    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    within_limits: bool


def _polynomial_peak(coefficients: np.ndarray, T: float) -> float:
    """Max |p(t)| over [0, T] for one polynomial (coefficients lowest order first)."""
    poly = np.polynomial.Polynomial(coefficients)
    candidates = [0.0, T]
    if len(coefficients) > 2:
        for root in poly.deriv().roots():
            if abs(root.imag) < 1e-12 and 0.0 < root.real < T:
                candidates.append(float(root.real))
    return float(np.max(np.abs(poly(np.array(candidates)))))


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A piecewise-quintic joint trajectory through waypoints.

    Build it with :meth:`Trajectory.from_waypoints`.

    Attributes:
        waypoints: Start, intermediate points, goal; shape ``(n_legs + 1, dof)`` [rad].
        durations: Leg durations [s], shape ``(n_legs,)``.
        coefficients: Polynomial coefficients per leg, shape ``(n_legs, 6, dof)``; leg ``k``
            is ``q(t) = sum_i c[k, i] (t - t_k)^i`` for ``t`` in its interval.
        style: ``"stop"`` or ``"through"``.
        limits: The kinematic limits the durations were chosen for.
    """

    waypoints: np.ndarray
    durations: np.ndarray
    coefficients: np.ndarray
    style: str
    limits: KinematicLimits

    @classmethod
    def from_waypoints(cls, waypoints: np.ndarray, limits: KinematicLimits, style: str = "stop") -> Trajectory:
        """The shortest trajectory of the given style through ``waypoints`` within ``limits``.

        Args:
            waypoints: Shape ``(n_waypoints >= 2, dof)`` [rad].
            limits: Velocity, acceleration and jerk limits.
            style: ``"stop"`` (rest at every waypoint, the paper's) or ``"through"``.
        """
        check_style(style)
        waypoints = np.array(waypoints, dtype=float)
        if waypoints.ndim != 2 or waypoints.shape[0] < 2 or waypoints.shape[1] != limits.velocity.shape[0]:
            raise InvalidInputError("waypoints", waypoints.shape, f"expected (n >= 2, {limits.velocity.shape[0]})")
        if style == "stop":  # rest at every waypoint: the general coefficients with their zero terms folded
            delta = waypoints[1:] - waypoints[:-1]
            durations = compute_rest_to_rest_duration(delta, limits)
            coefficients = compute_rest_to_rest_coefficients(waypoints[:-1], delta, durations)
            for array in (waypoints, durations, coefficients):
                array.setflags(write=False)
            return cls(waypoints, durations, coefficients, style, limits)
        durations, v, a = compute_boundary_conditions(waypoints, limits, style)
        coefficients = compute_quintic_coefficients(waypoints[:-1], waypoints[1:], v[:-1], v[1:], a[:-1], a[1:], durations)
        if np.any(durations > 0):
            # Uniform time scaling q(t / k): velocity / k, acceleration / k^2, jerk / k^3.
            peaks = _coefficient_peaks(coefficients, durations)
            k = max(
                float(np.max(peaks[0] / limits.velocity)),
                math.sqrt(float(np.max(peaks[1] / limits.acceleration))),
                float(np.cbrt(np.max(peaks[2] / limits.jerk))),
            )
            durations = durations * k
            v = v / k
            coefficients = compute_quintic_coefficients(waypoints[:-1], waypoints[1:], v[:-1], v[1:], a[:-1], a[1:], durations)
        for array in (waypoints, durations, coefficients):
            array.setflags(write=False)
        return cls(waypoints, durations, coefficients, style, limits)

    @property
    def dof(self) -> int:
        """Number of joints."""
        return self.waypoints.shape[1]

    @property
    def n_legs(self) -> int:
        """Number of quintic legs (intermediate points + 1)."""
        return self.durations.shape[0]

    @property
    def intermediate_points(self) -> np.ndarray:
        """The waypoints between start and goal, shape ``(n_legs - 1, dof)``."""
        return self.waypoints[1:-1]

    @property
    def duration(self) -> float:
        """Total duration [s]."""
        return float(np.sum(self.durations))

    @property
    def leg_start_times(self) -> np.ndarray:
        """Time at which each leg starts [s], shape ``(n_legs,)``."""
        return np.concatenate([[0.0], np.cumsum(self.durations)[:-1]])

    def evaluate(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration at time(s) ``t`` [s] (clamped to the motion).

        Returns:
            ``(q, qd, qdd)``, each of shape ``t.shape + (dof,)``.
        """
        raw = np.asarray(t)
        if raw.dtype.kind not in "iuf" or not np.isfinite(raw).all():
            raise InvalidInputError("t", t, "must be finite times in seconds")
        t = raw.astype(float)
        scalar = t.ndim == 0
        t = np.clip(np.atleast_1d(t), 0.0, self.duration)
        starts = self.leg_start_times
        leg = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, self.n_legs - 1)
        # The last instant belongs to the last leg that has a non-zero duration.
        local = (t - starts[leg])[:, None]
        c = self.coefficients[leg]  # (N, 6, dof)
        q = c[:, 5]
        for k in (4, 3, 2, 1, 0):
            q = q * local + c[:, k]
        qd = 5 * c[:, 5]
        for k in (4, 3, 2, 1):
            qd = qd * local + k * c[:, k]
        qdd = 20 * c[:, 5]
        for k, m in ((4, 12), (3, 6), (2, 2)):
            qdd = qdd * local + m * c[:, k]
        if scalar:
            return q[0], qd[0], qdd[0]
        return q, qd, qdd

    def _positions(self, t: np.ndarray) -> np.ndarray:
        """The positions of :meth:`evaluate` (the same bits) at times ``t`` [s], sorted and
        within the motion, shape ``t.shape + (dof,)``: each leg's run of times in one
        Horner evaluation, without the velocities and accelerations, joint by joint along
        the times (long inner loops: numpy is slow on rows of ``dof`` values).
        """
        starts = self.leg_start_times
        leg = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, self.n_legs - 1)
        ends = np.searchsorted(leg, np.arange(1, self.n_legs + 1), side="left")  # leg is sorted with t
        q = np.empty((self.dof, len(t)))
        begin = 0
        for k, end in enumerate(ends):
            if end > begin:
                local = t[begin:end] - starts[k]
                c = self.coefficients[k][:, :, None]  # (6, dof, 1)
                value = c[5] * local + c[4]
                for i in (3, 2, 1, 0):
                    value = value * local + c[i]
                q[:, begin:end] = value
            begin = end
        return q.T.copy()

    def sample(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Samples every ``dt`` seconds; first is the start and last the goal exactly.

        Returns:
            ``(t, q)`` with shapes ``(N,)`` and ``(N, dof)``.
        """
        t = self.sample_times(dt)
        q = self._positions(t)
        q[0] = self.waypoints[0]
        q[-1] = self.waypoints[-1]
        return t, q

    def sample_times(self, dt: float) -> np.ndarray:
        """The times of :meth:`sample`: every ``dt`` seconds from 0, and the end [s].

        Raises:
            InvalidInputError: ``dt`` is not a positive number, or would give more than
                ``MAX_SAMPLES`` samples.
        """
        if isinstance(dt, bool) or not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise InvalidInputError("dt", dt, "must be a positive number of seconds")
        duration = self.duration
        if duration / dt > MAX_SAMPLES:
            raise InvalidInputError("dt", dt, f"would give {duration / dt:.3g} samples of the {duration:.3g} s motion (at most {MAX_SAMPLES:g})")
        n = max(int(math.floor(duration / dt + 1e-9)), 0)
        t = np.arange(n + 1) * dt
        if duration - t[-1] > 1e-12:
            t = np.append(t, duration)
        else:
            t[-1] = duration
        return t

    def leg_samples(self, samples_per_leg: int) -> np.ndarray:
        """The paper's interpolation points: ``samples_per_leg`` evenly timed points per leg
        (both ends included), shape ``(n_legs, samples_per_leg, dof)``.
        """
        taus = np.linspace(0.0, 1.0, samples_per_leg)
        out = np.empty((self.n_legs, samples_per_leg, self.dof))
        for k in range(self.n_legs):
            local = (taus * self.durations[k])[:, None]
            c = self.coefficients[k]
            q = np.broadcast_to(c[5], (samples_per_leg, self.dof))
            for i in (4, 3, 2, 1, 0):
                q = q * local + c[i]
            out[k] = q
        return out

    def peaks(self) -> KinematicPeaks:
        """Peak |velocity|, |acceleration| and |jerk| per joint, in closed form: for
        rest-to-rest legs the constants of the module docstring, otherwise the extrema of the
        polynomials at the ends of each leg and at the real roots of their derivatives.
        """
        if self.style == "stop":
            delta = np.abs(np.diff(self.waypoints, axis=0))
            T = np.where(self.durations > 0, self.durations, np.inf)[:, None]
            velocity = (PEAK_VELOCITY * delta / T).max(axis=0)
            acceleration = (PEAK_ACCELERATION * delta / T**2).max(axis=0)
            jerk = (PEAK_JERK * delta / T**3).max(axis=0)
        else:
            velocity, acceleration, jerk = _coefficient_peaks(self.coefficients, self.durations)
        rel = 1e-9
        within = bool(
            np.all(velocity <= self.limits.velocity * (1 + rel))
            and np.all(acceleration <= self.limits.acceleration * (1 + rel))
            and np.all(jerk <= self.limits.jerk * (1 + rel))
        )
        return KinematicPeaks(velocity, acceleration, jerk, within)


def _coefficient_peaks(coefficients: np.ndarray, durations: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-joint peaks of |qd|, |qdd|, |qddd| over all legs."""
    n_legs, _, dof = coefficients.shape
    peaks = np.zeros((3, dof))
    for k in range(n_legs):
        T = float(durations[k])
        if T <= 0:
            continue
        for j in range(dof):
            c = coefficients[k, :, j]
            vel = np.array([c[1], 2 * c[2], 3 * c[3], 4 * c[4], 5 * c[5]])
            acc = np.array([2 * c[2], 6 * c[3], 12 * c[4], 20 * c[5]])
            jerk = np.array([6 * c[3], 24 * c[4], 60 * c[5]])
            peaks[0, j] = max(peaks[0, j], _polynomial_peak(vel, T))
            peaks[1, j] = max(peaks[1, j], _polynomial_peak(acc, T))
            peaks[2, j] = max(peaks[2, j], _polynomial_peak(jerk, T))
    return peaks[0], peaks[1], peaks[2]
