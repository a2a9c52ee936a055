"""Joint kinematic limits: velocity, acceleration and jerk bounds per joint."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInputError
from ..validation import frozen_array

__all__ = ["DEFAULT_ACCELERATION_RATIO", "DEFAULT_JERK_RATIO", "KinematicLimits"]

DEFAULT_ACCELERATION_RATIO = 2.0
"""Default acceleration limit per unit of velocity limit [1/s] when the robot gives none."""


DEFAULT_JERK_RATIO = 10.0
"""Default jerk limit per unit of acceleration limit [1/s] when the robot gives none."""


@dataclass(frozen=True, eq=False)
class KinematicLimits:
    """Per-joint limits on the magnitude of velocity, acceleration and jerk.

    Attributes:
        velocity: [rad/s] (or [m/s] for prismatic joints).
        acceleration: [rad/s^2].
        jerk: [rad/s^3].
    """

    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray

    def __post_init__(self) -> None:
        for name in ("velocity", "acceleration", "jerk"):
            array = frozen_array(getattr(self, name), f"limits.{name}")
            if array.ndim != 1 or not np.all(np.isfinite(array)) or not np.all(array > 0):
                raise InvalidInputError(f"limits.{name}", array, "must be finite and > 0 for every joint")
            object.__setattr__(self, name, array)
        if not (self.velocity.shape == self.acceleration.shape == self.jerk.shape):
            raise InvalidInputError("limits", (self.velocity.shape, self.acceleration.shape, self.jerk.shape), "one value per joint each")

    @classmethod
    def from_velocity(
        cls, velocity: np.ndarray, acceleration_ratio: float = DEFAULT_ACCELERATION_RATIO, jerk_ratio: float = DEFAULT_JERK_RATIO
    ) -> KinematicLimits:
        """Limits derived from velocity limits alone: ``a = ratio * v``, ``j = ratio * a``."""
        velocity = np.asarray(velocity, dtype=float)
        acceleration = acceleration_ratio * velocity
        return cls(velocity, acceleration, jerk_ratio * acceleration)
