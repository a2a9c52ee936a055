"""Capsules: the collision bodies of an arm.

A capsule is a segment ``a -> b`` fixed in a link's frame, swept by a ball of ``radius``.
The paper's two connecting rods are capsules whose radius is the scene's ``rod_radius``;
for URDF arms one capsule per link is fitted around the link's collision geometry.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InvalidInputError, RobotLoadError
from .validation import frozen_array

__all__ = ["Capsule", "load_capsules", "capsules_from_data"]


@dataclass(frozen=True, eq=False)
class Capsule:
    """A capsule rigidly attached to a frame of the arm.

    Attributes:
        name: Unique name (used in messages, metrics and certificates).
        frame: Name of the Pinocchio frame (usually a link) it is fixed to.
        a: Start of the axis segment in that frame [m].
        b: End of the axis segment in that frame [m].
        radius: Radius [m], >= 0 (0 is a bare segment).
    """

    name: str
    frame: str
    a: np.ndarray
    b: np.ndarray
    radius: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "a", frozen_array(self.a, f"capsules[{self.name}].a", (3,), finite=True))
        object.__setattr__(self, "b", frozen_array(self.b, f"capsules[{self.name}].b", (3,), finite=True))
        radius = float(self.radius)
        if not math.isfinite(radius) or radius < 0:
            raise InvalidInputError(f"capsules[{self.name}].radius", self.radius, "must be a finite number >= 0")
        object.__setattr__(self, "radius", radius)

    @property
    def length(self) -> float:
        """Length of the axis segment [m]."""
        return float(np.linalg.norm(self.b - self.a))

    def to_data(self) -> dict[str, Any]:
        """The capsule as a JSON-ready dict (the format :func:`load_capsules` reads)."""
        return {"name": self.name, "frame": self.frame, "a": self.a.tolist(), "b": self.b.tolist(), "radius": self.radius}


def capsules_from_data(data: Iterable[Mapping[str, Any]], source: str = "capsules") -> tuple[Capsule, ...]:
    """Capsules from a list of ``{"name", "frame", "a", "b", "radius"}`` dicts."""
    capsules = []
    for i, entry in enumerate(data):
        if not isinstance(entry, Mapping):
            raise InvalidInputError(f"{source}[{i}]", entry, "a capsule is an object with name, frame, a, b, radius")
        unknown = set(entry) - {"name", "frame", "a", "b", "radius"}
        if unknown:
            raise InvalidInputError(f"{source}[{i}]", sorted(unknown), "unknown keys; a capsule has name, frame, a, b, radius")
        try:
            capsules.append(
                Capsule(str(entry["name"]), str(entry["frame"]), entry["a"], entry["b"], float(entry.get("radius", 0.0)))
            )
        except KeyError as err:
            raise InvalidInputError(f"{source}[{i}]", dict(entry), f"missing key {err}") from None
        except (TypeError, ValueError) as err:
            if isinstance(err, InvalidInputError):
                raise
            raise InvalidInputError(f"{source}[{i}]", dict(entry), str(err)) from None
    names = [c.name for c in capsules]
    if len(set(names)) != len(names):
        raise InvalidInputError(source, names, "capsule names must be unique")
    return tuple(capsules)


def load_capsules(path: str | Path) -> tuple[Capsule, ...]:
    """Read capsules from a JSON file: ``{"capsules": [{"name", "frame", "a", "b", "radius"}, ...]}``."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise RobotLoadError(f"cannot read capsule file: {err}", str(path)) from err
    if not isinstance(data, Mapping) or "capsules" not in data:
        raise RobotLoadError('a capsule file is {"capsules": [...]}', str(path))
    return capsules_from_data(data["capsules"], source=f"{path.name}:capsules")

