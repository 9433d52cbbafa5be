"""Seed Section 3: the three-extrema estimator and the least-squares fit."""

from __future__ import annotations

import math

import numpy as np
import pytest
from signals import Truth, signal_at, window

from vplus_bridge.core.blocks import reduce, uniform_step
from vplus_bridge.core.errors import DampingError
from vplus_bridge.core.extrema import ExtremumDetector, estimate_extrema
from vplus_bridge.core.fit import MIN_FIT_PERIODS, estimate_fit

FREQ_TOL = 0.005  # relative, issue bound
AMP_TOL = 0.02  # relative
ZETA_TOL = 0.002  # absolute
SEED_EXACT = 1e-6  # relative, extrema estimator on clean signals
SEEDS = range(10)


@pytest.mark.parametrize("seed", SEEDS)
def test_fit_meets_the_spec_on_one_noisy_period_with_a_second_mode(seed: int) -> None:
    truth = Truth()
    t, y = window(truth, 1.0, 0.01, seed)
    est = estimate_fit(t, y)
    osc = est.oscillation
    assert est.frequency_hz == pytest.approx(truth.frequency_hz, rel=FREQ_TOL)
    assert osc.amplitude == pytest.approx(truth.amplitude, rel=AMP_TOL)
    assert osc.damping_ratio == pytest.approx(truth.damping_ratio, abs=ZETA_TOL)
    assert osc.reference_time_s == pytest.approx(t[-1])
    assert osc.phase_rad == pytest.approx(truth.phase_rad, abs=0.02)
    assert est.offset == pytest.approx(truth.offset, abs=0.02)
    # The reported uncertainty is of the right size: the error is within 5 sigma.
    assert abs(est.frequency_hz - truth.frequency_hz) < 5 * est.std["frequency_hz"] + 1e-9
    assert est.second_mode is not None
    assert est.second_mode.omega_rad_s == pytest.approx(truth.second_ratio * truth.omega, rel=0.01)


def test_extrema_reproduce_the_seed_exactly_on_a_clean_signal() -> None:
    # The seed's free response from x0 at rest, an extremum at t = 0 (before the window).
    f, zeta, x0, offset, k = 1.7, 0.004, 0.8, -0.25, 3.0
    w = 2 * math.pi * f
    a = zeta * w / math.sqrt(1 - zeta**2)
    t = np.arange(0.1, 2.5, 0.001)
    force = k * x0 * np.exp(-a * t) * (np.cos(w * t) + a / w * np.sin(w * t)) + offset
    est = estimate_extrema(t, force)
    T = 2 * math.pi / w
    t1, t2, t3 = est.extrema_times_s
    assert (t1, t2, t3) == pytest.approx((T / 2, T, 1.5 * T), abs=1e-6)
    osc = est.oscillation
    assert osc.omega_rad_s == pytest.approx(w, rel=SEED_EXACT)
    assert osc.alpha_per_s == pytest.approx(a, rel=SEED_EXACT)
    assert est.offset == pytest.approx(offset, rel=SEED_EXACT)
    # x0 at the third extremum (a minimum, at w t3 = 3 pi): F(T) - F_offset = -k x0 exp(-a t3)
    assert osc.a == pytest.approx(-k * x0 * math.exp(-a * t3), rel=SEED_EXACT)
    assert osc.reference_time_s == pytest.approx(t3, abs=1e-6)


def test_detector_does_not_fire_on_noise_ripples() -> None:
    rng = np.random.default_rng(3)
    t = np.arange(0, 3.0, 0.001)
    y = np.cos(2 * math.pi * 1.5 * t) + rng.normal(0, 0.02, t.size)
    det = ExtremumDetector(hysteresis=0.25 * np.ptp(y))
    det.feed(y[:1000])
    det.feed(y[1000:])  # incremental feeding gives the same extrema
    # true extrema at k / 3 s, k = 1..8 (t = 0 is the window's edge, never reported)
    times = t[[e.index for e in det.extrema]]
    assert len(times) == 8
    assert times == pytest.approx(np.arange(1, 9) / 3.0, abs=0.03)
    assert [e.is_max for e in det.extrema] == [k % 2 == 0 for k in range(1, 9)]


@pytest.mark.parametrize("estimator", [estimate_fit, estimate_extrema])
def test_refusals(estimator) -> None:
    t, y = window(Truth(), 2.0, 0.005, 0)
    bad = y.copy()
    bad[10] = np.nan
    with pytest.raises(DampingError, match="non-finite"):
        estimator(t, bad)
    t2 = t.copy()
    t2[20] = t2[19]
    with pytest.raises(DampingError, match="increase strictly"):
        estimator(t2, y)
    with pytest.raises(DampingError, match="too few samples"):
        estimator(t[:5], y[:5])
    clipped = np.minimum(y, np.percentile(y, 90))
    with pytest.raises(DampingError, match="clipped"):
        estimator(t, clipped)
    noise = np.random.default_rng(1).normal(0, 1, t.size)
    with pytest.raises(DampingError):
        estimator(t, noise)


def test_fit_says_how_long_it_needs() -> None:
    t, y = window(Truth(), 0.4, 0.001, 0)
    with pytest.raises(DampingError, match=r"needs at least 0\.75 periods") as err:
        estimate_fit(t, y)
    assert err.value.field == "wrench.samples"
    assert MIN_FIT_PERIODS == 0.75


def test_extrema_needs_three_extrema() -> None:
    t, y = window(Truth(second_fraction=0.0), 0.9, 0.001, 0)
    with pytest.raises(DampingError, match="three confirmed extrema"):
        estimate_extrema(t, y)


