"""Denavit-Hartenberg description of an arm, its forward kinematics, and its URDF.

The paper's arm (``ipoa6``) is given as a standard D-H table in ``robots/ipoa6.json``.
This module reads such a table, evaluates the D-H formulas directly (the independent
reference the Pinocchio model is tested against), and generates the URDF that ipoa
loads into Pinocchio.

Standard D-H convention, frame ``i`` attached to link ``i``::

    T_{i-1,i} = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)

The URDF places the frame of link ``i`` at D-H frame ``i-1`` turned by ``theta_i`` about
its z axis, so URDF joint ``i`` rotates about its local z axis and its origin is the fixed
part ``F_{i-1} = Tz(d_{i-1}) Tx(a_{i-1}) Rx(alpha_{i-1})`` of the previous row. A fixed
``ee_link`` carries D-H frame ``n``. D-H frame ``i`` (0 < i < n) therefore has its origin at
the origin of URDF link ``i+1``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InvalidInputError, RobotLoadError

__all__ = [
    "DHJoint",
    "DHRod",
    "DHArm",
    "load_dh_arm",
    "compute_dh_transform",
    "compute_dh_frames",
    "generate_urdf",
    "link_name",
]


@dataclass(frozen=True)
class DHJoint:
    """One row of a standard D-H table, with the joint's limits.

    Attributes:
        name: Joint name in the generated URDF.
        d: Offset along the previous z axis [m].
        a: Length along the new x axis [m].
        alpha: Twist about the new x axis [rad].
        lower: Lower position limit [rad].
        upper: Upper position limit [rad].
        velocity: Velocity limit [rad/s].
        acceleration: Acceleration limit [rad/s^2] (not part of URDF; kept here).
        jerk: Jerk limit [rad/s^3] (not part of URDF; kept here).
        effort: Effort limit [N m] written to the URDF.
    """

    name: str
    d: float
    a: float
    alpha: float
    lower: float
    upper: float
    velocity: float
    acceleration: float
    jerk: float
    effort: float

    def __post_init__(self) -> None:
        for field in ("d", "a", "alpha", "lower", "upper", "velocity", "acceleration", "jerk", "effort"):
            value = getattr(self, field)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise InvalidInputError(f"joints[{self.name}].{field}", value, "must be a finite number")
        if not self.lower < self.upper:
            raise InvalidInputError(f"joints[{self.name}].lower", self.lower, f"must be below upper={self.upper}")
        for field in ("velocity", "acceleration", "jerk"):
            if getattr(self, field) <= 0:
                raise InvalidInputError(f"joints[{self.name}].{field}", getattr(self, field), "must be > 0")

    @property
    def fixed_transform(self) -> np.ndarray:
        """``Tz(d) Tx(a) Rx(alpha)`` as a 4x4 homogeneous matrix."""
        return compute_dh_transform(self, 0.0)


@dataclass(frozen=True)
class DHRod:
    """A connecting rod of the paper: the segment from D-H frame ``from_frame``'s origin to
    D-H frame ``to_frame``'s origin, with ``to_frame == from_frame + 1``.
    """

    name: str
    from_frame: int
    to_frame: int


@dataclass(frozen=True)
class DHArm:
    """An arm given by a standard D-H table.

    Attributes:
        name: Robot name.
        description: Free text, written into the URDF as a comment.
        joints: The table rows, base to tip.
        rods: The connecting rods used for collision checking.
        end_effector_frame: Index of the D-H frame whose origin is the end-effector point.
    """

    name: str
    description: str
    joints: tuple[DHJoint, ...]
    rods: tuple[DHRod, ...]
    end_effector_frame: int

    def __post_init__(self) -> None:
        n = len(self.joints)
        if n == 0:
            raise InvalidInputError("joints", [], "a D-H table needs at least one row")
        for rod in self.rods:
            if not (0 <= rod.from_frame < n and rod.to_frame == rod.from_frame + 1):
                raise InvalidInputError(
                    f"rods[{rod.name}]",
                    (rod.from_frame, rod.to_frame),
                    f"a rod joins consecutive D-H frames i -> i+1 with 0 <= i < {n}",
                )
        if not 0 <= self.end_effector_frame <= n:
            raise InvalidInputError("end_effector_frame", self.end_effector_frame, f"must be in 0..{n}")

    @property
    def dof(self) -> int:
        """Number of joints."""
        return len(self.joints)


def link_name(index: int) -> str:
    """URDF link name of link ``index`` (0 is the base)."""
    return "base_link" if index == 0 else f"link{index}"


def load_dh_arm(path: str | Path) -> DHArm:
    """Read a D-H arm description (JSON, as ``robots/ipoa6.json``).

    Angles in the file are in degrees (``alpha_deg``, ``lower_deg``, ``upper_deg``),
    lengths in metres, limits in rad/s, rad/s^2, rad/s^3.

    Raises:
        RobotLoadError: The file cannot be read or is not of that shape.
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
        joints = tuple(
            DHJoint(
                name=str(row["name"]),
                d=float(row["d"]),
                a=float(row["a"]),
                alpha=math.radians(row["alpha_deg"]),
                lower=math.radians(row["lower_deg"]),
                upper=math.radians(row["upper_deg"]),
                velocity=float(row["velocity"]),
                acceleration=float(row["acceleration"]),
                jerk=float(row["jerk"]),
                effort=float(row["effort"]),
            )
            for row in data["joints"]
        )
        rods = tuple(DHRod(str(r["name"]), int(r["from_frame"]), int(r["to_frame"])) for r in data["rods"])
        return DHArm(str(data["name"]), str(data.get("description", "")), joints, rods, int(data["end_effector_frame"]))
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise RobotLoadError(f"not a readable D-H arm description: {err}", str(path)) from err


