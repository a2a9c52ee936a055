"""ipoa.batch: the same results on every executor, faults that lose nothing, resume, exit codes."""

from __future__ import annotations

import json
import multiprocessing
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from ipoa.batch import (
    SUMMARY_FILE,
    BatchReport,
    SceneJob,
    TaskDied,
    _umask,
    collect_scenes,
    is_finished_result,
    plan_many,
    pool_map,
)
from ipoa.errors import InvalidInputError

SCENES = Path(__file__).parent / "scenes"
CHEAP = {"cmaes": {"max_generations": 12}, "ga": {"population_size": 16, "max_generations": 8}}


def _cheap(scene: dict, seed: int, optimizer: str) -> dict:
    return dict(scene, seed=seed, optimizer=optimizer, options=CHEAP[optimizer])


@pytest.fixture(scope="module")
def scene_dir(tmp_path_factory) -> Path:
    """A dozen cheap scenes: the five example scenes and seeded variants, both optimisers."""
    folder = tmp_path_factory.mktemp("scenes")
    base = sorted(SCENES.glob("*.json"))
    k = 0
    for seed, optimizer in ((0, "cmaes"), (1, "ga"), (2, "cmaes")):
        for path in base:
            if k == 12:
                break
            scene = json.loads(path.read_text())
            (folder / f"{path.stem}-s{seed}-{optimizer}.json").write_text(json.dumps(_cheap(scene, seed, optimizer)))
            k += 1
    return folder


def _strip_times(result: dict) -> dict:
    result = json.loads(json.dumps(result))
    result.get("metrics", {}).pop("plan_time_s", None)
    return result


def _results(folder: Path) -> dict[str, dict]:
    return {p.stem: _strip_times(json.loads(p.read_text())) for p in sorted(folder.glob("*.json")) if p.name != SUMMARY_FILE}


@pytest.fixture(scope="module")
def local_two(scene_dir, tmp_path_factory) -> tuple[BatchReport, Path]:
    out = tmp_path_factory.mktemp("local2") / "out"
    return plan_many([scene_dir], out, workers=2), out


def test_local_pool_writes_a_result_a_scene_and_a_summary(scene_dir, local_two):
    report, out = local_two
    assert len(report.rows) == 12 and report.executor == "local" and report.workers == 2
    assert sorted(p.stem for p in out.glob("*.json") if p.name != SUMMARY_FILE) == sorted(p.stem for p in scene_dir.glob("*.json"))
    for row in report.rows:
        assert row.status in ("solved", "unsolved")
        result = json.loads((out / f"{row.name}.json").read_text())
        assert set(result) >= {"format", "success", "message", "intermediate_points", "trajectory", "metrics", "certificate"}
        assert result["success"] == (row.status == "solved") and result["message"] == row.message
        assert row.plan_time_s == result["metrics"]["plan_time_s"] and row.ee_path_length == result["metrics"]["ee_path_length"]
    summary = json.loads((out / SUMMARY_FILE).read_text())
    assert summary["scenes"] == 12 and summary["solved"] + summary["unsolved"] == 12 and summary["solved"] == report.count("solved")
    assert [r["name"] for r in summary["table"]] == [r.name for r in report.rows]
    assert summary["solved"] >= 6  # cheap settings, but the example scenes are easy
    assert (out / "plan_times.png").stat().st_size > 1000
    assert not list(out.glob(".*"))  # no temporary file left behind
    assert (out / f"{report.rows[0].name}.json").stat().st_mode & 0o777 == 0o666 & ~_umask()


