"""The meshcat preview: a self-contained static page, and the same scene in a live server."""

from __future__ import annotations

import base64
import json
import re
from pathlib import Path

import pytest
import umsgpack

import ipoa
from ipoa.viewer import notebook_preview, preview_html, show


@pytest.fixture(scope="module")
def plan():
    from ipoa.experiments.common import experiment_scene

    problem = experiment_scene("paper-one").to_problem()
    return ipoa.plan(problem, intermediate_points=1, seed=0)


def commands(page: str) -> list[dict]:
    """The page's commands in the order the page applies them; a mesh sent once and copied
    to a later node reads as that node's own ``set_object`` (with ``copy_of`` set)."""
    if 'fetch("data:' in page:  # meshcat's own static page: one fetch per command
        blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([^"]+)"\)', page)
        return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]
    listing = page[page.index("ipoaLoad(viewer, [") :]
    listing = listing[: listing.index("\n]);\n")]
    result, by_path = [], {}
    for line in listing.splitlines()[1:]:
        entry = json.loads(line.rstrip(","))
        if isinstance(entry, str):
            command = umsgpack.unpackb(base64.b64decode(entry))
        else:
            command = {**by_path[entry["copy_of"]], "path": entry["path"], "copy_of": entry["copy_of"]}
        if command["type"] == "set_object":
            by_path[command["path"]] = command
        result.append(command)
    return result


def test_static_page_is_self_contained_and_has_the_whole_scene(plan):
    page = preview_html(plan)
    assert page.startswith("<!DOCTYPE html>") and "MeshCat.Viewer" in page
    assert not re.search(r'(src|href)="https?://', page)  # nothing fetched from the network
    paths = {c.get("path", "") for c in commands(page)}
    for expected in (
        "/meshcat/obstacles/ball/body",
        "/meshcat/obstacles/ball/expanded",
        "/meshcat/paths/direct",
        "/meshcat/paths/plan",
        "/meshcat/paths/ip1",
    ):
        assert expected in paths, expected
    assert any(p.startswith("/meshcat/arm/visuals/") for p in paths)
    animations = [c for c in commands(page) if c["type"] == "set_animation"]
    assert len(animations) == 1
    tracks = animations[0]["animations"]
    frames = len(tracks[0]["clip"]["tracks"][0]["keys"])
    assert frames >= plan.trajectory.duration * 30 - 1  # 30 fps over the whole motion
    expanded = next(c for c in commands(page) if c["path"] == "/meshcat/obstacles/ball/expanded")
    radius = [g for g in expanded["object"]["geometries"] if g["type"] == "SphereGeometry"][0]["radius"]
    assert radius == pytest.approx(plan.problem.obstacles[0].radius + plan.problem.rod_radius)


def test_capsule_toggle(plan):
    shown = [c for c in commands(preview_html(plan, show_capsules=True)) if c["type"] == "set_property" and c["path"] == "/meshcat/capsules"]
    hidden = [c for c in commands(preview_html(plan, show_capsules=False)) if c["type"] == "set_property" and c["path"] == "/meshcat/capsules"]
    assert shown[0]["value"] is True and hidden[0]["value"] is False


def test_live_server_holds_the_same_scene(plan):
    vis = show(plan)
    try:
        assert vis.url().startswith("http://127.0.0.1:")
        live = commands(vis.static_html())
        static = commands(preview_html(plan))
        assert sorted(c["path"] for c in live if c["type"] == "set_object") == sorted(c["path"] for c in static if c["type"] == "set_object")
    finally:
        proc = getattr(vis.window, "server_proc", None)
        if proc is not None:
            proc.kill()
            proc.wait()


def capsules_visible(page: str) -> bool:
    return next(c for c in commands(page) if c["type"] == "set_property" and c["path"] == "/meshcat/capsules")["value"]


def test_capsules_are_shown_by_default_only_for_primitive_visuals(plan):
    """The paper's arm is drawn from primitives (its rods are the collision bodies): capsules
    on; a mesh arm shows its meshes, capsules off until toggled."""
    assert capsules_visible(preview_html(plan)) is True
    ur5 = ipoa.Problem("ur5", [0.783, -1.277, 1.828, -1.674, -1.592, 0.0], [-1.217, -1.577, 1.828, -1.674, -1.592, 0.0])
    assert capsules_visible(preview_html(ur5)) is False


def test_every_visual_mesh_is_drawn_whole():
    """meshcat's Collada loader drops all but part of a mesh with several materials (the UR5's
    housings): those are sent as Pinocchio's triangles of the same file, every triangle."""
    from ipoa.viewer import _collada_groups

    problem = ipoa.Problem("ur5", [0.783, -1.277, 1.828, -1.674, -1.592, 0.0], [-1.217, -1.577, 1.828, -1.674, -1.592, 0.0])
    sent = {c["path"]: c for c in commands(preview_html(problem)) if c["type"] == "set_object" and c["path"].startswith("/meshcat/arm/visuals/")}
    visuals = problem.arm.visual_model.geometryObjects
    assert len(sent) == len(visuals)
    split = {g.name for g in visuals if _collada_groups(g.meshPath) > 1}
    assert split and len(split) < len(visuals)  # the UR5 has both kinds
    for g in visuals:
        command = next(c for path, c in sent.items() if path.endswith("/" + g.name))
        geometries = command["object"]["geometries"]
        if g.name in split:
            assert geometries[0]["type"] == "BufferGeometry"
            positions = geometries[0]["data"]["attributes"]["position"]
            assert len(positions["array"].data) // (4 * positions["itemSize"]) == g.geometry.num_vertices  # float32
        else:
            assert command["object"]["object"]["type"] == "_meshfile_object" and command["object"]["object"]["format"] == "dae"


