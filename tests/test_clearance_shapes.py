"""Capsule-box and capsule-cylinder clearances of the batched numpy path, held to Coal.

``compute_segment_box_distances`` (closed form) and ``compute_segment_cylinder_distances``
(closed forms, Newton with a convexity certificate near the rims) must agree with
``coal.distance`` to 1e-9 m wherever Coal reports the bodies apart, and be negative wherever
Coal reports an overlap. Coal runs with a GJK tolerance of 1e-10 (as in
``ClearanceModel.compute_reference``): with its default, 1e-6 relative, Coal's own
capsule-cylinder distances are up to ~2.5e-6 m too large.
"""

from __future__ import annotations

import zlib

import coal
import numpy as np
import pytest

import ipoa.kernels.distances as clearance_module
from ipoa.collision.clearance import ClearanceModel, capsule_to_coal
from ipoa.kernels.distances import compute_paired_segment_box_distances, compute_segment_box_distances, compute_segment_cylinder_distances
from ipoa.model.obstacles import Box, Cylinder, Floor, Sphere
from ipoa.robots.loading import load_arm

TOL = 1e-9  # [m] agreement with Coal where apart
EXACT = 1e-12  # [m] agreement with values known in closed form

_REQUEST = coal.DistanceRequest()
_REQUEST.gjk_tolerance = 1e-10
_RESULT = coal.DistanceResult()


def coal_distance(a: np.ndarray, b: np.ndarray, radius: float, obstacle) -> float:
    """Coal's signed distance between the capsule a -> b (radius) and the obstacle."""
    capsule, pose = capsule_to_coal(a, b, radius)
    _RESULT.clear()
    return coal.distance(capsule, pose, obstacle.to_coal(), obstacle.transform, _REQUEST, _RESULT)


def fast_distance(a: np.ndarray, b: np.ndarray, radius: float, obstacle) -> float:
    """The numpy path's signed distance for the same pair."""
    a = np.asarray(a, dtype=float)[None]
    b = np.asarray(b, dtype=float)[None]
    if isinstance(obstacle, Box):
        d = compute_segment_box_distances(a, b, obstacle.center[None], obstacle.rotation[None], 0.5 * obstacle.size[None])
    else:
        d = compute_segment_cylinder_distances(
            a, b, obstacle.center[None], obstacle.rotation[None], np.array([obstacle.radius]), np.array([0.5 * obstacle.length])
        )
    return float(d[0, 0]) - radius


