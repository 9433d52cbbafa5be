"""Shared helpers for the API tests: a realistic wrench window and request bodies."""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.signal import lfilter

from emulator.physics.beam import StripBeam, StripProperties, decay_damping_ratio

REST_JOINTS = [10.0, 30.0, 60.0, 5.0, -60.0, 20.0]


def steel_window(
    seconds: float = 1.5,
    noise: float = 0.005,
    seed: int = 0,
    rate: float = 1000.0,
    lowpass: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The FE steel strip after a release from 10 % of L, sampled at ``rate`` from t = 0.5 s.

    ``lowpass`` = (b, a) filters the load from the release on (as a sensor filter would).
    """
    ei = 200e9 * 0.018 * 0.0005**3 / 12.0
    props = StripProperties(0.50, 0.035 / 0.53, ei)
    probe = StripBeam(props, [0.0] * 6)
    beam = StripBeam(props, [decay_damping_ratio(float(probe.omega_n[0]), 0.1, 0.02, 30.0)] * 6)
    beam.reset(0.053)
    dt = 1.0 / rate
    skip = round(0.5 * rate)
    n = round(seconds * rate)
    history = np.zeros((skip + n, 6))
    for i in range(skip + n):
        beam.step(dt, 0.0, 0.0)
        history[i, 0], history[i, 4] = beam.load_on_clamp()
    if lowpass is not None:
        history = lfilter(lowpass[0], lowpass[1], history, axis=0)
    rng = np.random.default_rng(seed)
    t = 0.5 + dt * np.arange(n)
    w = history[skip:].copy()
    w[:, 4] += rng.normal(0.0, noise * np.max(np.abs(w[:, 4])), n)
    w[:, 0] += rng.normal(0.0, noise * np.max(np.abs(w[:, 0])), n)
    w[:, 2] += 0.4  # uncalibrated offsets
    return t, w


def body(t: np.ndarray, w: np.ndarray, **extra: Any) -> dict[str, Any]:
    b: dict[str, Any] = {
        "workpiece": {"length_m": 0.53, "mass_kg": 0.035, "grip_length_m": 0.03},
        "wrench": {"t0_s": float(t[0]), "sample_rate_hz": 1.0 / float(t[1] - t[0]), "samples": w.tolist()},
        "geometry": {"beam_axis": [0, 0, 1], "deflection_axis": [1, 0, 0], "clamp_point_m": [0, 0, 0]},
    }
    b.update(extra)
    return b


def robot(joints: list[float] | None = None) -> dict[str, Any]:
    return {
        "joints_deg": joints or REST_JOINTS,
        "flange_to_sensor": {"xyz_m": [0, 0, 0.04], "rpy_deg": [0, 0, 0]},
    }
