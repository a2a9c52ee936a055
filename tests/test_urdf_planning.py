"""`ipoa plan` on URDF arms: seeded UR5 and Panda scenes with spheres and a floor are solved,
and the motions are clear of the URDF's own collision meshes (checked with Coal, densely)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import ipoa
from ipoa.cli import main
from ipoa.collision.reference import compute_mesh_clearance
from ipoa.verify import verify_files

# The README's scene: two spheres across the direct move of each arm, above a floor.
SCENES = {
    "ur5": ([0.783, -1.277, 1.828, -1.674, -1.592, 0.0], [-1.217, -1.577, 1.828, -1.674, -1.592, 0.0]),
    "panda": ([1.0, 0.183, 0.0, -2.211, 0.0, 2.094, 0.785], [-1.0, -0.117, 0.0, -2.211, 0.0, 2.094, 0.785]),
}
OBSTACLES = [
    {"type": "sphere", "center": [0.5, 0.0, 0.25], "radius": 0.06},
    {"type": "sphere", "center": [0.5, 0.0, 0.45], "radius": 0.05},
]


@pytest.mark.parametrize("robot", sorted(SCENES))
@pytest.mark.parametrize("n_spheres", [1, 2])
def test_plan_cli_solves_and_the_meshes_stay_clear(tmp_path, capsys, robot, n_spheres):
    start, goal = SCENES[robot]
    scene = {
        "format": 1,
        "robot": robot,
        "start": start,
        "goal": goal,
        "obstacles": OBSTACLES[:n_spheres],
        "floor": {"z": -0.005},
        "intermediate_points": "auto",
        "optimizer": "cmaes",
        "seed": 0,
    }
    scene_path, result_path = tmp_path / "scene.json", tmp_path / "result.json"
    scene_path.write_text(json.dumps(scene))
    assert main(["plan", str(scene_path), "-o", str(result_path), "--dt", "0.005"]) == 0, capsys.readouterr().err
    result = json.loads(result_path.read_text())
    assert result["success"] and result["certificate"]["min_clearance_lower_bound"] >= 0
    problem = ipoa.load_scene(scene_path).to_problem()
    direct = ipoa.Trajectory.from_waypoints(np.stack([problem.start, problem.goal]), problem.arm.limits)
    assert (
        compute_mesh_clearance(problem.arm, problem.obstacles, problem.floor, problem.rod_radius, direct.sample(0.01)[1]) < 0
    )  # the obstacles are in the way
    q = np.array(result["trajectory"]["q"])
    assert np.all(q >= problem.arm.lower - 1e-9) and np.all(q <= problem.arm.upper + 1e-9)
    assert compute_mesh_clearance(problem.arm, problem.obstacles, problem.floor, problem.rod_radius, q) >= 0
    verdict = verify_files(scene_path, result_path)  # certificate recomputed + meshes at 1 ms
    assert verdict.ok, verdict.summary()
    assert verdict.mesh_clearance >= 0