def test_results_are_identical_on_dask_one_worker_and_single_runs(scene_dir, local_two, tmp_path):
    """Dask LocalCluster (2 processes), the local pool with 1 and 2 workers, plan() in this
    process and `ipoa plan` in its own: the same result files, minus the wall times."""
    distributed = pytest.importorskip("dask.distributed")
    _, out2 = local_two
    reference = _results(out2)
    with (
        distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
    ):
        dask_report = plan_many([scene_dir], tmp_path / "dask", client=client)
        # the same through the scheduler's address (ipoa batch --scheduler)
        two = sorted(scene_dir.glob("*.json"))[:2]
        plan_many(two, tmp_path / "address", scheduler=cluster.scheduler_address)
    assert dask_report.executor == "dask"
    assert _results(tmp_path / "dask") == reference
    assert _results(tmp_path / "address") == {p.stem: reference[p.stem] for p in two}
    plan_many([scene_dir], tmp_path / "one", workers=1)
    assert _results(tmp_path / "one") == reference

    from ipoa.io.scene import load_scene, write_result

    for path in sorted(scene_dir.glob("*.json")):
        text = write_result(load_scene(path).plan(), None)
        assert _strip_times(json.loads(text)) == reference[path.stem], path.name
    for path in sorted(scene_dir.glob("*.json"))[:3]:  # the command itself, a process a scene
        single = tmp_path / f"{path.stem}-single.json"
        proc = subprocess.run(
            [sys.executable, "-m", "ipoa", "plan", str(path), "-o", str(single)], capture_output=True, text=True, timeout=300, check=False
        )
        assert proc.returncode in (0, 3), proc.stderr
        assert _strip_times(json.loads(single.read_text())) == reference[path.stem]
        # and byte for byte, once the wall time is set equal
        batch_text = (out2 / f"{path.stem}.json").read_text()
        single_data = json.loads(single.read_text())
        single_data["metrics"]["plan_time_s"] = json.loads(batch_text)["metrics"]["plan_time_s"]
        assert json.dumps(single_data, allow_nan=False) + "\n" == batch_text


def _kill_a_worker_when(out: Path, n_results: int, killed: list[int]) -> None:
    """Kill one of this process's pool workers once ``n_results`` results exist; append how
    many there were then."""
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        workers = [p for p in multiprocessing.active_children() if p.is_alive()]
        if workers and len([p for p in out.glob("*.json") if p.name != SUMMARY_FILE]) >= n_results:
            done = len([p for p in out.glob("*.json") if p.name != SUMMARY_FILE])
            os.kill(workers[0].pid, signal.SIGKILL)
            killed.append(done)
            return
        time.sleep(0.02)


def test_a_worker_killed_mid_batch_loses_no_result(scene_dir, local_two, tmp_path):
    _, reference_dir = local_two
    out = tmp_path / "out"
    out.mkdir()
    killed: list[int] = []
    killer = threading.Thread(target=_kill_a_worker_when, args=(out, 3, killed))
    killer.start()
    report = plan_many([scene_dir], out, workers=2)
    killer.join()
    assert killed and killed[0] < len(report.rows), "no worker was killed mid-batch"
    for row in report.rows:
        assert is_finished_result(out / f"{row.name}.json"), row.name
        assert row.status in ("solved", "unsolved")
    assert _results(out) == _results(reference_dir)
    summary = json.loads((out / SUMMARY_FILE).read_text())
    assert summary["scenes"] == 12 and summary["internal"] == 0


def test_a_dask_worker_killed_mid_batch_loses_no_result(scene_dir, local_two, tmp_path):
    """Dask's nanny restarts the worker and the scheduler runs its tasks again."""
    distributed = pytest.importorskip("dask.distributed")
    _, reference_dir = local_two
    out = tmp_path / "out"
    out.mkdir()
    killed: list[int] = []
    with (
        distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
    ):
        killer = threading.Thread(target=_kill_a_worker_when, args=(out, 3, killed))  # a "Dask Worker process (from Nanny)"
        killer.start()
        report = plan_many([scene_dir], out, client=client)
        killer.join()
    assert killed and killed[0] < len(report.rows), "no worker was killed mid-batch"
    assert all(is_finished_result(out / f"{row.name}.json") for row in report.rows)
    assert _results(out) == _results(reference_dir)


def _exit_hard(code: int) -> int:
    if code:
        os._exit(code)  # the worker process dies under this task, every time
    return code


def test_a_task_that_always_kills_its_worker_is_reported_and_the_others_finish():
    with pytest.raises(TaskDied, match="died 3 times"):
        pool_map(_exit_hard, [0, 7, 0, 0], workers=1)
    assert pool_map(_exit_hard, [0, 0, 0], workers=2) == [0, 0, 0]


def test_resume_skips_finished_scenes_and_plans_the_rest(scene_dir, local_two, tmp_path):
    _, reference_dir = local_two
    out = tmp_path / "out"
    out.mkdir()
    names = sorted(p.stem for p in scene_dir.glob("*.json"))
    for name in names[:8]:  # a batch that stopped after 8 scenes, and left a half-written file
        (out / f"{name}.json").write_text((reference_dir / f"{name}.json").read_text())
    (out / f"{names[8]}.json").write_text('{"format": 1, "success": true, "mess')
    before = {name: (out / f"{name}.json").stat().st_mtime_ns for name in names[:8]}
    report = plan_many([scene_dir], out, workers=2)
    assert [r.resumed for r in report.rows] == [True] * 8 + [False] * 4
    assert {name: (out / f"{name}.json").stat().st_mtime_ns for name in names[:8]} == before
    assert _results(out) == _results(reference_dir)
    again = plan_many([scene_dir], out, workers=2)
    assert all(r.resumed for r in again.rows) and json.loads((out / SUMMARY_FILE).read_text())["resumed"] == 12
    assert [r.status for r in again.rows] == [r.status for r in report.rows]
    fresh = plan_many([scene_dir], out, workers=2, resume=False)
    assert not any(r.resumed for r in fresh.rows)


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ipoa", "batch", *args], capture_output=True, text=True, timeout=600, check=False)