def _sweep(estimator, noise: float, seeds: range) -> tuple[float, int]:
    """(95th percentile relative frequency error of the answers, number of refusals)."""
    errs, refused = [], 0
    for seed in seeds:
        t, y = window(Truth(second_fraction=0.0), 2.0, noise, seed)
        try:
            errs.append(abs(estimator(t, y).frequency_hz / Truth().frequency_hz - 1))
        except DampingError:
            refused += 1
    return (float(np.percentile(errs, 95)) if errs else math.inf), refused


def test_noise_sweep_fit_outlasts_extrema() -> None:
    """Smoke version of benchmarks/noise_sweep.py: where each estimator breaks down (> 1 %)."""
    seeds = range(6)
    fit_low, ext_low = _sweep(estimate_fit, 0.003, seeds), _sweep(estimate_extrema, 0.003, seeds)
    assert fit_low == (pytest.approx(0, abs=1e-3), 0) and ext_low[0] < 5e-3 and ext_low[1] == 0
    fit_mid, ext_mid = _sweep(estimate_fit, 0.03, seeds), _sweep(estimate_extrema, 0.03, seeds)
    assert fit_mid[0] < FREQ_TOL and fit_mid[1] == 0  # the fit at 3 % noise is within its spec
    assert fit_mid[0] < ext_mid[0]
    fit_hi, ext_hi = _sweep(estimate_fit, 0.3, seeds), _sweep(estimate_extrema, 0.3, seeds)
    assert fit_hi[0] < 0.01 and fit_hi[1] == 0  # the fit still answers at 30 %
    assert ext_hi[0] > 0.01 or ext_hi[1] > 0  # the extrema method has broken down (or refuses)


BLOCK_EXACT = 1e-12  # relative to the amplitude: the block-mean identity is exact
REDUCTION_PRECISION = 1.25  # RMS error with block means over RMS error on every sample


def test_block_means_of_damped_sinusoids_are_damped_sinusoids() -> None:
    """Block means keep each mode's s; the phasor picks up G(s); the offset passes."""
    dt, n, size = 0.001, 2003, 13
    tau = -dt * np.arange(n)[::-1]
    modes = [(complex(-0.4, 11.0), complex(0.8, -0.3)), (complex(-2.0, 69.0), complex(0.1, 0.05))]
    y = 0.25 + sum(np.real(c * np.exp(s * tau)) for s, c in modes)
    blocks = reduce(tau, y, size, dt)
    assert blocks.y.size == n // size and blocks.tau_s[-1] == tau[-1]
    predicted = 0.25 + sum(np.real(c * blocks.gain(s) * np.exp(s * blocks.tau_s)) for s, c in modes)
    assert blocks.y == pytest.approx(predicted, abs=BLOCK_EXACT)


def _jittered(truth: Truth, periods: float, jitter_steps: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A 1 kHz window whose time stamps wander by up to ``jitter_steps`` of a step, 1 % noise."""
    t, _ = window(truth, periods, 0.0, seed)
    t = t + np.random.default_rng(100 + seed).uniform(-1e-3, 1e-3, t.size) * jitter_steps
    return t, signal_at(truth, t - t[-1], 0.01, seed)


def test_irregular_timestamps_skip_the_reduction_and_meet_the_spec() -> None:
    truth = Truth()
    t, y = _jittered(truth, 1.0, 0.3, 3)
    assert uniform_step(t - t[-1]) is None
    est = estimate_fit(t, y)
    assert est.quality["block_size"] == 1
    assert est.frequency_hz == pytest.approx(truth.frequency_hz, rel=FREQ_TOL)
    assert est.oscillation.amplitude == pytest.approx(truth.amplitude, rel=AMP_TOL)
    assert est.oscillation.damping_ratio == pytest.approx(truth.damping_ratio, abs=ZETA_TOL)
    assert est.second_mode is not None
    assert est.second_mode.omega_rad_s == pytest.approx(truth.second_ratio * truth.omega, rel=0.01)


def test_block_means_lose_almost_no_precision() -> None:
    """Two periods, 1 % noise: the reduced fit's errors against the fit on every sample.

    A jitter of 0.2 % of a step (above the 0.1 % uniformity tolerance) turns the reduction off
    without changing the signal.
    """
    truth = Truth()
    errs: dict[bool, list[tuple[float, float]]] = {True: [], False: []}
    for seed in range(12):
        for reduced, jitter in ((True, 0.0), (False, 0.002)):
            t, y = _jittered(truth, 2.0, jitter, seed)
            est = estimate_fit(t, y)
            assert (est.quality["block_size"] > 1) is reduced
            errs[reduced].append(
                (est.frequency_hz / truth.frequency_hz - 1, est.oscillation.amplitude / truth.amplitude - 1)
            )
    rms = {k: np.sqrt(np.mean(np.square(v), axis=0)) for k, v in errs.items()}
    assert np.all(rms[True] <= REDUCTION_PRECISION * rms[False])


@pytest.mark.parametrize(("seconds", "jitter_steps"), [(20.0, 0.0), (60.0, 0.0), (10.0, 0.3)])
def test_long_windows_find_the_oscillation(seconds: float, jitter_steps: float) -> None:
    """Tens of periods: the start comes from the periodogram (a log grid's step is wider than
    the basin), and the grid never samples so sparsely that the oscillation aliases."""
    truth = Truth(second_fraction=0.0)
    t, y = _jittered(truth, seconds * truth.frequency_hz, jitter_steps, 5)
    est = estimate_fit(t, y)
    assert est.frequency_hz == pytest.approx(truth.frequency_hz, rel=FREQ_TOL / 10)
    assert est.oscillation.amplitude == pytest.approx(truth.amplitude, rel=AMP_TOL)
    assert est.oscillation.damping_ratio == pytest.approx(truth.damping_ratio, abs=ZETA_TOL)
