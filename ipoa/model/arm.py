"""The arm: a serial chain loaded from a URDF into Pinocchio, with its collision capsules.

An :class:`Arm` is what every other part of ipoa plans for. It holds

- the Pinocchio model of the chain from the root to the tip frame (joints off that chain,
  such as the Panda's fingers, are locked and say so in :attr:`Arm.notes`);
- joint position limits (from the URDF) and kinematic limits (velocity from the URDF,
  acceleration and jerk from the robot's data or defaults);
- the capsules that stand for the links in collision checks, and the self-collision pairs;
- the visual and collision geometry, for the viewer and for checks against real meshes.

Joint values are always one number per chain joint, base to tip [rad or m], also for
unbounded revolute joints (which Pinocchio stores as cos/sin pairs).
"""

from __future__ import annotations

import dataclasses
import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import InvalidInputError, JointLimitError, RobotLoadError, UnknownNameError
from ..validation import check_number, frozen_array
from .capsule_fit import fit_link_capsules
from .capsules import Capsule, check_unique_names
from .kinematics import ChainKinematics, PointSpec, find_frame_id
from .limits import DEFAULT_ACCELERATION_RATIO, DEFAULT_JERK_RATIO, KinematicLimits
from .self_collision import self_collision_pairs

__all__ = ["Arm"]

_UNBOUNDED_LIMIT = 2 * math.pi  # [rad] range used for continuous joints


