"""The one exception tree of ipoa.

Every error ipoa raises on purpose is an :class:`IpoaError`. Errors about what the caller
passed in are :class:`InvalidInputError` and name the offending field and value, so the
CLI can print them as one line and exit with code 2. An unsolvable planning problem is
*not* an error: it is a :class:`~ipoa.planning.result.Plan` with ``success=False``.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

__all__ = [
    "IpoaError",
    "InvalidInputError",
    "UnknownNameError",
    "JointLimitError",
    "CollisionError",
    "SceneFormatError",
    "RobotLoadError",
    "UnreachablePoseError",
    "format_value",
]


def format_value(value: Any, max_chars: int = 80) -> str:
    """Render ``value`` for an error message, shortened to ``max_chars`` characters.

    Strings (file paths among them) may take four times as many: a path cut short names no
    file.
    """
    try:
        import numpy as np

        if isinstance(value, (np.ndarray, np.generic)):
            value = value.tolist()
    except ImportError:  # pragma: no cover - numpy is a hard dependency
        pass
    text = repr(value)
    limit = 4 * max_chars if isinstance(value, str) else max_chars
    if len(text) > limit:
        text = text[: limit - 3] + "..."
    return text


class IpoaError(Exception):
    """Base class of every error raised by ipoa."""


class InvalidInputError(IpoaError, ValueError):
    """A value given by the caller is not acceptable.

    Attributes:
        field: Dotted name of the offending input, e.g. ``"start"`` or ``"obstacles[1].radius"``.
        value: The offending value as given.
        reason: Why it is not acceptable.
    """

    def __init__(self, field: str, value: Any, reason: str) -> None:
        self.field = field
        self.value = value
        self.reason = reason
        super().__init__(f"{field}: {reason} (got {format_value(value)})")

    def renamed(self, field: str) -> InvalidInputError:
        """The same error (type, value and reason) about the input ``field``: for a check
        made by a component that does not know how its caller names the value, such as
        ``radius`` inside a scene's ``obstacles[2]``.
        """
        renamed = type(self).__new__(type(self))
        renamed.__dict__.update(self.__dict__)
        renamed.field = field
        renamed.args = (f"{field}: {self.reason} (got {format_value(self.value)})",)
        return renamed


class UnknownNameError(InvalidInputError):
    """A name (robot, optimiser, frame, option, key) is not one ipoa knows.

    Attributes:
        known: The names that would have been accepted.
    """

    def __init__(self, field: str, value: Any, known: Iterable[str], what: str = "name") -> None:
        self.known = tuple(known)
        listing = ", ".join(repr(k) for k in self.known) if self.known else "none"
        super().__init__(field, value, f"unknown {what}; known: {listing}")


class JointLimitError(InvalidInputError):
    """A configuration lies outside the arm's joint limits."""


class CollisionError(InvalidInputError):
    """A configuration given as start or goal is already in collision."""


class SceneFormatError(InvalidInputError):
    """A scene or result file is not valid JSON or not of the documented shape."""


class RobotLoadError(IpoaError):
    """A robot description (URDF, SRDF, capsule file) cannot be read or used.

    Attributes:
        path: The file that failed, when there is one.
    """

    def __init__(self, message: str, path: str | None = None) -> None:
        self.path = path
        super().__init__(message if path is None else f"{path}: {message}")


class UnreachablePoseError(IpoaError):
    """Inverse kinematics found no collision-free joint solution for a pose goal."""
