"""Self-collision pairs: the capsule pairs of non-adjacent links, less those an SRDF disables
and those that already overlap at the neutral configuration.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import RobotLoadError
from ..kernels.distances import compute_segment_segment_distances
from .capsules import Capsule
from .kinematics import find_frame_id

__all__ = ["read_disabled_collisions", "self_collision_pairs"]


def read_disabled_collisions(srdf: str | Path) -> set[frozenset[str]]:
    """The link pairs an SRDF's ``<disable_collisions link1=... link2=.../>`` elements name.

    Raises:
        RobotLoadError: The file cannot be read, is not well-formed XML, has no ``<robot>``
            root, or a ``disable_collisions`` element lacks ``link1`` or ``link2``.
    """
    path = Path(srdf)
    try:
        root = ET.parse(path).getroot()
    except OSError as err:
        raise RobotLoadError(f"cannot read the SRDF: {err.strerror or err}", str(path)) from err
    except ET.ParseError as err:
        raise RobotLoadError(f"not a well-formed SRDF (XML): {err}", str(path)) from err
    if root.tag != "robot":
        raise RobotLoadError(f"not an SRDF: the root element is <{root.tag}>, expected <robot>", str(path))
    pairs = set()
    for element in root.iter("disable_collisions"):
        link1, link2 = element.get("link1"), element.get("link2")
        if not link1 or not link2:
            raise RobotLoadError(f"<disable_collisions> needs link1 and link2 (got attributes {dict(element.attrib)})", str(path))
        pairs.add(frozenset((link1, link2)))
    return pairs


def self_collision_pairs(
    model: pin.Model, capsules: tuple[Capsule, ...], srdf: str | Path | None = None
) -> tuple[tuple[tuple[int, int], ...], list[str]]:
    """The capsule pairs to check against each other for self-collision.

    A pair is checked unless

    - both capsules ride on the same joint (one rigid body), or on a joint and its parent
      (adjacent links always touch at the joint);
    - the SRDF disables the pair of their links (``disable_collisions``); a capsule's link
      is the link named like the capsule, or else its frame (for fitted capsules both are
      the link's name);
    - they already touch or overlap at the neutral configuration ``pin.neutral(model)``
      (clipped to the joint limits), as MoveIt's setup assistant disables pairs that
      collide in the default pose:
      such a pair would put every configuration near it in collision; a note names it.

    Args:
        model: The Pinocchio model the capsules' frames belong to.
        capsules: The capsules.
        srdf: Path of an SRDF, or None.

    Returns:
        ``(pairs, notes)``: index pairs ``(i, j)``, ``i < j``, into ``capsules``, and
        human-readable notes (the overlapping pairs, and a summary of the counts).

    Raises:
        RobotLoadError: The SRDF cannot be read or is malformed (the path is named).
        UnknownNameError: A capsule's frame is not a frame of ``model``.
    """
    disabled = read_disabled_collisions(srdf) if srdf is not None else set()
    frame_ids = [find_frame_id(model, c.frame, f"capsules[{c.name}].frame") for c in capsules]
    joints = [model.frames[k].parentJoint for k in frame_ids]
    link_names = {f.name for f in model.frames if f.type == pin.FrameType.BODY}
    links = [c.name if c.name in link_names else c.frame for c in capsules]

    data = model.createData()
    # The neutral configuration, moved inside the joint limits where it lies outside them
    # (the Panda's neutral has joint 4 at 0, outside [-3.07, -0.07]).
    reference = np.clip(pin.neutral(model), model.lowerPositionLimit, model.upperPositionLimit)
    pin.framesForwardKinematics(model, data, reference)
    ends = np.array([[data.oMf[k].act(c.a), data.oMf[k].act(c.b)] for k, c in zip(frame_ids, capsules)]).reshape(-1, 2, 3)

    adjacent = n_disabled = 0
    candidates = []
    for i in range(len(capsules)):
        for j in range(i + 1, len(capsules)):
            ji, jj = joints[i], joints[j]
            if ji == jj or model.parents[jj] == ji or model.parents[ji] == jj:
                adjacent += 1
            elif frozenset((links[i], links[j])) in disabled:
                n_disabled += 1
            else:
                candidates.append((i, j))
    notes = []
    pairs = []
    if candidates:
        index = np.array(candidates)
        first, second = ends[index[:, 0]], ends[index[:, 1]]
        distance = compute_segment_segment_distances(first[:, 0], first[:, 1], second[:, 0], second[:, 1])
        radii = np.array([c.radius for c in capsules])
        clearance = distance - radii[index[:, 0]] - radii[index[:, 1]]
        for (i, j), gap in zip(candidates, clearance):
            if gap <= 0.0:
                notes.append(
                    f"self-collision pair {capsules[i].name!r}-{capsules[j].name!r} overlaps by {-gap * 1000:.1f} mm at the neutral pose; not checked"
                )
            else:
                pairs.append((i, j))
    overlapping = len(candidates) - len(pairs)
    srdf_part = f"{n_disabled} disabled by the SRDF" if srdf is not None else "no SRDF"
    notes.append(
        f"self-collision: {len(pairs)} capsule pairs checked ({adjacent} on the same or adjacent joints skipped, "
        f"{srdf_part}, {overlapping} overlapping at the neutral pose)"
    )
    return tuple(pairs), notes
