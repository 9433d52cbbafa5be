"""RX130 kinematics for the emulator, written independently of the bridge's.

Modified DH (Craig) with the per-link matrix written out,
``[[c, -s, 0, a], [s ca, c ca, -sa, -sa d], [s sa, c sa, ca, ca d]]``, batched over samples.
The inverse is numerical (damped least squares on the pose error), so that it cross-checks the
bridge's closed form rather than repeating it. Units: m and rad inside; deg at the V+ surface.
Joint zero and signs: those of the DH table (upper arm horizontal at zero), as documented in the
README; ranges and speeds: the RX160's published values.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

# alpha_{i-1} (rad), a_{i-1} (m), d_i (m)
ALPHA = np.radians([0.0, -90.0, 0.0, 90.0, -90.0, 90.0])
A = np.array([0.0, 0.0, 0.625, 0.0, 0.0, 0.0])
D = np.array([0.550, 0.0, 0.0, 0.625, 0.0, 0.110])
LIMITS_DEG = np.array(
    [[-160, 160], [-137.5, 137.5], [-150, 150], [-270, 270], [-105, 120], [-270, 270]], dtype=float
)
SPEED_DEG_S = np.array([200.0, 200.0, 255.0, 315.0, 360.0, 870.0])
#: Joint accelerations at ACCEL 100 (deg/s^2): an assumption (full speed in 0.2 s).
ACCEL_DEG_S2 = SPEED_DEG_S / 0.2


class KinematicsError(ValueError):
    pass


def forward_batch(q_rad: ArrayLike) -> FloatArray:
    """Flange poses (N, 4, 4) for joint vectors (N, 6) in rad."""
    q = np.atleast_2d(np.asarray(q_rad, dtype=float))
    n = q.shape[0]
    T = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
    for i in range(6):
        c, s = np.cos(q[:, i]), np.sin(q[:, i])
        ca, sa = math.cos(ALPHA[i]), math.sin(ALPHA[i])
        L = np.zeros((n, 4, 4))
        L[:, 0, 0], L[:, 0, 1], L[:, 0, 3] = c, -s, A[i]
        L[:, 1, 0], L[:, 1, 1], L[:, 1, 2], L[:, 1, 3] = s * ca, c * ca, -sa, -sa * D[i]
        L[:, 2, 0], L[:, 2, 1], L[:, 2, 2], L[:, 2, 3] = s * sa, c * sa, ca, ca * D[i]
        L[:, 3, 3] = 1.0
        T = T @ L
    return T


def forward(q_rad: ArrayLike) -> FloatArray:
    return forward_batch(q_rad)[0]


def _pose_error(T: FloatArray, target: FloatArray) -> FloatArray:
    dp = target[:3, 3] - T[:3, 3]
    Rerr = target[:3, :3] @ T[:3, :3].T
    w = 0.5 * np.array([Rerr[2, 1] - Rerr[1, 2], Rerr[0, 2] - Rerr[2, 0], Rerr[1, 0] - Rerr[0, 1]])
    return np.concatenate([dp, w])


def inverse(target: FloatArray, seed_rad: ArrayLike, tol: float = 1e-10, iterations: int = 100) -> FloatArray:
    """Joints (rad) reaching ``target`` from ``seed_rad`` by damped least squares; raises if not."""
    q = np.asarray(seed_rad, dtype=float).copy()
    for _ in range(iterations):
        err = _pose_error(forward(q), target)
        norm = float(np.linalg.norm(err))
        if norm < tol:
            return q
        lam = 1e-2 * norm**2 + 1e-14  # damping that vanishes at the solution: fast near singularities
        J = np.empty((6, 6))
        h = 1e-7
        for j in range(6):
            dq = q.copy()
            dq[j] += h
            J[:, j] = -(_pose_error(forward(dq), target) - err) / h
        q = q + np.linalg.solve(J.T @ J + lam * np.eye(6), J.T @ err)
    raise KinematicsError("location is out of reach")


def within_limits(q_deg: ArrayLike) -> bool:
    q = np.asarray(q_deg, dtype=float)
    return bool(np.all(q >= LIMITS_DEG[:, 0] - 1e-9) and np.all(q <= LIMITS_DEG[:, 1] + 1e-9))
