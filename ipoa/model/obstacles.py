"""Obstacles: spheres, boxes and cylinders (the primitives of MoveIt planning scenes), and a floor.

Positions are in the robot's base (world) frame [m]; orientations are unit quaternions in
ROS/MoveIt order ``(x, y, z, w)``. Each obstacle can build its Coal geometry, the exact
reference for distances.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import coal
import numpy as np

from ..errors import InvalidInputError, UnknownNameError
from ..validation import check_number, check_positive, check_vector

__all__ = [
    "Sphere",
    "Box",
    "Cylinder",
    "Floor",
    "Obstacle",
    "OBSTACLE_TYPES",
    "obstacle_from_data",
    "quaternion_to_matrix",
    "unit_quaternion",
]


def _vector(value: Any, field: str, n: int = 3) -> np.ndarray:
    return check_vector(value, field, n)


def _positive(value: Any, field: str) -> float:
    return check_positive(value, field, unit="m")


def quaternion_to_matrix(quaternion: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion given as ``(x, y, z, w)``."""
    x, y, z, w = quaternion
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


_QUATERNION_NORM_TOLERANCE = 1e-3
"""How far from 1 a quaternion's norm may be (it is then normalised): files written with 4
decimals, as MoveIt's and hand-made ones often are, are off by up to ~1e-4."""


def _orientation(value: Any, field: str) -> np.ndarray:
    if value is None:
        q = np.array([0.0, 0.0, 0.0, 1.0])
        q.setflags(write=False)
        return q
    return unit_quaternion(value, field)


def unit_quaternion(value: Any, field: str) -> np.ndarray:
    """``value`` as a unit quaternion ``(x, y, z, w)``, read-only: four finite numbers whose
    norm is within ``_QUATERNION_NORM_TOLERANCE`` of 1, normalised.
    """
    q = _vector(value, field, 4)
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > _QUATERNION_NORM_TOLERANCE:
        raise InvalidInputError(field, value, f"must be a unit quaternion (x, y, z, w); its norm is {norm:.6g}")
    q = q / norm
    q.setflags(write=False)
    return q


class _Base:
    id: str | None

    def label(self, index: int) -> str:
        """Name used in messages and metrics: the ``id``, else ``"<type><index>"``."""
        return self.id if self.id else f"{self.type}{index}"

    @property
    def transform(self) -> coal.Transform3s:
        """Pose of the obstacle's Coal geometry."""
        rotation = quaternion_to_matrix(getattr(self, "orientation", np.array([0.0, 0.0, 0.0, 1.0])))
        return coal.Transform3s(rotation, np.array(self.center, dtype=float))

    @property
    def rotation(self) -> np.ndarray:
        """Rotation matrix of the obstacle's frame in the world frame."""
        return quaternion_to_matrix(getattr(self, "orientation", np.array([0.0, 0.0, 0.0, 1.0])))


@dataclass(frozen=True, eq=False)
class Sphere(_Base):
    """A sphere. ``center`` [m], ``radius`` [m] > 0."""

    center: np.ndarray
    radius: float
    id: str | None = None
    type = "sphere"

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vector(self.center, "center"))
        object.__setattr__(self, "radius", _positive(self.radius, "radius"))

    @property
    def bounding_radius(self) -> float:
        """Radius of a ball around ``center`` that holds the obstacle [m]."""
        return self.radius

    def to_coal(self) -> coal.CollisionGeometry:
        """Coal geometry, centred on its frame."""
        return coal.Sphere(self.radius)

    def to_data(self) -> dict[str, Any]:
        """Scene-file form."""
        out: dict[str, Any] = {"type": "sphere", "center": self.center.tolist(), "radius": self.radius}
        if self.id:
            out["id"] = self.id
        return out


@dataclass(frozen=True, eq=False)
class Box(_Base):
    """A box. ``center`` [m], full edge lengths ``size`` [m] > 0, ``orientation`` (x, y, z, w)."""

    center: np.ndarray
    size: np.ndarray
    orientation: np.ndarray | None = None
    id: str | None = None
    type = "box"

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vector(self.center, "center"))
        size = _vector(self.size, "size")
        for i, s in enumerate(size):
            _positive(float(s), f"size[{i}]")
        object.__setattr__(self, "size", size)
        object.__setattr__(self, "orientation", _orientation(self.orientation, "orientation"))

    @property
    def bounding_radius(self) -> float:
        """Radius of a ball around ``center`` that holds the obstacle [m]."""
        return 0.5 * float(np.linalg.norm(self.size))

    def to_coal(self) -> coal.CollisionGeometry:
        """Coal geometry, centred on its frame."""
        return coal.Box(*self.size)

    def to_data(self) -> dict[str, Any]:
        """Scene-file form."""
        out: dict[str, Any] = {"type": "box", "center": self.center.tolist(), "size": self.size.tolist(), "orientation": self.orientation.tolist()}
        if self.id:
            out["id"] = self.id
        return out