def test_cli_end_to_end_with_json_lines_invalid_scenes_and_exit_code_2(tmp_path):
    good = json.loads((SCENES / "paper-arm-one-1.json").read_text())
    lines = [
        json.dumps(dict(_cheap(good, 0, "cmaes"), id="named")),
        "",
        json.dumps(_cheap(good, 1, "ga")),
        json.dumps(dict(good, start=[9.0] * 6)),  # outside the joint limits
        '{"robot": "ipoa6", "start": [0, 0',  # malformed
        json.dumps(dict(good, optimiser="ga")),  # a typo of a key
    ]
    jsonl = tmp_path / "set.jsonl"
    jsonl.write_text("\n".join(lines) + "\n")
    single = tmp_path / "single.json"
    single.write_text(json.dumps(_cheap(good, 3, "cmaes")))
    out = tmp_path / "out"
    proc = _cli(str(jsonl), str(single), "-o", str(out), "--workers", "2")
    assert proc.returncode == 2, proc.stderr
    assert "6 scenes: " in proc.stderr and ", 3 invalid" in proc.stderr
    assert "Traceback" not in proc.stderr
    names = sorted(p.stem for p in out.glob("*.json") if p.name != SUMMARY_FILE)
    assert names == ["named", "set-3", "set-4", "set-5", "set-6", "single"]
    for name in ("named", "set-3", "single"):
        assert is_finished_result(out / f"{name}.json")
    for name, field in (("set-4", "start"), ("set-5", "scene"), ("set-6", "optimiser")):
        result = json.loads((out / f"{name}.json").read_text())
        assert result["format"] == 1 and result["success"] is False and result["error"]["kind"] == "invalid"
        assert "\n" not in result["message"] and result["message"].startswith(field), result["message"]
        assert not is_finished_result(out / f"{name}.json")
        assert f"{name}: {result['message']}" in proc.stderr
    assert json.loads((out / "set-4.json").read_text())["error"] == {"kind": "invalid", "type": "JointLimitError", "field": "start[0]"}
    summary = json.loads((out / SUMMARY_FILE).read_text())
    assert summary["invalid"] == 3 and summary["scenes"] == 6
    # the same command again: plans only the invalid ones again, same exit code
    again = _cli(str(jsonl), str(single), "-o", str(out), "--quiet")
    assert again.returncode == 2 and again.stderr == ""
    assert json.loads((out / SUMMARY_FILE).read_text())["resumed"] == 3


def test_unsolved_scenes_exit_3_and_a_time_limit_is_honoured(tmp_path, capsys):
    from ipoa.cli import main

    two = json.loads((SCENES / "paper-arm-two-0.json").read_text())
    folder = tmp_path / "scenes"
    folder.mkdir()
    (folder / "direct.json").write_text(json.dumps(dict(two, intermediate_points=0)))  # the direct move collides
    (folder / "hurried.json").write_text(json.dumps(dict(two, intermediate_points="auto", time_limit=1e-6)))  # spent by the direct move alone
    (folder / "easy.json").write_text((SCENES / "paper-arm-one-1.json").read_text())
    code = main(["batch", str(folder), "-o", str(tmp_path / "out"), "--workers", "2", "--quiet"])
    assert code == 3
    direct = json.loads((tmp_path / "out" / "direct.json").read_text())
    hurried = json.loads((tmp_path / "out" / "hurried.json").read_text())
    assert direct["success"] is False and "collides" in direct["message"]
    assert hurried["success"] is False and "time limit reached" in hurried["message"]
    assert json.loads((tmp_path / "out" / "easy.json").read_text())["success"] is True
    # a default budget for the scenes that set none
    report = plan_many([folder / "direct.json"], None, workers=1, time_limit=1e-6)
    assert report.exit_code == 3 and report.results["direct"]["success"] is False


