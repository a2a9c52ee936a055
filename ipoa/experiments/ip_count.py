"""Experiment 4 (paper: "Comparison experiment on the number of intermediate points").

Part A, the paper's Tables 2 and 3: one obstacle with 1 vs 2 IPs, two obstacles with 2 vs
1 IP. Part B goes beyond the paper's single examples: seeded random scenes with 1, 2 and 3
spheres placed on the direct move, each planned with 0-3 IPs by both optimisers, to test
the paper's conclusion that n obstacles are best served by n intermediate points.
"""

from __future__ import annotations

import math
import os
from collections import defaultdict
from typing import Any

import numpy as np

from ..model.obstacles import Sphere
from ..planning.planner import plan
from ..planning.problem import Problem
from ..robots.loading import load_arm
from .common import CONVERGED, OPTIMIZER_LABELS, OPTIMIZERS, ExperimentResult, Table, experiment_scene, fmt, plan_both, plan_record, run_table

__all__ = ["run", "random_on_path_problem", "RANDOM_SCENES", "QUICK_RANDOM_SCENES", "IP_COUNTS", "OBSTACLE_COUNTS"]

RANDOM_SCENES = 50
"""Random scenes per obstacle count in the full run."""
QUICK_RANDOM_SCENES = 4
"""... and in the quick run (CI)."""
IP_COUNTS = (0, 1, 2, 3)
OBSTACLE_COUNTS = (1, 2, 3)


def random_on_path_problem(seed: int, n_obstacles: int) -> Problem:
    """A seeded random scene for ipoa6 with ``n_obstacles`` spheres on the direct move.

    Start and goal are uniform in the joint limits, at least 0.5 m of end-effector travel
    apart. Obstacle ``k`` sits on a random point of a random rod at the configuration
    ``k + 1`` ``/ (n + 1)`` of the way along the direct move (jittered by +-5 %), moved by up to
    2 cm; radii 30-60 mm, rod radius 20-40 mm. Start and goal keep >= 20 mm clearance, the
    spheres do not overlap, and none comes within 20 mm (plus its radius and the rod radius)
    of joint 1's vertical axis. Rejection sampling, deterministic in ``seed``.
    """
    arm = load_arm("ipoa6")
    rng = np.random.default_rng([seed, n_obstacles, 20181])
    while True:
        start = rng.uniform(arm.lower, arm.upper)
        goal = rng.uniform(arm.lower, arm.upper)
        _, tips = arm.compute_body_points(start + np.linspace(0, 1, 50)[:, None] * (goal - start))
        if np.linalg.norm(np.diff(tips, axis=0), axis=1).sum() < 0.5:
            continue
        rod_radius = float(rng.uniform(0.02, 0.04))
        obstacles = []
        for k in range(n_obstacles):
            fraction = (k + 1) / (n_obstacles + 1) + rng.uniform(-0.05, 0.05)
            segments, _ = arm.compute_body_points(start + fraction * (goal - start))
            a, b = segments[rng.integers(2)]
            centre = a + rng.uniform(0.3, 1.0) * (b - a) + rng.uniform(-0.02, 0.02, 3)
            obstacles.append(Sphere(np.round(centre, 4), round(float(rng.uniform(0.03, 0.06)), 4), f"ball{k + 1}"))
        # A sphere on joint 1's (vertical) axis sits where the arm folds to turn: every move
        # around it is long or impossible, which says nothing about the number of IPs.
        if any(np.hypot(o.center[0], o.center[1]) < o.radius + rod_radius + 0.02 for o in obstacles):
            continue
        if any(np.linalg.norm(o1.center - o2.center) < o1.radius + o2.radius for i, o1 in enumerate(obstacles) for o2 in obstacles[i + 1 :]):
            continue
        try:
            problem = Problem(arm, start, goal, obstacles, rod_radius)
        except Exception:  # start or goal in collision: draw again
            continue
        ends = problem.clearance_model.compute(arm.compute_body_points(np.stack([start, goal]))[0])
        if ends.min() >= 0.02:
            return problem


