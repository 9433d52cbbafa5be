"""The emulator service: scenario, excitation, clock, sensor stream, robot, monitor, truth."""

from __future__ import annotations

import threading
from dataclasses import asdict, replace
from typing import Annotated, Any

import numpy as np
from fastapi import APIRouter, Depends, FastAPI, HTTPException, Query, Request
from fastapi.responses import Response
from pydantic_settings import BaseSettings, SettingsConfigDict

from emulator import __version__
from emulator.cell import Cell
from emulator.controller.vplus_parse import VPlusError
from emulator.physics.workpieces import LIBRARY, Strip
from emulator.scenario import DEFAULT_REST_JOINTS_DEG, Scenario
from emulator.server.schemas import AdvanceIn, ExciteIn, MonitorIn, MonitorOut, ProgramIn, ScenarioIn


class EmulatorSettings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="VPLUS_EMULATOR_", extra="ignore", env_ignore_empty=True)
    host: str = "127.0.0.1"
    port: int = 8100
    realtime: float | None = None  # default for /v1/clock/advance; None = as fast as possible


class State:
    """The one cell of this emulator and the lock that serialises access to it."""

    def __init__(self, settings: EmulatorSettings) -> None:
        self.settings = settings
        self.lock = threading.Lock()
        self.cell = Cell(Scenario())


def get_state(request: Request) -> State:
    state: State = request.app.state.emulator
    return state


StateDep = Annotated[State, Depends(get_state)]
router = APIRouter(prefix="/v1", tags=["emulator"])


def _strip(s: Any) -> Strip:
    custom = [s.length_m, s.width_m, s.thickness_m, s.mass_kg, s.youngs_pa]
    if all(v is None for v in custom):
        if s.name not in LIBRARY:
            raise HTTPException(
                422,
                detail=f"strip.name: unknown strip {s.name!r}; one of {sorted(LIBRARY)} or give its dimensions",
            )
        return replace(LIBRARY[s.name], grip_m=s.grip_m)
    if any(v is None for v in custom):
        raise HTTPException(
            422, detail="strip: a user-defined strip needs length_m, width_m, thickness_m, mass_kg, youngs_pa"
        )
    if s.grip_m >= 0.5 * s.length_m:
        raise HTTPException(422, detail="strip.grip_m: must be less than half the length")
    return Strip(s.name, s.length_m, s.width_m, s.thickness_m, s.mass_kg, s.youngs_pa, s.grip_m)


def _scenario_out(cell: Cell) -> dict[str, Any]:
    sc = cell.scenario
    out = asdict(sc)
    out["strip"] = asdict(sc.strip)
    beam = cell.beam
    out["natural_frequencies_hz"] = [float(x) for x in beam.omega_n / (2 * np.pi)]
    out["damping_ratios"] = [float(x) for x in beam.zeta]
    out["time_s"] = cell.time_s
    return out


@router.post("/scenario")
def configure(body: ScenarioIn, state: StateDep) -> dict[str, Any]:
    """Configure and reset the cell (time restarts at 0)."""
    b, d = np.asarray(body.beam_axis), np.asarray(body.deflection_axis)
    if abs(np.linalg.norm(b) - 1) > 1e-6 or abs(np.linalg.norm(d) - 1) > 1e-6 or abs(b @ d) > 1e-6:
        raise HTTPException(422, detail="beam_axis and deflection_axis must be perpendicular unit vectors")
    sc = Scenario(
        strip=_strip(body.strip),
        joints_deg=tuple(body.joints_deg) if body.joints_deg else DEFAULT_REST_JOINTS_DEG,
        flange_to_sensor_xyz_m=tuple(body.flange_to_sensor_xyz_m),  # type: ignore[arg-type]
        flange_to_sensor_rpy_deg=tuple(body.flange_to_sensor_rpy_deg),  # type: ignore[arg-type]
        clamp_point_m=tuple(body.clamp_point_m),  # type: ignore[arg-type]
        beam_axis=tuple(body.beam_axis),  # type: ignore[arg-type]
        deflection_axis=tuple(body.deflection_axis),  # type: ignore[arg-type]
        filter_stage=body.filter_stage,
        calibrated=body.calibrated,
        seed=body.seed,
        cycle_s=body.cycle_s,
        damping_ratio=body.damping_ratio,
        tool_mass_kg=body.tool_mass_kg,
    )
    for name in ("noise_sigma", "offset", "full_scale"):
        value = getattr(body, name)
        if value is not None:
            setattr(sc, name, tuple(value))
    with state.lock:
        try:
            state.cell = Cell(sc)
        except VPlusError as err:
            raise HTTPException(422, detail=f"joints_deg: {err}") from err
        return _scenario_out(state.cell)


@router.get("/scenario")
def scenario(state: StateDep) -> dict[str, Any]:
    with state.lock:
        return _scenario_out(state.cell)


