"""From a validated plan request to the response and the V+ program (no HTTP, no storage)."""

from __future__ import annotations

import json
import math
import uuid
from dataclasses import dataclass
from datetime import UTC, datetime
from functools import cached_property
from typing import Any

import numpy as np

from vplus_bridge.api.schemas import PlanRequest, WrenchIn
from vplus_bridge.core.errors import DampingError
from vplus_bridge.core.estimate import SignalEstimate
from vplus_bridge.core.filters import SensorFilter
from vplus_bridge.core.geometry import Geometry
from vplus_bridge.core.planner import MotionLimits, Plan, Workpiece, plan
from vplus_bridge.robot.setpoints import JointSetpoints, joint_setpoints
from vplus_bridge.robot.transforms import from_rpy
from vplus_bridge.settings import Settings
from vplus_bridge.storage import PlanStore
from vplus_bridge.vplus.generator import ProgramHeader, cartesian_program, joint_program
from vplus_bridge.vplus.names import check_name


@dataclass(frozen=True)
class PlannedProgram:
    plan_id: str
    created_at: str
    response: dict[str, Any]
    program_text: str  # CR LF line ends

    @cached_property
    def response_json(self) -> str:
        """The response as JSON text, made once: the POST body, the stored plan and a stream's
        plan message. Strict JSON: a non-finite number raises ValueError (the estimate's
        optional figures are written as null before this)."""
        return json.dumps(self.response, separators=(",", ":"), allow_nan=False)


def wide_filter_of(req: PlanRequest) -> SensorFilter:
    return _filter(req.sensor_filter_wide)


def sensor_filter_of(req: PlanRequest) -> SensorFilter:
    return _filter(req.sensor_filter)


def _filter(f: Any) -> SensorFilter:
    if f.kind == "delay":
        return SensorFilter("delay", delay_s=f.delay_s)
    if f.kind == "jr3":
        return SensorFilter("jr3", stage=f.stage)
    if f.kind == "iir":
        return SensorFilter("iir", b=tuple(f.b), a=tuple(f.a), sample_rate_hz=f.sample_rate_hz)
    return SensorFilter()


def limits_of(settings: Settings) -> MotionLimits:
    return MotionLimits(
        max_velocity_m_s=settings.max_velocity_m_s,
        max_acceleration_m_s2=settings.max_acceleration_m_s2,
        max_angular_velocity_rad_s=settings.max_angular_velocity_rad_s,
        max_angular_acceleration_rad_s2=settings.max_angular_acceleration_rad_s2,
    )


def window_arrays(wrench: WrenchIn, field: str, settings: Settings) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and samples (N, 6) of one window, held to ``settings.max_samples``."""
    try:
        t, w = wrench.arrays()
    except ValueError as err:
        raise DampingError(field, str(err)) from err
    if w.shape[0] > settings.max_samples:
        raise DampingError(
            f"{field}.samples", f"{w.shape[0]} samples; at most {settings.max_samples} per window"
        )
    return t, w


def geometry_of(req: PlanRequest) -> Geometry:
    """The request's geometry, checked (DampingError for axes not unit or not perpendicular)."""
    g = req.geometry
    return Geometry.build(g.beam_axis, g.deflection_axis, g.clamp_point_m, g.signal)


def run_plan(
    req: PlanRequest,
    t: np.ndarray,
    w: np.ndarray,
    settings: Settings,
    estimate: SignalEstimate | None = None,
    wide: tuple[np.ndarray, np.ndarray] | None = None,
    geometry: Geometry | None = None,
) -> Plan:
    """The core's plan for a request; ``geometry``: :func:`geometry_of` the request, made already."""
    geometry = geometry or geometry_of(req)
    wp = req.workpiece
    cycle = req.robot.cycle_s if req.robot is not None else settings.cycle_s
    return plan(
        t,
        w,
        Workpiece(wp.length_m, wp.mass_kg, wp.grip_length_m, wp.calibrated),
        geometry,
        model=req.model,
        profile=req.profile,
        motion_kind=req.motion_kind,
        estimator=req.estimator,
        half_periods=req.half_periods,
        sensor_filter=sensor_filter_of(req),
        earliest_start_s=req.earliest_start_s,
        controller_latency_s=settings.controller_latency_s,
        cycle_s=cycle,
        limits=limits_of(settings),
        signal_estimate=estimate,
        wide=None if wide is None else (wide[0], wide[1], wide_filter_of(req)),
    )


def _estimate_out(p: Plan) -> dict[str, Any]:
    est, osc, q = p.estimate, p.corrected, p.coordinate
    quality = dict(est.quality)
    out: dict[str, Any] = {
        "frequency_hz": osc.omega_rad_s / (2 * math.pi),
        "omega_rad_s": osc.omega_rad_s,
        "decay_per_s": osc.alpha_per_s,
        "damping_ratio": osc.damping_ratio,
        "offset": est.offset,
        "signal_amplitude": osc.amplitude,
        "amplitude": {"value": q.amplitude, "unit": p.model.unit},
        "stiffness": {
            "value": p.model.stiffness(osc.natural_omega_sq),
            "unit": "N/m" if p.model.unit == "m" else "N m/rad",
        },
        "reference_time_s": osc.reference_time_s,
        "deflection_axis": [float(x) for x in p.deflection_axis],
        "quality": {
            k: (v if not isinstance(v, float) or math.isfinite(v) else None) for k, v in quality.items()
        },
        "method": est.method,
        "phase_rad": q.phase_rad,
        "uncertainty": {k: float(v) for k, v in est.std.items() if math.isfinite(v)},
        # optional fields present as null, as the response model writes them (the POST body,
        # the stored plan and a stream's plan message are this dict's JSON as it is)
        "second_mode": None,
        "sensed_workpiece": None,
    }
    second = p.second_mode or est.second_mode
    if second is not None:
        out["second_mode"] = {
            "frequency_hz": second.omega_rad_s / (2 * math.pi),
            "decay_per_s": second.alpha_per_s,
            "signal_amplitude": second.amplitude,
            "cancelled": p.second_mode is not None,
            "source": p.second_mode_source or "window",
        }
    if p.sensed_workpiece is not None:
        out["sensed_workpiece"] = {
            "mass_kg": p.sensed_workpiece.mass_kg,
            "length_m": p.sensed_workpiece.length_m,
            "centre_of_gravity_m": [float(x) for x in p.sensed_workpiece.centre_of_gravity_m],
        }
    return out


