"""Input checks shared by the estimators: refuse what cannot be estimated safely."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vplus_bridge.core.errors import DampingError
from vplus_bridge.core.signal_kernels import legendre_trend

FloatArray = NDArray[np.float64]

MIN_SAMPLES = 16
#: A run of this many samples sitting exactly on the window's extreme value is taken as clipping.
CLIP_RUN = 4


def as_series(t_s: ArrayLike, y: ArrayLike, field: str = "wrench") -> tuple[FloatArray, FloatArray]:
    """Validate a time series: finite, same length, strictly increasing time, enough samples."""
    t = np.asarray(t_s, dtype=float)
    v = np.asarray(y, dtype=float)
    if t.ndim != 1 or v.ndim != 1 or t.shape != v.shape:
        raise DampingError(
            field, f"times and samples must be 1-D of equal length, got {t.shape} and {v.shape}"
        )
    if t.size < MIN_SAMPLES:
        raise DampingError(field, f"too few samples: {t.size} given, at least {MIN_SAMPLES} needed")
    if not np.all(np.isfinite(t)):
        raise DampingError(f"{field}.t_s", f"non-finite time at index {int(np.argmin(np.isfinite(t)))}")
    if not np.all(np.isfinite(v)):
        raise DampingError(f"{field}.samples", f"non-finite sample at index {int(np.argmin(np.isfinite(v)))}")
    dt = np.diff(t)
    if np.any(dt <= 0.0):
        raise DampingError(
            f"{field}.t_s",
            f"time must increase strictly; it does not at index {int(np.argmax(dt <= 0.0)) + 1}",
        )
    return t, v


def check_not_clipped(v: FloatArray, field: str = "wrench.samples") -> None:
    """Refuse a signal with a flat top or bottom.

    A run of equal samples at the window's maximum or minimum is clipping when it is at least
    ``CLIP_RUN`` long and more than twice the signal's usual run of repeated values (a sensor
    filter stage that updates slower than it is read repeats every value a few times).
    """
    span = float(np.ptp(v))
    if span == 0.0:
        raise DampingError(field, "the signal is constant: no oscillation")
    tol = 1e-12 * span
    for extreme, name in ((float(np.max(v)), "maximum"), (float(np.min(v)), "minimum")):
        at = np.abs(v - extreme) <= tol
        run = _longest_run(at) if np.count_nonzero(at) >= CLIP_RUN else 0
        if run >= CLIP_RUN and run >= 2 * _median_run(v, tol) + 1:
            raise DampingError(
                field,
                f"the signal is clipped or saturated: {run} consecutive samples sit at its "
                f"{name} {extreme:.6g}; reduce the load or the sensor's range",
            )


def _longest_run(mask: NDArray[np.bool_]) -> int:
    if not mask.any():
        return 0
    padded = np.concatenate(([0], mask.astype(np.int8), [0]))
    edges = np.flatnonzero(np.diff(padded))
    return int(np.max(edges[1::2] - edges[::2]))


def _median_run(v: FloatArray, tol: float) -> int:
    """Median length of the runs of (nearly) equal consecutive samples."""
    change = np.flatnonzero(np.abs(np.diff(v)) > tol)
    if change.size == 0:
        return int(v.size)
    bounds = np.concatenate(([-1], change, [v.size - 1]))
    return int(np.median(np.diff(bounds)))


def noise_sigma(v: FloatArray) -> float:
    """Robust white-noise estimate from fourth differences (insensitive to a smooth signal)."""
    if v.size < 5:
        return 0.0
    d4 = np.abs(v[4:] - 4.0 * v[3:-1] + 6.0 * v[2:-2] - 4.0 * v[1:-3] + v[:-4])
    # Var of a 4th difference of white noise is 70 sigma^2; its median is 0, and
    # 1.4826 * median(|x|) -> sigma for a Gaussian.
    return float(1.4826 * np.median(d4) / math.sqrt(70.0))


#: A trend in the residual larger than this fraction of the oscillation means the estimate is
#: not the window's dominant oscillation: a slower one is there (the first mode, when only the
#: second was resolved in a short window) or a faster one displaced the extrema.
SLOW_TREND_FRACTION = 0.10


def check_no_slower_component(
    tau: FloatArray, resid: FloatArray, amplitude: float, estimated_hz: float, field: str = "wrench.samples"
) -> None:
    """Refuse when the residual of an estimate holds a trend (a slower oscillation).

    The trend is the least-squares quadratic of the residual over the window (Legendre P1 and
    P2; compiled: :func:`vplus_bridge.core.signal_kernels.legendre_trend`).
    """
    peak, noise = legendre_trend(
        np.ascontiguousarray(tau, dtype=float), np.ascontiguousarray(resid, dtype=float)
    )
    if peak > SLOW_TREND_FRACTION * amplitude and peak > 5.0 * noise / math.sqrt(max(tau.size / 3.0, 1.0)):
        raise DampingError(
            field,
            f"the {estimated_hz:.3g} Hz estimate leaves a trend of {peak:.3g} against its amplitude "
            f"{amplitude:.3g}: a slower oscillation is in the window (too short for the dominant mode?) "
            "or a faster mode displaces the extrema (low-pass the signal, or use the fit estimator)",
        )
