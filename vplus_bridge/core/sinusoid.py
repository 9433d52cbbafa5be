"""A damped sinusoid anchored at a reference time: the common currency of the core.

    y(t) = exp(-alpha_per_s * tau) * (a * cos(omega_rad_s * tau) + b * sin(omega_rad_s * tau)),
    tau = t - reference_time_s

Equivalently ``y = Re(c * exp(s * tau))`` with ``s = -alpha + i omega`` and ``c = a - i b``.
Units follow whatever ``a`` and ``b`` carry (N m, N, m or rad).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class DampedSinusoid:
    """Damped sinusoid ``exp(-alpha tau) (a cos(omega tau) + b sin(omega tau))``."""

    alpha_per_s: float
    omega_rad_s: float
    a: float
    b: float
    reference_time_s: float

    @property
    def s(self) -> complex:
        """Complex frequency ``-alpha + i omega`` (1/s)."""
        return complex(-self.alpha_per_s, self.omega_rad_s)

    @property
    def phasor(self) -> complex:
        """Complex amplitude ``c = a - i b`` at the reference time."""
        return complex(self.a, -self.b)

    @property
    def amplitude(self) -> float:
        """Envelope at the reference time, ``sqrt(a^2 + b^2)``."""
        return float(np.hypot(self.a, self.b))

    @property
    def phase_rad(self) -> float:
        """Phase ``theta`` in ``y = amplitude exp(-alpha tau) cos(omega tau - theta)``."""
        return float(np.arctan2(self.b, self.a))

    @property
    def damping_ratio(self) -> float:
        """``zeta = alpha / sqrt(alpha^2 + omega^2)``."""
        return float(self.alpha_per_s / np.hypot(self.alpha_per_s, self.omega_rad_s))

    @property
    def natural_omega_sq(self) -> float:
        """Undamped natural frequency squared ``alpha^2 + omega^2`` (1/s^2)."""
        return float(self.alpha_per_s**2 + self.omega_rad_s**2)

    @classmethod
    def from_phasor(
        cls, phasor: complex, alpha_per_s: float, omega_rad_s: float, reference_time_s: float
    ) -> DampedSinusoid:
        return cls(alpha_per_s, omega_rad_s, phasor.real, -phasor.imag, reference_time_s)

    def scaled(self, factor: complex) -> DampedSinusoid:
        """The same oscillation multiplied by a complex gain (an LTI system at ``s``)."""
        return DampedSinusoid.from_phasor(
            self.phasor * factor, self.alpha_per_s, self.omega_rad_s, self.reference_time_s
        )

    def rereferenced(self, reference_time_s: float) -> DampedSinusoid:
        """The same signal with its coefficients given at another reference time."""
        dt = reference_time_s - self.reference_time_s
        return DampedSinusoid.from_phasor(
            self.phasor * np.exp(self.s * dt),
            self.alpha_per_s,
            self.omega_rad_s,
            reference_time_s,
        )

    def value(self, t_s: ArrayLike) -> FloatArray:
        tau = np.asarray(t_s, dtype=float) - self.reference_time_s
        return np.asarray(np.real(self.phasor * np.exp(self.s * tau)), dtype=float)

    def derivative(self, t_s: ArrayLike) -> FloatArray:
        tau = np.asarray(t_s, dtype=float) - self.reference_time_s
        return np.asarray(np.real(self.s * self.phasor * np.exp(self.s * tau)), dtype=float)

    def state(self, t_s: float) -> FloatArray:
        """``[y, dy/dt]`` at one time."""
        return np.array([float(self.value(t_s)), float(self.derivative(t_s))])
