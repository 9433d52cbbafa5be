"""The slow-trend check's least-squares fit, compiled with numba (see :mod:`.signal_checks`).

A quadratic (Legendre P0..P2 on the window mapped to [-1, 1]) fitted to an estimate's
residual: one pass for the 3x3 normal equations, Cramer's rule, one pass for the trend's peak
and the scatter around it. In numpy this was a dozen array calls on a few hundred points.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def legendre_trend(tau, resid):  # type: ignore[no-untyped-def]
    """``(max |c1 P1 + c2 P2|, std of resid - fit)`` for the least-squares quadratic."""
    n = tau.size
    span = tau[n - 1] - tau[0]
    if span == 0.0:
        span = 1.0
    g = np.zeros((3, 3))
    r = np.zeros(3)
    for i in range(n):
        x = 2.0 * (tau[i] - tau[0]) / span - 1.0
        b = (1.0, x, 1.5 * x * x - 0.5)
        for j in range(3):
            r[j] += b[j] * resid[i]
            for k in range(3):
                g[j, k] += b[j] * b[k]
    det = (
        g[0, 0] * (g[1, 1] * g[2, 2] - g[1, 2] * g[2, 1])
        - g[0, 1] * (g[1, 0] * g[2, 2] - g[1, 2] * g[2, 0])
        + g[0, 2] * (g[1, 0] * g[2, 1] - g[1, 1] * g[2, 0])
    )
    c = np.zeros(3)
    if det != 0.0:
        for col in range(3):
            m = g.copy()
            for j in range(3):
                m[j, col] = r[j]
            c[col] = (
                m[0, 0] * (m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1])
                - m[0, 1] * (m[1, 0] * m[2, 2] - m[1, 2] * m[2, 0])
                + m[0, 2] * (m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0])
            ) / det
    peak = 0.0
    mean = 0.0
    for i in range(n):
        x = 2.0 * (tau[i] - tau[0]) / span - 1.0
        trend = c[1] * x + c[2] * (1.5 * x * x - 0.5)
        peak = max(peak, abs(trend))
        mean += resid[i] - c[0] - trend
    mean /= n
    var = 0.0
    for i in range(n):
        x = 2.0 * (tau[i] - tau[0]) / span - 1.0
        d = resid[i] - c[0] - c[1] * x - c[2] * (1.5 * x * x - 0.5) - mean
        var += d * d
    return peak, math.sqrt(var / n)
