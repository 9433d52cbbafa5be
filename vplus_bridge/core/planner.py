"""From a wrench window to an adjustment motion: the damping skill's planning step.

``plan()`` chains the pure pieces of the core: geometry -> scalar signal -> estimator ->
filter compensation -> DLO model -> start time -> profile -> limits. Times are in the caller's
clock throughout; the motion is the clamp's displacement relative to rest (see
:mod:`vplus_bridge.core.profiles`) along ``d`` (translation, m) or about ``a = b x d``
(rotation, rad).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vplus_bridge.core.errors import DampingError
from vplus_bridge.core.estimate import SecondMode, SignalEstimate
from vplus_bridge.core.extrema import estimate_extrema
from vplus_bridge.core.filters import SensorFilter
from vplus_bridge.core.fit import estimate_fit
from vplus_bridge.core.geometry import (
    Geometry,
    SensedWorkpiece,
    check_wrench,
    cross3,
    estimate_deflection_axis,
    scalar_signal,
    workpiece_from_static,
)
from vplus_bridge.core.models import (
    CANTILEVER_OMEGA_RATIO,
    ModalModel,
    build_model,
    cantilever_second_mode,
    default_motion_kind,
)
from vplus_bridge.core.profiles import MotionProfile, design_cosine, design_smooth
from vplus_bridge.core.signal_checks import as_series
from vplus_bridge.core.sinusoid import DampedSinusoid

FloatArray = NDArray[np.float64]

#: A sensed workpiece that disagrees with the given one by more than this is warned about.
WORKPIECE_MISMATCH = 0.10
#: Extrapolating the estimate further than this many periods past the window is refused.
MAX_EXTRAPOLATION_PERIODS = 4.0
#: Longest the motion may be stretched to honour the limits, in periods.
MAX_STRETCH_PERIODS = 3.0
#: The measured second mode is cancelled only when its phasor is known this well.
MODE2_MAX_RELATIVE_STD = 0.2
#: ... and only when the sensor filter passes at least this fraction of it.
MODE2_MIN_FILTER_GAIN = 0.1


@dataclass(frozen=True)
class MotionLimits:
    """Clamp limits (translation m/s, m/s^2; rotation rad/s, rad/s^2)."""

    max_velocity_m_s: float = 1.5
    max_acceleration_m_s2: float = 20.0
    max_angular_velocity_rad_s: float = 6.0
    max_angular_acceleration_rad_s2: float = 60.0
    max_displacement_m: float = 0.25
    max_rotation_rad: float = 0.8

    def for_kind(self, kind: str) -> tuple[float, float, float]:
        if kind == "translation":
            return self.max_displacement_m, self.max_velocity_m_s, self.max_acceleration_m_s2
        return self.max_rotation_rad, self.max_angular_velocity_rad_s, self.max_angular_acceleration_rad_s2


@dataclass(frozen=True)
class Workpiece:
    """A uniform strip; ``length_m`` and ``mass_kg`` may be None when ``calibrated``."""

    length_m: float | None
    mass_kg: float | None
    grip_length_m: float = 0.03
    calibrated: bool = False


@dataclass(frozen=True)
class Plan:
    """The planned adjustment (see the module docstring for frames and units)."""

    estimate: SignalEstimate  # as measured (filtered) signal
    corrected: DampedSinusoid  # the signal's oscillation with the filter removed (N m or N)
    corrected_offset: float
    model: ModalModel
    coordinate: DampedSinusoid  # the model coordinate q (m or rad)
    deflection_axis: FloatArray
    motion_axis: FloatArray
    motion_kind: str
    profile: MotionProfile
    phase_rad: float
    amplitude: float
    peak_velocity: float
    peak_acceleration: float
    earliest_start_s: float
    trajectory_t_s: FloatArray
    trajectory_value: FloatArray
    cycle_s: float
    sensed_workpiece: SensedWorkpiece | None
    workpiece: Workpiece
    warnings: list[str] = field(default_factory=list)
    second_mode: SecondMode | None = None  # the second mode the profile was designed for (signal units)
    second_mode_source: str = ""  # "window", "wide window" or ""

    def displacement(self, t_s: ArrayLike) -> FloatArray:
        """Exact evaluator of the motion (m or rad relative to rest)."""
        return self.profile.position(t_s)


def sample_times(start_s: float, end_s: float, cycle_s: float) -> FloatArray:
    """Every ``cycle_s`` from start to end, with the end itself as the last sample."""
    count = math.floor((end_s - start_s) / cycle_s + 1e-9)
    t = start_s + cycle_s * np.arange(count + 1)
    if end_s - t[-1] > 1e-9:
        t = np.append(t, end_s)
    else:
        t[-1] = end_s
    return np.asarray(t, dtype=float)


def oscillation_phase(osc: DampedSinusoid, t_s: float) -> float:
    """Phase at ``t_s`` counted from the last maximum of the oscillation (zero velocity), [0, 2 pi)."""
    c_dot = osc.s * osc.phasor
    tau = t_s - osc.reference_time_s
    return float((osc.omega_rad_s * tau + np.angle(c_dot) - 0.5 * math.pi) % (2.0 * math.pi))


def _second_mode_from_wide(
    wide: tuple[ArrayLike, ArrayLike, SensorFilter], geometry: Geometry, d: FloatArray, warnings: list[str]
) -> tuple[SecondMode | None, SensorFilter]:
    t_w, w_w, flt = wide
    ww = check_wrench(w_w, "wrench_wide.samples")
    tw = np.asarray(t_w, dtype=float)
    if tw.shape != (ww.shape[0],):
        raise DampingError("wrench_wide.t_s", f"need one time per sample ({ww.shape[0]}), got {tw.shape}")
    try:
        est = estimate_fit(tw, scalar_signal(ww, geometry, d), field="wrench_wide")
    except DampingError as err:
        warnings.append(f"wrench_wide: no second mode from the wide window ({err.reason})")
        return None, flt
    if est.second_mode is None:
        warnings.append("wrench_wide: the wide window shows no second mode")
    return est.second_mode, flt


def signal_to_coordinate(signal: DampedSinusoid, model: ModalModel, which: str) -> DampedSinusoid:
    """The model coordinate ``q`` behind a signal oscillation.

    The load on the clamp is the spring *and* damper force of the mode,
    ``gain (wn^2 q + 2 alpha q')``, i.e. ``gain (wn^2 + 2 alpha s) q`` at ``s = -alpha + i w``.
    """
    h = model.signal_gain(which) * (signal.natural_omega_sq + 2.0 * signal.alpha_per_s * signal.s)
    return signal.scaled(1.0 / h)


def _static_wrench(t: FloatArray, wrench: FloatArray, osc: DampedSinusoid) -> FloatArray:
    """Per-channel offsets with the oscillation at ``osc``'s frequency removed (6,)."""
    tau = t - osc.reference_time_s
    env = np.exp(-osc.alpha_per_s * tau)
    basis = np.vstack(
        [np.ones_like(t), env * np.cos(osc.omega_rad_s * tau), env * np.sin(osc.omega_rad_s * tau)]
    ).T
    coef, *_ = np.linalg.lstsq(basis, wrench, rcond=None)
    return np.asarray(coef[0], dtype=float)


def _resolve_workpiece(
    workpiece: Workpiece, sensed: SensedWorkpiece | None, warnings: list[str]
) -> tuple[float, float]:
    length, mass = workpiece.length_m, workpiece.mass_kg
    if sensed is not None:
        for name, given, found in (("length_m", length, sensed.length_m), ("mass_kg", mass, sensed.mass_kg)):
            if given is not None and abs(found - given) > WORKPIECE_MISMATCH * given:
                warnings.append(
                    f"workpiece.{name}: the sensor says {found:.4g}, the request {given:.4g} "
                    f"(more than {WORKPIECE_MISMATCH:.0%} apart); using the request"
                )
        length = sensed.length_m if length is None else length
        mass = sensed.mass_kg if mass is None else mass
    if length is None or mass is None:
        raise DampingError("workpiece", "length_m and mass_kg are required unless the sensor is calibrated")
    return length, mass


def plan(
    t_s: ArrayLike,
    wrench: ArrayLike,
    workpiece: Workpiece,
    geometry: Geometry,
    *,
    model: str = "cantilever",
    profile: str = "smooth",
    motion_kind: str | None = None,
    estimator: str = "fit",
    half_periods: int = 2,
    sensor_filter: SensorFilter | None = None,
    earliest_start_s: float | None = None,
    controller_latency_s: float = 0.05,
    cycle_s: float = 0.016,
    limits: MotionLimits | None = None,
    signal_estimate: SignalEstimate | None = None,
    wide: tuple[ArrayLike, ArrayLike, SensorFilter] | None = None,
) -> Plan:
    """Estimate the oscillation in a wrench window and plan one adjustment motion.

    ``signal_estimate`` is an estimate of this very window's scalar signal made already (the
    streaming endpoint's readiness check), used instead of estimating again.

    ``wide`` = (times, samples, filter): the same window through a wider sensor filter (a JR3
    gives every filter stage at once; filter 0 is unfiltered). The smooth cantilever profile
    then takes the second bending mode from it, which a narrow filter (stage 4: 7.8 Hz) hides.
    """
    warnings: list[str] = []
    limits = limits or MotionLimits()
    sensor_filter = sensor_filter or SensorFilter()
    if profile not in ("smooth", "cosine"):
        raise DampingError("profile", "must be 'smooth' or 'cosine'")
    if estimator not in ("fit", "extrema"):
        raise DampingError("estimator", "must be 'fit' or 'extrema'")
    if not isinstance(half_periods, int) or half_periods < 1 or half_periods > 16:
        raise DampingError("half_periods", "must be an integer from 1 to 16")
    kind = motion_kind or default_motion_kind(model)
    if kind not in ("translation", "rotation"):
        raise DampingError("motion_kind", "must be 'translation' or 'rotation'")
    if not (0.001 <= cycle_s <= 0.1):
        raise DampingError("robot.cycle_s", "must be between 0.001 and 0.1 s")

    w = check_wrench(wrench)
    t = np.asarray(t_s, dtype=float)
    if t.shape != (w.shape[0],):
        raise DampingError("wrench.t_s", f"need one time per sample ({w.shape[0]}), got {t.shape}")
    as_series(t, w[:, 0])  # time checks before anything else
    if geometry.deflection_axis is None:
        d, planarity = estimate_deflection_axis(w, geometry)
        if planarity < 0.9:
            warnings.append(
                f"geometry.deflection_axis: estimated from the wrench, but the oscillation is "
                f"not planar (planarity {planarity:.2f}); give the axis explicitly"
            )
    else:
        d = geometry.deflection_axis
    signal = scalar_signal(w, geometry, d)
    if signal_estimate is not None:
        est = signal_estimate
    else:
        est = estimate_fit(t, signal) if estimator == "fit" else estimate_extrema(t, signal)
    osc_meas = est.oscillation

    # Filter compensation: exact for a damped sinusoid, H evaluated at s = -alpha + i omega.
    gain = sensor_filter.response(osc_meas.s)
    if abs(gain) < 1e-3:
        raise DampingError(
            "sensor_filter",
            f"the filter attenuates the oscillation {1 / abs(gain):.3g}-fold: cannot recover it",
        )
    corrected = osc_meas.scaled(1.0 / gain)
    dc = sensor_filter.response(0j).real
    corrected_offset = est.offset / dc
    settle = sensor_filter.settle_time_s()
    if t[0] + settle > t[-1] - 0.5 * est.period_s:
        warnings.append(
            f"sensor_filter: the window starts within the filter's settling time ({settle:.3f} s); "
            "the estimate may carry the filter's transient"
        )

    sensed = None
    if workpiece.calibrated:
        static = _static_wrench(t, w, osc_meas) / dc
        sensed = workpiece_from_static(static[:3], static[3:], geometry, workpiece.grip_length_m)
    length, mass = _resolve_workpiece(workpiece, sensed, warnings)
    mdl = build_model(model, length, mass, workpiece.grip_length_m)
    q = signal_to_coordinate(corrected, mdl, geometry.signal)
    q2 = None
    second, second_filter = est.second_mode, sensor_filter
    if wide is not None and model == "cantilever" and profile == "smooth":
        second, second_filter = _second_mode_from_wide(wide, geometry, d, warnings)
    if model == "cantilever" and profile == "smooth" and second is not None:
        gain2 = second_filter.response(second.oscillation.s)
        if second.relative_std < MODE2_MAX_RELATIVE_STD and abs(gain2) > MODE2_MIN_FILTER_GAIN:
            mode2 = cantilever_second_mode(length, mass, workpiece.grip_length_m)
            q2_osc = signal_to_coordinate(second.oscillation.scaled(1.0 / gain2), mode2, geometry.signal)
            q2 = (q2_osc, mode2.gamma(kind))
        else:
            warnings.append(
                "profile: a second mode is in the window but too uncertain after the filter to "
                "cancel; the motion leaves it unexcited"
            )
    gamma = mdl.gamma(kind)

    t_last = float(t[-1])
    earliest = t_last + controller_latency_s if earliest_start_s is None else float(earliest_start_s)
    if not math.isfinite(earliest) or earliest < t_last:
        raise DampingError("earliest_start_s", f"must not precede the last sample ({t_last:.4f} s)")
    period = est.period_s
    if earliest - t_last > MAX_EXTRAPOLATION_PERIODS * period:
        raise DampingError(
            "earliest_start_s",
            f"{earliest - t_last:.3f} s after the window: more than {MAX_EXTRAPOLATION_PERIODS:g} "
            f"periods ({period:.3f} s each) of extrapolation; send a fresher window",
        )

    pos_max, vel_max, acc_max = limits.for_kind(kind)
    prof, (peak_pos, peak_vel, peak_acc) = _design_within_limits(
        profile, q, gamma, earliest, half_periods, est, q2, vel_max, acc_max, warnings
    )
    if prof.start_s - earliest > period:
        raise DampingError(
            "earliest_start_s",
            f"the next admissible start is {prof.start_s - earliest:.3f} s away, more than one period",
        )
    if peak_pos > pos_max:
        raise DampingError(
            "workpiece",
            f"the motion would move the clamp {peak_pos:.4g} {'m' if kind == 'translation' else 'rad'}, "
            f"more than the limit {pos_max:g}: is the oscillation or the workpiece right?",
        )
    b = geometry.beam_axis
    axis = d if kind == "translation" else cross3(b, d)
    t_traj = sample_times(prof.start_s, prof.end_s, cycle_s)
    amplitude = abs(prof.cosine_amplitude) if prof.kind == "cosine" else peak_pos
    return Plan(
        estimate=est,
        corrected=corrected,
        corrected_offset=corrected_offset,
        model=mdl,
        coordinate=q,
        deflection_axis=d,
        motion_axis=axis,
        motion_kind=kind,
        profile=prof,
        phase_rad=oscillation_phase(q, prof.start_s),
        amplitude=amplitude,
        peak_velocity=peak_vel,
        peak_acceleration=peak_acc,
        earliest_start_s=earliest,
        trajectory_t_s=t_traj,
        trajectory_value=prof.position(t_traj),
        cycle_s=cycle_s,
        sensed_workpiece=sensed,
        workpiece=Workpiece(length, mass, workpiece.grip_length_m, workpiece.calibrated),
        warnings=warnings,
        second_mode=second if q2 is not None else None,
        second_mode_source=("wide window" if wide is not None else "window") if q2 is not None else "",
    )


def _design_within_limits(
    profile: str,
    q: DampedSinusoid,
    gamma: float,
    earliest: float,
    half_periods: int,
    est: SignalEstimate,
    mode2: tuple[DampedSinusoid, float] | None,
    vel_max: float,
    acc_max: float,
    warnings: list[str],
) -> tuple[MotionProfile, tuple[float, float, float]]:
    """Design the profile; lengthen it (in half periods) until it meets the limits, or refuse.

    A smooth profile first tries to cancel the measured second mode; if that alone breaks the
    limits it falls back to leaving the second mode unexcited, and says so.
    """
    period = 2.0 * math.pi / q.omega_rad_s
    if est.second_mode is not None:
        omega2, alpha2 = est.second_mode.omega_rad_s, max(est.second_mode.alpha_per_s, 0.0)
    else:
        omega2, alpha2 = CANTILEVER_OMEGA_RATIO * q.omega_rad_s, q.alpha_per_s
    first = half_periods if profile == "cosine" else 2
    step = 2 if profile == "cosine" else 1
    n = first
    while True:
        if profile == "cosine":
            prof = design_cosine(q, gamma, earliest, n)
        else:
            prof = design_smooth(q, gamma, earliest, 0.5 * n * period, omega2, alpha2, mode2=mode2)
        peaks = prof.peaks()
        _, v, a = peaks
        if v <= vel_max and a <= acc_max:
            if n != first:
                warnings.append(
                    f"profile: lengthened to {n} half periods ({prof.duration_s:.3f} s) to stay "
                    f"within the clamp limits (velocity {vel_max:g}, acceleration {acc_max:g})"
                )
            return prof, peaks
        if mode2 is not None:
            warnings.append(
                "profile: cancelling the measured second mode would need velocity "
                f"{v:.3g} and acceleration {a:.3g}; it is left unexcited instead"
            )
            mode2 = None
            continue
        if 0.5 * (n + step) > MAX_STRETCH_PERIODS:
            raise DampingError(
                "profile",
                f"the motion needs velocity {v:.3g} and acceleration {a:.3g}, beyond the clamp "
                f"limits ({vel_max:g}, {acc_max:g}) even stretched to {0.5 * n:g} periods",
            )
        n += step


def warm_up() -> None:
    """Compile (first run on a machine, about 3 s) or load the core's numba kernels.

    One plan on a synthetic two-mode window, so that no request pays for it.
    """
    t = np.arange(1500) * 1e-3
    w1, w2 = 2.0 * math.pi * 1.7, 2.0 * math.pi * 10.7
    moment = 0.02 * np.exp(-0.05 * t) * np.cos(w1 * t) + 0.002 * np.exp(-0.3 * t) * np.cos(w2 * t)
    wrench = np.zeros((t.size, 6))
    wrench[:, 4] = moment
    plan(t, wrench, Workpiece(0.53, 0.035), Geometry.build([0, 0, 1], [1, 0, 0], [0, 0, 0]))
