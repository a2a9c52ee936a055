"""The planning problem: an arm, a scene, start and goal, and what the fitness weighs.

A :class:`Problem` is checked when it is built, so everything downstream can trust it:
joint counts, finite values inside the joint limits, positive radii, and start and goal
free of collision. It holds no optimiser settings; those are arguments of
:func:`ipoa.plan`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..collision.clearance import ClearanceModel
from ..collision.exact import ExactModel
from ..errors import CollisionError, InvalidInputError
from ..model.arm import Arm
from ..model.obstacles import Box, Cylinder, Floor, Obstacle, Sphere
from ..robots.loading import load_arm
from ..validation import check_integer, check_number, frozen_array
from .trajectory import check_style

__all__ = ["Problem", "DEFAULT_SAMPLES_PER_LEG", "MAX_SAMPLES_PER_LEG", "check_samples_per_leg"]

DEFAULT_SAMPLES_PER_LEG = 25
"""The paper's number of interpolation points per leg."""
MAX_SAMPLES_PER_LEG = 1000
"""Most interpolation points per leg (40x the paper's; a batch of candidates holds them all)."""


def check_samples_per_leg(value: object, field: str = "samples_per_leg") -> int:
    """``value`` as a number of interpolation points per leg (2 to ``MAX_SAMPLES_PER_LEG``), or a named error."""
    n = check_integer(value, field, 2)
    if n > MAX_SAMPLES_PER_LEG:
        raise InvalidInputError(field, value, f"must be an integer from 2 to {MAX_SAMPLES_PER_LEG}")
    return n


