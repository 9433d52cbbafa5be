"""Acceptance: one adjustment against a multi-mode FE strip (delay 128 ms, noise 0.5 %)."""

from __future__ import annotations

import pytest

from vplus_bridge.core.models import build_model
from vplus_bridge.demo.inprocess import STRIPS, Strip, run

SMOOTH_RESIDUAL = 0.001  # of L, cantilever + smooth
COSINE_RESIDUAL = 0.003  # of L, cantilever + cosine
MISMATCH_TOL = 0.25  # relative, 1-DOF models against the residual their mismatch predicts


@pytest.mark.parametrize("strip", STRIPS, ids=lambda s: s.name)
@pytest.mark.parametrize(("profile", "bound"), [("smooth", SMOOTH_RESIDUAL), ("cosine", COSINE_RESIDUAL)])
def test_cantilever_model_damps_the_strip(strip: Strip, profile: str, bound: float) -> None:
    for seed in (0, 1):
        result = run(strip, 0.10, "cantilever", profile, seed=seed)
        assert result.start_amplitude > 0.085  # the oscillation was really there
        assert result.residual <= bound, (strip.name, profile, seed, result.residual)


def _predicted_residual(strip: Strip, model: str, kind: str, start_amplitude: float) -> float:
    """|1 - r| x amplitude, r the 1-DOF amplitude over the cantilever mode's."""
    exact = build_model("cantilever", strip.length_m, strip.mass_kg, strip.grip_m)
    one_dof = build_model(model, strip.length_m, strip.mass_kg, strip.grip_m)
    ratio = (exact.s_moment * exact.gamma(kind)) / (one_dof.s_moment * one_dof.gamma(kind))
    return abs(1.0 - ratio) * start_amplitude


@pytest.mark.parametrize("strip", STRIPS, ids=lambda s: s.name)
@pytest.mark.parametrize(("model", "kind"), [("translational", "translation"), ("rotational", "rotation")])
def test_seed_models_are_faithful_to_the_seed(strip: Strip, model: str, kind: str) -> None:
    result = run(strip, 0.10, model, "cosine", seed=3)
    predicted = _predicted_residual(strip, model, kind, result.start_amplitude)
    assert 0.01 <= predicted <= 0.025  # the seed's 1.5-2 % of L
    assert result.residual == pytest.approx(predicted, rel=MISMATCH_TOL)
