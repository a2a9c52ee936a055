"""Quintic legs: boundary conditions, continuity at every IP, limits, sampling."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ipoa
from ipoa.planning.trajectory import (
    PEAK_ACCELERATION,
    PEAK_JERK,
    PEAK_VELOCITY,
    Trajectory,
    compute_blend,
    compute_boundary_conditions,
    compute_leg_samples,
    compute_quintic_coefficients,
    compute_rest_to_rest_coefficients,
    compute_rest_to_rest_duration,
)


def random_waypoints(arm, rng, n_ips):
    return rng.uniform(arm.lower, arm.upper, (n_ips + 2, arm.dof))


@pytest.mark.parametrize("n_ips", [0, 1, 3])
def test_stop_style_boundary_conditions(arm, rng, n_ips):
    w = random_waypoints(arm, rng, n_ips)
    traj = Trajectory.from_waypoints(w, arm.limits, "stop")
    for k, t in enumerate(np.concatenate([[0.0], np.cumsum(traj.durations)])):
        q, qd, qdd = traj.evaluate(t)
        np.testing.assert_allclose(q, w[k], atol=1e-12, rtol=0)
        np.testing.assert_allclose(qd, 0.0, atol=1e-12)
        np.testing.assert_allclose(qdd, 0.0, atol=1e-12)


@pytest.mark.parametrize("robot", ["ipoa6", "ur5"])
def test_stop_style_coefficients_are_the_general_formulas_bit_for_bit(robot, rng):
    """The stop style's folded coefficients against the general quintic with zero
    velocities and accelerations, byte for byte (signs of zeros included), on legs that
    move every joint, legs where some joints stay, and legs that do not move at all."""
    arm = ipoa.load_arm(robot)
    for trial in range(60):
        w = random_waypoints(arm, rng, int(rng.integers(0, 4)))
        if trial % 3 == 0:
            w[:, trial % arm.dof] = w[0, trial % arm.dof]  # a joint that never moves
        if trial % 4 == 0:
            w[1] = w[0]  # a leg that does not move
        durations, v, a = compute_boundary_conditions(w, arm.limits, "stop")
        general = compute_quintic_coefficients(w[:-1], w[1:], v[:-1], v[1:], a[:-1], a[1:], durations)
        folded = compute_rest_to_rest_coefficients(w[:-1], w[1:] - w[:-1], durations)
        assert folded.tobytes() == general.tobytes()
        traj = Trajectory.from_waypoints(w, arm.limits, "stop")
        assert traj.coefficients.tobytes() == general.tobytes() and traj.durations.tobytes() == durations.tobytes()


@pytest.mark.parametrize("style", ["stop", "through"])
def test_continuity_at_every_intermediate_point(arm, rng, style):
    w = random_waypoints(arm, rng, 3)
    traj = Trajectory.from_waypoints(w, arm.limits, style)
    for k in range(1, traj.n_legs):
        T = traj.leg_start_times[k]
        c_left = traj.coefficients[k - 1]
        c_right = traj.coefficients[k]
        d = traj.durations[k - 1]
        powers = d ** np.arange(6)
        left_q = powers @ c_left
        left_qd = (np.arange(1, 6) * d ** np.arange(5)) @ c_left[1:]
        left_qdd = (np.array([2, 6, 12, 20]) * d ** np.arange(4)) @ c_left[2:]
        np.testing.assert_allclose(left_q, c_right[0], atol=1e-9)
        np.testing.assert_allclose(left_qd, c_right[1], atol=1e-9)
        np.testing.assert_allclose(left_qdd, 2 * c_right[2], atol=1e-9)
        np.testing.assert_allclose(traj.evaluate(T)[0], w[k], atol=1e-12)


def test_through_style_does_not_stop_when_joints_keep_direction(arm):
    start = np.zeros(arm.dof)
    ip = np.full(arm.dof, 0.3)
    goal = np.full(arm.dof, 0.6)
    traj = Trajectory.from_waypoints(np.stack([start, ip, goal]), arm.limits, "through")
    _, qd, _ = traj.evaluate(traj.leg_start_times[1])
    assert np.all(qd > 0.1)
    stop = Trajectory.from_waypoints(np.stack([start, ip, goal]), arm.limits, "stop")
    assert traj.duration < stop.duration


def test_blend_closed_form_peaks():
    tau = np.linspace(0, 1, 200001)
    s = compute_blend(tau)
    ds = np.gradient(s, tau)
    dds = np.gradient(ds, tau)
    assert s[0] == 0 and s[-1] == 1
    assert ds.max() == pytest.approx(PEAK_VELOCITY, rel=1e-6)
    assert np.abs(dds).max() == pytest.approx(PEAK_ACCELERATION, rel=1e-4)
    assert PEAK_JERK == 60.0


@pytest.mark.parametrize("style", ["stop", "through"])
def test_durations_are_the_shortest_within_limits(arm, rng, style):
    w = random_waypoints(arm, rng, 2)
    traj = Trajectory.from_waypoints(w, arm.limits, style)
    peaks = traj.peaks()
    assert peaks.within_limits
    # Numerical peaks on a fine grid agree with the closed-form ones.
    t = np.linspace(0, traj.duration, 20001)
    _, qd, qdd = traj.evaluate(t)
    np.testing.assert_array_less(np.abs(qd).max(axis=0), peaks.velocity + 1e-9)
    assert np.abs(qd).max(axis=0) == pytest.approx(peaks.velocity, rel=1e-3, abs=1e-9)
    assert np.abs(qdd).max(axis=0) == pytest.approx(peaks.acceleration, rel=1e-3, abs=1e-9)
    # Shortest: some limit is active (ratio 1) somewhere.
    ratios = np.concatenate([peaks.velocity / arm.limits.velocity, peaks.acceleration / arm.limits.acceleration, peaks.jerk / arm.limits.jerk])
    assert ratios.max() == pytest.approx(1.0, rel=1e-6)


def test_rest_to_rest_duration_formula(arm):
    delta = np.zeros(arm.dof)
    delta[0] = 1.0
    T = compute_rest_to_rest_duration(delta, arm.limits)
    v, a, j = arm.limits.velocity[0], arm.limits.acceleration[0], arm.limits.jerk[0]
    assert T == pytest.approx(max(PEAK_VELOCITY / v, math.sqrt(PEAK_ACCELERATION / a), (PEAK_JERK / j) ** (1 / 3)))
    assert compute_rest_to_rest_duration(np.zeros(arm.dof), arm.limits) == 0.0


def test_sampling_starts_and_ends_exactly(arm, rng):
    w = random_waypoints(arm, rng, 1)
    traj = Trajectory.from_waypoints(w, arm.limits)
    t, q = traj.sample(0.01)
    assert t[0] == 0.0 and t[-1] == pytest.approx(traj.duration)
    np.testing.assert_array_equal(q[0], w[0])
    np.testing.assert_array_equal(q[-1], w[-1])
    assert np.all(np.diff(t) > 0) and np.diff(t).max() <= 0.01 + 1e-12
    with pytest.raises(ipoa.InvalidInputError, match="dt"):
        traj.sample(0.0)


@pytest.mark.parametrize("style", ["stop", "through"])
@pytest.mark.parametrize("n_intermediate", [0, 1, 3])
def test_sampled_positions_are_the_evaluated_ones_bit_for_bit(arm, rng, style, n_intermediate):
    """``sample`` evaluates positions leg by leg: the same bits as ``evaluate`` at its times
    (leg ends, a zero-length leg and the last instant included)."""
    w = random_waypoints(arm, rng, n_intermediate)
    if n_intermediate == 3:
        w[2] = w[1]  # a leg that does not move
    traj = Trajectory.from_waypoints(w, arm.limits, style)
    for dt in (0.003, traj.durations[0] / 7):
        t, q = traj.sample(dt)
        expected = traj.evaluate(t)[0]
        expected[0], expected[-1] = w[0], w[-1]
        np.testing.assert_array_equal(q, expected)
        assert q.flags.c_contiguous and q.flags.writeable


@pytest.mark.parametrize("style", ["stop", "through"])
def test_batched_leg_samples_match_the_trajectory(arm, rng, style):
    w = random_waypoints(arm, rng, 2)
    traj = Trajectory.from_waypoints(w, arm.limits, style)
    batched = compute_leg_samples(w[None], np.linspace(0, 1, 25), arm.limits, style)[0]
    np.testing.assert_allclose(batched, traj.leg_samples(25), atol=1e-12)


def test_stop_style_legs_are_straight_in_joint_space(arm, rng):
    w = random_waypoints(arm, rng, 1)
    traj = Trajectory.from_waypoints(w, arm.limits)
    t = np.linspace(0, traj.durations[0], 50)
    q = traj.evaluate(t)[0]
    direction = (w[1] - w[0]) / np.linalg.norm(w[1] - w[0])
    offsets = q - w[0]
    residual = offsets - np.outer(offsets @ direction, direction)
    assert np.abs(residual).max() < 1e-12


def test_start_equals_goal(arm):
    q = np.zeros(arm.dof)
    traj = Trajectory.from_waypoints(np.stack([q, q]), arm.limits)
    assert traj.duration == 0.0
    t, samples = traj.sample(0.01)
    assert len(t) == 1 and np.array_equal(samples[0], q)


def test_times_and_time_steps_are_checked(one_obstacle):
    plan = ipoa.plan(one_obstacle, intermediate_points=1, seed=0)
    for bad in (math.nan, "1", True):
        with pytest.raises(ipoa.InvalidInputError, match=r"^t: must be finite times"):
            plan.trajectory.evaluate(bad)
    with pytest.raises(ipoa.InvalidInputError, match=r"^dt: would give .* samples"):
        plan.to_result(dt=1e-7)  # not 26 million samples
