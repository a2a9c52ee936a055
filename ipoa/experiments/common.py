"""What the paper experiments share: their scenes, runs with both optimisers, tables, figures.

Every experiment module returns an :class:`ExperimentResult` (records, tables, figures and
plans to preview), so tests, the ``ipoa paper`` command and the notebooks use one
implementation. Figures are plain ``matplotlib.figure.Figure`` objects (no pyplot state).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..io.scene import Scene, load_scene
from ..kernels.distances import compute_segment_point_distances
from ..planning.certificate import certify
from ..planning.fitness import Fitness
from ..planning.metrics import measure_motion
from ..planning.planner import plan
from ..planning.problem import Problem
from ..planning.result import Plan
from ..planning.trajectory import Trajectory

__all__ = [
    "PAPER_RUNTIME_S",
    "CONVERGED",
    "OPTIMIZERS",
    "OPTIMIZER_LABELS",
    "Table",
    "ExperimentResult",
    "experiment_scene",
    "plan_both",
    "plan_record",
    "direct_record",
    "dense_clearance",
    "certificate_gap_finding",
    "history_figure",
    "ee_path_figure",
    "rod_distance_figure",
    "new_figure",
]

PAPER_RUNTIME_S = 300.0
"""The paper's optimisation time per plan (MATLAB GA, i5-4590 3.3 GHz)."""
CONVERGED = {"stall_generations": 20, "function_tolerance": 1e-6}
"""Optimiser settings of the experiments: run to convergence, as the paper's GA did, rather
than the planner's real-time defaults (which stop at 0.1 % progress over 10 generations and
can miss improvements that small, such as experiment 3's)."""
OPTIMIZERS = ("ga", "cmaes")
OPTIMIZER_LABELS = {"ga": "GA", "cmaes": "CMA-ES"}
_COLOURS = {"ga": "tab:blue", "cmaes": "tab:green", "direct": "tab:red", "line": "tab:red"}


@dataclass(frozen=True)
class Table:
    """A table of the report: a title, a header row and rows of cells (already formatted)."""

    title: str
    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]

    def to_markdown(self) -> str:
        """GitHub-flavoured markdown."""
        lines = [f"**{self.title}**", "", "| " + " | ".join(self.header) + " |", "|" + "---|" * len(self.header)]
        lines += ["| " + " | ".join(row) + " |" for row in self.rows]
        return "\n".join(lines)


@dataclass(eq=False)
class ExperimentResult:
    """What an experiment produced.

    Attributes:
        name: Short name (file prefix).
        title: Section title.
        assumptions: What the experiment assumes where the paper is silent.
        records: Raw numbers, one dict per run.
        tables: Report tables.
        findings: Sentences comparing the result with the paper's claim (with numbers).
        figures: Named matplotlib figures.
        previews: Named plans to write as meshcat previews.
    """

    name: str
    title: str
    assumptions: list[str] = field(default_factory=list)
    records: list[dict[str, Any]] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)
    findings: list[str] = field(default_factory=list)
    figures: dict[str, Any] = field(default_factory=dict)
    previews: dict[str, Plan] = field(default_factory=dict)


def experiment_scene(name: str) -> Scene:
    """One of the experiment scenes shipped in ``ipoa/scenes`` (``paper-one``, ``paper-two``,
    ``paper-off``).
    """
    return load_scene(Path(str(resources.files("ipoa") / "scenes" / f"{name}.json")))


def plan_both(problem: Problem, n: int | str, seed: int = 0, optimizers: Sequence[str] = OPTIMIZERS) -> dict[str, Plan]:
    """Plan ``problem`` with each optimiser (same seed, :data:`CONVERGED` settings)."""
    return {opt: plan(problem, intermediate_points=n, optimizer=opt, seed=seed, options=CONVERGED) for opt in optimizers}


def plan_record(p: Plan, **labels: Any) -> dict[str, Any]:
    """The numbers of a plan as a flat dict (plus ``labels``)."""
    m = p.metrics
    return {
        **labels,
        "optimizer": p.optimizer,
        "success": p.success,
        "intermediate_points": int(len(p.intermediate_points)),
        "fitness": m.fitness,
        "joint_variation": m.joint_variation,
        "ee_path_length": m.ee_path_length,
        "min_clearance": m.min_clearance,
        "certified_clearance": p.certificate.min_clearance_lower_bound,
        "duration_s": m.duration_s,
        "evaluations": m.evaluations,
        "generations": m.generations,
        "plan_time_s": m.plan_time_s,
    }


