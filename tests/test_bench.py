"""The benchmark's time budget (ipoa.bench.time_budget): counts taken from a real plan."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

import ipoa
from ipoa import plan
from ipoa.bench import time_budget
from ipoa.errors import InvalidInputError
from ipoa.optimizers.lean_cmaes import default_population_size


def test_time_budget_counts_the_plans_generations_and_times_every_part(one_obstacle) -> None:
    budget = time_budget(one_obstacle, 1, repeat=2)
    result = plan(one_obstacle, intermediate_points=1, optimizer="cmaes", seed=0)
    assert result.refinements == 0  # this scene: every evaluation is the start batch's or a generation's
    population = default_population_size(int(one_obstacle.arm.active_joints.sum()))
    parts = {part["name"].split(" (")[0]: part for part in budget["parts"]}
    assert set(parts) == {
        "fitness, start batch",
        "fitness, one generation",
        "CMA-ES ask + tell, one generation",
        "CMA-ES optimiser created",
        "collision-free start points",
        "fitness created",
        "trajectory through the optimum",
        "certificate",
        "paper fitness of the plan",
        "metrics of the motion",
    }
    start = next(p["name"] for p in budget["parts"] if p["name"].startswith("fitness, start batch"))
    starts = int(start.split("(")[1].split()[0])
    # The counts add up to the plan's own tally of evaluations.
    assert result.metrics.evaluations == starts + population * budget["generations"]
    assert f"({population} candidates)" in next(p["name"] for p in budget["parts"] if p["name"].startswith("fitness, one generation"))
    assert parts["fitness, one generation"]["calls"] == parts["CMA-ES ask + tell, one generation"]["calls"] == budget["generations"] > 0
    for name in ("CMA-ES optimiser created", "fitness created", "trajectory through the optimum", "certificate", "paper fitness of the plan"):
        assert parts[name]["calls"] == 1
    assert parts["metrics of the motion"]["calls"] == 0  # measured on the first read of plan.metrics, not by the plan
    for part in budget["parts"]:
        assert part["call_s"] > 0 and math.isfinite(part["call_s"]) and part["calls"] >= (part is not parts["metrics of the motion"])
    assert math.isclose(budget["sum_s"], sum(p["call_s"] * p["calls"] for p in budget["parts"]))
    assert budget["plan_s"] > 0


def test_time_budget_needs_an_intermediate_point(one_obstacle) -> None:
    with pytest.raises(InvalidInputError, match="n"):
        time_budget(one_obstacle, 0)


def test_quick_benchmark_runs_end_to_end_and_batching_changes_no_result(tmp_path, capsys) -> None:
    import json

    from ipoa.bench import run_benchmark

    out = tmp_path / "bench.json"
    results = run_benchmark(out, quick=True)
    assert json.loads(out.read_text()) == json.loads(json.dumps(results))
    assert set(results["cases"]) == {"paper-1obs-1ip", "paper-2obs-2ip", "paper-off-1ip", "ur5-2obs-auto", "ur5-1box-auto", "ur5-12boxes-auto"}
    for case in results["cases"].values():
        for row in case.values():
            assert row["plans"] == 4 and 0 <= row["success_rate"] <= 1 and row["median_s"] <= row["p90_s"]
    assert results["cases"]["paper-1obs-1ip"]["cmaes"]["success_rate"] == 1.0
    for speedup in results["speedup"].values():
        assert speedup["max_abs_difference"] < 1e-9 and speedup["ratio"] > 1
    equal = results["equal_settings"]
    assert equal["relative_difference"] < 1e-9 and equal["same_intermediate_points"] and equal["batched_success"] == equal["reference_success"]
    assert results["time_budget"]["generations"] > 0
    startup = results["startup"]
    assert set(startup["ratios"]) == {"ipoa_import_s", "plan_s", "plan_numpy_s", "plan_compiled_s", "plan_demo_s", "plan_ur5_s", "plan_ur5_numpy_s"}
    assert startup["repeat"] == 3 and all(startup[key] > 0 for key in startup["ratios"])
    printed = capsys.readouterr().out
    assert "where a median plan's time goes" in printed and "rest (set-up, glue, timing noise)" in printed


def test_settings_benchmark_compares_every_setting_with_the_defaults(tmp_path) -> None:
    import json

    from ipoa.bench import SETTINGS, run_settings_benchmark

    out = tmp_path / "settings.json"
    results = run_settings_benchmark(out, quick=True, echo=False)
    assert json.loads(out.read_text()) == json.loads(json.dumps(results))
    assert len(results["sets"]) == 4
    for rows in results["sets"].values():
        assert list(rows) == [name for name, _ in SETTINGS]
        assert rows["defaults"]["time_ratio"] == rows["defaults"]["fitness_ratio"] == 1.0
        for row in rows.values():
            assert row["median_s"] > 0 and row["median_evaluations"] > 0 and 0 <= row["success_rate"] <= 1
            assert row["mean_fitness"] is None or row["mean_fitness"] > 0
        # The settings are applied: a bigger population or a restart evaluates more.
        assert rows["restarts=1"]["median_evaluations"] > rows["defaults"]["median_evaluations"]


def test_mbm_benchmark_counts_accepted_solved_and_exact_work(tmp_path) -> None:
    """bookshelf_small 09, whose goal the capsules overlap: refused by the capsules alone,
    accepted and solved with the exact level, which did some work; the success is clear of
    the meshes."""
    import shutil

    from ipoa.bench import run_mbm_benchmark

    folder = tmp_path / "mbm"
    folder.mkdir()
    shutil.copy(Path(__file__).parent / "scenes" / "mbm" / "bookshelf_small_panda-09.json", folder)
    results = run_mbm_benchmark(folder, tmp_path / "mbm.json", echo=False)
    exact, capsules = results["summary"]["bookshelf_small"]["exact"], results["summary"]["bookshelf_small"]["capsules"]
    assert capsules["scenes"] == 1 and capsules["accepted"] == 0 and capsules["solved"] == 0
    assert exact["accepted"] == 1 and exact["solved"] == 1 and exact["meshes_clear"] == 1
    assert exact["exact_elements"] > 0 and 0 < exact["exact_s"] < exact["plan_s"]
    assert results["summary"]["all"] == results["summary"]["bookshelf_small"]
    assert results["paired"] == {"scenes": 0, "median_s": None, "median_ratio": None}  # the capsules refuse it
    assert (tmp_path / "mbm.json").exists()
    with pytest.raises(ipoa.IpoaError):
        run_mbm_benchmark(tmp_path / "nothing-here", tmp_path / "x.json", echo=False)
