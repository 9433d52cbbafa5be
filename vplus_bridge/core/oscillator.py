"""The damped 1-DOF oscillator of the seed's Section 2, in relative coordinates.

With ``e`` the spring deflection (mass position minus gripper position minus rest length) and
``u`` the gripper displacement, the seed's equation ``m x'' + c (x' - u') + k (x - u - d) = 0``
becomes

    e'' + 2 alpha e' + (alpha^2 + omega^2) e = -gamma * u''

with ``alpha = c / 2m`` (1/s), ``omega`` the damped angular frequency (rad/s) and ``gamma`` the
participation of the gripper motion (1 for the seed's point mass; a modal participation factor
for the cantilever model, see :mod:`vplus_bridge.core.models`).

Everything here is a pure function of floats or arrays; times in s, angles in rad.
The derivation of the cosine adjustment is in ``docs/method.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vplus_bridge.core.profile_kernels import harmonic_state
from vplus_bridge.core.sinusoid import DampedSinusoid

FloatArray = NDArray[np.float64]


def transition_matrix(alpha_per_s: float, omega_rad_s: float, tau_s: float) -> FloatArray:
    """State-transition matrix of the free oscillator: ``[e, e'](t + tau) = Phi [e, e'](t)``."""
    a, w = alpha_per_s, omega_rad_s
    env = math.exp(-a * tau_s)
    c, s = math.cos(w * tau_s), math.sin(w * tau_s)
    wn2 = a * a + w * w
    return env * np.array([[c + a / w * s, s / w], [-wn2 / w * s, c - a / w * s]])


def free_response(x0: float, alpha_per_s: float, omega_rad_s: float, t_s: ArrayLike) -> FloatArray:
    """The seed's phase-1 solution: released at rest from ``x0`` at ``t = 0``."""
    t = np.asarray(t_s, dtype=float)
    a, w = alpha_per_s, omega_rad_s
    return np.asarray(x0 * np.exp(-a * t) * (np.cos(w * t) + a / w * np.sin(w * t)), dtype=float)


def seed_phase_rad(alpha_per_s: float, omega_rad_s: float) -> float:
    """Phase ``phi = omega t0`` of the cosine adjustment for the seed's free response.

    ``phi = pi - arctan(2 w^3 / (a (a^2 + 3 w^2)))``, in (pi/2, pi); -> pi/2 as alpha -> 0.
    Written with ``atan2`` so that ``alpha = 0`` is exact. Independent of ``n``.
    """
    a, w = alpha_per_s, omega_rad_s
    return math.pi - math.atan2(2.0 * w**3, a * (a * a + 3.0 * w * w))


def cosine_kappa(alpha_per_s: float, omega_rad_s: float, half_periods: int) -> float:
    """``kappa = (exp(a T) - 1) / a * w^2 / (a^2 + 4 w^2)`` with ``T = n pi / w``.

    Finite at ``alpha = 0`` (``T / 4``). The state at the start of the cosine motion must be
    ``-X * gamma * kappa * [alpha, 2 omega^2]`` for the motion to leave the oscillator at rest.
    """
    a, w = alpha_per_s, omega_rad_s
    duration = half_periods * math.pi / w
    growth = duration if a == 0.0 else math.expm1(a * duration) / a
    return growth * w * w / (a * a + 4.0 * w * w)


def cosine_amplitude_for_state(
    e0: float,
    v0: float,
    alpha_per_s: float,
    omega_rad_s: float,
    half_periods: int,
    gamma: float = 1.0,
) -> float:
    """Amplitude ``X`` of ``u = X (cos(w tau) - 1)`` that brings state ``[e0, v0]`` to rest.

    Exact only when the state lies on the admissible direction ``[alpha, 2 w^2]`` (the start
    times of :func:`cosine_start_times`); elsewhere it is the least-squares projection.
    """
    a, w = alpha_per_s, omega_rad_s
    kappa = cosine_kappa(a, w, half_periods)
    return -(a * e0 + 2.0 * w * w * v0) / (gamma * kappa * (a * a + 4.0 * w**4))


def seed_amplitude(x0: float, alpha_per_s: float, omega_rad_s: float, half_periods: int) -> float:
    """``x_max`` of the seed's cosine for the free response from ``x0`` (start at ``phi / w``).

    -> ``2 x0 / (n pi)`` as alpha -> 0.
    """
    t0 = seed_phase_rad(alpha_per_s, omega_rad_s) / omega_rad_s
    e0 = float(free_response(x0, alpha_per_s, omega_rad_s, t0))
    v0 = float(
        -x0
        * math.exp(-alpha_per_s * t0)
        * (alpha_per_s**2 + omega_rad_s**2)
        / omega_rad_s
        * math.sin(omega_rad_s * t0)
    )
    return cosine_amplitude_for_state(e0, v0, alpha_per_s, omega_rad_s, half_periods)


