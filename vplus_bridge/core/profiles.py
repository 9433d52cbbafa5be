"""Adjustment-motion profiles: the seed's cosine and the smooth rest-to-rest profile.

A profile is the clamp displacement ``u(t)`` relative to rest (m along d, or rad about a),
zero before ``start_s``; it is held at its final value after ``end_s``.

- ``cosine`` (seed): ``u = X (cos(w tau) - 1)`` on ``[0, n pi / w]``, started at an admissible
  phase (see :func:`vplus_bridge.core.oscillator.cosine_start_times`). Zero velocity at both
  ends, but acceleration steps of ``X w^2`` that ring the second bending mode.
- ``smooth``: the acceleration is a Fourier series over the duration ``D`` without a constant
  term (the velocity returns to zero) whose cosine coefficients sum to zero (zero acceleration at
  both ends). The coefficients are the minimum-jerk-norm solution of linear equality
  constraints: the first mode's state is exactly zero at ``D``, the clamp returns to its start,
  the second mode (frequency ``w2``) is left unexcited, and so is its first-order sensitivity to
  an error in ``w2``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vplus_bridge.core.errors import DampingError
from vplus_bridge.core.oscillator import (
    cosine_amplitude_for_state,
    cosine_start_times,
    harmonic_state_matrix,
    transition_matrix,
)
from vplus_bridge.core.profile_kernels import harmonic_series
from vplus_bridge.core.sinusoid import DampedSinusoid

FloatArray = NDArray[np.float64]

#: Harmonics of the smooth profile's acceleration.
SMOOTH_TERMS = 5
#: Weight of the constraint on the second mode's sensitivity to its frequency.
MODE2_ROBUSTNESS = 1.0
#: Harmonics when the measured second mode is to be cancelled (they must reach past w2).
MODE2_CANCEL_TERMS = 8
PEAK_GRID = 512


@dataclass(frozen=True)
class MotionProfile:
    """Clamp displacement relative to rest, in the caller's clock (s) and m or rad.

    ``coefficients`` (smooth) are ``a_1..a_K, b_1..b_K`` of
    ``u'' = sum a_k cos(nu_k tau) + b_k sin(nu_k tau)``, ``nu_k = 2 pi k / D``.
    """

    kind: str
    start_s: float
    duration_s: float
    omega_rad_s: float = 0.0
    cosine_amplitude: float = 0.0
    coefficients: tuple[float, ...] = ()
    half_periods: int = 0

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s

    def _tau(self, t_s: ArrayLike) -> FloatArray:
        return np.clip(np.asarray(t_s, dtype=float) - self.start_s, 0.0, self.duration_s)

    def _inside(self, t_s: ArrayLike) -> NDArray[np.bool_]:
        t = np.asarray(t_s, dtype=float)
        return (t >= self.start_s) & (t <= self.end_s)

    def _harmonic_arrays(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        K = len(self.coefficients) // 2
        c = np.asarray(self.coefficients, dtype=float)  # contiguous halves for the kernel
        nu = np.asarray(2.0 * math.pi * np.arange(1, K + 1) / self.duration_s, dtype=float)
        return nu, c[:K].copy(), c[K:].copy()

    def _series(self, tau: FloatArray, orders: tuple[int, ...]) -> list[FloatArray]:
        """``u``, ``u'`` and/or ``u''`` at times ``tau`` (s from the start, within the motion)."""
        if self.kind == "cosine":
            w, X = self.omega_rad_s, self.cosine_amplitude
            c, s = np.cos(w * tau), np.sin(w * tau)
            table = {0: lambda: X * (c - 1.0), 1: lambda: -X * w * s, 2: lambda: -X * w * w * c}
        else:
            nu, a, b = self._harmonic_arrays()
            series = harmonic_series(np.ascontiguousarray(tau, dtype=float), float(nu[0]), a, b)
            return [series[order] for order in orders]
        return [table[order]() for order in orders]

    def _derivatives(self, t_s: ArrayLike, orders: tuple[int, ...]) -> list[FloatArray]:
        """``u`` (order 0), ``u'`` (1) and/or ``u''`` (2) at the given times."""
        tau = np.atleast_1d(self._tau(t_s))
        inside = np.atleast_1d(self._inside(t_s))
        out = []
        for order, v in zip(orders, self._series(tau, orders), strict=True):
            if order:
                v = np.where(inside, v, 0.0)
            out.append(np.asarray(v, dtype=float).reshape(np.shape(t_s)))
        return out

    def _derivative(self, t_s: ArrayLike, order: int) -> FloatArray:
        return self._derivatives(t_s, (order,))[0]

    def position(self, t_s: ArrayLike) -> FloatArray:
        return self._derivative(t_s, 0)

    def velocity(self, t_s: ArrayLike) -> FloatArray:
        return self._derivative(t_s, 1)

    def acceleration(self, t_s: ArrayLike) -> FloatArray:
        return self._derivative(t_s, 2)

    def peaks(self) -> tuple[float, float, float]:
        """``(max |u|, max |u'|, max |u''|)`` over the motion."""
        tau = np.linspace(0.0, self.duration_s, PEAK_GRID)
        u, v, a = (float(np.max(np.abs(x))) for x in self._series(tau, (0, 1, 2)))
        return u, v, a


