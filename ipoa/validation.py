"""Checking values that come from users: numbers, integers, vectors and arrays.

Every failure is an :class:`~ipoa.errors.InvalidInputError` that names the field and the
value; booleans and strings are never taken for numbers.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InvalidInputError, SceneFormatError

__all__ = ["is_number", "check_number", "check_positive", "check_integer", "check_vector", "frozen_array", "check_output_path", "write_text"]


def is_number(value: Any) -> bool:
    """A real number (Python or numpy), not a boolean."""
    return not isinstance(value, (bool, np.bool_)) and isinstance(value, (int, float, np.integer, np.floating))


def _unit(unit: str) -> str:
    return f" [{unit}]" if unit else ""


def check_number(value: Any, field: str, minimum: float | None = None, strict: bool = False, unit: str = "") -> float:
    """A finite number, optionally ``>= minimum`` (``> minimum`` if ``strict``)."""
    if not is_number(value):
        raise InvalidInputError(field, value, f"must be a number{_unit(unit)}")
    number = float(value)
    if not math.isfinite(number):
        raise InvalidInputError(field, value, f"must be a finite number{_unit(unit)}")
    if minimum is not None and (number <= minimum if strict else number < minimum):
        raise InvalidInputError(field, value, f"must be {'>' if strict else '>='} {minimum:g}{_unit(unit)}")
    return number


def check_positive(value: Any, field: str, unit: str = "") -> float:
    """A finite number > 0."""
    if not is_number(value) or not math.isfinite(float(value)) or float(value) <= 0:
        raise InvalidInputError(field, value, f"must be a finite number > 0{_unit(unit)}")
    return float(value)


def check_integer(value: Any, field: str, minimum: int | None = None) -> int:
    """An integer (not a boolean, not a float), optionally ``>= minimum``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise InvalidInputError(field, value, "must be an integer")
    if minimum is not None and value < minimum:
        raise InvalidInputError(field, value, f"must be an integer >= {minimum}")
    return int(value)


def check_vector(value: Any, field: str, n: int) -> np.ndarray:
    """A read-only float vector of ``n`` finite numbers; ``field[i]`` names a bad entry."""
    if isinstance(value, np.ndarray):
        items = list(value.ravel()) if value.shape == (n,) else None
    elif isinstance(value, Sequence) and not isinstance(value, (str, bytes)):
        items = list(value) if len(value) == n else None
    else:
        items = None
    if items is None or not all(is_number(v) for v in items):
        raise InvalidInputError(field, value, f"expected a list of {n} numbers")
    array = np.array([float(v) for v in items])
    bad = np.flatnonzero(~np.isfinite(array))
    if bad.size:
        raise InvalidInputError(f"{field}[{bad[0]}]", items[bad[0]], "must be a finite number")
    array.setflags(write=False)
    return array


def frozen_array(values: Any, field: str, shape: tuple[int, ...] | None = None, finite: bool = False) -> np.ndarray:
    """A read-only float copy of ``values``, optionally of a given shape and all finite."""
    try:
        array = np.array(values, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInputError(field, values, "expected numbers") from None
    if shape is not None and array.shape != shape:
        raise InvalidInputError(field, values, f"expected shape {shape}")
    if finite and not np.all(np.isfinite(array)):
        raise InvalidInputError(field, values, "expected finite numbers")
    array.setflags(write=False)
    return array


def check_output_path(path: str | os.PathLike[str], field: str) -> Path:
    """``path`` as a file that can be written: not a folder, in a folder that exists."""
    path = Path(path)
    if path.is_dir():
        raise InvalidInputError(field, str(path), "is a folder; give the path of a file to write")
    if not path.parent.is_dir():
        raise InvalidInputError(field, str(path), f"its folder {str(path.parent)!r} does not exist")
    return path


def write_text(path: str | os.PathLike[str], text: str, field: str) -> Path:
    """Write ``text`` to ``path`` (checked by :func:`check_output_path`); an operating
    system's refusal (permissions, a full disk) is an error naming ``field``.
    """
    path = check_output_path(path, field)
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as err:
        raise InvalidInputError(field, str(path), f"cannot write the file: {err.strerror or err}") from None
    return path


def read_json(path: str | Path, what: str = "scene") -> Any:
    """Parse a JSON file, turning every failure into a one-line :class:`SceneFormatError`."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SceneFormatError(what, str(path), "file not found") from None
    except (OSError, UnicodeDecodeError) as err:
        raise SceneFormatError(what, str(path), f"cannot read the file: {err}") from None
    return parse_json(text, what, str(path))


def parse_json(text: str, what: str, where: str, line: int | None = None) -> Any:
    """``text`` as JSON, refusing a key given twice (``json`` would keep the last silently).

    Args:
        text: The JSON text.
        what: What it is, for errors (``"scene"``).
        where: Where it comes from, for errors (a path, ``path:line``).
        line: The file's line ``text`` is (one line of a JSON-lines file), or None: the
            line of the error within ``text``.

    Raises:
        SceneFormatError: Malformed JSON, or a key given twice in one object.
    """
    try:
        return json.loads(text, object_pairs_hook=_unique_keys)
    except _RepeatedKey as err:
        raise SceneFormatError(what, where, f"the key {err.key!r} is given twice in one object (which one is meant?)") from None
    except json.JSONDecodeError as err:
        raise SceneFormatError(what, where, f"malformed JSON at line {line or err.lineno}, column {err.colno}: {err.msg}") from None


class _RepeatedKey(Exception):
    def __init__(self, key: str) -> None:
        self.key = key


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """A JSON object, refusing a key given twice (``json`` would keep the last silently)."""
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _RepeatedKey(key)
        out[key] = value
    return out


def make_rng(seed: int | np.random.Generator) -> np.random.Generator:
    """A generator from a seed, any 64-bit integer (or the generator itself); never the
    global state.
    """
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise InvalidInputError("seed", seed, "must be an integer")
    seed = int(seed)
    if not -(2**63) <= seed < 2**63:
        raise InvalidInputError("seed", seed, "must be a 64-bit integer (from -2**63 to 2**63 - 1)")
    # numpy takes non-negative seeds: a negative one is read as its unsigned 64-bit twin,
    # which no non-negative 64-bit seed shares, so every seed has a stream of its own.
    return np.random.default_rng(seed if seed >= 0 else seed + 2**64)
