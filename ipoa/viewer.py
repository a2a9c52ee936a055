"""meshcat preview of a plan: the arm (its URDF visuals), the obstacles with their expanded
radius, the end-effector paths of the direct move and of the plan, and the motion animated.

Two ways to look at it:

- :func:`write_html` / :func:`preview_html`: a self-contained static HTML file (three.js and
  the scene inlined, no server, no network), for the CLI's ``--html`` and for notebooks
  (:func:`notebook_preview`);
- :func:`show`: the same scene in a live meshcat server (``meshcat.Visualizer()``), to open
  in a browser.

Both build the scene through the same :func:`draw_plan` and Pinocchio's own
``MeshcatVisualizer`` for the robot geometry; for the static file a recording window stands
in for the meshcat server and keeps the scene tree the server would keep. Both show one
coherent arm: the objects and still poses come first and the animation last (the static
page applies them in that order, :mod:`ipoa.preview_page`), and the motion plays once, from
the start, when everything has loaded.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Any

import meshcat
import meshcat.geometry as mg
import meshcat.transformations as mtf
import numpy as np
import pinocchio as pin
import umsgpack
from meshcat.animation import Animation
from meshcat.commands import SetAnimation
from meshcat.servers.tree import SceneTree, find_node

from .planning.problem import Problem
from .planning.result import Plan
from .planning.trajectory import Trajectory

__all__ = ["draw_plan", "preview_html", "write_html", "show", "notebook_preview", "RecordingWindow", "legend_html"]

_OBSTACLE_COLOUR = 0xC0392B
_EXPANDED_COLOUR = 0xE67E22
_DIRECT_COLOUR = 0xE74C3C
_PLAN_COLOUR = 0x2E86DE
_IP_COLOUR = 0x27AE60
_CAPSULE_COLOUR = 0x8E44AD


def _swatch(colour: int, text: str) -> str:
    return f'<span style="display:inline-block;width:12px;height:12px;background:#{colour:06x};margin:0 4px 0 10px"></span>{text}'


_GEOMETRY_TEXT = {
    "capsules": "collisions checked and proven on the capsules",
    "capsules+meshes": "collisions checked and proven on the capsules, and on the URDF's collision meshes wherever a capsule came close",
}


def legend_html(geometry: str | None = None) -> str:
    """The legend of the static page (meshcat itself has none); ``geometry`` is what the
    plan's certificate proved clearance of (``Certificate.geometry``), None for a problem
    alone (no plan).
    """
    said = f"<br>{_GEOMETRY_TEXT.get(geometry, geometry)}." if geometry is not None else ""
    return (
        '<div style="position:fixed;left:8px;bottom:8px;padding:6px 10px;background:rgba(255,255,255,0.85);'
        'font:12px sans-serif;border-radius:4px">'
        + _swatch(_DIRECT_COLOUR, "end effector, direct move")
        + _swatch(_PLAN_COLOUR, "planned")
        + _swatch(_IP_COLOUR, "intermediate points")
        + _swatch(_OBSTACLE_COLOUR, "obstacle")
        + _swatch(_EXPANDED_COLOUR, "expanded radius")
        + _swatch(_CAPSULE_COLOUR, "capsules (toggle: Open Controls &rsaquo; Scene &rsaquo; meshcat &rsaquo; capsules)")
        + said
        + "<br>The motion plays once when the scene has loaded; play, pause, reset and the time slider:"
        + " Open Controls &rsaquo; Animations &rsaquo; default."
        + ' <b id="ipoa-status"></b>'
        + "</div>\n"
    )


class RecordingWindow:
    """Stands in for meshcat's ZMQ server: keeps the scene tree the server would keep and
    renders it as the server's static HTML page, with no server process.
    """

    def __init__(self, legend: str | None = None) -> None:
        self.tree = SceneTree()
        self.web_url = None
        self.legend = legend_html() if legend is None else legend

    def send(self, command: Any) -> None:
        """Record a meshcat command (what the server does on ``set_*``/``delete``)."""
        data = command.lower()
        kind = data["type"]
        path = [p for p in data["path"].split("/") if p]
        packed = umsgpack.packb(data)
        node = find_node(self.tree, path)
        if kind == "set_transform":
            node.transform = packed
        elif kind == "set_object":
            node.object = packed
            node.properties = []
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        elif kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()

    def get_scene(self) -> str:
        """The static HTML page of the recorded scene: objects and still poses first, the
        animation last, applied in that order by the page (:mod:`ipoa.preview_page`).
        """
        from .preview_page import ordered_commands, static_page

        return static_page(ordered_commands(self.tree), legend=self.legend)

    # meshcat.Visualizer asks its window for these; a recording has none of them.
    def get_image(self) -> None:  # pragma: no cover - signature only
        """Refused: a static recording has no image to capture."""
        raise NotImplementedError("a static recording cannot capture images")


def _transform(position: np.ndarray, rotation: np.ndarray | None = None) -> np.ndarray:
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = rotation
    T[:3, 3] = position
    return T


def _line(points: np.ndarray, colour: int, width: float = 3.0) -> mg.Line:
    return mg.Line(mg.PointsGeometry(np.asarray(points, dtype=np.float32).T), mg.LineBasicMaterial(color=colour, linewidth=width))


def _draw_obstacles(vis: meshcat.Visualizer, problem: Problem) -> None:
    margin = problem.rod_radius
    for i, obstacle in enumerate(problem.obstacles):
        node = vis["obstacles"][obstacle.label(i)]
        solid = mg.MeshLambertMaterial(color=_OBSTACLE_COLOUR, opacity=0.9, transparent=True)
        halo = mg.MeshLambertMaterial(color=_EXPANDED_COLOUR, opacity=0.25, transparent=True)
        R = obstacle.rotation
        if obstacle.type == "sphere":
            node["body"].set_object(mg.Sphere(obstacle.radius), solid)
            if margin > 0:
                node["expanded"].set_object(mg.Sphere(obstacle.radius + margin), halo)
            node.set_transform(_transform(obstacle.center))
        elif obstacle.type == "box":
            node["body"].set_object(mg.Box(obstacle.size.tolist()), solid)
            node.set_transform(_transform(obstacle.center, R))
        else:  # cylinder: meshcat's axis is y, ours z
            node["body"].set_object(mg.Cylinder(obstacle.length, obstacle.radius), solid)
            node["body"].set_transform(mtf.rotation_matrix(np.pi / 2, [1, 0, 0]))
            node.set_transform(_transform(obstacle.center, R))
    if problem.floor is not None:
        vis["obstacles"]["floor"].set_object(mg.Box([2.4, 2.4, 0.002]), mg.MeshLambertMaterial(color=0x95A5A6, opacity=0.35, transparent=True))
        vis["obstacles"]["floor"].set_transform(_transform(np.array([0.0, 0.0, problem.floor.height - 0.001])))


def _tip_path(problem: Problem, trajectory: Trajectory, dt: float) -> np.ndarray:
    _, q = trajectory.sample(dt)
    return problem.arm.compute_body_points(q)[1]


def draw_plan(vis: meshcat.Visualizer, plan: Plan | Problem, fps: int = 30, show_capsules: bool | None = None) -> None:
    """Draw a plan (or only a problem's scene and direct move) into a meshcat visualizer.

    Args:
        vis: The visualizer (live, or on a :class:`RecordingWindow`).
        plan: The plan; a :class:`~ipoa.problem.Problem` draws the scene and the direct move.
        fps: Frame rate of the animation.
        show_capsules: Show the collision capsules; default only for arms whose visuals
            are not meshes (the paper's arm, where the rods are the collision bodies).
    """
    from pinocchio.visualize import MeshcatVisualizer
    from pinocchio.visualize.meshcat_visualizer import applyScalingOnHomegeneousTransform, createCapsule

    from .errors import InvalidInputError
    from .kernels.rotations import rotation_taking_z_to
    from .model.kinematics import find_frame_id
    from .validation import check_integer

    if not isinstance(plan, (Plan, Problem)):
        raise InvalidInputError("plan", plan, "must be an ipoa.Plan or an ipoa.Problem")
    check_integer(fps, "fps", 1)
    if show_capsules is not None and not isinstance(show_capsules, bool):
        raise InvalidInputError("show_capsules", show_capsules, "must be true, false or None (the default for the arm)")
    problem = plan.problem if isinstance(plan, Plan) else plan
    arm = problem.arm
    vis.delete()
    vis[_ANIMATION_PATH].delete()
    direct = Trajectory.from_waypoints(np.stack([problem.start, problem.goal]), arm.limits, problem.style)
    trajectory = plan.trajectory if isinstance(plan, Plan) else direct

    viz = MeshcatVisualizer(arm.model, arm.collision_model, arm.visual_model)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        viz.initViewer(viewer=vis)
        viz.loadViewerModel(rootNodeName="arm")
    vis["arm"]["collisions"].delete()  # never shown nor moved (the capsules are ipoa's collision bodies): up to half a page's bytes
    _replace_split_collada(vis, viz, arm.visual_model)
    _draw_obstacles(vis, problem)

    vis["paths"]["direct"].set_object(_line(_tip_path(problem, direct, 0.01), _DIRECT_COLOUR))
    if isinstance(plan, Plan):
        vis["paths"]["plan"].set_object(_line(_tip_path(problem, trajectory, 0.01), _PLAN_COLOUR, 4.0))
        if len(plan.intermediate_points):
            tips = arm.compute_body_points(plan.intermediate_points)[1]
            for k, tip in enumerate(tips):
                vis["paths"][f"ip{k + 1}"].set_object(mg.Sphere(0.015), mg.MeshLambertMaterial(color=_IP_COLOUR))
                vis["paths"][f"ip{k + 1}"].set_transform(_transform(tip))

    # Capsules as a toggle: a group whose "visible" property can be switched in the GUI.
    if show_capsules is None:  # primitives (the paper's rods) have no mesh: Pinocchio names their shape instead
        show_capsules = arm.visual_model is None or not any(Path(g.meshPath).suffix for g in arm.visual_model.geometryObjects)
    model, data = arm.model, arm.model.createData()
    capsule_nodes = []
    for capsule in arm.capsules:
        radius = capsule.radius + problem.rod_radius
        length = capsule.length
        node = vis["capsules"][capsule.name]
        if radius > 0:
            material = mg.MeshLambertMaterial(color=_CAPSULE_COLOUR, opacity=0.3, transparent=True)
            node["shape"].set_object(createCapsule(length, radius), material)
        axis = capsule.b - capsule.a
        rotation = rotation_taking_z_to(axis) if length > 0 else np.eye(3)
        node["shape"].set_transform(_transform((capsule.a + capsule.b) / 2, rotation))
        capsule_nodes.append((capsule.name, find_frame_id(model, capsule.frame)))
    vis["capsules"].set_property("visible", bool(show_capsules))

    # Animation of the motion: every visual geometry and capsule, frame by frame.
    animation = Animation(default_framerate=fps)
    times, qs = trajectory.sample(1.0 / fps)
    visual_model = arm.visual_model
    visual_data = visual_model.createData() if visual_model is not None else None
    for frame, q in enumerate(qs):
        pin.framesForwardKinematics(model, data, arm.to_pinocchio(q))
        with animation.at_frame(vis, frame) as f:
            if visual_model is not None:
                pin.updateGeometryPlacements(model, data, visual_model, visual_data)
                for g, geometry in enumerate(visual_model.geometryObjects):
                    T = applyScalingOnHomegeneousTransform(visual_data.oMg[g].homogeneous, geometry.meshScale)
                    f[viz.getViewerNodeName(geometry, pin.GeometryType.VISUAL)].set_transform(T)
            for name, frame_id in capsule_nodes:
                f["capsules"][name].set_transform(data.oMf[frame_id].homogeneous)
        if frame == 0:  # also the still pose, for viewers that do not play animations
            if visual_model is not None:
                for g, geometry in enumerate(visual_model.geometryObjects):
                    T = applyScalingOnHomegeneousTransform(visual_data.oMg[g].homogeneous, geometry.meshScale)
                    vis[viz.getViewerNodeName(geometry, pin.GeometryType.VISUAL)].set_transform(T)
            for name, frame_id in capsule_nodes:
                vis["capsules"][name].set_transform(data.oMf[frame_id].homogeneous)
    # The grid at the foot of the robot (the paper's arm has its base frame at the shoulder).
    if visual_model is not None and len(visual_model.geometryObjects):
        pin.framesForwardKinematics(model, data, arm.to_pinocchio(problem.start))
        pin.updateGeometryPlacements(model, data, visual_model, visual_data)
        foot = min(_lowest_point(g, visual_data.oMg[i]) for i, g in enumerate(visual_model.geometryObjects))
        vis["/Grid"].set_transform(_transform(np.array([0.0, 0.0, min(foot, 0.0)])))
    # A camera that frames the arm from the front-right, above (position in meshcat's
    # camera coordinates: x, z, -y).
    reach = float(np.max(np.linalg.norm(arm.compute_body_points(qs)[0].reshape(-1, 3), axis=1))) if len(qs) else 1.0
    vis["/Cameras/default/rotated/<object>"].set_property("position", [1.3 * reach, 1.0 * reach, 1.3 * reach])
    _set_animation_last(vis, animation)  # last: after every object and still pose it moves


def _collada_groups(path: str) -> int:
    """Most primitive groups (``<triangles>``, ``<polylist>``, ...) of one ``<mesh>`` in a
    Collada file (0 if it is not one, or cannot be read).
    """
    import xml.etree.ElementTree as ET

    if Path(path).suffix.lower() != ".dae":
        return 0
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError):
        return 0
    primitives = ("triangles", "polylist", "polygons", "trifans", "tristrips")
    meshes = [m for m in root.iter() if m.tag.rsplit("}", 1)[-1] == "mesh"]
    return max((sum(c.tag.rsplit("}", 1)[-1] in primitives for c in m) for m in meshes), default=0)


def _replace_split_collada(vis: meshcat.Visualizer, viz: Any, visual_model: pin.GeometryModel | None) -> None:
    """Meshcat's Collada loader draws only part of a mesh made of several primitive groups
    (materials): the UR arms' housings and end caps went missing. Such meshes are drawn
    instead from the triangles Pinocchio loaded from the same file, complete, in the
    URDF's colour (their per-material colours are lost).
    """
    from pinocchio.visualize.meshcat_visualizer import loadMesh

    if visual_model is None:
        return
    for geometry in visual_model.geometryObjects:
        if _collada_groups(geometry.meshPath) < 2 or not hasattr(geometry.geometry, "num_tris"):
            continue
        mesh = loadMesh(geometry.geometry)
        mesh.vertices = mesh.vertices / np.asarray(geometry.meshScale, dtype=float).reshape(1, 3)  # the node's transform scales
        r, g, b, a = (float(c) for c in geometry.meshColor)
        material = mg.MeshLambertMaterial(color=int(r * 255) << 16 | int(g * 255) << 8 | int(b * 255), opacity=a, transparent=a < 1)
        vis[viz.getViewerNodeName(geometry, pin.GeometryType.VISUAL)].set_object(mesh, material)


_ANIMATION_PATH = "/animation"
"""Where the animation is recorded: a top-level node created after the scene's, so that a
meshcat server, which sends its scene tree to a browser in tree order, sends the animation
after every object and still pose it moves (meshcat's ``set_animation`` records it on the
root, which comes first)."""


def _set_animation_last(vis: meshcat.Visualizer, animation: Animation) -> None:
    """Send ``animation`` (played once, as soon as it is applied) recorded at
    :data:`_ANIMATION_PATH`; the browser ignores a ``set_animation``'s own path.
    """
    command = SetAnimation(animation, play=True, repetitions=0).lower()
    command["path"] = _ANIMATION_PATH
    vis.window.send(_Lowered(command))


class _Lowered:
    """An already lowered meshcat command (what ``window.send`` expects: ``lower()``)."""

    def __init__(self, command: dict[str, Any]) -> None:
        self.command = command

    def lower(self) -> dict[str, Any]:
        return self.command


def _lowest_point(geometry: pin.GeometryObject, placement: pin.SE3) -> float:
    """Lowest world z of a geometry object's bounding box [m]."""
    shape = geometry.geometry
    try:
        shape.computeLocalAABB()
        box = shape.aabb_local
        lo, hi = np.array(box.min_), np.array(box.max_)
    except (AttributeError, RuntimeError):
        return float(placement.translation[2])
    scale = np.asarray(geometry.meshScale).reshape(3)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]) * scale
    return float((corners @ placement.rotation.T + placement.translation)[:, 2].min())


