"""Acceptance (smoke): the damping core against the full emulator, JR3 filter 4, noise on.

The full sweep (3 strips x 4 cases x 2-10 % x 10 seeds) is benchmarks/quality.py.
"""

from __future__ import annotations

import pytest

from emulator.physics.workpieces import LIBRARY, Strip
from vplus_bridge.core.models import build_model
from vplus_bridge.demo.emulated import run_emulated

SMOOTH_MODE1 = 0.001  # of L: the first mode
SMOOTH_TOTAL = 0.001  # of L: the whole tip (the second mode taken from filter 0 and cancelled)
COSINE_RESIDUAL = 0.003  # of L: the whole tip
MISMATCH_TOL = 0.25
TRAJECTORY_RMS_M = 2e-4  # executed clamp trajectory against the plan (0.2 mm)


@pytest.mark.parametrize("strip", LIBRARY.values(), ids=lambda s: s.name)
def test_cantilever_profiles(strip: Strip) -> None:
    smooth = run_emulated(strip, 0.10, "cantilever", "smooth", seed=1)
    assert smooth.start_amplitude > 0.085
    assert smooth.mode1_residual <= SMOOTH_MODE1, smooth.mode1_residual
    assert smooth.residual <= SMOOTH_TOTAL, smooth.residual
    assert smooth.trajectory_rms_m <= TRAJECTORY_RMS_M
    cosine = run_emulated(strip, 0.10, "cantilever", "cosine", seed=1)
    assert cosine.residual <= COSINE_RESIDUAL, cosine.residual
    assert cosine.trajectory_rms_m <= TRAJECTORY_RMS_M
    assert 1.8 <= smooth.skill_s <= 2.8  # the seed: 2.3-2.7 s


@pytest.mark.parametrize("strip", LIBRARY.values(), ids=lambda s: s.name)
def test_seed_models_leave_their_mismatch(strip: Strip) -> None:
    for model, kind in (("translational", "translation"), ("rotational", "rotation")):
        r = run_emulated(strip, 0.10, model, "cosine", seed=2)
        exact = build_model("cantilever", strip.length_m, strip.mass_kg, strip.grip_m)
        one = build_model(model, strip.length_m, strip.mass_kg, strip.grip_m)
        ratio = (exact.s_moment * exact.gamma(kind)) / (one.s_moment * one.gamma(kind))
        predicted = abs(1 - ratio) * r.start_amplitude
        assert r.residual == pytest.approx(predicted, rel=MISMATCH_TOL), (model, r.residual, predicted)
