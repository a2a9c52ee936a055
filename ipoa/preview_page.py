"""The static preview page: meshcat's recorded commands, applied in order by the page itself.

meshcat's own static page (``Visualizer.static_html``) turns every command into its own
``fetch("data:...")`` promise. They complete in no set order, and a Collada mesh takes a
large fraction of a second to parse, so an animation recorded on the scene's root (sent
first) could play and end before the still pose of a late-loading link arrived: that link
was then left at the start while the others stood at the goal. Here instead:

- the commands come in one list: every object, property and still pose in scene-tree
  order, then the animation, last;
- the page applies them one after the other, in that order, yielding to the browser between
  time slices of about 0.1 s (so the page, or the notebook around it, stays responsive and
  shows its progress) and drawing no frame until the end; the animation is applied, and
  plays, only once every mesh has been parsed;
- a mesh sent more than once (the Panda's two fingers) is sent once: the later nodes get a
  copy of the first node's three.js object, which shares its geometry and material;
- when everything is applied, the page reports it: ``window.ipoaPreview.state`` becomes
  ``"loaded"``, ``<html data-ipoa-preview="loaded">`` is set and the window receives the
  event ``ipoa-preview-loaded`` (tests and scripts wait for that, not for a fixed time).
"""

from __future__ import annotations

import base64
import hashlib
import json
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import umsgpack
from meshcat.servers.tree import TreeNode, walk
from meshcat.servers.zmqserver import VIEWER_ROOT

__all__ = ["LOADED_EVENT", "ordered_commands", "page_entries", "static_page"]

LOADED_EVENT = "ipoa-preview-loaded"
"""Name of the window event the page dispatches once every command has been applied."""

_LOADER_JS = """
function ipoaLoad(viewer, entries) {
  "use strict";
  var preview = window.ipoaPreview = {state: "loading", applied: 0, total: entries.length, errors: [], viewer: viewer, loadedAt: null};
  function status(text) {
    var element = document.getElementById("ipoa-status");
    if (element) element.textContent = text;
  }
  function split(path) { return path.split("/").filter(function (x) { return x.length > 0; }); }
  function bytes(text) {
    var raw = atob(text), array = new Uint8Array(raw.length);
    for (var i = 0; i < raw.length; i++) array[i] = raw.charCodeAt(i);
    return array;
  }
  function apply(entry) {
    if (typeof entry === "string") {
      viewer.handle_command_bytearray(bytes(entry));
    } else {  // a mesh sent before: a copy of that node's object (geometry and material shared)
      var source = viewer.scene_tree.find(split(entry.copy_of).concat(["<object>"])).object;
      viewer.set_object(split(entry.path), source.clone());
      viewer.set_dirty();
    }
  }
  function step() {
    var begin = performance.now();
    while (preview.applied < entries.length && performance.now() - begin < 100) {
      try {
        apply(entries[preview.applied]);
      } catch (error) {
        preview.errors.push(String(error));
        console.error("ipoa preview, command " + preview.applied + ":", error);
      }
      entries[preview.applied] = null;
      preview.applied += 1;
    }
    if (preview.applied < entries.length) {
      status("loading the scene: " + preview.applied + " of " + entries.length + " parts");
      viewer.needs_render = false;  // no frames of a half-loaded scene: drawing them took longer than loading
      setTimeout(step, 0);
      return;
    }
    preview.state = "loaded";
    preview.loadedAt = performance.now();
    status(preview.errors.length ? preview.errors.length + " parts of the scene failed to load (see the console)" : "");
    document.documentElement.setAttribute("data-ipoa-preview", "loaded");
    window.dispatchEvent(new CustomEvent("%(event)s", {detail: preview}));
  }
  step();
}
""".replace("%(event)s", LOADED_EVENT)