def random_quaternion(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def random_box(rng: np.random.Generator) -> Box:
    return Box(rng.uniform(-0.3, 0.3, 3), rng.uniform(0.02, 0.8, 3), random_quaternion(rng))


def random_cylinder(rng: np.random.Generator) -> Cylinder:
    return Cylinder(rng.uniform(-0.3, 0.3, 3), rng.uniform(0.02, 0.4), rng.uniform(0.04, 0.8), random_quaternion(rng))


def to_world(obstacle, p_local: np.ndarray) -> np.ndarray:
    return obstacle.center + obstacle.rotation @ p_local


def assert_overlaps(obstacle, cases, radius: float) -> None:
    """Segments ``(a_local, b_local, exact)`` overlapping ``obstacle`` (in its frame): the
    closed form is ``exact`` (< 0) for the bare axis and ``exact - radius`` for a capsule,
    and Coal sees the capsule overlap too."""
    for a_local, b_local, exact in cases:
        a, b = to_world(obstacle, a_local), to_world(obstacle, b_local)
        assert exact < 0
        assert fast_distance(a, b, 0.0, obstacle) == pytest.approx(exact, abs=EXACT)
        assert fast_distance(a, b, radius, obstacle) == pytest.approx(exact - radius, abs=EXACT)
        assert coal_distance(a, b, radius, obstacle) < 0


def check_against_coal(cases) -> tuple[int, int]:
    """Assert agreement for ``(a, b, radius, obstacle)`` cases; returns (#apart, #overlapping)."""
    apart = overlapping = 0
    for a, b, r, obstacle in cases:
        reference = coal_distance(a, b, r, obstacle)
        fast = fast_distance(a, b, r, obstacle)
        if reference > 0:
            apart += 1
            assert fast == pytest.approx(reference, abs=TOL), (a, b, r, obstacle)
        else:
            overlapping += 1
            assert fast < 0, (a, b, r, obstacle, reference, fast)
    return apart, overlapping


def random_cases(rng: np.random.Generator, make, n: int):
    cases = []
    for _ in range(n):
        obstacle = make(rng)
        a = rng.uniform(-1.0, 1.0, 3)
        b = a + rng.normal(size=3) * rng.uniform(0.0, 0.8)
        cases.append((a, b, float(rng.uniform(0.0, 0.1)), obstacle))
    return cases


# --- random pairs against Coal -------------------------------------------------------------


@pytest.mark.parametrize("make", [random_box, random_cylinder], ids=["box", "cylinder"])
def test_random_pairs_agree_with_coal(make) -> None:
    rng = np.random.default_rng(20240601)
    apart, overlapping = check_against_coal(random_cases(rng, make, 3000))
    assert apart > 2000 and overlapping > 50  # both regimes exercised


@pytest.mark.parametrize("make", [random_box, random_cylinder], ids=["box", "cylinder"])
def test_random_close_pairs_agree_with_coal(make) -> None:
    """Segments placed near the obstacle's surface (distances mostly below a few cm)."""
    rng = np.random.default_rng(7)
    cases = []
    for _ in range(1500):
        obstacle = make(rng)
        # A point just outside (or inside) the bounding sphere's reach, and a short segment.
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        mid = obstacle.center + direction * obstacle.bounding_radius * rng.uniform(0.3, 1.1)
        half = rng.normal(size=3) * rng.uniform(0.0, 0.3)
        cases.append((mid - half, mid + half, float(rng.uniform(0.0, 0.02)), obstacle))
    apart, overlapping = check_against_coal(cases)
    assert apart > 300 and overlapping > 100


def test_batched_shapes_match_single_calls() -> None:
    rng = np.random.default_rng(3)
    boxes = [random_box(rng) for _ in range(4)]
    cylinders = [random_cylinder(rng) for _ in range(3)]
    a = rng.uniform(-1, 1, (5, 2, 3, 3))
    b = a + rng.normal(size=a.shape) * 0.4
    d_box = compute_segment_box_distances(
        a, b, np.array([o.center for o in boxes]), np.array([o.rotation for o in boxes]), np.array([0.5 * o.size for o in boxes])
    )
    d_cyl = compute_segment_cylinder_distances(
        a,
        b,
        np.array([o.center for o in cylinders]),
        np.array([o.rotation for o in cylinders]),
        np.array([o.radius for o in cylinders]),
        np.array([0.5 * o.length for o in cylinders]),
    )
    assert d_box.shape == (5, 2, 3, 4) and d_cyl.shape == (5, 2, 3, 3)
    for idx in np.ndindex(5, 2, 3):
        for k, o in enumerate(boxes):
            assert d_box[idx + (k,)] == pytest.approx(fast_distance(a[idx], b[idx], 0.0, o), abs=1e-15)
        for k, o in enumerate(cylinders):
            assert d_cyl[idx + (k,)] == pytest.approx(fast_distance(a[idx], b[idx], 0.0, o), abs=1e-15)


def test_paired_box_distances_match_the_batched_form() -> None:
    """Segment m against box m (the culled path of the clearance model) equals the all-pairs
    form's diagonal to rounding, also for segments through and inside the boxes."""
    rng = np.random.default_rng(4)
    boxes = [random_box(rng) for _ in range(200)]
    centers, rotations = np.array([o.center for o in boxes]), np.array([o.rotation for o in boxes])
    half = np.array([0.5 * o.size for o in boxes])
    a = centers + rng.normal(size=(200, 3)) * 0.3
    b = a + rng.normal(size=(200, 3)) * 0.4
    paired = compute_paired_segment_box_distances(a, b, centers, rotations, half)
    full = compute_segment_box_distances(a[:, None], b[:, None], centers, rotations, half)[:, 0, :]
    np.testing.assert_allclose(paired, np.diag(full), atol=EXACT, rtol=0)
    assert (paired < 0).sum() > 20 and (paired > 0).sum() > 20


# --- independent checks: dense sampling along the segment ----------------------------------


def box_point_sd(obstacle: Box, p: np.ndarray) -> np.ndarray:
    local = (p - obstacle.center) @ obstacle.rotation
    excess = np.abs(local) - 0.5 * obstacle.size
    outside = np.linalg.norm(np.maximum(excess, 0.0), axis=-1)
    return np.where(np.any(excess > 0, axis=-1), outside, excess.max(axis=-1))


def cylinder_point_sd(obstacle: Cylinder, p: np.ndarray) -> np.ndarray:
    local = (p - obstacle.center) @ obstacle.rotation
    er = np.hypot(local[..., 0], local[..., 1]) - obstacle.radius
    ez = np.abs(local[..., 2]) - 0.5 * obstacle.length
    outside = np.hypot(np.maximum(er, 0.0), np.maximum(ez, 0.0))
    return np.where((er > 0) | (ez > 0), outside, np.maximum(er, ez))


@pytest.mark.parametrize("make, point_sd", [(random_box, box_point_sd), (random_cylinder, cylinder_point_sd)], ids=["box", "cylinder"])
def test_against_dense_sampling(make, point_sd) -> None:
    """The minimum over the segment of the point signed distance, overlap included: never
    above the sampled minimum, and below it by no more than the sampling can miss."""
    rng = np.random.default_rng(11)
    t = np.linspace(0.0, 1.0, 20001)
    for a, b, _, obstacle in random_cases(rng, make, 400):
        sampled = point_sd(obstacle, a + t[:, None] * (b - a)).min()
        fast = fast_distance(a, b, 0.0, obstacle)
        assert fast <= sampled + EXACT
        assert fast >= sampled - np.linalg.norm(b - a) * (t[1] - t[0]) / 2 - EXACT


def test_cylinder_fast_path_matches_bisection() -> None:
    """The closed forms and Newton agree with plain subgradient bisection on every case."""
    rng = np.random.default_rng(5)
    n = 50000
    A = rng.uniform(-1, 1, (n, 3))
    D = rng.normal(size=(n, 3)) * rng.uniform(0, 1, (n, 1))
    D[:3000, :2] = 0.0  # along the axis
    D[3000:6000, 2] = 0.0  # parallel to the caps
    D[6000:7000] = 0.0  # points
    R = rng.uniform(0.02, 0.5, n)
    H = rng.uniform(0.02, 0.5, n)
    fast = clearance_module._cylinder_signed_distance_local(A.T.copy(), D.T.copy(), R, H)
    slow = clearance_module._cylinder_bisection(*A.T, *D.T, R, H)
    # Bisection is within |D| 2**-47 of the minimum, the fast path within 1e-13.
    assert np.all(np.abs(fast - slow) <= 1e-13 + np.linalg.norm(D, axis=1) * 2.0**-47 + 1e-15)


# --- special placements with known distances -----------------------------------------------


def _perpendicular(rng: np.random.Generator, n: np.ndarray) -> np.ndarray:
    v = np.cross(n, rng.normal(size=3))
    return v / np.linalg.norm(v)


BOX_FEATURES = ["face", "edge", "corner"]


@pytest.mark.parametrize("feature", BOX_FEATURES)
@pytest.mark.parametrize("delta", [0.05, 1e-3, 1e-7, 0.0])
def test_box_segment_near_face_edge_corner(feature: str, delta: float) -> None:
    """A segment in the plane ``n . x = h_B(n) + delta`` through ``q + delta n``, with ``q`` on
    a face, edge or corner and ``n`` in its normal cone, is exactly ``delta`` from the box
    (parallel to a face for ``feature="face"``, touching for ``delta=0``)."""
    rng = np.random.default_rng(zlib.crc32(f"box-{feature}-{delta}".encode()))
    for _ in range(30):
        box = random_box(rng)
        h = 0.5 * box.size
        signs = rng.choice([-1.0, 1.0], 3)
        if feature == "face":
            i = rng.integers(3)
            q = rng.uniform(-0.9, 0.9, 3) * h
            q[i] = signs[i] * h[i]
            n = np.zeros(3)
            n[i] = signs[i]
        elif feature == "edge":
            k = rng.integers(3)  # the edge runs along axis k
            q = signs * h
            q[k] = rng.uniform(-0.9, 0.9) * h[k]
            n = signs * rng.uniform(0.1, 1.0, 3)
            n[k] = 0.0
        else:
            q = signs * h
            n = signs * rng.uniform(0.1, 1.0, 3)
        n /= np.linalg.norm(n)
        direction = _perpendicular(rng, n) * rng.uniform(0.0, 0.6)
        mid = q + delta * n
        s = rng.uniform(-1.0, 1.0)  # where the touching point sits along the segment
        a_local, b_local = mid - (1 + s) * direction, mid + (1 - s) * direction
        a, b = to_world(box, a_local), to_world(box, b_local)
        fast = fast_distance(a, b, 0.0, box)
        assert fast == pytest.approx(delta, abs=EXACT)
        if delta > 0:
            assert coal_distance(a, b, 0.0, box) == pytest.approx(delta, abs=TOL)
            # The capsule radius is subtracted, also across zero.
            assert fast_distance(a, b, 2 * delta, box) == pytest.approx(-delta, abs=EXACT)


def test_box_parallel_segments() -> None:
    """Segments parallel to a box axis beyond a face, an edge and a corner region."""
    box = Box([0.1, -0.2, 0.3], [0.4, 0.6, 0.2], random_quaternion(np.random.default_rng(1)))
    h = 0.5 * box.size
    cases = [
        # (a_local, b_local, exact distance)
        (np.array([h[0] + 0.1, -0.1, 0.0]), np.array([h[0] + 0.1, 0.1, 0.0]), 0.1),  # over a face
        (np.array([h[0] + 0.1, -2.0, 0.0]), np.array([h[0] + 0.1, 2.0, 0.0]), 0.1),  # longer than the box
        (np.array([h[0] + 0.03, h[1] + 0.04, -1.0]), np.array([h[0] + 0.03, h[1] + 0.04, 1.0]), 0.05),  # along an edge
        (np.array([h[0] + 0.03, h[1] + 0.04, h[2] + 0.5]), np.array([h[0] + 0.03, h[1] + 0.04, h[2] + 1.0]), np.sqrt(0.03**2 + 0.04**2 + 0.5**2)),
        (np.array([h[0] + 0.2, 0.0, 0.0]), np.array([h[0] + 0.2, 0.0, 0.0]), 0.2),  # a point
    ]
    for a_local, b_local, exact in cases:
        a, b = to_world(box, a_local), to_world(box, b_local)
        assert fast_distance(a, b, 0.0, box) == pytest.approx(exact, abs=EXACT)
        assert fast_distance(b, a, 0.0, box) == pytest.approx(exact, abs=EXACT)
        assert coal_distance(a, b, 0.0, box) == pytest.approx(exact, abs=TOL)


def test_box_segments_inside_and_through() -> None:
    """Overlap: minus the depth of the segment's deepest point."""
    box = Box([0.0, 0.1, 0.2], [0.6, 0.4, 0.3], random_quaternion(np.random.default_rng(2)))
    h = 0.5 * box.size
    cases = [
        (np.array([-0.1, 0.0, 0.0]), np.array([0.1, 0.0, 0.0]), -min(h)),  # through the centre, inside
        (np.array([-1.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]), -min(h)),  # through the centre, out both sides
        (np.array([0.2, 0.05, 0.0]), np.array([0.25, 0.05, 0.0]), max(0.2 - h[0], 0.05 - h[1], -h[2])),  # inside, off centre
        (np.array([0.0, 0.0, 0.0]), np.array([0.0, 0.0, 0.0]), -min(h)),  # a point at the centre
        (np.array([0.0, 0.0, 0.1]), np.array([0.0, 0.0, 1.0]), max(0.1 - h[2], -h[0], -h[1])),  # from inside out
    ]
    assert_overlaps(box, cases, radius=0.01)


@pytest.mark.parametrize("feature", ["side", "cap", "rim"])
@pytest.mark.parametrize("delta", [0.05, 1e-3, 1e-7, 0.0])
def test_cylinder_segment_near_side_cap_rim(feature: str, delta: float) -> None:
    """As for the box: a segment through ``q + delta n`` perpendicular to ``n``, ``n`` normal
    to the cylinder at ``q``, is exactly ``delta`` away."""
    rng = np.random.default_rng(zlib.crc32(f"cylinder-{feature}-{delta}".encode()))
    for _ in range(30):
        cylinder = random_cylinder(rng)
        R, H = cylinder.radius, 0.5 * cylinder.length
        alpha = rng.uniform(0, 2 * np.pi)
        radial = np.array([np.cos(alpha), np.sin(alpha), 0.0])
        up = np.array([0.0, 0.0, rng.choice([-1.0, 1.0])])
        if feature == "side":
            q = R * radial + up * rng.uniform(-0.9, 0.9) * H
            n = radial
        elif feature == "cap":
            q = rng.uniform(0.0, 0.9) * R * radial + H * up
            n = up
        else:
            q = R * radial + H * up
            beta = rng.uniform(0.05, np.pi / 2 - 0.05)
            n = np.cos(beta) * radial + np.sin(beta) * up
        direction = _perpendicular(rng, n) * rng.uniform(0.0, 0.6)
        s = rng.uniform(-1.0, 1.0)
        mid = q + delta * n
        a, b = to_world(cylinder, mid - (1 + s) * direction), to_world(cylinder, mid + (1 - s) * direction)
        fast = fast_distance(a, b, 0.0, cylinder)
        assert fast == pytest.approx(delta, abs=EXACT)
        if delta > 0:
            # Coal's GJK converges poorly on a curved surface the segment nearly touches
            # along a line: at delta = 1e-7 it is off by up to ~5e-7 (1e-6 tolerance, it even
            # reports contact). The exact value above is the real check there.
            coal_tol = TOL if delta >= 1e-3 else 1e-6
            assert coal_distance(a, b, 0.0, cylinder) == pytest.approx(delta, abs=coal_tol)
            assert fast_distance(a, b, 2 * delta, cylinder) == pytest.approx(-delta, abs=EXACT)


def test_cylinder_parallel_and_perpendicular_segments() -> None:
    rng = np.random.default_rng(4)
    for _ in range(50):
        cylinder = random_cylinder(rng)
        R, H = cylinder.radius, 0.5 * cylinder.length
        alpha = rng.uniform(0, 2 * np.pi)
        radial = np.array([np.cos(alpha), np.sin(alpha), 0.0])
        delta = rng.uniform(1e-6, 0.2)
        # Parallel to the axis, off the side: delta where the z ranges overlap, else the rim.
        z0 = rng.uniform(-2 * H, 2 * H)
        z1 = z0 + rng.uniform(0.0, 2 * H)
        gap = max(z0 - H, -H - z1, 0.0)
        a_local = (R + delta) * radial + [0, 0, z0]
        b_local = (R + delta) * radial + [0, 0, z1]
        exact = np.hypot(delta, gap)
        # Perpendicular to the axis (parallel to the caps), above a cap.
        offset = rng.uniform(0.0, 2 * R)
        c_local = offset * radial + [0, 0, H + delta] - 3 * R * np.array([-radial[1], radial[0], 0.0])
        d_local = c_local + 6 * R * rng.uniform(0.0, 1.0) * np.array([-radial[1], radial[0], 0.0])
        # Exact: over the cap disk -> delta, else hypot(least rho - R, delta).
        t = np.clip(-(c_local[:2] @ (d_local - c_local)[:2]) / max(np.sum((d_local - c_local)[:2] ** 2), 1e-300), 0, 1)
        least_rho = np.linalg.norm(c_local[:2] + t * (d_local - c_local)[:2])
        exact_cap = delta if least_rho <= R else np.hypot(least_rho - R, delta)
        for (p, q), value in [((a_local, b_local), exact), ((c_local, d_local), exact_cap)]:
            a, b = to_world(cylinder, p), to_world(cylinder, q)
            assert fast_distance(a, b, 0.0, cylinder) == pytest.approx(value, abs=EXACT)
            assert coal_distance(a, b, 0.0, cylinder) == pytest.approx(value, abs=TOL)


def test_cylinder_segments_inside_and_through() -> None:
    cylinder = Cylinder([0.1, 0.0, -0.1], 0.15, 0.5, random_quaternion(np.random.default_rng(6)))
    R, H = cylinder.radius, 0.5 * cylinder.length
    cases = [
        (np.array([0.0, 0.0, -0.1]), np.array([0.0, 0.0, 0.1]), -min(R, H)),  # along the axis, inside
        (np.array([0.0, 0.0, -1.0]), np.array([0.0, 0.0, 1.0]), -min(R, H)),  # along the axis, through both caps
        (np.array([-1.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]), -min(R, H)),  # across, through the centre
        (np.array([0.05, 0.0, 0.2]), np.array([0.05, 0.0, 0.2]), max(0.05 - R, 0.2 - H)),  # a point inside
        (np.array([-1.0, 0.1, 0.2]), np.array([1.0, 0.1, 0.2]), max(0.1 - R, 0.2 - H)),  # across, off centre
    ]
    assert_overlaps(cylinder, cases, radius=0.02)


@pytest.mark.parametrize("make", [random_box, random_cylinder], ids=["box", "cylinder"])
def test_degenerate_segments(make) -> None:
    """a == b: the capsule is a ball; Coal and the point signed distance agree."""
    rng = np.random.default_rng(8)
    point_sd = box_point_sd if make is random_box else cylinder_point_sd
    signs = set()
    for _ in range(300):
        obstacle = make(rng)
        p = obstacle.center + rng.normal(size=3) * obstacle.bounding_radius * 0.8
        r = float(rng.uniform(0.0, 0.05))
        fast = fast_distance(p, p.copy(), r, obstacle)
        assert fast == pytest.approx(float(point_sd(obstacle, p)) - r, abs=EXACT)
        reference = coal_distance(p, p.copy(), r, obstacle)
        if reference > 0:
            assert fast == pytest.approx(reference, abs=TOL)
        else:
            assert fast < 0
        signs.add(reference > 0)
    assert signs == {True, False}


# --- end to end: ClearanceModel.compute against compute_reference -------------------------


def _scene_near_arm(rng: np.random.Generator):
    def near() -> np.ndarray:
        direction = rng.normal(size=3)
        return direction / np.linalg.norm(direction) * rng.uniform(0.15, 0.8)

    boxes = [Box(near(), rng.uniform(0.04, 0.3, 3), random_quaternion(rng)) for _ in range(6)]
    cylinders = [Cylinder(near(), rng.uniform(0.02, 0.12), rng.uniform(0.05, 0.5), random_quaternion(rng)) for _ in range(6)]
    return boxes, cylinders


def test_model_compute_matches_reference_for_the_paper_arm() -> None:
    rng = np.random.default_rng(42)
    arm = load_arm("ipoa6")
    boxes, cylinders = _scene_near_arm(rng)
    obstacles = [x for pair in zip(boxes, cylinders) for x in pair] + [Sphere([0.3, 0.3, 0.3], 0.1)]
    model = ClearanceModel(arm, obstacles, margin=0.03, floor=Floor(-0.3))
    q = rng.uniform(arm.lower, arm.upper, size=(300, arm.dof))
    segments, _ = arm.compute_body_points(q)
    fast = model.compute(segments)
    assert fast.shape == (300, model.n_pairs)
    reference = np.array([model.compute_reference(qk) for qk in q])
    apart = reference > 0
    assert np.all(np.abs(fast - reference)[apart] <= TOL)
    assert np.all(fast[~apart] < 0)
    # Both regimes occur for boxes and for cylinders.
    kinds = np.array([type(model.obstacles[k % len(obstacles)]).__name__ if k < model.n_obstacle_pairs else "" for k in range(model.n_pairs)])
    for kind in ("Box", "Cylinder"):
        assert apart[:, kinds == kind].sum() > 1000 and (~apart[:, kinds == kind]).sum() > 20
    # Batched over an extra leading axis, the same numbers.
    again = model.compute(segments.reshape(3, 100, *segments.shape[1:]))
    np.testing.assert_array_equal(again.reshape(fast.shape), fast)


def test_model_no_longer_calls_coal(monkeypatch) -> None:
    rng = np.random.default_rng(9)
    arm = load_arm("ipoa6")
    boxes, cylinders = _scene_near_arm(rng)
    model = ClearanceModel(arm, boxes + cylinders, margin=0.03)
    q = rng.uniform(arm.lower, arm.upper, size=(20, arm.dof))
    segments, _ = arm.compute_body_points(q)
    expected = model.compute(segments)

    def forbidden(*args, **kwargs):
        raise AssertionError("compute called coal.distance")

    monkeypatch.setattr(coal, "distance", forbidden)
    np.testing.assert_array_equal(model.compute(segments), expected)
