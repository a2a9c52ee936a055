"""`ipoa verify`: accepts real results, rejects edited ones."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest

import ipoa
from ipoa.verify import verify_files, verify_result

SCENE = Path(__file__).parent / "scenes" / "paper-arm-two-0.json"


@pytest.fixture(scope="module")
def solved():
    scene = ipoa.load_scene(SCENE)
    problem = scene.to_problem()
    plan = ipoa.plan(problem, intermediate_points=scene.intermediate_points, seed=0)
    assert plan.success
    return problem, plan.to_result(dt=0.01)


def test_accepts_a_real_result(solved, tmp_path):
    problem, result = solved
    verdict = verify_result(problem, result)
    assert verdict.ok, verdict.summary()
    assert verdict.certified_clearance >= 0 and verdict.dense_clearance >= verdict.certified_clearance
    path = tmp_path / "r.json"
    path.write_text(json.dumps(result))
    assert verify_files(SCENE, path).ok
    assert verify_files(SCENE, path).summary().startswith("verified:")


def test_rejects_a_trajectory_edited_to_pass_through_an_obstacle(solved):
    problem, result = solved
    tampered = copy.deepcopy(result)
    q = np.array(tampered["trajectory"]["q"])
    s = np.linspace(0, 1, len(q))[:, None]
    q[:] = q[0] + (q[-1] - q[0]) * (3 * s**2 - 2 * s**3)  # the direct move, which collides
    tampered["trajectory"]["q"] = q.tolist()
    verdict = verify_result(problem, tampered)
    assert not verdict.ok
    assert any("edited" in f for f in verdict.failures)
    assert any("collision at" in f for f in verdict.failures)
    assert verdict.summary().startswith("REJECTED")


def test_rejects_a_single_edited_sample(solved):
    problem, result = solved
    tampered = copy.deepcopy(result)
    k = len(tampered["trajectory"]["q"]) // 2
    tampered["trajectory"]["q"][k][1] += 0.05
    assert not verify_result(problem, tampered).ok


def test_rejects_moved_intermediate_points_and_inflated_claims(solved):
    problem, result = solved
    moved = copy.deepcopy(result)
    moved["intermediate_points"][0][0] += 0.01
    assert not verify_result(problem, moved).ok
    bragging = copy.deepcopy(result)
    bragging["certificate"]["min_clearance_lower_bound"] = 0.5
    verdict = verify_result(problem, bragging)
    assert not verdict.ok and any("claims" in f for f in verdict.failures)


def test_rejects_failures_and_wrong_ends(solved):
    problem, result = solved
    failed = dict(result, success=False)
    assert not verify_result(problem, failed).ok
    wrong_start = copy.deepcopy(result)
    wrong_start["trajectory"]["q"][0][0] += 1e-3
    verdict = verify_result(problem, wrong_start)
    assert any("start" in f for f in verdict.failures)
    assert not verify_result(problem, {"format": 1}).ok


def test_cli_exit_codes(solved, tmp_path, capsys):
    from ipoa.cli import main

    problem, result = solved
    good, bad = tmp_path / "good.json", tmp_path / "bad.json"
    good.write_text(json.dumps(result))
    tampered = copy.deepcopy(result)
    tampered["trajectory"]["q"][5][0] += 0.3
    bad.write_text(json.dumps(tampered))
    assert main(["verify", str(SCENE), str(good)]) == 0
    assert capsys.readouterr().out.startswith("verified")
    assert main(["verify", str(SCENE), str(bad)]) != 0
    assert capsys.readouterr().out.startswith("REJECTED")
    (tmp_path / "broken.json").write_text("{")
    assert main(["verify", str(SCENE), str(tmp_path / "broken.json")]) == 2


def test_the_dense_check_counts_obstacles_out_of_reach(arm):
    """The planner leaves obstacles beyond the arm's reach untracked; the verifier takes no
    such argument on trust and measures them with Coal like every other."""
    from ipoa.collision.reach import compute_reach

    start, goal = np.array([0.0, 0.5, -1.0, 0.0, 0.0, 0.0]), np.array([1.5, 0.3, -0.8, 0.0, 0.0, 0.0])
    problem = ipoa.Problem(arm, start, goal, [ipoa.Sphere([compute_reach(arm) + 0.12, 0.0, 0.3], 0.05)], 0.02)
    assert problem.clearance_model.unreachable and not problem.clearance_model.pairs
    plan = ipoa.plan(problem, seed=0)
    verdict = verify_result(problem, plan.to_result())
    assert verdict.ok and np.isfinite(verdict.dense_clearance)
    assert verdict.dense_clearance == pytest.approx(plan.metrics.min_clearance, abs=1e-3)
