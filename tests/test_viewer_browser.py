"""The preview in a real browser: headless Chromium loads the page of every built-in arm and
reports the world pose of every animated node, checked against Pinocchio's forward kinematics.

One Chromium session loads the seven pages one after the other from a local HTTP server.
Each page is an instrumented copy of :func:`ipoa.viewer.preview_html`'s page: a script put
before the page's own waits for the page's loaded signal (``ipoa-preview-loaded``), then
reads the nodes' poses at four moments and posts them back:

- ``loaded``: as soon as the page reports that everything is applied: the start pose;
- ``end``: when the motion, which plays once after loading, has stopped: the goal pose;
- ``scrub``: after moving meshcat's time slider to one keyframe: that keyframe's pose;
- ``paused`` and ``paused_later``: played from the slider's 0 at meshcat's speed 0.05 and
  paused after one frame, the pose stays where it was paused.

The live viewer (:func:`ipoa.viewer.show`) is checked the same way for the Panda: Chromium,
driven through the DevTools protocol, opens the meshcat server's page with a hook that
reads the poses once the server's whole scene tree has arrived, and when the motion stops.

Nothing waits for a fixed time: every step waits for the page's own state (its loaded
event, meshcat's animator no longer playing); the timeout only ends a hung browser. A page
without ipoa's signal (meshcat's own one-fetch-per-command page, or ipoa's before issue 17)
counts as loaded once every one of its commands has been applied, so the same test can show
the old order failing.
"""

from __future__ import annotations

import http.server
import json
import os
import re
import shutil
import signal
import subprocess
import tempfile
import threading
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import ipoa
from ipoa.robots.loading import load_arm
from ipoa.viewer import preview_html

CHROMIUM = next((p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p), None)
pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason="no Chromium found (chromium, chromium-browser or google-chrome; Debian: apt-get install chromium)"
)

CHROMIUM_FLAGS = (
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--window-size=1024,768",
)
FPS = 30
SESSION_TIMEOUT = 300.0  # [s] only ends a hung browser; the test waits for the pages' own signals
TOLERANCE = 2e-5  # keyframes are float32 in three.js: [m] for translations, unitless for rotations

HOOK = """
<script>
(function () {
  "use strict";
  var config = %(config)s;
  var report = {name: config.name};
  var applied = 0, done = false;
  var original = MeshCat.Viewer.prototype.handle_command_bytearray;
  MeshCat.Viewer.prototype.handle_command_bytearray = function (bytes) {
    var result = original.call(this, bytes);
    applied += 1;
    if (config.legacy_commands && applied === config.legacy_commands) loaded("all commands applied");
    return result;
  };
  window.addEventListener("ipoa-preview-loaded", function () { loaded("ipoa-preview-loaded"); });
  function split(path) { return path.split("/").filter(function (x) { return x.length > 0; }); }
  function world(object) { return Array.prototype.slice.call(object.matrixWorld.elements); }
  function snapshot(label) {
    var viewer = window.viewer;
    viewer.scene.updateMatrixWorld(true);
    var nodes = {};
    config.paths.forEach(function (path) {
      var node = viewer.scene_tree.find(split(path)), mesh = node.children["<object>"];
      nodes[path] = {group: world(node.object), mesh: !!(mesh && mesh.object.isMesh)};
    });
    var animator = viewer.animator;
    report[label] = {
      scene: world(viewer.scene), nodes: nodes, playing: animator.playing, duration: animator.duration,
      time: animator.actions.reduce(function (t, a) { return Math.max(t, a.time); }, 0),
      scrubber_max: animator.time_scrubber ? animator.time_scrubber.__max : null, at: performance.now()
    };
  }
  function frames(n, then) { if (n <= 0) then(); else requestAnimationFrame(function () { frames(n - 1, then); }); }
  function until(condition, then) { if (condition()) then(); else requestAnimationFrame(function () { until(condition, then); }); }
  function loaded(how) {
    if (done) return;
    done = true;
    report.loaded_by = how;
    report.errors = window.ipoaPreview ? window.ipoaPreview.errors : [];
    report.html_mark = document.documentElement.getAttribute("data-ipoa-preview");
    var status = document.getElementById("ipoa-status");
    report.status_text = status ? status.textContent : null;
    snapshot("loaded");
    var animator = window.viewer.animator;
    until(function () { return !animator.playing; }, function () {
      snapshot("end");
      animator.seek(config.scrub_time);
      snapshot("scrub");
      animator.seek(0);
      animator.mixer.timeScale = 0.05;  // meshcat's speed control: a slow frame cannot reach the end
      animator.play();
      until(function () { return animator.actions[0].time > 0 || !animator.playing; }, function () {
        animator.pause();
        snapshot("paused");
        frames(5, function () {
          snapshot("paused_later");
          var request = new XMLHttpRequest();
          request.open("POST", "/result/" + config.index);
          request.onloadend = function () { location.href = config.next; };
          request.send(JSON.stringify(report));
        });
      });
    });
  }
})();
</script>
"""


