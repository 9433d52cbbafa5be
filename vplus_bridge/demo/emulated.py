"""The closed loop in-process against the full emulator (FE strip, JR3, V+ controller).

The bridge's planner reads the emulated sensor's stream, its V+ program is loaded into and run
by the emulated controller, and the emulator's ground truth says what is left. No HTTP: the
end-to-end tests over HTTP exercise the same loop through the two services.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from emulator.cell import Cell
from emulator.physics.workpieces import Strip
from emulator.scenario import Scenario
from vplus_bridge.api.schemas import PlanRequest
from vplus_bridge.service import PlannedProgram, plan_from_arrays
from vplus_bridge.settings import Settings

SETTLE_S = 0.5  # after the excitation, as in the seed
NETWORK_S = 0.02  # plan to controller


@dataclass
class EmulatedResult:
    planned: PlannedProgram
    start_amplitude: float  # fraction of L: tip envelope at the motion start
    residual: float  # fraction of L: max |tip| over two periods after the motion
    mode1_residual: float  # fraction of L: the first mode's tip envelope at the end (what the skill targets)
    trajectory_rms_m: float  # executed clamp trajectory against the plan (translation) or rad
    skill_s: float  # from the end of the excitation to the end of the adjustment
    free_decay_s: float  # what the free decay would need for the same reduction
    cell: Cell


def request_for(
    scenario: Scenario, model: str, profile: str, estimator: str = "fit", stage: int | None = None
) -> dict:
    strip = scenario.strip
    return {
        "workpiece": {"length_m": strip.length_m, "mass_kg": strip.mass_kg, "grip_length_m": strip.grip_m},
        "model": model,
        "profile": profile,
        "estimator": estimator,
        "wrench": {},
        "geometry": {
            "beam_axis": list(scenario.beam_axis),
            "deflection_axis": list(scenario.deflection_axis),
            "clamp_point_m": list(scenario.clamp_point_m),
        },
        "sensor_filter": {"kind": "jr3", "stage": scenario.filter_stage if stage is None else stage},
        "robot": {
            "joints_deg": list(scenario.joints_deg),
            "flange_to_sensor": {
                "xyz_m": list(scenario.flange_to_sensor_xyz_m),
                "rpy_deg": list(scenario.flange_to_sensor_rpy_deg),
            },
            "cycle_s": scenario.cycle_s,
        },
        "program_name": "damp1",
    }


def run_emulated(
    strip: Strip,
    initial_fraction: float = 0.10,
    model: str = "cantilever",
    profile: str = "smooth",
    seed: int = 0,
    window_s: float = 1.2,
    estimator: str = "fit",
    scenario: Scenario | None = None,
    settings: Settings | None = None,
    use_wide: bool = True,
) -> EmulatedResult:
    sc = replace(scenario or Scenario(), strip=strip, seed=seed)
    settings = settings or Settings(database_path=Path(":memory:"))
    cell = Cell(sc)
    cell.advance(0.1)
    t_release = cell.time_s
    cell.excite_deflection(initial_fraction)
    cell.advance(SETTLE_S + window_s)
    t, w, _ = cell.wrench(t_release + SETTLE_S, cell.time_s, 1000.0)
    body = request_for(sc, model, profile, estimator)
    body["earliest_start_s"] = cell.time_s + settings.controller_latency_s
    req = PlanRequest.model_validate(body)
    t_raw, w_raw, _ = cell.wrench(t_release + SETTLE_S, cell.time_s, 1000.0, raw=True)
    planned = plan_from_arrays(req, t, w, settings, wide=(t_raw, w_raw) if use_wide else None)
    motion = planned.response["motion"]
    cell.advance(NETWORK_S)
    reply = cell.controller.load(planned.program_text)
    if reply != ".":
        raise RuntimeError(f"LOAD failed: {reply}")
    wait = motion["start_s"] - cell.time_s
    reply = cell.controller.execute("damp1", [wait])
    if reply != ".":
        raise RuntimeError(f"EXECUTE failed: {reply}")
    beam = cell.beam
    period = 2 * math.pi / float(beam.damped_omega[0])
    cell.advance(motion["start_s"] - cell.time_s)
    start_env = float(cell.mode_amplitudes_m()[0])
    cell.advance(motion["end_s"] - cell.time_s + 2 * period)
    truth = cell.truth(motion["end_s"], cell.time_s)
    L = strip.length_m
    residual = float(np.max(np.abs(truth["tip_m"]))) / L
    planned_t = np.asarray(motion["trajectory"]["t_s"])
    planned_v = np.asarray(motion["trajectory"]["value"])
    during = cell.truth(motion["start_s"], motion["end_s"])
    key = "clamp_u_m" if motion["kind"] == "translation" else "clamp_theta_rad"
    expected = np.interp(during["t_s"], planned_t, planned_v)
    rms = float(np.sqrt(np.mean((during[key] - expected) ** 2))) if during["t_s"].size else math.inf
    zeta, omega = float(beam.zeta[0]), float(beam.damped_omega[0])
    free = math.log(start_env / L / residual) / (zeta * omega) if residual > 0 else math.inf
    mode1 = (
        float(cell.mode_amplitudes_m()[0]) * math.exp(2 * period * zeta * float(beam.omega_n[0])) / L
    )  # back to the motion's end
    return EmulatedResult(
        planned, start_env / L, residual, mode1, rms, motion["end_s"] - t_release, free, cell
    )