def compute_dh_transform(joint: DHJoint, theta: float) -> np.ndarray:
    """``T = Rz(theta) Tz(d) Tx(a) Rx(alpha)`` for one D-H row, as a 4x4 matrix."""
    ct, st = math.cos(theta), math.sin(theta)
    ca, sa = math.cos(joint.alpha), math.sin(joint.alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, joint.a * ct],
            [st, ct * ca, -ct * sa, joint.a * st],
            [0.0, sa, ca, joint.d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def compute_dh_frames(arm: DHArm, q: np.ndarray) -> np.ndarray:
    """World poses of D-H frames 0..n at joint angles ``q`` [rad].

    Returns:
        Array of shape ``(n + 1, 4, 4)``; entry 0 is the base frame (identity).
    """
    q = np.asarray(q, dtype=float)
    if q.shape != (arm.dof,):
        raise InvalidInputError("q", q, f"expected {arm.dof} joint angles")
    frames = np.empty((arm.dof + 1, 4, 4))
    frames[0] = np.eye(4)
    for i, (joint, theta) in enumerate(zip(arm.joints, q)):
        frames[i + 1] = frames[i] @ compute_dh_transform(joint, float(theta))
    return frames


def rod_endpoints_in_link(arm: DHArm, rod: DHRod) -> tuple[str, np.ndarray, np.ndarray]:
    """A rod as (URDF link, start point, end point) in that link's frame [m].

    The rod from D-H frame ``i`` to ``i+1`` is rigid in URDF link ``i+1`` (whose frame is
    D-H frame ``i`` turned by ``theta_{i+1}``): it starts at that link's origin and ends at
    the translation of ``F_{i+1} = Tz(d) Tx(a) Rx(alpha)``, i.e. at ``(a, 0, d)``.
    """
    row = arm.joints[rod.to_frame - 1]
    return link_name(rod.to_frame), np.zeros(3), np.array([row.a, 0.0, row.d])


# --------------------------------------------------------------------------------------
# URDF generation
# --------------------------------------------------------------------------------------

_LINK_RADIUS = 0.045  # visual radius of the links [m]
_JOINT_RADIUS = 0.065  # visual radius of the joint housings [m]
_COLOURS = {
    "base": (0.25, 0.27, 0.30, 1.0),
    "link": (0.93, 0.55, 0.14, 1.0),
    "joint": (0.20, 0.22, 0.25, 1.0),
    "tool": (0.75, 0.77, 0.80, 1.0),
}


def _pose(xyz: tuple[float, float, float], rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """4x4 pose from URDF-style translation [m] and roll-pitch-yaw [rad]."""
    roll, pitch, yaw = rpy
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw))
    T = np.eye(4)
    T[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    T[:3, 3] = xyz
    return T


def _segment_cylinder(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float] | None:
    """Pose and length of a URDF cylinder (axis local z) spanning points ``a`` -> ``b``."""
    axis = b - a
    length = float(np.linalg.norm(axis))
    if length < 1e-9:
        return None
    z = axis / length
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, y, z])
    T[:3, 3] = (a + b) / 2
    return T, length


