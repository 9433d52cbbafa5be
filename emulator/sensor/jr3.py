"""JR3 90M31A-like force/torque sensor: 8 kHz DSP, cascaded filters 1-6, counts, saturation.

Model (the documented assumption; the real filter type is not published):

- the DSP samples the load at 8 kHz; "filter 0" is the raw, offset-carrying, noisy signal;
- filter k (1-6) is the cascade of stages 1..k. Stage j runs at ``8000 / 4^(j-1)`` Hz on every
  4th output of stage j-1 (stage 1 on every raw sample) and is a 25-tap linear-phase FIR:
  a windowed sinc with cutoff ``f_j / 16`` (500, 125, 31.25, 7.813, 1.953, 0.4883 Hz), Hamming
  window, unit DC gain; 12 samples of group delay, so filter 4 lags by 127.5 ms (seed: ~130 ms).
  Between its updates a stage holds its last output;
- data are signed 16-bit counts, ``value = counts * full_scale / 16384``; the converter
  saturates at +-32767 counts and the sample is flagged.

Everything is computed in blocks (the cell calls ``process`` once per controller cycle) with
exact state carried across blocks, so results do not depend on the block size.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

RATE_HZ = 8000.0
TAPS = 25
STAGES = 6
COUNTS_FULL_SCALE = 16384
COUNTS_LIMIT = 32767
#: Full scales of a 90M31A-class sensor (N, N, N, N m, N m, N m): an assumption, per sensor in reality.
DEFAULT_FULL_SCALE = (100.0, 100.0, 200.0, 5.0, 5.0, 5.0)


def stage_taps(stage: int) -> FloatArray:
    """Windowed-sinc taps of stage ``stage`` at its own rate (cutoff = rate / 16)."""
    n = np.arange(TAPS, dtype=float)
    centre = (TAPS - 1) / 2.0
    x = (n - centre) / 8.0  # 2 fc / rate = 1/8
    sinc = np.where(x == 0, 1.0, np.sin(np.pi * x) / np.where(x == 0, 1.0, np.pi * x))
    window = 0.54 - 0.46 * np.cos(2.0 * np.pi * n / (TAPS - 1))
    h = sinc * window
    return np.asarray(h / h.sum(), dtype=float)


class _Stage:
    """One FIR stage with its input history; updates on every ``stride``-th raw sample."""

    def __init__(self, stage: int) -> None:
        self.taps = stage_taps(stage)[::-1]  # so that a dot with the history (oldest first) convolves
        self.stride = 4 ** (stage - 1)
        self.history = np.zeros((TAPS, 6))
        self.output = np.zeros(6)

    def reset(self, value: FloatArray) -> None:
        self.history[:] = value
        self.output = value.copy()


@dataclass
class JR3Config:
    full_scale: tuple[float, ...] = DEFAULT_FULL_SCALE
    offset: tuple[float, ...] = (0.0,) * 6  # N, N m: an uncalibrated sensor's constant offset
    noise_sigma: tuple[float, ...] = (0.0,) * 6  # N, N m, white, on the raw 8 kHz signal
    seed: int = 0


@dataclass
class SensorBlock:
    """Held outputs of every filter at each raw sample of a block: ``values[k]`` is (N, 6)."""

    values: list[FloatArray]
    saturated: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))


class JR3Sensor:
    """Block-processing sensor; ``process(loads)`` takes raw loads (N, 6) at 8 kHz."""

    def __init__(self, config: JR3Config | None = None) -> None:
        self.config = config or JR3Config()
        self.full_scale = np.asarray(self.config.full_scale, dtype=float)
        self._rng = np.random.default_rng(self.config.seed)
        self._stages = [_Stage(k) for k in range(1, STAGES + 1)]
        self._index = 0  # raw samples processed so far

    def reset(self, load: FloatArray | None = None) -> None:
        """Settle every filter on a constant load (what a sensor powered long before shows)."""
        counts = self._to_counts(np.zeros(6) if load is None else np.asarray(load, dtype=float), noise=False)[
            0
        ]
        for st in self._stages:
            st.reset(counts[0])
        self._index = 0

    def _to_counts(self, load: FloatArray, noise: bool = True) -> tuple[FloatArray, NDArray[np.bool_]]:
        load = np.atleast_2d(load)
        raw = load + np.asarray(self.config.offset)
        if noise and any(self.config.noise_sigma):
            raw = raw + self._rng.normal(0.0, 1.0, raw.shape) * np.asarray(self.config.noise_sigma)
        counts = np.round(raw / self.full_scale * COUNTS_FULL_SCALE)
        saturated = np.any(np.abs(counts) >= COUNTS_LIMIT, axis=1)
        return np.clip(counts, -COUNTS_LIMIT, COUNTS_LIMIT), saturated

    def process(self, loads: FloatArray) -> SensorBlock:
        """Feed raw loads (N, 6) in N, N m; get every filter's held output, in counts."""
        counts, saturated = self._to_counts(np.asarray(loads, dtype=float))
        n = counts.shape[0]
        out = [counts.copy()] + [np.empty((n, 6)) for _ in range(STAGES)]
        for i in range(n):
            idx = self._index + i
            x = counts[i]
            for k, st in enumerate(self._stages):
                if idx % st.stride:
                    out[k + 1][i] = st.output
                    continue
                st.history[:-1] = st.history[1:]
                st.history[-1] = x
                st.output = st.taps @ st.history
                x = st.output
                out[k + 1][i] = st.output
        self._index += n
        return SensorBlock(out, saturated)

    def to_physical(self, counts: FloatArray) -> FloatArray:
        return np.asarray(counts, dtype=float) * self.full_scale / COUNTS_FULL_SCALE
