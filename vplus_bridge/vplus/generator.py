"""Generate the adjustment motion as a self-contained V+ program.

Layout of the program (see ``docs/vplus.md`` for the conventions):

1. a header comment (plan id, workpiece, model, estimate, generation time);
2. the guard: with joint setpoints, the robot must be at the rest pose the plan was made for
   (every joint within ``REST_TOLERANCE_DEG``), else it TYPEs why and RETURNs without moving;
3. the setpoints, built by assignments (``SET #pt[i] = #PPOINT(...)`` in joint space, or
   ``SET pt[i] = start:TRANS(...)`` tool-frame offsets from ``HERE`` without a robot model);
4. the timed motion: ``DELAY wait`` (the program's one parameter, seconds until the planned
   start), then one ``MOVE``/``MOVES`` per trajectory cycle, each with ``DURATION`` of that
   segment, ``BREAK``, and the speed, acceleration and duration settings restored.

All numbers are written with at most 4 decimals (V+ reals are 32-bit: ~7 significant digits).
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vplus_bridge.robot.transforms import rot_axis, transform, zyz_euler
from vplus_bridge.vplus.names import check_name

FloatArray = NDArray[np.float64]
REST_TOLERANCE_DEG = 0.05


@dataclass(frozen=True)
class ProgramHeader:
    plan_id: str
    generated_at: str
    lines: tuple[str, ...]  # free-form "key: value" lines (workpiece, model, estimate, motion)


def _f(x: float, digits: int = 4) -> str:
    """Fixed-point text; never "-0.0000"."""
    s = f"{x:.{digits}f}"
    return s[1:] if s[0] == "-" and not s.strip("-0.") else s


def _row(values: Sequence[float]) -> str:
    """``_f`` of each value, joined by ", ", in one formatting call (setpoint rows).

    Every number has exactly four decimals and a ", " before the next, so "-0.0000" can only
    be a whole negative zero: a plain replace removes its sign.
    """
    text = ", ".join(["%.4f"] * len(values)) % tuple(values)
    return text.replace("-0.0000", "0.0000")


def _header(name: str, header: ProgramHeader) -> list[str]:
    out = [
        f".PROGRAM {name}(wait)",
        "; vplus-bridge adjustment motion (generated; do not edit)",
        f"; plan: {header.plan_id}",
        f"; generated: {header.generated_at}",
    ]
    out += [f"; {line}" for line in header.lines]
    out.append("; wait: seconds from EXECUTE/CALL to the planned start of the motion (0 = now)")
    return out


def _motion_block(name: str, count: int, dur: Sequence[float], move: str, target: str) -> list[str]:
    if min(dur, default=1.0) <= 0:
        raise ValueError("segment durations must be positive")
    lines = [f"    dur[{i}] = {d:.4f}" for i, d in enumerate(dur, start=1)]  # > 0: no "-0.0000"
    lines += [
        f"    n = {count}",
        "    IF wait > 0 THEN",
        "        DELAY wait",
        "    END",
        "    SPEED 100 ALWAYS",
        "    ACCEL 100, 100",
        "    FOR i = 1 TO n",
        "        DURATION dur[i]",
        f"        {move} {target}[i]",
        "    END",
        "    BREAK",
        "    DURATION 0 ALWAYS",
        "    SPEED 100 ALWAYS",
        "    ACCEL 100, 100",
        f'    TYPE "{name}: adjustment done"',
        "    RETURN",
        ".END",
    ]
    return lines


def segment_durations(t_s: FloatArray) -> list[float]:
    """Duration of each segment ending at samples 1..N-1 (the first sample is the start pose)."""
    return [float(x) for x in np.diff(t_s)]


def program_samples(t_s: FloatArray) -> NDArray[np.intp]:
    """Indices of the trajectory samples the program moves through.

    The trajectory ends at ``end_s``, usually a fraction of a cycle after the last whole cycle.
    A final segment shorter than half the others would make the arm brake hard over a few
    milliseconds, so it is merged with the one before (that sample is skipped).
    """
    idx = np.arange(len(t_s))
    if len(t_s) >= 3:
        d = np.diff(t_s).tolist()
        if d[-1] < 0.5 * statistics.median(d[:-1]):  # a few dozen values: cheaper than np.median
            idx = np.delete(idx, len(t_s) - 2)
    return idx


def joint_program(
    name: str,
    header: ProgramHeader,
    rest_joints_deg: Sequence[float],
    t_s: FloatArray,
    joints_deg: FloatArray,
) -> str:
    """Program moving through joint setpoints (controller convention, deg); CR LF line ends."""
    check_name(name)
    keep = program_samples(t_s)
    t_s, joints_deg = t_s[keep], joints_deg[keep]
    n = len(t_s) - 1
    lines = _header(name, header)
    lines += [
        f"    AUTO REAL jt[6], rest[6], dur[{n}], i, n, ok",
        f"    AUTO LOC #here, #pt[{n}]",
        "    ; guard: the robot must be at the rest pose the plan was made for",
    ]
    lines += [f"    rest[{j + 1}] = {_f(q)}" for j, q in enumerate(rest_joints_deg)]
    lines += [
        "    HERE #here",
        "    DECOMPOSE jt[1] = #here",
        "    ok = TRUE",
        "    FOR i = 1 TO 6",
        f"        IF ABS(jt[i]-rest[i]) > {REST_TOLERANCE_DEG} THEN",
        "            ok = FALSE",
        "        END",
        "    END",
        "    IF NOT ok THEN",
        f'        TYPE "{name}: robot is not at the planned rest pose; no motion"',
        "        RETURN",
        "    END",
        "    ; joint setpoints (deg), one per trajectory cycle",
    ]
    for i, q in enumerate(joints_deg[1:].tolist(), start=1):
        lines.append(f"    SET #pt[{i}] = #PPOINT({_row(q)})")
    lines += _motion_block(name, n, segment_durations(t_s), "MOVE", "#pt")
    return "\r\n".join(lines) + "\r\n"


def cartesian_program(
    name: str,
    header: ProgramHeader,
    t_s: FloatArray,
    values: FloatArray,
    kind: str,
    axis_sensor: FloatArray,
    clamp_point_m: FloatArray,
) -> str:
    """Program moving by tool-frame offsets from ``HERE`` (assumes TOOL = the sensor frame)."""
    check_name(name)
    keep = program_samples(t_s)
    t_s, values = t_s[keep], values[keep]
    n = len(t_s) - 1
    lines = _header(name, header)
    lines += [
        f"    AUTO REAL dur[{n}], i, n",
        f"    AUTO LOC start, pt[{n}]",
        "    ; no robot model: offsets in the tool frame, which must be the sensor frame (TOOL)",
        "    HERE start",
    ]
    offsets = tool_offsets(kind, axis_sensor, clamp_point_m, values[1:])
    lines += [f"    SET pt[{i}] = start:TRANS({_row(row)})" for i, row in enumerate(offsets, start=1)]
    lines += _motion_block(name, n, segment_durations(t_s), "MOVES", "pt")
    return "\r\n".join(lines) + "\r\n"


def tool_offsets(kind: str, axis: FloatArray, clamp_m: FloatArray, values: FloatArray) -> list[list[float]]:
    """:func:`tool_offset` of each motion value (translations in one array operation)."""
    if kind == "translation":
        mm = np.outer(np.asarray(values, dtype=float) * 1000.0, np.asarray(axis, dtype=float))
        return np.column_stack([mm, np.zeros((mm.shape[0], 3))]).tolist()
    return [list(tool_offset(kind, axis, clamp_m, v)) for v in np.asarray(values, dtype=float).tolist()]


def tool_offset(kind: str, axis: FloatArray, clamp_m: FloatArray, value: float) -> tuple[float, ...]:
    """Tool-frame offset (mm, deg: x, y, z, yaw, pitch, roll Z-Y-Z') for one motion value."""
    if kind == "translation":
        mm = value * 1000.0
        return (float(axis[0]) * mm, float(axis[1]) * mm, float(axis[2]) * mm, 0.0, 0.0, 0.0)
    R = rot_axis(axis, value)
    T = transform(np.eye(3), clamp_m) @ transform(R, [0, 0, 0]) @ transform(np.eye(3), -clamp_m)
    yaw, pitch, roll = zyz_euler(T[:3, :3])
    p = T[:3, 3] * 1000.0
    return (float(p[0]), float(p[1]), float(p[2]), math.degrees(yaw), math.degrees(pitch), math.degrees(roll))
