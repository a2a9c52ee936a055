"""Experiment 3 (paper: "The superiority analysis of the IPOA algorithm without obstacle").

An obstacle near but off the direct move, which is therefore collision-free. The paper
claims that an optimised intermediate point still improves the motion: a shorter
end-effector path. Here the direct quintic move is compared with one optimised IP.
"""

from __future__ import annotations

from .common import OPTIMIZER_LABELS, ExperimentResult, direct_record, ee_path_figure, experiment_scene, plan_both, plan_record, run_table

__all__ = ["run"]


def run(quick: bool = False, seed: int = 0) -> ExperimentResult:
    """Run experiment 3."""
    scene = experiment_scene("paper-off")
    problem = scene.to_problem()
    result = ExperimentResult(
        name="exp3",
        title="Experiment 3: an obstacle off the path - does an intermediate point still help?",
        assumptions=[
            f"arm ipoa6; start and goal as in experiment 1; sphere at {problem.obstacles[0].center.tolist()} m, radius "
            f"{problem.obstacles[0].radius * 1000:.0f} mm, rod radius {problem.rod_radius * 1000:.0f} mm: the direct move clears it; seed {seed}",
        ],
    )
    direct = direct_record(problem)
    plans = plan_both(problem, 1, seed)
    result.records = [direct] + [plan_record(p) for p in plans.values()]
    result.tables.append(run_table("Direct move against one optimised IP (obstacle off the path)", result.records))
    result.figures["paths"] = ee_path_figure(problem, plans, "End-effector paths, obstacle off the path (paper Fig. 11)")
    for optimizer, p in plans.items():
        result.previews[optimizer] = p
        dL = (p.metrics.ee_path_length - direct["ee_path_length"]) / direct["ee_path_length"]
        dJ = p.metrics.joint_variation - direct["joint_variation"]
        dF = (p.metrics.fitness - direct["fitness"]) / direct["fitness"]
        holds = dL < 0 and dF < 0
        why = (
            "Why: the direct quintic is a straight line in joint space, which minimises the joint variation but not the "
            "end-effector path; an IP inside the box spanned by start and goal keeps every joint monotone (so J does not "
            "change) and bends the joint path so that the end effector travels a shorter, straighter curve. The gain is "
            "bounded by how curved the direct end-effector path is."
            if holds
            else "Why not: the optimiser found no IP that shortens the end-effector path without adding joint variation; the "
            "direct joint-space line is then already (near) optimal for this fitness, and an IP can only match it."
        )
        result.findings.append(
            f"{OPTIMIZER_LABELS[optimizer]}: the paper's claim {'holds' if holds else 'does not hold'} for our arm: EE path "
            f"{direct['ee_path_length']:.3f} -> {p.metrics.ee_path_length:.3f} m ({dL * 100:+.1f} %), joint variation "
            f"{dJ:+.3f} rad, fitness {dF * 100:+.1f} %. {why}"
        )
    return result
