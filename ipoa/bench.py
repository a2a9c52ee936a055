"""``ipoa bench``: plan times on a fixed, seeded set of scenes, and the speed-up of batched
evaluation over the straightforward per-sample Pinocchio + Coal loop, measured side by side.

Cases (each a list of seeded scenes, see :func:`benchmark_cases`):

- ``paper-1obs-1ip``: ipoa6, one sphere on the direct move, one intermediate point;
- ``paper-2obs-2ip``: ipoa6, two spheres on the direct move, two intermediate points;
- ``paper-off-1ip``: ipoa6, one sphere near but off the direct move, one intermediate point;
- ``ur5-2obs-auto``: the UR5 from example-robot-data with a floor and two spheres across its
  direct move, ``intermediate_points="auto"``;
- ``ur5-1box-auto`` and ``ur5-12boxes-auto``: the same UR5 starts and goals with one box
  across the move, then beside a shelf with eleven more boxes (what a dozen boxes cost).

For every case and optimiser: median and p90 plan time, fitness evaluations per second and
success rate. Then the same fitness evaluated batched and with the reference loop on one
population (ratio of times per candidate, agreement of the values), and one plan run end to
end on the reference loop at equal settings (same result expected: the values agree to
1e-9, so the optimiser takes the same decisions). Last, where the time of a median CMA-ES
plan goes (:func:`time_budget`): each part timed on its own, side by side.

:func:`run_settings_benchmark` (``ipoa bench --settings``) sets plan time against plan
quality for other CMA-ES settings (:data:`SETTINGS`).
"""

from __future__ import annotations

import json
import os
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .arm import load_arm
from .errors import IpoaError
from .fitness import Fitness
from .obstacles import Floor, Sphere
from .planner import plan
from .problem import Problem

__all__ = ["SETTINGS", "Case", "benchmark_cases", "run_benchmark", "run_settings_benchmark", "run_mbm_benchmark", "time_budget"]


@dataclass(frozen=True)
class Case:
    """A benchmark case: a name, scenes, and the number of intermediate points."""

    name: str
    problems: tuple[Problem, ...]
    intermediate_points: int | str


def _off_path_problem(seed: int) -> Problem:
    """ipoa6 with a sphere 3-8 cm beside the direct move (which is therefore free)."""
    from .experiments.ip_count import random_on_path_problem

    base = random_on_path_problem(seed, 1)
    rng = np.random.default_rng([seed, 77])
    obstacle = base.obstacles[0]
    for _ in range(200):
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        moved = Sphere(obstacle.center + direction * rng.uniform(0.1, 0.25), obstacle.radius, obstacle.id)
        try:
            problem = Problem(base.arm, base.start, base.goal, [moved], base.rod_radius)
        except IpoaError:
            continue
        direct = Fitness(problem, 0).compute_clearances(np.zeros((1, 0, problem.dof)))  # exact, at the samples
        if 0.03 <= direct.min() <= 0.08:
            return problem
    return base


def _ur5_problem(seed: int, n_obstacles: int = 2) -> Problem:
    """The UR5 on a floor with spheres (radius 5-15 cm) across its direct move."""
    arm = load_arm("ur5")
    rng = np.random.default_rng([seed, 5])
    lower, upper = np.maximum(arm.lower, -np.pi), np.minimum(arm.upper, np.pi)
    while True:
        start, goal = rng.uniform(lower, upper), rng.uniform(lower, upper)
        if np.any([arm.compute_body_points(q)[1][2] < 0.05 for q in (start, goal)]):
            continue
        obstacles = []
        for k in range(n_obstacles):
            f = (k + 1) / (n_obstacles + 1)
            segments, _ = arm.compute_body_points(start + f * (goal - start))
            a, b = segments[rng.integers(2, len(arm.capsules))]
            obstacles.append(Sphere(a + rng.uniform(0.2, 0.8) * (b - a), float(rng.uniform(0.05, 0.15)), f"ball{k + 1}"))
        try:
            return Problem(arm, start, goal, obstacles, 0.0, floor=Floor(-0.005))
        except IpoaError:
            continue