@router.post("/excite")
def excite(body: ExciteIn, state: StateDep) -> MonitorOut:
    """Release the strip from a static deflection, or start a fast robot motion."""
    with state.lock:
        cell = state.cell
        if body.kind == "deflection":
            cell.excite_deflection(body.tip_fraction)
            return MonitorOut(reply=".", ok=True, time_s=cell.time_s)
        if body.joints_deg is None:
            raise HTTPException(422, detail="joints_deg: a motion needs joint targets")
        args = ", ".join(f"{v:.4f}" for v in body.joints_deg)
        reply = cell.controller.do(f"SPEED {body.speed_pct:g}\nMOVE #PPOINT({args})")
        return MonitorOut(reply=reply, ok=reply == ".", time_s=cell.time_s)


@router.post("/clock/advance")
def advance(body: AdvanceIn, state: StateDep) -> dict[str, float]:
    """Run the simulation for ``seconds`` (as fast as possible unless a realtime factor is set)."""
    with state.lock:
        cell = state.cell
        cell.realtime = body.realtime if body.realtime is not None else state.settings.realtime
        cell.advance(body.seconds)
        return {"time_s": cell.time_s}


@router.get("/clock")
def clock(state: StateDep) -> dict[str, float]:
    with state.lock:
        return {"time_s": state.cell.time_s}


@router.get("/wrench", responses={200: {"content": {"application/json": {}, "application/octet-stream": {}}}})
def wrench(
    state: StateDep,
    t0: Annotated[float, Query(ge=0.0)] = 0.0,
    t1: Annotated[float | None, Query(ge=0.0)] = None,
    rate_hz: Annotated[float, Query(gt=0.0, le=8000.0)] = 1000.0,
    format: Annotated[str, Query(pattern="^(json|f64)$")] = "json",
    raw: bool = False,
) -> Any:
    """The sensor stream (N, N m, sensor frame) of the configured filter stage (or filter 0).

    ``format=f64``: little-endian float64 rows ``t, fx, fy, fz, mx, my, mz``.
    """
    with state.lock:
        cell = state.cell
        end = cell.time_s if t1 is None else t1
        t, w, sat = cell.wrench(t0, end, rate_hz, raw)
        stage = 0 if raw else cell.scenario.filter_stage
    if format == "f64":
        data = np.column_stack([t, w]).astype("<f8").tobytes() if t.size else b""
        return Response(
            content=data, media_type="application/octet-stream", headers={"X-Filter-Stage": str(stage)}
        )
    return {
        "t_s": t.tolist(),
        "samples": w.tolist(),
        "saturated": bool(sat.any()),
        "saturated_count": int(sat.sum()),
        "filter_stage": stage,
        "rate_hz": rate_hz,
    }


@router.get("/robot")
def robot(state: StateDep) -> dict[str, Any]:
    with state.lock:
        ctl = state.cell.controller
        return {**ctl.where(), **ctl.status(), "time_s": state.cell.time_s, "log": ctl.log[-20:]}


@router.get("/truth")
def truth(
    state: StateDep,
    t0: Annotated[float, Query(ge=0.0)] = 0.0,
    t1: Annotated[float | None, Query(ge=0.0)] = None,
) -> dict[str, Any]:
    """Ground truth at 1 kHz: tip deflection (m, +d), clamp offsets from rest, joints."""
    with state.lock:
        cell = state.cell
        tr = cell.truth(t0, cell.time_s if t1 is None else t1)
        modes = cell.mode_amplitudes_m()
        freqs = cell.beam.omega_n / (2 * np.pi)
    out: dict[str, Any] = {k: v.tolist() for k, v in tr.items()}
    out["mode_amplitudes_m"] = modes.tolist()  # now, per bending mode
    out["mode_frequencies_hz"] = freqs.tolist()
    return out


@router.post("/programs")
def load(body: ProgramIn, state: StateDep) -> MonitorOut:
    """LOAD: the text of one or more V+ programs; all or nothing."""
    with state.lock:
        reply = state.cell.controller.load(body.text)
        return MonitorOut(reply=reply, ok=reply == ".", time_s=state.cell.time_s)


@router.post("/monitor")
def monitor(body: MonitorIn, state: StateDep) -> MonitorOut:
    """A monitor command: EXECUTE prog(args), ABORT, STATUS, WHERE, DO <instruction>."""
    with state.lock:
        reply = state.cell.controller.monitor(body.command)
        return MonitorOut(reply=reply, ok=not reply.startswith("*"), time_s=state.cell.time_s)


def create_app(settings: EmulatorSettings | None = None) -> FastAPI:
    settings = settings or EmulatorSettings()
    app = FastAPI(
        title="vplus-bridge emulator",
        version=__version__,
        description="An RX130 + JR3 + V+ cell holding an oscillating strip.",
    )
    app.state.emulator = State(settings)

    @app.get("/healthz", tags=["health"])
    def healthz() -> dict[str, str]:
        return {"status": "ok", "version": __version__}

    app.include_router(router)
    return app