def _header(plan_id: str, created: str, req: PlanRequest, p: Plan) -> ProgramHeader:
    wp = p.workpiece
    osc = p.corrected
    prof = p.profile
    lines = (
        f"workpiece: L = {wp.length_m:.4f} m, m = {wp.mass_kg:.4f} kg, grip = {wp.grip_length_m:.4f} m",
        f"model: {p.model.name}, profile: {prof.kind}, {p.motion_kind} about/along "
        f"({', '.join(f'{x:.4f}' for x in p.motion_axis)}) sensor frame",
        f"estimate: {req.estimator}, f = {osc.omega_rad_s / (2 * math.pi):.4f} Hz, zeta = {osc.damping_ratio:.5f}, "
        f"amplitude = {p.coordinate.amplitude:.5f} {p.model.unit} at t = {osc.reference_time_s:.4f} s",
        f"motion: start {prof.start_s:.4f} s, end {prof.end_s:.4f} s (caller's clock), "
        f"{len(p.trajectory_t_s) - 1} segments",
    )
    return ProgramHeader(plan_id, created, lines)


def make_plan(req: PlanRequest, settings: Settings) -> PlannedProgram:
    """Plan, program and setpoints for one request; raises DampingError on bad input."""
    check_name(req.program_name)
    t, w = window_arrays(req.wrench, "wrench", settings)
    return plan_from_arrays(req, t, w, settings)


def plan_from_arrays(
    req: PlanRequest,
    t: np.ndarray,
    w: np.ndarray,
    settings: Settings,
    estimate: SignalEstimate | None = None,
    wide: tuple[np.ndarray, np.ndarray] | None = None,
    geometry: Geometry | None = None,
) -> PlannedProgram:
    check_name(req.program_name)
    if wide is None and req.wrench_wide is not None:
        wide = window_arrays(req.wrench_wide, "wrench_wide", settings)
    p = run_plan(req, t, w, settings, estimate, wide, geometry)
    plan_id = uuid.uuid4().hex
    created = datetime.now(UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")
    header = _header(plan_id, created, req, p)
    setpoints: JointSetpoints | None = None
    clamp = [float(x) for x in req.geometry.clamp_point_m]
    if req.robot is not None:
        fts = from_rpy(req.robot.flange_to_sensor.xyz_m, np.radians(req.robot.flange_to_sensor.rpy_deg))
        setpoints = joint_setpoints(
            p.trajectory_t_s,
            p.trajectory_value,
            p.motion_kind,
            p.motion_axis,
            np.asarray(clamp),
            req.robot.joints_deg,
            fts,
            req.robot.cycle_s,
        )
        text = joint_program(
            req.program_name, header, setpoints.joints_deg[0], p.trajectory_t_s, setpoints.joints_deg
        )
    else:
        text = cartesian_program(
            req.program_name,
            header,
            p.trajectory_t_s,
            p.trajectory_value,
            p.motion_kind,
            p.motion_axis,
            np.asarray(clamp),
        )
    prof = p.profile
    period = 2 * math.pi / p.corrected.omega_rad_s
    response: dict[str, Any] = {
        "id": plan_id,
        "created_at": created,
        "estimate": _estimate_out(p),
        "motion": {
            "model": p.model.name,
            "profile": prof.kind,
            "kind": p.motion_kind,
            "axis": [float(x) for x in p.motion_axis],
            "amplitude": p.amplitude,
            "phase_rad": p.phase_rad,
            "start_s": prof.start_s,
            "end_s": prof.end_s,
            "half_periods": prof.half_periods or round(2 * prof.duration_s / period),
            "trajectory": {"t_s": p.trajectory_t_s.tolist(), "value": p.trajectory_value.tolist()},
            "unit": "m" if p.motion_kind == "translation" else "rad",
            "peak_velocity": p.peak_velocity,
            "peak_acceleration": p.peak_acceleration,
            "clamp_point_m": clamp,
        },
        "vplus": {
            "program_name": req.program_name,
            "text": text.replace("\r\n", "\n"),
            "url": f"/v1/plans/{plan_id}/program.v2",
        },
        "joint_setpoints": None
        if setpoints is None
        else {
            "cycle_s": setpoints.cycle_s,
            "t_s": setpoints.t_s.tolist(),
            "joints_deg": setpoints.joints_deg.tolist(),
            "max_joint_speed_deg_s": setpoints.max_joint_speed_deg_s.tolist(),
        },
        "warnings": list(p.warnings),
    }
    return PlannedProgram(plan_id, created, response, text)


def store_plan(store: PlanStore, planned: PlannedProgram, request: PlanRequest | dict[str, Any]) -> None:
    """Store a plan with the request it came from (without its samples), in one transaction."""
    record = (
        request
        if isinstance(request, dict)
        else request.model_dump(mode="json", exclude={"wrench", "wrench_wide"})
    )
    name = str(record.get("program_name", planned.response["vplus"]["program_name"]))
    store.put(planned.plan_id, planned.created_at, name, record, planned.response_json, planned.program_text)