def _study_figure(study: list[dict[str, Any]]) -> Any:
    """Success rate and median fitness against the number of IPs, per obstacle count."""
    from .common import new_figure

    figure, (left, right) = new_figure(9.6, 3.8, nrows=1, ncols=2)
    styles = {"ga": "-", "cmaes": "--"}
    for k, colour in zip(OBSTACLE_COUNTS, ("tab:blue", "tab:orange", "tab:green")):
        for optimizer in OPTIMIZERS:
            runs = [r for r in study if r["obstacles"] == k and r["optimizer"] == optimizer]
            rates = [100 * np.mean([r["success"] for r in runs if r["intermediate_points"] == n] or [0]) for n in IP_COUNTS]
            medians = [np.median([r["fitness"] for r in runs if r["intermediate_points"] == n and r["success"]] or [np.nan]) for n in IP_COUNTS]
            label = f"{k} obstacle{'s' if k > 1 else ''}, {OPTIMIZER_LABELS[optimizer]}"
            left.plot(IP_COUNTS, rates, styles[optimizer], color=colour, marker="o", label=label)
            right.plot(IP_COUNTS, medians, styles[optimizer], color=colour, marker="o", label=label)
    left.set_xlabel("intermediate points")
    left.set_ylabel("certified plans [% of scenes]")
    right.set_xlabel("intermediate points")
    right.set_ylabel("median fitness of certified plans (J [rad] + L [m])")
    for ax in (left, right):
        ax.set_xticks(IP_COUNTS)
        ax.grid(True, alpha=0.3)
    left.legend(fontsize=7, handlelength=4)  # long enough to show the dashes
    figure.suptitle("Random scenes with spheres on the direct move: how many IPs?")
    return figure


def _run_one(task: tuple[int, int, int, str]) -> dict[str, Any]:
    n_obstacles, index, n_ip, optimizer = task
    problem = random_on_path_problem(index, n_obstacles)
    p = plan(problem, intermediate_points=n_ip, optimizer=optimizer, seed=index, options=CONVERGED)
    return plan_record(p, obstacles=n_obstacles, scene=index)


def _random_study(n_scenes: int, workers: int) -> list[dict[str, Any]]:
    tasks = [(k, i, n, opt) for k in OBSTACLE_COUNTS for i in range(n_scenes) for n in IP_COUNTS for opt in OPTIMIZERS]
    if workers <= 1:
        return [_run_one(t) for t in tasks]
    from ..batch import pool_map

    return pool_map(_run_one, tasks, workers)