def _scene(name: str) -> ipoa.Problem:
    """A direct move of 20 % of each joint's range (within +-pi), about the middle."""
    arm = load_arm(name)
    lower, upper = np.maximum(arm.lower, -np.pi), np.minimum(arm.upper, np.pi)
    return ipoa.Problem(arm, lower + 0.4 * (upper - lower), lower + 0.6 * (upper - lower))


def _expected(problem: ipoa.Problem, q: np.ndarray) -> dict[str, np.ndarray]:
    """World transform of every animated node at ``q``, from Pinocchio: the visual nodes
    (placement times the mesh scale) and the capsule nodes (their frame)."""
    arm = problem.arm
    model, data = arm.model, arm.model.createData()
    pin.framesForwardKinematics(model, data, arm.to_pinocchio(q))
    poses = {}
    if arm.visual_model is not None:
        visual_data = arm.visual_model.createData()
        pin.updateGeometryPlacements(model, data, arm.visual_model, visual_data)
        for g, geometry in enumerate(arm.visual_model.geometryObjects):
            T = visual_data.oMg[g].homogeneous.copy()
            T[:3, :3] = T[:3, :3] * np.asarray(geometry.meshScale).reshape(1, 3)
            poses[f"/meshcat/arm/visuals/{geometry.name}"] = T
    for capsule in arm.capsules:
        poses[f"/meshcat/capsules/{capsule.name}"] = data.oMf[model.getFrameId(capsule.frame)].homogeneous.copy()
    return poses


def _keyframes(problem: ipoa.Problem) -> np.ndarray:
    """The configurations of the page's keyframes (the direct move sampled at FPS)."""
    from ipoa.planning.trajectory import Trajectory

    direct = Trajectory.from_waypoints(np.stack([problem.start, problem.goal]), problem.arm.limits, problem.style)
    return direct.sample(1.0 / FPS)[1]


def _instrument(page: str, config: dict) -> str:
    anchor = "<script>\nvar viewer = new MeshCat.Viewer("
    assert page.count(anchor) == 1, "the page no longer creates its viewer where the hook expects it"
    return page.replace(anchor, HOOK % {"config": json.dumps(config)} + anchor)


class _Session:
    """A local HTTP server holding the instrumented pages, and the results they post."""

    def __init__(self, pages: list[str]) -> None:
        self.pages = [p.encode("utf-8") for p in pages]
        self.results: dict[int, dict] = {}
        self.finished = threading.Event()
        session = self

        class Handler(http.server.BaseHTTPRequestHandler):
            def do_GET(self) -> None:  # http.server's name for it
                match = re.fullmatch(r"/page/(\d+)", self.path)
                if not match or int(match[1]) >= len(session.pages):
                    self.send_error(404)
                    return
                body = session.pages[int(match[1])]
                self.send_response(200)
                self.send_header("Content-Type", "text/html; charset=utf-8")
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)

            def do_POST(self) -> None:
                index = int(self.path.rsplit("/", 1)[1])
                session.results[index] = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
                self.send_response(204)
                self.end_headers()
                if len(session.results) == len(session.pages):
                    session.finished.set()

            def log_message(self, *args: object) -> None:
                pass

        self.server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}"
        threading.Thread(target=self.server.serve_forever, daemon=True).start()

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()


def _stop(browser: subprocess.Popen) -> None:
    """End a Chromium started in its own session, and its children: politely, then not."""
    os.killpg(browser.pid, signal.SIGTERM)
    try:
        browser.wait(20)
    except subprocess.TimeoutExpired:
        os.killpg(browser.pid, signal.SIGKILL)
        browser.wait()


