"""Block means: an exact reduction of a uniformly sampled window for the damped-sinusoid fit.

The mean of ``N`` consecutive samples of ``exp(s tau)`` (uniform step ``dt``), referred to the
block's last sample time ``tau_b``, is ``exp(s tau_b) G(s)`` with

    G(s) = (1/N) sum_{j=0}^{N-1} exp(-s j dt)

so the block means of a sum of damped sinusoids are the same damped sinusoids (same ``s``),
each complex amplitude multiplied by ``G(s)``; an offset passes unchanged. White noise of
sigma becomes white noise of sigma / sqrt(N). Fitting the block means therefore estimates the
same ``s`` with almost the same precision (the loss is ``1 - |G|^2``, below 1 % for
oscillations under a tenth of the block rate) at a fraction of the cost; the phasors are then
divided by ``G(s)``.
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

#: Sample steps within this fraction of their mean count as uniform sampling.
UNIFORM_TOL = 1e-3
#: The reduced window keeps at least this many blocks.
MIN_BLOCKS = 150
#: ... and at least this many blocks per period of the window's dominant oscillation (so a
#: second mode up to 12 times faster stays below 0.6 of the blocks' Nyquist frequency).
BLOCKS_PER_DOMINANT_PERIOD = 40.0


@dataclass(frozen=True)
class Blocks:
    """Block means ``y_b`` at the blocks' last sample times ``tau_b`` (s, window time)."""

    tau_s: FloatArray
    y: FloatArray
    size: int  # samples per block, N
    step_s: float  # the sample step dt inside a block

    def gain(self, s: complex) -> complex:
        """``G(s)``: what averaging over one block does to ``exp(s tau)`` (dimensionless)."""
        if self.size == 1:
            return 1.0 + 0.0j
        x = s * self.step_s
        if abs(x) < 1e-8:  # the geometric sum's limit
            return 1.0 - 0.5 * x * (self.size - 1)
        return (1.0 - cmath.exp(-x * self.size)) / (self.size * (1.0 - cmath.exp(-x)))


def uniform_step(tau_s: FloatArray) -> float | None:
    """The sample step (s) when the times are uniform within ``UNIFORM_TOL``, else None."""
    dt = np.diff(tau_s)
    mean = float(tau_s[-1] - tau_s[0]) / (tau_s.size - 1)
    if float(np.max(np.abs(dt - mean))) <= UNIFORM_TOL * mean:
        return mean
    return None


def dominant_frequency_hz(y: FloatArray, step_s: float) -> float:
    """Frequency of the largest periodogram peak of ``y`` (mean removed), bin 0 excluded (Hz)."""
    n = y.size
    size = 1 << max(4, (n - 1).bit_length())  # a coarse peak is enough: no padding
    spec = np.fft.rfft(y - y.mean(), size)
    power = spec.real**2 + spec.imag**2
    k = 1 + int(np.argmax(power[1:]))
    return k / (size * step_s)


def block_size(n_samples: int, step_s: float, dominant_hz: float) -> int:
    """Samples per block: as many as keep ``MIN_BLOCKS`` blocks and the dominant-period rule."""
    by_count = n_samples // MIN_BLOCKS
    by_rate = (
        math.floor(1.0 / (step_s * BLOCKS_PER_DOMINANT_PERIOD * dominant_hz)) if dominant_hz > 0 else by_count
    )
    return max(1, min(by_count, by_rate))


def reduce(tau_s: FloatArray, y: FloatArray, size: int, step_s: float) -> Blocks:
    """Block means of ``size`` samples, aligned so the last block ends at the last sample.

    The ``len(y) % size`` oldest samples are dropped.
    """
    if size <= 1:
        return Blocks(tau_s, y, 1, step_s)
    start = y.size % size
    means = y[start:].reshape(-1, size).mean(axis=1)
    return Blocks(np.ascontiguousarray(tau_s[start + size - 1 :: size]), means, size, step_s)
