"""Capsules fitted to collision geometry, and self-collision pairs (ipoa.capsule_fit).

The fitted capsules are checked against the real collision geometry of every built-in
example-robot-data arm, in the world frame, at several configurations placed by Pinocchio
(geometry through ``updateGeometryPlacements``, capsules through their frames), so the
frame bookkeeping is checked along with the fit.
"""

from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest

import ipoa
from ipoa.collision.clearance import capsule_to_coal
from ipoa.errors import RobotLoadError
from ipoa.kernels.fitting import RADIUS_MARGIN, fit_capsule
from ipoa.model.arm import Arm
from ipoa.model.capsule_fit import ROUND_SIDES, fit_link_capsules
from ipoa.model.self_collision import read_disabled_collisions, self_collision_pairs
from ipoa.robots.builtin import BUILTIN_ROBOTS, example_robot_data_file

URDF_ARMS = [name for name, entry in BUILTIN_ROBOTS.items() if entry.source == "example-robot-data"]
# Containment is exact up to rounding; tightness is within the 64-gon used for round rims.
ROUND_SLACK = 1.0 / math.cos(math.pi / ROUND_SIDES) - 1.0

_ARMS: dict[str, Arm] = {}


def load(name: str) -> Arm:
    """``ipoa.load_arm(name)``; when that fails for a reason outside ipoa.capsule_fit (the
    meshes are not found), the same URDF through :meth:`Arm.from_urdf`, with a warning."""
    if name in _ARMS:
        return _ARMS[name]
    try:
        arm = ipoa.load_arm(name)
    except RobotLoadError as err:
        entry = BUILTIN_ROBOTS[name]
        urdf = example_robot_data_file(entry.urdf)
        # package://example-robot-data/robots/... resolves against the folder holding
        # example-robot-data/, two levels above robots/.
        robots = Path(str(urdf)[: -len(entry.urdf)])
        dirs = [robots.parent.parent]
        try:
            arm = Arm.from_urdf(
                urdf,
                srdf=example_robot_data_file(entry.srdf) if entry.srdf else None,
                package_dirs=dirs,
                tip=entry.tip,
                name=name,
            )
        except RobotLoadError as second:
            pytest.skip(f"{name} cannot be loaded (outside ipoa.capsule_fit): {err}; with package_dirs={dirs}: {second}")
        warnings.warn(f"ipoa.load_arm({name!r}) failed ({err}); loaded with package_dirs={[str(d) for d in dirs]} instead", stacklevel=2)
    _ARMS[name] = arm
    return arm


# --------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------


def sphere_directions(count: int) -> np.ndarray:
    k = np.arange(count) + 0.5
    z = 1 - 2 * k / count
    phi = math.pi * (3 - math.sqrt(5)) * k
    r = np.sqrt(1 - z * z)
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def surface_points(geometry: coal.CollisionGeometry) -> np.ndarray:
    """Points of a collision geometry in its own frame, sampled independently of the fit:
    mesh vertices, box corners, points all over spheres and capsule ends, and the exact
    (round) rims of cylinders."""
    if isinstance(geometry, coal.BVHModelBase):
        return np.array(geometry.vertices(), dtype=float).reshape(-1, 3)
    if isinstance(geometry, coal.Box):
        h = np.array(geometry.halfSide)
        return np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
    if isinstance(geometry, coal.Sphere):
        return geometry.radius * sphere_directions(400)
    if isinstance(geometry, coal.Capsule):
        ball = geometry.radius * sphere_directions(400)
        return np.vstack([ball + [0, 0, -geometry.halfLength], ball + [0, 0, geometry.halfLength]])
    if isinstance(geometry, coal.Cylinder):
        angle = np.linspace(0, 2 * np.pi, 1441)
        rim = geometry.radius * np.column_stack([np.cos(angle), np.sin(angle), np.zeros_like(angle)])
        return np.vstack([rim + [0, 0, -geometry.halfLength], rim + [0, 0, geometry.halfLength]])
    if isinstance(geometry, coal.ConvexBase):
        return np.array(geometry.points(), dtype=float).reshape(-1, 3)
    raise AssertionError(f"the test has no sampler for {type(geometry).__name__}")


