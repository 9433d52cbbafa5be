"""Sensor filter models and their exact compensation for a damped sinusoid.

A linear filter maps ``Re(c exp(s t))`` onto ``Re(H(s) c exp(s t))`` (after its transient), so
an oscillation estimated from the filtered signal is corrected by dividing its phasor by
``H(s)`` at ``s = -alpha + i omega`` and its offset by ``H(0)``.

JR3 model (the documented assumption; the real DSP filter type is not published): filter k
(k = 1..6) is the cascade of stages 1..k; stage j runs at ``f_j = 8000 / 4^(j-1)`` Hz on every
4th output of stage j-1 and is a 25-tap Hamming-windowed-sinc linear-phase FIR with cutoff
``f_j / 16`` (500, 125, 31.25, 7.813, 1.953, 0.4883 Hz) and unit DC gain. Its group delay is
12 samples, ``0.75 / fc_j``; filter 4 delays by 1.5 + 6 + 24 + 96 = 127.5 ms (the seed: ~130
ms). The last stage's output is held between updates; reading it at arbitrary times adds, on
average, the zero-order hold ``(1 - exp(-s / f_k)) / (s / f_k)`` (half an update period).
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.signal import firwin

from vplus_bridge.core.errors import DampingError

FloatArray = NDArray[np.float64]

JR3_SAMPLE_RATE_HZ = 8000.0
JR3_TAPS = 25
JR3_STAGES = 6


def jr3_stage_rate_hz(stage: int) -> float:
    return JR3_SAMPLE_RATE_HZ / 4.0 ** (stage - 1)


def jr3_cutoff_hz(stage: int) -> float:
    return jr3_stage_rate_hz(stage) / 16.0


@lru_cache(maxsize=JR3_STAGES)
def jr3_stage_taps(stage: int) -> tuple[float, ...]:
    """FIR taps of one JR3 stage (at its own rate ``jr3_stage_rate_hz(stage)``)."""
    taps = firwin(JR3_TAPS, jr3_cutoff_hz(stage), window="hamming", fs=jr3_stage_rate_hz(stage))
    return tuple(float(x) for x in taps / np.sum(taps))


def fir_response(taps: tuple[float, ...] | FloatArray, s: complex, rate_hz: float) -> complex:
    """``sum_n h[n] exp(-s n / rate)``: the FIR's gain at complex frequency ``s``."""
    n = np.arange(len(taps))
    return complex(np.sum(np.asarray(taps) * np.exp(-s * n / rate_hz)))


def zoh_response(s: complex, rate_hz: float) -> complex:
    x = s / rate_hz
    return 1.0 + 0j if abs(x) < 1e-12 else (1.0 - cmath.exp(-x)) / x


@dataclass(frozen=True)
class SensorFilter:
    """One of ``none``, ``delay``, ``jr3`` (stage 1-6) or ``iir`` (b, a at a sample rate)."""

    kind: str = "none"
    delay_s: float = 0.0
    stage: int = 0
    b: tuple[float, ...] = ()
    a: tuple[float, ...] = ()
    sample_rate_hz: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in ("none", "delay", "jr3", "iir"):
            raise DampingError("sensor_filter.kind", f"unknown filter kind {self.kind!r}")
        if self.kind == "delay" and not (0.0 <= self.delay_s <= 5.0):
            raise DampingError("sensor_filter.delay_s", "must be between 0 and 5 s")
        if self.kind == "jr3" and not (0 <= self.stage <= JR3_STAGES):
            raise DampingError("sensor_filter.stage", f"must be 0..{JR3_STAGES}")
        if self.kind == "iir":
            if not self.b or not self.a or self.a[0] == 0.0:
                raise DampingError("sensor_filter.a", "need non-empty b and a with a[0] != 0")
            if not self.sample_rate_hz > 0.0:
                raise DampingError("sensor_filter.sample_rate_hz", "must be positive")
            if not all(math.isfinite(x) for x in (*self.a, *self.b)):
                raise DampingError("sensor_filter.b", "coefficients must be finite")
            poles = np.roots(self.a)
            if poles.size and np.max(np.abs(poles)) >= 1.0:
                raise DampingError(
                    "sensor_filter.a", "the filter is unstable (a pole on or outside the unit circle)"
                )

    def response(self, s: complex) -> complex:
        """``H(s)`` at a complex frequency (1/s)."""
        if self.kind == "none" or (self.kind == "jr3" and self.stage == 0):
            return 1.0 + 0j
        if self.kind == "delay":
            return cmath.exp(-s * self.delay_s)
        if self.kind == "jr3":
            h = 1.0 + 0j
            for j in range(1, self.stage + 1):
                h *= fir_response(jr3_stage_taps(j), s, jr3_stage_rate_hz(j))
            return h * zoh_response(s, jr3_stage_rate_hz(self.stage))
        z_inv = cmath.exp(-s / self.sample_rate_hz)
        num = sum(c * z_inv**i for i, c in enumerate(self.b))
        den = sum(c * z_inv**i for i, c in enumerate(self.a))
        if den == 0:
            raise DampingError("sensor_filter.a", "the filter has a pole at the oscillation frequency")
        return complex(num / den)

    def group_delay_s(self, omega_rad_s: float = 0.0) -> float:
        """Delay of the filter at a real frequency (numerical phase derivative)."""
        dw = 1e-4
        w = max(omega_rad_s, dw)
        ph1 = cmath.phase(self.response(1j * (w - dw)))
        ph2 = cmath.phase(self.response(1j * (w + dw)))
        return -((ph2 - ph1 + math.pi) % (2 * math.pi) - math.pi) / (2 * dw)

    def settle_time_s(self) -> float:
        """How long after the start of a window the filter's transient may still distort it."""
        if self.kind == "delay":
            return self.delay_s
        if self.kind == "jr3":
            return sum((JR3_TAPS - 1) / jr3_stage_rate_hz(j) for j in range(1, self.stage + 1))
        if self.kind == "iir":
            poles = np.roots(self.a)
            r = float(np.max(np.abs(poles))) if poles.size else 0.0
            return len(self.b) / self.sample_rate_hz + (
                0.0 if r == 0 else 7.0 / (-math.log(r) * self.sample_rate_hz)
            )
        return 0.0
