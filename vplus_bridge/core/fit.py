"""Least-squares damped-sinusoid estimator over the whole window (the default).

Model, with ``tau = t - t_ref`` and ``t_ref`` the last sample time:

    y = offset + exp(-alpha tau) (a cos(omega tau) + b sin(omega tau))
        [+ exp(-alpha2 tau) (a2 cos(omega2 tau) + b2 sin(omega2 tau))]

A uniformly sampled window is first reduced to block means (:mod:`vplus_bridge.core.blocks`:
exact for this model, nearly lossless in precision, ten times fewer points). Start values come
from a variable-projection grid search (the linear parameters are solved exactly for each trial
frequency); the model is then refined by Levenberg-Marquardt with the analytic Jacobian
(both compiled: :mod:`vplus_bridge.core.fit_kernels`). A second, faster component (the strip's
second bending mode) is added when the residual's periodogram shows one. The residual, R^2 and
SNR are reported on every original sample.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vplus_bridge.core.blocks import Blocks, block_size, dominant_frequency_hz, reduce, uniform_step
from vplus_bridge.core.errors import DampingError
from vplus_bridge.core.estimate import SecondMode, SignalEstimate
from vplus_bridge.core.fit_kernels import levenberg_marquardt, projection_grid, residual_sums
from vplus_bridge.core.signal_checks import (
    as_series,
    check_no_slower_component,
    check_not_clipped,
    noise_sigma,
)
from vplus_bridge.core.sinusoid import DampedSinusoid

FloatArray = NDArray[np.float64]

#: The fit needs this many periods of the oscillation in the window.
MIN_FIT_PERIODS = 0.75
#: ... and this many samples per period.
MIN_SAMPLES_PER_PERIOD = 8.0
#: Oscillation envelope over residual RMS below which there is "no oscillation".
MIN_SNR = 3.0
#: A damping ratio below this means a growing oscillation, not a free decay.
MIN_DAMPING_RATIO = -0.02
#: The grid search works on at most this many samples (it only has to find the basin).
GRID_SAMPLES = 80
#: The second component is looked for between 2.5 and this many times the first frequency
#: (a uniform cantilever has 6.27; a held part or taper moves it, not past this).
SECOND_MODE_MAX_RATIO = 12.0
#: A second component must stand this many noise sigmas above the residual to be fitted.
SECOND_MODE_SIGMAS = 6.0
#: The second component is looked for below this fraction of the blocks' Nyquist frequency.
SECOND_MODE_NYQUIST_FRACTION = 0.8
#: Zero padding of the second-mode periodogram: a quarter cycle over the window per bin.
PERIODOGRAM_PADDING = 4
#: Relative convergence tolerance of the Levenberg-Marquardt iterations.
REL_TOL = 1e-6
GRID_POINTS_PER_DECADE = 20
#: The log grid's step (12 %) is within the least-squares basin up to about this many periods.
LOG_GRID_MAX_PERIODS = 4.0


def _grid_search(
    tau: FloatArray,
    y: FloatArray,
    omega_lo: float,
    omega_hi: float,
    with_offset: bool,
    uniform: bool,
    fine: bool = False,
) -> tuple[float, float, FloatArray]:
    """Best undamped frequency on a log grid: ``(omega, rss, linear coefficients)``.

    Variable projection: for each trial frequency the linear coefficients (offset, cos, sin)
    are solved exactly (compiled: :func:`vplus_bridge.core.fit_kernels.projection_grid`).
    ``fine``: steps of a quarter cycle over the window at the top frequency (a fast mode
    completes many cycles: a coarse grid would dephase it and miss it). The grid works on every
    ``step``-th sample, at most ``GRID_SAMPLES`` of them, but never so few that the top
    frequency has fewer than ``MIN_SAMPLES_PER_PERIOD`` per period (it would alias).
    ``uniform``: the times are evenly spaced (the caller checked), so the grid may step rotations.
    """
    dt = float(tau[-1] - tau[0]) / max(tau.size - 1, 1)
    by_count = -(-tau.size // GRID_SAMPLES)  # ceil
    by_rate = math.floor(2.0 * math.pi / (MIN_SAMPLES_PER_PERIOD * omega_hi * dt)) if dt > 0 else 1
    step = max(1, min(by_count, by_rate))
    tg, yg = tau[::step], y[::step]
    if fine:
        span = float(tau[-1] - tau[0]) or 1.0
        ratio = 1.0 + math.pi / (2.0 * span * omega_hi)
        points = int(np.clip(math.log(omega_hi / omega_lo) / math.log(ratio), 8, 400))
    else:
        points = int(
            np.clip(GRID_POINTS_PER_DECADE * math.log10(omega_hi / omega_lo), 8, 4 * GRID_POINTS_PER_DECADE)
        )
    omegas = np.exp(np.linspace(math.log(omega_lo), math.log(omega_hi), points))
    tg, yg = np.ascontiguousarray(tg, dtype=float), np.ascontiguousarray(yg, dtype=float)
    rss, ca, cb, c_mean, s_mean = projection_grid(tg, yg, omegas, bool(with_offset), bool(uniform))
    best = int(np.argmin(rss))
    om = float(omegas[best])
    if 0 < best < points - 1:
        r0, r1, r2 = rss[best - 1 : best + 2]
        den = r0 - 2 * r1 + r2
        if den > 0:
            shift = float(np.clip(0.5 * (r0 - r2) / den, -0.5, 0.5))
            om = float(omegas[best] * (omegas[1] / omegas[0]) ** shift)
    lin = np.array([ca[best], cb[best]])
    if with_offset:
        y_mean = float(yg.mean())
        lin = np.array([y_mean - ca[best] * c_mean[best] - cb[best] * s_mean[best], ca[best], cb[best]])
    return om, float(rss[best]), lin


def _refine(
    p0: FloatArray, tau: FloatArray, y: FloatArray, modes: int, max_iter: int = 50, rel_tol: float = REL_TOL
) -> tuple[FloatArray, FloatArray, int, FloatArray]:
    """Levenberg-Marquardt from ``p0`` (:mod:`vplus_bridge.core.fit_kernels`).

    Returns the parameters, the residual ``y - model``, the evaluations and ``J^T J``.
    """
    # one layout and dtype for every call: numba compiles a new specialisation for any other
    p, r, nfev, jtj = levenberg_marquardt(
        np.ascontiguousarray(p0, dtype=float),
        np.ascontiguousarray(tau, dtype=float),
        np.ascontiguousarray(y, dtype=float),
        int(modes),
        int(max_iter),
        float(rel_tol),
    )
    return p, r, int(nfev), jtj


def _periodogram_peak(
    tau: FloatArray, x: FloatArray, omega_lo: float, omega_hi: float
) -> tuple[float, float, FloatArray] | None:
    """Strongest sinusoid of a uniformly sampled ``x`` in a band: ``(omega, rss, [a, b])``.

    The zero-padded periodogram steps a quarter cycle over the window (a coarser step could
    dephase a fast mode and miss it); the peak is refined by a parabola and its linear
    coefficients solved exactly. None when the band holds no bin.
    """
    dt = float(tau[1] - tau[0])
    size = PERIODOGRAM_PADDING * x.size
    spec = np.fft.rfft(x, size)
    power = spec.real**2 + spec.imag**2
    bin_w = 2.0 * math.pi / (size * dt)
    lo, hi = math.ceil(omega_lo / bin_w), min(math.floor(omega_hi / bin_w), power.size - 2)
    if hi < lo:
        return None
    k = lo + int(np.argmax(power[lo : hi + 1]))
    r0, r1, r2 = power[k - 1 : k + 2]
    den = r0 - 2.0 * r1 + r2
    shift = float(np.clip(0.5 * (r0 - r2) / den, -0.5, 0.5)) if den < 0 else 0.0
    omega = (k + shift) * bin_w
    c, s = np.cos(omega * tau), np.sin(omega * tau)
    gram = np.array([[c @ c, c @ s], [c @ s, s @ s]])
    rhs = np.array([c @ x, s @ x])
    coef = np.linalg.solve(gram + 1e-12 * np.eye(2), rhs)
    return omega, float(x @ x - coef @ rhs), coef


def _second_mode_start(
    blocks: Blocks, resid: FloatArray, omega_lo: float, omega_hi: float, uniform: bool
) -> tuple[float, float, FloatArray] | None:
    """Start values ``(omega, rss after, [a, b])`` of a second mode in the residual."""
    if uniform:
        return _periodogram_peak(blocks.tau_s, resid, omega_lo, omega_hi)
    return _grid_search(blocks.tau_s, resid, omega_lo, omega_hi, False, False, fine=True)


def _start(
    tau: FloatArray, y: FloatArray, omega_lo: float, omega_hi: float, uniform: bool, periods: float
) -> tuple[float, FloatArray]:
    """Start frequency (rad/s) and linear coefficients ``[offset, a, b]`` for the one-mode fit.

    Two candidates, the better kept: the coarse log grid (robust for windows of about one
    period, where a periodogram is biased by the offset) and a fine grid two bins either side
    of the zero-padded periodogram's peak (a log grid's step is wider than the least-squares
    basin once the window holds many periods). The periodogram is consulted when the window
    holds more than ``LOG_GRID_MAX_PERIODS`` of its dominant oscillation (``periods``; inf when
    unknown). Irregular samples are interpolated onto a uniform grid for the periodogram only.
    The candidates are scored on every sample.
    """
    coarse, _, lin = _grid_search(tau, y, omega_lo, omega_hi, True, uniform)
    if periods <= LOG_GRID_MAX_PERIODS:
        return coarse, lin
    candidates = [coarse]
    if uniform:
        xt, xy = tau, y
    else:
        xt = np.linspace(float(tau[0]), float(tau[-1]), tau.size)
        xy = np.interp(xt, tau, y)
    peak = _periodogram_peak(xt, xy - float(xy.mean()), omega_lo, omega_hi)
    if peak is not None:
        bin_w = 2.0 * math.pi / (float(tau[-1] - tau[0]) or 1.0)
        lo, hi = max(omega_lo, peak[0] - 2.0 * bin_w), min(omega_hi, peak[0] + 2.0 * bin_w)
        if hi > lo * 1.0001:
            candidates.append(_grid_search(tau, y, lo, hi, True, uniform, fine=True)[0])
    omegas = np.asarray(candidates, dtype=float)
    rss, a, b, c_mean, s_mean = projection_grid(
        np.ascontiguousarray(tau, dtype=float), np.ascontiguousarray(y, dtype=float), omegas, True, uniform
    )
    best = int(np.argmin(rss))
    offset = float(y.mean()) - a[best] * c_mean[best] - b[best] * s_mean[best]
    return float(omegas[best]), np.array([offset, a[best], b[best]])


def _unblock(p: FloatArray, cov: FloatArray, blocks: Blocks, modes: int) -> tuple[FloatArray, FloatArray]:
    """Parameters and covariance of the block-mean fit, referred back to the samples.

    Each mode's phasor ``c = a - i b`` is divided by the block gain ``G(s)``; the covariance of
    ``(a, b)`` follows through the same (real 2x2) linear map.
    """
    if blocks.size == 1:
        return p, cov
    p = p.copy()
    jac = np.eye(p.size)
    for m in range(modes):
        k = 1 + 4 * m
        a, b, alpha, omega = p[k : k + 4]
        h = 1.0 / blocks.gain(complex(-alpha, omega))
        c = h * complex(a, -b)
        p[k], p[k + 1] = c.real, -c.imag
        jac[k : k + 2, k : k + 2] = [[h.real, h.imag], [-h.imag, h.real]]
    return p, jac @ cov @ jac.T


def estimate_fit(t_s: ArrayLike, y_in: ArrayLike, field: str = "wrench") -> SignalEstimate:
    """Fit a damped sinusoid (plus an optional second mode) to the whole window."""
    t, y = as_series(t_s, y_in, field)
    # Trial steps of the fit may overflow; they are rejected on their non-finite cost.
    with np.errstate(over="ignore", invalid="ignore"):
        return _estimate(t, y, field)


def _estimate(t: FloatArray, y: FloatArray, field: str) -> SignalEstimate:
    check_not_clipped(y, f"{field}.samples")
    t_ref = float(t[-1])
    tau = t - t_ref
    duration = float(t[-1] - t[0])
    dt = duration / (t.size - 1)
    omega_lo = 2.0 * math.pi * 0.6 / duration
    omega_hi = 2.0 * math.pi / (MIN_SAMPLES_PER_PERIOD * dt)
    if omega_hi <= omega_lo:
        raise DampingError(
            f"{field}.samples", "window too short for its sample rate: no frequency can be resolved"
        )
    step = uniform_step(tau)
    if step is None:  # irregular sampling: every sample, no reduction
        blocks = Blocks(tau, y, 1, dt)
        dominant_periods = math.inf  # unknown: look at the periodogram too
    else:
        f_dom = dominant_frequency_hz(y, step)
        blocks = reduce(tau, y, block_size(y.size, step, f_dom), step)
        dominant_periods = f_dom * duration
    tau_b, y_b = blocks.tau_s, blocks.y
    dt_b = dt * blocks.size
    omega_hi_b = min(omega_hi, 2.0 * math.pi / (MIN_SAMPLES_PER_PERIOD * dt_b))
    omega0, lin = _start(
        tau_b, y_b, omega_lo, max(omega_hi_b, 1.5 * omega_lo), step is not None, dominant_periods
    )
    # A fully converged one-mode fit: a rougher start for the two-mode fit loses short,
    # strongly damped windows to a wrong minimum.
    p1 = np.array([lin[0], lin[1], lin[2], 0.0, omega0])
    p, resid_b, nfev, jtj = _refine(p1, tau_b, y_b, 1)
    modes = 1

    # A second, faster mode where the residual holds one.
    rss1 = float(resid_b @ resid_b)
    om2_lo = 2.5 * abs(p[4])
    om2_hi = min(SECOND_MODE_MAX_RATIO * abs(p[4]), SECOND_MODE_NYQUIST_FRACTION * math.pi / dt_b)
    found = (
        _second_mode_start(blocks, resid_b, om2_lo, om2_hi, step is not None)
        if om2_hi > om2_lo * 1.05
        else None
    )
    if found is not None:
        om2, rss_after, lin2 = found
        amp2 = float(np.hypot(lin2[0], lin2[1]))
        # significant against the residual noise (6 sigma of a sinusoid's amplitude estimate)
        # and not negligible against the first mode
        noise_amp = math.sqrt(rss1 / tau_b.size) * math.sqrt(2.0 / tau_b.size)
        if (
            amp2 > SECOND_MODE_SIGMAS * noise_amp
            and amp2 > 0.02 * float(np.hypot(p[1], p[2]))
            and rss_after < rss1
        ):
            p0b = np.concatenate([p, [lin2[0], lin2[1], 0.0, om2]])
            pb, residb, nfevb, jtjb = _refine(p0b, tau_b, y_b, 2)
            nfev += nfevb
            if float(residb @ residb) < rss1 and abs(pb[8]) > 1.5 * abs(pb[4]):
                p, resid_b, jtj, modes = pb, residb, jtjb, 2

    n, k = t.size, p.size
    s2_b = float(resid_b @ resid_b) / max(tau_b.size - k, 1)
    cov_b: FloatArray
    try:
        cov_b = np.asarray(s2_b * np.linalg.inv(jtj), dtype=float)
    except np.linalg.LinAlgError:
        cov_b = np.full((k, k), np.inf)
    p, cov = _unblock(p, cov_b, blocks, modes)
    rss, tss = residual_sums(
        np.ascontiguousarray(p, dtype=float),
        np.ascontiguousarray(tau, dtype=float),
        np.ascontiguousarray(y, dtype=float),
        int(modes),
        step is not None,
    )

    offset, a, b, alpha, omega = (float(x) for x in p[:5])
    if omega < 0:  # same signal, canonical sign
        omega, b = -omega, -b
    rms = math.sqrt(rss / max(n - k, 1))
    amplitude = math.hypot(a, b)
    periods = duration * omega / (2.0 * math.pi)
    if periods < MIN_FIT_PERIODS:
        need = MIN_FIT_PERIODS * 2.0 * math.pi / omega
        raise DampingError(
            f"{field}.samples",
            f"window too short: the fit needs at least {MIN_FIT_PERIODS} periods "
            f"({need:.3f} s at the apparent {omega / 2 / math.pi:.3g} Hz); got {duration:.3f} s",
        )
    mid_env = amplitude * math.exp(alpha * 0.5 * duration)
    snr = mid_env / rms if rms > 0 else math.inf
    if snr < MIN_SNR:
        raise DampingError(
            f"{field}.samples",
            f"no oscillation above the noise: envelope {mid_env:.3g} against residual RMS "
            f"{rms:.3g} (SNR {snr:.2f} < {MIN_SNR})",
        )
    # a slow trend survives block averaging unchanged: look for it in the blocks' residual
    check_no_slower_component(tau_b, resid_b, amplitude, omega / (2 * math.pi), f"{field}.samples")
    zeta = alpha / math.hypot(alpha, omega)
    if zeta < MIN_DAMPING_RATIO:
        raise DampingError(
            f"{field}.samples",
            f"the oscillation grows (damping ratio {zeta:.4f}): not a free decay after a motion",
        )

    var = np.diag(cov).tolist()
    # Amplitude and damping ratio by first-order propagation (gradients in (a, b), (alpha, omega)).
    ga, gb = (a / amplitude, b / amplitude) if amplitude > 0 else (0.0, 0.0)
    wn = math.hypot(alpha, omega)
    gal, gom = omega**2 / wn**3, -alpha * omega / wn**3
    c = cov.tolist()
    amp_var = ga * ga * c[1][1] + 2.0 * ga * gb * c[1][2] + gb * gb * c[2][2]
    zeta_var = gal * gal * c[3][3] + 2.0 * gal * gom * c[3][4] + gom * gom * c[4][4]
    std = {
        "offset": math.sqrt(var[0]),
        "alpha_per_s": math.sqrt(var[3]),
        "omega_rad_s": math.sqrt(var[4]),
        "frequency_hz": math.sqrt(var[4]) / (2 * math.pi),
        "amplitude": math.sqrt(max(amp_var, 0.0)),
        "damping_ratio": math.sqrt(max(zeta_var, 0.0)),
    }
    second: SecondMode | None = None
    if modes == 2:
        a2, b2, alpha2, omega2 = (float(x) for x in p[5:9])
        if omega2 < 0:
            omega2, b2 = -omega2, -b2
        amp2 = math.hypot(a2, b2)
        rel = math.sqrt(var[5] + var[6]) / amp2 if amp2 > 0 else math.inf
        second = SecondMode(DampedSinusoid(alpha2, omega2, a2, b2, t_ref), rel)
    quality: dict[str, float | int | bool | str] = {
        "residual_rms": rms,
        "noise_sigma": noise_sigma(y),
        "r_squared": 1.0 - rss / tss if tss > 0 else 0.0,
        "snr": snr,
        "samples": int(n),
        "block_size": blocks.size,
        "window_s": duration,
        "window_periods": periods,
        "modes_fitted": modes,
        "function_evaluations": nfev,
    }
    osc = DampedSinusoid(alpha, omega, a, b, t_ref)
    return SignalEstimate("fit", offset, osc, std, quality, second)
