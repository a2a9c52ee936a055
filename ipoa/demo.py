"""``ipoa demo``: the paper's single-obstacle experiment, direct move against the plans.

The scene (``ipoa/scenes/paper-one.json``) puts one sphere across the direct quintic move of
the paper's arm. The demo plans it with the genetic algorithm (the paper's optimiser) and
with CMA-ES, prints one table row per motion, and writes the scene, both result files and a
meshcat preview of each plan to a folder.
"""

from __future__ import annotations

import json
import shutil
from importlib import resources
from pathlib import Path

import numpy as np

from .io.scene import load_scene, write_result
from .planning.fitness import one_shot, prepare_kernels
from .planning.metrics import measure_motion
from .planning.planner import plan
from .planning.result import Plan
from .planning.trajectory import Trajectory

__all__ = ["run_demo", "demo_scene_path"]


def demo_scene_path() -> Path:
    """Path of the demo scene inside the installed package."""
    return Path(str(resources.files("ipoa") / "scenes" / "paper-one.json"))


def _row(name: str, collides: bool, joint_variation: float, length: float, clearance: float, time_ms: str) -> str:
    return f"{name:<18} {'yes' if collides else 'no':>10} {joint_variation:>16.3f} {length:>12.3f} {clearance * 1000:>18.1f} {time_ms:>14}"


def run_demo(out_dir: str | Path = "ipoa-demo", echo: bool = True) -> bool:
    """Run the demo; returns True when both optimisers found a certified plan."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    source = demo_scene_path()
    scene = load_scene(source)
    shutil.copyfile(source, out / "scene.json")
    problem = scene.to_problem()
    plans: dict[str, Plan] = {}
    with one_shot():  # a process that plans one scene: numba is loaded only if its work pays for it
        prepare_kernels(notify=lambda message: print(message, flush=True) if echo else None, problem=problem)
        direct = Trajectory.from_waypoints(np.stack([problem.start, problem.goal]), problem.arm.limits, problem.style)
        direct_metrics = measure_motion(problem, direct)
        for optimizer in ("ga", "cmaes"):
            plans[optimizer] = plan(problem, intermediate_points=scene.intermediate_points, optimizer=optimizer, seed=scene.seed)
            write_result(plans[optimizer], out / f"result-{optimizer}.json")
    from .viewer import write_html

    for optimizer, p in plans.items():
        write_html(p, out / f"preview-{optimizer}.html")
    lines = [
        "ipoa demo: the paper's single-obstacle experiment on ipoa6 (one sphere across the direct move,",
        f"rod radius {problem.rod_radius * 1000:.0f} mm, obstacle radius {problem.obstacles[0].radius * 1000:.0f} mm; scene in {out / 'scene.json'})",
        "",
        f"{'motion':<18} {'collision?':>10} {'joint var. [rad]':>16} {'EE path [m]':>12} {'min clearance [mm]':>18} {'plan time [ms]':>14}",
        _row(
            "direct quintic",
            not direct_metrics.collision_free,
            direct_metrics.joint_variation,
            direct_metrics.ee_path_length,
            direct_metrics.min_clearance,
            "-",
        ),
    ]
    for optimizer, p in plans.items():
        m = p.metrics
        label = f"IPOA {'GA' if optimizer == 'ga' else 'CMA-ES'} ({len(p.intermediate_points)} IP)"
        lines.append(_row(label, m.min_clearance < 0, m.joint_variation, m.ee_path_length, m.min_clearance, f"{m.plan_time_s * 1000:.0f}"))
    lines += [""] + [f"{optimizer}: {p.message}" for optimizer, p in plans.items()]
    lines += ["", f"wrote {out}/: scene.json, result-ga.json, result-cmaes.json, preview-ga.html, preview-cmaes.html, summary.txt, summary.json"]
    if echo:
        print("\n".join(lines))
    (out / "summary.txt").write_text("\n".join(lines) + "\n")
    (out / "summary.json").write_text(
        json.dumps(
            {
                "direct": {
                    "collision_free": direct_metrics.collision_free,
                    "joint_variation": direct_metrics.joint_variation,
                    "ee_path_length": direct_metrics.ee_path_length,
                    "min_clearance": direct_metrics.min_clearance,
                },
                **{
                    k: {
                        "success": p.success,
                        "message": p.message,
                        "joint_variation": p.metrics.joint_variation,
                        "ee_path_length": p.metrics.ee_path_length,
                        "min_clearance": p.metrics.min_clearance,
                        "plan_time_s": p.metrics.plan_time_s,
                        "fitness": p.metrics.fitness,
                    }
                    for k, p in plans.items()
                },
            },
            indent=2,
        )
    )
    return all(p.success for p in plans.values())
