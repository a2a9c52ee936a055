"""An independent check of planned motions for the paper's arm.

It shares nothing with the planner but the D-H table file: forward kinematics from the
D-H formulas written out here, the exact segment-sphere distance written out here, and the
trajectory as the result file gives it (or as the plan evaluates it) at 1 ms steps.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

import ipoa.robots


def dh_table() -> list[dict]:
    data = json.loads((ipoa.robots.robots_dir() / "ipoa6.json").read_text())
    return data["joints"]


def dh_points(q: np.ndarray) -> np.ndarray:
    """Origins of D-H frames 0..6 for joint angles q: Rz(theta) Tz(d) Tx(a) Rx(alpha)."""
    T = np.eye(4)
    points = [T[:3, 3].copy()]
    for row, theta in zip(dh_table(), q):
        alpha = math.radians(row["alpha_deg"])
        ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
        A = np.array([[ct, -st * ca, st * sa, row["a"] * ct], [st, ct * ca, -ct * sa, row["a"] * st], [0, sa, ca, row["d"]], [0, 0, 0, 1.0]])
        T = T @ A
        points.append(T[:3, 3].copy())
    return np.array(points)


def segment_point_distance(a: np.ndarray, b: np.ndarray, p: np.ndarray) -> float:
    ab = b - a
    t = 0.0 if not ab.any() else min(max(float(np.dot(p - a, ab) / np.dot(ab, ab)), 0.0), 1.0)
    return float(np.linalg.norm(a + t * ab - p))


def check_motion(q_samples: np.ndarray, scene: dict) -> tuple[float, bool]:
    """Smallest clearance of the two rods to the spheres over the samples [m], and whether
    every sample is inside the joint limits."""
    rows = dh_table()
    lower = np.radians([r["lower_deg"] for r in rows])
    upper = np.radians([r["upper_deg"] for r in rows])
    within = bool(np.all(q_samples >= lower - 1e-9) and np.all(q_samples <= upper + 1e-9))
    worst = math.inf
    for q in q_samples:
        o = dh_points(q)
        rods = [(o[1], o[2]), (o[3], o[4])]  # shoulder -> elbow, elbow -> wrist centre
        for obstacle in scene["obstacles"]:
            centre = np.array(obstacle["center"])
            expanded = obstacle["radius"] + scene.get("rod_radius", 0.0)
            for a, b in rods:
                worst = min(worst, segment_point_distance(a, b, centre) - expanded)
    return worst, within


def check_result_file(scene_path: Path, result: dict) -> tuple[float, bool]:
    """Check a result file's trajectory (resampled at 1 ms by linear interpolation of its
    samples is not exact, so the caller passes dt=0.001 when writing it)."""
    scene = json.loads(Path(scene_path).read_text())
    q = np.array(result["trajectory"]["q"])
    return check_motion(q, scene)
