"""Wrench geometry in the sensor frame: the scalar signal, the deflection axis, the weight.

Frames and signs (all vectors in the sensor frame):
- samples are ``(Fx, Fy, Fz, Mx, My, Mz)``, the load the workpiece applies to the sensor (N, N m);
- ``b``: beam axis, unit, from the clamp toward the free end; ``d``: deflection axis, unit,
  perpendicular to b; ``a = b x d``; ``c``: clamp point (where the free length begins), m;
- the moment at the clamp is ``M_c = M - c x F``; the scalar signal is ``M_c . a`` (default) or
  ``F . d``. Both are positive when the strip is deflected toward +d;
- positive deflection is toward +d; positive rotation is about +a and moves the free end toward +d.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vplus_bridge.core.errors import DampingError

FloatArray = NDArray[np.float64]
GRAVITY_M_S2 = 9.80665
AXIS_TOLERANCE = 1e-6


def unit(v: ArrayLike, field: str) -> FloatArray:
    """Check a 3-vector is unit length (to ``AXIS_TOLERANCE``) and return it as an array."""
    x = np.asarray(v, dtype=float)
    if x.shape != (3,) or not np.all(np.isfinite(x)):
        raise DampingError(field, "must be three finite numbers")
    norm = float(np.linalg.norm(x))
    if abs(norm - 1.0) > AXIS_TOLERANCE:
        raise DampingError(field, f"must be a unit vector (its norm is {norm:.6g})")
    return x / norm


@dataclass(frozen=True)
class Geometry:
    beam_axis: FloatArray
    deflection_axis: FloatArray | None
    clamp_point_m: FloatArray
    signal: str = "moment"

    @classmethod
    def build(
        cls,
        beam_axis: ArrayLike,
        deflection_axis: ArrayLike | None,
        clamp_point_m: ArrayLike,
        signal: str = "moment",
    ) -> Geometry:
        b = unit(beam_axis, "geometry.beam_axis")
        d = None
        if deflection_axis is not None:
            d = unit(deflection_axis, "geometry.deflection_axis")
            if abs(float(b @ d)) > AXIS_TOLERANCE:
                raise DampingError(
                    "geometry.deflection_axis",
                    f"must be perpendicular to beam_axis (b . d = {float(b @ d):.3g})",
                )
        c = np.asarray(clamp_point_m, dtype=float)
        if c.shape != (3,) or not np.all(np.isfinite(c)) or float(np.linalg.norm(c)) > 2.0:
            raise DampingError("geometry.clamp_point_m", "must be three finite numbers within 2 m")
        if signal not in ("moment", "force"):
            raise DampingError("geometry.signal", "must be 'moment' or 'force'")
        return cls(b, d, c, signal)


def cross3(u: FloatArray, v: FloatArray) -> FloatArray:
    """``u x v`` for two 3-vectors (``np.cross`` costs ten times more for one pair)."""
    return np.array(
        [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]], dtype=float
    )


def check_wrench(samples: ArrayLike, field: str = "wrench.samples") -> FloatArray:
    w = np.asarray(samples, dtype=float)
    if w.ndim != 2 or w.shape[1] != 6:
        raise DampingError(field, f"each sample must be [fx, fy, fz, mx, my, mz]; got shape {w.shape}")
    bad = ~np.isfinite(w)
    if bad.any():
        row = int(np.argmax(bad.any(axis=1)))
        raise DampingError(field, f"non-finite value in sample {row}")
    return w


def clamp_moment(wrench: FloatArray, clamp_point_m: FloatArray) -> FloatArray:
    """``M_c = M - c x F`` for every sample, shape (N, 3)."""
    return wrench[:, 3:] - np.cross(clamp_point_m, wrench[:, :3])


def estimate_deflection_axis(wrench: FloatArray, geometry: Geometry) -> tuple[FloatArray, float]:
    """Deflection axis d from the oscillating part of the wrench, and how planar it is (0..1).

    The oscillating moment at the clamp lies along a = b x d and the oscillating force along d:
    the principal direction (perpendicular to b) of their fluctuations gives d up to sign. The
    sign is chosen so that d's largest component is positive.
    """
    b = geometry.beam_axis
    vec = clamp_moment(wrench, geometry.clamp_point_m) if geometry.signal == "moment" else wrench[:, :3]
    fluct = vec - vec.mean(axis=0)
    fluct = fluct - np.outer(fluct @ b, b)
    _, sv, vt = np.linalg.svd(fluct, full_matrices=False)
    if sv[0] == 0.0:
        raise DampingError("geometry.deflection_axis", "no oscillating moment or force to find it from")
    axis = vt[0] - (vt[0] @ b) * b
    axis /= np.linalg.norm(axis)
    d = cross3(axis, b) if geometry.signal == "moment" else axis
    d /= np.linalg.norm(d)
    if d[int(np.argmax(np.abs(d)))] < 0:
        d = -d
    planarity = float(1.0 - (sv[1] / sv[0]) ** 2) if sv.size > 1 else 1.0
    return d, planarity


def scalar_signal(wrench: FloatArray, geometry: Geometry, d: FloatArray) -> FloatArray:
    """The scalar the estimators work on: ``M_c . a`` (N m) or ``F . d`` (N)."""
    if geometry.signal == "moment":
        # (M - c x F) . a = M . a - F . (a x c): one product with a 6-vector
        a = cross3(geometry.beam_axis, d)
        return np.asarray(wrench @ np.concatenate([-cross3(a, geometry.clamp_point_m), a]), dtype=float)
    return np.asarray(wrench[:, :3] @ d, dtype=float)


@dataclass(frozen=True)
class SensedWorkpiece:
    """Mass, centre of gravity and length of a uniform strip from a tared sensor's static load."""

    mass_kg: float
    centre_of_gravity_m: FloatArray
    length_m: float


def workpiece_from_static(
    force_n: FloatArray, moment_nm: FloatArray, geometry: Geometry, grip_length_m: float
) -> SensedWorkpiece:
    """``m = |F| / g``; the CoG from ``M = r x F``; ``L`` for a uniform strip with its held part.

    ``r`` is only known up to a component along F; gravity is perpendicular to the strip, so the
    component along b is the distance of the CoG from the clamp, ``L / 2 - grip``.
    """
    fmag = float(np.linalg.norm(force_n))
    if fmag < 1e-4:
        raise DampingError(
            "workpiece.calibrated",
            "the static force is zero: is the sensor really tared without the workpiece?",
        )
    r_perp = cross3(force_n, moment_nm) / fmag**2
    along = float((r_perp - geometry.clamp_point_m) @ geometry.beam_axis)
    length = 2.0 * (along + grip_length_m)
    if not (0.01 <= length <= 10.0) or not math.isfinite(length):
        raise DampingError(
            "workpiece.calibrated",
            f"the static moment puts the centre of gravity {along:.3f} m from the clamp: "
            "not a strip held at its end along beam_axis",
        )
    return SensedWorkpiece(fmag / GRAVITY_M_S2, r_perp, length)