def ordered_commands(tree: TreeNode) -> list[bytes]:
    """The recorded scene as msgpack commands, in the order the page applies them.

    Every node's object, properties and still pose, in scene-tree order (a parent before its
    children), then every animation: an animation binds to the nodes that exist when it is
    applied and moves them from then on, so nothing it animates may come after it.

    Args:
        tree: The scene tree of a :class:`~ipoa.viewer.RecordingWindow` (or meshcat's server).
    """
    scene: list[bytes] = []
    animations: list[bytes] = []
    for node in walk(tree):
        if node.object is not None:
            scene.append(node.object)
        scene.extend(node.properties)
        if node.transform is not None:
            scene.append(node.transform)
        if node.animation is not None:
            animations.append(node.animation)
    return scene + animations


def _without_uuids(value: Any) -> Any:
    """``value`` with three.js's uuids numbered in order of appearance (``uuid`` entries and
    the references to them): two sends of one mesh differ only there.
    """
    numbers: dict[str, str] = {}

    def collect(v: Any) -> None:
        if isinstance(v, dict):
            if isinstance(v.get("uuid"), str):
                numbers.setdefault(v["uuid"], f"uuid {len(numbers)}")
            for item in v.values():
                collect(item)
        elif isinstance(v, list):
            for item in v:
                collect(item)

    def renamed(v: Any) -> Any:
        if isinstance(v, dict):
            return {k: renamed(item) for k, item in v.items()}
        if isinstance(v, list):
            return [renamed(item) for item in v]
        return numbers.get(v, v) if isinstance(v, str) else v

    collect(value)
    return renamed(value)


def page_entries(commands: Sequence[bytes]) -> list[str | dict[str, str]]:
    """The page's list: each command base64-encoded, except a ``set_object`` of a mesh sent
    before, which becomes ``{"copy_of": first_path, "path": path}``.

    Only meshes (objects with a geometry) are shared; groups, lines and the like are cheap
    and keep their own command.
    """
    entries: list[str | dict[str, str]] = []
    first_path: dict[str, str] = {}
    for packed in commands:
        command = umsgpack.unpackb(packed)
        if command.get("type") == "set_object":
            content = _without_uuids(command["object"])
            mesh = content.get("object", {}).get("type") in ("Mesh", "_meshfile_object")
            key = hashlib.sha256(umsgpack.packb(content)).hexdigest() if mesh else None
            if key is not None and key in first_path:
                entries.append({"copy_of": first_path[key], "path": command["path"]})
                continue
            if key is not None:
                first_path[key] = command["path"]
        entries.append(base64.b64encode(packed).decode("ascii"))
    return entries


def _entries_js(entries: Iterable[str | dict[str, str]]) -> str:
    # json.dumps cannot produce "</script>" once "<" is escaped; base64 has no "<" at all.
    return "[\n" + ",\n".join(json.dumps(e).replace("<", "\\u003c") for e in entries) + "\n]"


def static_page(commands: Sequence[bytes], legend: str = "", title: str = "ipoa preview") -> str:
    """A self-contained HTML page (meshcat's viewer script inlined, no network) that applies
    ``commands`` in order.

    Args:
        commands: msgpack-encoded meshcat commands, in the order to apply them
            (:func:`ordered_commands`).
        legend: HTML placed over the viewer; an element with ``id="ipoa-status"`` in it shows
            the loading progress.
        title: The page's title.
    """
    script = Path(VIEWER_ROOT, "main.min.js").read_text(encoding="utf-8")
    return (
        f"<!DOCTYPE html>\n<html>\n<head><meta charset=utf-8><title>{title}</title></head>\n<body>\n"
        '<div id="meshcat-pane"></div>\n'
        "<style>body {margin: 0;} #meshcat-pane {width: 100vw; height: 100vh; overflow: hidden;}</style>\n"
        f"{legend}"
        f"<script>\n{script}\n</script>\n"
        f"<script>\n{_LOADER_JS}\n</script>\n"
        '<script>\nvar viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));\n'
        f"ipoaLoad(viewer, {_entries_js(page_entries(commands))});\n"
        "</script>\n</body>\n</html>\n"
    )