def _shelf_problem(seed: int, n_boxes: int = 12) -> Problem:
    """The UR5 on a floor beside a shelf (three boards, two side walls), with scattered
    blocks and one box across the direct move: ``n_boxes`` boxes in all (1: only the one
    across the move). The same start and goal for every ``n_boxes``."""
    from .obstacles import Box

    arm = load_arm("ur5")
    rng = np.random.default_rng([seed, 12])
    lower, upper = np.maximum(arm.lower, -np.pi), np.minimum(arm.upper, np.pi)
    while True:
        start, goal = rng.uniform(lower, upper), rng.uniform(lower, upper)
        angle = rng.uniform(0, 2 * np.pi)
        facing = np.array([np.cos(angle), np.sin(angle), 0.0])
        side = np.array([-facing[1], facing[0], 0.0])
        turn = [0.0, 0.0, np.sin(angle / 2), np.cos(angle / 2)]
        boxes = [Box(0.75 * facing + [0, 0, h], [0.3, 0.8, 0.02], turn) for h in (0.1, 0.45, 0.8)]
        boxes += [Box(0.75 * facing + s * side + [0, 0, 0.45], [0.3, 0.02, 0.9], turn) for s in (-0.4, 0.4)]
        while len(boxes) < 11:
            centre = rng.uniform([-0.8, -0.8, 0.05], [0.8, 0.8, 0.9])
            if np.linalg.norm(centre[:2]) > 0.35:
                boxes.append(Box(centre, rng.uniform(0.05, 0.15, 3)))
        segments, _ = arm.compute_body_points(start + 0.5 * (goal - start))
        a, b = segments[rng.integers(3, len(arm.capsules))]
        across = Box(a + 0.5 * (b - a), [0.08, 0.08, 0.08])
        try:
            Problem(arm, start, goal, boxes + [across], 0.0, floor=Floor(-0.005))
        except IpoaError:
            continue
        chosen = [across] if n_boxes == 1 else boxes[: n_boxes - 1] + [across]
        return Problem(arm, start, goal, chosen, 0.0, floor=Floor(-0.005))


def benchmark_cases(scenes_per_case: int = 8) -> list[Case]:
    """The fixed, seeded benchmark set."""
    from .experiments.ip_count import random_on_path_problem

    n = scenes_per_case
    return [
        Case("paper-1obs-1ip", tuple(random_on_path_problem(i, 1) for i in range(n)), 1),
        Case("paper-2obs-2ip", tuple(random_on_path_problem(i, 2) for i in range(n)), 2),
        Case("paper-off-1ip", tuple(_off_path_problem(i) for i in range(n)), 1),
        Case("ur5-2obs-auto", tuple(_ur5_problem(i) for i in range(n)), "auto"),
        Case("ur5-1box-auto", tuple(_shelf_problem(i, 1) for i in range(n)), "auto"),
        Case("ur5-12boxes-auto", tuple(_shelf_problem(i, 12) for i in range(n)), "auto"),
    ]


def _time(f: Callable[[], Any], repeat: int) -> float:
    f()
    started = time.perf_counter()
    for _ in range(repeat):
        f()
    return (time.perf_counter() - started) / repeat


