"""Arms by name or description: the built-in robots (cached) and the scene's robot objects
(``{"urdf": ...}`` or ``{"name": ...}``), with their errors named as the scene names them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..errors import InvalidInputError, UnknownNameError
from ..model.arm import Arm
from ..model.capsules import Capsule, load_capsules
from ..model.limits import KinematicLimits
from ..validation import check_number
from .builtin import builtin_robot, builtin_robot_names, example_robot_data_file, example_robot_data_package_dir, robots_dir
from .dh import load_dh_arm, rod_endpoints_in_link

__all__ = ["load_arm"]


def load_arm(robot: str | Mapping[str, Any] | Arm, base_dir: str | Path | None = None) -> Arm:
    """An arm from a built-in name, a robot description object, or an Arm (returned as is).

    Args:
        robot: ``"ipoa6"``, ``"ur5"``, ``"panda"``, ... (see
            :func:`ipoa.builtin_robot_names`); or ``{"urdf": PATH, "package_dirs":
            [...], "srdf": PATH, "tip": FRAME, "fixed": {JOINT: value}, "capsules": PATH}``;
            or ``{"name": BUILTIN, "fixed": {...}}``.
        base_dir: Folder that relative paths in ``robot`` are relative to.

    Raises:
        UnknownNameError: Unknown built-in name or key.
        InvalidInputError: A bad value or a missing file, named as the scene names it
            (``robot.urdf``, ``robot.tip``, ...; a capsule file's entries by file).
        RobotLoadError: A URDF or SRDF cannot be parsed, or has no collision geometry.
    """
    if isinstance(robot, Arm):
        return robot
    if isinstance(robot, str):
        return _load_builtin(robot, {})
    if isinstance(robot, Mapping):
        try:
            return _load_robot_object(robot, base_dir)
        except InvalidInputError as err:  # name the field as the scene file does: robot.<key>
            raise _robot_field(err) from None
    raise UnknownNameError("robot", robot, builtin_robot_names(), "robot")


def _robot_field(err: InvalidInputError) -> InvalidInputError:
    """``err`` with its field under ``robot.``, type kept; unchanged when it is there
    already or names a place in another file (``tool.json:capsules[0].radius``).
    """
    if err.field == "robot" or err.field.startswith("robot.") or ":" in err.field:
        return err
    return err.renamed(f"robot.{err.field}")


def _load_robot_object(robot: Mapping[str, Any], base_dir: str | Path | None) -> Arm:
    """:func:`load_arm` for a robot object (``{"urdf": ...}`` or ``{"name": ...}``)."""
    keys = set(robot)
    base = Path(base_dir) if base_dir is not None else Path.cwd()

    def resolve(value: Any, field: str, folder: bool = False) -> Path:
        if not isinstance(value, str) or not value:
            raise InvalidInputError(f"robot.{field}", value, f"must be a {'folder' if folder else 'file'} path")
        path = Path(value)
        path = path if path.is_absolute() else base / path
        if not folder and not path.is_file():  # package folders may list fallbacks that do not exist here
            raise InvalidInputError(f"robot.{field}", value, f"file not found (looked for {path})")
        return path

    def extra() -> tuple[Capsule, ...]:
        return load_capsules(resolve(robot["extra_capsules"], "extra_capsules")) if "extra_capsules" in robot else ()

    if "name" in robot:
        allowed = ["name", "fixed", "tip", "extra_capsules"]
        unknown = keys - set(allowed)
        if unknown:
            raise UnknownNameError("robot", sorted(unknown)[0], allowed, "key")
        try:
            arm = _load_builtin(robot["name"], robot)
        except UnknownNameError as err:
            raise (err.renamed("robot.name") if err.field == "robot" else err) from None
        added = extra()
        return arm.add_capsules(added) if added else arm
    if "urdf" in robot:
        allowed = ["urdf", "package_dirs", "srdf", "tip", "fixed", "capsules", "extra_capsules", "name"]
        unknown = keys - set(allowed)
        if unknown:
            raise UnknownNameError("robot", sorted(unknown)[0], allowed, "key")

        dirs = robot.get("package_dirs")
        if dirs is not None and not isinstance(dirs, list):
            raise InvalidInputError("robot.package_dirs", dirs, "must be a list of folders")
        capsules = None
        if "capsules" in robot:
            capsules = load_capsules(resolve(robot["capsules"], "capsules"))
        fixed = _check_fixed(robot.get("fixed"))
        return Arm.from_urdf(
            resolve(robot["urdf"], "urdf"),
            srdf=resolve(robot["srdf"], "srdf") if robot.get("srdf") is not None else None,
            package_dirs=None if dirs is None else [resolve(d, f"package_dirs[{i}]", folder=True) for i, d in enumerate(dirs)],
            tip=robot.get("tip"),
            fixed=fixed,
            capsules=capsules,
            name=robot.get("name"),
            extra_capsules=extra(),
        )
    raise InvalidInputError("robot", dict(robot), 'a robot object needs "urdf" (a path) or "name" (a built-in robot)')


def _check_fixed(fixed: Any) -> dict[str, float]:
    if fixed is None:
        return {}
    if not isinstance(fixed, Mapping):
        raise InvalidInputError("robot.fixed", fixed, "must map joint names to values")
    return {str(key): check_number(value, f"robot.fixed.{key}") for key, value in fixed.items()}


_BUILTIN_CACHE: dict[tuple[str, tuple[tuple[str, float], ...], str | None], Arm] = {}


def _load_builtin(name: Any, options: Mapping[str, Any]) -> Arm:
    entry = builtin_robot(name)
    fixed = _check_fixed(options.get("fixed"))
    tip = options.get("tip", entry.tip)
    key = (entry.name, tuple(sorted(fixed.items())), tip)
    if key in _BUILTIN_CACHE:
        return _BUILTIN_CACHE[key]
    if entry.source == "ipoa":
        folder = robots_dir()
        table = load_dh_arm(folder / f"{entry.name}.json")
        capsules = []
        for rod in table.rods:
            link, a, b = rod_endpoints_in_link(table, rod)
            capsules.append(Capsule(rod.name, link, a, b, 0.0))
        limits = KinematicLimits(
            velocity=[j.velocity for j in table.joints],
            acceleration=[j.acceleration for j in table.joints],
            jerk=[j.jerk for j in table.joints],
        )
        arm = Arm.from_urdf(folder / entry.urdf, tip=tip, fixed=fixed, capsules=capsules, limits=limits, name=entry.name)
    else:
        urdf = example_robot_data_file(entry.urdf)
        srdf = example_robot_data_file(entry.srdf) if entry.srdf else None
        arm = Arm.from_urdf(urdf, srdf=srdf, package_dirs=[example_robot_data_package_dir()], tip=tip, fixed=fixed, name=entry.name)
    arm = dataclasses.replace(arm, source=entry.name)
    _BUILTIN_CACHE[key] = arm
    return arm