def test_collecting_scenes_names_and_refusals(tmp_path):
    scene = (SCENES / "paper-arm-one-1.json").read_text()
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    (tmp_path / "a" / "x.json").write_text(scene)
    (tmp_path / "b" / "x.json").write_text(scene)
    with pytest.raises(InvalidInputError, match="also the name of"):
        collect_scenes([tmp_path / "a", tmp_path / "b"])
    (tmp_path / "b" / "summary.json").write_text(scene)
    with pytest.raises(InvalidInputError, match="may not be named 'summary'"):
        collect_scenes([tmp_path / "b" / "summary.json"])
    with pytest.raises(InvalidInputError, match="no such file"):
        collect_scenes([tmp_path / "missing.json"])
    (tmp_path / "empty").mkdir()
    with pytest.raises(InvalidInputError, match="no .json or .jsonl"):
        collect_scenes([tmp_path / "empty"])
    data = json.loads(scene)
    (tmp_path / "lines.jsonl").write_text(
        "\n".join(
            [
                json.dumps(dict(data, name="by-name")),
                json.dumps(dict(data, id="../escape")),
                json.dumps(dict(data, id="a", name="b")),
                json.dumps(data),
            ]
        )
    )
    jobs = collect_scenes([tmp_path / "lines.jsonl"])
    assert [j.name for j in jobs] == ["by-name", "lines-2", "lines-3", "lines-4"]
    assert "name" not in jobs[0].data and jobs[0].error is None and jobs[3].error is None
    assert jobs[1].error.startswith("id:") and "not both" in jobs[2].error


def test_bad_arguments_are_named_errors(scene_dir, tmp_path, capsys):
    from ipoa.cli import main

    with pytest.raises(InvalidInputError, match="^workers"):
        plan_many([scene_dir], None, workers=0)
    with pytest.raises(InvalidInputError, match="^out_dir"):
        plan_many([scene_dir], tmp_path / "no" / "such")
    assert main(["batch", str(scene_dir), "-o", str(tmp_path / "no" / "such"), "--quiet"]) == 2
    assert capsys.readouterr().err.startswith("ipoa: error: --output:")
    assert main(["batch", str(scene_dir), "-o", str(tmp_path / "o"), "--workers", "0", "--quiet"]) == 2
    assert "--workers" in capsys.readouterr().err
    with pytest.raises(InvalidInputError, match="^scenes: no scene given"):
        plan_many([], tmp_path / "o")
    assert plan_many([SceneJob("x", "x", error="scene: bad (got 'x')")], None, workers=1).results["x"]["message"] == "scene: bad (got 'x')"


def test_the_ip_count_study_gives_the_same_records_in_the_house_pool():
    from ipoa.experiments.ip_count import IP_COUNTS, OPTIMIZERS, _run_one

    tasks = [(1, 0, n, opt) for n in IP_COUNTS[:2] for opt in OPTIMIZERS]

    def untimed(records):
        return [{k: v for k, v in r.items() if k != "plan_time_s"} for r in records]

    assert untimed(pool_map(_run_one, tasks, workers=2)) == untimed([_run_one(t) for t in tasks])


def test_bench_scenes_as_files_are_the_bench_problems(tmp_path, capsys):
    import numpy as np

    from ipoa.bench import benchmark_cases
    from ipoa.cli import main
    from ipoa.io.scene import load_scene

    assert main(["bench", "--write-scenes", str(tmp_path), "--quick"]) == 0
    assert "wrote 48 scene files" in capsys.readouterr().out
    cases = benchmark_cases(4)
    assert len(list(tmp_path.glob("*.json"))) == len(cases) * 4 * 2
    for case in (cases[0], cases[-1]):  # ipoa6 spheres; the UR5 with a floor and boxes
        for i, problem in enumerate(case.problems):
            scene = load_scene(tmp_path / f"{case.name}-{i:02d}-ga-s0.json")
            assert scene.optimizer == "ga" and scene.intermediate_points == case.intermediate_points
            loaded = scene.to_problem()
            assert loaded.arm.name == problem.arm.name and loaded.rod_radius == problem.rod_radius
            np.testing.assert_array_equal(loaded.start, problem.start)
            np.testing.assert_array_equal(loaded.goal, problem.goal)
            assert (loaded.floor is None) == (problem.floor is None)
            if problem.floor is not None:
                assert loaded.floor.height == problem.floor.height
            for a, b in zip(loaded.obstacles, problem.obstacles, strict=True):
                assert type(a) is type(b)
                np.testing.assert_array_equal(a.center, b.center)
                for name in ("radius", "size", "orientation"):
                    if hasattr(b, name):
                        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=1e-15)
