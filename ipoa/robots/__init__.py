"""The robots ipoa knows by name, and arms from a scene's robot description.

- :mod:`.builtin`: the table of built-in arms (the paper arm, whose URDF ships in ipoa, and
  the arms of example-robot-data) and where their files are;
- :mod:`.dh`: the paper arm's D-H table and the URDF generated from it;
- :mod:`.loading`: :func:`load_arm`, an :class:`~ipoa.model.arm.Arm` from a built-in name or
  a robot object (``{"urdf": ...}`` or ``{"name": ...}``), built-ins cached.
"""

from .builtin import (
    BUILTIN_ROBOTS,
    BuiltinRobot,
    builtin_robot,
    builtin_robot_names,
    example_robot_data_file,
    example_robot_data_package_dir,
    generate_builtin_robots,
    robots_dir,
)
from .loading import load_arm

__all__ = [
    "BUILTIN_ROBOTS",
    "BuiltinRobot",
    "builtin_robot",
    "builtin_robot_names",
    "example_robot_data_file",
    "example_robot_data_package_dir",
    "generate_builtin_robots",
    "load_arm",
    "robots_dir",
]