def test_write_html_arguments(plan, tmp_path):
    from ipoa.viewer import write_html

    for kwargs, field in (({"fps": 0}, "fps"), ({"fps": -1}, "fps"), ({"show_capsules": "no"}, "show_capsules")):
        with pytest.raises(ipoa.InvalidInputError, match=f"^{field}: "):
            write_html(plan, tmp_path / "p.html", **kwargs)
    with pytest.raises(ipoa.InvalidInputError, match=r"^path: its folder .* does not exist"):
        write_html(plan, tmp_path / "no" / "p.html")
    with pytest.raises(ipoa.InvalidInputError, match=r"^plan: "):
        write_html("x", tmp_path / "p.html")
    assert not list(tmp_path.iterdir())


def test_a_scaled_mesh_is_drawn_at_its_scale(tmp_path):
    """Pinocchio's triangles carry the URDF's mesh scale, and so does the node's transform
    in the animation: the triangles are sent unscaled, so that they are scaled once."""
    import numpy as np

    from ipoa.robots.builtin import example_robot_data_file, example_robot_data_package_dir

    text = example_robot_data_file("ur_description/urdf/ur5_robot.urdf").read_text()
    mesh = '<mesh filename="package://example-robot-data/robots/ur_description/meshes/ur5/visual/shoulder.dae"/>'
    assert mesh in text
    path = tmp_path / "ur5_big_shoulder.urdf"
    path.write_text(text.replace(mesh, mesh[:-2] + ' scale="2 2 2"/>'))
    arm = ipoa.Arm.from_urdf(path, package_dirs=[example_robot_data_package_dir()])
    problem = ipoa.Problem(arm, [0.783, -1.277, 1.828, -1.674, -1.592, 0.0], [-1.217, -1.577, 1.828, -1.674, -1.592, 0.0])
    shoulder = next(g for g in arm.visual_model.geometryObjects if "shoulder" in g.meshPath)
    assert np.allclose(shoulder.meshScale, 2.0)
    command = next(c for c in commands(preview_html(problem)) if c["type"] == "set_object" and c["path"] == "/meshcat/arm/visuals/" + shoulder.name)
    positions = command["object"]["geometries"][0]["data"]["attributes"]["position"]
    sent = np.frombuffer(positions["array"].data, dtype=np.float32).reshape(-1, 3)
    from pinocchio.visualize.meshcat_visualizer import loadMesh

    loaded = loadMesh(shoulder.geometry).vertices  # as Pinocchio loaded them: scaled
    np.testing.assert_allclose(sent.max(axis=0) * 2.0, loaded.max(axis=0), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(sent.min(axis=0) * 2.0, loaded.min(axis=0), rtol=1e-6, atol=1e-6)


PANDA = ([1.0, 0.183, 0.0, -2.211, 0.0, 2.094, 0.785], [-1.0, -0.117, 0.0, -2.211, 0.0, 2.094, 0.785])


def late_commands(cs: list[dict]) -> list[str]:
    """Objects, properties and still poses of animated nodes (or below them) that come after
    an animation: a browser would apply them over the running or finished motion."""
    late, animated = [], set()
    for c in cs:
        if c["type"] == "set_animation":
            animated |= {a["path"] for a in c["animations"]}
        elif c["type"] in ("set_object", "set_transform", "set_property") and any(c["path"] == p or c["path"].startswith(p + "/") for p in animated):
            late.append(f"{c['type']} {c['path']}")
    return late


def test_the_page_sends_the_animation_after_everything_it_moves(plan):
    """The order itself, with no browser: in the page, no object or still pose of an animated
    node comes after the animation (the animation is the last command); every visual and
    capsule node is animated and has its still pose, at the start, before it."""
    for source in (plan, ipoa.Problem("panda", *PANDA)):
        cs = commands(preview_html(source))
        animations = [i for i, c in enumerate(cs) if c["type"] == "set_animation"]
        assert animations == [len(cs) - 1]
        assert cs[-1]["options"] == {"play": True, "repetitions": 0}  # plays once, when applied
        assert late_commands(cs) == []
        animated = {a["path"] for a in cs[-1]["animations"]}
        arm = source.problem.arm if isinstance(source, ipoa.Plan) else source.arm
        assert {p for p in animated if "/visuals/" in p} == {f"/meshcat/arm/visuals/{g.name}" for g in arm.visual_model.geometryObjects}
        assert {p for p in animated if p.startswith("/meshcat/capsules/")} == {f"/meshcat/capsules/{c.name}" for c in arm.capsules}
        still = {c["path"] for c in cs if c["type"] == "set_transform"}
        assert animated <= still


def test_late_commands_finds_the_old_order():
    """The check above catches the order of meshcat's own recording (animation on the root,
    sent first), which showed two poses of the arm at once."""
    animation = {"type": "set_animation", "path": "", "animations": [{"path": "/meshcat/arm/visuals/link", "clip": {}}]}
    old = [
        animation,
        {"type": "set_object", "path": "/meshcat/arm/visuals/link"},
        {"type": "set_transform", "path": "/meshcat/arm/visuals/link"},
        {"type": "set_transform", "path": "/Grid"},
    ]
    assert late_commands(old) == ["set_object /meshcat/arm/visuals/link", "set_transform /meshcat/arm/visuals/link"]
    assert late_commands(old[1:] + old[:1]) == []


def test_the_live_server_sends_the_animation_last_also_when_drawn_again(plan):
    """meshcat's server sends its scene tree to a browser node by node, in tree order
    (``static_html`` lists the same order): the animation is last, on a first and on a
    second drawing into the same server."""
    vis = show(plan)
    try:
        for source in (plan, plan.problem):
            if source is not plan:
                show(source, vis=vis)
            live = commands(vis.static_html())
            assert [c["type"] for c in live].count("set_animation") == 1 and live[-1]["type"] == "set_animation"
            assert late_commands(live) == []
    finally:
        proc = getattr(vis.window, "server_proc", None)
        if proc is not None:
            proc.kill()
            proc.wait()


def test_the_notebook_preview_is_the_same_page(plan):
    from html import unescape

    cell = notebook_preview(plan).data
    srcdoc = re.search(r'srcdoc="([^"]*)"', cell)[1]
    page = unescape(srcdoc)
    assert "ipoaLoad(viewer" in page
    assert without_uuids(commands(page)) == without_uuids(commands(preview_html(plan)))


def without_uuids(value):
    """Two drawings of one scene differ only in three.js's uuids (and the references to
    them): every uuid-shaped string reads the same."""
    if isinstance(value, dict):
        return {k: without_uuids(v) for k, v in value.items()}
    if isinstance(value, list):
        return [without_uuids(v) for v in value]
    if isinstance(value, str) and re.fullmatch(r"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}", value):
        return "uuid"
    return value


def test_a_repeated_mesh_is_sent_once():
    """The Panda's two fingers are one mesh file: the page sends it once and gives the second
    node a copy (its three.js object cloned, geometry and material shared)."""
    problem = ipoa.Problem("panda", *PANDA)
    page = preview_html(problem)
    cs = commands(page)
    copies = [(c["copy_of"], c["path"]) for c in cs if "copy_of" in c and "/visuals/" in c["path"]]
    assert copies == [("/meshcat/arm/visuals/panda_leftfinger_0", "/meshcat/arm/visuals/panda_rightfinger_0")]
    first = next(c for c in cs if c["type"] == "set_object" and c["path"] == copies[0][0])
    assert first["object"]["object"]["type"] == "_meshfile_object" and "copy_of" not in first
    assert page.count('"copy_of": "/meshcat/arm/visuals/panda_leftfinger_0"') == 1
    meshes = [c for c in cs if c["type"] == "set_object" and c["path"].startswith("/meshcat/arm/visuals/")]
    assert len(meshes) == len(problem.arm.visual_model.geometryObjects)
    sent = [c for c in cs if c["type"] == "set_object" and "copy_of" not in c and "finger" in c["path"] and "/visuals/" in c["path"]]
    assert len(sent) == 1


def test_collision_meshes_are_not_sent():
    """Pinocchio's loader also sends the URDF's collision meshes (hidden, never moved: shown,
    they would lie at the origin); the page leaves them out, the capsules stand for them."""
    cs = commands(preview_html(ipoa.Problem("panda", *PANDA)))
    assert not [c["path"] for c in cs if c["path"].startswith("/meshcat/arm/collisions")]


def test_the_legend_says_which_geometry_the_certificate_proved(one_obstacle):
    """The paper arm's plan is proven on its capsules (its rods are its model); a grasp in a
    shelf is proven on the Panda's meshes where its capsules come close, and its page says so."""
    from ipoa import viewer

    plan = ipoa.plan(one_obstacle, intermediate_points=1, seed=0)
    assert plan.certificate.geometry == "capsules"
    assert "collisions checked and proven on the capsules." in preview_html(plan)
    assert "proven on" not in preview_html(one_obstacle)  # a problem alone: nothing proven yet
    shelf = ipoa.load_scene(Path(__file__).parent / "scenes" / "mbm" / "bookshelf_small_panda-09.json").plan()
    assert shelf.success and shelf.certificate.geometry == "capsules+meshes"
    assert "on the URDF's collision meshes wherever a capsule came close" in preview_html(shelf)
    assert viewer.legend_html("capsules+meshes") in preview_html(shelf)
