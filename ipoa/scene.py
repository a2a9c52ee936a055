"""Scene files (format 1): reading, checking, planning, and writing results.

The format is the public contract in ``docs/scene-format.md``. Reading is strict: an unknown
key, a wrong type, a value out of range or malformed JSON raises a
:class:`~ipoa.errors.SceneFormatError` (or another :class:`~ipoa.errors.InvalidInputError`)
naming the field and the value.

ipoa reads these optional keys beyond the contract's examples (format 1 allows new optional
keys): ``"floor"`` (``true`` for a floor at z = 0, or ``{"z": height}``), ``"style"``
(``"stop"`` or ``"through"``), ``"time_limit"`` (seconds), ``"samples_per_leg"``,
``"search_widening"`` (radians, see :func:`ipoa.planner.search_box`) and ``"goal_pose"``
(``{"position": [x, y, z], "orientation": [qx, qy, qz, qw]}``, instead of ``goal``).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .arm import Arm, load_arm
from .errors import InvalidInputError, SceneFormatError, UnknownNameError, UnreachablePoseError
from .obstacles import Floor, Obstacle, obstacle_from_data
from .optimizers import optimizer_names
from .plan import Plan
from .planner import SEARCH_WIDENING, check_intermediate_points, check_search_widening
from .problem import DEFAULT_SAMPLES_PER_LEG, Problem, check_samples_per_leg
from .validation import check_integer, check_number, check_positive, write_text

__all__ = ["Scene", "SCENE_FORMAT", "SCENE_KEYS", "load_scene", "scene_from_data", "write_result", "read_json"]

SCENE_FORMAT = 1
"""The scene format version this module reads and writes."""
SCENE_KEYS = (
    "format", "robot", "start", "goal", "obstacles", "rod_radius", "intermediate_points", "optimizer",
    "options", "seed", "floor", "style", "time_limit", "samples_per_leg", "goal_pose", "search_widening",
)
"""Every key a scene may have."""


@dataclass(frozen=True, eq=False)
class Scene:
    """A scene file, checked and with its robot loaded.

    Attributes:
        arm: The robot.
        start: Start joint values [rad].
        goal: Goal joint values [rad] (solved from ``goal_pose`` when the scene gives one).
        obstacles: The obstacles.
        rod_radius: Expansion / safety margin [m].
        intermediate_points: Integer >= 0 or ``"auto"``.
        optimizer: ``"cmaes"`` or ``"ga"``.
        options: Optimiser settings.
        seed: Seed of the optimiser.
        floor: The floor, if switched on.
        style: ``"stop"`` or ``"through"``.
        time_limit: Planning budget [s], or None.
        samples_per_leg: Interpolation points per leg.
        search_widening: How far beyond its move's span a joint may go in the search [rad].
        source: Path of the file it was read from, if any.
    """

    arm: Arm
    start: np.ndarray
    goal: np.ndarray
    obstacles: tuple[Obstacle, ...]
    rod_radius: float = 0.0
    intermediate_points: int | str = "auto"
    optimizer: str = "cmaes"
    options: Mapping[str, Any] = field(default_factory=dict)
    seed: int = 0
    floor: Floor | None = None
    style: str = "stop"
    time_limit: float | None = None
    samples_per_leg: int = 25
    search_widening: float = SEARCH_WIDENING
    source: str | None = None

    def to_problem(self) -> Problem:
        """The planning problem of this scene (checks start and goal against the scene)."""
        return Problem(
            self.arm, self.start, self.goal, self.obstacles, self.rod_radius, self.floor,
            samples_per_leg=self.samples_per_leg, style=self.style,
        )

    def plan(self) -> Plan:
        """Plan this scene with its own settings."""
        from .planner import plan

        return plan(
            self.to_problem(), intermediate_points=self.intermediate_points, optimizer=self.optimizer,
            seed=self.seed, options=self.options, time_limit=self.time_limit, search_widening=self.search_widening,
        )


def read_json(path: str | Path, what: str = "scene") -> Any:
    """Parse a JSON file, turning every failure into a one-line :class:`SceneFormatError`."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SceneFormatError(what, str(path), "file not found") from None
    except (OSError, UnicodeDecodeError) as err:
        raise SceneFormatError(what, str(path), f"cannot read the file: {err}") from None
    try:
        return json.loads(text, object_pairs_hook=_unique_keys)
    except _RepeatedKey as err:
        raise SceneFormatError(what, str(path), f"the key {err.key!r} is given twice in one object (which one is meant?)") from None
    except json.JSONDecodeError as err:
        raise SceneFormatError(what, str(path), f"malformed JSON at line {err.lineno}, column {err.colno}: {err.msg}") from None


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


def load_scene(path: str | Path) -> Scene:
    """Read and check a scene file; relative robot paths are relative to the file."""
    path = Path(path)
    data = read_json(path, "scene")
    return scene_from_data(data, base_dir=path.parent, source=str(path))