def run_pages(problems: dict[str, ipoa.Problem]) -> dict[str, dict]:
    """Load every problem's preview page in one headless Chromium session; each page's report
    by arm name (plus ``page_bytes``)."""
    names = list(problems)
    pages = []
    for i, name in enumerate(names):
        problem = problems[name]
        page = preview_html(problem, fps=FPS)
        legacy = 0 if "ipoaLoad(viewer" in page else page.count('fetch("data:')
        keyframes = _keyframes(problem)
        config = {
            "name": name,
            "index": i,
            "next": f"/page/{i + 1}" if i + 1 < len(names) else "about:blank",
            "paths": sorted(_expected(problem, problem.start)),
            "scrub_time": (len(keyframes) // 2) / FPS,
            "legacy_commands": legacy,
        }
        pages.append(_instrument(page, config))
    session = _Session(pages)
    with tempfile.TemporaryDirectory(prefix="ipoa-chromium-") as profile:
        log_path = Path(profile) / "chromium.log"
        with open(log_path, "wb") as log:
            browser = subprocess.Popen(
                [CHROMIUM, *CHROMIUM_FLAGS, f"--user-data-dir={profile}/profile", f"{session.url}/page/0"],
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
            try:
                finished = session.finished.wait(SESSION_TIMEOUT)
            finally:
                _stop(browser)
                session.close()
        if not finished:
            missing = [names[i] for i in range(len(names)) if i not in session.results]
            tail = log_path.read_text(errors="replace")[-3000:]
            pytest.fail(f"Chromium did not report the pages of {missing} within {SESSION_TIMEOUT:.0f} s; its log ends:\n{tail}")
    return {names[i]: {**session.results[i], "page_bytes": len(pages[i])} for i in range(len(names))}


@pytest.fixture(scope="module")
def problems() -> dict[str, ipoa.Problem]:
    return {name: _scene(name) for name in ipoa.builtin_robot_names()}


@pytest.fixture(scope="module")
def reports(problems) -> dict[str, dict]:
    return run_pages(problems)


def _misplaced(problem: ipoa.Problem, snapshot: dict, q: np.ndarray) -> dict[str, float]:
    """Largest entry difference [m, or unitless for rotations] of each animated node whose
    world transform is not its pose for ``q`` (nodes within TOLERANCE left out). The node
    is the group the animation moves; its mesh hangs below it at a fixed offset (Pinocchio
    turns primitives into meshcat's axes there)."""
    scene = np.array(snapshot["scene"]).reshape(4, 4).T  # three.js matrices are column-major
    to_world = np.linalg.inv(scene)  # meshcat turns its scene to make z point up
    wrong = {}
    for path, expected in _expected(problem, q).items():
        T = to_world @ np.array(snapshot["nodes"][path]["group"]).reshape(4, 4).T
        error = float(np.abs(T - expected).max())
        if error > TOLERANCE:
            wrong[path] = error
    return wrong


NAMES = ipoa.builtin_robot_names()


def test_every_built_in_arm_is_checked():
    assert set(NAMES) == {"ipoa6", "ur3", "ur5", "ur10", "panda", "xarm7", "z1"}


@pytest.mark.parametrize("name", NAMES)
def test_after_loading_the_whole_arm_is_at_the_start(name, problems, reports):
    report, problem = reports[name], problems[name]
    assert _misplaced(problem, report["loaded"], problem.start) == {}
    visuals = [p for p in report["loaded"]["nodes"] if "/visuals/" in p]
    assert len(visuals) == (len(problem.arm.visual_model.geometryObjects) if problem.arm.visual_model else 0)
    assert all(report["loaded"]["nodes"][p]["mesh"] for p in visuals), "every visual node holds its mesh"
    assert report["loaded_by"] == "ipoa-preview-loaded" and report["errors"] == []
    assert report["html_mark"] == "loaded" and report["status_text"] == ""  # the progress line is cleared
    assert report["loaded"]["playing"], "the motion starts playing once the page has loaded"


@pytest.mark.parametrize("name", NAMES)
def test_after_playing_to_the_end_the_whole_arm_is_at_the_goal(name, problems, reports):
    report, problem = reports[name], problems[name]
    end = report["end"]
    assert not end["playing"] and end["at"] > report["loaded"]["at"]
    moved = _misplaced(problem, report["loaded"], problem.goal)
    assert len(moved) >= 2, "the start and goal poses must differ for the check to mean anything"
    assert _misplaced(problem, end, problem.goal) == {}


@pytest.mark.parametrize("name", NAMES)
def test_the_time_slider_and_pause_of_meshcat_work(name, problems, reports):
    report, problem = reports[name], problems[name]
    keyframes = _keyframes(problem)
    k = len(keyframes) // 2
    scrub = report["scrub"]
    assert scrub["duration"] == pytest.approx((len(keyframes) - 1) / FPS, abs=1e-6)
    assert scrub["scrubber_max"] == pytest.approx(scrub["duration"], abs=1e-6)
    assert scrub["time"] == pytest.approx(k / FPS, abs=1e-6)
    assert _misplaced(problem, scrub, keyframes[k]) == {}
    paused, later = report["paused"], report["paused_later"]
    assert not paused["playing"] and 0 < paused["time"] < paused["duration"]  # played from 0, paused on the way
    assert later["time"] == paused["time"] and later["nodes"] == paused["nodes"]


LIVE_HOOK = """
(function () {
  "use strict";
  var config = %(config)s;
  var report = window.ipoaLiveReport = {};
  var applied = 0, meshcat;
  function split(path) { return path.split("/").filter(function (x) { return x.length > 0; }); }
  function world(object) { return Array.prototype.slice.call(object.matrixWorld.elements); }
  function snapshot(viewer, label) {
    viewer.scene.updateMatrixWorld(true);
    var nodes = {};
    config.paths.forEach(function (path) { nodes[path] = {group: world(viewer.scene_tree.find(split(path)).object)}; });
    report[label] = {scene: world(viewer.scene), nodes: nodes, playing: viewer.animator.playing};
  }
  function until(condition, then) { if (condition()) then(); else requestAnimationFrame(function () { until(condition, then); }); }
  Object.defineProperty(window, "MeshCat", {configurable: true, get: function () { return meshcat; }, set: function (value) {
    meshcat = value;
    var original = value.Viewer.prototype.handle_command_bytearray;
    value.Viewer.prototype.handle_command_bytearray = function (bytes) {
      var result = original.call(this, bytes), viewer = this;
      applied += 1;
      if (applied === config.commands) {  // the server's whole scene tree has arrived and is applied
        snapshot(viewer, "loaded");
        until(function () { return !viewer.animator.playing; }, function () { snapshot(viewer, "end"); report.done = true; });
      }
      return result;
    };
  }});
})();
"""


def _cdp(port: int, url: str, hook: str, timeout: float) -> dict:
    """Open ``url`` in the Chromium listening on ``port`` with ``hook`` run before the page's
    scripts (Chrome DevTools Protocol over tornado's websocket client, which meshcat brings);
    returns ``window.ipoaLiveReport`` once it says ``done``."""
    import asyncio
    import time
    import urllib.request

    from tornado.websocket import websocket_connect

    targets = json.loads(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10).read())
    page = next(t for t in targets if t["type"] == "page")

    async def session() -> dict:
        ws = await websocket_connect(page["webSocketDebuggerUrl"], max_message_size=1 << 26)
        ids = iter(range(1, 1 << 30))

        async def call(method: str, **params: object) -> dict:
            number = next(ids)
            ws.write_message(json.dumps({"id": number, "method": method, "params": params}))
            while True:
                message = json.loads(await ws.read_message())
                if message.get("id") == number:
                    return message.get("result", {})

        await call("Page.enable")
        await call("Page.addScriptToEvaluateOnNewDocument", source=hook)
        await call("Page.navigate", url=url)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            result = await call("Runtime.evaluate", expression="JSON.stringify(window.ipoaLiveReport || {})", returnByValue=True)
            report = json.loads(result.get("result", {}).get("value", "{}"))
            if report.get("done"):
                ws.close()
                return report
            await asyncio.sleep(0.2)  # polling the page's own state; the deadline only ends a hung page
        ws.close()
        pytest.fail(f"the live viewer's page did not finish within {timeout:.0f} s (report so far: {sorted(report)})")

    return asyncio.run(session())


def test_the_live_viewer_shows_one_arm_at_the_start_and_at_the_goal(problems):
    """``ipoa.viewer.show``'s meshcat server sends its scene tree when a browser connects; in
    headless Chromium, once all of it is applied, every node of the Panda is at the start,
    and when the motion has played, at the goal."""
    import time

    from ipoa.viewer import show

    problem = problems["panda"]
    vis = show(problem)
    try:
        count = vis.static_html().count('fetch("data:')  # the server's tree, one command per fetch
        assert count > 2 * len(problem.arm.visual_model.geometryObjects)
        config = {"commands": count, "paths": sorted(_expected(problem, problem.start))}
        with tempfile.TemporaryDirectory(prefix="ipoa-chromium-") as profile:
            browser = subprocess.Popen(
                [
                    CHROMIUM,
                    *CHROMIUM_FLAGS,
                    "--remote-debugging-port=0",
                    "--remote-allow-origins=*",
                    f"--user-data-dir={profile}/profile",
                    "about:blank",
                ],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                start_new_session=True,
            )
            try:
                port_file = Path(profile, "profile", "DevToolsActivePort")
                deadline = time.monotonic() + 60
                while not (port_file.exists() and port_file.read_text().strip()) and time.monotonic() < deadline:
                    time.sleep(0.1)  # Chromium writes its debugging port there once it listens
                port = int(port_file.read_text().split()[0])
                report = _cdp(port, vis.url(), LIVE_HOOK % {"config": json.dumps(config)}, SESSION_TIMEOUT)
            finally:
                _stop(browser)
    finally:
        proc = getattr(vis.window, "server_proc", None)
        if proc is not None:
            proc.kill()
            proc.wait()
    assert _misplaced(problem, report["loaded"], problem.start) == {}
    assert len(_misplaced(problem, report["loaded"], problem.goal)) >= 2
    assert _misplaced(problem, report["end"], problem.goal) == {}
    assert report["loaded"]["playing"], "the motion starts when the whole scene has arrived"
