"""Wrench geometry, sign conventions, the DLO mappings and the workpiece from a tared sensor."""

from __future__ import annotations

import math

import numpy as np
import pytest

from emulator.physics.beam import StripBeam, StripProperties
from vplus_bridge.core.errors import DampingError
from vplus_bridge.core.geometry import (
    GRAVITY_M_S2,
    Geometry,
    estimate_deflection_axis,
    scalar_signal,
    workpiece_from_static,
)
from vplus_bridge.core.models import CANTILEVER_OMEGA_RATIO, build_model, cantilever_second_mode

PARTICIPATION_TOL = 0.002  # relative, analytic mode against a 24-element FE strip


def _rotation(rx: float, rz: float) -> np.ndarray:
    cx, sx, cz, sz = math.cos(rx), math.sin(rx), math.cos(rz), math.sin(rz)
    return np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]]) @ np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])


def test_static_tip_load_toward_d_gives_a_positive_signal() -> None:
    """A strip pushed toward +d loads the sensor with +F along d and +M about a = b x d."""
    R = _rotation(0.4, -1.1)  # an arbitrary sensor orientation
    b, d = R @ [0, 0, 1.0], R @ [1.0, 0, 0]
    c = R @ [0.0, 0.0, 0.08]
    P, arm = 2.0, 0.5  # N at the tip, m from the clamp
    force = P * d
    tip = c + arm * b
    moment = np.cross(tip, force)  # about the sensor origin
    w = np.tile(np.concatenate([force, moment]), (4, 1))
    for signal, expected in (("moment", P * arm), ("force", P)):
        g = Geometry.build(b, d, c, signal)
        assert scalar_signal(w, g, d) == pytest.approx(np.full(4, expected))


def test_deflection_axis_is_found_from_the_wrench() -> None:
    R = _rotation(-0.7, 2.3)
    b, d = R @ [0, 0, 1.0], R @ [0.6, 0.8, 0]
    c = R @ [0, 0, 0.05]
    t = np.linspace(0, 2, 500)
    s = np.cos(11 * t)
    force = np.outer(s, d) + [0.1, -0.2, 0.3]
    moment = np.cross(c + 0.25 * b, force)
    g = Geometry.build(b, None, c)
    for signal in ("moment", "force"):
        g = Geometry.build(b, None, c, signal)
        found, planarity = estimate_deflection_axis(np.hstack([force, moment]), g)
        assert abs(float(found @ d)) == pytest.approx(1.0, abs=1e-9)
        assert planarity > 0.99


def test_axes_are_checked() -> None:
    with pytest.raises(DampingError, match="unit vector"):
        Geometry.build([0, 0, 2], [1, 0, 0], [0, 0, 0])
    with pytest.raises(DampingError, match="perpendicular"):
        Geometry.build([0, 0, 1], [0, 0.6, 0.8], [0, 0, 0])


def test_seed_mappings() -> None:
    L, m = 0.53, 0.035
    t = build_model("translational", L, m, 0.03)
    assert (t.mass, t.s_force, t.s_moment) == pytest.approx((m, m, m * L / 2))  # F = M / (L/2)
    r = build_model("rotational", L, m, 0.03)
    assert r.mass == pytest.approx(m * L * L / 3)  # m' = m L^2 / 3
    assert r.gamma_theta == pytest.approx(1.0)
    with pytest.raises(DampingError, match="length_m"):
        build_model("cantilever", 20.0, m, 0.03)
    with pytest.raises(DampingError, match="unknown model"):
        build_model("spring", L, m, 0.03)


def test_cantilever_mode_matches_an_fe_strip() -> None:
    """Participations of base translation/rotation of the analytic mode against FE (free part)."""
    L, m, grip = 0.53, 0.035, 0.03
    beam = StripBeam(StripProperties(L - grip, m / L, 0.0375), [0.0] * 6)
    for k, mdl in ((0, build_model("cantilever", L, m, grip)), (1, cantilever_second_mode(L, m, grip))):
        # FE modal quantities scaled to a unit tip deflection
        tip = beam.tip_shape[k]
        assert mdl.mass == pytest.approx(1.0 / tip**2, rel=PARTICIPATION_TOL)
        assert mdl.s_force == pytest.approx(beam.part_u[k] / tip, rel=PARTICIPATION_TOL)
        assert mdl.s_moment == pytest.approx(beam.part_t[k] / tip, rel=PARTICIPATION_TOL)
    assert beam.omega_n[1] / beam.omega_n[0] == pytest.approx(CANTILEVER_OMEGA_RATIO, rel=1e-3)


def test_one_dof_amplitude_ratio_is_the_documented_mismatch() -> None:
    """Reference notes: 1-DOF/exact amplitude ~0.79-0.84 translational, ~0.82-0.89 rotational."""
    for L, m in ((0.53, 0.035), (1.0, 0.080), (0.73, 0.118)):
        c = build_model("cantilever", L, m, 0.03)
        t = build_model("translational", L, m, 0.03)
        r = build_model("rotational", L, m, 0.03)

        def amp(mdl, kind):
            return 1.0 / (mdl.s_moment * mdl.gamma(kind))

        assert 0.78 <= amp(t, "translation") / amp(c, "translation") <= 0.85
        assert 0.81 <= amp(r, "rotation") / amp(c, "rotation") <= 0.90


def test_workpiece_from_the_static_load() -> None:
    L, m, grip = 0.73, 0.118, 0.03
    b, d = np.array([0, 0, 1.0]), np.array([1.0, 0, 0])
    c = np.array([0, 0, 0.07])
    g_dir = np.array([0, -1.0, 0])  # gravity along the strip's width
    force = m * GRAVITY_M_S2 * g_dir
    cog = c + (L / 2 - grip) * b
    sensed = workpiece_from_static(force, np.cross(cog, force), Geometry.build(b, d, c), grip)
    assert sensed.mass_kg == pytest.approx(m, rel=1e-12)
    assert sensed.length_m == pytest.approx(L, rel=1e-12)
    with pytest.raises(DampingError, match="tared"):
        workpiece_from_static(np.zeros(3), np.zeros(3), Geometry.build(b, d, c), grip)