def run_benchmark(out: str | Path = "benchmark.json", quick: bool = False, echo: bool = True) -> dict[str, Any]:
    """Run the benchmark, print its table and write the numbers to ``out`` (JSON)."""
    cases = benchmark_cases(4 if quick else 12)
    seeds = (0,) if quick else (0, 1)
    results: dict[str, Any] = {
        "machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
                    "python": platform.python_version()},
        "cases": {},
    }
    lines = [
        f"ipoa bench ({'quick' if quick else 'full'}): {results['machine']['processor']}, {os.cpu_count()} cores, one process",
        "",
        f"{'case':<16} {'optimiser':<9} {'plans':>5} {'success':>8} {'median ms':>10} {'p90 ms':>8} {'evals/plan':>11} {'evals/s':>9}",
    ]
    first_case_times: list[float] = []  # CMA-ES, seed 0, per scene of the first case
    for case in cases:
        for optimizer in ("cmaes", "ga"):
            times, evaluations, successes = [], [], []
            for problem in case.problems:
                for seed in seeds:
                    p = plan(problem, intermediate_points=case.intermediate_points, optimizer=optimizer, seed=seed)
                    if case is cases[0] and optimizer == "cmaes" and seed == 0:
                        first_case_times.append(p.metrics.plan_time_s)
                    times.append(p.metrics.plan_time_s)
                    evaluations.append(p.metrics.evaluations)
                    successes.append(p.success)
            row = {
                "plans": len(times), "success_rate": float(np.mean(successes)),
                "median_s": float(np.median(times)), "p90_s": float(np.percentile(times, 90)),
                "evaluations_per_plan": float(np.median(evaluations)),
                "evaluations_per_s": float(np.sum(evaluations) / np.sum(times)),
            }
            results["cases"].setdefault(case.name, {})[optimizer] = row
            lines.append(
                f"{case.name:<16} {optimizer:<9} {row['plans']:>5} {row['success_rate'] * 100:>7.0f}% {row['median_s'] * 1000:>10.1f} "
                f"{row['p90_s'] * 1000:>8.1f} {row['evaluations_per_plan']:>11.0f} {row['evaluations_per_s']:>9.0f}"
            )
    # Batched against the reference loop, side by side, on one population per arm.
    lines += ["", f"{'fitness of 40 candidates':<28} {'batched ms':>11} {'reference ms':>13} {'speed-up':>9} {'max |diff|':>11}"]
    results["speedup"] = {}
    for label, problem, n in (("ipoa6, 1 obstacle, 1 IP", cases[0].problems[0], 1), ("ur5, 2 obstacles, 1 IP", cases[3].problems[0], 1)):
        fitness = Fitness(problem, n)
        rng = np.random.default_rng(0)
        X = rng.uniform(problem.arm.lower, problem.arm.upper, (40, n, problem.dof))
        fast = _time(lambda: fitness.evaluate(X), 20)
        ref_started = time.perf_counter()
        reference = fitness.evaluate_reference(X)
        slow = time.perf_counter() - ref_started
        diff = float(np.max(np.abs(fitness.evaluate(X).total - reference.total)))
        results["speedup"][label] = {"batched_s": fast, "reference_s": slow, "ratio": slow / fast, "max_abs_difference": diff}
        lines.append(f"{label:<28} {fast * 1000:>11.2f} {slow * 1000:>13.0f} {slow / fast:>8.0f}x {diff:>11.1e}")
    # One whole plan on the reference loop at equal settings: same decisions, same result.
    problem = cases[0].problems[0]
    batched = plan(problem, intermediate_points=1, optimizer="cmaes", seed=0)
    results["equal_settings"] = _reference_plan(problem, batched)
    eq = results["equal_settings"]
    lines += [
        "",
        f"one plan (ipoa6, CMA-ES, 1 IP) on the reference loop: {eq['reference_s']:.1f} s vs {eq['batched_s'] * 1000:.0f} ms batched; "
        f"fitness {eq['reference_fitness']:.6f} vs {eq['batched_fitness']:.6f} ({eq['relative_difference'] * 100:.4f} %), "
        f"success {eq['reference_success']} vs {eq['batched_success']}",
    ]
    # Where the time of the first case's median plan goes.
    median_scene = cases[0].problems[int(np.argsort(first_case_times)[len(first_case_times) // 2])]
    budget = time_budget(median_scene, int(cases[0].intermediate_points))
    results["time_budget"] = budget
    lines += ["", f"where a median plan's time goes ({cases[0].name}, CMA-ES, seed 0; each part timed on its own)",
              f"{'part':<44} {'ms per call':>12} {'calls':>6} {'ms per plan':>12}"]
    for part in budget["parts"]:
        lines.append(f"{part['name']:<44} {part['call_s'] * 1000:>12.3f} {part['calls']:>6} {part['call_s'] * part['calls'] * 1000:>12.1f}")
    lines += [
        f"{'rest (set-up, glue, timing noise)':<44} {'':>12} {'':>6} {(budget['plan_s'] - budget['sum_s']) * 1000:>12.1f}",
        f"{'the plan, measured whole':<44} {'':>12} {'':>6} {budget['plan_s'] * 1000:>12.1f}",
        "",
        "paper (MATLAB GA, i5-4590 3.3 GHz): ~300 s per plan",
    ]
    Path(out).write_text(json.dumps(results, indent=2))
    lines.append(f"wrote {out}")
    if echo:
        print("\n".join(lines))
    return results


def _reference_plan(problem: Problem, batched: Any) -> dict[str, Any]:
    """Plan with every fitness evaluation done by the reference loop (same optimiser, seed)."""
    started = time.perf_counter()
    reference = plan(problem, intermediate_points=1, optimizer="cmaes", seed=0, evaluation="reference")
    elapsed = time.perf_counter() - started
    return {
        "batched_s": batched.metrics.plan_time_s, "reference_s": elapsed,
        "batched_fitness": batched.metrics.fitness, "reference_fitness": reference.metrics.fitness,
        "relative_difference": abs(reference.metrics.fitness - batched.metrics.fitness) / abs(batched.metrics.fitness),
        "batched_success": batched.success, "reference_success": reference.success,
        "same_intermediate_points": bool(np.allclose(reference.intermediate_points, batched.intermediate_points, atol=1e-9)),
    }


def time_budget(problem: Problem, n: int, repeat: int = 20) -> dict[str, Any]:
    """Where the time of one CMA-ES plan (seed 0, ``n`` intermediate points) goes.

    The plan runs once, for its counts (the size of its start batch, generations,
    refinement rounds); then each part is timed on its own, ``repeat`` times: the fitness of
    a start batch and of a population of ``cma``'s default size (candidates drawn around
    the straight line, not the plan's own), ``cma``'s ask/tell for one generation (on a
    trivial objective of the same dimension: its cost does not depend on ours), creating
    the ``cma`` optimiser, drawing the collision-free start points, the certificate and
    the metrics of the plan's motion. Their sum, weighted by the counts, against the whole
    plan's time shows what the rest costs (set-up, Python glue, and the timing noise of
    both). A refinement round (rare) counts as one more optimiser and certificate and its
    generations as ordinary ones; its denser collision checks, its one-candidate start and
    a second, finer certificate (when the first falls short by less than its tolerance)
    are left in the rest.

    Returns:
        ``{"plan_s", "sum_s", "generations", "parts": [{"name", "call_s", "calls"}, ...]}``
        (times in seconds).
    """
    from .certificate import certify
    from .errors import InvalidInputError
    from .metrics import measure_motion
    from .optimizers.cmaes import _evaluated_options, make_strategy
    from .planner import _MEASURE_DT, _free_starts, search_box

    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise InvalidInputError("n", n, "must be an integer >= 1 (intermediate points to optimise)")
    result = plan(problem, intermediate_points=n, optimizer="cmaes", seed=0)
    runs = 1 + result.refinements  # every run's history starts with its start points
    generations = result.metrics.generations - runs
    dimension = n * int(problem.arm.active_joints.sum())
    population = int(_evaluated_options(dimension, None)["popsize"])
    starts = int(result.history.evaluations[0])  # the first run's start batch
    fitness = Fitness(problem, n)
    rng = np.random.default_rng(0)
    line = problem.straight_line_points(n)
    start_batch = line + rng.normal(0.0, 0.3, (starts, n, problem.dof))
    population_batch = line + rng.normal(0.0, 0.3, (population, n, problem.dof))
    active, box = problem.arm.active_joints, search_box(problem)

    def make_es() -> Any:
        return make_strategy(np.full(dimension, 0.5), 0.2, None, rng)

    es = make_es()

    def generation() -> None:
        Y = np.array(es.ask())
        es.tell(list(Y), (Y**2).sum(axis=1).tolist())

    parts = [
        (f"fitness, start batch ({starts} candidates)", _time(lambda: fitness.evaluate(start_batch), repeat), 1),
        (f"fitness, one generation ({population} candidates)", _time(lambda: fitness.evaluate(population_batch), repeat), generations),
        ("cma ask + tell, one generation", _time(generation, repeat), generations),
        ("cma optimiser created", _time(make_es, repeat), runs),
        ("collision-free start points", _time(lambda: _free_starts(problem, n, active, rng, box), repeat), 1),
        ("certificate", _time(lambda: certify(problem, result.trajectory), repeat), runs),
        ("metrics of the motion", _time(lambda: measure_motion(problem, result.trajectory, dt=_MEASURE_DT), repeat), 1),
    ]
    # The plan measured whole (its first run above warmed the caches).
    plan_s = _time(lambda: plan(problem, intermediate_points=n, optimizer="cmaes", seed=0), min(repeat, 5))
    return {
        "plan_s": plan_s,
        "sum_s": float(sum(t * calls for _, t, calls in parts)),
        "generations": generations,
        "parts": [{"name": name, "call_s": t, "calls": calls} for name, t, calls in parts],
    }


SETTINGS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("defaults", {}),
    ("function_tolerance=3e-3", {"function_tolerance": 3e-3}),
    ("function_tolerance=1e-2", {"function_tolerance": 1e-2}),
    ("stall_generations=6, function_tolerance=3e-3", {"stall_generations": 6, "function_tolerance": 3e-3}),
    ("population_size=14", {"population_size": 14}),
    ("restarts=1", {"restarts": 1}),
)
"""CMA-ES settings :func:`run_settings_benchmark` compares with the defaults."""


def run_settings_benchmark(out: str | Path = "benchmark-settings.json", quick: bool = False, echo: bool = True) -> dict[str, Any]:
    """Plan time against plan quality for the CMA-ES settings in :data:`SETTINGS`, side by side.

    Scene sets: ipoa6 with one sphere and one intermediate point and with two and two (12
    scenes x seeds 0-1, as in :func:`run_benchmark`), and the UR5 and Panda peer scenes
    (:func:`ipoa.peers.peer_scenes`, 20 each, seed 0, ``"auto"``); quick: 4 of each. For
    each setting and set: median plan time and its ratio to the defaults' (one timed pass:
    runs differ by 10 % or so), median evaluations per plan (deterministic), success rate,
    the mean fitness of the certified plans, and the fitness ratio: the mean over the plans
    certified with both this setting and the defaults, divided by the defaults' mean over
    the same plans. Writes the numbers to ``out`` (JSON) and prints the table.
    """
    from .experiments.ip_count import random_on_path_problem
    from .peers import peer_scenes

    assert SETTINGS[0] == ("defaults", {}), "the first setting is the reference"
    n = 4 if quick else 12
    n_peers = 4 if quick else 20
    sets = [
        ("ipoa6, 1 sphere, 1 IP", [random_on_path_problem(i, 1) for i in range(n)], 1, (0, 1)),
        ("ipoa6, 2 spheres, 2 IPs", [random_on_path_problem(i, 2) for i in range(n)], 2, (0, 1)),
        ("ur5 peer scenes, auto", peer_scenes("ur5", n_peers), "auto", (0,)),
        ("panda peer scenes, auto", peer_scenes("panda", n_peers), "auto", (0,)),
    ]
    results: dict[str, Any] = {"sets": {}}
    lines = [f"CMA-ES settings: plan time against quality ({'quick' if quick else 'full'}), one process", ""]
    header = f"  {'setting':<46} {'median ms':>10} {'x time':>7} {'evals/plan':>11} {'success':>8} {'mean fitness':>13} {'x fitness':>10}"
    for label, problems, ips, seeds in sets:
        lines += [label, header]
        rows: dict[str, Any] = {}
        reference: list[Any] = []
        for name, options in SETTINGS:
            plans = [plan(problem, intermediate_points=ips, seed=seed, options=options) for problem in problems for seed in seeds]
            reference = reference or plans
            both = [(p.metrics.fitness, r.metrics.fitness) for p, r in zip(plans, reference) if p.success and r.success]
            row = {
                "median_s": float(np.median([p.metrics.plan_time_s for p in plans])),
                "median_evaluations": float(np.median([p.metrics.evaluations for p in plans])),
                "success_rate": float(np.mean([p.success for p in plans])),
                "mean_fitness": float(np.mean([p.metrics.fitness for p in plans if p.success])) if any(p.success for p in plans) else None,
                "fitness_ratio": float(np.mean([a for a, _ in both]) / np.mean([b for _, b in both])) if both else None,
            }
            row["time_ratio"] = row["median_s"] / (rows["defaults"]["median_s"] if rows else row["median_s"])
            rows[name] = row
            fitness = "-" if row["mean_fitness"] is None else f"{row['mean_fitness']:.4f}"
            ratio = "-" if row["fitness_ratio"] is None else f"{row['fitness_ratio']:.3f}"
            lines.append(
                f"  {name:<46} {row['median_s'] * 1000:>10.1f} {row['time_ratio']:>7.2f} {row['median_evaluations']:>11.0f} "
                f"{row['success_rate'] * 100:>7.0f}% {fitness:>13} {ratio:>10}"
            )
        results["sets"][label] = rows
        lines.append("")
    Path(out).write_text(json.dumps(results, indent=2))
    lines.append(f"wrote {out}")
    if echo:
        print("\n".join(lines))
    return results


# --------------------------------------------------------------------------------------
# MotionBenchMaker scenes, with and without the exact level
# --------------------------------------------------------------------------------------


_MESH_NEAR = 0.005  # [m] samples with a capsule this close to something get the dense mesh check


def _mesh_clear(problem: Problem, trajectory: Any, dt: float = 0.002) -> float:
    """Smallest distance of the URDF's meshes (Coal on the BVH meshes, as ``ipoa verify``)
    to the obstacles and the floor over the motion sampled every ``dt`` [s], at the samples
    where some capsule is within ``_MESH_NEAR`` of something (elsewhere the capsules, which
    enclose the meshes, keep them clear by that much); +inf when there is none."""
    from .verify import compute_mesh_clearance

    _, q = trajectory.sample(dt)
    capsule = problem.clearance_model.compute(problem.arm.compute_body_points(q)[0])
    near = capsule.min(axis=1) < _MESH_NEAR if capsule.shape[-1] else np.zeros(len(q), dtype=bool)
    return compute_mesh_clearance(problem, q[near]) if near.any() else float("inf")


def run_mbm_benchmark(folder: str | Path, out: str | Path = "benchmark-mbm.json", per_family: int | None = None, echo: bool = True) -> dict[str, Any]:
    """Plan every MotionBenchMaker scene of ``folder`` (``<family>_panda-NN.json``) with its
    own settings, twice side by side: with the exact level (the default) and with the
    capsules alone (``Problem(exact=False)``); per family, how many were accepted and
    solved, median and p95 plan time (of the accepted scenes), how many (configuration,
    pair) elements went to the exact level and what they cost; every success is checked
    densely on the meshes (:func:`_mesh_clear`, not timed with the plan).

    Args:
        folder: The scenes (e.g. the shared ``mbm-panda`` conversion).
        out: JSON file for every number.
        per_family: Only the first this many scenes of each family (None: all).
        echo: Print the table.
    """
    import dataclasses

    from .planner import plan as plan_problem
    from .scene import load_scene

    files = sorted(Path(folder).glob("*_panda-*.json"))
    if not files:
        raise IpoaError(f"no MotionBenchMaker scenes (<family>_panda-NN.json) in {folder}")
    families: dict[str, list[Path]] = {}
    for path in files:
        families.setdefault(path.stem.rsplit("_panda-", 1)[0], []).append(path)
    rows: list[dict[str, Any]] = []
    for family, paths in families.items():
        for path in paths[:per_family]:
            scene = load_scene(path)
            for exact in (True, False):
                row: dict[str, Any] = {"family": family, "scene": path.stem, "exact": exact}
                try:
                    problem = scene.to_problem() if exact else dataclasses.replace(scene.to_problem(), exact=False)
                except IpoaError as err:  # the goal or start collides (on what this variant checks)
                    row.update(accepted=False, success=False, message=str(err))
                    rows.append(row)
                    continue
                model = problem.exact_model
                elements, seconds = (model.elements, model.seconds) if model is not None else (0, 0.0)
                result = plan_problem(
                    problem, intermediate_points=scene.intermediate_points, optimizer=scene.optimizer, seed=scene.seed,
                    options=scene.options, time_limit=scene.time_limit, search_widening=scene.search_widening,
                )
                row.update(
                    accepted=True, success=bool(result.success), time_s=result.metrics.plan_time_s, message=result.message,
                    bound_m=result.certificate.min_clearance_lower_bound,
                    exact_elements=(model.elements - elements) if model is not None else 0,
                    exact_s=(model.seconds - seconds) if model is not None else 0.0,
                )
                if result.success:
                    row["mesh_clearance_m"] = _mesh_clear(problem, result.trajectory)
                rows.append(row)
    summary: dict[str, Any] = {}
    lines = [
        f"MotionBenchMaker scenes in {folder}: with the exact level / capsules alone ({platform.processor() or platform.machine()}, one process)",
        "",
        f"{'family':<18} {'level':<8} {'scenes':>6} {'accepted':>8} {'solved':>6} {'median s':>8} {'p95 s':>6} {'exact elements':>14} {'exact s':>8} {'share':>6} {'meshes clear':>12}",
    ]
    for family in list(families) + ["all"]:
        for exact in (True, False):
            chosen = [r for r in rows if r["exact"] == exact and (family == "all" or r["family"] == family)]
            accepted = [r for r in chosen if r["accepted"]]
            times = [r["time_s"] for r in accepted]
            successes = [r for r in accepted if r["success"]]
            entry = {
                "scenes": len(chosen), "accepted": len(accepted), "solved": len(successes),
                "median_s": float(np.median(times)) if times else None, "p95_s": float(np.percentile(times, 95)) if times else None,
                "exact_elements": int(sum(r["exact_elements"] for r in accepted)), "exact_s": float(sum(r["exact_s"] for r in accepted)),
                "plan_s": float(sum(times)),
                "meshes_clear": sum(r["mesh_clearance_m"] >= 0 for r in successes),
            }
            summary.setdefault(family, {})["exact" if exact else "capsules"] = entry
            share = entry["exact_s"] / entry["plan_s"] if entry["plan_s"] else 0.0
            median = f"{entry['median_s']:.2f}" if times else "-"
            p95 = f"{entry['p95_s']:.2f}" if times else "-"
            lines.append(
                f"{family:<18} {'exact' if exact else 'capsules':<8} {entry['scenes']:>6} {entry['accepted']:>8} {entry['solved']:>6} {median:>8} {p95:>6} "
                f"{entry['exact_elements']:>14} {entry['exact_s']:>8.2f} {share * 100:>5.0f}% {entry['meshes_clear']:>5}/{len(successes):<6}"
            )
    # Side by side on the scenes both variants accept: the time the exact level adds.
    by_scene: dict[str, dict[bool, dict[str, Any]]] = {}
    for r in rows:
        by_scene.setdefault(r["scene"], {})[r["exact"]] = r
    both = np.array([[v[True]["time_s"], v[False]["time_s"]] for v in by_scene.values() if v[True]["accepted"] and v[False]["accepted"]]).reshape(-1, 2)
    paired = {
        "scenes": len(both),
        "median_s": [float(x) for x in np.median(both, axis=0)] if len(both) else None,
        "median_ratio": float(np.median(both[:, 0] / both[:, 1])) if len(both) else None,
    }
    if len(both):
        lines.append(f"on the {len(both)} scenes both accept: median {paired['median_s'][0]:.2f} s with the exact level, "
                    f"{paired['median_s'][1]:.2f} s with the capsules alone (median ratio {paired['median_ratio']:.2f})")
    results = {
        "machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
                    "python": platform.python_version()},
        "summary": summary, "paired": paired, "scenes": rows,
    }
    Path(out).write_text(json.dumps(results, indent=2))
    lines.append(f"wrote {out}")
    if echo:
        print("\n".join(lines))
    return results
