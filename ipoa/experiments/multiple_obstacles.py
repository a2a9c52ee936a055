"""Experiment 2 (paper: "Experimental analysis for multiple obstacle avoidance").

Two spheres across the direct move; two intermediate points in series, with the GA and
CMA-ES. The same figures as experiment 1 (paper Figs. 8-10).
"""

from __future__ import annotations

import dataclasses

from .common import (
    OPTIMIZER_LABELS,
    ExperimentResult,
    certificate_gap_finding,
    dense_clearance,
    direct_record,
    ee_path_figure,
    experiment_scene,
    history_figure,
    plan_both,
    plan_record,
    rod_distance_figure,
    rod_distances,
    run_table,
)
from .single_obstacle import COLLISION_DENSITY

__all__ = ["run"]


def run(quick: bool = False, seed: int = 0) -> ExperimentResult:
    """Run experiment 2."""
    scene = experiment_scene("paper-two")
    problem = dataclasses.replace(scene.to_problem(), collision_density=COLLISION_DENSITY)
    result = ExperimentResult(
        name="exp2",
        title="Experiment 2: two obstacles, two intermediate points in series",
        assumptions=[
            f"arm ipoa6; start and goal as in experiment 1; spheres at {[o.center.tolist() for o in problem.obstacles]} m "
            f"(radius {problem.obstacles[0].radius * 1000:.0f} mm), placed on the forearm's sweep at 30 % and 70 % of the direct move; "
            f"rod radius {problem.rod_radius * 1000:.0f} mm; 2 intermediate points; seed {seed}",
        ],
    )
    plans = plan_both(problem, 2, seed)
    result.records.append(direct_record(problem))
    result.records += [dict(plan_record(p), dense_clearance=dense_clearance(p)) for p in plans.values()]
    result.tables.append(run_table("Direct move against IPOA, two obstacles, two IPs", result.records))
    result.figures["fitness"] = history_figure({"two obstacles, 2 IPs": plans}, "Best and mean fitness per generation (paper Fig. 8)")
    result.figures["paths"] = ee_path_figure(problem, plans, "End-effector paths, two obstacles (paper Fig. 9)")
    result.figures["distances"] = rod_distance_figure(plans["ga"], "Rod-obstacle distances per leg (GA plan, paper Fig. 10)")
    result.findings.append(certificate_gap_finding(result.records))
    for optimizer, p in plans.items():
        result.previews[optimizer] = p
        distances = rod_distances(p)[0]
        gaps = [(distances[..., o] - (ob.radius + problem.rod_radius)).min() for o, ob in enumerate(problem.obstacles)]
        result.findings.append(
            f"{OPTIMIZER_LABELS[optimizer]}: {'collision-free, certified' if p.success else 'NOT solved'} with 2 IPs; closest approach "
            f"to the inflated spheres at the interpolation points {', '.join(f'{g * 1000:.1f} mm' for g in gaps)}; proven clearance "
            f"{p.certificate.min_clearance_lower_bound * 1000:.1f} mm; {p.metrics.generations} generations"
        )
    return result