@dataclass(frozen=True, eq=False)
class Arm:
    """A serial arm ready for planning. Build one with :func:`load_arm` or :meth:`Arm.from_urdf`.

    Attributes:
        name: Robot name.
        model: Pinocchio model of the chain alone (locked joints removed).
        joint_names: Chain joints, base to tip.
        lower: Lower joint limits [rad or m].
        upper: Upper joint limits [rad or m].
        limits: Velocity, acceleration and jerk limits.
        tip: Frame whose origin is the end-effector point (its path length is minimised).
        capsules: Collision bodies of the links.
        self_collision_pairs: Index pairs into ``capsules`` checked against each other.
        visual: Visual geometry of the chain (for the viewer), a loader that builds it, or
            None; read it as :attr:`visual_model`, which loads it on first use (a URDF's
            visual meshes take most of its loading time and planning never needs them).
        collision_model: Collision geometry of the chain (meshes as in the URDF), or None.
        fixed_joints: Locked joints and the value each is held at.
        source: Where the arm came from (a path or a built-in name).
        notes: Facts a user should know (joints held fixed, defaults that were applied).
        srdf: The SRDF the self-collision pairs were read from, if any.
    """

    name: str
    model: pin.Model
    joint_names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    limits: KinematicLimits
    tip: str
    capsules: tuple[Capsule, ...]
    self_collision_pairs: tuple[tuple[int, int], ...] = ()
    visual: pin.GeometryModel | VisualLoader | None = field(default=None, repr=False)
    collision_model: pin.GeometryModel | None = None
    fixed_joints: tuple[tuple[str, float], ...] = ()
    source: str = ""
    notes: tuple[str, ...] = field(default=())
    srdf: str | None = None

    def __post_init__(self) -> None:
        n = len(self.joint_names)
        object.__setattr__(self, "lower", frozen_array(self.lower, "lower", (n,)))
        object.__setattr__(self, "upper", frozen_array(self.upper, "upper", (n,)))
        if self.limits.velocity.shape != (n,):
            raise InvalidInputError("limits.velocity", self.limits.velocity, f"expected {n} values, one per joint")
        if not np.all(self.lower < self.upper):
            raise InvalidInputError("lower", self.lower, "every lower limit must be below its upper limit")
        frames = {f.name for f in self.model.frames}
        if self.tip not in frames:
            raise UnknownNameError("tip", self.tip, sorted(frames), "frame")
        object.__setattr__(self, "capsules", _capsule_tuple(self.capsules))
        if not self.capsules:
            raise InvalidInputError("capsules", (), "an arm needs at least one collision capsule (none would make every motion look collision-free)")
        check_unique_names(self.capsules)
        names = [c.name for c in self.capsules]
        for c in self.capsules:
            if c.frame not in frames:
                raise UnknownNameError(f"capsules[{c.name}].frame", c.frame, sorted(frames), "frame")
        if not any(self.model.frames[find_frame_id(self.model, c.frame)].parentJoint > 0 for c in self.capsules):
            raise InvalidInputError(
                "capsules", names, "none of them moves with a joint (all on the base): no moving link would be checked for collisions"
            )
        for i, j in self.self_collision_pairs:
            if not (0 <= i < len(self.capsules) and 0 <= j < len(self.capsules) and i != j):
                raise InvalidInputError("self_collision_pairs", (i, j), "indices into capsules, two different ones")

    @cached_property
    def visual_model(self) -> pin.GeometryModel | None:
        """Visual geometry of the chain (for the viewer), or None; loaded on first use."""
        return self.visual() if isinstance(self.visual, VisualLoader) else self.visual

    # ----------------------------------------------------------------------------------
    # construction
    # ----------------------------------------------------------------------------------

    @classmethod
    def from_urdf(
        cls,
        urdf: str | Path,
        srdf: str | Path | None = None,
        package_dirs: Sequence[str | Path] | None = None,
        tip: str | None = None,
        fixed: Mapping[str, float] | None = None,
        capsules: Sequence[Capsule] | None = None,
        limits: KinematicLimits | None = None,
        name: str | None = None,
        extra_capsules: Sequence[Capsule] = (),
    ) -> Arm:
        """Load an arm from a URDF file.

        Args:
            urdf: Path of the URDF.
            srdf: Optional SRDF; its ``disable_collisions`` pairs are not checked for
                self-collision.
            package_dirs: Folders (or one folder) that resolve ``package://`` mesh paths;
                default: the URDF's parent folders (which finds meshes of a URDF inside its
                package).
            tip: Frame whose origin is the end-effector point. Default: the last link of
                the longest serial chain from the root (the chain stops where a link has
                more than one moving child, as the Panda's hand with its two fingers).
            fixed: Joint values [rad or m] for joints to lock; joints off the chain are
                locked at Pinocchio's neutral position unless given here.
            capsules: Collision capsules; default: one fitted to each link's collision
                geometry (see :mod:`ipoa.model.capsule_fit`).
            limits: Kinematic limits; default: URDF velocity limits, with acceleration and
                jerk derived by :meth:`KinematicLimits.from_velocity`.
            name: Robot name; default: the URDF's.
            extra_capsules: Capsules added to the fitted (or given) ones, e.g. a tool;
                they are checked for self-collision like the links.

        Raises:
            RobotLoadError: The URDF or SRDF cannot be read or parsed (the path is named),
                or no link has collision geometry (and no capsules are given).
            UnknownNameError: ``tip`` is not a frame, or ``fixed`` names an unknown joint.
            JointLimitError: A ``fixed`` value is outside its joint's limits.
            InvalidInputError: ``capsules`` is empty or none moves, ``package_dirs`` or
                ``fixed`` is not of the documented type.
        """
        urdf_path = Path(urdf)
        if not urdf_path.is_file():
            raise RobotLoadError("URDF file not found", str(urdf_path))
        if package_dirs is None:
            # package://NAME/... resolves against a folder holding NAME: for a URDF inside
            # its ROS package (or inside example-robot-data), one of its parent folders.
            package_dirs = list(urdf_path.resolve().parents)[:6]
        elif isinstance(package_dirs, (str, os.PathLike)):
            package_dirs = [package_dirs]  # one folder
        if not all(isinstance(d, (str, os.PathLike)) for d in package_dirs):
            raise InvalidInputError("package_dirs", package_dirs, "must be a list of folders")
        dirs = [str(Path(d)) for d in package_dirs]
        if fixed is not None and not isinstance(fixed, Mapping):
            raise InvalidInputError("fixed", fixed, 'must map joint names to values, e.g. {"elbow_joint": 0.5}')
        try:
            full_model = pin.buildModelFromUrdf(str(urdf_path))
        except Exception as err:  # Pinocchio raises plain RuntimeError/ValueError
            raise RobotLoadError(f"not a readable URDF: {err}", str(urdf_path)) from err
        try:
            collision = pin.buildGeomFromUrdf(full_model, str(urdf_path), pin.GeometryType.COLLISION, package_dirs=dirs)
        except Exception as err:
            raise RobotLoadError(f"cannot load the collision geometry (meshes not found? package_dirs={dirs}): {err}", str(urdf_path)) from err

        chain, tip_frame = _find_chain(full_model, tip)
        fixed = dict(fixed or {})
        joint_ids = {full_model.names[j]: j for j in range(1, full_model.njoints)}
        for joint_name in fixed:
            if joint_name not in joint_ids:
                raise UnknownNameError("fixed", joint_name, list(joint_ids), "joint")
        q_ref = pin.neutral(full_model)
        locked: list[int] = []
        held: list[tuple[str, float]] = []
        for joint_name, j in joint_ids.items():
            if j in chain and joint_name not in fixed:
                continue
            joint = full_model.joints[j]
            if joint_name not in fixed:
                value = float(q_ref[joint.idx_q] if joint.nq == 1 else 0.0)
            else:
                value = check_number(fixed[joint_name], f"fixed.{joint_name}", unit="rad or m")
                if joint.nq == 1:
                    lo, hi = full_model.lowerPositionLimit[joint.idx_q], full_model.upperPositionLimit[joint.idx_q]
                    if not lo <= value <= hi:
                        raise JointLimitError(f"fixed.{joint_name}", value, f"outside the joint limits [{lo:.6g}, {hi:.6g}]")
            if joint.nq == 1:
                q_ref[joint.idx_q] = value
            elif joint.nq == 2:
                q_ref[joint.idx_q : joint.idx_q + 2] = (math.cos(value), math.sin(value))
            locked.append(j)
            held.append((joint_name, value))
        if locked:
            model, (collision,) = pin.buildReducedModel(full_model, [collision], locked, q_ref)
        else:
            model = full_model
        visual = VisualLoader(str(urdf_path), tuple(dirs), full_model, tuple(locked), q_ref)
        notes = [f"joint {n!r} is held fixed at {v:.6g}" for n, v in held]
        lower, upper = [], []
        for j in range(1, model.njoints):
            joint = model.joints[j]
            lo, hi = float(model.lowerPositionLimit[joint.idx_q]), float(model.upperPositionLimit[joint.idx_q])
            if joint.nq == 2 or not (math.isfinite(lo) and math.isfinite(hi)) or lo >= hi or hi - lo > 1e6:
                notes.append(f"joint {model.names[j]!r} has no usable position limits; planning within +-{_UNBOUNDED_LIMIT:.4g} rad")
                lo, hi = -_UNBOUNDED_LIMIT, _UNBOUNDED_LIMIT
            lower.append(lo)
            upper.append(hi)
        if limits is None:
            velocity = np.array(model.velocityLimit, dtype=float)
            bad = ~np.isfinite(velocity) | (velocity <= 0)
            if np.any(bad):
                notes.append(f"joints {[model.names[j + 1] for j in np.flatnonzero(bad)]} have no velocity limit; 1 rad/s assumed")
                velocity[bad] = 1.0
            limits = KinematicLimits.from_velocity(velocity)
            notes.append(
                f"acceleration and jerk limits not in the URDF: {DEFAULT_ACCELERATION_RATIO:g}/s x velocity and "
                f"{DEFAULT_JERK_RATIO:g}/s x acceleration assumed"
            )
        pairs: tuple[tuple[int, int], ...] = ()
        fitted = capsules is None
        if fitted:
            capsules = fit_link_capsules(model, collision)
            notes.extend(_links_without_collision_geometry(model, urdf_path))
        capsules = _capsule_tuple(capsules) + _capsule_tuple(extra_capsules)
        if not capsules and fitted:
            raise RobotLoadError(
                "no collision geometry on the arm's links (no <collision> elements), so nothing could be checked for collisions; "
                "add <collision> elements, or give capsules (Arm.from_urdf(capsules=...) or a capsule file, "
                'the scene robot object\'s "capsules"/"extra_capsules")',
                str(urdf_path),
            )
        if fitted or extra_capsules or srdf is not None:
            pairs, pair_notes = self_collision_pairs(model, capsules, srdf)
            notes.extend(pair_notes)
        return cls(
            name=name or full_model.name or urdf_path.stem,
            model=model,
            joint_names=tuple(model.names[1:]),
            lower=np.array(lower),
            upper=np.array(upper),
            limits=limits,
            tip=tip_frame,
            capsules=tuple(capsules),
            self_collision_pairs=pairs,
            visual=visual,
            collision_model=collision,
            fixed_joints=tuple(held),
            source=str(urdf_path),
            notes=tuple(notes),
            srdf=None if srdf is None else str(srdf),
        )

    # ----------------------------------------------------------------------------------
    # queries
    # ----------------------------------------------------------------------------------

    @property
    def dof(self) -> int:
        """Number of chain joints."""
        return len(self.joint_names)

    @property
    def capsule_names(self) -> tuple[str, ...]:
        """Names of the capsules, in order."""
        return tuple(c.name for c in self.capsules)

    @cached_property
    def capsule_radii(self) -> np.ndarray:
        """Radii of the capsules [m], shape ``(n_capsules,)``."""
        radii = np.array([c.radius for c in self.capsules], dtype=float)
        radii.setflags(write=False)
        return radii

    @cached_property
    def kinematics(self) -> ChainKinematics:
        """Batched forward kinematics of the capsule end points and the tip (in that order)."""
        points = [PointSpec(c.frame, tuple(c.a)) for c in self.capsules]
        points += [PointSpec(c.frame, tuple(c.b)) for c in self.capsules]
        points.append(PointSpec(self.tip))
        return ChainKinematics(self.model, points)

    @cached_property
    def active_joints(self) -> np.ndarray:
        """Mask of the joints that move a capsule or the tip point.

        The others (for the paper's arm, the three wrist joints: rods and wrist centre do not
        depend on them) change nothing but the joint variation, which is smallest on the
        straight line from start to goal; the planner keeps them there.
        """
        mask = np.zeros(self.dof, dtype=bool)
        mask[: self.kinematics.depth] = True
        mask.setflags(write=False)
        return mask

    def compute_body_points(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Capsule segments and tip positions for a batch of configurations.

        Args:
            q: Joint values, shape ``(..., dof)``.

        Returns:
            ``(segments, tip)``: segments of shape ``(..., n_capsules, 2, 3)`` (start and
            end of each capsule axis) and tip positions of shape ``(..., 3)``, in the world
            frame [m].
        """
        points = self.kinematics.compute_points(q)
        n = len(self.capsules)
        segments = np.stack([points[..., :n, :], points[..., n : 2 * n, :]], axis=-2)
        return segments, points[..., 2 * n, :]

    def to_pinocchio(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio configuration vector for chain joint values ``q`` (one per joint)."""
        q = np.asarray(q, dtype=float)
        out = np.empty(self.model.nq)
        for j in range(1, self.model.njoints):
            joint = self.model.joints[j]
            if joint.nq == 1:
                out[joint.idx_q] = q[j - 1]
            else:
                out[joint.idx_q : joint.idx_q + 2] = (math.cos(q[j - 1]), math.sin(q[j - 1]))
        return out

    def check_configuration(self, q: Any, field: str = "q") -> np.ndarray:
        """Validate joint values and return them as a read-only float array.

        Raises:
            InvalidInputError: Wrong length, or not finite numbers.
            JointLimitError: A value is outside its joint's limits.
        """
        try:
            array = np.array(q, dtype=float)
        except (TypeError, ValueError):
            raise InvalidInputError(field, q, f"expected {self.dof} numbers (joint values of {self.name})") from None
        if np.asarray(q).dtype == bool or (isinstance(q, Sequence) and any(isinstance(v, (bool, np.bool_)) for v in q)):
            raise InvalidInputError(field, q, f"expected {self.dof} numbers (joint values of {self.name}), not booleans")
        if array.shape != (self.dof,):
            raise InvalidInputError(field, q, f"expected {self.dof} joint values for {self.name} ({', '.join(self.joint_names)})")
        bad = np.flatnonzero(~np.isfinite(array))
        if bad.size:
            raise InvalidInputError(f"{field}[{bad[0]}]", array[bad[0]], "must be a finite number")
        tol = 1e-9
        outside = np.flatnonzero((array < self.lower - tol) | (array > self.upper + tol))
        if outside.size:
            i = outside[0]
            raise JointLimitError(
                f"{field}[{i}]",
                float(array[i]),
                f"outside the limits [{self.lower[i]:.6g}, {self.upper[i]:.6g}] of joint {self.joint_names[i]!r}",
            )
        array = np.clip(array, self.lower, self.upper)
        array.setflags(write=False)
        return array

    def with_capsules(self, capsules: Sequence[Capsule], self_collision_pairs: Sequence[tuple[int, int]] = ()) -> Arm:
        """A copy of this arm with other capsules (and self-collision pairs among them)."""
        return dataclasses.replace(self, capsules=capsules, self_collision_pairs=tuple(self_collision_pairs))

    def add_capsules(self, capsules: Sequence[Capsule]) -> Arm:
        """A copy of this arm with more capsules (a tool, a gripper, a payload), checked for
        self-collision against the non-adjacent links like the others (SRDF pairs stay
        disabled).
        """
        added = _capsule_tuple(capsules)
        check_unique_names(added, taken=self.capsule_names)
        combined = self.capsules + added
        pairs, pair_notes = self_collision_pairs(self.model, combined, self.srdf)
        return dataclasses.replace(self, capsules=combined, self_collision_pairs=pairs, notes=self.notes + tuple(pair_notes))


def _capsule_tuple(capsules: Any) -> tuple[Capsule, ...]:
    """``capsules`` as a tuple of :class:`Capsule`, or a named error."""
    if isinstance(capsules, (str, bytes, Capsule)) or not isinstance(capsules, Sequence):  # ordered: pairs index it
        raise InvalidInputError("capsules", capsules, "must be a list of ipoa.Capsule")
    capsules = tuple(capsules)
    for k, c in enumerate(capsules):
        if not isinstance(c, Capsule):
            raise InvalidInputError(f"capsules[{k}]", c, "must be an ipoa.Capsule (ipoa.load_capsules reads them from a file)")
    return capsules


def _find_chain(model: pin.Model, tip: str | None) -> tuple[set[int], str]:
    """The joints from the root to the tip, and the tip frame's name."""
    if tip is not None:
        if not isinstance(tip, str) or not model.existFrame(tip):
            bodies = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
            raise UnknownNameError("tip", tip, bodies, "frame")
        last = model.frames[find_frame_id(model, tip)].parentJoint
    else:
        children: dict[int, list[int]] = {j: [] for j in range(model.njoints)}
        for j in range(1, model.njoints):
            children[model.parents[j]].append(j)
        last = 0
        while len(children[last]) == 1:
            last = children[last][0]
        if last == 0:
            raise RobotLoadError("the URDF has no moving joints")
        bodies = [f.name for f in model.frames if f.parentJoint == last and f.type == pin.FrameType.BODY]
        tip = bodies[-1]
    chain = set()
    j = last
    while j > 0:
        chain.add(j)
        j = model.parents[j]
    return chain, tip


def _links_without_collision_geometry(model: pin.Model, urdf_path: Path) -> list[str]:
    """Notes naming the links of ``model`` that have visual but no collision geometry in the
    URDF: they get no capsule, so nothing checks them for collisions.
    """
    frames = {f.name for f in model.frames if f.type == pin.FrameType.BODY}
    bare = [
        link.get("name")
        for link in ET.parse(urdf_path).getroot().iter("link")
        if link.find("visual") is not None and link.find("collision") is None and link.get("name") in frames
    ]
    if not bare:
        return []
    return [f"links {bare} have visual but no collision geometry: they get no capsule and are not checked for collisions"]


@dataclass(frozen=True, eq=False)
class VisualLoader:
    """Builds an arm's visual geometry when :attr:`Arm.visual_model` is first read: the URDF's
    visual meshes, on the full model, reduced with the arm's locked joints.

    Attributes:
        urdf: The URDF file.
        package_dirs: Folders its ``package://`` paths are resolved in.
        full_model: The URDF's whole Pinocchio model.
        locked: Joints (ids in ``full_model``) locked to make the arm.
        q_reference: The configuration of ``full_model`` they are locked at.
    """

    urdf: str
    package_dirs: tuple[str, ...]
    full_model: pin.Model
    locked: tuple[int, ...]
    q_reference: np.ndarray

    def __call__(self) -> pin.GeometryModel:
        """The visual geometry of the arm's chain."""
        try:
            visual = pin.buildGeomFromUrdf(self.full_model, self.urdf, pin.GeometryType.VISUAL, package_dirs=list(self.package_dirs))
        except Exception as err:
            raise RobotLoadError(
                f"cannot load the visual geometry (meshes not found? package_dirs={list(self.package_dirs)}): {err}", self.urdf
            ) from err
        if self.locked:
            _, (visual,) = pin.buildReducedModel(self.full_model, [visual], list(self.locked), self.q_reference)
        return visual
