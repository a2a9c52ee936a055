"""Stop at every intermediate point (the paper's legs) against passing through them.

The paper's quintic legs rest at every intermediate point. ``style="through"`` keeps
velocity and acceleration continuous there instead. Both are planned for the scenes of
experiments 1 and 2 (same optimiser and seed) and compared: duration, joint variation,
end-effector path length, and the certified clearance (the certificate and the limit
checks cover both styles).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..planning.planner import plan
from .common import CONVERGED, ExperimentResult, Table, experiment_scene, fmt

__all__ = ["run"]


def _figure(records: list[dict]) -> object:
    """Duration and end-effector path of both styles, side by side per case and optimiser."""
    from .common import new_figure

    figure, (left, right) = new_figure(9.6, 3.6, nrows=1, ncols=2)
    cases = sorted({(r["case"], r["optimizer"]) for r in records}, key=lambda c: (c[0], c[1]))
    x = np.arange(len(cases))
    for offset, style, colour in ((-0.2, "stop", "tab:gray"), (0.2, "through", "tab:blue")):
        rows = [next(r for r in records if (r["case"], r["optimizer"]) == c and r["style"] == style) for c in cases]
        left.bar(x + offset, [r["duration_s"] for r in rows], 0.4, color=colour, label=style)
        right.bar(x + offset, [r["ee_path_length"] for r in rows], 0.4, color=colour, label=style)
    labels = [f"{case}\n{'GA' if opt == 'ga' else 'CMA-ES'}" for case, opt in cases]
    for ax, unit in ((left, "duration [s]"), (right, "end-effector path [m]")):
        ax.set_xticks(x, labels, fontsize=8)
        ax.set_ylabel(unit)
        ax.grid(True, axis="y", alpha=0.3)
        ax.legend(fontsize=8)
    figure.suptitle("Stop at the IPs (paper) vs pass through them")
    return figure


def run(quick: bool = False, seed: int = 0) -> ExperimentResult:
    """Plan experiments 1 and 2 in both styles with both optimisers."""
    result = ExperimentResult(
        name="styles",
        title="Stop at the intermediate points (paper) vs pass through them",
        assumptions=[
            "scenes of experiments 1 (1 IP) and 2 (2 IPs); 'through': via velocities by the heuristic in ipoa/trajectory.py, "
            "accelerations zero at the IPs, uniform time scaling to the limits"
        ],
    )
    rows = []
    for label, name, n in (("one obstacle", "paper-one", 1), ("two obstacles", "paper-two", 2)):
        base = experiment_scene(name).to_problem()
        for optimizer in ("ga", "cmaes"):
            plans = {
                style: plan(dataclasses.replace(base, style=style), intermediate_points=n, optimizer=optimizer, seed=seed, options=CONVERGED)
                for style in ("stop", "through")
            }
            for style, p in plans.items():
                peaks = p.trajectory.peaks()
                record = {
                    "case": label,
                    "optimizer": optimizer,
                    "style": style,
                    "success": p.success,
                    "duration_s": p.metrics.duration_s,
                    "joint_variation": p.metrics.joint_variation,
                    "ee_path_length": p.metrics.ee_path_length,
                    "certified_clearance": p.certificate.min_clearance_lower_bound,
                    "peak_velocity_ratio": float((peaks.velocity / base.arm.limits.velocity).max()),
                }
                result.records.append(record)
                rows.append(
                    (
                        label,
                        "GA" if optimizer == "ga" else "CMA-ES",
                        style,
                        "yes" if p.success else "no",
                        fmt(record["duration_s"], 2),
                        fmt(record["joint_variation"]),
                        fmt(record["ee_path_length"]),
                        fmt(record["certified_clearance"] * 1000, 1),
                        fmt(record["peak_velocity_ratio"], 2),
                    )
                )
                result.previews[f"{name}_{optimizer}_{style}"] = p
            stop, through = plans["stop"], plans["through"]
            result.findings.append(
                f"{label}, {'GA' if optimizer == 'ga' else 'CMA-ES'}: passing through takes {through.metrics.duration_s:.2f} s against "
                f"{stop.metrics.duration_s:.2f} s ({(through.metrics.duration_s / stop.metrics.duration_s - 1) * 100:+.0f} %), "
                f"EE path {through.metrics.ee_path_length:.3f} vs {stop.metrics.ee_path_length:.3f} m, joint variation "
                f"{through.metrics.joint_variation:.3f} vs {stop.metrics.joint_variation:.3f} rad; both certified: {stop.success and through.success}"
            )
    result.figures["comparison"] = _figure(result.records)
    result.tables.append(
        Table(
            "Trajectory styles (same optimiser and seed)",
            ("case", "optimiser", "style", "collision-free", "duration [s]", "joint var. [rad]", "EE path [m]", "certified [mm]", "peak v / limit"),
            tuple(rows),
        )
    )
    return result
