"""Homogeneous transforms (4x4, metres and radians) and the angle conventions used at the edges.

- ``rpy``: roll, pitch, yaw about the fixed X, Y, Z axes: ``R = Rz(yaw) Ry(pitch) Rx(roll)``
  (the request's ``flange_to_sensor.rpy_deg``).
- V+ ``TRANS(x, y, z, yaw, pitch, roll)``: Euler Z-Y-Z', ``R = Rz(yaw) Ry(pitch) Rz(roll)``, mm and deg.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def rot_x(a: float) -> FloatArray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a: float) -> FloatArray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def rot_z(a: float) -> FloatArray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def rot_axis(axis: ArrayLike, angle: float) -> FloatArray:
    """Rodrigues: rotation by ``angle`` about the unit ``axis``."""
    k = np.asarray(axis, dtype=float)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.asarray(np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K, dtype=float)


def transform(R: ArrayLike, p: ArrayLike) -> FloatArray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


def inverse(T: FloatArray) -> FloatArray:
    R, p = T[:3, :3], T[:3, 3]
    return transform(R.T, -R.T @ p)


def from_rpy(xyz_m: ArrayLike, rpy_rad: ArrayLike) -> FloatArray:
    r, p, y = (float(v) for v in np.asarray(rpy_rad, dtype=float))
    return transform(rot_z(y) @ rot_y(p) @ rot_x(r), xyz_m)


def zyz_euler(R: FloatArray) -> tuple[float, float, float]:
    """V+ (yaw, pitch, roll) in rad with ``R = Rz(yaw) Ry(pitch) Rz(roll)``, pitch in [0, pi]."""
    pitch = math.atan2(math.hypot(R[0, 2], R[1, 2]), R[2, 2])
    if abs(math.sin(pitch)) < 1e-12:
        yaw = 0.0
        roll = math.atan2(R[1, 0], R[0, 0]) if R[2, 2] > 0 else math.atan2(-R[1, 0], -R[0, 0])
        return yaw, pitch, roll
    yaw = math.atan2(R[1, 2], R[0, 2])
    roll = math.atan2(R[2, 1], -R[2, 0])
    return yaw, pitch, roll


def from_zyz(xyz: ArrayLike, yaw: float, pitch: float, roll: float) -> FloatArray:
    return transform(rot_z(yaw) @ rot_y(pitch) @ rot_z(roll), xyz)