def direct_record(problem: Problem, **labels: Any) -> dict[str, Any]:
    """The numbers of the direct quintic move (no intermediate point)."""
    trajectory = Trajectory.from_waypoints(np.stack([problem.start, problem.goal]), problem.arm.limits, problem.style)
    m = measure_motion(problem, trajectory)
    c = certify(problem, trajectory)
    return {
        **labels,
        "optimizer": "direct",
        "success": c.valid,
        "intermediate_points": 0,
        "fitness": Fitness(problem, 0, between_samples=False)(np.zeros((0, problem.dof))),
        "joint_variation": m.joint_variation,
        "ee_path_length": m.ee_path_length,
        "min_clearance": m.min_clearance,
        "certified_clearance": c.min_clearance_lower_bound,
        "duration_s": trajectory.duration,
        "evaluations": 1,
        "generations": 0,
        "plan_time_s": 0.0,
    }


def dense_clearance(p: Plan, dt: float = 1e-4) -> float:
    """Smallest clearance of a plan's motion sampled every ``dt`` seconds [m]."""
    return measure_motion(p.problem, p.trajectory, dt=dt).min_clearance


def certificate_gap_finding(records: Iterable[dict[str, Any]]) -> str:
    """How far the certified bound lies below the densely sampled minimum clearance."""
    gaps = [(r["dense_clearance"] - r["certified_clearance"]) * 1000 for r in records if "dense_clearance" in r and r["success"]]
    if not gaps:
        return "no certified plan to compare the certificate with"
    return (
        f"certificate against dense sampling (every 0.1 ms): the proven bound is below the sampled minimum by "
        f"{min(gaps):.2f}-{max(gaps):.2f} mm (never above it), over {len(gaps)} plans"
    )


def fmt(x: float, digits: int = 3) -> str:
    """A number for a table ('-' for nan/inf)."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x:.{digits}f}"


def run_table(title: str, records: Iterable[dict[str, Any]], label_keys: Sequence[str] = ()) -> Table:
    """The standard per-run table: labels, optimiser, success, fitness, J, L, clearances,
    evaluations, plan time.
    """
    header = tuple(label_keys) + (
        "optimiser",
        "IPs",
        "collision-free",
        "fitness",
        "joint var. [rad]",
        "EE path [m]",
        "min clearance [mm]",
        "certified [mm]",
        "evaluations",
        "plan time [ms]",
    )
    rows = []
    for r in records:
        rows.append(
            tuple(str(r[k]) for k in label_keys)
            + (
                OPTIMIZER_LABELS.get(r["optimizer"], r["optimizer"]),
                str(r["intermediate_points"]),
                "yes" if r["success"] else "no",
                fmt(r["fitness"]),
                fmt(r["joint_variation"]),
                fmt(r["ee_path_length"]),
                fmt(r["min_clearance"] * 1000, 1),
                fmt(r["certified_clearance"] * 1000, 1),
                str(r["evaluations"]),
                fmt(r["plan_time_s"] * 1000, 0) if r["optimizer"] != "direct" else "-",
            )
        )
    return Table(title, header, tuple(rows))


# --------------------------------------------------------------------------------------
# figures
# --------------------------------------------------------------------------------------


def new_figure(width: float = 6.4, height: float = 4.2, **subplots: Any) -> tuple[Any, Any]:
    """A matplotlib Figure (no pyplot) and its axes."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=(width, height), layout="constrained")
    axes = figure.subplots(**subplots) if subplots else figure.add_subplot()
    return figure, axes


def history_figure(panels: dict[str, dict[str, Plan]], title: str) -> Any:
    """Best and mean fitness per generation (paper Figs. 4 and 8); one panel per case."""
    figure, axes = new_figure(4.6 * len(panels), 3.8, nrows=1, ncols=len(panels), squeeze=False)
    for ax, (case, plans) in zip(axes[0], panels.items()):
        for optimizer, p in plans.items():
            h = p.history
            generations = np.arange(h.generations)
            colour = _COLOURS[optimizer]
            label = OPTIMIZER_LABELS[optimizer]
            ax.plot(generations, h.best, color=colour, lw=2, label=f"{label} best")
            ax.plot(generations, h.mean, color=colour, lw=1, ls="--", label=f"{label} mean")
        ax.set_yscale("log")
        ax.set_xlabel("generation")
        ax.set_ylabel("fitness (J [rad] + L [m] + penalty)")
        ax.set_title(case)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    figure.suptitle(title)
    return figure


def _sphere_wire(ax: Any, centre: np.ndarray, radius: float, colour: str, alpha: float = 0.25) -> None:
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 24), np.linspace(0, np.pi, 12))
    ax.plot_wireframe(
        centre[0] + radius * np.cos(u) * np.sin(v),
        centre[1] + radius * np.sin(u) * np.sin(v),
        centre[2] + radius * np.cos(v),
        color=colour,
        alpha=alpha,
        linewidth=0.6,
    )


