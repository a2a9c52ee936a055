"""Property: a plan reported successful is never found in collision by the independent check."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from independent import check_motion

import ipoa

ARM = ipoa.load_arm("ipoa6")


@st.composite
def scenes(draw):
    start = np.array([draw(st.floats(lo, hi)) for lo, hi in zip(ARM.lower, ARM.upper)])
    goal = np.array([draw(st.floats(lo, hi)) for lo, hi in zip(ARM.lower, ARM.upper)])
    n = draw(st.integers(1, 3))
    # Obstacles on the direct move (where they matter), displaced and sized at random.
    obstacles = []
    for _ in range(n):
        f = draw(st.floats(0.1, 0.9))
        segments, _ = ARM.compute_body_points(start + f * (goal - start))
        a, b = segments[draw(st.integers(0, 1))]
        offset = np.array([draw(st.floats(-0.05, 0.05)) for _ in range(3)])
        obstacles.append({"type": "sphere", "center": (a + draw(st.floats(0, 1)) * (b - a) + offset).tolist(), "radius": draw(st.floats(0.02, 0.08))})
    return {
        "start": start,
        "goal": goal,
        "obstacles": obstacles,
        "rod_radius": draw(st.floats(0.0, 0.04)),
        "optimizer": draw(st.sampled_from(["ga", "cmaes"])),
        "seed": draw(st.integers(0, 2**16)),
        "n": draw(st.sampled_from([1, 2, "auto"])),
    }


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)
@given(scenes())
def test_successful_plans_are_collision_free_under_the_independent_check(scene):
    obstacles = [ipoa.Sphere(o["center"], o["radius"]) for o in scene["obstacles"]]
    try:
        problem = ipoa.Problem(ARM, scene["start"], scene["goal"], obstacles, scene["rod_radius"])
    except ipoa.CollisionError:
        return  # start or goal in collision: an input error, not a plan
    plan = ipoa.plan(problem, intermediate_points=scene["n"], optimizer=scene["optimizer"], seed=scene["seed"], time_limit=2.0)
    if not plan.success:
        assert plan.message and plan.trajectory is not None
        return
    q = np.array(plan.to_result(dt=0.001)["trajectory"]["q"])
    worst, within = check_motion(q, {"obstacles": scene["obstacles"], "rod_radius": scene["rod_radius"]})
    assert within
    assert worst >= 0, f"independent check: {worst * 1000:.3f} mm deep"
    assert plan.certificate.min_clearance_lower_bound <= worst + 1e-9
