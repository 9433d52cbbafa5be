"""Motion profiles, limits, start time and the plan value."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from vplus_bridge.core.errors import DampingError
from vplus_bridge.core.geometry import GRAVITY_M_S2, Geometry
from vplus_bridge.core.planner import MotionLimits, Workpiece, plan
from vplus_bridge.core.profiles import design_cosine, design_smooth
from vplus_bridge.core.sinusoid import DampedSinusoid

W1 = 2 * math.pi * 1.7
A1 = 0.005 * W1
W2 = 6.267 * W1
INTEGRATOR = {"method": "DOP853", "rtol": 1e-11, "atol": 1e-14, "max_step": 2e-3}
NULL_TOL = 1e-8  # of the initial amplitude


def _end_state(profile, alpha: float, omega: float, s0) -> np.ndarray:
    wn2 = alpha**2 + omega**2

    def rhs(t, s):
        return [s[1], -2 * alpha * s[1] - wn2 * s[0] - float(profile.acceleration(t))]

    sol = solve_ivp(rhs, (profile.start_s, profile.end_s), s0, **INTEGRATOR)
    return sol.y[:, -1]


def test_smooth_profile_is_rest_to_rest_and_nulls_both_modes() -> None:
    osc = DampedSinusoid(A1, W1, 0.04, -0.01, 0.0)
    prof = design_smooth(osc, 1.0, 0.2, 2 * math.pi / W1, W2, 6 * A1)
    ends = [prof.start_s, prof.end_s]
    assert prof.velocity(ends) == pytest.approx([0, 0], abs=1e-12)
    assert prof.acceleration(ends) == pytest.approx([0, 0], abs=1e-9)
    assert float(prof.position(prof.end_s)) == pytest.approx(0.0, abs=1e-12)
    assert prof.duration_s <= 2 * math.pi / W1 + 1e-12
    end = _end_state(prof, A1, W1, osc.state(prof.start_s))
    assert math.hypot(end[0], end[1] / W1) <= NULL_TOL * osc.amplitude
    # The second mode, from rest, is left (almost) at rest even with w2 off by +-10 %,
    # where the seed's cosine (same duration) rings it.
    cos = design_cosine(osc, 1.0, 0.2, 2)
    for factor in (0.9, 1.0, 1.1):
        w2 = W2 * factor
        smooth_e = _end_state(prof, 6 * A1, w2, [0.0, 0.0])
        cos_e = _end_state(cos, 6 * A1, w2, [0.0, 0.0])
        assert math.hypot(smooth_e[0], smooth_e[1] / w2) < 0.2 * math.hypot(cos_e[0], cos_e[1] / w2)


SERIES_TOL = 1e-10  # of the peak value: the compiled series against quadrature of u''


def test_smooth_position_and_velocity_are_the_integrals_of_its_acceleration() -> None:
    osc = DampedSinusoid(A1, W1, 0.04, -0.01, 0.0)
    mode2 = (DampedSinusoid(6 * A1, W2, 0.002, 0.001, 0.0), 0.4)
    prof = design_smooth(osc, 1.0, 0.2, 2 * math.pi / W1, W2, 6 * A1, mode2=mode2)
    assert len(prof.coefficients) == 16  # the 8-harmonic design
    t = np.linspace(prof.start_s, prof.end_s, 41)

    def rhs(_t, s):
        return [s[1], float(prof.acceleration(_t))]

    sol = solve_ivp(rhs, (prof.start_s, prof.end_s), [0.0, 0.0], t_eval=t, **INTEGRATOR)
    u_peak, v_peak, _ = prof.peaks()
    assert prof.position(t) == pytest.approx(sol.y[0], abs=SERIES_TOL * u_peak)
    assert prof.velocity(t) == pytest.approx(sol.y[1], abs=SERIES_TOL * v_peak)
    # the peaks are the grid maxima of the same series
    dense = np.linspace(prof.start_s, prof.end_s, 4001)
    assert u_peak == pytest.approx(float(np.max(np.abs(prof.position(dense)))), rel=1e-4)
    assert v_peak == pytest.approx(float(np.max(np.abs(prof.velocity(dense)))), rel=1e-4)


def _window(amplitude_nm: float = 0.02, f_hz: float = 1.7, seconds: float = 1.2):
    t = 20.0 + np.arange(int(seconds * 1000)) * 1e-3
    w = 2 * math.pi * f_hz
    s = amplitude_nm * np.exp(-0.005 * w * (t - t[0])) * np.cos(w * (t - t[0]))
    wrench = np.zeros((t.size, 6))
    wrench[:, 4] = s  # moment about a = b x d = y
    wrench[:, 0] = s / 0.25
    return t, wrench


GEOM = Geometry.build([0, 0, 1], [1, 0, 0], [0, 0, 0])
STEEL = Workpiece(0.53, 0.035)


@pytest.mark.parametrize("profile", ["smooth", "cosine"])
def test_plan_samples_the_motion_on_the_cycle(profile: str) -> None:
    t, w = _window()
    p = plan(t, w, STEEL, GEOM, profile=profile, earliest_start_s=t[-1] + 0.1, cycle_s=0.016)
    tt = p.trajectory_t_s
    assert tt[0] == p.profile.start_s and tt[-1] == pytest.approx(p.profile.end_s, abs=1e-12)
    assert np.diff(tt)[:-1] == pytest.approx(np.full(tt.size - 2, 0.016))
    assert 0 < tt[-1] - tt[-2] <= 0.016 + 1e-12
    assert p.trajectory_value == pytest.approx(p.displacement(tt), abs=0)
    assert p.profile.start_s >= t[-1] + 0.1
    if profile == "smooth":
        assert p.profile.start_s == t[-1] + 0.1  # no waiting for a phase
    else:
        assert p.profile.start_s - (t[-1] + 0.1) <= 0.5 / 1.7 + 1e-9  # within half a period
    assert p.motion_kind == "translation"
    assert p.motion_axis == pytest.approx([1, 0, 0])


def test_default_earliest_start_is_the_controller_latency() -> None:
    t, w = _window()
    p = plan(t, w, STEEL, GEOM, controller_latency_s=0.07)
    assert p.earliest_start_s == pytest.approx(t[-1] + 0.07)


def test_rotation_about_a_for_the_rotational_model() -> None:
    t, w = _window()
    p = plan(t, w, STEEL, GEOM, model="rotational", profile="cosine")
    assert p.motion_kind == "rotation"
    assert p.motion_axis == pytest.approx([0, 1, 0])  # a = b x d


def test_limits_lengthen_or_refuse() -> None:
    t, w = _window(amplitude_nm=0.06)
    free = plan(t, w, STEEL, GEOM, profile="cosine")
    tight = MotionLimits(max_velocity_m_s=0.6 * free.peak_velocity, max_acceleration_m_s2=1e3)
    longer = plan(t, w, STEEL, GEOM, profile="cosine", limits=tight)
    assert longer.profile.half_periods == 4
    assert longer.peak_velocity <= tight.max_velocity_m_s
    assert any("lengthened" in x for x in longer.warnings)
    with pytest.raises(DampingError, match="beyond the clamp limits"):
        plan(t, w, STEEL, GEOM, profile="smooth", limits=MotionLimits(max_velocity_m_s=1e-4))


def test_start_time_refusals() -> None:
    t, w = _window()
    with pytest.raises(DampingError, match="must not precede") as err:
        plan(t, w, STEEL, GEOM, earliest_start_s=t[-1] - 0.5)
    assert err.value.field == "earliest_start_s"
    with pytest.raises(DampingError, match="extrapolation"):
        plan(t, w, STEEL, GEOM, earliest_start_s=t[-1] + 10.0)


def test_calibrated_sensor_gives_the_workpiece() -> None:
    L, m, grip = 0.53, 0.035, 0.03
    t, w = _window()
    weight = m * GRAVITY_M_S2 * np.array([0, -1.0, 0])
    cog = np.array([0, 0, L / 2 - grip])
    w[:, :3] += weight
    w[:, 3:] += np.cross(cog, weight)
    p = plan(t, w, Workpiece(None, None, grip, calibrated=True), GEOM)
    assert p.sensed_workpiece is not None
    assert p.sensed_workpiece.mass_kg == pytest.approx(m, rel=0.01)
    assert p.sensed_workpiece.length_m == pytest.approx(L, rel=0.01)
    assert p.workpiece.length_m == pytest.approx(L, rel=0.01)
    warned = plan(t, w, Workpiece(0.8, m, grip, calibrated=True), GEOM)
    assert any("length_m" in x for x in warned.warnings)
    with pytest.raises(DampingError, match="required unless"):
        plan(t, w, Workpiece(None, m, grip), GEOM)
