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
plan goes (:func:`time_budget`): each part timed on its own, side by side. Then the numpy
and the compiled fitness (:mod:`ipoa.kernels.compiled`) side by side (:func:`compare_backends`):
a generation's time and microseconds per configuration, and the plan medians with each; a
full run also times the kernels' first compile and their load from numba's cache, in fresh
processes (:func:`measure_compile_time`).

:func:`run_settings_benchmark` (``ipoa bench --settings``) sets plan time against plan
quality for other CMA-ES settings (:data:`SETTINGS`); :func:`run_cmaes_backends_benchmark`
(``ipoa bench --cmaes-backends``) the ``cma`` back-end against ipoa's own CMA-ES.
"""

from __future__ import annotations

import dataclasses
import json
import os
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .collision.reference import compute_mesh_clearance
from .errors import IpoaError
from .io.scene import load_scene
from .model.obstacles import Floor, Sphere
from .planning.fitness import Fitness
from .planning.planner import plan, plan_with
from .planning.problem import Problem
from .robots.loading import load_arm
from .validation import check_integer

__all__ = [
    "SETTINGS",
    "CMAES_BACKENDS",
    "Case",
    "benchmark_cases",
    "compare_backends",
    "format_backends",
    "generation_overhead",
    "measure_compile_time",
    "measure_startup",
    "run_benchmark",
    "run_cmaes_backends_benchmark",
    "run_settings_benchmark",
    "time_budget",
    "scene_data",
    "write_scenes",
    "run_mbm_benchmark",
]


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
        try:  # chosen on the capsules, so the set stays what it was before the exact level
            Problem(arm, start, goal, obstacles, 0.0, floor=Floor(-0.005), exact=False)
        except IpoaError:
            continue
        return Problem(arm, start, goal, obstacles, 0.0, floor=Floor(-0.005))


def _shelf_problem(seed: int, n_boxes: int = 12) -> Problem:
    """The UR5 on a floor beside a shelf (three boards, two side walls), with scattered
    blocks and one box across the direct move: ``n_boxes`` boxes in all (1: only the one
    across the move). The same start and goal for every ``n_boxes``.
    """
    from .model.obstacles import Box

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
        try:  # chosen on the capsules, so the set stays what it was before the exact level
            Problem(arm, start, goal, boxes + [across], 0.0, floor=Floor(-0.005), exact=False)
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


def scene_data(problem: Problem, intermediate_points: int | str, optimizer: str = "cmaes", seed: int = 0) -> dict[str, Any]:
    """``problem`` as a scene object (format 1), for a built-in arm and the default fitness
    weights (as every benchmark scene has).

    Raises:
        InvalidInputError: The arm is not a built-in one.
    """
    from .errors import InvalidInputError
    from .robots.builtin import builtin_robot_names

    if problem.arm.source not in builtin_robot_names():
        raise InvalidInputError("problem.arm", problem.arm.name, "a scene file can name only a built-in arm here")
    data: dict[str, Any] = {
        "format": 1,
        "robot": problem.arm.source,
        "start": problem.start.tolist(),
        "goal": problem.goal.tolist(),
        "obstacles": [o.to_data() for o in problem.obstacles],
        "rod_radius": float(problem.rod_radius),
        "intermediate_points": intermediate_points,
        "optimizer": optimizer,
        "seed": int(seed),
    }
    if problem.floor is not None:
        data["floor"] = {"z": float(problem.floor.height)}
    return data


def write_scenes(out_dir: str | Path, quick: bool = False) -> list[Path]:
    """Write the scenes :func:`run_benchmark` plans (its cases, both optimisers, its seeds) as
    scene files ``<case>-<index>-<optimizer>-s<seed>.json`` in ``out_dir`` (created), for
    ``ipoa batch``; returns the paths.
    """
    from .errors import InvalidInputError

    out = Path(out_dir)
    try:
        out.mkdir(exist_ok=True)
    except OSError as err:
        raise InvalidInputError("out_dir", str(out), f"cannot create the folder: {err.strerror or err}") from None
    seeds = (0,) if quick else (0, 1)
    paths = []
    for case in benchmark_cases(4 if quick else 12):
        for i, problem in enumerate(case.problems):
            for optimizer in ("cmaes", "ga"):
                for seed in seeds:
                    path = out / f"{case.name}-{i:02d}-{optimizer}-s{seed}.json"
                    path.write_text(json.dumps(scene_data(problem, case.intermediate_points, optimizer, seed), indent=1) + "\n")
                    paths.append(path)
    return paths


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
        "machine": {
            "platform": platform.platform(),
            "processor": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
        },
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
                "plans": len(times),
                "success_rate": float(np.mean(successes)),
                "median_s": float(np.median(times)),
                "p90_s": float(np.percentile(times, 90)),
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
        fast = _time(lambda fitness=fitness, X=X: fitness.evaluate(X), 20)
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
    lines += [
        "",
        f"where a median plan's time goes ({cases[0].name}, CMA-ES, seed 0; each part timed on its own)",
        f"{'part':<44} {'ms per call':>12} {'calls':>6} {'ms per plan':>12}",
    ]
    for part in budget["parts"]:
        lines.append(f"{part['name']:<44} {part['call_s'] * 1000:>12.3f} {part['calls']:>6} {part['call_s'] * part['calls'] * 1000:>12.1f}")
    lines += [
        f"{'rest (set-up, glue, timing noise)':<44} {'':>12} {'':>6} {(budget['plan_s'] - budget['sum_s']) * 1000:>12.1f}",
        f"{'the plan, measured whole':<44} {'':>12} {'':>6} {budget['plan_s'] * 1000:>12.1f}",
        "",
        "paper (MATLAB GA, i5-4590 3.3 GHz): ~300 s per plan",
    ]
    # The compiled kernels against the numpy path (and, full run only, their compile time).
    results["backends"] = compare_backends(cases if not quick else [cases[0], cases[3]], seeds)
    lines += format_backends(results["backends"])
    if not quick and results["backends"]["numba"]:
        results["backends"]["compile"] = compile_times = measure_compile_time()
        lines.append(
            f"kernels, fresh processes: import numba {compile_times['numba_import_s']:.2f} s, then first compile {compile_times['compile_s']:.1f} s, "
            f"or load from numba's cache {compile_times['cached_load_s']:.2f} s"
        )
    # What a command-line user waits for: whole processes.
    results["startup"] = startup = measure_startup(3 if quick else 7)
    r = startup["ratios"]
    lines += [
        "",
        "start-up, whole processes (medians): "
        f"import pinocchio, coal {startup['pin_coal_import_s']:.2f} s; import ipoa {startup['ipoa_import_s']:.2f} s ({r['ipoa_import_s']:.2f}x); "
        f"ipoa plan, paper scene {startup['plan_s']:.2f} s ({r['plan_s']:.2f}x; "
        f"numpy {r['plan_numpy_s']:.2f}x, compiled {r['plan_compiled_s']:.2f}x), "
        f"demo scene (GA) {startup['plan_demo_s']:.2f} s ({r['plan_demo_s']:.2f}x), "
        f"UR5 scene {startup['plan_ur5_s']:.2f} s ({r['plan_ur5_s']:.2f}x; numpy {r['plan_ur5_numpy_s']:.2f}x)",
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
        "batched_s": batched.metrics.plan_time_s,
        "reference_s": elapsed,
        "batched_fitness": batched.metrics.fitness,
        "reference_fitness": reference.metrics.fitness,
        "relative_difference": abs(reference.metrics.fitness - batched.metrics.fitness) / abs(batched.metrics.fitness),
        "batched_success": batched.success,
        "reference_success": reference.success,
        "same_intermediate_points": bool(np.allclose(reference.intermediate_points, batched.intermediate_points, atol=1e-9)),
    }


def time_budget(problem: Problem, n: int, repeat: int = 20) -> dict[str, Any]:
    """Where the time of one CMA-ES plan (seed 0, ``n`` intermediate points) goes.

    The plan runs once, for its counts (the size of its start batch, generations,
    refinement rounds); then each part is timed on its own, ``repeat`` times: the best of a
    start batch (of the planner's kinds: the straight line, collision-free points, uniform
    ones in the search box; screened by the fitness's lower bounds, as the planner does)
    and the fitness of a population of the default size (candidates drawn around the
    straight line, not the plan's own), the CMA-ES ask/tell for one generation (on a
    trivial objective of the same dimension: its cost does not depend on ours), creating
    the optimiser, drawing the collision-free start points, creating the fitness, making
    the trajectory through the optimum, the certificate, the paper's fitness of the plan
    (a fitness without the between-sample estimates, created and evaluated at the plan's
    points) and the metrics of the plan's motion (timed, but counted 0 times: the plan
    leaves them to their first read). Their sum, weighted by the counts,
    against the whole plan's time shows what the rest costs (set-up, Python glue, and the
    timing noise of both). A refinement round (rare) counts as one more optimiser, fitness,
    trajectory and certificate and its generations as ordinary ones; its denser collision
    checks, its one-candidate start and a second, finer certificate (when the first falls
    short by less than its tolerance) are left in the rest.

    Returns:
        ``{"plan_s", "sum_s", "generations", "parts": [{"name", "call_s", "calls"}, ...]}``
        (times in seconds).
    """
    from .optimizers.base import best_of
    from .optimizers.lean_cmaes import LeanStrategy, default_population_size
    from .planning.certificate import certify
    from .planning.metrics import PLAN_MEASURE_DT, measure_motion
    from .planning.planner import free_starts, search_box
    from .planning.trajectory import Trajectory

    check_integer(n, "n (intermediate points to optimise)", minimum=1)
    result = plan(problem, intermediate_points=n, optimizer="cmaes", seed=0)
    runs = 1 + result.refinements  # every run's history starts with its start points
    generations = result.metrics.generations - runs
    dimension = n * int(problem.arm.active_joints.sum())
    population = default_population_size(dimension)
    starts = int(result.history.evaluations[0])  # the first run's start batch
    fitness = Fitness(problem, n)
    rng = np.random.default_rng(0)
    line = problem.straight_line_points(n)
    population_batch = line + rng.normal(0.0, 0.3, (population, n, problem.dof))
    active, box = problem.arm.active_joints, search_box(problem)
    # Start points of the planner's kinds: the straight line, collision-free ones, uniform in the box.
    start_batch = np.repeat(line[None], starts, axis=0)
    free = free_starts(problem, n, active, rng, box).reshape(-1, n, int(active.sum()))[: starts - 1]
    start_batch[1 : 1 + len(free), :, active] = free
    uniform = rng.uniform(*box, (starts - 1 - len(free), n, problem.dof))
    start_batch[1 + len(free) :, :, active] = uniform[..., active]

    def make_es() -> Any:
        return LeanStrategy(np.full(dimension, 0.5), 0.2, None, rng)

    es = make_es()
    waypoints = result.trajectory.waypoints

    def paper_fitness() -> float:
        return float(Fitness(problem, n, between_samples=False).evaluate(result.intermediate_points).total[0])

    def generation() -> None:
        Y = es.ask()
        es.tell((Y**2).sum(axis=1))

    # The start batch's best, as the planner finds it: screened by lower bounds where the fitness has them.
    shape = (-1, n + 2, problem.dof)
    flat = fitness.compute_waypoints(start_batch).reshape(starts, -1)

    def best_start() -> Any:
        if not fitness.is_screening:
            return fitness.evaluate_waypoints(flat.reshape(shape))
        return best_of(
            lambda X: fitness.evaluate_waypoints(X.reshape(shape)).total,
            lambda X: fitness.compute_lower_bounds(X.reshape(shape)),
            flat,
        )

    parts = [
        (f"fitness, start batch ({starts} candidates, screened)", _time(best_start, repeat), 1),
        (f"fitness, one generation ({population} candidates)", _time(lambda: fitness.evaluate(population_batch), repeat), generations),
        ("CMA-ES ask + tell, one generation", _time(generation, repeat), generations),
        ("CMA-ES optimiser created", _time(make_es, repeat), runs),
        ("collision-free start points", _time(lambda: free_starts(problem, n, active, rng, box), repeat), 1),
        ("fitness created", _time(lambda: Fitness(problem, n), repeat), runs),
        ("trajectory through the optimum", _time(lambda: Trajectory.from_waypoints(waypoints, problem.arm.limits, problem.style), repeat), runs),
        ("certificate", _time(lambda: certify(problem, result.trajectory), repeat), runs),
        ("paper fitness of the plan (created, one candidate)", _time(paper_fitness, repeat), 1),
        # Not in the plan's time: a plan measures its motion when its metrics are first read.
        (
            "metrics of the motion (on their first read, after the plan)",
            _time(lambda: measure_motion(problem, result.trajectory, dt=PLAN_MEASURE_DT), repeat),
            0,
        ),
    ]
    # The plan measured whole (its first run above warmed the caches).
    plan_s = _time(lambda: plan(problem, intermediate_points=n, optimizer="cmaes", seed=0), min(repeat, 5))
    return {
        "plan_s": plan_s,
        "sum_s": float(sum(t * calls for _, t, calls in parts)),
        "generations": generations,
        "parts": [{"name": name, "call_s": t, "calls": calls} for name, t, calls in parts],
    }


def compare_backends(cases: list[Case], seeds: tuple[int, ...] = (0,), repeat: int = 30) -> dict[str, Any]:
    """The numpy and the compiled fitness side by side, in this process.

    First one generation of CMA-ES's default population (candidates drawn around the
    straight line, as in :func:`time_budget`) on the first scene of the paper-arm case with
    one sphere and of the UR5 case with two: each path timed ``repeat`` times, alternately
    (so both see the same load), medians kept; then every case planned with each path
    (``IPOA_FITNESS_BACKEND``), scene by scene and seed by seed. The compiled path's first
    call (a compile, or a load from numba's cache) is made before timing and reported.

    Returns:
        ``{"first_call_s", "generations": {label: {...}}, "plans": {case: {...}}}``
        (times in seconds; ``configurations``: collision samples of the generation).
    """
    from .kernels import compiled
    from .optimizers.lean_cmaes import default_population_size

    results: dict[str, Any] = {"numba": compiled.HAVE_NUMBA, "generations": {}, "plans": {}}
    if not compiled.HAVE_NUMBA:
        return results
    by_name = {case.name: case for case in cases}
    started = time.perf_counter()
    compiled.warm_up()
    results["first_call_s"] = time.perf_counter() - started
    for label, name in (("ipoa6, 1 sphere, 1 IP", "paper-1obs-1ip"), ("ur5, 2 spheres + floor, 1 IP", "ur5-2obs-auto")):
        if name not in by_name:
            continue
        problem, n = by_name[name].problems[0], 1
        dimension = n * int(problem.arm.active_joints.sum())
        population = default_population_size(dimension)
        X = problem.straight_line_points(n) + np.random.default_rng(0).normal(0.0, 0.3, (population, n, problem.dof))
        fitness = {backend: Fitness(problem, n, backend=backend) for backend in ("numpy", "compiled")}
        times: dict[str, list[float]] = {"numpy": [], "compiled": []}
        for evaluator in fitness.values():
            evaluator.evaluate(X)
        for _ in range(repeat):
            for backend, spent in times.items():
                t = time.perf_counter()
                fitness[backend].evaluate(X)
                spent.append(time.perf_counter() - t)
        configurations = population * len(fitness["numpy"].sample_configurations(X[:1])[0])
        row = {"population": population, "configurations": configurations}
        for backend, spent in times.items():
            row[f"{backend}_s"] = float(np.median(spent))
            row[f"{backend}_us_per_configuration"] = row[f"{backend}_s"] / configurations * 1e6
        row["ratio"] = row["numpy_s"] / row["compiled_s"]
        results["generations"][label] = row
    previous = os.environ.get("IPOA_FITNESS_BACKEND")
    try:
        for case in cases:
            plans: dict[str, list[Any]] = {"numpy": [], "compiled": []}
            for problem in case.problems:
                for seed in seeds:
                    for backend, made in plans.items():
                        os.environ["IPOA_FITNESS_BACKEND"] = backend
                        made.append(plan(problem, intermediate_points=case.intermediate_points, seed=seed))
            row = {}
            for backend, made in plans.items():
                times_s = [p.metrics.plan_time_s for p in made]
                row[backend] = {
                    "median_s": float(np.median(times_s)),
                    "p90_s": float(np.percentile(times_s, 90)),
                    "success_rate": float(np.mean([p.success for p in made])),
                }
            row["ratio"] = row["numpy"]["median_s"] / row["compiled"]["median_s"]
            row["largest_fitness_difference"] = float(
                max(abs(a.metrics.fitness - b.metrics.fitness) / abs(a.metrics.fitness) for a, b in zip(plans["numpy"], plans["compiled"]))
            )
            results["plans"][case.name] = row
    finally:
        if previous is None:
            os.environ.pop("IPOA_FITNESS_BACKEND", None)
        else:
            os.environ["IPOA_FITNESS_BACKEND"] = previous
    return results


def format_backends(results: dict[str, Any]) -> list[str]:
    """The printout of :func:`compare_backends`."""
    if not results["numba"]:
        return ["", "compiled kernels: numba is not installed (numpy path only)"]
    lines = [
        "",
        f"one generation, numpy and compiled fitness side by side (compiled first call {results['first_call_s']:.2f} s: compile or cache load)",
        f"{'scene':<30} {'pop':>4} {'configs':>8} {'numpy ms':>9} {'compiled ms':>12} {'numpy us/cfg':>13} {'compiled us/cfg':>16} {'speed-up':>9}",
    ]
    for label, row in results["generations"].items():
        lines.append(
            f"{label:<30} {row['population']:>4} {row['configurations']:>8} {row['numpy_s'] * 1000:>9.3f} {row['compiled_s'] * 1000:>12.3f} "
            f"{row['numpy_us_per_configuration']:>13.2f} {row['compiled_us_per_configuration']:>16.3f} {row['ratio']:>8.1f}x"
        )
    lines += [
        "",
        "plans (CMA-ES), numpy and compiled fitness, interleaved",
        f"{'case':<16} {'numpy median ms':>16} {'p90':>8} {'compiled median ms':>19} {'p90':>8} {'speed-up':>9} "
        f"{'success n/c':>12} {'max fitness diff':>17}",
    ]
    for name, row in results["plans"].items():
        a, b = row["numpy"], row["compiled"]
        lines.append(
            f"{name:<16} {a['median_s'] * 1000:>16.1f} {a['p90_s'] * 1000:>8.1f} {b['median_s'] * 1000:>19.1f} {b['p90_s'] * 1000:>8.1f} "
            f"{row['ratio']:>8.2f}x {a['success_rate'] * 100:>5.0f}/{b['success_rate'] * 100:<5.0f}% {row['largest_fitness_difference']:>17.1e}"
        )
    return lines


def measure_compile_time() -> dict[str, float]:
    """The kernels' first compile and their load from numba's cache, each in a fresh
    process with a new, empty cache folder (``NUMBA_CACHE_DIR``) [s].

    Returns:
        ``{"numba_import_s", "compile_s", "cached_load_s"}``: importing numba (after ipoa,
        whose import is not counted), then importing the kernels' module and making their
        first call, in the first process (a compile) and in the second (a cache load).
    """
    import subprocess
    import sys
    import tempfile

    code = (
        "import time, ipoa; t0 = time.perf_counter(); import numba; t1 = time.perf_counter()\n"
        "from ipoa.kernels.compiled import warm_up; warm_up(); print(t1 - t0, time.perf_counter() - t1)"
    )
    out: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for key in ("compile_s", "cached_load_s"):
            run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
            numba_s, kernels_s = (float(x) for x in run.stdout.split()[-2:])
            out[key] = kernels_s
            out.setdefault("numba_import_s", numba_s)
    return out


def measure_startup(repeat: int = 7) -> dict[str, Any]:
    """What a command-line user waits for, each a whole process, timed side by side
    (interleaved rounds after one untimed round, medians) [s]: importing Pinocchio and Coal
    (the reference), importing ipoa, and ``ipoa plan`` (its imports, numba and the kernels'
    load from its cache where the problem takes them, the plan and the result file) on the
    paper's one-obstacle scene (the first ``paper-1obs-1ip`` benchmark scene, CMA-ES, seed 0,
    as ``ipoa bench --write-scenes`` writes it) with the default back-end, with
    ``IPOA_FITNESS_BACKEND=numpy`` and with ``compiled``, on the demo scene (the same case
    with the GA), and on the first UR5 benchmark scene (``ur5-2obs-auto``) with the default
    back-end and with numpy.

    Returns:
        ``{"pin_coal_import_s", "ipoa_import_s", "plan_s", "plan_numpy_s",
        "plan_compiled_s", "plan_demo_s", "plan_ur5_s", "plan_ur5_numpy_s", "ratios",
        "repeat"}``, the ratios to the Pinocchio + Coal import.
    """
    import subprocess
    import sys
    import tempfile

    from .demo import demo_scene_path

    cases = {case.name: case for case in benchmark_cases(1)}
    with tempfile.TemporaryDirectory() as folder:
        scenes = {}
        for name in ("paper-1obs-1ip", "ur5-2obs-auto"):
            case = cases[name]
            scenes[name] = Path(folder) / f"{name}-00-cmaes-s0.json"
            scenes[name].write_text(json.dumps(scene_data(case.problems[0], case.intermediate_points)))
        result = str(Path(folder) / "result.json")

        def plan_command(scene: Path | str) -> list[str]:
            return [sys.executable, "-m", "ipoa", "plan", str(scene), "-o", result]

        commands = {
            "pin_coal_import_s": ([sys.executable, "-c", "import pinocchio, coal"], {}),
            "ipoa_import_s": ([sys.executable, "-c", "import ipoa"], {}),
            "plan_s": (plan_command(scenes["paper-1obs-1ip"]), {}),
            "plan_numpy_s": (plan_command(scenes["paper-1obs-1ip"]), {"IPOA_FITNESS_BACKEND": "numpy"}),
            "plan_compiled_s": (plan_command(scenes["paper-1obs-1ip"]), {"IPOA_FITNESS_BACKEND": "compiled"}),
            "plan_demo_s": (plan_command(demo_scene_path()), {}),
            "plan_ur5_s": (plan_command(scenes["ur5-2obs-auto"]), {}),
            "plan_ur5_numpy_s": (plan_command(scenes["ur5-2obs-auto"]), {"IPOA_FITNESS_BACKEND": "numpy"}),
        }
        environment = {key: value for key, value in os.environ.items() if key != "IPOA_FITNESS_BACKEND"}
        for command, extra in commands.values():  # a first run: the kernels compiled (or loaded), bytecode written
            subprocess.run(command, check=True, capture_output=True, env={**environment, **extra})
        times: dict[str, list[float]] = {key: [] for key in commands}
        for _ in range(repeat):
            for key, (command, extra) in commands.items():
                started = time.perf_counter()
                subprocess.run(command, check=True, capture_output=True, env={**environment, **extra})
                times[key].append(time.perf_counter() - started)
    out: dict[str, Any] = {key: float(np.median(values)) for key, values in times.items()}
    out["ratios"] = {key: out[key] / out["pin_coal_import_s"] for key in commands if key != "pin_coal_import_s"}
    out["repeat"] = repeat
    return out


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


CMAES_BACKENDS = ("pycma", "cmaes")
"""The CMA-ES back-ends :func:`run_cmaes_backends_benchmark` compares: ``cma``'s, then ipoa's own."""


def generation_overhead(dimension: int, population_size: int | None = None, repeat: int = 200) -> dict[str, float]:
    """The optimiser's own time for one generation, without the fitness, side by side:
    ``cma``'s ask + tell against :class:`~ipoa.optimizers.lean_cmaes.LeanStrategy`'s, on a
    trivial objective (the sum of squares) of ``dimension`` variables, and the time to
    create each optimiser.

    Returns:
        ``{"population", "cma_generation_s", "lean_generation_s", "cma_create_s",
        "lean_create_s"}`` (times in seconds per call).
    """
    from .optimizers.cmaes import PycmaStrategy
    from .optimizers.lean_cmaes import LeanStrategy, strategy_parameters

    rng = np.random.default_rng(0)
    y0 = np.full(dimension, 0.5)
    cma_es = PycmaStrategy(y0, 0.2, population_size, rng)
    lean_es = LeanStrategy(y0, 0.2, population_size, rng)

    def generation(es: Any) -> Callable[[], None]:
        def run() -> None:
            Y = es.ask()
            es.tell((Y**2).sum(axis=1))

        return run

    cma_s, lean_s, cma_create, lean_create = [], [], [], []
    for _ in range(5):  # interleaved rounds, so that both see the same machine load
        cma_s.append(_time(generation(cma_es), max(1, repeat // 5)))
        lean_s.append(_time(generation(lean_es), max(1, repeat // 5)))
        cma_create.append(_time(lambda: PycmaStrategy(y0, 0.2, population_size, rng), max(1, repeat // 50)))
        lean_create.append(_time(lambda: LeanStrategy(y0, 0.2, population_size, rng), max(1, repeat // 50)))
    return {
        "population": strategy_parameters(dimension, population_size).population_size,
        "cma_generation_s": float(np.median(cma_s)),
        "lean_generation_s": float(np.median(lean_s)),
        "cma_create_s": float(np.median(cma_create)),
        "lean_create_s": float(np.median(lean_create)),
    }


def run_cmaes_backends_benchmark(
    out: str | Path = "benchmark-cmaes-backends.json", quick: bool = False, echo: bool = True, seeds: int | None = None
) -> dict[str, Any]:
    """The two CMA-ES back-ends (:data:`CMAES_BACKENDS`) side by side on the benchmark cases.

    Every scene and seed is planned with one back-end right after the other, so both see
    the same machine load (12 scenes x seeds 0-1 per case; quick: 4 scenes, seed 0; ``seeds``:
    that many seeds from 0 instead, for fitness ratios that a few plans ending in other local
    optima do not sway: 2 seeds are too few to tell 1 % from 2 % on the UR5 scenes). Per
    case and back-end: success rate, median and p90 plan time, median fitness (over every
    plan); then ipoa's own over ``cma``'s: the ratio of the median times, and the fitness
    ratio, the mean over the plans both certify divided by ``cma``'s mean over the same
    plans. Last, one generation's optimiser overhead (:func:`generation_overhead`) in the
    dimensions of one, two and three intermediate points of a six-joint arm. Writes the
    numbers to ``out`` (JSON) and prints the table.
    """
    cases = benchmark_cases(4 if quick else 12)
    if seeds is not None:
        check_integer(seeds, "seeds", minimum=1)
    seed_values = tuple(range(seeds)) if seeds is not None else (0,) if quick else (0, 1)
    reference, lean = CMAES_BACKENDS
    results: dict[str, Any] = {"backends": list(CMAES_BACKENDS), "seeds": list(seed_values), "cases": {}, "overhead": {}}
    lines = [
        f"CMA-ES back-ends side by side ({'quick' if quick else 'full'}, seeds 0-{seed_values[-1]}): {reference!r} (the cma package) "
        f"and {lean!r} (ipoa's own), one process",
        "",
        f"{'case':<16} {'back-end':<10} {'plans':>5} {'success':>8} {'median ms':>10} {'p90 ms':>8} {'median fitness':>15} "
        f"{'x time':>7} {'x fitness':>10}",
    ]
    for case in cases:
        plans: dict[str, list[Any]] = {name: [] for name in CMAES_BACKENDS}
        for problem in case.problems:
            for seed in seed_values:
                for name in CMAES_BACKENDS:
                    plans[name].append(plan(problem, intermediate_points=case.intermediate_points, optimizer=name, seed=seed))
        rows: dict[str, Any] = {}
        for name in CMAES_BACKENDS:
            times = [p.metrics.plan_time_s for p in plans[name]]
            rows[name] = {
                "plans": len(times),
                "success_rate": float(np.mean([p.success for p in plans[name]])),
                "median_s": float(np.median(times)),
                "p90_s": float(np.percentile(times, 90)),
                "median_fitness": float(np.median([p.metrics.fitness for p in plans[name]])),
            }
        both = [(a.metrics.fitness, b.metrics.fitness) for a, b in zip(plans[reference], plans[lean]) if a.success and b.success]
        rows[lean]["time_ratio"] = rows[lean]["median_s"] / rows[reference]["median_s"]
        rows[lean]["fitness_ratio"] = float(np.mean([b for _, b in both]) / np.mean([a for a, _ in both])) if both else None
        rows[lean]["plans_both_certified"] = len(both)
        results["cases"][case.name] = rows
        for name in CMAES_BACKENDS:
            row = rows[name]
            time_ratio = f"{row['time_ratio']:.2f}" if "time_ratio" in row else ""
            fitness_ratio = "" if name == reference else "-" if row["fitness_ratio"] is None else f"{row['fitness_ratio']:.4f}"
            lines.append(
                f"{case.name:<16} {name:<10} {row['plans']:>5} {row['success_rate'] * 100:>7.0f}% {row['median_s'] * 1000:>10.1f} "
                f"{row['p90_s'] * 1000:>8.1f} {row['median_fitness']:>15.4f} {time_ratio:>7} {fitness_ratio:>10}"
            )
    lines += [
        "",
        "one generation's optimiser overhead (objective: sum of squares), interleaved rounds, median",
        f"{'variables':>9} {'population':>10} {'cma ask+tell us':>16} {'lean us':>8} {'x':>6} {'cma create us':>14} {'lean create us':>15}",
    ]
    for dimension in (6, 12, 18):
        o = generation_overhead(dimension)
        results["overhead"][str(dimension)] = o
        lines.append(
            f"{dimension:>9} {o['population']:>10} {o['cma_generation_s'] * 1e6:>16.0f} {o['lean_generation_s'] * 1e6:>8.0f} "
            f"{o['lean_generation_s'] / o['cma_generation_s']:>6.3f} {o['cma_create_s'] * 1e6:>14.0f} {o['lean_create_s'] * 1e6:>15.0f}"
        )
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
    enclose the meshes, keep them clear by that much); +inf when there is none.
    """
    _, q = trajectory.sample(dt)
    capsule = problem.clearance_model.compute(problem.arm.compute_body_points(q)[0])
    near = capsule.min(axis=1) < _MESH_NEAR if capsule.shape[-1] else np.zeros(len(q), dtype=bool)
    return compute_mesh_clearance(problem.arm, problem.obstacles, problem.floor, problem.rod_radius, q[near]) if near.any() else float("inf")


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
                result = plan_with(problem, scene.settings)
                row.update(
                    accepted=True,
                    success=bool(result.success),
                    time_s=result.metrics.plan_time_s,
                    message=result.message,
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
        f"{'family':<18} {'level':<8} {'scenes':>6} {'accepted':>8} {'solved':>6} {'median s':>8} {'p95 s':>6} "
        f"{'exact elements':>14} {'exact s':>8} {'share':>6} {'meshes clear':>12}",
    ]
    for family in list(families) + ["all"]:
        for exact in (True, False):
            chosen = [r for r in rows if r["exact"] == exact and (family == "all" or r["family"] == family)]
            accepted = [r for r in chosen if r["accepted"]]
            times = [r["time_s"] for r in accepted]
            successes = [r for r in accepted if r["success"]]
            entry = {
                "scenes": len(chosen),
                "accepted": len(accepted),
                "solved": len(successes),
                "median_s": float(np.median(times)) if times else None,
                "p95_s": float(np.percentile(times, 95)) if times else None,
                "exact_elements": int(sum(r["exact_elements"] for r in accepted)),
                "exact_s": float(sum(r["exact_s"] for r in accepted)),
                "plan_s": float(sum(times)),
                "meshes_clear": sum(r["mesh_clearance_m"] >= 0 for r in successes),
            }
            summary.setdefault(family, {})["exact" if exact else "capsules"] = entry
            share = entry["exact_s"] / entry["plan_s"] if entry["plan_s"] else 0.0
            median = f"{entry['median_s']:.2f}" if times else "-"
            p95 = f"{entry['p95_s']:.2f}" if times else "-"
            lines.append(
                f"{family:<18} {'exact' if exact else 'capsules':<8} {entry['scenes']:>6} {entry['accepted']:>8} {entry['solved']:>6} "
                f"{median:>8} {p95:>6} "
                f"{entry['exact_elements']:>14} {entry['exact_s']:>8.2f} {share * 100:>5.0f}% {entry['meshes_clear']:>5}/{len(successes):<6}"
            )
    # Side by side on the scenes both variants accept: the time the exact level adds.
    by_scene: dict[str, dict[bool, dict[str, Any]]] = {}
    for r in rows:
        by_scene.setdefault(r["scene"], {})[r["exact"]] = r
    both = np.array([[v[True]["time_s"], v[False]["time_s"]] for v in by_scene.values() if v[True]["accepted"] and v[False]["accepted"]]).reshape(
        -1, 2
    )
    paired = {
        "scenes": len(both),
        "median_s": [float(x) for x in np.median(both, axis=0)] if len(both) else None,
        "median_ratio": float(np.median(both[:, 0] / both[:, 1])) if len(both) else None,
    }
    if len(both):
        lines.append(
            f"on the {len(both)} scenes both accept: median {paired['median_s'][0]:.2f} s with the exact level, "
            f"{paired['median_s'][1]:.2f} s with the capsules alone (median ratio {paired['median_ratio']:.2f})"
        )
    results = {
        "machine": {
            "platform": platform.platform(),
            "processor": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
        },
        "summary": summary,
        "paired": paired,
        "scenes": rows,
    }
    Path(out).write_text(json.dumps(results, indent=2))
    lines.append(f"wrote {out}")
    if echo:
        print("\n".join(lines))
    return results
