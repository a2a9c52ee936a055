"""Scene files (format 1): reading, checking, planning, and writing results.

The format is the public contract in ``docs/scene-format.md``. Reading is strict: an unknown
key, a wrong type, a value out of range or malformed JSON raises a
:class:`~ipoa.errors.SceneFormatError` (or another :class:`~ipoa.errors.InvalidInputError`)
naming the field and the value.

ipoa reads these optional keys beyond the contract's examples (format 1 allows new optional
keys): ``"floor"`` (``true`` for a floor at z = 0, or ``{"z": height}``), ``"style"``
(``"stop"`` or ``"through"``), ``"time_limit"`` (seconds), ``"samples_per_leg"``,
``"search_widening"`` (radians, see :func:`ipoa.planning.planner.search_box`) and ``"goal_pose"``
(``{"position": [x, y, z], "orientation": [qx, qy, qz, qw]}``, instead of ``goal``).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InvalidInputError, SceneFormatError, UnknownNameError, UnreachablePoseError
from ..model.arm import Arm
from ..model.obstacles import Floor, Obstacle, obstacle_from_data
from ..optimizers import get_backend
from ..planning.ik import goal_from_pose
from ..planning.planner import plan_with
from ..planning.problem import DEFAULT_SAMPLES_PER_LEG, Problem, check_samples_per_leg
from ..planning.result import Plan
from ..planning.settings import SEARCH_WIDENING, PlanSettings
from ..planning.trajectory import check_style
from ..robots.loading import load_arm
from ..validation import check_number, read_json, write_text

__all__ = ["Scene", "SCENE_FORMAT", "SCENE_KEYS", "load_scene", "scene_from_data", "write_result", "read_json"]

SCENE_FORMAT = 1
"""The scene format version this module reads and writes."""
SCENE_KEYS = (
    "format",
    "robot",
    "start",
    "goal",
    "obstacles",
    "rod_radius",
    "intermediate_points",
    "optimizer",
    "options",
    "seed",
    "floor",
    "style",
    "time_limit",
    "samples_per_leg",
    "goal_pose",
    "search_widening",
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
        settings: How to plan it: intermediate points, optimiser, options, seed, time limit
            and search widening, checked.
        floor: The floor, if switched on.
        style: ``"stop"`` or ``"through"``.
        samples_per_leg: Interpolation points per leg.
        source: Path of the file it was read from, if any.
    """

    arm: Arm
    start: np.ndarray
    goal: np.ndarray
    obstacles: tuple[Obstacle, ...]
    rod_radius: float = 0.0
    settings: PlanSettings = field(default_factory=PlanSettings)
    floor: Floor | None = None
    style: str = "stop"
    samples_per_leg: int = DEFAULT_SAMPLES_PER_LEG
    source: str | None = None

    @property
    def intermediate_points(self) -> int | str:
        """Integer >= 0 or ``"auto"``."""
        return self.settings.intermediate_points

    @property
    def optimizer(self) -> str:
        """``"cmaes"`` or ``"ga"``."""
        return self.settings.optimizer

    @property
    def seed(self) -> int:
        """Seed of the optimiser (and of the pose-goal solver)."""
        return self.settings.seed

    @property
    def time_limit(self) -> float | None:
        """Planning budget [s], or None."""
        return self.settings.time_limit

    @property
    def search_widening(self) -> float:
        """How far beyond its move's span a joint may go in the search [rad]."""
        return self.settings.search_widening

    def to_problem(self) -> Problem:
        """The planning problem of this scene (checks start and goal against the scene)."""
        return Problem(
            self.arm,
            self.start,
            self.goal,
            self.obstacles,
            self.rod_radius,
            self.floor,
            samples_per_leg=self.samples_per_leg,
            style=self.style,
        )

    def plan(self) -> Plan:
        """Plan this scene with its own settings."""
        return plan_with(self.to_problem(), self.settings)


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
    options = data.get("options", {})
    if "options" in data and not isinstance(options, Mapping):
        get_backend(data.get("optimizer", "cmaes"))  # an unknown name is named first
        raise InvalidInputError("options", options, "must be an object of optimiser settings")
    settings = PlanSettings(
        intermediate_points=data.get("intermediate_points", "auto"),
        optimizer=data.get("optimizer", "cmaes"),
        seed=data.get("seed", 0),
        options=options,
        time_limit=data.get("time_limit"),
        search_widening=data.get("search_widening", SEARCH_WIDENING),
    )
    floor = _floor(data.get("floor"))
    style = check_style(data.get("style", "stop"))
    samples = check_samples_per_leg(data.get("samples_per_leg", DEFAULT_SAMPLES_PER_LEG))
    if "goal_pose" in data:
        try:
            goal = goal_from_pose(arm, data["goal_pose"], start, obstacles, rod_radius, floor, seed=settings.seed)
        except UnreachablePoseError as err:
            raise UnreachablePoseError(f"goal_pose: {err}") from None
    else:
        goal = arm.check_configuration(_joint_list(data["goal"], "goal"), "goal")
    return Scene(
        arm=arm,
        start=start,
        goal=goal,
        obstacles=obstacles,
        rod_radius=rod_radius,
        settings=settings,
        floor=floor,
        style=style,
        samples_per_leg=samples,
        source=source,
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
    writes it to ``path`` unless that is None.
    """
    text = json.dumps(plan.to_result(dt), allow_nan=False)
    if path is not None:
        write_text(path, text + "\n", "path")
    return text
