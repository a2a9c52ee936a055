"""Rotation matrices from axes (scalar code, no ipoa types)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["rotation_taking_z_to"]


def rotation_taking_z_to(axis: np.ndarray) -> np.ndarray:
    """A rotation matrix whose third column is the unit vector along ``axis`` (scalar code:
    it is called per capsule and sample by the Coal reference path).
    """
    ax, ay, az = (float(v) for v in axis)
    norm = math.sqrt(ax * ax + ay * ay + az * az)
    zx, zy, zz = ax / norm, ay / norm, az / norm
    if abs(zz) > 1.0 - 1e-12:
        # z or -z: keep it exact (a half turn about x for -z).
        return np.eye(3) if zz > 0 else np.diag([1.0, -1.0, -1.0])
    if abs(zz) < 0.9:  # x = e_z cross z, normalised
        xx, xy, xz = -zy, zx, 0.0
    else:  # x = e_x cross z, normalised
        xx, xy, xz = 0.0, -zz, zy
    n = math.sqrt(xx * xx + xy * xy + xz * xz)
    xx, xy, xz = xx / n, xy / n, xz / n
    yx, yy, yz = zy * xz - zz * xy, zz * xx - zx * xz, zx * xy - zy * xx
    return np.array([[xx, yx, zx], [xy, yy, zy], [xz, yz, zz]])
