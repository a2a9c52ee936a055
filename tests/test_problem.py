"""Bad input to the Python API: a named IpoaError that names the field and the value."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ipoa

START = [-1.2, 0.5, -2.3, 0.3, 0.4, 0.0]
GOAL = [1.2, 0.9, -2.5, -0.3, -0.2, 0.5]
BALL = ipoa.Sphere([0.544, 0.0, 0.25], 0.05)


def test_a_good_problem(arm):
    p = ipoa.Problem(arm, START, GOAL, [BALL], 0.03)
    assert p.dof == 6 and not p.start.flags.writeable
    assert ipoa.Problem("ipoa6", START, GOAL).arm.name == "ipoa6"


@pytest.mark.parametrize(
    "start, error, pattern",
    [
        (START[:5], ipoa.InvalidInputError, r"start: expected 6 joint values"),
        (START + [0.0], ipoa.InvalidInputError, r"start: expected 6 joint values"),
        ([math.nan] + START[1:], ipoa.InvalidInputError, r"start\[0\]: must be a finite number \(got nan\)"),
        (START[:2] + [math.inf] + START[3:], ipoa.InvalidInputError, r"start\[2\]: must be a finite number \(got inf\)"),
        ([3.0] + START[1:], ipoa.JointLimitError, r"start\[0\]: outside the limits .* of joint 'joint1' \(got 3.0\)"),
        ("upright", ipoa.InvalidInputError, r"start: expected 6 "),
    ],
)
def test_bad_start(arm, start, error, pattern):
    with pytest.raises(error, match=pattern):
        ipoa.Problem(arm, start, GOAL)


def test_bad_goal_is_named_goal(arm):
    with pytest.raises(ipoa.JointLimitError, match=r"goal\[1\]"):
        ipoa.Problem(arm, START, [0.0, -1.5, 0, 0, 0, 0])


def test_start_or_goal_in_collision(arm):
    # A sphere on the forearm at the start configuration.
    segments, _ = arm.compute_body_points(np.array(START))
    on_forearm = segments[1].mean(axis=0)
    with pytest.raises(ipoa.CollisionError, match=r"start: the start configuration is in collision: forearm and sphere0 overlap"):
        ipoa.Problem(arm, START, GOAL, [ipoa.Sphere(on_forearm, 0.02)])
    segments, _ = arm.compute_body_points(np.array(GOAL))
    with pytest.raises(ipoa.CollisionError, match=r"^goal:"):
        ipoa.Problem(arm, START, GOAL, [ipoa.Sphere(segments[0].mean(axis=0), 0.02)])


@pytest.mark.parametrize("radius", [0.0, -0.1, math.nan, math.inf])
def test_non_positive_or_non_finite_radius(radius):
    with pytest.raises(ipoa.InvalidInputError, match="radius"):
        ipoa.Sphere([0, 0, 0], radius)


def test_bad_rod_radius(arm):
    with pytest.raises(ipoa.InvalidInputError, match=r"rod_radius: must be >= 0 \(got -0.01\)"):
        ipoa.Problem(arm, START, GOAL, [BALL], -0.01)


def test_bad_obstacle_list(arm):
    with pytest.raises(ipoa.InvalidInputError, match=r"obstacles\[0\]: must be a Sphere"):
        ipoa.Problem(arm, START, GOAL, [[0.5, 0, 0.2]])


def test_unknown_robot_lists_the_known_ones():
    with pytest.raises(ipoa.UnknownNameError, match=r"robot: unknown robot; known: 'ipoa6', 'ur3', 'ur5'.*'panda'"):
        ipoa.load_arm("puma")


def test_unknown_optimizer(arm):
    with pytest.raises(ipoa.UnknownNameError, match=r"optimizer: unknown optimizer; known: 'ga', 'cmaes'"):
        ipoa.plan(ipoa.Problem(arm, START, GOAL), optimizer="simplex")


def test_no_third_party_exception_escapes(arm):
    """Errors are ours even for odd types."""
    for start in (None, {"a": 1}, [[0.0] * 6], ["a"] * 6):
        with pytest.raises(ipoa.IpoaError):
            ipoa.Problem(arm, start, GOAL)
    with pytest.raises(ipoa.IpoaError):
        ipoa.Sphere("centre", 0.1)
    with pytest.raises(ipoa.IpoaError):
        ipoa.Box([0, 0, 0], [0.1, 0.1, 0.1], [0, 0, 0, 2.0])


def test_booleans_are_not_joint_values_and_numpy_floats_are_numbers(arm):
    with pytest.raises(ipoa.InvalidInputError, match=r"^start: expected 6 numbers .*not booleans"):
        ipoa.Problem(arm, [True] * 6, GOAL)
    with pytest.raises(ipoa.InvalidInputError, match=r"^goal: .*not booleans"):
        ipoa.Problem(arm, START, np.ones(6, dtype=bool))
    assert ipoa.Floor(np.float32(-0.25)).height == -0.25
    with pytest.raises(ipoa.InvalidInputError, match=r"^height: must be a finite number"):
        ipoa.Floor(float("nan"))


def test_bad_weights_and_sample_counts_are_named(arm):
    with pytest.raises(ipoa.InvalidInputError, match=r"^joint_weights: "):
        ipoa.Problem(arm, START, GOAL, joint_weights="abc")
    with pytest.raises(ipoa.InvalidInputError, match=r"^samples_per_leg: must be an integer from 2 to 1000"):
        ipoa.Problem(arm, START, GOAL, samples_per_leg=10**7)
