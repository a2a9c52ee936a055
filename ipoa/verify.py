"""``ipoa verify SCENE RESULT``: check a result file without trusting how it was made.

Nothing the result file claims is taken on trust. The checks:

1. the file has the documented shape and claims success;
2. its trajectory starts at the scene's start and ends at its goal;
3. every sample is inside the joint limits;
4. the samples are the motion through the file's intermediate points (the quintic legs are
   rebuilt from the scene and the points, and must reproduce every sample to 1e-6 rad), so
   the continuous motion between the samples is known;
5. the clearance certificate is recomputed for that continuous motion and must be >= 0
   (and the file's own certificate may not claim more than that);
6. a dense check: every sample of the file, and the rebuilt motion every millisecond, is
   placed with Pinocchio's forward kinematics and measured with Coal, against the capsules
   (where a capsule overlaps and the problem uses the exact level, against its link's
   geometry, :mod:`ipoa.collision.exact`) and, for arms with collision meshes, against the URDF's
   meshes themselves (as Coal holds them, not their hulls: independent of the certificate).

A result whose samples were edited (say, to pass through an obstacle) fails 4 and usually 6.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .collision.clearance import ClearanceModel
from .collision.exact import ExactModel
from .collision.reference import compute_mesh_clearance
from .errors import SceneFormatError
from .io.scene import load_scene
from .planning.certificate import certify
from .planning.metrics import DEFAULT_MEASURE_DT
from .planning.problem import Problem
from .planning.trajectory import Trajectory
from .validation import read_json

__all__ = ["Verdict", "verify_result", "verify_files"]

_SAMPLE_TOLERANCE = 1e-6  # [rad] samples must match the rebuilt motion this closely


@dataclass(frozen=True)
class Verdict:
    """The outcome of a verification.

    Attributes:
        ok: True when every check passed.
        failures: What failed, one sentence each.
        certified_clearance: Recomputed certificate bound [m] (nan if not reached).
        dense_clearance: Smallest clearance seen by the dense check [m] (nan if not reached).
        mesh_clearance: Smallest clearance of the URDF's collision meshes [m] (nan if the
            arm has none or the check was not reached).
        samples: Configurations the dense check measured.
    """

    ok: bool
    failures: tuple[str, ...] = ()
    certified_clearance: float = math.nan
    dense_clearance: float = math.nan
    mesh_clearance: float = math.nan
    samples: int = 0
    notes: tuple[str, ...] = field(default=())

    def summary(self) -> str:
        """One line: the verdict and its numbers."""

        def mm(x: float) -> str:
            return "n/a" if math.isnan(x) else f"{x * 1000:.2f} mm"

        numbers = f"certified clearance {mm(self.certified_clearance)}, dense check {mm(self.dense_clearance)}"
        if not math.isnan(self.mesh_clearance):
            numbers += f", meshes {mm(self.mesh_clearance)}"
        numbers += f" over {self.samples} samples"
        if self.ok:
            return f"verified: collision-free and within limits ({numbers})"
        return f"REJECTED: {'; '.join(self.failures)} ({numbers})"


def _reference_model(problem: Problem) -> ClearanceModel:
    """Every pair of the problem, obstacles out of the arm's reach included: the planner's
    reach argument is not taken on trust.
    """
    return ClearanceModel(problem.arm, problem.obstacles, problem.rod_radius, problem.floor, cull_unreachable=False)


def _reference_clearances(model: ClearanceModel, q_samples: np.ndarray) -> np.ndarray:
    """Coal clearances of the capsules at every sample, placed by Pinocchio FK."""
    return np.array([model.compute_reference(q) for q in q_samples]).reshape(len(q_samples), -1)


def verify_result(problem: Problem, result: Any, style: str | None = None) -> Verdict:
    """Verify a parsed result file against ``problem``. See the module docstring."""
    failures: list[str] = []
    if not isinstance(result, dict) or "trajectory" not in result:
        return Verdict(False, ("not a result file (no trajectory)",))
    if result.get("format") != 1:
        failures.append(f"unknown result format {result.get('format')!r}")
    if result.get("success") is not True:
        failures.append("the result does not claim a collision-free plan (success is not true)")
    try:
        t = np.array(result["trajectory"]["t"], dtype=float)
        q = np.array(result["trajectory"]["q"], dtype=float)
        ips = np.array(result.get("intermediate_points", []), dtype=float).reshape(-1, problem.dof)
    except (KeyError, TypeError, ValueError) as err:
        return Verdict(False, tuple(failures) + (f"malformed trajectory: {err}",))
    if q.ndim != 2 or q.shape[1] != problem.dof or len(t) != len(q) or len(q) == 0:
        return Verdict(False, tuple(failures) + (f"trajectory q must be {len(t)} x {problem.dof} joint values",))
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(t))):
        return Verdict(False, tuple(failures) + ("the trajectory has non-finite values",))
    if np.any(np.diff(t) <= 0):
        failures.append("trajectory times are not increasing")
    if np.max(np.abs(q[0] - problem.start)) > 1e-9:
        failures.append("the trajectory does not start at the scene's start")
    if np.max(np.abs(q[-1] - problem.goal)) > 1e-9:
        failures.append("the trajectory does not end at the scene's goal")
    arm = problem.arm
    outside = (q < arm.lower - 1e-9) | (q > arm.upper + 1e-9)
    if outside.any():
        k, j = np.argwhere(outside)[0]
        failures.append(f"sample {k} (t = {t[k]:.3f} s) has joint {arm.joint_names[j]!r} outside its limits")
    # 4. The samples must be the motion through the intermediate points.
    motion = Trajectory.from_waypoints(np.concatenate([problem.start[None], ips, problem.goal[None]]), arm.limits, style or problem.style)
    rebuilt = motion.evaluate(np.clip(t, 0.0, motion.duration))[0]
    deviation = float(np.max(np.abs(rebuilt - q)))
    if deviation > _SAMPLE_TOLERANCE or abs(t[-1] - motion.duration) > 1e-6:
        failures.append(f"the samples are not the motion through the intermediate points (off by {deviation:.3g} rad): the trajectory was edited")
    # 5. Certificate, recomputed.
    certificate = certify(problem, motion)
    if not certificate.collision_free:
        failures.append(
            f"no proof of clearance: the bound is {certificate.min_clearance_lower_bound * 1000:.2f} mm at "
            f"{certificate.pair[0]}-{certificate.pair[1]}, t = {certificate.interval[0]:.3f}-{certificate.interval[1]:.3f} s"
        )
    if not certificate.within_joint_limits:
        failures.append("the continuous motion leaves the joint limits")
    if not certificate.within_kinematic_limits:
        failures.append("the motion exceeds the velocity, acceleration or jerk limits")
    claimed = (result.get("certificate") or {}).get("min_clearance_lower_bound")
    if isinstance(claimed, (int, float)) and claimed > certificate.min_clearance_lower_bound + 1e-6:
        failures.append(
            f"the file claims a clearance bound of {claimed * 1000:.2f} mm; only {certificate.min_clearance_lower_bound * 1000:.2f} mm can be proven"
        )
    # 6. Dense check with Pinocchio + Coal: the file's samples and the rebuilt motion at 1 ms.
    _, dense_q = motion.sample(DEFAULT_MEASURE_DT)
    all_q = np.concatenate([q, dense_q])
    reference = _reference_model(problem)
    clearances = _reference_clearances(reference, all_q)
    if problem.exact_model is not None:  # where a capsule overlaps, the link geometry itself decides (ipoa.collision.exact)
        clearances = ExactModel(reference).refine_minimum(all_q, clearances)
    dense = float(clearances.min()) if clearances.size else math.inf
    if dense < 0:
        k = int(np.argmin(clearances.min(axis=1)))
        pair = reference.pairs[int(np.argmin(clearances[k]))]
        where = f"sample {k} of the file" if k < len(q) else f"t = {(k - len(q)) * DEFAULT_MEASURE_DT:.3f} s of the motion"
        failures.append(f"collision at {where}: {pair.body} and {pair.other} overlap by {-dense * 1000:.2f} mm")
    mesh = compute_mesh_clearance(problem.arm, problem.obstacles, problem.floor, problem.rod_radius, all_q)
    if not math.isnan(mesh) and mesh < 0:
        failures.append(f"the URDF's collision meshes touch an obstacle ({-mesh * 1000:.2f} mm deep)")
    return Verdict(
        ok=not failures,
        failures=tuple(failures),
        certified_clearance=certificate.min_clearance_lower_bound,
        dense_clearance=dense,
        mesh_clearance=mesh,
        samples=len(all_q),
    )


def verify_files(scene_path: str | Path, result_path: str | Path) -> Verdict:
    """Verify the result file ``result_path`` against the scene file ``scene_path``."""
    scene = load_scene(scene_path)
    result = read_json(result_path, "result")
    if not isinstance(result, dict):
        raise SceneFormatError("result", str(result_path), "a result file is a JSON object")
    return verify_result(scene.to_problem(), result, scene.style)
