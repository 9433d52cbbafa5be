"""Joint setpoints that make the clamp follow a planned motion exactly (RX130).

The clamp's rest pose follows from the robot's joints, the flange-to-sensor transform and the
clamp point (sensor frame). A translation ``v`` (m) moves the whole tool by ``v d`` (d in the
sensor frame); a rotation ``v`` (rad) turns it about ``a`` through the clamp point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vplus_bridge.core.errors import DampingError
from vplus_bridge.robot.rx130 import RobotLimits, check_joint_limits, controller_joints, forward, inverse
from vplus_bridge.robot.transforms import inverse as inv_t
from vplus_bridge.robot.transforms import rot_axis, transform

FloatArray = NDArray[np.float64]

#: Forward kinematics of every setpoint must reproduce the planned clamp pose this well.
POSITION_TOL_M = 1e-5  # 0.01 mm
ANGLE_TOL_RAD = math.radians(0.001)


@dataclass(frozen=True)
class JointSetpoints:
    cycle_s: float
    t_s: FloatArray
    joints_deg: FloatArray  # (N, 6), controller convention
    max_joint_speed_deg_s: FloatArray  # (6,)
    clamp_rest_m: FloatArray  # clamp point in the base frame at rest (m)


def tool_pose(
    rest_sensor: FloatArray, kind: str, axis: FloatArray, clamp_m: FloatArray, value: float
) -> FloatArray:
    """Sensor pose (base frame) displaced by the motion value (sensor-frame axis and clamp point)."""
    if kind == "translation":
        moved = rest_sensor.copy()
        moved[:3, 3] += rest_sensor[:3, :3] @ (axis * value)
        return moved
    about = (
        transform(np.eye(3), clamp_m)
        @ transform(rot_axis(axis, value), [0, 0, 0])
        @ transform(np.eye(3), -clamp_m)
    )
    return rest_sensor @ about


def joint_setpoints(
    t_s: ArrayLike,
    values: ArrayLike,
    kind: str,
    axis_sensor: ArrayLike,
    clamp_point_m: ArrayLike,
    rest_joints_deg: ArrayLike,
    flange_to_sensor: FloatArray,
    cycle_s: float,
    limits: RobotLimits | None = None,
) -> JointSetpoints:
    limits = limits or RobotLimits()
    q_rest = np.asarray(rest_joints_deg, dtype=float)
    check_joint_limits(q_rest, limits)
    axis = np.asarray(axis_sensor, dtype=float)
    c = np.asarray(clamp_point_m, dtype=float)
    rest_sensor = forward(q_rest) @ flange_to_sensor
    to_flange = inv_t(flange_to_sensor)
    t = np.asarray(t_s, dtype=float)
    vals = np.asarray(values, dtype=float)
    out = np.empty((t.size, 6))
    prev = q_rest
    for i, v in enumerate(vals):
        target = tool_pose(rest_sensor, kind, axis, c, float(v))
        try:
            q = inverse(target @ to_flange, prev, limits)
        except DampingError as err:
            raise DampingError(
                "robot.joints_deg",
                f"setpoint {i} at t = {t[i]:.3f} s is beyond the workspace or the joint limits",
            ) from err
        reached = forward(q) @ flange_to_sensor
        pos_err = float(
            np.linalg.norm(reached[:3, :3] @ c + reached[:3, 3] - (target[:3, :3] @ c + target[:3, 3]))
        )
        rot_err = _angle_between(reached[:3, :3], target[:3, :3])
        if pos_err > POSITION_TOL_M or rot_err > ANGLE_TOL_RAD:
            raise DampingError(
                "robot.joints_deg", f"setpoint {i} does not reproduce the clamp pose (near a singularity?)"
            )
        out[i] = q
        prev = q
    dt = np.diff(t)
    speeds = np.max(np.abs(np.diff(out, axis=0)) / dt[:, None], axis=0) if t.size > 1 else np.zeros(6)
    for j, (v, vmax) in enumerate(zip(speeds, limits.joint_speeds_deg_s, strict=True)):
        if v > vmax:
            raise DampingError(
                "robot",
                f"the motion needs joint {j + 1} at {v:.1f} deg/s, beyond its speed limit {vmax:g} deg/s",
            )
    clamp_rest = rest_sensor[:3, :3] @ c + rest_sensor[:3, 3]
    return JointSetpoints(cycle_s, t, controller_joints(out), speeds, clamp_rest)


def _angle_between(Ra: FloatArray, Rb: FloatArray) -> float:
    cos = (float(np.trace(Ra.T @ Rb)) - 1.0) / 2.0
    return math.acos(max(-1.0, min(1.0, cos)))