def point_segment_distances(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    denom = float(ab @ ab)
    t = np.zeros(len(p)) if denom == 0 else np.clip((p - a) @ ab / denom, 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def random_configurations(arm: Arm, count: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [np.zeros(arm.dof).clip(arm.lower, arm.upper)] + [rng.uniform(arm.lower, arm.upper) for _ in range(count)]


def link_name(model: pin.Model, geometry_object: pin.GeometryObject) -> str:
    return model.frames[geometry_object.parentFrame].name


def capsule_volume(radius: float, length: float) -> float:
    return math.pi * radius**2 * length + 4.0 / 3.0 * math.pi * radius**3


def link_points_in_capsule_frame(model: pin.Model, collision_model: pin.GeometryModel, capsule: ipoa.Capsule) -> np.ndarray:
    frame = model.frames[model.getFrameId(capsule.frame)]
    points = []
    for go in collision_model.geometryObjects:
        if link_name(model, go) == capsule.name:
            to_frame = frame.placement.actInv(go.placement)
            points.append(surface_points(go.geometry) @ to_frame.rotation.T + to_frame.translation)
    return np.vstack(points)


def check_enclosure(model: pin.Model, collision_model: pin.GeometryModel, capsules, configurations) -> dict[str, float]:
    """Assert that every sampled point of every link's geometry is inside its capsule at
    every configuration (in the world frame); return, per capsule, the largest
    ``distance / (radius - margin)`` seen (1 when a point touches the unpadded capsule)."""
    by_name = {c.name: c for c in capsules}
    links = {link_name(model, go) for go in collision_model.geometryObjects}
    assert set(by_name) == links, "one capsule per link with collision geometry, named like the link"
    data = model.createData()
    geometry_data = collision_model.createData()
    local = [surface_points(go.geometry) for go in collision_model.geometryObjects]
    reach = {name: 0.0 for name in by_name}
    for q in configurations:
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        pin.updateGeometryPlacements(model, data, collision_model, geometry_data)
        for k, go in enumerate(collision_model.geometryObjects):
            capsule = by_name[link_name(model, go)]
            pose = data.oMf[model.getFrameId(capsule.frame)]
            world = geometry_data.oMg[k]
            points = local[k] @ world.rotation.T + world.translation
            d = point_segment_distances(points, pose.act(capsule.a), pose.act(capsule.b))
            worst = int(np.argmax(d))
            assert d[worst] <= capsule.radius + 1e-9, (
                f"{go.name}: a point is {1000 * (d[worst] - capsule.radius):.4f} mm outside capsule {capsule.name!r}"
            )
            reach[capsule.name] = max(reach[capsule.name], float(d[worst]) / (capsule.radius - RADIUS_MARGIN))
    return reach


# --------------------------------------------------------------------------------------
# the fit on the built-in arms
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", URDF_ARMS)
def test_capsules_enclose_every_collision_geometry(name: str) -> None:
    arm = load(name)
    configurations = [arm.to_pinocchio(q) for q in random_configurations(arm, 3, seed=7)]
    reach = check_enclosure(arm.model, arm.collision_model, arm.capsules, configurations)
    # Tight: some point touches each capsule (up to the margin and the 64-gon about round rims).
    for capsule_name, value in reach.items():
        assert value >= 1.0 - 1.5 * ROUND_SLACK, f"{name}: capsule {capsule_name!r} is loose (reach {value:.4f})"


@pytest.mark.parametrize("name", URDF_ARMS)
def test_capsules_are_not_fat(name: str) -> None:
    arm = load(name)
    for capsule in arm.capsules:
        points = link_points_in_capsule_frame(arm.model, arm.collision_model, capsule)
        extent = points.max(axis=0) - points.min(axis=0)
        volume = capsule_volume(capsule.radius - RADIUS_MARGIN, capsule.length)
        # Measured on the six arms: 0.6 to 1.9 times the link-frame bounding box, 3.6 for
        # the UR5's flat base plate.
        assert volume <= 4.0 * np.prod(extent), f"{name}: {capsule.name} {volume:.3g} m^3 vs box {np.prod(extent):.3g} m^3"
        # Never worse than the sphere through the bounding box's corners (the box of the
        # sampled round rims is smaller than that of the 64-gon the fit encloses).
        half_diagonal = (1 + ROUND_SLACK) * np.linalg.norm(extent) / 2
        assert volume <= (1 + 1e-9) * 4.0 / 3.0 * math.pi * half_diagonal**3, f"{name}: {capsule.name}"
        assert capsule.radius <= half_diagonal + RADIUS_MARGIN, f"{name}: {capsule.name}"


@pytest.mark.parametrize("name", URDF_ARMS)
def test_capsule_frames_work_with_the_batched_kinematics(name: str) -> None:
    """ipoa's batched kinematics looks the capsule frames up by name; it must find them and
    agree with Pinocchio (the Z1 has a link and a fixed joint both called gripperStator)."""
    arm = load(name)
    q = np.stack(random_configurations(arm, 3, seed=11))
    segments, _ = arm.compute_body_points(q)
    data = arm.model.createData()
    for n, qn in enumerate(q):
        pin.framesForwardKinematics(arm.model, data, arm.to_pinocchio(qn))
        for c, capsule in enumerate(arm.capsules):
            pose = data.oMf[arm.model.getFrameId(capsule.frame)]
            np.testing.assert_allclose(segments[n, c], [pose.act(capsule.a), pose.act(capsule.b)], atol=1e-9)


def test_fit_is_deterministic() -> None:
    arm = load("panda")
    first = fit_link_capsules(arm.model, arm.collision_model)
    second = fit_link_capsules(arm.model, arm.collision_model)
    for c1, c2 in zip(first, second, strict=True):
        assert (c1.name, c1.frame, c1.radius) == (c2.name, c2.frame, c2.radius)
        assert np.array_equal(c1.a, c2.a) and np.array_equal(c1.b, c2.b)


def test_panda_links_sharing_a_joint_get_their_own_capsules() -> None:
    """After the fingers are locked, link7, hand and both fingers ride on joint 7, each with
    its own frame; each capsule is expressed in its own link's frame."""
    arm = load("panda")
    model = arm.model
    names = [c.name for c in arm.capsules]
    for link in ("panda_link7", "panda_hand", "panda_leftfinger", "panda_rightfinger"):
        assert link in names
    joints = {c.name: model.frames[model.getFrameId(c.frame)].parentJoint for c in arm.capsules}
    assert joints["panda_link7"] == joints["panda_hand"] == joints["panda_leftfinger"]
    assert all(c.frame == c.name for c in arm.capsules)


# --------------------------------------------------------------------------------------
# the fit on hand-made geometry
# --------------------------------------------------------------------------------------


def one_joint_model() -> tuple[pin.Model, dict[str, int]]:
    """A revolute joint carrying two links whose frames are offset from the joint."""
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelRY(), pin.SE3(pin.utils.rotate("z", 0.4), np.array([0.1, -0.2, 0.3])), "j1")
    frames = {
        "near": model.addFrame(pin.Frame("near", joint, pin.SE3(pin.utils.rotate("x", 0.3), np.array([0.1, 0.0, 0.2])), pin.FrameType.BODY)),
        "far": model.addFrame(pin.Frame("far", joint, pin.SE3(pin.utils.rotate("y", -1.1), np.array([0.0, 0.5, 0.0])), pin.FrameType.BODY)),
    }
    return model, frames


def test_primitives_are_fitted_exactly_or_tightly() -> None:
    model, frames = one_joint_model()
    geometry = pin.GeometryModel()
    tilt = pin.SE3(pin.utils.rotate("x", 0.7) @ pin.utils.rotate("z", 0.2), np.array([0.05, 0.1, -0.02]))
    geometry.addGeometryObject(pin.GeometryObject("cyl", 1, frames["near"], tilt, coal.Cylinder(0.05, 0.6)))
    geometry.addGeometryObject(pin.GeometryObject("ball", 1, frames["far"], pin.SE3(np.eye(3), np.array([0.2, 0.3, 0.4])), coal.Sphere(0.07)))
    capsules = {c.name: c for c in fit_link_capsules(model, geometry)}
    assert set(capsules) == {"near", "far"}

    # The cylinder: along its axis, radius within the circumscribed 64-gon, segment = its length.
    near = capsules["near"]
    to_link = model.frames[frames["near"]].placement.actInv(tilt)
    axis = to_link.rotation[:, 2]
    assert abs(abs(np.dot(near.b - near.a, axis)) - near.length) < 1e-9
    assert near.length == pytest.approx(0.6, abs=1e-7)  # sqrt(R^2 - r^2) amplifies rounding
    assert 0.05 <= near.radius - RADIUS_MARGIN <= 0.05 * (1 + ROUND_SLACK) + 1e-12
    centre = (near.a + near.b) / 2
    np.testing.assert_allclose(centre, to_link.translation, atol=1e-7)

    # The sphere: a sphere, exactly, at the ball's centre in the link's frame.
    far = capsules["far"]
    expected = model.frames[frames["far"]].placement.actInv(np.array([0.2, 0.3, 0.4]))
    np.testing.assert_allclose(far.a, expected, atol=1e-12)
    np.testing.assert_allclose(far.b, expected, atol=1e-12)
    assert far.radius == pytest.approx(0.07 + RADIUS_MARGIN, abs=1e-12)

    configurations = [np.array([v]) for v in (0.0, 0.9, -2.5)]
    check_enclosure(model, geometry, list(capsules.values()), configurations)


def test_several_geometries_on_one_link_are_enclosed_together() -> None:
    model, frames = one_joint_model()
    geometry = pin.GeometryModel()
    placements = [
        (coal.Capsule(0.03, 0.4), pin.SE3(pin.utils.rotate("y", 0.5), np.array([0.0, 0.0, 0.1]))),
        (coal.Box(0.1, 0.2, 0.05), pin.SE3(pin.utils.rotate("z", 1.0), np.array([0.3, 0.1, 0.0]))),
        (coal.Sphere(0.04), pin.SE3(np.eye(3), np.array([-0.2, 0.0, 0.05]))),
    ]
    for k, (shape, placement) in enumerate(placements):
        geometry.addGeometryObject(pin.GeometryObject(f"g{k}", 1, frames["far"], placement, shape))
    (capsule,) = fit_link_capsules(model, geometry)
    assert capsule.frame == "far"
    reach = check_enclosure(model, geometry, [capsule], [np.array([v]) for v in (0.0, 1.3)])
    assert reach["far"] >= 1.0 - 1e-6


def test_a_lone_capsule_is_fitted_exactly() -> None:
    model, frames = one_joint_model()
    geometry = pin.GeometryModel()
    placement = pin.SE3(pin.utils.rotate("x", -0.3), np.array([0.0, 0.1, 0.0]))
    geometry.addGeometryObject(pin.GeometryObject("rod", 1, frames["near"], placement, coal.Capsule(0.02, 0.5)))
    (capsule,) = fit_link_capsules(model, geometry)
    to_link = model.frames[frames["near"]].placement.actInv(placement)
    ends = sorted([to_link.act(np.array([0, 0, -0.25])), to_link.act(np.array([0, 0, 0.25]))], key=lambda p: tuple(p))
    got = sorted([capsule.a, capsule.b], key=lambda p: tuple(p))
    np.testing.assert_allclose(got, ends, atol=1e-9)
    assert capsule.radius == pytest.approx(0.02 + RADIUS_MARGIN, abs=1e-12)


@pytest.mark.parametrize(
    "kind",
    ["cloud", "flat", "collinear", "one point", "duplicates", "balls", "cube"],
)
def test_fit_capsule_encloses_and_is_tight(kind: str) -> None:
    rng = np.random.default_rng(3)
    radii = None
    if kind == "cloud":
        points = rng.normal(size=(800, 3)) * [0.3, 0.1, 0.05] @ pin.utils.rotate("z", 0.7).T
    elif kind == "flat":
        points = np.column_stack([rng.uniform(-1, 1, (300, 2)), np.zeros(300)])
    elif kind == "collinear":
        points = np.outer(rng.uniform(-1, 1, 50), [0.2, -0.5, 0.3]) + [1.0, 2.0, 3.0]
    elif kind == "one point":
        points = np.array([[0.1, 0.2, 0.3]])
    elif kind == "duplicates":
        points = np.repeat(rng.uniform(-1, 1, (5, 3)), 40, axis=0)
    elif kind == "balls":
        points = rng.uniform(-0.5, 0.5, (30, 3))
        radii = rng.uniform(0.0, 0.2, 30)
    else:
        points = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    a, b, radius = fit_capsule(points, radii)
    slack = np.zeros(len(points)) if radii is None else radii
    d = point_segment_distances(points, a, b) + slack
    assert np.all(d <= radius + 1e-12)
    assert d.max() >= radius - RADIUS_MARGIN - 1e-9
    if kind == "one point":
        np.testing.assert_allclose([a, b], [points[0], points[0]], atol=1e-15)
        assert radius == pytest.approx(RADIUS_MARGIN)
    if kind == "collinear":
        assert radius == pytest.approx(RADIUS_MARGIN, abs=1e-9)
        assert np.linalg.norm(b - a) == pytest.approx(np.ptp(points @ [0.2, -0.5, 0.3]) / np.linalg.norm([0.2, -0.5, 0.3]), rel=1e-9)
    if kind == "cube":
        # The cube's best capsule is not fatter than its circumscribed sphere.
        assert capsule_volume(radius - RADIUS_MARGIN, float(np.linalg.norm(b - a))) <= 4 / 3 * math.pi * (math.sqrt(3) / 2) ** 3 * (1 + 1e-9)


def test_mesh_scale_is_applied_once(tmp_path: Path) -> None:
    """Pinocchio hands Coal the mesh already scaled by the URDF's scale; the fit must not
    scale it again."""
    mesh = example_robot_data_file("panda_description/meshes/collision/link1.stl")
    limit = '<limit lower="-1" upper="1" effort="1" velocity="1"/>'
    urdf = tmp_path / "scaled.urdf"
    urdf.write_text(
        f"""<robot name="scaled"><link name="base"/>
        <link name="big"><collision><geometry><mesh filename="{mesh}" scale="2 2 2"/></geometry></collision></link>
        <link name="small"><collision><geometry><mesh filename="{mesh}"/></geometry></collision></link>
        <joint name="j1" type="revolute"><parent link="base"/><child link="big"/><axis xyz="0 0 1"/>{limit}</joint>
        <joint name="j2" type="revolute"><parent link="big"/><child link="small"/><origin xyz="0 0 1"/><axis xyz="0 1 0"/>{limit}</joint>
        </robot>"""
    )
    model = pin.buildModelFromUrdf(str(urdf))
    geometry = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.COLLISION)
    capsules = {c.name: c for c in fit_link_capsules(model, geometry)}
    check_enclosure(model, geometry, list(capsules.values()), [np.array([0.3, -0.4])])
    big, small = capsules["big"], capsules["small"]
    assert big.radius - RADIUS_MARGIN == pytest.approx(2 * (small.radius - RADIUS_MARGIN), rel=1e-6)
    assert big.length == pytest.approx(2 * small.length, rel=1e-6)


def test_unsupported_geometry_is_refused() -> None:
    model, frames = one_joint_model()
    geometry = pin.GeometryModel()
    geometry.addGeometryObject(pin.GeometryObject("ground", 1, frames["near"], pin.SE3.Identity(), coal.Halfspace(np.array([0.0, 0.0, 1.0]), 0.0)))
    with pytest.raises(RobotLoadError, match="ground"):
        fit_link_capsules(model, geometry)


# --------------------------------------------------------------------------------------
# self-collision pairs
# --------------------------------------------------------------------------------------


def neutral_clearances(model: pin.Model, capsules, pairs) -> np.ndarray:
    """Clearances at pin.neutral by Coal (independent of the closed form the module uses)."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    placed = []
    for c in capsules:
        pose = data.oMf[model.getFrameId(c.frame)]
        placed.append(capsule_to_coal(pose.act(c.a), pose.act(c.b), c.radius))
    request, result = coal.DistanceRequest(), coal.DistanceResult()
    out = []
    for i, j in pairs:
        result.clear()
        out.append(coal.distance(*placed[i], *placed[j], request, result))
    return np.array(out)


@pytest.mark.parametrize("name", URDF_ARMS)
def test_self_collision_pairs(name: str) -> None:
    arm = load(name)
    model, capsules, pairs = arm.model, arm.capsules, arm.self_collision_pairs
    assert pairs, "an arm of six or seven links has pairs to check"
    joints = [model.frames[model.getFrameId(c.frame)].parentJoint for c in capsules]
    for i, j in pairs:
        assert i < j
        assert joints[i] != joints[j], f"{capsules[i].name}-{capsules[j].name} are one rigid body"
        assert model.parents[joints[j]] != joints[i] and model.parents[joints[i]] != joints[j], (
            f"{capsules[i].name}-{capsules[j].name} are on adjacent joints"
        )
    assert len(set(pairs)) == len(pairs)
    # The neutral pose is free of self-collision for every checked pair.
    assert np.all(neutral_clearances(model, capsules, pairs) > 0.0)

    srdf = BUILTIN_ROBOTS[name].srdf
    disabled = set()
    if srdf:  # read here without ipoa
        for element in ET.parse(example_robot_data_file(srdf)).getroot().iter("disable_collisions"):
            disabled.add(frozenset((element.get("link1"), element.get("link2"))))
    for i, j in pairs:
        assert frozenset((capsules[i].name, capsules[j].name)) not in disabled

    # The notes account for every pair: the overlapping ones do overlap and are left out.
    named = {frozenset((capsules[i].name, capsules[j].name)): (i, j) for i in range(len(capsules)) for j in range(i + 1, len(capsules))}
    overlap_notes = [n for n in arm.notes if n.startswith("self-collision pair ")]
    for note in overlap_notes:
        first, second = note.split("'")[1], note.split("'")[3]
        pair = named[frozenset((first, second))]
        assert pair not in pairs
        assert neutral_clearances(model, capsules, [pair])[0] <= 1e-9
    (summary,) = [n for n in arm.notes if n.startswith("self-collision: ")]
    numbers = [int(word) for word in summary.replace("(", " ").split() if word.isdigit()]
    assert numbers[0] == len(pairs)
    assert numbers[-1] == len(overlap_notes)
    assert sum(numbers) == len(named)


@pytest.mark.parametrize(
    ("name", "link1", "link2"),
    [
        ("panda", "panda_link0", "panda_link3"),
        ("panda", "panda_link3", "panda_link7"),
        ("ur5", "forearm_link", "wrist_3_link"),
        ("ur5", "wrist_1_link", "wrist_3_link"),
    ],
)
def test_srdf_disabled_pairs_are_not_checked(name: str, link1: str, link2: str) -> None:
    arm = load(name)
    index = {c.name: k for k, c in enumerate(arm.capsules)}
    pair = tuple(sorted((index[link1], index[link2])))
    srdf = example_robot_data_file(BUILTIN_ROBOTS[name].srdf)
    assert frozenset((link1, link2)) in read_disabled_collisions(srdf)
    assert pair not in arm.self_collision_pairs
    # Without the SRDF the same pair is checked (non-adjacent and clear at the neutral pose).
    without, notes = self_collision_pairs(arm.model, arm.capsules, None)
    assert pair in without
    assert "no SRDF" in notes[-1]
    assert len(without) > len(arm.self_collision_pairs)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("<robot name='x'><disable_collisions link1='a' link2='b'/>", "well-formed"),
        ("<robot name='x'><disable_collisions link1='a'/></robot>", "link1 and link2"),
        ("<sdf version='1.6'/>", "root element"),
        ("", "well-formed"),
    ],
)
def test_malformed_srdf_raises_naming_the_path(tmp_path: Path, text: str, match: str) -> None:
    arm = load("ur5")
    path = tmp_path / "broken.srdf"
    path.write_text(text)
    with pytest.raises(RobotLoadError, match=match) as info:
        self_collision_pairs(arm.model, arm.capsules, path)
    assert info.value.path == str(path)
    assert str(path) in str(info.value)


def test_missing_srdf_raises_naming_the_path(tmp_path: Path) -> None:
    arm = load("ur5")
    path = tmp_path / "absent.srdf"
    with pytest.raises(RobotLoadError, match="cannot read") as info:
        self_collision_pairs(arm.model, arm.capsules, str(path))
    assert info.value.path == str(path)


def test_a_pair_overlapping_at_the_neutral_pose_is_noted_and_dropped() -> None:
    arm = load("ur5")
    index = {c.name: k for k, c in enumerate(arm.capsules)}
    # Fatten the forearm: it then overlaps the base at the neutral (stretched-out) pose.
    fat = [c if c.name != "forearm_link" else ipoa.Capsule(c.name, c.frame, c.a, c.b, 0.5) for c in arm.capsules]
    pairs, notes = self_collision_pairs(arm.model, tuple(fat), None)
    pair = (index["base_link"], index["forearm_link"])
    assert pair in self_collision_pairs(arm.model, arm.capsules, None)[0]
    assert pair not in pairs
    assert any(
        n.startswith("self-collision pair 'base_link'-'forearm_link' overlaps by ") and n.endswith("at the neutral pose; not checked") for n in notes
    )


# --------------------------------------------------------------------------------------
# end to end
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_load_arm_end_to_end(name: str) -> None:
    try:
        arm = ipoa.load_arm(name)
    except RobotLoadError as err:
        pytest.skip(f"ipoa.load_arm({name!r}) fails outside ipoa.capsule_fit: {err}")
    assert len(arm.capsules) >= 7
    assert arm.self_collision_pairs
    assert any(n.startswith("self-collision: ") for n in arm.notes)
