"""The in-process closed loop: the emulator's FE strip, a delayed noisy moment signal, the planner.

Not the emulator service: only its beam physics (``emulator.physics.beam``), driven directly so
that the damping core is tested against a multi-mode beam it shares no model code with. Used by
the closed-loop acceptance tests and by ``vplus-bridge demo --in-process``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from emulator.physics.workpieces import ALUMINIUM, BRASS, STEEL, Strip
from vplus_bridge.core.filters import SensorFilter
from vplus_bridge.core.geometry import Geometry
from vplus_bridge.core.planner import Plan, Workpiece, plan

BEAM_AXIS = np.array([0.0, 0.0, 1.0])
DEFLECTION_AXIS = np.array([1.0, 0.0, 0.0])
CLAMP_POINT = np.array([0.0, 0.0, 0.06])


STRIPS = (STEEL, ALUMINIUM, BRASS)


@dataclass
class LoopResult:
    plan: Plan
    initial_amplitude: float  # tip, fraction of L, at the release
    start_amplitude: float  # tip, fraction of L, envelope when the motion starts
    residual: float  # tip, fraction of L, after the motion


def _wrench(force_d: np.ndarray, moment_a: np.ndarray) -> np.ndarray:
    """Sensor-frame samples for loads along d = x and a = y at the clamp point."""
    n = force_d.size
    w = np.zeros((n, 6))
    w[:, 0] = force_d
    w[:, 4] = moment_a + CLAMP_POINT[2] * force_d  # M_sensor = M_c + c x F
    w[:, 2] = -0.3  # an uncalibrated offset on an unused channel
    w[:, 4] += 0.02  # and on the signal channel
    return w


def run(
    strip: Strip,
    initial_fraction: float = 0.10,
    model: str = "cantilever",
    profile: str = "smooth",
    delay_s: float = 0.128,
    noise_fraction: float = 0.005,
    seed: int = 0,
    settle_s: float = 0.5,
    window_s: float = 1.0,
    dt_s: float = 0.001,
    estimator: str = "fit",
) -> LoopResult:
    rng = np.random.default_rng(seed)
    beam = strip.beam()
    L = strip.length_m
    beam.reset(initial_fraction * L)
    period = 2.0 * math.pi / float(beam.damped_omega[0])
    # Free decay until the window (plus the filter delay) is complete.
    t_end_window = settle_s + window_s
    n_free = round((t_end_window) / dt_s)
    t = np.arange(n_free + 1) * dt_s
    force = np.empty(t.size)
    moment = np.empty(t.size)
    tip = np.empty(t.size)
    for i in range(t.size):
        if i:
            beam.step(dt_s, 0.0, 0.0)
        force[i], moment[i] = beam.load_on_clamp()
        tip[i] = beam.tip_deflection_m
    amp_moment = float(np.max(np.abs(moment)))
    # What the sensor shows at time t is the load at t - delay, plus noise.
    sel = t >= settle_s
    t_win = t[sel]
    src = t_win - delay_s
    f_meas = np.interp(src, t, force) + rng.normal(0, noise_fraction * amp_moment / 0.3, t_win.size)
    m_meas = np.interp(src, t, moment) + rng.normal(0, noise_fraction * amp_moment, t_win.size)
    geometry = Geometry.build(BEAM_AXIS, DEFLECTION_AXIS, CLAMP_POINT, "moment")
    flt = SensorFilter("delay", delay_s=delay_s) if delay_s > 0 else SensorFilter()
    p = plan(
        t_win,
        _wrench(f_meas, m_meas),
        Workpiece(L, strip.mass_kg, strip.grip_m),
        geometry,
        model=model,
        profile=profile,
        sensor_filter=flt,
        estimator=estimator,
    )
    # Free decay until the motion starts, then the motion, then a free tail.
    prof = p.profile
    t_now = t[-1]
    rot = p.motion_kind == "rotation"
    tail = 2.0 * period
    steps = math.ceil((prof.end_s + tail - t_now) / dt_s)
    tips = np.empty(steps)
    times = t_now + dt_s * (np.arange(steps) + 1)
    start_env = None
    for i in range(steps):
        mid = t_now + dt_s * (i + 0.5)
        acc = float(prof.acceleration(mid))
        beam.step(dt_s, 0.0 if rot else acc, acc if rot else 0.0)
        tips[i] = beam.tip_deflection_m
        if start_env is None and times[i] >= prof.start_s:
            start_env = float(beam.mode_amplitudes_m()[0])
    after = times >= prof.end_s
    residual = float(np.max(np.abs(tips[after])))
    return LoopResult(p, initial_fraction, (start_env or 0.0) / L, residual / L)
