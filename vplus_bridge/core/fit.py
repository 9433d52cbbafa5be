"""Least-squares damped-sinusoid estimator over the whole window (the default).

Model, with ``tau = t - t_ref`` and ``t_ref`` the last sample time:

    y = offset + exp(-alpha tau) (a cos(omega tau) + b sin(omega tau))
        [+ exp(-alpha2 tau) (a2 cos(omega2 tau) + b2 sin(omega2 tau))]

Start values come from a variable-projection grid search (the linear parameters are solved
exactly for each trial frequency); the full model is then refined by Levenberg-Marquardt
(``scipy.optimize.least_squares``) with an analytic Jacobian. A second, faster component (the
strip's second bending mode) is added when the residual shows one.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vplus_bridge.core.errors import DampingError
from vplus_bridge.core.estimate import SecondMode, SignalEstimate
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
#: The grid search works on at most this many samples.
GRID_SAMPLES = 150
#: Samples the start-value fits work on before the final fit on every sample.
COARSE_SAMPLES = 160
#: The second component is looked for between 2.5 and this many times the first frequency
#: (a uniform cantilever has 6.27; a held part or taper moves it, not past this).
SECOND_MODE_MAX_RATIO = 12.0
#: A second component must stand this many noise sigmas above the residual to be fitted.
SECOND_MODE_SIGMAS = 6.0
#: The final fit on every sample starts close to its optimum: a few iterations suffice.
FINAL_ITERATIONS = 2
#: Relative convergence tolerance of the Levenberg-Marquardt iterations.
REL_TOL = 1e-7
GRID_POINTS_PER_DECADE = 20


def _grid_search(
    tau: FloatArray, y: FloatArray, omega_lo: float, omega_hi: float, with_offset: bool, fine: bool = False
) -> tuple[float, float, FloatArray]:
    """Best undamped frequency on a log grid: ``(omega, rss, linear coefficients)``.

    Variable projection: for each trial frequency the linear coefficients (offset, cos, sin)
    are solved exactly from their 3x3 normal equations. ``fine``: steps of a quarter cycle over
    the window at the top frequency (a fast mode completes many cycles: a coarse grid would
    dephase it and miss it).
    """
    step = max(1, tau.size // GRID_SAMPLES)
    tg, yg = tau[::step], y[::step]
    if fine:
        span = float(tau[-1] - tau[0]) or 1.0
        ratio = 1.0 + math.pi / (2.0 * span * omega_hi)
        points = int(np.clip(math.log(omega_hi / omega_lo) / math.log(ratio), 8, 400))
    else:
        points = int(
            np.clip(GRID_POINTS_PER_DECADE * math.log10(omega_hi / omega_lo), 8, 4 * GRID_POINTS_PER_DECADE)
        )
    omegas = np.geomspace(omega_lo, omega_hi, points)
    ph = omegas[:, None] * tg[None, :]
    C, S = np.cos(ph), np.sin(ph)
    cc, ss, cs = np.einsum("gn,gn->g", C, C), np.einsum("gn,gn->g", S, S), np.einsum("gn,gn->g", C, S)
    yc, ys = C @ yg, S @ yg
    if with_offset:
        sc, sn = C.sum(axis=1), S.sum(axis=1)
        n = float(tg.size)
        gram = np.stack(
            [
                np.stack([np.full_like(cc, n), sc, sn], -1),
                np.stack([sc, cc, cs], -1),
                np.stack([sn, cs, ss], -1),
            ],
            -2,
        )
        rhs = np.stack([np.full_like(yc, yg.sum()), yc, ys], -1)
    else:
        gram = np.stack([np.stack([cc, cs], -1), np.stack([cs, ss], -1)], -2)
        rhs = np.stack([yc, ys], -1)
    coef = np.linalg.solve(gram + 1e-12 * np.eye(gram.shape[-1]), rhs[..., None])[..., 0]
    # rss = |y|^2 - coef . rhs for the least-squares solution
    rss = float(yg @ yg) - np.sum(coef * rhs, axis=1)
    best = int(np.argmin(rss))
    om = float(omegas[best])
    if 0 < best < points - 1:
        r0, r1, r2 = rss[best - 1 : best + 2]
        den = r0 - 2 * r1 + r2
        if den > 0:
            shift = float(np.clip(0.5 * (r0 - r2) / den, -0.5, 0.5))
            om = float(omegas[best] * (omegas[1] / omegas[0]) ** shift)
    return om, float(rss[best]), coef[best]


def _model(p: FloatArray, tau: FloatArray, modes: int) -> tuple[FloatArray, FloatArray]:
    """Model values and Jacobian for parameters ``[offset, (a, b, alpha, omega) * modes]``."""
    y = np.full_like(tau, p[0])
    jac = np.empty((tau.size, 1 + 4 * modes))
    jac[:, 0] = 1.0
    for m in range(modes):
        a, b, alpha, omega = p[1 + 4 * m : 5 + 4 * m]
        z = np.exp(complex(-alpha, omega) * tau)  # env * (cos + i sin)
        ec, es = z.real, z.imag
        osc = a * ec + b * es
        y += osc
        k = 1 + 4 * m
        jac[:, k] = ec
        jac[:, k + 1] = es
        jac[:, k + 2] = -tau * osc
        jac[:, k + 3] = tau * (b * ec - a * es)
    return y, jac


def _refine(
    p0: FloatArray, tau: FloatArray, y: FloatArray, modes: int, max_iter: int = 50
) -> tuple[FloatArray, FloatArray, int, FloatArray]:
    """Levenberg-Marquardt with the analytic Jacobian and Marquardt's diagonal scaling.

    Hand-written rather than ``scipy.optimize.least_squares`` because the problem is tiny
    (<= 9 parameters) and the planner's latency budget is a few milliseconds: the normal
    equations are 9x9 and the per-call overhead of the general solver dominated.
    """
    p = p0.astype(float).copy()
    model, jac = _model(p, tau, modes)
    r = y - model
    cost = float(r @ r)
    lam = 1e-3
    nfev = 1
    for _ in range(max_iter):
        jtj = jac.T @ jac
        g = jac.T @ r
        diag = np.diag(jtj).copy()
        diag[diag == 0] = 1.0
        improved = False
        while lam < 1e12:
            try:
                dp = np.linalg.solve(jtj + lam * np.diag(diag), g)
            except np.linalg.LinAlgError:
                lam *= 10.0
                continue
            p_new = p + dp
            with np.errstate(over="ignore", invalid="ignore"):
                m_new, j_new = _model(p_new, tau, modes)
                r_new = y - m_new
                c_new = float(r_new @ r_new)
            nfev += 1
            if math.isfinite(c_new) and c_new <= cost and np.all(np.isfinite(j_new)):
                converged = (
                    cost - c_new <= REL_TOL * cost
                    or float(np.max(np.abs(dp) / (np.abs(p_new) + 1e-12))) <= REL_TOL
                )
                p, r, jac, cost = p_new, r_new, j_new, c_new
                lam = max(lam / 10.0, 1e-12)
                improved = True
                break
            lam *= 10.0
        if not improved or converged:
            break
    return p, -r, nfev, jac


def estimate_fit(t_s: ArrayLike, y_in: ArrayLike, field: str = "wrench") -> SignalEstimate:
    """Fit a damped sinusoid (plus an optional second mode) to the whole window."""
    t, y = as_series(t_s, y_in, field)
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
    # Start values on a decimated copy, then the final fit on every sample.
    step = max(1, t.size // COARSE_SAMPLES)
    tau_c, y_c = tau[::step], y[::step]
    omega_hi_c = min(omega_hi, 2.0 * math.pi / (MIN_SAMPLES_PER_PERIOD * dt * step))
    omega0, _, lin = _grid_search(tau_c, y_c, omega_lo, max(omega_hi_c, 1.5 * omega_lo), True)
    p, resid_c, nfev, _ = _refine(np.array([lin[0], lin[1], lin[2], 0.0, omega0]), tau_c, y_c, 1)
    modes = 1

    # A second, faster mode where the residual holds one.
    second: SecondMode | None = None
    rss1 = float(resid_c @ resid_c)
    om2_lo, om2_hi = 2.5 * abs(p[4]), min(omega_hi_c, SECOND_MODE_MAX_RATIO * abs(p[4]))
    if om2_hi > om2_lo * 1.05:
        om2, rss_after, lin2 = _grid_search(tau_c, -resid_c, om2_lo, om2_hi, False, fine=True)
        amp2 = float(np.hypot(lin2[0], lin2[1]))
        # significant against the residual noise (6 sigma of a sinusoid's amplitude estimate)
        # and not negligible against the first mode
        noise_amp = math.sqrt(rss1 / tau_c.size) * math.sqrt(2.0 / tau_c.size)
        if (
            amp2 > SECOND_MODE_SIGMAS * noise_amp
            and amp2 > 0.02 * float(np.hypot(p[1], p[2]))
            and rss_after < rss1
        ):
            p0b = np.concatenate([p, [lin2[0], lin2[1], 0.0, om2]])
            pb, residb, nfevb, _ = _refine(p0b, tau_c, y_c, 2)
            nfev += nfevb
            if float(residb @ residb) < rss1 and abs(pb[8]) > 1.5 * abs(pb[4]):
                p, modes = pb, 2
    p, resid, nfev_full, jac = _refine(p, tau, y, modes, max_iter=FINAL_ITERATIONS)
    nfev += nfev_full

    offset, a, b, alpha, omega = (float(x) for x in p[:5])
    if omega < 0:  # same signal, canonical sign
        omega, b = -omega, -b
    n, k = t.size, p.size
    s2 = float(resid @ resid) / max(n - k, 1)
    rms = math.sqrt(s2)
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
    check_no_slower_component(tau, resid, amplitude, omega / (2 * math.pi), f"{field}.samples")
    zeta = alpha / math.hypot(alpha, omega)
    if zeta < MIN_DAMPING_RATIO:
        raise DampingError(
            f"{field}.samples",
            f"the oscillation grows (damping ratio {zeta:.4f}): not a free decay after a motion",
        )

    try:
        cov = s2 * np.linalg.inv(jac.T @ jac)
    except np.linalg.LinAlgError:
        cov = np.full((k, k), np.inf)
    var = np.diag(cov)
    # Amplitude and damping ratio by first-order propagation.
    g_amp = np.zeros(k)
    if amplitude > 0:
        g_amp[1], g_amp[2] = a / amplitude, b / amplitude
    wn = math.hypot(alpha, omega)
    g_z = np.zeros(k)
    g_z[3], g_z[4] = omega**2 / wn**3, -alpha * omega / wn**3
    std = {
        "offset": float(math.sqrt(var[0])),
        "alpha_per_s": float(math.sqrt(var[3])),
        "omega_rad_s": float(math.sqrt(var[4])),
        "frequency_hz": float(math.sqrt(var[4]) / (2 * math.pi)),
        "amplitude": math.sqrt(max(float(g_amp @ cov @ g_amp), 0.0)),
        "damping_ratio": math.sqrt(max(float(g_z @ cov @ g_z), 0.0)),
    }
    if modes == 2:
        a2, b2, alpha2, omega2 = (float(x) for x in p[5:9])
        if omega2 < 0:
            omega2, b2 = -omega2, -b2
        amp2 = math.hypot(a2, b2)
        rel = math.sqrt(var[5] + var[6]) / amp2 if amp2 > 0 else math.inf
        second = SecondMode(DampedSinusoid(alpha2, omega2, a2, b2, t_ref), rel)
    tss = float(np.sum((y - y.mean()) ** 2))
    quality: dict[str, float | int | bool | str] = {
        "residual_rms": rms,
        "noise_sigma": noise_sigma(y),
        "r_squared": 1.0 - float(resid @ resid) / tss if tss > 0 else 0.0,
        "snr": snr,
        "samples": int(n),
        "window_s": duration,
        "window_periods": periods,
        "modes_fitted": modes,
        "function_evaluations": nfev,
    }
    osc = DampedSinusoid(alpha, omega, a, b, t_ref)
    return SignalEstimate("fit", offset, osc, std, quality, second)
