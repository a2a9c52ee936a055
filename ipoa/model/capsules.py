"""Capsules: the collision bodies of an arm.

A capsule is a segment ``a -> b`` fixed in a link's frame, swept by a ball of ``radius``.
The paper's two connecting rods are capsules whose radius is the scene's ``rod_radius``;
for URDF arms one capsule per link is fitted around the link's collision geometry.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InvalidInputError, UnknownNameError
from ..validation import check_number, check_vector, read_json

__all__ = ["Capsule", "load_capsules", "capsules_from_data", "check_unique_names"]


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
        if not isinstance(self.name, str) or not self.name:
            raise InvalidInputError("name", self.name, "a capsule's name must be a non-empty string")
        if not isinstance(self.frame, str) or not self.frame:
            raise InvalidInputError(f"capsules[{self.name}].frame", self.frame, "must be a non-empty string (a frame of the arm)")
        object.__setattr__(self, "a", check_vector(self.a, f"capsules[{self.name}].a", 3))
        object.__setattr__(self, "b", check_vector(self.b, f"capsules[{self.name}].b", 3))
        object.__setattr__(self, "radius", check_number(self.radius, f"capsules[{self.name}].radius", 0.0, unit="m"))

    @property
    def length(self) -> float:
        """Length of the axis segment [m]."""
        return float(np.linalg.norm(self.b - self.a))

    def to_data(self) -> dict[str, Any]:
        """The capsule as a JSON-ready dict (the format :func:`load_capsules` reads)."""
        return {"name": self.name, "frame": self.frame, "a": self.a.tolist(), "b": self.b.tolist(), "radius": self.radius}


def capsules_from_data(data: Any, source: str = "capsules") -> tuple[Capsule, ...]:
    """Capsules from a list of ``{"name", "frame", "a", "b", "radius"}`` objects (``radius``
    optional, default 0); ``source`` prefixes the field names in errors.
    """
    if not isinstance(data, (list, tuple)):
        raise InvalidInputError(
            source, data, 'must be a list of capsules such as {"name": "tool", "frame": "tool0", "a": [0, 0, 0], "b": [0, 0, 0.1], "radius": 0.02}'
        )
    capsules: list[Capsule] = []
    for i, entry in enumerate(data):
        field = f"{source}[{i}]"
        if not isinstance(entry, Mapping):
            raise InvalidInputError(field, entry, "a capsule is an object with name, frame, a, b, radius")
        unknown = sorted(set(entry) - set(_CAPSULE_KEYS))
        if unknown:
            raise UnknownNameError(f"{field}.{unknown[0]}", unknown[0], _CAPSULE_KEYS, "capsule key")
        missing = [k for k in _CAPSULE_KEYS[:-1] if k not in entry]
        if missing:
            raise InvalidInputError(f"{field}.{missing[0]}", None, f"a capsule needs {', '.join(missing)}")
        try:
            capsule = Capsule(entry["name"], entry["frame"], entry["a"], entry["b"], entry.get("radius", 0.0))
        except InvalidInputError as err:  # name the entry as the file does: source[i].key
            raise err.renamed(f"{field}.{err.field.rsplit('.', 1)[-1]}") from None
        capsules.append(capsule)
    check_unique_names(capsules, field=lambda k: f"{source}[{k}]")
    return tuple(capsules)


_CAPSULE_KEYS = ("name", "frame", "a", "b", "radius")


def check_unique_names(capsules: Sequence[Capsule], taken: Iterable[str] = (), field: Callable[[int], str] = lambda k: f"capsules[{k}]") -> None:
    """Refuse a capsule whose name another one (earlier in ``capsules``, or in ``taken``) has.

    Raises:
        InvalidInputError: Named ``field(k) + ".name"`` for the ``k``-th capsule.
    """
    seen = set(taken)
    for k, capsule in enumerate(capsules):
        if capsule.name in seen:
            raise InvalidInputError(f"{field(k)}.name", capsule.name, "another capsule has this name already; names must be unique")
        seen.add(capsule.name)


def load_capsules(path: str | Path) -> tuple[Capsule, ...]:
    """Read capsules from a JSON file: ``{"capsules": [{"name", "frame", "a", "b", "radius"}, ...]}``.

    Raises:
        InvalidInputError: The file is missing, not JSON, has other keys (or one twice), or
            a bad capsule; the field is prefixed with the file's name.
    """
    path = Path(path)
    data = read_json(path, "capsule file")
    if not isinstance(data, Mapping) or "capsules" not in data:
        raise InvalidInputError(f"{path.name}", data, 'a capsule file is {"capsules": [...]}')
    unknown = sorted(set(data) - {"capsules"})
    if unknown:
        raise UnknownNameError(f"{path.name}:{unknown[0]}", unknown[0], ["capsules"], "capsule file key")
    return capsules_from_data(data["capsules"], source=f"{path.name}:capsules")
