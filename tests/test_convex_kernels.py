"""The compiled convex distances (ipoa/kernels/convex.py) against Coal, their reference.

GJK on support functions, one shape against another (every core: point, segment, box,
cylinder, hull, each placed at random), and the exact level's whole nearest-part search
(``ExactModel`` with ``backend="compiled"`` against ``backend="coal"``) on random poses of
the UR5 and the Panda among spheres, boxes and cylinders, with the floor and the
self-collision pairs. Separated shapes agree within ``SEPARATED``; overlapping ones are
either computed exactly (a point in a hull, the floor) or left to Coal (then equal to it).
"""

from __future__ import annotations

import coal
import numpy as np
import pytest
from test_exact import _mixed_obstacles

import ipoa
from ipoa.collision.clearance import ClearanceModel
from ipoa.collision.exact import EXACT_SLACK, ExactGeometry, ExactModel, _shape_tables
from ipoa.errors import InvalidInputError
from ipoa.model.obstacles import quaternion_to_matrix

convex = pytest.importorskip("ipoa.kernels.convex")
if not convex.HAVE_NUMBA:
    pytest.skip("numba is not installed: the exact level runs on Coal", allow_module_level=True)

SEPARATED = 1e-9
"""[m] Compiled against Coal for separated shapes: both stop GJK at a relative tolerance of
1e-10 (ours returns the support-plane separation, a lower bound within 1e-10 |v| of |v|,
or within 1e-10 m at a stall, else the element goes to Coal); 100x under EXACT_SLACK."""
CURVED = 1e-8
"""[m] The same for pairs with a cylinder: near contact Coal's GJK on a curved core stops
early (seen 2e-9 off at 3e-5 m)."""
OVERLAP = 1e-6
"""[m] Exact depths (a point in a hull) against Coal's EPA, which stops at its own tolerance."""


def _arms() -> dict[str, ipoa.Arm]:
    return {
        "ur5": ipoa.load_arm("ur5"),
        "panda": ipoa.load_arm({"name": "panda", "fixed": {"panda_finger_joint1": 0.04, "panda_finger_joint2": 0.04}}),
        "xarm7": ipoa.load_arm("xarm7"),
        "z1": ipoa.load_arm("z1"),
    }


ARMS = _arms()


def _random_q(arm: ipoa.Arm, rng: np.random.Generator, n: int) -> np.ndarray:
    lower = np.maximum(arm.model.lowerPositionLimit, -np.pi)
    upper = np.minimum(arm.model.upperPositionLimit, np.pi)
    return rng.uniform(lower, upper, size=(n, arm.dof))


def _shapes(rng: np.random.Generator) -> list[coal.CollisionGeometry]:
    """One shape of each core: a sphere, a capsule, a box, a cylinder and a link's hull."""
    hull = ExactGeometry.for_arm(ARMS["panda"]).part_shapes[8]  # the hand's convex hull
    assert isinstance(hull, coal.ConvexBase)
    return [
        coal.Sphere(rng.uniform(0.02, 0.1)),
        coal.Capsule(rng.uniform(0.01, 0.05), rng.uniform(0.05, 0.3)),
        coal.Box(*rng.uniform(0.02, 0.3, 3)),
        coal.Cylinder(rng.uniform(0.02, 0.1), rng.uniform(0.05, 0.3)),
        hull,
    ]


def _tables(shapes: list) -> tuple:
    """The shape tables of compute_shape_distance, packed as the exact level packs them."""
    return _shape_tables(shapes)


def test_every_pair_of_cores_agrees_with_coal_or_is_left_to_it(rng):
    """Random placements of every pair of cores (and each against the floor), from well apart
    to deep overlap: a separated pair within SEPARATED of Coal, an overlapping one either
    exact (a sphere's centre in a hull: its nearest face plane; the floor) or flagged with an
    upper bound not below Coal's depth."""
    request = coal.DistanceRequest()
    request.gjk_tolerance = 1e-10
    computed = {"separated": 0, "overlap": 0, "flagged": 0}
    for trial in range(40):
        shapes = _shapes(rng)
        tables = _tables(shapes)
        for a in range(len(shapes)):
            for b in range(len(shapes)):
                for _ in range(6):
                    scale = rng.choice([0.05, 0.2, 0.6])
                    Ra, Rb = quaternion_to_matrix(_unit(rng)), quaternion_to_matrix(_unit(rng))
                    ta, tb = rng.normal(size=3) * 0.1, rng.normal(size=3) * scale
                    pose = np.zeros((2, 12))
                    pose[0, :9], pose[0, 9:] = Ra.reshape(9), ta
                    pose[1, :9], pose[1, 9:] = Rb.reshape(9), tb
                    d, refer = convex.compute_shape_distance(pose, a, b, *tables)
                    ref = coal.distance(shapes[a], coal.Transform3s(Ra, ta), shapes[b], coal.Transform3s(Rb, tb), request, coal.DistanceResult())
                    if refer:
                        computed["flagged"] += 1
                        assert ref <= d + OVERLAP, (a, b, ref, d)
                    elif ref > 1e-6:
                        computed["separated"] += 1
                        assert abs(d - ref) <= (CURVED if 3 in (a, b) else SEPARATED), (a, b, ref, d)
                    else:
                        computed["overlap"] += 1
                        assert abs(d - ref) <= OVERLAP, (a, b, ref, d)
        if trial == 0:  # the floor: the lowest point of each shape
            for a in range(len(shapes)):
                Ra = quaternion_to_matrix(_unit(rng))
                ta = rng.normal(size=3) * 0.1
                pose = np.zeros((2, 12))
                pose[0, :9], pose[0, 9:], pose[1, 11] = Ra.reshape(9), ta, 0.02
                d, refer = convex.compute_shape_distance(pose, a, -1, *tables)
                floor = ipoa.Floor(0.02)
                ref = coal.distance(shapes[a], coal.Transform3s(Ra, ta), floor.to_coal(), floor.transform, request, coal.DistanceResult())
                assert not refer and abs(d - ref) <= SEPARATED
    assert min(computed.values()) > 20, computed
    assert computed["flagged"] < computed["overlap"] + computed["separated"]