@dataclass(frozen=True, eq=False)
class Cylinder(_Base):
    """A solid cylinder with its axis along local z. ``center`` [m], ``radius`` [m],
    full ``length`` [m], ``orientation`` (x, y, z, w).
    """

    center: np.ndarray
    radius: float
    length: float
    orientation: np.ndarray | None = None
    id: str | None = None
    type = "cylinder"

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vector(self.center, "center"))
        object.__setattr__(self, "radius", _positive(self.radius, "radius"))
        object.__setattr__(self, "length", _positive(self.length, "length"))
        object.__setattr__(self, "orientation", _orientation(self.orientation, "orientation"))

    @property
    def bounding_radius(self) -> float:
        """Radius of a ball around ``center`` that holds the obstacle [m]."""
        return math.hypot(self.radius, 0.5 * self.length)

    def to_coal(self) -> coal.CollisionGeometry:
        """Coal geometry, centred on its frame."""
        return coal.Cylinder(self.radius, self.length)

    def to_data(self) -> dict[str, Any]:
        """Scene-file form."""
        out: dict[str, Any] = {
            "type": "cylinder",
            "center": self.center.tolist(),
            "radius": self.radius,
            "length": self.length,
            "orientation": self.orientation.tolist(),
        }
        if self.id:
            out["id"] = self.id
        return out


@dataclass(frozen=True)
class Floor:
    """The half-space ``z <= height`` below the robot [m]."""

    height: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "height", check_number(self.height, "height", unit="m"))

    id = "floor"
    type = "floor"

    def label(self, index: int = 0) -> str:
        """Name used in messages and metrics."""
        return "floor"

    def to_coal(self) -> coal.CollisionGeometry:
        """Coal half-space ``z <= height``."""
        return coal.Halfspace(np.array([0.0, 0.0, 1.0]), self.height)

    @property
    def transform(self) -> coal.Transform3s:
        """Identity: the half-space is given in world coordinates."""
        return coal.Transform3s()


Obstacle = Sphere | Box | Cylinder
OBSTACLE_TYPES: dict[str, type] = {"sphere": Sphere, "box": Box, "cylinder": Cylinder}
_KEYS = {
    "sphere": ("type", "center", "radius", "id"),
    "box": ("type", "center", "size", "orientation", "id"),
    "cylinder": ("type", "center", "radius", "length", "orientation", "id"),
}


def obstacle_from_data(data: Any, field: str = "obstacle") -> Obstacle:
    """An obstacle from its scene-file form (see ``docs/scene-format.md``).

    Raises:
        InvalidInputError: Unknown type or key, missing key, or a bad value; ``field``
            prefixes the name of the offending entry (e.g. ``obstacles[2].radius``).
    """
    if not isinstance(data, Mapping):
        raise InvalidInputError(field, data, 'an obstacle is an object such as {"type": "sphere", "center": [x, y, z], "radius": r}')
    kind = data.get("type")
    if kind not in OBSTACLE_TYPES:
        raise UnknownNameError(f"{field}.type", kind, OBSTACLE_TYPES, "obstacle type")
    allowed = _KEYS[kind]
    for key in data:
        if key not in allowed:
            raise UnknownNameError(f"{field}.{key}", key, allowed, f"key for a {kind}")
    missing = [k for k in allowed if k not in data and k not in ("id", "orientation")]
    if missing:
        raise InvalidInputError(f"{field}.{missing[0]}", None, f"a {kind} needs {', '.join(missing)}")
    obstacle_id = data.get("id")
    if obstacle_id is not None and not isinstance(obstacle_id, str):
        raise InvalidInputError(f"{field}.id", obstacle_id, "must be a string")
    kwargs = {k: v for k, v in data.items() if k != "type"}
    try:
        return OBSTACLE_TYPES[kind](**kwargs)
    except InvalidInputError as err:
        raise err.renamed(f"{field}.{err.field}") from None
