"""Closed-form capsule-sphere, capsule-capsule and capsule-floor clearances against Coal."""

from __future__ import annotations

import coal
import numpy as np
import pytest

import ipoa
from ipoa.collision.clearance import ClearanceModel, capsule_to_coal
from ipoa.kernels.distances import compute_segment_point_distances, compute_segment_segment_distances


def coal_distance(shape1, pose1, shape2, pose2) -> float:
    return coal.distance(shape1, pose1, shape2, pose2, coal.DistanceRequest(), coal.DistanceResult())


def test_capsule_sphere_matches_coal(rng):
    a, b = rng.normal(size=(2, 3000, 3)) * 0.4
    centres = rng.normal(size=(3000, 3)) * 0.4
    capsule_r, sphere_r = rng.uniform(0.0, 0.05, 3000), rng.uniform(0.01, 0.1, 3000)
    closed = np.array([compute_segment_point_distances(a[i][None], b[i][None], centres[i][None])[0, 0] for i in range(3000)]) - capsule_r - sphere_r
    reference = np.array(
        [
            coal_distance(*capsule_to_coal(a[i], b[i], capsule_r[i]), coal.Sphere(sphere_r[i]), coal.Transform3s(np.eye(3), centres[i]))
            for i in range(3000)
        ]
    )
    apart = reference > 0
    assert apart.sum() > 1000 and (~apart).sum() > 20
    np.testing.assert_allclose(closed[apart], reference[apart], atol=1e-9, rtol=0)
    assert np.all(closed[~apart] <= 1e-12)


def test_capsule_capsule_matches_coal(rng):
    p1, q1, p2, q2 = rng.normal(size=(4, 3000, 3)) * 0.3
    q2[:200] = p2[:200]  # point-like segments
    p1[200:400] = p2[200:400] + 0.1
    q1[200:400] = q2[200:400] + 0.1  # parallel segments
    r1, r2 = rng.uniform(0.01, 0.05, (2, 3000))
    closed = compute_segment_segment_distances(p1, q1, p2, q2) - r1 - r2
    reference = np.array([coal_distance(*capsule_to_coal(p1[i], q1[i], r1[i]), *capsule_to_coal(p2[i], q2[i], r2[i])) for i in range(3000)])
    apart = reference > 0
    np.testing.assert_allclose(closed[apart], reference[apart], atol=1e-9, rtol=0)
    assert np.all(closed[~apart] <= 1e-12)


@pytest.mark.parametrize("name", ["ipoa6", "ur5", "panda"])
def test_model_matches_its_coal_reference_on_real_arms(name):
    arm = ipoa.load_arm(name)
    rng = np.random.default_rng(1)
    obstacles = [ipoa.Sphere(rng.uniform(-0.6, 0.6, 3), rng.uniform(0.03, 0.1)) for _ in range(4)]
    model = ClearanceModel(arm, obstacles, margin=0.02, floor=ipoa.Floor(-0.3))
    q = rng.uniform(np.maximum(arm.lower, -3), np.minimum(arm.upper, 3), (60, arm.dof))
    fast = model.compute(arm.compute_body_points(q)[0])
    reference = np.array([model.compute_reference(x) for x in q])
    apart = reference > 0
    assert fast.shape == reference.shape == (60, model.n_pairs)
    np.testing.assert_allclose(fast[apart], reference[apart], atol=1e-9, rtol=0)
    assert np.all(fast[~apart] <= 1e-9)
    kinds = {pair.kind for pair in model.pairs}
    assert kinds >= {"obstacle", "floor"} and (name == "ipoa6" or "self" in kinds)


