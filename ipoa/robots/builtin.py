"""The built-in robots: the paper's arm from ``robots/`` and the arms of example-robot-data.

``ipoa6`` is described by a D-H table (``robots/ipoa6.json``); its URDF
(``robots/ipoa6.urdf``) is generated from it by :func:`generate_builtin_robots` (CLI:
``ipoa robots``) and committed, and a test fails when the two disagree.

The example-robot-data arms are located through the installed distribution's file list
(``importlib.metadata``), so no site-packages path is assumed.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from ..errors import RobotLoadError, UnknownNameError
from .dh import generate_urdf, load_dh_arm

__all__ = [
    "BuiltinRobot",
    "BUILTIN_ROBOTS",
    "builtin_robot_names",
    "robots_dir",
    "example_robot_data_file",
    "generate_builtin_robots",
]


@dataclass(frozen=True)
class BuiltinRobot:
    """Where a built-in robot's files are.

    Attributes:
        name: The name scenes and the API use.
        urdf: URDF path: relative to ``robots/`` for ``source="ipoa"``, else the path inside
            example-robot-data's ``robots/`` folder.
        srdf: SRDF path in the same convention, or None.
        source: ``"ipoa"`` (this package) or ``"example-robot-data"``.
        tip: The tip frame (end-effector point), or None for the default rule.
        description: One line for listings.
    """

    name: str
    urdf: str
    srdf: str | None
    source: str
    tip: str | None
    description: str


BUILTIN_ROBOTS: dict[str, BuiltinRobot] = {
    r.name: r
    for r in (
        BuiltinRobot(
            "ipoa6", "ipoa6.urdf", None, "ipoa", "ee_link", "the paper's arm: zero-offset PUMA-560-type 6R (D-H table in robots/ipoa6.json)"
        ),
        BuiltinRobot(
            "ur3", "ur_description/urdf/ur3_robot.urdf", "ur_description/srdf/ur3_gripper.srdf", "example-robot-data", "tool0", "Universal Robots UR3"
        ),
        BuiltinRobot(
            "ur5", "ur_description/urdf/ur5_robot.urdf", "ur_description/srdf/ur5.srdf", "example-robot-data", "tool0", "Universal Robots UR5"
        ),
        BuiltinRobot("ur10", "ur_description/urdf/ur10_robot.urdf", None, "example-robot-data", "tool0", "Universal Robots UR10"),
        BuiltinRobot(
            "panda",
            "panda_description/urdf/panda.urdf",
            "panda_description/srdf/panda.srdf",
            "example-robot-data",
            "panda_hand_tcp",
            "Franka Emika Panda (fingers held fixed)",
        ),
        BuiltinRobot("xarm7", "xarm_description/urdf/xarm7.urdf", "xarm_description/srdf/xarm7.srdf", "example-robot-data", None, "UFactory xArm 7"),
        BuiltinRobot(
            "z1",
            "z1_description/urdf/z1.urdf",
            "z1_description/srdf/z1.srdf",
            "example-robot-data",
            "gripperStator",
            "Unitree Z1 (gripper held fixed)",
        ),
    )
}


def builtin_robot_names() -> tuple[str, ...]:
    """Names accepted wherever a built-in robot can be named."""
    return tuple(BUILTIN_ROBOTS)


def robots_dir() -> Path:
    """The folder holding ipoa's own robot files.

    In a source checkout (or an editable install) that is the top-level ``robots/``; an
    installed wheel carries the same files as ``ipoa/robot_data``.
    """
    package = Path(__file__).resolve().parents[1]  # the ipoa package folder
    for candidate in (package / "robot_data", package.parent / "robots"):
        if (candidate / "ipoa6.json").is_file():
            return candidate
    raise RobotLoadError("ipoa's robot files are missing from this installation (reinstall ipoa)", str(package / "robot_data"))


@lru_cache(maxsize=1)
def _example_robot_data_root() -> Path:
    # importlib.metadata costs tens of ms to import; only the example-robot-data arms need it.
    import importlib.metadata

    try:
        files = importlib.metadata.files("example-robot-data")
    except importlib.metadata.PackageNotFoundError as err:
        raise RobotLoadError("the package example-robot-data is not installed (pip install example-robot-data)") from err
    marker = "/share/example-robot-data/robots/"
    for entry in files or ():
        text = str(entry).replace("\\", "/")
        if marker in text and text.endswith(".urdf"):
            located = Path(entry.locate())
            root = str(located).replace("\\", "/")
            return Path(root[: root.index(marker) + len(marker)])
    raise RobotLoadError("example-robot-data is installed but lists no robots/ folder")


def example_robot_data_file(relative: str) -> Path:
    """Absolute path of ``relative`` inside example-robot-data's ``robots/`` folder."""
    path = _example_robot_data_root() / relative
    if not path.is_file():
        raise RobotLoadError("not found in example-robot-data", str(path))
    return path


def example_robot_data_package_dir() -> Path:
    """The folder to pass as a ``package_dirs`` entry for ``package://`` mesh paths.

    The URDFs name meshes ``package://example-robot-data/robots/...``, so it is the
    ``share`` folder two levels above ``robots/``.
    """
    return _example_robot_data_root().parent.parent


def builtin_robot(name: str) -> BuiltinRobot:
    """The entry of a built-in robot, or an error listing the known names."""
    try:
        return BUILTIN_ROBOTS[name]
    except (KeyError, TypeError):
        raise UnknownNameError("robot", name, builtin_robot_names(), "robot") from None


def generate_builtin_robots(out_dir: str | Path | None = None) -> list[Path]:
    """(Re)generate the URDF of every D-H robot in ``robots/``.

    Args:
        out_dir: Where to write; default the checkout's ``robots/`` folder (for an installed
            package, ``./robots``).

    Returns:
        The files written.
    """
    source = robots_dir()
    if out_dir is not None:
        target = Path(out_dir)
    elif source.name == "robots":  # a source checkout (or an editable install): robots/ itself
        target = source
    else:  # an installed wheel: never write into site-packages
        target = Path.cwd() / "robots"
    target.mkdir(parents=True, exist_ok=True)
    written = []
    for table in sorted(source.glob("*.json")):
        if "joints" not in json.loads(table.read_text()):
            continue
        arm = load_dh_arm(table)
        path = target / f"{arm.name}.urdf"
        path.write_text(generate_urdf(arm))
        written.append(path)
    return written