def generate_urdf(arm: DHArm) -> str:
    """The URDF of a D-H arm, with joint limits and visual geometry.

    Each link shows its D-H segment (from its origin to the origin of the next joint) as a
    cylinder, each joint axis as a housing cylinder, the base as a pedestal. The URDF has
    no collision elements: ipoa checks collisions against the rods of the D-H description.

    Returns:
        The URDF document as a string (deterministic: the same table gives the same text).
    """
    import yourdfpy  # imported here: only the generator needs it

    def material(kind: str) -> yourdfpy.Material:
        return yourdfpy.Material(name=kind, color=yourdfpy.Color(rgba=np.array(_COLOURS[kind])))

    def cylinder(pose: np.ndarray, radius: float, length: float, kind: str) -> yourdfpy.Visual:
        return yourdfpy.Visual(
            origin=pose,
            geometry=yourdfpy.Geometry(cylinder=yourdfpy.Cylinder(radius=radius, length=length)),
            material=material(kind),
        )

    def sphere(pose: np.ndarray, radius: float, kind: str) -> yourdfpy.Visual:
        return yourdfpy.Visual(origin=pose, geometry=yourdfpy.Geometry(sphere=yourdfpy.Sphere(radius=radius)), material=material(kind))

    links = [
        yourdfpy.Link(
            name=link_name(0),
            visuals=[
                cylinder(_pose((0.0, 0.0, -0.30)), 0.11, 0.50, "base"),
                cylinder(_pose((0.0, 0.0, -0.56)), 0.22, 0.03, "base"),
            ],
        )
    ]
    joints = []
    n = arm.dof
    for i in range(1, n + 1):
        row = arm.joints[i - 1]
        F = row.fixed_transform  # from this link's frame to the next joint's frame
        visuals = []
        # Housing of this joint's axis (local z) at the link origin.
        if i <= 3:
            visuals.append(cylinder(np.eye(4), _JOINT_RADIUS, 0.14, "joint"))
        segment = _segment_cylinder(np.zeros(3), F[:3, 3])
        if segment is not None:
            pose, length = segment
            visuals.append(cylinder(pose, _LINK_RADIUS, length, "link"))
        if i == n - 1:
            visuals.append(sphere(np.eye(4), 0.055, "joint"))
        if i == n:
            visuals.append(cylinder(_pose((0.0, 0.0, 0.035)), 0.035, 0.07, "tool"))
        links.append(yourdfpy.Link(name=link_name(i), visuals=visuals))
        origin = np.eye(4) if i == 1 else arm.joints[i - 2].fixed_transform
        joints.append(
            yourdfpy.Joint(
                name=row.name,
                type="revolute",
                parent=link_name(i - 1),
                child=link_name(i),
                origin=origin,
                axis=np.array([0.0, 0.0, 1.0]),
                limit=yourdfpy.Limit(effort=row.effort, velocity=row.velocity, lower=row.lower, upper=row.upper),
            )
        )
    links.append(yourdfpy.Link(name="ee_link"))
    joints.append(yourdfpy.Joint(name="ee_joint", type="fixed", parent=link_name(n), child="ee_link", origin=arm.joints[-1].fixed_transform))
    robot = yourdfpy.Robot(name=arm.name, links=links, joints=joints)
    urdf = yourdfpy.URDF(robot=robot, build_scene_graph=False, load_meshes=False)
    text = urdf.write_xml_string().decode() if isinstance(urdf.write_xml_string(), bytes) else urdf.write_xml_string()
    header = (
        '<?xml version="1.0" encoding="utf-8"?>\n'
        f"<!-- Generated by ipoa.robots.dh.generate_urdf from {arm.name}.json: do not edit by hand; run `ipoa robots`. -->\n"
    )
    body = text.split("?>", 1)[1].lstrip() if text.startswith("<?xml") else text
    return header + body