def _joint_list(value: Any, field: str) -> list[float]:
    if not isinstance(value, list) or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        raise InvalidInputError(field, value, "must be a list of joint values (numbers, radians)")
    return [float(v) for v in value]


def scene_from_data(data: Any, base_dir: str | Path | None = None, source: str | None = None) -> Scene:
    """Check a parsed scene (a dict) and build the :class:`Scene`.

    Raises:
        SceneFormatError: Not an object, wrong format number, unknown or missing key.
        InvalidInputError: A bad value (the field is named), including start or goal
            outside the joint limits.
    """
    if not isinstance(data, Mapping):
        raise SceneFormatError("scene", data, "a scene is a JSON object")
    for key in data:
        if key not in SCENE_KEYS:
            raise UnknownNameError(key, key, SCENE_KEYS, "scene key")
    fmt = data.get("format", SCENE_FORMAT)
    if fmt != SCENE_FORMAT or isinstance(fmt, bool):
        raise SceneFormatError("format", fmt, f"this planner reads scene format {SCENE_FORMAT}")
    for key in ("robot", "start"):
        if key not in data:
            raise SceneFormatError(key, None, "missing (a scene needs robot, start and goal)")
    if "goal" not in data and "goal_pose" not in data:
        raise SceneFormatError("goal", None, "missing (a scene needs robot, start and goal or goal_pose)")
    if "goal" in data and "goal_pose" in data:
        raise SceneFormatError("goal_pose", data["goal_pose"], "give either goal or goal_pose, not both")
    arm = load_arm(data["robot"], base_dir=base_dir)
    start = arm.check_configuration(_joint_list(data["start"], "start"), "start")
    obstacles_data = data.get("obstacles", [])
    if not isinstance(obstacles_data, list):
        raise InvalidInputError("obstacles", obstacles_data, "must be a list")
    obstacles = tuple(obstacle_from_data(o, f"obstacles[{i}]") for i, o in enumerate(obstacles_data))
    rod_radius = check_number(data.get("rod_radius", 0.0), "rod_radius", 0.0, unit="m")
    n = check_intermediate_points(data.get("intermediate_points", "auto"))
    optimizer = data.get("optimizer", "cmaes")
    if optimizer not in optimizer_names():
        raise UnknownNameError("optimizer", optimizer, optimizer_names(), "optimizer")
    options = data.get("options", {})
    if not isinstance(options, Mapping):
        raise InvalidInputError("options", options, "must be an object of optimiser settings")
    from .optimizers.base import parse_options
    from .planner import _OPTION_TYPES

    parse_options(_OPTION_TYPES[optimizer], options, optimizer)  # unknown option names fail here
    seed = check_integer(data.get("seed", 0), "seed")
    floor = _floor(data.get("floor"))
    style = data.get("style", "stop")
    from .trajectory import STYLES

    if style not in STYLES:
        raise UnknownNameError("style", style, STYLES, "trajectory style")
    time_limit = data.get("time_limit")
    if time_limit is not None:
        time_limit = check_positive(time_limit, "time_limit", unit="s")
    samples = check_samples_per_leg(data.get("samples_per_leg", DEFAULT_SAMPLES_PER_LEG))
    widening = check_search_widening(data.get("search_widening", SEARCH_WIDENING))
    if "goal_pose" in data:
        from .ik import goal_from_pose

        try:
            goal = goal_from_pose(arm, data["goal_pose"], start, obstacles, rod_radius, floor, seed=seed)
        except UnreachablePoseError as err:
            raise UnreachablePoseError(f"goal_pose: {err}") from None
    else:
        goal = arm.check_configuration(_joint_list(data["goal"], "goal"), "goal")
    return Scene(
        arm=arm, start=start, goal=goal, obstacles=obstacles, rod_radius=rod_radius,
        intermediate_points=n, optimizer=optimizer, options=dict(options), seed=seed, floor=floor,
        style=style, time_limit=time_limit, samples_per_leg=samples, search_widening=widening, source=source,
    )


def _floor(value: Any) -> Floor | None:
    if value is None or value is False:
        return None
    if value is True:
        return Floor(0.0)
    if isinstance(value, Mapping):
        unknown = set(value) - {"z"}
        if unknown:
            raise UnknownNameError("floor", sorted(unknown)[0], ["z"], "key")
        try:
            return Floor(value.get("z", 0.0))
        except InvalidInputError as err:
            raise err.renamed("floor.z") from None
    raise InvalidInputError("floor", value, 'must be true, false or {"z": height}')


def write_result(plan: Plan, path: str | Path | None, dt: float = 0.01) -> str:
    """Serialise ``plan`` as a result file (``docs/scene-format.md``); returns the JSON text and
    writes it to ``path`` unless that is None."""
    text = json.dumps(plan.to_result(dt), allow_nan=False)
    if path is not None:
        write_text(path, text + "\n", "path")
    return text
