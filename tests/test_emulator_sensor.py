"""The JR3 model: gain and delay of every filter stage on sinusoids; counts and saturation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from emulator.sensor.jr3 import (
    COUNTS_FULL_SCALE,
    COUNTS_LIMIT,
    RATE_HZ,
    STAGES,
    JR3Config,
    JR3Sensor,
    stage_taps,
)

CUTOFFS = [500.0, 125.0, 31.25, 7.8125, 1.953125, 0.48828125]
DELAY_TOL_S = 0.002  # against the design value (12 samples per stage + half a hold)
GAIN_TOL = 0.02


def _fit(t: np.ndarray, y: np.ndarray, f: float) -> tuple[float, float]:
    B = np.vstack([np.cos(2 * np.pi * f * t), np.sin(2 * np.pi * f * t), np.ones_like(t)]).T
    c, *_ = np.linalg.lstsq(B, y, rcond=None)
    return float(math.hypot(c[0], c[1])), float(math.atan2(c[1], c[0]))


def _run(stage: int, f: float, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    fs = (1e6,) * 6  # fine counts: quantisation below the tolerance
    sensor = JR3Sensor(JR3Config(full_scale=fs))
    n = int(seconds * RATE_HZ)
    t = np.arange(n) / RATE_HZ
    load = np.zeros((n, 6))
    load[:, 0] = 1000.0 * np.cos(2 * np.pi * f * t)
    out = sensor.process(load).values[stage][:, 0] * 1e6 / COUNTS_FULL_SCALE
    return t, out


def _design_gain(stage: int, f: float) -> float:
    g = 1.0 + 0j
    for k in range(1, stage + 1):
        h = stage_taps(k)
        rate = RATE_HZ / 4 ** (k - 1)
        g *= np.sum(h * np.exp(-2j * np.pi * f / rate * np.arange(h.size)))
    return abs(g)


@pytest.mark.parametrize("stage", range(1, STAGES + 1))
def test_stage_delay_and_gain(stage: int) -> None:
    f = max(0.1 * CUTOFFS[stage - 1], 0.25)  # in the pass band, at most 12 s of samples
    seconds = max(3.0 / f, 0.5) + sum(24 * 4 ** (k - 1) for k in range(1, stage + 1)) / RATE_HZ
    t, y = _run(stage, f, seconds)
    settle = sum(24 * 4 ** (k - 1) for k in range(1, stage + 1)) / RATE_HZ
    sel = t > settle + 0.1 / f
    gain, phase = _fit(t[sel], y[sel], f)
    design_delay = (
        sum(12 * 4 ** (k - 1) for k in range(1, stage + 1)) / RATE_HZ + (4 ** (stage - 1) - 1) / 2 / RATE_HZ
    )
    measured = phase / (2 * np.pi * f)
    period = 1.0 / f
    assert (measured - design_delay + period / 2) % period - period / 2 == pytest.approx(0.0, abs=DELAY_TOL_S)
    assert gain / 1000.0 == pytest.approx(_design_gain(stage, f), rel=GAIN_TOL)
    assert _design_gain(stage, f) > 0.5  # and it is the pass band


def test_stage_four_is_the_seed_delay() -> None:
    delay = sum(12 * 4 ** (k - 1) for k in range(1, 5)) / RATE_HZ
    assert delay == pytest.approx(0.1275)  # the seed reports about 130 ms
    t, y = _run(4, 1.5, 4.0)
    sel = t > 1.0
    _, phase = _fit(t[sel], y[sel], 1.5)
    assert phase / (2 * np.pi * 1.5) == pytest.approx(0.13, abs=0.01)


def test_taps_are_a_unit_gain_linear_phase_lowpass() -> None:
    for k in range(1, STAGES + 1):
        h = stage_taps(k)
        assert h.sum() == pytest.approx(1.0)
        assert h == pytest.approx(h[::-1])  # symmetric: linear phase
        rate = RATE_HZ / 4 ** (k - 1)
        H = abs(np.sum(h * np.exp(-2j * np.pi * CUTOFFS[k - 1] / rate * np.arange(h.size))))
        assert pytest.approx(0.5, abs=0.05) == H  # -6 dB at the cutoff (windowed sinc)


def test_counts_offset_and_saturation() -> None:
    fs = (100.0, 100.0, 200.0, 5.0, 5.0, 5.0)
    sensor = JR3Sensor(JR3Config(full_scale=fs, offset=(1.0, 0, 0, 0, 0, 0)))
    load = np.zeros((16, 6))
    load[:, 0] = 10.0
    load[8:, 3] = 50.0  # 10 x full scale: beyond the converter
    block = sensor.process(load)
    raw = block.values[0]
    assert raw[0, 0] == round(11.0 / 100.0 * COUNTS_FULL_SCALE)
    assert sensor.to_physical(raw[:1])[0, 0] == pytest.approx(11.0, abs=100.0 / COUNTS_FULL_SCALE)
    assert not block.saturated[:8].any() and block.saturated[8:].all()
    assert np.all(raw[8:, 3] == COUNTS_LIMIT)