@dataclass(frozen=True, eq=False)
class Problem:
    """What to plan: move ``arm`` from ``start`` to ``goal`` among ``obstacles``.

    Attributes:
        arm: The arm, or the name of a built-in one (``"ipoa6"``, ``"ur5"``, ...).
        start: Start joint values [rad], one per chain joint.
        goal: Goal joint values [rad].
        obstacles: Spheres, boxes and cylinders in the world frame.
        rod_radius: The paper's rod radius [m] >= 0, added to every obstacle ("expansion
            radius"). For URDF arms, whose capsules have their own radii, it is an extra
            safety margin.
        floor: A floor (half-space below ``floor.height``) to keep clear of, or None.
        joint_weights: Weights of each joint's variation in the fitness (paper: equal);
            default all 1 [1/rad].
        path_weight: Weight of the end-effector path length in the fitness [1/m].
        samples_per_leg: Interpolation points per leg, both ends included (paper: 25).
        collision_density: Collisions are checked at this many times the interpolation
            points (1: at the paper's points; 4 lets rods pass obstacles ~4x closer, at
            ~3x the cost of a fitness evaluation).
        collision_weight: Penalty per metre of penetration, summed over samples and pairs
            [1/m].
        collision_offset: Penalty added once to any candidate that collides somewhere. By
            default (None) a bound on the largest ``J + w_L L`` any motion through the
            intermediate points can have, so every collision-free candidate ranks above
            every colliding one (a feasibility-first rule; both optimisers only use ranks).
        style: ``"stop"`` (rest at every intermediate point, the paper's) or ``"through"``
            (pass the intermediate points with continuous velocity and acceleration).
        exact: Use the exact level (:mod:`ipoa.collision.exact`: the URDF's own collision geometry
            wherever a capsule's clearance is small) in the start and goal checks, the
            fitness and the certificate. None (default): wherever the arm has one (URDF
            arms; not the paper arm, whose rods are its model); False: the capsules alone.
    """

    arm: Arm
    start: np.ndarray
    goal: np.ndarray
    obstacles: tuple[Obstacle, ...] = ()
    rod_radius: float = 0.0
    floor: Floor | None = None
    joint_weights: np.ndarray | None = None
    path_weight: float = 1.0
    samples_per_leg: int = DEFAULT_SAMPLES_PER_LEG
    collision_density: int = 1
    collision_weight: float = 100.0
    collision_offset: float | None = None
    style: str = "stop"
    exact: bool | None = None

    def __post_init__(self) -> None:
        arm = load_arm(self.arm) if not isinstance(self.arm, Arm) else self.arm
        object.__setattr__(self, "arm", arm)
        object.__setattr__(self, "start", arm.check_configuration(self.start, "start"))
        object.__setattr__(self, "goal", arm.check_configuration(self.goal, "goal"))
        if isinstance(self.obstacles, (str, bytes)) or not isinstance(self.obstacles, (Sequence, np.ndarray)):
            raise InvalidInputError("obstacles", self.obstacles, "must be a list of obstacles")
        for i, obstacle in enumerate(self.obstacles):
            if not isinstance(obstacle, (Sphere, Box, Cylinder)):
                raise InvalidInputError(f"obstacles[{i}]", obstacle, "must be a Sphere, Box or Cylinder")
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        taken = {c.name: f"the capsule {c.name!r}" for c in arm.capsules} | {"floor": "the floor"}
        for i, obstacle in enumerate(self.obstacles):
            label = obstacle.label(i)
            if label in taken:
                field, what = (f"obstacles[{i}].id", "it") if obstacle.id else (f"obstacles[{i}]", f"its default name {label!r}")
                raise InvalidInputError(
                    field,
                    label,
                    f"{what} is already the name of {taken[label]}: messages and clearance pairs would be ambiguous (give each obstacle its own id)",
                )
            taken[label] = f"obstacles[{i}]"
        object.__setattr__(self, "rod_radius", check_number(self.rod_radius, "rod_radius", 0.0))
        if self.floor is not None and not isinstance(self.floor, Floor):
            raise InvalidInputError("floor", self.floor, "must be a Floor or None")
        weights = np.ones(arm.dof) if self.joint_weights is None else frozen_array(self.joint_weights, "joint_weights").copy()
        if weights.shape != (arm.dof,) or not np.all(np.isfinite(weights)) or np.any(weights < 0):
            raise InvalidInputError("joint_weights", self.joint_weights, f"expected {arm.dof} finite weights >= 0")
        weights.setflags(write=False)
        object.__setattr__(self, "joint_weights", weights)
        object.__setattr__(self, "path_weight", check_number(self.path_weight, "path_weight", 0.0))
        object.__setattr__(self, "samples_per_leg", check_samples_per_leg(self.samples_per_leg))
        object.__setattr__(self, "collision_density", check_integer(self.collision_density, "collision_density", minimum=1))
        object.__setattr__(self, "collision_weight", check_number(self.collision_weight, "collision_weight", 0.0))
        if self.collision_offset is not None:
            object.__setattr__(self, "collision_offset", check_number(self.collision_offset, "collision_offset", 0.0))
        check_style(self.style)
        if self.exact is not None and not isinstance(self.exact, (bool, np.bool_)):
            raise InvalidInputError("exact", self.exact, "must be True, False or None (the exact level wherever the arm has one)")
        if self.exact and self.exact_model is None:
            raise InvalidInputError(
                "exact", self.exact, f"arm {arm.name!r} has no collision geometry inside its capsules: its capsules are its model"
            )
        for name in ("start", "goal"):
            self._check_free(name, getattr(self, name))

    def _check_free(self, name: str, q: np.ndarray) -> None:
        exact = self.exact_model
        clearances = self.clearance_model.compute_reference(q) if exact is None else exact.compute_reference(q)
        if clearances.size and clearances.min() < 0:
            k = int(np.argmin(clearances))
            pair = self.clearance_model.pairs[k]
            what = "self-collision" if pair.kind == "self" else "collision"
            if exact is not None and exact.covered_pairs[k]:
                detail = f"{exact.contact(q, k).describe()} (the link geometry itself, not only its capsule)"
            else:
                detail = f"{pair.body} and {pair.other} overlap by {-clearances[k] * 1000:.1f} mm"
            raise CollisionError(name, q, f"the {name} configuration is in {what}: {detail}")

    @cached_property
    def exact_model(self) -> ExactModel | None:
        """The exact level of this problem's pairs (:mod:`ipoa.collision.exact`), or None when it is
        off (``exact=False``) or the arm has none (the paper arm).
        """
        if self.exact is False:
            return None
        return ExactModel.for_model(self.clearance_model)

    @cached_property
    def clearance_model(self) -> ClearanceModel:
        """The clearances tracked for this problem (obstacles, floor, self-collision)."""
        return ClearanceModel(self.arm, self.obstacles, self.rod_radius, self.floor)

    @property
    def dof(self) -> int:
        """Number of joints."""
        return self.arm.dof

    def straight_line_points(self, n: int) -> np.ndarray:
        """``n`` points evenly spaced on the joint-space line from start to goal, shape ``(n, dof)``."""
        fractions = np.arange(1, n + 1) / (n + 1)
        return self.start + fractions[:, None] * (self.goal - self.start)