def test_box_and_cylinder_bounds_follow_the_shape_not_its_bounding_ball(rng):
    """A shelf board and a long rod: their bounding balls are as large as they are, so a
    capsule beside them has a ball bound far below its clearance. The bound compute() culls
    with is the capsule midpoint's distance to the shape itself, less the capsule's half
    length and radius: still a lower bound, and within half a capsule length of the exact
    value, so capsules a few centimetres from the board are culled."""
    arm = ipoa.load_arm("panda")
    board = ipoa.Box([0.45, 0.0, 0.4], [0.6, 1.2, 0.02])
    rod = ipoa.Cylinder([0.0, 0.5, 0.5], 0.02, 1.2, [0.7071068, 0.0, 0.0, 0.7071068])
    others = [ipoa.Sphere([0.8 * np.cos(t), 0.8 * np.sin(t), -0.4], 0.05) for t in np.linspace(0, 6, 6)]  # beyond _CULL_ABOVE
    model = ClearanceModel(arm, [board, rod, *others], margin=0.005)
    assert len(model.obstacles) == 8
    q = rng.uniform(arm.lower, arm.upper, (200, arm.dof))
    segments = arm.compute_body_points(q)[0]
    exact = model.compute(segments)
    threshold = 0.02
    culled = model.compute(segments, exact_below=threshold)
    capsule = model.pair_capsules[:, 0]
    half = np.array([0.5 * arm.capsules[c].length for c in capsule])
    middle = 0.5 * (segments[..., 0, :] + segments[..., 1, :])[:, capsule]  # (B, P, 3)
    reach = half + model.radii[capsule]
    for label, shape in (("box0", board), ("cylinder1", rod)):
        column = np.array([pair.other == label for pair in model.pairs])
        e, c = exact[:, column], culled[:, column]
        assert np.all(c <= e + 1e-12)  # a lower bound
        assert np.all(c >= np.minimum(e - half[column], threshold) - 1e-9)  # within half a capsule (or culled for the batch)
        ball = np.linalg.norm(middle[:, column] - shape.center, axis=-1) - reach[column] - shape.bounding_radius - model.margin
        assert (ball < threshold).mean() > 0.5  # the balls would compute most elements exactly
        assert ((ball < threshold) & (c < e - 1e-6)).mean() > 0.2  # the shape's bound culls many of them
    # Capsules deep inside a large box (clearance minus a depth beyond their half length):
    # still lower bounds, with a negative threshold too.
    block = ipoa.Box([0.0, 0.0, 0.45], [0.9, 0.9, 0.9])
    model = ClearanceModel(arm, [block, *others], margin=0.005)
    exact = model.compute(segments)
    column = np.array([pair.other == "box0" for pair in model.pairs])
    assert (exact[:, column] < -0.2).any()
    for threshold in (-0.1, 0.0, 0.02):
        culled = model.compute(segments, exact_below=threshold)
        assert np.all(culled <= exact + 1e-12)
        np.testing.assert_allclose(culled[exact < threshold], exact[exact < threshold], atol=1e-12, rtol=0)


def test_culled_values_are_lower_bounds_and_exact_below_the_threshold(rng):
    arm = ipoa.load_arm("ur5")

    def turn(rng):
        q = rng.normal(size=4)
        return q / np.linalg.norm(q)

    obstacles = [ipoa.Sphere(rng.uniform(-0.8, 0.8, 3), 0.05) for _ in range(30)] + [
        ipoa.Box(rng.uniform(-0.8, 0.8, 3), [0.1, 0.2, 0.05]) for _ in range(5)
    ]
    obstacles += [ipoa.Box(rng.uniform(-0.6, 0.6, 3), [0.3, 0.1, 0.05], turn(rng)) for _ in range(4)]
    obstacles += [ipoa.Cylinder(rng.uniform(-0.6, 0.6, 3), 0.05, 0.3, turn(rng)) for _ in range(4)]
    model = ClearanceModel(arm, obstacles, margin=0.01)
    q = rng.uniform(np.maximum(arm.lower, -3), np.minimum(arm.upper, 3), (40, arm.dof))
    segments = arm.compute_body_points(q)[0]
    exact = model.compute(segments)
    culled = model.compute(segments, exact_below=0.05)
    assert np.all(culled <= exact + 1e-12)
    below = exact < 0.05
    # Exact below the threshold (boxes are computed pair by pair there: equal to rounding).
    np.testing.assert_allclose(culled[below], exact[below], atol=1e-12, rtol=0)
    assert (culled < exact - 1e-6).any()  # something was culled
    kinds = np.array([pair.other.rstrip("0123456789") for pair in model.pairs])
    assert all((below & (kinds == kind)).any() for kind in ("sphere", "box", "cylinder"))
    # Boxes and cylinders are culled configuration by configuration.
    assert all((~below & (kinds == kind) & (culled < exact - 1e-6)).any() for kind in ("box", "cylinder"))
    # Self-collision pairs too, element by element when few are near (a low threshold);
    # when most are near, every one is exact.
    self_pairs = np.array([pair.kind == "self" for pair in model.pairs])
    for threshold, some_culled in ((0.02, True), (10.0, False)):
        culled = model.compute(segments, exact_below=threshold)[:, self_pairs]
        exact_self, near = exact[:, self_pairs], exact[:, self_pairs] < threshold
        assert np.all(culled <= exact_self + 1e-12)
        np.testing.assert_allclose(culled[near], exact_self[near], atol=1e-12, rtol=0)
        assert near.any() and (culled < exact_self - 1e-6).any() == some_culled
    # One threshold per configuration and pair: exact wherever below its own threshold.
    thresholds = rng.uniform(0.0, 0.1, exact.shape)
    culled = model.compute(segments, exact_below=thresholds)
    near = exact < thresholds
    assert np.all(culled <= exact + 1e-12)
    np.testing.assert_allclose(culled[near], exact[near], atol=1e-12, rtol=0)
    for kind in ("box", "cylinder", "self"):
        column = np.array([pair.kind == "self" if kind == "self" else pair.other.startswith(kind) for pair in model.pairs])
        assert (near & column).any() and (~near & column & (culled < exact - 1e-6)).any()
    # An empty batch has no clearances, culled or not.
    empty = arm.compute_body_points(np.zeros((0, arm.dof)))[0]
    assert model.compute(empty, exact_below=0.05).shape == model.compute(empty).shape == (0, model.n_pairs)
