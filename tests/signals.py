"""Synthetic damped-sinusoid windows with known truth, for the estimator tests."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Truth:
    frequency_hz: float = 1.9
    damping_ratio: float = 0.005
    amplitude: float = 1.0  # envelope at the last sample
    phase_rad: float = 0.7  # at the last sample, y = A cos(w tau - phase)
    offset: float = 0.3
    second_fraction: float = 0.10
    second_ratio: float = 6.3

    @property
    def omega(self) -> float:
        return 2 * math.pi * self.frequency_hz

    @property
    def alpha(self) -> float:
        z = self.damping_ratio
        return z * self.omega / math.sqrt(1 - z * z)


def window(
    truth: Truth,
    periods: float,
    noise_fraction: float,
    seed: int,
    rate_hz: float = 1000.0,
    t_end: float = 5.0,
) -> tuple[np.ndarray, np.ndarray]:
    n = round(periods / truth.frequency_hz * rate_hz)
    t = t_end - np.arange(n)[::-1] / rate_hz
    return t, signal_at(truth, t - t_end, noise_fraction, seed)


def signal_at(truth: Truth, tau: np.ndarray, noise_fraction: float, seed: int) -> np.ndarray:
    """The truth's signal at times ``tau`` (s, 0 = the reference), plus white noise."""
    rng = np.random.default_rng(seed)
    y = truth.offset + truth.amplitude * np.exp(-truth.alpha * tau) * np.cos(
        truth.omega * tau - truth.phase_rad
    )
    w2 = truth.second_ratio * truth.omega
    y += truth.second_fraction * truth.amplitude * np.exp(-6 * truth.alpha * tau) * np.cos(w2 * tau + 1.1)
    return np.asarray(y + rng.normal(0.0, noise_fraction * truth.amplitude, tau.size))
