"""Seed Section 2: the exact cosine adjustment for the damped 1-DOF oscillator, by integration."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from vplus_bridge.core.oscillator import (
    cosine_start_times,
    forced_state_matrix,
    free_response,
    harmonic_state_matrix,
    seed_amplitude,
    seed_phase_rad,
    transition_matrix,
)
from vplus_bridge.core.profiles import design_cosine, smooth_basis
from vplus_bridge.core.sinusoid import DampedSinusoid

RESIDUAL_TOL = 1e-6  # of x0, the bound
INTEGRATOR = {"method": "DOP853", "rtol": 1e-12, "atol": 1e-14}
LIMIT_TOL = 1e-6
WN = 2.0 * math.pi * 1.8  # rad/s, a steel strip's first mode


def _simulate(alpha: float, omega: float, gripper_acc, t0: float, t1: float, y0) -> np.ndarray:
    """Integrate m x'' + c (x' - u') + k (x - u) = 0 in relative form e = x - u."""
    wn2 = alpha**2 + omega**2

    def rhs(t: float, s: np.ndarray) -> list[float]:
        return [s[1], -2 * alpha * s[1] - wn2 * s[0] - gripper_acc(t)]

    sol = solve_ivp(rhs, (t0, t1), y0, **INTEGRATOR)
    assert sol.success
    return sol.y[:, -1]


@pytest.mark.parametrize("zeta", [0.0, 0.001, 0.005, 0.02, 0.1, 0.3])
@pytest.mark.parametrize("n", range(1, 7))
def test_cosine_adjustment_leaves_the_mass_at_rest(zeta: float, n: int) -> None:
    alpha, omega = zeta * WN, WN * math.sqrt(1 - zeta**2)
    x0 = 1.0
    phi = seed_phase_rad(alpha, omega)
    x_max = seed_amplitude(x0, alpha, omega, n)
    t0 = phi / omega
    t1 = t0 + n * math.pi / omega
    # phase 1: free response from x0 at rest at t = 0, up to t0
    state0 = _simulate(alpha, omega, lambda t: 0.0, 0.0, t0, [x0, 0.0])
    assert state0[0] == pytest.approx(float(free_response(x0, alpha, omega, t0)), abs=1e-10)
    # phase 2: gripper x_G = x_max cos(w t - phi); its acceleration drives the relative motion
    end = _simulate(alpha, omega, lambda t: -x_max * omega**2 * math.cos(omega * t - phi), t0, t1, state0)
    residual = math.hypot(end[0], end[1] / WN)
    assert residual <= RESIDUAL_TOL * x0
    # The gripper ends at x_max cos(n pi): displaced by -2 x_max from its start for odd n.
    final = x_max * math.cos(n * math.pi) - x_max
    assert final == pytest.approx(0.0 if n % 2 == 0 else -2 * x_max, abs=1e-12)


@pytest.mark.parametrize("n", range(1, 7))
def test_limits_for_vanishing_damping(n: int) -> None:
    for alpha in (1e-7, 1e-9):
        assert seed_phase_rad(alpha, WN) == pytest.approx(math.pi / 2, abs=LIMIT_TOL)
        assert seed_amplitude(1.0, alpha, WN, n) == pytest.approx(2.0 / (n * math.pi), rel=LIMIT_TOL)
    # exactly zero damping is handled in closed form, not as a limit
    assert seed_phase_rad(0.0, WN) == math.pi / 2
    assert seed_amplitude(1.0, 0.0, WN, n) == pytest.approx(2.0 / (n * math.pi), rel=1e-12)


def test_phase_matches_the_seeds_closed_form() -> None:
    """phi = pi - arctan(2 w^3 / (a (a^2 + 3 w^2))): the one closed form of the seed that survives."""
    for zeta in (0.001, 0.02, 0.3):
        a, w = zeta * WN, WN * math.sqrt(1 - zeta**2)
        assert seed_phase_rad(a, w) == pytest.approx(
            math.pi - math.atan(2 * w**3 / (a * (a * a + 3 * w * w)))
        )


def test_later_half_cycles_flip_the_sign_and_carry_the_decay() -> None:
    zeta = 0.02
    a, w = zeta * WN, WN * math.sqrt(1 - zeta**2)
    osc = DampedSinusoid(a, w, 1.0, a / w, 0.0)  # the seed's free response from x0 = 1 at t = 0
    starts = cosine_start_times(osc, 0.0, 3)
    assert starts[0] == pytest.approx(seed_phase_rad(a, w) / w, rel=1e-12)
    assert np.diff(starts) == pytest.approx(np.full(2, math.pi / w), rel=1e-12)
    amps = [design_cosine(osc, 1.0, s - 1e-9, 2).cosine_amplitude for s in starts]
    decay = math.exp(-a * math.pi / w)
    assert amps[1] == pytest.approx(-amps[0] * decay, rel=1e-9)
    assert amps[2] == pytest.approx(amps[0] * decay**2, rel=1e-9)


CLOSED_FORM_TOL = 1e-10  # relative to the largest entry


def test_general_gripper_motion_response_matches_integration() -> None:
    """The state after any gripper acceleration: -gamma G c, G from forced_state_matrix."""
    a, w = 0.05 * WN, WN * math.sqrt(1 - 0.05**2)
    duration = 0.37
    basis = [lambda s: np.sin(3.0 * s), lambda s: s**2]
    coef = np.array([0.7, -1.3])
    g = forced_state_matrix(a, w, duration, basis)
    s0 = np.array([0.01, -0.2])
    predicted = transition_matrix(a, w, duration) @ s0 - g @ coef
    end = _simulate(a, w, lambda t: coef[0] * math.sin(3 * t) + coef[1] * t * t, 0.0, duration, s0)
    assert predicted == pytest.approx(end, abs=1e-11)


@pytest.mark.parametrize(
    ("zeta", "harmonic_at_resonance"), [(0.0, False), (0.02, False), (0.3, False), (0.0, True)]
)
def test_harmonic_state_matrix_is_the_quadrature_in_closed_form(
    zeta: float, harmonic_at_resonance: bool
) -> None:
    """The smooth profile's closed form equals the Gauss-Legendre integral, resonance included."""
    terms = 8
    a, w = zeta * WN, WN * math.sqrt(1 - zeta**2)
    duration = 2.0 * math.pi * 3 / w if harmonic_at_resonance else 0.41  # nu_3 = w exactly
    quad = forced_state_matrix(a, w, duration, smooth_basis(duration, terms))
    closed = harmonic_state_matrix(a, w, duration, terms)
    assert closed == pytest.approx(quad, abs=CLOSED_FORM_TOL * float(np.max(np.abs(quad))))