def preview_html(plan: Plan | Problem, fps: int = 30, show_capsules: bool | None = None) -> str:
    """A self-contained HTML page (no network needed) showing the plan in meshcat; its
    legend says what the certificate proved clearance of (the capsules, or the capsules and
    the URDF's meshes).
    """
    window = RecordingWindow(legend_html(plan.certificate.geometry if isinstance(plan, Plan) else None))
    vis = meshcat.Visualizer(window=window)
    draw_plan(vis, plan, fps=fps, show_capsules=show_capsules)
    return window.get_scene()


def write_html(plan: Plan | Problem, path: str | os.PathLike[str], fps: int = 30, show_capsules: bool | None = None) -> Path:
    """Write :func:`preview_html` to ``path`` and return the path.

    Raises:
        InvalidInputError: ``path`` is a folder, its folder does not exist or it cannot be
            written (and the arguments of :func:`draw_plan`).
    """
    from .validation import check_output_path, write_text

    check_output_path(path, "path")  # before the page is built
    return write_text(path, preview_html(plan, fps=fps, show_capsules=show_capsules), "path")


def show(
    plan: Plan | Problem, vis: meshcat.Visualizer | None = None, open_browser: bool = False, show_capsules: bool | None = None
) -> meshcat.Visualizer:
    """Show the plan in a live meshcat server (started if ``vis`` is None); returns the
    visualizer, whose ``url()`` a browser can open.
    """
    vis = vis if vis is not None else meshcat.Visualizer()
    draw_plan(vis, plan, show_capsules=show_capsules)
    if open_browser:
        vis.open()
    return vis


def notebook_preview(plan: Plan | Problem, height: int = 480, show_capsules: bool | None = None) -> Any:
    """The static preview as an IPython HTML object for a notebook cell (works offline)."""
    from html import escape

    from IPython.display import HTML

    page = escape(preview_html(plan, show_capsules=show_capsules), quote=True)
    return HTML(
        f'<div style="height: {height}px; width: 100%; resize: both; overflow: hidden">'
        f'<iframe srcdoc="{page}" style="width: 100%; height: 100%; border: none"></iframe></div>'
    )
