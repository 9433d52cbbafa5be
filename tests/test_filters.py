"""Sensor filter compensation: exact for a damped sinusoid at s = -alpha + i omega."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import butter, lfilter

from vplus_bridge.core.errors import DampingError
from vplus_bridge.core.filters import SensorFilter, jr3_cutoff_hz, jr3_stage_rate_hz, jr3_stage_taps
from vplus_bridge.core.fit import estimate_fit

AMP_TOL = 0.003  # relative
# A held filter output read at 1 kHz: its mean delay is known to half a read period (0.5 ms).
PHASE_TOL = 0.008  # rad, 0.67 ms at 1.9 Hz
VALUE_TOL = 0.008  # of the amplitude
F_HZ, ZETA = 1.9, 0.005
W = 2 * math.pi * F_HZ
ALPHA = ZETA * W


def _truth(t: np.ndarray) -> np.ndarray:
    return 0.4 + np.exp(-ALPHA * t) * np.cos(W * t - 0.3)


def _check(t: np.ndarray, y_filtered: np.ndarray, flt: SensorFilter) -> None:
    est = estimate_fit(t, y_filtered)
    osc = est.oscillation.scaled(1.0 / flt.response(est.oscillation.s))
    t_ref = osc.reference_time_s
    truth = complex(math.exp(-ALPHA * t_ref) * math.cos(W * t_ref - 0.3), 0)
    truth_state = np.array([float(_truth(np.array([t_ref]))[0] - 0.4), 0.0])
    assert float(osc.value(t_ref)) == pytest.approx(truth_state[0], abs=VALUE_TOL)
    true_amp = math.exp(-ALPHA * t_ref)
    assert osc.amplitude == pytest.approx(true_amp, rel=AMP_TOL)
    true_phase = (W * t_ref - 0.3) % (2 * math.pi)
    # phase of y = A cos(w tau - theta) at tau = 0 is -theta
    got = (-osc.phase_rad) % (2 * math.pi)
    assert abs((got - true_phase + math.pi) % (2 * math.pi) - math.pi) < PHASE_TOL
    assert est.offset / flt.response(0j).real == pytest.approx(0.4, abs=0.01)
    _ = truth


def test_pure_delay() -> None:
    t = np.arange(3.0, 5.0, 0.001)
    flt = SensorFilter("delay", delay_s=0.128)
    _check(t, _truth(t - 0.128), flt)


def test_general_iir() -> None:
    fs = 1000.0
    b, a = butter(2, 8.0, fs=fs)
    t_all = np.arange(0.0, 5.0, 1 / fs)
    y = lfilter(b, a, _truth(t_all))
    sel = t_all >= 3.0
    _check(t_all[sel], y[sel], SensorFilter("iir", b=tuple(b), a=tuple(a), sample_rate_hz=fs))


def _independent_jr3(t_out: np.ndarray, stage: int) -> np.ndarray:
    """A JR3 cascade written from the documented spec: windowed sinc at each stage's rate."""
    x = _truth(np.arange(0.0, t_out[-1] + 1e-9, 1 / 8000.0))
    times = np.arange(x.size) / 8000.0
    for k in range(1, stage + 1):
        rate = 8000.0 / 4 ** (k - 1)
        if k > 1:
            x, times = x[::4], times[::4]
        n = np.arange(25)
        fc = rate / 16.0
        h = np.sinc(2 * fc / rate * (n - 12)) * (0.54 - 0.46 * np.cos(2 * np.pi * n / 24))
        h /= h.sum()
        x = np.convolve(x, h)[: x.size]
    idx = np.searchsorted(times, t_out + 1e-12, side="right") - 1  # zero-order hold
    return x[idx]


@pytest.mark.parametrize("stage", [1, 2, 3, 4])
def test_jr3_stages(stage: int) -> None:
    t = np.arange(3.0, 5.0, 0.001)
    _check(t, _independent_jr3(t, stage), SensorFilter("jr3", stage=stage))


def test_jr3_design_is_the_documented_one() -> None:
    assert [jr3_cutoff_hz(k) for k in range(1, 7)] == pytest.approx(
        [500, 125, 31.25, 7.8125, 1.953125, 0.48828125]
    )
    n = np.arange(25)
    h = np.sinc(2 / 16 * (n - 12)) * np.hamming(25)
    assert jr3_stage_taps(3) == pytest.approx(tuple(h / h.sum()), abs=1e-12)
    stage4 = SensorFilter("jr3", stage=4)
    # The cascade's group delay at low frequency: 12 samples per stage (127.5 ms) + half an update.
    assert stage4.group_delay_s(2 * math.pi * 0.5) == pytest.approx(
        0.1275 + 0.5 / jr3_stage_rate_hz(4), abs=1e-3
    )


def test_bad_filters_are_refused() -> None:
    with pytest.raises(DampingError, match="unstable"):
        SensorFilter("iir", b=(1.0,), a=(1.0, -1.5), sample_rate_hz=1000.0)
    with pytest.raises(DampingError):
        SensorFilter("jr3", stage=7)
    with pytest.raises(DampingError):
        SensorFilter("delay", delay_s=-1.0)
    with pytest.raises(DampingError):
        SensorFilter("magic")
