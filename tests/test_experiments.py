"""The paper experiments: the claims that hold by construction, and the report."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from independent import check_motion

from ipoa.experiments import EXPERIMENTS
from ipoa.experiments.report import write_report
from ipoa.planning.metrics import measure_motion


@pytest.fixture(scope="module")
def results():
    pytest.importorskip("matplotlib")
    return {key: module.run(quick=True, seed=0) for key, module in EXPERIMENTS.items()}


@pytest.mark.parametrize("key", ["exp1", "exp2"])
def test_planned_motions_are_collision_free_at_fine_resolution(results, key):
    result = results[key]
    assert result.previews
    for name, plan in result.previews.items():
        assert plan.success, (name, plan.message)
        dense = measure_motion(plan.problem, plan.trajectory, dt=1e-4).min_clearance
        assert dense >= plan.certificate.min_clearance_lower_bound >= 0
        q = plan.trajectory.sample(1e-3)[1]
        scene = {"obstacles": [o.to_data() for o in plan.problem.obstacles], "rod_radius": plan.problem.rod_radius}
        worst, within = check_motion(q, scene)
        assert within and worst >= 0


def test_elitist_ga_best_fitness_never_increases(results):
    for key in ("exp1", "exp2", "exp3"):
        for plan in results[key].previews.values():
            if plan.optimizer == "ga":
                assert np.all(np.diff(plan.history.best) <= 0)


def test_direct_moves_collide_in_exp1_and_exp2_but_not_in_exp3(results):
    for key, collides in (("exp1", True), ("exp2", True), ("exp3", False)):
        direct = [r for r in results[key].records if r["optimizer"] == "direct"]
        assert direct and all((r["min_clearance"] < 0) == collides for r in direct)


def test_exp3_reports_the_claim_with_numbers(results):
    findings = " ".join(results["exp3"].findings)
    assert "EE path" in findings and "%" in findings and ("holds" in findings or "does not hold" in findings)


def test_exp4_random_study_covers_every_count(results):
    study = [r for r in results["exp4"].records if "obstacles" in r]
    counts = {(r["obstacles"], r["intermediate_points"], r["optimizer"]) for r in study}
    assert len(counts) == 3 * 4 * 2
    assert not any(r["success"] for r in study if r["intermediate_points"] == 0)  # direct moves collide by construction


def test_report_has_every_experiment_table_and_figure(results, tmp_path):
    report = write_report(results, tmp_path, elapsed=1.0, quick=True)
    text = report.read_text()
    for result in results.values():
        assert f"## {result.title}" in text
        for table in result.tables:
            assert table.title in text
    figures = re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", text)
    assert len(figures) >= 8 and all((tmp_path / f).is_file() and (tmp_path / f).stat().st_size > 10_000 for f in figures)
    previews = re.findall(r"\(([^)]+\.html)\)", text)
    assert previews and all((tmp_path / p).is_file() for p in previews)
    assert "~300 s" in text and "Headline" in text
    json.loads((tmp_path / "records.json").read_text())