def _unit(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


@pytest.mark.parametrize("robot", ["ur5", "panda", "xarm7", "z1"])
def test_the_compiled_nearest_part_search_equals_the_coal_loop(robot, rng):
    """ExactModel._closest compiled against Coal, on random poses among spheres, boxes and
    cylinders, the floor and the self pairs: the same distances (separated within SEPARATED,
    overlaps within OVERLAP, or the same, when Coal computed them), and the parts it names
    are at that distance (Coal on them says so)."""
    arm = ARMS[robot]
    model = ClearanceModel(arm, _mixed_obstacles(rng, 12, large=True), floor=ipoa.Floor(0.1))
    fast, ref = ExactModel(model, backend="compiled"), ExactModel(model, backend="coal")
    q = _random_q(arm, rng, 60)
    pairs = np.flatnonzero(fast.covered_pairs)
    qq, pp = np.repeat(q, len(pairs), axis=0), np.tile(pairs, len(q))
    d_fast, a_fast, b_fast = fast._closest(qq, pp)
    d_ref, _, _ = ref._closest(qq, pp)
    separated = d_ref > 1e-6
    kinds = np.array([model.pairs[k].kind for k in pp])
    assert {"obstacle", "floor", "self"} <= set(kinds[separated]) and (~separated).sum() > 20
    assert np.abs(d_fast - d_ref)[separated].max() <= SEPARATED
    assert np.abs(d_fast - d_ref)[~separated].max() <= OVERLAP
    # The named parts: Coal's distance of that row is the distance returned.
    rotation, translation, _ = fast.geometry.part_placements(qq)
    for m in rng.choice(len(pp), 300, replace=False):
        a, b = int(a_fast[m]), int(b_fast[m])
        d = fast._coal_row(rotation[m, a], translation[m, a], rotation[m, max(b, 0)], translation[m, max(b, 0)], a, b, int(pp[m]))
        assert abs(d - d_fast[m]) <= (SEPARATED if d > 1e-6 else OVERLAP), (m, kinds[m], d, d_fast[m])
        if kinds[m] == "self":
            assert b_fast[m] >= 0 and fast.geometry.part_capsule[b_fast[m]] == model.pair_capsules[pp[m], 1]
        else:
            assert b_fast[m] == -1
        assert fast.geometry.part_capsule[a_fast[m]] == model.pair_capsules[pp[m], 0]


@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_exact_clearances_on_a_plans_configurations_match_coal(robot):
    """ExactModel.compute, compiled and by Coal, on every sample of a planned peer-scene motion
    and every covered pair: within SEPARATED where clear, OVERLAP where not; contact() names
    the same parts (whose distances are not tied)."""
    from ipoa.peers import peer_scenes

    problem = peer_scenes(robot, 1)[0]
    plan = ipoa.plan(problem, seed=0)
    assert plan.success and plan.certificate.min_clearance_lower_bound >= 0
    _, q = plan.trajectory.sample(0.01)
    fast = ExactModel(problem.clearance_model, backend="compiled")
    ref = ExactModel(problem.clearance_model, backend="coal")
    pairs = np.flatnonzero(fast.covered_pairs)
    qq, pp = np.repeat(q, len(pairs), axis=0), np.tile(pairs, len(q))
    c_fast, c_ref = fast.compute(qq, pp), ref.compute(qq, pp)
    clear = c_ref > 1e-6
    assert np.abs(c_fast - c_ref)[clear].max() <= SEPARATED
    if (~clear).any():
        assert np.abs(c_fast - c_ref)[~clear].max() <= OVERLAP
    assert fast.elements == ref.elements == len(pp)
    nearest = int(np.argmin(c_ref))
    contact_fast, contact_ref = fast.contact(qq[nearest], int(pp[nearest])), ref.contact(qq[nearest], int(pp[nearest]))
    assert (contact_fast.body, contact_fast.part, contact_fast.other, contact_fast.other_part) == (
        contact_ref.body,
        contact_ref.part,
        contact_ref.other,
        contact_ref.other_part,
    )
    assert abs(contact_fast.distance - contact_ref.distance) <= SEPARATED
    assert SEPARATED < EXACT_SLACK


def test_the_back_end_is_chosen_and_checked(monkeypatch):
    model = ClearanceModel(ARMS["ur5"], [ipoa.Sphere([0.4, 0.0, 0.3], 0.1)])
    assert ExactModel(model).backend == "compiled"
    monkeypatch.setenv("IPOA_FITNESS_BACKEND", "numpy")
    assert ExactModel(model).backend == "coal"  # the numpy path imports no numba
    with pytest.raises(InvalidInputError) as err:
        ExactModel(model, backend="gjk")
    assert err.value.field == "backend"
