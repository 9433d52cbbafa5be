"""What an estimator returns: the oscillation of one scalar signal, with its quality."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from vplus_bridge.core.sinusoid import DampedSinusoid


@dataclass(frozen=True)
class SecondMode:
    """A second, faster component found in the window (signal units).

    ``relative_std`` is the one-sigma uncertainty of its phasor over its amplitude.
    """

    oscillation: DampedSinusoid
    relative_std: float

    @property
    def omega_rad_s(self) -> float:
        return self.oscillation.omega_rad_s

    @property
    def alpha_per_s(self) -> float:
        return self.oscillation.alpha_per_s

    @property
    def amplitude(self) -> float:
        return self.oscillation.amplitude


@dataclass(frozen=True)
class SignalEstimate:
    """``signal(t) = offset + oscillation(t)`` in the units of the signal (N m or N).

    ``std`` holds one-sigma uncertainties (same keys as :meth:`summary`) from the residual and
    the Jacobian; they assume white residuals and are lower bounds for coloured noise.
    """

    method: str
    offset: float
    oscillation: DampedSinusoid
    std: dict[str, float]
    quality: dict[str, float | int | bool | str]
    second_mode: SecondMode | None = None
    extrema_times_s: tuple[float, ...] = field(default_factory=tuple)

    @property
    def frequency_hz(self) -> float:
        return self.oscillation.omega_rad_s / (2.0 * math.pi)

    @property
    def period_s(self) -> float:
        return 2.0 * math.pi / self.oscillation.omega_rad_s