def run(quick: bool = False, seed: int = 0, workers: int | None = None) -> ExperimentResult:
    """Run experiment 4; ``quick`` uses fewer random scenes; ``workers`` processes (default:
    the machine's cores).
    """
    result = ExperimentResult(
        name="exp4",
        title="Experiment 4: how many intermediate points?",
        assumptions=[
            "Tables 2 and 3: the scenes of experiments 1 (one sphere, rod 30 mm) and 2 (two spheres), default collision density",
            f"random study: {QUICK_RANDOM_SCENES if quick else RANDOM_SCENES} seeded scenes per obstacle count "
            f"({', '.join(map(str, OBSTACLE_COUNTS))} spheres on the direct move, see random_on_path_problem), "
            f"each planned with {', '.join(map(str, IP_COUNTS))} IPs by both optimisers, seed = scene index",
        ],
    )
    one, two = experiment_scene("paper-one").to_problem(), experiment_scene("paper-two").to_problem()
    table_records = []
    for label, problem, counts in (("1 obstacle", one, (1, 2)), ("2 obstacles", two, (2, 1))):
        for n in counts:
            for p in plan_both(problem, n, seed).values():
                table_records.append(plan_record(p, case=label))
    result.records += [dict(r, part="tables") for r in table_records]
    result.tables.append(run_table("Paper Tables 2 and 3: number of IPs for one and for two obstacles", table_records, ("case",)))
    for label in ("1 obstacle", "2 obstacles"):
        for optimizer in OPTIMIZERS:
            rows = [r for r in table_records if r["case"] == label and r["optimizer"] == optimizer]
            best = min((r for r in rows if r["success"]), key=lambda r: r["fitness"], default=None)
            if best is not None:
                others = ", ".join(f"{r['intermediate_points']} IP: {fmt(r['fitness'])}" for r in rows)
                result.findings.append(f"{label}, {OPTIMIZER_LABELS[optimizer]}: fitness {others}; best with {best['intermediate_points']} IP")

    n_scenes = QUICK_RANDOM_SCENES if quick else RANDOM_SCENES
    study = _random_study(n_scenes, workers if workers is not None else (os.cpu_count() or 1))
    result.records += [dict(r, part="study") for r in study]
    result.figures["study"] = _study_figure(study)
    example = random_on_path_problem(0, 2)
    result.previews["random_2obstacles_2ip"] = plan(example, intermediate_points=2, optimizer="cmaes", seed=0, options=CONVERGED)
    rows, best_counts = [], defaultdict(lambda: defaultdict(int))
    for k in OBSTACLE_COUNTS:
        for optimizer in OPTIMIZERS:
            by_scene = defaultdict(dict)
            for r in study:
                if r["obstacles"] == k and r["optimizer"] == optimizer:
                    by_scene[r["scene"]][r["intermediate_points"]] = r
            cells = []
            for n in IP_COUNTS:
                runs = [s[n] for s in by_scene.values() if n in s]
                ok = [r for r in runs if r["success"]]
                median = float(np.median([r["fitness"] for r in ok])) if ok else math.nan
                cells += [f"{100 * len(ok) / max(len(runs), 1):.0f} %", fmt(median)]
            for s in by_scene.values():
                ok = [r for r in s.values() if r["success"]]
                if ok:
                    best_counts[(k, optimizer)][min(ok, key=lambda r: r["fitness"])["intermediate_points"]] += 1
            winners = best_counts[(k, optimizer)]
            rows.append((str(k), OPTIMIZER_LABELS[optimizer], *cells, ", ".join(f"{n} IP: {winners.get(n, 0)}" for n in IP_COUNTS)))
    header = (
        ("obstacles", "optimiser")
        + tuple(x for n in IP_COUNTS for x in (f"{n} IP success", f"{n} IP median fitness"))
        + ("scenes where n IPs were best",)
    )
    result.tables.append(
        Table(f"Random study: success rate and median fitness (of successful plans) over {n_scenes} scenes per obstacle count", header, tuple(rows))
    )
    for k in OBSTACLE_COUNTS:
        for optimizer in OPTIMIZERS:
            winners = best_counts[(k, optimizer)]
            total = sum(winners.values())
            if not total:
                continue
            most = max(winners.values())
            tops = sorted(n for n, c in winners.items() if c == most)
            top_text = f"{tops[0]} IP" if len(tops) == 1 else " and ".join(map(str, tops)) + " IP (tied)"
            # Near-ties are the rule: count, per IP count, the scenes where it came within
            # 0.5 % of that scene's best fitness.
            near = defaultdict(int)
            medians = {}
            for scene in {r["scene"] for r in study if r["obstacles"] == k and r["optimizer"] == optimizer}:
                ok = {
                    r["intermediate_points"]: r["fitness"]
                    for r in study
                    if r["obstacles"] == k and r["optimizer"] == optimizer and r["scene"] == scene and r["success"]
                }
                if ok:
                    best = min(ok.values())
                    for n, f in ok.items():
                        near[n] += f <= best * 1.005
            for n in IP_COUNTS:
                values = [
                    r["fitness"]
                    for r in study
                    if r["obstacles"] == k and r["optimizer"] == optimizer and r["intermediate_points"] == n and r["success"]
                ]
                if values:
                    medians[n] = float(np.median(values))
            spread = (max(medians.values()) / min(medians.values()) - 1) * 100 if medians else math.nan
            solved = {
                n: sum(r["success"] for r in study if r["obstacles"] == k and r["optimizer"] == optimizer and r["intermediate_points"] == n)
                for n in IP_COUNTS
            }
            if solved[1] >= max(solved[n] for n in IP_COUNTS if n > 1):
                reason = f"one IP already solves {solved[1]} scenes, as many as more IPs do, and more IPs change the fitness by little."
            else:
                counts = ", ".join(f"{n} IP: {solved[n]}" for n in IP_COUNTS if n > 0)
                reason = f"more IPs solve more scenes ({counts}), but the fitness changes by little."
            result.findings.append(
                f"{k} obstacle{'s' if k > 1 else ''}, {OPTIMIZER_LABELS[optimizer]}: strictly best fitness most often with {top_text} "
                f"({k} IP{'s' if k > 1 else ''}: {winners.get(k, 0)} of {total} scenes); within 0.5 % of the scene's best: "
                + ", ".join(f"{n} IP {near.get(n, 0)}/{total}" for n in IP_COUNTS if n > 0)
                + f"; the median fitness of 1-3 IPs differs by {spread:.1f} %. "
                + (
                    "The paper's rule (n obstacles, n IPs) holds here."
                    if tops == [k]
                    else "The paper's rule (n obstacles, n IPs) holds only as a tie."
                    if k in tops
                    else "The paper's rule (n obstacles, n IPs) does not hold here: " + reason
                )
            )
    times = [r["plan_time_s"] for r in study if r["intermediate_points"] > 0]
    if times:
        result.findings.append(
            f"random study plan times: median {np.median(times) * 1000:.0f} ms, p90 {np.percentile(times, 90) * 1000:.0f} ms over {len(times)} plans"
        )
    return result
