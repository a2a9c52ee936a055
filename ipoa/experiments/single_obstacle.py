"""Experiment 1 (paper: "Single obstacle avoidance with different expansion radiuses").

One sphere across the direct move of the paper's arm; two expansion radii (obstacle radius
plus rod radius). For each, one intermediate point is optimised with the GA and with CMA-ES.
Figures: fitness per generation (paper Fig. 4), end-effector paths with the inflated
obstacle (Figs. 5-6), rod-to-obstacle distances over the interpolation points of each leg
with the expansion radius (Fig. 7, curves S1-S4). The paper's claim: the motion avoids the
obstacle, the closest rod just touching the inflated sphere.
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

__all__ = ["run", "ROD_RADII", "COLLISION_DENSITY"]

ROD_RADII = (0.03, 0.06)
"""Rod radii [m]: with the 50 mm sphere, expansion radii of 80 and 110 mm."""
COLLISION_DENSITY = 4
"""Collisions checked at 4x the paper's 25 points per leg, so optima can approach the obstacle."""


def run(quick: bool = False, seed: int = 0) -> ExperimentResult:
    """Run experiment 1 (``quick`` changes nothing here: it is two plans per radius)."""
    scene = experiment_scene("paper-one")
    base = dataclasses.replace(scene.to_problem(), collision_density=COLLISION_DENSITY)
    result = ExperimentResult(
        name="exp1",
        title="Experiment 1: one obstacle on the direct path, two expansion radii",
        assumptions=[
            "arm ipoa6 (zero-offset PUMA 560); start "
            f"{base.start.tolist()} rad, goal {base.goal.tolist()} rad (the paper's values are lost: chosen so that the forearm sweeps "
            "through the sphere in the middle of the direct move)",
            f"sphere at {base.obstacles[0].center.tolist()} m, radius {base.obstacles[0].radius * 1000:.0f} mm; rod radii "
            f"{', '.join(f'{r * 1000:.0f}' for r in ROD_RADII)} mm, so expansion radii "
            f"{', '.join(f'{(r + base.obstacles[0].radius) * 1000:.0f}' for r in ROD_RADII)} mm",
            f"fitness as in the paper (equal joint weights, 25 interpolation points per leg for J and L); collisions checked at "
            f"{COLLISION_DENSITY}x that density so the optimum can come close to the obstacle; 1 intermediate point; seed {seed}",
        ],
    )
    panels, tangent = {}, []
    for rod_radius in ROD_RADII:
        problem = dataclasses.replace(base, rod_radius=rod_radius)
        expansion = problem.obstacles[0].radius + rod_radius
        case = f"expansion radius {expansion * 1000:.0f} mm"
        plans = plan_both(problem, 1, seed)
        panels[case] = plans
        result.records.append(direct_record(problem, case=case))
        result.records += [dict(plan_record(p, case=case), dense_clearance=dense_clearance(p)) for p in plans.values()]
        result.figures[f"paths_{expansion * 1000:.0f}mm"] = ee_path_figure(problem, plans, f"End-effector paths, {case}")
        result.figures[f"distances_{expansion * 1000:.0f}mm"] = rod_distance_figure(plans["ga"], f"Rod-obstacle distances (GA plan), {case}")
        for optimizer, p in plans.items():
            result.previews[f"{optimizer}_{expansion * 1000:.0f}mm"] = p
            gap = float((rod_distances(p)[0] - expansion).min())
            tangent.append((case, optimizer, gap, p))
    result.figures["fitness"] = history_figure(panels, "Best and mean fitness per generation (1 IP)")
    result.tables.append(run_table("Direct move against IPOA, one obstacle", result.records, ("case",)))
    result.findings.append(certificate_gap_finding(result.records))
    for case, optimizer, gap, p in tangent:
        verdict = (
            "nearly tangent to the inflated sphere, as the paper reports"
            if gap < 0.01
            else "close to, but not tangent to, the inflated sphere"
            if gap < 0.03
            else "well clear of the inflated sphere: here the paper's tangency is not reproduced"
        )
        result.findings.append(
            f"{case}, {OPTIMIZER_LABELS[optimizer]}: {'collision-free, certified' if p.success else 'NOT solved'}; at the paper's "
            f"interpolation points the closest rod stays {gap * 1000:.1f} mm outside the inflated sphere, and over the whole "
            f"motion at least {p.certificate.min_clearance_lower_bound * 1000:.1f} mm (proven): {verdict}"
        )
    return result
