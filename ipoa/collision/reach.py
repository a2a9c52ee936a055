"""How far the arm can reach, and which capsules can change height: the bounds that let
the clearance model leave out obstacles no configuration can touch.
"""

from __future__ import annotations

import numpy as np

from ..model.arm import Arm

__all__ = ["compute_reach", "capsules_changing_height"]


def compute_reach(arm: Arm) -> float:
    """An upper bound on the distance from the world origin of any point of any capsule, in
    any configuration [m]: the fixed distances between consecutive joint origins down to the
    capsule's joint, plus prismatic travel, plus the point's offset there, plus the radius
    (triangle inequality).
    """
    kin = arm.kinematics
    depth = kin.depth
    links = kin.joint_offsets[:depth] + np.where(kin.prismatic[:depth], np.maximum(np.abs(arm.lower[:depth]), np.abs(arm.upper[:depth])), 0.0)
    C = len(arm.capsules)
    reach = 0.0
    for e in range(2 * C):
        joint = int(kin.point_joints[e])
        reach = max(reach, float(links[:joint].sum() + kin.point_offsets[e] + arm.capsules[e % C].radius))
    return reach


def capsules_changing_height(arm: Arm) -> np.ndarray:
    """Mask of capsules whose height above the floor can change: not those fixed to the base,
    nor those moved only by a first joint turning about a vertical axis (a UR's shoulder),
    whose clearance to the floor is the same in every configuration (and, for a robot
    mounted on the floor, may be ~0 by construction).
    """
    kin = arm.kinematics
    C = len(arm.capsules)
    joints = np.maximum(kin.point_joints[:C], kin.point_joints[C : 2 * C])
    if kin.depth:
        _, _, axes = kin.compute_points_and_axes(np.zeros(arm.dof))
        vertical_first = not kin.prismatic[0] and abs(abs(axes[0, 2]) - 1.0) < 1e-12
    else:
        vertical_first = False
    return (joints > 1) | ((joints == 1) & (not vertical_first))
