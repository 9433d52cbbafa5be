"""The seed's three-extrema estimator (Section 3), exactly as written, with a robust detector.

Extrema are found with hysteresis (a zig-zag detector): a maximum is confirmed only once the
signal has fallen ``hysteresis`` below it, so noise ripples smaller than that never fire.
Each confirmed extremum is then refined by a local least-squares parabola, which is exact to
~1e-9 on clean signals and averages the noise out on noisy ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vplus_bridge.core.errors import DampingError
from vplus_bridge.core.estimate import SignalEstimate
from vplus_bridge.core.signal_checks import (
    as_series,
    check_no_slower_component,
    check_not_clipped,
    noise_sigma,
)
from vplus_bridge.core.sinusoid import DampedSinusoid

FloatArray = NDArray[np.float64]

#: Hysteresis in units of the noise sigma: a swing of 8 sigma is never noise in practice.
HYSTERESIS_SIGMAS = 8.0
#: Floor of the hysteresis as a fraction of the window's peak-to-peak range: large enough that
#: a second bending mode riding on the first (10-20 % of its amplitude) never makes an extremum.
HYSTERESIS_FLOOR = 0.25


@dataclass(frozen=True)
class Extremum:
    index: int
    is_max: bool
    confirmed_index: int


class ExtremumDetector:
    """Incremental zig-zag extremum detector; feed samples in order, get confirmed extrema.

    The first pivot is the running extreme since the start of the stream; it is never reported,
    since nothing proves that the signal came into it from the other side.
    """

    def __init__(self, hysteresis: float) -> None:
        if not hysteresis > 0.0:
            raise DampingError("hysteresis", "must be positive")
        self.hysteresis = hysteresis
        self._n = 0
        self._hi_i = self._lo_i = -1
        self._hi = -math.inf
        self._lo = math.inf
        self._direction = 0  # +1 rising (tracking a max), -1 falling, 0 unknown
        self._first_pivot_pending = True
        self.extrema: list[Extremum] = []

    def feed(self, values: ArrayLike) -> list[Extremum]:
        new: list[Extremum] = []
        h = self.hysteresis
        for x in np.asarray(values, dtype=float):
            i = self._n
            self._n += 1
            if self._direction >= 0 and x > self._hi:
                self._hi, self._hi_i = x, i
            if self._direction <= 0 and x < self._lo:
                self._lo, self._lo_i = x, i
            if self._direction >= 0 and x < self._hi - h:
                self._confirm(Extremum(self._hi_i, True, i), new)
                self._direction = -1
                self._lo, self._lo_i = x, i
            elif self._direction <= 0 and x > self._lo + h:
                self._confirm(Extremum(self._lo_i, False, i), new)
                self._direction = 1
                self._hi, self._hi_i = x, i
        return new

    def _confirm(self, ext: Extremum, new: list[Extremum]) -> None:
        if self._direction == 0:
            # First swing: the pivot behind it is the window's edge extreme, not an extremum.
            return
        self.extrema.append(ext)
        new.append(ext)


def hysteresis_for(v: FloatArray) -> float:
    return max(HYSTERESIS_SIGMAS * noise_sigma(v), HYSTERESIS_FLOOR * float(np.ptp(v)))


def refine_extremum(t: FloatArray, v: FloatArray, index: int, half_width: int) -> tuple[float, float, float]:
    """Vertex ``(time, value, value_std)`` of a least-squares parabola around ``index``."""
    lo, hi = max(0, index - half_width), min(len(v), index + half_width + 1)
    if hi - lo < 3:
        return float(t[index]), float(v[index]), 0.0
    tc = t[lo:hi] - t[index]
    scale = float(np.max(np.abs(tc))) or 1.0
    x = tc / scale
    basis = np.vstack([np.ones_like(x), x, x * x]).T
    coef, *_ = np.linalg.lstsq(basis, v[lo:hi], rcond=None)
    c0, c1, c2 = (float(c) for c in coef)
    if c2 == 0.0:
        return float(t[index]), float(v[index]), 0.0
    xv = float(np.clip(-c1 / (2.0 * c2), -1.0, 1.0))
    value = c0 + c1 * xv + c2 * xv * xv
    dof = max(hi - lo - 3, 1)
    resid = v[lo:hi] - basis @ coef
    s2 = float(resid @ resid) / dof
    g = np.array([1.0, xv, xv * xv])
    cov = s2 * np.linalg.pinv(basis.T @ basis)
    return float(t[index] + xv * scale), value, float(math.sqrt(max(g @ cov @ g, 0.0)))


def seed_formulas(
    t1: float, f0: float, t3: float, f_half: float, f_t: float
) -> tuple[float, float, float, float]:
    """The seed's Section 3: ``(omega, alpha, F_offset, F(T) - F_offset)`` from three extrema."""
    period = t3 - t1
    denom = f0 + f_t - 2.0 * f_half
    if period <= 0.0 or denom == 0.0:
        raise DampingError("wrench.samples", "degenerate extrema: cannot solve for the offset")
    offset = (f0 * f_t - f_half**2) / denom
    ratio = (f0 - offset) / (f_t - offset)
    if not ratio > 0.0:
        raise DampingError("wrench.samples", "extrema are not consistent with a damped oscillation")
    omega = 2.0 * math.pi / period
    alpha = math.log(ratio) / period
    return omega, alpha, offset, f_t - offset


