"""Stäubli RX130 kinematics: modified DH (Craig), closed-form inverse with branch continuity.

**Joint conventions (the one place they are stated).** Joint values are those of the public
modified-DH model in ``shared/reference/robot-and-sensor.md``, in degrees:
``(alpha, a, theta, d)`` rows (0, 0, q1, 550) (-90, 0, q2, 0) (0, 625, q3, 0) (90, 0, q4, 625)
(-90, 0, q5, 0) (90, 0, q6, 110) mm. At zero the upper arm is horizontal along base X and the
forearm points up; positive angles follow each DH z-axis. ``JOINT_OFFSETS_DEG`` maps them to a
controller whose zero differs (controller = DH + offset); it is zero by default, i.e. the
setpoints are sent in the DH model's convention. Frames: base at the floor, flange = DH frame 6.
Joint ranges and speeds default to the RX160's published values (see the reference notes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vplus_bridge.core.errors import DampingError
from vplus_bridge.robot.transforms import rot_x, rot_z, transform

FloatArray = NDArray[np.float64]

#: (alpha_{i-1} deg, a_{i-1} m, d_i m) per joint.
DH_ROWS = (
    (0.0, 0.0, 0.550),
    (-90.0, 0.0, 0.0),
    (0.0, 0.625, 0.0),
    (90.0, 0.0, 0.625),
    (-90.0, 0.0, 0.0),
    (90.0, 0.0, 0.110),
)
BASE_HEIGHT_M = 0.550
UPPER_ARM_M = 0.625
FOREARM_M = 0.625
FLANGE_M = 0.110
JOINT_OFFSETS_DEG = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
JOINT_LIMITS_DEG = (
    (-160.0, 160.0),
    (-137.5, 137.5),
    (-150.0, 150.0),
    (-270.0, 270.0),
    (-105.0, 120.0),
    (-270.0, 270.0),
)
JOINT_SPEEDS_DEG_S = (200.0, 200.0, 255.0, 315.0, 360.0, 870.0)
WRIST_SINGULAR = 1e-9


@dataclass(frozen=True)
class RobotLimits:
    joint_limits_deg: tuple[tuple[float, float], ...] = JOINT_LIMITS_DEG
    joint_speeds_deg_s: tuple[float, ...] = JOINT_SPEEDS_DEG_S


def _link(alpha_deg: float, a: float, theta: float, d: float) -> FloatArray:
    T = transform(rot_x(math.radians(alpha_deg)), [a, 0.0, 0.0])
    return T @ transform(rot_z(theta), [0.0, 0.0, d])


def forward(joints_deg: ArrayLike) -> FloatArray:
    """Flange pose (4x4, m) in the base frame."""
    q = np.radians(np.asarray(joints_deg, dtype=float))
    T = np.eye(4)
    for (alpha, a, d), qi in zip(DH_ROWS, q, strict=True):
        T = T @ _link(alpha, a, float(qi), d)
    return T


def _wrap_near(angle: float, ref: float) -> float:
    return angle + 2.0 * math.pi * round((ref - angle) / (2.0 * math.pi))


def inverse_all(flange: FloatArray) -> list[FloatArray]:
    """All closed-form solutions (rad) for a flange pose; up to 8 (shoulder x elbow x wrist)."""
    R06, p = flange[:3, :3], flange[:3, 3]
    wc = p - FLANGE_M * R06[:, 2]
    A, B = UPPER_ARM_M, FOREARM_M
    sols: list[FloatArray] = []
    base = math.atan2(wc[1], wc[0])
    for q1, sign_r in ((base, 1.0), (base + math.pi, -1.0)):
        r = sign_r * math.hypot(wc[0], wc[1])
        z = wc[2] - BASE_HEIGHT_M
        s3 = (r * r + z * z - A * A - B * B) / (2 * A * B)
        if abs(s3) > 1.0 + 1e-12:
            continue
        s3 = max(-1.0, min(1.0, s3))
        for q3 in (math.asin(s3), math.pi - math.asin(s3)):
            k1, k2 = A + B * math.sin(q3), B * math.cos(q3)
            den = k1 * k1 + k2 * k2
            q2 = math.atan2((k2 * r - k1 * z) / den, (k1 * r + k2 * z) / den)
            R03 = (forward(np.degrees([q1, q2, q3, 0.0, 0.0, 0.0])) @ np.linalg.inv(_wrist_tail()))[:3, :3]
            M = R03.T @ R06 @ rot_x(-math.pi / 2)  # = Ry(-q4) Rz(q5) Ry(-q6)
            sb = math.hypot(M[0, 1], M[2, 1])
            for sign in (1.0, -1.0):
                if sb < WRIST_SINGULAR:
                    q4 = 0.0
                    b = 0.0 if M[1, 1] > 0 else math.pi
                    c = math.atan2(-M[0, 2], M[0, 0]) if M[1, 1] > 0 else math.atan2(M[0, 2], -M[0, 0])
                    sols.append(np.array([q1, q2, q3, q4, b, -c]))
                    break
                b = math.atan2(sign * sb, M[1, 1])
                a = math.atan2(sign * M[2, 1], -sign * M[0, 1])
                c = math.atan2(sign * M[1, 2], sign * M[1, 0])
                sols.append(np.array([q1, q2, q3, -a, b, -c]))
    return sols


def _wrist_tail() -> FloatArray:
    """Transform from DH frame 3 to frame 6 at q4 = q5 = q6 = 0 (used to get R03 from forward())."""
    T = np.eye(4)
    for alpha, a, d in DH_ROWS[3:]:
        T = T @ _link(alpha, a, 0.0, d)
    return T


def inverse(flange: FloatArray, near_deg: ArrayLike, limits: RobotLimits | None = None) -> FloatArray:
    """The solution (deg) closest to ``near_deg`` (joint-space, 2 pi wraps chosen per joint) in limits."""
    limits = limits or RobotLimits()
    ref = np.radians(np.asarray(near_deg, dtype=float))
    best, best_cost = None, math.inf
    lo = np.radians([x[0] for x in limits.joint_limits_deg])
    hi = np.radians([x[1] for x in limits.joint_limits_deg])
    for sol in inverse_all(flange):
        cand = np.array([_wrap_near(float(a), float(r)) for a, r in zip(sol, ref, strict=True)])
        if np.any(cand < lo - 1e-9) or np.any(cand > hi + 1e-9):
            continue
        cost = float(np.max(np.abs(cand - ref)))
        if cost < best_cost:
            best, best_cost = cand, cost
    if best is None:
        raise DampingError("robot.joints_deg", "the pose is out of reach or outside the joint limits")
    return np.degrees(best)


def check_joint_limits(
    joints_deg: ArrayLike, limits: RobotLimits | None = None, field: str = "robot.joints_deg"
) -> None:
    limits = limits or RobotLimits()
    q = np.asarray(joints_deg, dtype=float)
    for i, (v, (lo, hi)) in enumerate(zip(q, limits.joint_limits_deg, strict=True)):
        if not (lo <= v <= hi):
            raise DampingError(field, f"joint {i + 1} at {v:.3f} deg is outside its range [{lo:g}, {hi:g}]")


def controller_joints(dh_joints_deg: ArrayLike) -> FloatArray:
    """DH-model joints to the controller's convention (adds ``JOINT_OFFSETS_DEG``)."""
    return np.asarray(dh_joints_deg, dtype=float) + np.asarray(JOINT_OFFSETS_DEG)