def design_cosine(
    oscillation: DampedSinusoid, gamma: float, earliest_s: float, half_periods: int
) -> MotionProfile:
    """The seed's cosine from the first admissible start at or after ``earliest_s``."""
    if half_periods < 1:
        raise DampingError("half_periods", "must be >= 1")
    a, w = oscillation.alpha_per_s, oscillation.omega_rad_s
    t0 = float(cosine_start_times(oscillation, earliest_s, 1)[0])
    e0, v0 = oscillation.state(t0)
    amp = cosine_amplitude_for_state(e0, v0, a, w, half_periods, gamma)
    return MotionProfile("cosine", t0, half_periods * math.pi / w, w, amp, (), half_periods)


def smooth_basis(duration_s: float, terms: int) -> list[Callable[[FloatArray], FloatArray]]:
    """Acceleration basis: ``cos(nu_k tau)`` for k = 1..K, then ``sin(nu_k tau)``."""
    nus = [2.0 * math.pi * k / duration_s for k in range(1, terms + 1)]
    return [_harmonic(np.cos, nu) for nu in nus] + [_harmonic(np.sin, nu) for nu in nus]


def _harmonic(fn: Callable[[FloatArray], FloatArray], nu: float) -> Callable[[FloatArray], FloatArray]:
    def term(s: FloatArray) -> FloatArray:
        return fn(nu * s)

    return term


def design_smooth(
    oscillation: DampedSinusoid,
    gamma: float,
    start_s: float,
    duration_s: float,
    omega2_rad_s: float,
    alpha2_per_s: float = 0.0,
    terms: int = SMOOTH_TERMS,
    mode2: tuple[DampedSinusoid, float] | None = None,
) -> MotionProfile:
    """Smooth rest-to-rest motion from ``start_s`` lasting ``duration_s`` (see module doc).

    ``mode2`` is the second mode's coordinate and its participation ``gamma2`` when it was
    measured: the motion then brings it to rest too instead of merely not exciting it.
    """
    a, w = oscillation.alpha_per_s, oscillation.omega_rad_s
    D = duration_s
    if mode2 is not None:
        terms = max(terms, MODE2_CANCEL_TERMS)
    ks = np.arange(1, terms + 1, dtype=float)
    zeros = np.zeros(terms)
    g1 = harmonic_state_matrix(a, w, D, terms)
    target = transition_matrix(a, w, D) @ oscillation.state(start_s) / gamma
    s1 = 1.0 / max(float(np.linalg.norm(g1)), 1e-300)
    rows = [
        g1 * s1,
        np.concatenate([np.ones(terms), zeros])[None, :],  # u''(0) = u''(D) = 0
        np.concatenate([zeros, 1.0 / ks])[None, :],  # u(D) = 0: back at the start
    ]
    rhs = [target * s1, np.zeros(2)]
    if omega2_rad_s > 0:
        g2 = harmonic_state_matrix(alpha2_per_s, omega2_rad_s, D, terms)
        s2 = 1.0 / max(float(np.linalg.norm(g2)), 1e-300)
        if mode2 is not None:
            q2, gamma2 = mode2
            target2 = transition_matrix(alpha2_per_s, omega2_rad_s, D) @ q2.state(start_s) / gamma2
            rows.append(g2 * s2)
            rhs.append(target2 * s2)
        else:
            dw = 1e-4 * omega2_rad_s
            dg2 = (
                harmonic_state_matrix(alpha2_per_s, omega2_rad_s + dw, D, terms)
                - harmonic_state_matrix(alpha2_per_s, omega2_rad_s - dw, D, terms)
            ) * (omega2_rad_s / (2.0 * dw))
            rows += [g2 * s2, dg2 * s2 * MODE2_ROBUSTNESS]
            rhs += [np.zeros(2), np.zeros(2)]
    A = np.vstack(rows)
    b = np.concatenate(rhs)
    weight = np.concatenate([ks, ks])  # jerk norm: sum k^2 (a_k^2 + b_k^2)
    sol, *_ = np.linalg.lstsq(A / weight[None, :], b, rcond=None)
    coef = sol / weight
    err = float(np.linalg.norm(g1 @ coef - target))
    if err > 1e-9 * max(float(np.linalg.norm(target)), 1e-300):
        raise DampingError("profile", "the smooth profile could not be solved for this oscillation")
    return MotionProfile("smooth", start_s, D, w, 0.0, tuple(float(c) for c in coef), 0)