def _check_dominant(
    t: FloatArray, v: FloatArray, omega: float, alpha: float, t_ref: float, field: str
) -> None:
    """The extrema must belong to the window's dominant oscillation, not to a faster ripple on it."""
    tau = t - t_ref
    env = np.exp(-alpha * tau)
    basis = np.vstack([np.ones_like(tau), env * np.cos(omega * tau), env * np.sin(omega * tau)]).T
    coef, *_ = np.linalg.lstsq(basis, v, rcond=None)
    resid = v - basis @ coef
    amplitude = float(np.hypot(coef[1], coef[2]))
    check_no_slower_component(tau, resid, amplitude, omega / (2 * math.pi), f"{field}.samples")


def estimate_extrema(t_s: ArrayLike, y: ArrayLike, field: str = "wrench") -> SignalEstimate:
    """Estimate the oscillation from the first three confirmed extrema of the window.

    Reference time is the third extremum, where the seed starts its motion.
    """
    t, v = as_series(t_s, y, field)
    check_not_clipped(v, f"{field}.samples")
    h = hysteresis_for(v)
    detector = ExtremumDetector(h)
    detector.feed(v)
    found = detector.extrema
    if len(found) < 3:
        raise DampingError(
            f"{field}.samples",
            f"the extrema estimator needs three confirmed extrema (swings above {h:.3g}); "
            f"found {len(found)}: the window must span at least one full period after the "
            "first extremum, plus the time to confirm the third",
        )
    first = found[:3]
    sigma = noise_sigma(v)
    period_guess = float(t[first[2].index] - t[first[0].index])
    amp_guess = 0.5 * abs(float(v[first[0].index] - v[first[1].index]))
    dt = float(np.median(np.diff(t)))
    # Window wide enough to average noise, narrow enough that the parabola bias stays below it.
    theta = 0.5 * (24.0 * sigma / max(amp_guess, 1e-300)) ** 0.25
    half_width = int(np.clip(theta / (2.0 * math.pi) * period_guess / dt, 1, 0.1 * period_guess / dt))
    refined = [refine_extremum(t, v, e.index, half_width) for e in first]
    (t1, f0, s0), (t2, f_half, s1), (t3, f_t, s2) = refined
    omega, alpha, offset, amp = seed_formulas(t1, f0, t3, f_half, f_t)
    _check_dominant(t, v, omega, alpha, t3, field)

    # Uncertainties: propagate the extremum value errors through the seed's formulas.
    values = np.array([f0, f_half, f_t])
    stds = np.array([s0, s1, s2])
    base = np.array([omega, alpha, offset, amp])
    jac = np.zeros((4, 3))
    for k in range(3):
        step = 1e-6 * max(abs(values[k]), amp_guess, 1e-12)
        dv = values.copy()
        dv[k] += step
        jac[:, k] = (np.array(seed_formulas(t1, dv[0], t3, dv[1], dv[2])) - base) / step
    cov = jac @ np.diag(stds**2) @ jac.T
    std = {
        "omega_rad_s": float(math.sqrt(cov[0, 0])),
        "alpha_per_s": float(math.sqrt(cov[1, 1])),
        "offset": float(math.sqrt(cov[2, 2])),
        "amplitude": float(math.sqrt(cov[3, 3])),
    }
    std["frequency_hz"] = std["omega_rad_s"] / (2.0 * math.pi)
    std["damping_ratio"] = std["alpha_per_s"] / math.hypot(alpha, omega)
    oscillation = DampedSinusoid(alpha, omega, amp, amp * alpha / omega, t3)
    quality: dict[str, float | int | bool | str] = {
        "noise_sigma": sigma,
        "hysteresis": h,
        "snr": abs(amp) / sigma if sigma > 0 else math.inf,
        "samples": int(t.size),
        "refine_half_width": half_width,
        "half_period_mismatch_s": float((t2 - t1) - (t3 - t2)),
        "confirmed_at_s": float(t[first[2].confirmed_index]),
    }
    return SignalEstimate("extrema", offset, oscillation, std, quality, None, (t1, t2, t3))
