"""The smooth profile's inner loops, compiled with numba (see :mod:`vplus_bridge.core.profiles`).

``harmonic_series`` evaluates the motion; ``harmonic_state`` is the closed-form forced-state
matrix the design solves with (its derivation: :func:`.oscillator.harmonic_state_matrix`).

``u'' = sum_k a_k cos(k nu_1 tau) + b_k sin(k nu_1 tau)``, integrated twice from rest at
``tau = 0``:

    u'  = sum_k (a_k / nu_k) sin + (b_k / nu_k) (1 - cos)
    u   = sum_k (a_k / nu_k^2) (1 - cos) + (b_k / nu_k) tau - (b_k / nu_k^2) sin

The limit checks evaluate all three on 512 times for up to 8 harmonics; in numpy that was
some twenty array calls and 8 x 512 complex products, here one pass with the angle-addition
recurrence (one cosine and one sine per time; rounding grows like ``k * 1e-16``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def harmonic_series(tau, nu_1, a, b):  # type: ignore[no-untyped-def]
    """``[u, u', u'']`` at times ``tau`` (s from the start), shape (3, len(tau))."""
    terms = a.size
    out = np.zeros((3, tau.size))
    for i in range(tau.size):
        t = tau[i]
        c1, s1 = math.cos(nu_1 * t), math.sin(nu_1 * t)
        c, s = c1, s1
        u = v = acc = 0.0
        for k in range(terms):
            nu = nu_1 * (k + 1)
            ak, bk = a[k], b[k]
            acc += ak * c + bk * s
            v += (ak * s + bk * (1.0 - c)) / nu
            u += (ak * (1.0 - c) - bk * s) / (nu * nu) + bk * t / nu
            c, s = c * c1 - s * s1, s * c1 + c * s1
        out[0, i], out[1, i], out[2, i] = u, v, acc
    return out


@njit(cache=True)
def harmonic_state(alpha, omega, duration, terms):  # type: ignore[no-untyped-def]
    """The closed form of :func:`vplus_bridge.core.oscillator.harmonic_state_matrix`, (2, 2 terms)."""
    lam = complex(-alpha, omega)
    growth = np.exp(lam * duration)
    out = np.empty((2, 2 * terms))
    for k in range(terms):
        nu = 2.0 * math.pi * (k + 1) / duration
        scale = 1e-12 * (abs(lam) + nu)
        dp = 1j * nu - lam
        dm = -1j * nu - lam
        jp = duration * growth if abs(dp) <= scale else (1.0 - growth) / dp
        jm = duration * growth if abs(dm) <= scale else (1.0 - growth) / dm
        for col, integral in ((k, 0.5 * (jp + jm)), (terms + k, -0.5j * (jp - jm))):
            im, re = integral.imag, integral.real
            out[0, col] = im / omega
            out[1, col] = re - alpha / omega * im
    return out