def cosine_start_times(oscillation: DampedSinusoid, earliest_s: float, count: int = 4) -> FloatArray:
    """The first ``count`` admissible start times of the cosine motion at or after ``earliest_s``.

    They are the zeros of ``h = 2 w^2 e - alpha e'`` (the state parallel to ``[alpha, 2 w^2]``),
    one every half period; successive ones need motions of opposite sign.
    """
    a, w = oscillation.alpha_per_s, oscillation.omega_rad_s
    c_h = (2.0 * w * w - a * oscillation.s) * oscillation.phasor
    tau_first = (0.5 * math.pi - float(np.angle(c_h))) / w
    t_first = oscillation.reference_time_s + tau_first
    half = math.pi / w
    j0 = math.ceil((earliest_s - t_first) / half - 1e-12)
    return np.asarray(t_first + half * (j0 + np.arange(count)), dtype=float)


def impulse_state(alpha_per_s: float, omega_rad_s: float, tau_s: ArrayLike) -> FloatArray:
    """``Phi(tau) [0, 1]``: state response to a unit velocity impulse, shape (2, len(tau))."""
    tau = np.asarray(tau_s, dtype=float)
    a, w = alpha_per_s, omega_rad_s
    env = np.exp(-a * tau)
    s, c = np.sin(w * tau), np.cos(w * tau)
    return np.vstack([env * s / w, env * (c - a / w * s)])


_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(48)


def quadrature_nodes(duration_s: float, panels: int = 4) -> tuple[FloatArray, FloatArray]:
    """Composite Gauss-Legendre nodes and weights on ``[0, duration_s]`` (``panels`` x 48)."""
    edges = np.linspace(0.0, duration_s, panels + 1)
    half = 0.5 * np.diff(edges)
    mid = 0.5 * (edges[1:] + edges[:-1])
    nodes = (mid[:, None] + half[:, None] * _GL_NODES[None, :]).ravel()
    weights = (half[:, None] * _GL_WEIGHTS[None, :]).ravel()
    return nodes, weights


def forced_state_matrix(
    alpha_per_s: float,
    omega_rad_s: float,
    duration_s: float,
    accel_basis: list[Callable[[FloatArray], FloatArray]] | FloatArray,
    quadrature: tuple[FloatArray, FloatArray] | None = None,
) -> FloatArray:
    """``G[:, k] = int_0^D Phi(D - s) [0, 1] f_k(s) ds`` for acceleration basis functions ``f_k``.

    The oscillator state after a motion with ``u'' = sum c_k f_k`` from rest is
    ``-gamma * G @ c``. ``accel_basis`` is a list of functions or their values at the
    ``quadrature`` nodes, shape (K, nodes). Composite Gauss-Legendre: exact to rounding for the
    smooth integrands used here (a few dozen oscillations over the interval at most).
    """
    nodes, weights = quadrature or quadrature_nodes(duration_s)
    kernel = impulse_state(alpha_per_s, omega_rad_s, duration_s - nodes) * weights
    if isinstance(accel_basis, np.ndarray):
        values = accel_basis
    else:
        values = np.vstack([np.asarray(f(nodes), dtype=float) for f in accel_basis])
    return np.asarray(kernel @ values.T, dtype=float)


def harmonic_state_matrix(
    alpha_per_s: float, omega_rad_s: float, duration_s: float, terms: int
) -> FloatArray:
    """:func:`forced_state_matrix` for the basis ``cos(nu_k s)``, ``sin(nu_k s)``, in closed form.

    ``nu_k = 2 pi k / D`` for k = 1..terms; columns are the cosines, then the sines, shape
    (2, 2 terms). With ``E(tau) = exp(lam tau)``, ``lam = -alpha + i omega``, the impulse
    state is ``[Im E / omega, Re E - alpha / omega Im E]`` and, because ``exp(i nu_k D) = 1``,

        int_0^D E(D - s) exp(+-i nu_k s) ds = (1 - exp(lam D)) / (+-i nu_k - lam)

    (``D exp(lam D)`` at resonance, ``+-i nu_k = lam``).
    """
    # compiled (vplus_bridge.core.profile_kernels); tested against the quadrature
    return np.asarray(
        harmonic_state(float(alpha_per_s), float(omega_rad_s), float(duration_s), int(terms)), dtype=float
    )
