"""Emulator physics: the FE strip against Euler-Bernoulli theory and conservation laws."""

from __future__ import annotations

import math

import numpy as np
import pytest

from emulator.physics.beam import StripBeam, element_matrices
from emulator.physics.workpieces import LIBRARY, STEEL, Strip

FREQ_TOL = 0.01  # relative, the bound
STATIC_TOL = 0.01
BETA_L = (1.8751, 4.6941, 7.8548)


@pytest.mark.parametrize("strip", LIBRARY.values(), ids=lambda s: s.name)
def test_natural_frequencies(strip: Strip) -> None:
    beam = strip.beam(0.0)
    p = strip.properties()
    for k, bl in enumerate(BETA_L):
        exact = bl**2 * math.sqrt(p.bending_stiffness_nm2 / (p.mass_per_length_kg_m * p.free_length_m**4))
        assert beam.omega_n[k] == pytest.approx(exact, rel=FREQ_TOL)
    assert beam.modes >= 4


@pytest.mark.parametrize("strip", LIBRARY.values(), ids=lambda s: s.name)
def test_static_tip_deflection(strip: Strip) -> None:
    beam = strip.beam(0.0)
    p = strip.properties()
    P = 0.01  # N
    exact = P * p.free_length_m**3 / (3 * p.bending_stiffness_nm2)
    assert beam.static_tip_load_shape()[-2] * P == pytest.approx(exact, rel=STATIC_TOL)
    # the modal model's static response (sum of phi_tip^2 / w^2) with its modes only
    modal = float(np.sum(beam.tip_shape**2 / beam.omega_n**2)) * P
    assert modal == pytest.approx(exact, rel=STATIC_TOL)


def test_seed_decay_time() -> None:
    """From 10 % to 2 % of L in 30 s (the seed's free decay), for every strip."""
    for strip in LIBRARY.values():
        beam = strip.beam()
        zeta, wn = beam.zeta[0], beam.omega_n[0]
        assert math.log(5.0) / (zeta * wn) == pytest.approx(30.0, rel=1e-9)
        assert 0.003 < zeta < 0.008


def test_energy_is_conserved_without_damping() -> None:
    beam = STEEL.beam(0.0)
    beam.reset(0.05)
    e0 = beam.energy_j()
    for _ in range(20000):
        beam.step(1e-3, 0.0, 0.0)
    assert beam.energy_j() == pytest.approx(e0, rel=1e-7)  # exact per mode; rounding of the projection


def _full_mass(strip: Strip, elements: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """Consistent mass of the whole free part, clamp node included, and the node positions."""
    p = strip.properties()
    h = p.free_length_m / elements
    M = np.zeros((2 * elements + 2, 2 * elements + 2))
    me, _ = element_matrices(h, p.mass_per_length_kg_m, p.bending_stiffness_nm2)
    for e in range(elements):
        M[2 * e : 2 * e + 4, 2 * e : 2 * e + 4] += me
    return M, np.linspace(0, p.free_length_m, elements + 1)


M_FULL, X_NODES = _full_mass(STEEL)


def _momentum(beam: StripBeam, vel_u: float, vel_t: float) -> tuple[float, float]:
    """Linear momentum along d and angular momentum about a (clamp) of the whole free part."""
    v = np.zeros(M_FULL.shape[0])
    v[2:] = beam.shapes @ beam.eta_dot
    v[0::2] += vel_u + X_NODES * vel_t  # rigid motion of every node, the clamp node included
    v[1::2] += vel_t
    r_u = np.zeros_like(v)
    r_u[0::2] = 1.0
    r_t = np.zeros_like(v)
    r_t[0::2] = X_NODES
    r_t[1::2] = 1.0
    return float(r_u @ M_FULL @ v), float(r_t @ M_FULL @ v)


def test_reaction_wrench_is_the_change_of_momentum() -> None:
    """With the clamp moving, the load on the clamp is minus the rate of change of momentum."""
    beam = STEEL.beam()
    beam.reset(0.03)
    dt = 2e-5
    w = 2 * math.pi * 3.0
    vel_u = vel_t = 0.0
    t = 0.0
    acc_u = acc_t = 0.0
    for _ in range(2000):
        acc_u, acc_t = 0.8 * math.sin(w * t), 0.5 * math.cos(1.3 * w * t)
        beam.step(dt, acc_u, acc_t)
        vel_u += acc_u * dt
        vel_t += acc_t * dt
        t += dt
    # one more step with the same clamp acceleration: the load at its start and end, averaged,
    # against the momentum change over it (trapezoid, second order in dt)
    p0 = _momentum(beam, vel_u, vel_t)
    f0, m0 = beam.load_on_clamp()
    beam.step(dt, acc_u, acc_t)
    vel_u += acc_u * dt
    vel_t += acc_t * dt
    p1 = _momentum(beam, vel_u, vel_t)
    f1, m1 = beam.load_on_clamp()
    force, moment = 0.5 * (f0 + f1), 0.5 * (m0 + m1)
    dp = ((p1[0] - p0[0]) / dt, (p1[1] - p0[1]) / dt)
    assert force == pytest.approx(-dp[0], rel=1e-4, abs=1e-8)
    assert moment == pytest.approx(-dp[1], rel=1e-4, abs=1e-8)


def test_block_stepping_equals_single_steps() -> None:
    a, b = STEEL.beam(), STEEL.beam()
    a.reset(0.04)
    b.reset(0.04)
    tips, _ = a.step_block(8, 1 / 8000, 0.3, -0.2)
    for k in range(8):
        b.step(1 / 8000, 0.3, -0.2)
        assert b.tip_deflection_m == pytest.approx(tips[k], rel=1e-7)  # rounding only
