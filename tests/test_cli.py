"""`ipoa plan` as scene-format.md specifies it: result file, exit codes, one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

SCENES = Path(__file__).parent / "scenes"
GOOD = json.loads((SCENES / "paper-arm-one-1.json").read_text())


def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """The real command, in a subprocess."""
    return subprocess.run([sys.executable, "-m", "ipoa", *args], capture_output=True, text=True, cwd=cwd, timeout=300)


def run_here(capsys, *args: str) -> subprocess.CompletedProcess:
    """The same entry point in this process (fast: no interpreter start-up)."""
    from ipoa.cli import main

    capsys.readouterr()
    code = main(list(args))
    out = capsys.readouterr()
    return subprocess.CompletedProcess(args, code, out.out, out.err)


def write_scene(tmp_path: Path, **changes) -> Path:
    scene = json.loads(json.dumps(GOOD))
    for key, value in changes.items():
        if value is _DELETE:
            scene.pop(key)
        else:
            scene[key] = value
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(scene))
    return path


_DELETE = object()


def test_plan_writes_the_result_file(tmp_path):
    out = tmp_path / "result.json"
    html = tmp_path / "preview.html"
    proc = run("plan", str(SCENES / "paper-arm-one-1.json"), "-o", str(out), "--dt", "0.02", "--html", str(html))
    assert proc.returncode == 0, proc.stderr
    result = json.loads(out.read_text())
    assert set(result) >= {"format", "success", "message", "intermediate_points", "trajectory", "metrics", "certificate"}
    assert result["format"] == 1 and result["success"] is True
    assert set(result["metrics"]) >= {"fitness", "joint_variation", "ee_path_length", "min_clearance", "plan_time_s", "evaluations"}
    t, q = np.array(result["trajectory"]["t"]), np.array(result["trajectory"]["q"])
    assert t[0] == 0 and np.all(np.diff(t) <= 0.02 + 1e-12) and np.all(np.diff(t) > 0)
    np.testing.assert_array_equal(q[0], GOOD["start"])
    np.testing.assert_array_equal(q[-1], GOOD["goal"])
    cert = result["certificate"]
    assert set(cert) == {"min_clearance_lower_bound", "pair", "leg", "interval", "intervals"}
    assert cert["min_clearance_lower_bound"] >= 0 and len(cert["pair"]) == 2
    page = html.read_text()
    assert page.startswith("<!DOCTYPE html>") and "MeshCat.Viewer" in page and "http://" not in page.split("<script>")[0]
    assert "success" in proc.stderr


def test_search_widening_from_the_scene_bounds_the_intermediate_points(tmp_path, capsys):
    from ipoa.io.scene import load_scene
    from ipoa.planning.planner import search_box

    path = write_scene(tmp_path, search_widening=0.3)
    scene = load_scene(path)
    assert scene.search_widening == 0.3
    proc = run_here(capsys, "plan", str(path), "-o", str(tmp_path / "r.json"))
    assert proc.returncode in (0, 3), proc.stderr
    ips = np.array(json.loads((tmp_path / "r.json").read_text())["intermediate_points"])
    lower, upper = search_box(scene.to_problem(), 0.3)
    assert len(ips) and np.all(ips >= lower - 1e-12) and np.all(ips <= upper + 1e-12)


def test_plan_to_stdout(tmp_path, capsys):
    proc = run_here(capsys, "plan", str(SCENES / "paper-arm-off-0.json"))
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["success"] is True


def test_no_plan_exits_3_and_still_writes_the_best_attempt(tmp_path, capsys):
    scene = write_scene(tmp_path, intermediate_points=0)  # the direct move hits the obstacle
    out = tmp_path / "r.json"
    proc = run_here(capsys, "plan", str(scene), "-o", str(out))
    assert proc.returncode == 3, proc.stderr
    result = json.loads(out.read_text())
    assert result["success"] is False and "collides" in result["message"]
    assert result["metrics"]["min_clearance"] < 0 and len(result["trajectory"]["q"]) > 2


BAD_SCENES = [
    ({"start": GOOD["start"][:5]}, "start"),
    ({"goal": GOOD["goal"] + [0.0]}, "goal"),
    ({"start": [10.0] + GOOD["start"][1:]}, "start[0]"),
    ({"goal": GOOD["goal"][:3] + [-10.0] + GOOD["goal"][4:]}, "goal[3]"),
    ({"obstacles": [{"type": "sphere", "center": [0.2, -0.37, 0.35], "radius": -0.1}]}, "obstacles[0].radius"),
    ({"obstacles": [{"type": "sphere", "center": [0.2, -0.37, 0.35], "radius": 0}]}, "obstacles[0].radius"),
    ({"obstacles": [{"type": "sphere", "center": [0.2, 0.37], "radius": 0.1}]}, "obstacles[0].center"),
    ({"obstacles": [{"type": "cone", "center": [0.2, 0.37, 0.1], "radius": 0.1}]}, "obstacles[0].type"),
    ({"obstacles": [{"type": "sphere", "centre": [0.2, 0.37, 0.1], "radius": 0.1}]}, "obstacles[0].centre"),
    ({"robot": "puma560"}, "robot"),
    ({"optimizer": "pso"}, "optimizer"),
    ({"optimizer": "ga", "options": {"popsize": 10}}, "options.popsize"),
    ({"seeed": 3}, "seeed"),
    ({"format": 2}, "format"),
    ({"rod_radius": -1}, "rod_radius"),
    ({"intermediate_points": "some"}, "intermediate_points"),
    ({"seed": 1.5}, "seed"),
    ({"start": _DELETE}, "start"),
    ({"search_widening": 0}, "search_widening"),
    ({"search_widening": "wide"}, "search_widening"),
    ({"intermediate_points": 10**30}, "intermediate_points"),
    ({"intermediate_points": 51}, "intermediate_points"),
    ({"robot": {"urdf": "nope.urdf"}}, "robot.urdf"),
    ({"robot": {"name": "ipoa6", "tip": "flange"}}, "robot.tip"),
    ({"robot": {"name": "ipoa6", "fixed": {"joint6": "a"}}}, "robot.fixed.joint6"),
    (
        {
            "obstacles": [
                {"type": "sphere", "center": [0.9, 0.9, 0.9], "radius": 0.05, "id": "a"},
                {"type": "sphere", "center": [0.9, 0.9, 0.9], "radius": 0.05, "id": "a"},
            ]
        },
        "obstacles[1].id",
    ),
    ({"obstacles": [{"type": "sphere", "center": [0.9, 0.9, 0.9], "radius": 0.05, "id": "forearm"}]}, "obstacles[0].id"),
    (
        {
            "obstacles": [
                {"type": "sphere", "center": [0.9, 0.9, 0.9], "radius": 0.05, "id": "sphere1"},
                {"type": "sphere", "center": [0.9, 0.9, 0.9], "radius": 0.05},
            ]
        },
        "obstacles[1]",
    ),
]


@pytest.mark.parametrize("changes, field", BAD_SCENES, ids=[f for _, f in BAD_SCENES])
def test_invalid_scene_exits_2_with_one_line(tmp_path, capsys, changes, field):
    proc = run_here(capsys, "plan", str(write_scene(tmp_path, **changes)), "-o", str(tmp_path / "r.json"))
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(f"ipoa: error: {field}"), lines[0]
    assert "Traceback" not in proc.stderr and not (tmp_path / "r.json").exists()


def test_nan_and_collision_in_scene(tmp_path, capsys):
    text = json.dumps(GOOD).replace(str(GOOD["start"][0]), "NaN", 1)
    path = tmp_path / "nan.json"
    path.write_text(text)
    proc = run_here(capsys, "plan", str(path))
    assert proc.returncode == 2 and "start[0]: must be a finite number (got nan)" in proc.stderr
    import ipoa

    arm = ipoa.load_arm("ipoa6")
    segments, _ = arm.compute_body_points(np.array(GOOD["start"]))
    scene = write_scene(tmp_path, obstacles=[{"type": "sphere", "center": segments[1].mean(axis=0).tolist(), "radius": 0.02}])
    proc = run_here(capsys, "plan", str(scene))
    assert proc.returncode == 2 and proc.stderr.startswith("ipoa: error: start: the start configuration is in collision")


def test_malformed_json_and_missing_file(tmp_path, capsys):
    path = tmp_path / "broken.json"
    path.write_text('{"format": 1, "robot": "ipoa6",\n "start": [0, 0,}')
    proc = run("plan", str(path))  # the real command: no traceback, one line, exit 2
    assert proc.returncode == 2
    assert "malformed JSON at line 2" in proc.stderr and "broken.json" in proc.stderr and len(proc.stderr.splitlines()) == 1
    proc = run_here(capsys, "plan", str(tmp_path / "nope.json"))
    assert proc.returncode == 2 and "file not found" in proc.stderr
    with pytest.raises(SystemExit) as exit_info:
        run_here(capsys, "plan", str(SCENES / "paper-arm-one-1.json"), "--dt", "-1")
    assert exit_info.value.code == 2 and "--dt" in capsys.readouterr().err


def test_robots_regenerates_identically(tmp_path, capsys):
    proc = run_here(capsys, "robots", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    import ipoa.robots

    assert (tmp_path / "ipoa6.urdf").read_text() == (ipoa.robots.robots_dir() / "ipoa6.urdf").read_text()


def test_output_paths_are_checked_before_planning(tmp_path, capsys):
    scene = str(SCENES / "paper-arm-one-1.json")
    for args, option in [
        (["-o", str(tmp_path)], "--output"),
        (["-o", str(tmp_path / "no" / "r.json")], "--output"),
        (["-o", str(tmp_path / "r.json"), "--html", str(tmp_path / "no" / "p.html")], "--html"),
    ]:
        proc = run_here(capsys, "plan", scene, *args)
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.startswith(f"ipoa: error: {option}: ") and len(proc.stderr.splitlines()) == 1, proc.stderr
        # Refused before the scene is even read (so before planning): a missing scene
        # file is not what the error is about.
        proc = run_here(capsys, "plan", str(tmp_path / "missing.json"), *args)
        assert proc.stderr.startswith(f"ipoa: error: {option}: "), proc.stderr
    assert not (tmp_path / "r.json").exists()
    # A time step that would write millions of samples is refused by name, not a MemoryError.
    proc = run_here(capsys, "plan", scene, "-o", str(tmp_path / "r.json"), "--dt", "1e-9")
    assert proc.returncode == 2 and proc.stderr.startswith("ipoa: error: --dt: would give"), proc.stderr


def test_a_key_given_twice_is_an_error(tmp_path, capsys):
    text = json.dumps(GOOD).replace('"rod_radius": 0.0208', '"rod_radius": -5, "rod_radius": 0.0208')
    assert text.count("rod_radius") == 2
    path = tmp_path / "twice.json"
    path.write_text(text)
    proc = run_here(capsys, "plan", str(path))
    assert proc.returncode == 2 and proc.stderr.startswith("ipoa: error: scene: the key 'rod_radius' is given twice"), proc.stderr


def test_any_integer_is_a_seed(tmp_path, capsys):
    """The contract's seed is "an integer": negative ones plan too, reproducibly, with a
    stream of their own."""
    results = []
    for seed in (-3, -3, 3):
        out = tmp_path / f"r{len(results)}.json"
        proc = run_here(capsys, "plan", str(write_scene(tmp_path, seed=seed)), "-o", str(out))
        assert proc.returncode == 0, proc.stderr
        results.append(json.loads(out.read_text())["intermediate_points"])
    assert results[0] == results[1] and results[0] != results[2]