def ee_path_figure(problem: Problem, plans: dict[str, Plan], title: str) -> Any:
    """End-effector paths in 3D (paper Figs. 5, 6, 9): the straight line between the end
    points, the direct quintic move, the planned moves, and the inflated obstacles.
    """
    from matplotlib.figure import Figure

    figure = Figure(figsize=(6.4, 5.4), layout="constrained")
    ax = figure.add_subplot(projection="3d")
    arm = problem.arm
    direct = Trajectory.from_waypoints(np.stack([problem.start, problem.goal]), arm.limits, problem.style)
    tip_direct = arm.compute_body_points(direct.sample(0.01)[1])[1]
    ax.plot(*np.stack([tip_direct[0], tip_direct[-1]]).T, color=_COLOURS["line"], lw=1.5, label="straight line start-goal")
    ax.plot(
        *tip_direct.T, color="0.4", ls="--", lw=1.2, label="direct quintic move (collides)" if _collides(problem, direct) else "direct quintic move"
    )
    for optimizer, p in plans.items():
        tip = arm.compute_body_points(p.trajectory.sample(0.01)[1])[1]
        ax.plot(*tip.T, color=_COLOURS[optimizer], lw=2, label=f"IPOA {OPTIMIZER_LABELS[optimizer]} ({len(p.intermediate_points)} IP)")
        ips = arm.compute_body_points(p.intermediate_points)[1]
        ax.scatter(*ips.T, color=_COLOURS[optimizer], s=25, marker="o")
    for obstacle in problem.obstacles:
        _sphere_wire(ax, obstacle.center, obstacle.radius + problem.rod_radius, "tab:orange")
        _sphere_wire(ax, obstacle.center, obstacle.radius, "tab:red", 0.5)
    ax.scatter(*tip_direct[0], color="k", s=30, marker="^", label="start")
    ax.scatter(*tip_direct[-1], color="k", s=30, marker="s", label="goal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_box_aspect((1, 1, 1))
    points = np.concatenate([tip_direct] + [o.center[None] for o in problem.obstacles])
    centre, half = points.mean(axis=0), 0.55 * np.ptp(points, axis=0).max()
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_title(title)
    ax.legend(fontsize=7, loc="upper left")
    return figure


def _collides(problem: Problem, trajectory: Trajectory) -> bool:
    return measure_motion(problem, trajectory, dt=0.005).min_clearance < 0


def rod_distances(p: Plan) -> tuple[np.ndarray, list[str]]:
    """Distance from each obstacle point (centre) to each rod at the 25 interpolation points
    of each leg (paper Figs. 7 and 10): shape ``(legs, samples, rods, obstacles)`` [m].
    """
    problem = p.problem
    samples = p.trajectory.leg_samples(problem.samples_per_leg)
    segments, _ = problem.arm.compute_body_points(samples)
    centres = np.array([o.center for o in problem.obstacles]).reshape(-1, 3)
    distances = compute_segment_point_distances(segments[..., 0, :], segments[..., 1, :], centres)
    return distances, [c.name for c in problem.arm.capsules]


def rod_distance_figure(p: Plan, title: str) -> Any:
    """Rod-to-obstacle distances over the interpolation points of each leg, with each
    obstacle's expansion radius (paper Figs. 7 and 10: curves S1, S2, ...).
    """
    distances, rods = rod_distances(p)
    legs, samples, n_rods, n_obstacles = distances.shape
    figure, axes = new_figure(4.2 * legs, 3.6, nrows=1, ncols=legs, squeeze=False)
    problem = p.problem
    curve = 1
    for leg in range(legs):
        ax = axes[0][leg]
        for o, obstacle in enumerate(problem.obstacles):
            expansion = obstacle.radius + problem.rod_radius
            ax.axhline(
                expansion,
                color="tab:orange" if o == 0 else "tab:purple",
                ls=":",
                lw=1.5,
                label=f"expansion radius {obstacle.label(o)} ({expansion * 1000:.0f} mm)",
            )
            for r in range(n_rods):
                ax.plot(np.arange(1, samples + 1), distances[leg, :, r, o], marker=".", lw=1.2, label=f"S{curve}: {rods[r]} to {obstacle.label(o)}")
                curve += 1
        ax.set_xlabel(f"interpolation point of leg {leg + 1}")
        ax.set_ylabel("distance rod - obstacle point [m]")
        ax.set_title(f"leg {leg + 1}: {'start' if leg == 0 else f'IP{leg}'} -> {'goal' if leg == legs - 1 else f'IP{leg + 1}'}")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    figure.suptitle(title)
    return figure
