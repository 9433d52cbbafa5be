"""Request and response models of the bridge API (the contract; extend, never break)."""

from __future__ import annotations

import base64
import binascii
import itertools
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
ModelName = Literal["cantilever", "rotational", "translational"]
ProfileName = Literal["smooth", "cosine"]
MotionKind = Literal["translation", "rotation"]
EstimatorName = Literal["fit", "extrema"]


class Strict(BaseModel):
    """Request models: unknown fields, NaN/inf, and numbers sent as strings or booleans are refused
    (``strict``: ``"0.53"`` or ``true`` is not a length or a force). Integer fields stay lax, so
    ``2.0`` is still 2 (a float-minded client's ``half_periods``); ``2.5`` is refused."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)


class WorkpieceIn(Strict):
    length_m: float | None = Field(default=None, gt=0.01, le=10.0, description="total length L (m)")
    mass_kg: float | None = Field(default=None, gt=0.0, le=50.0, description="total mass m (kg)")
    grip_length_m: float = Field(default=0.03, ge=0.0, le=1.0, description="length held in the gripper (m)")
    calibrated: bool = Field(default=False, description="sensor tared without the workpiece")

    @model_validator(mode="after")
    def _need_l_and_m(self) -> WorkpieceIn:
        if not self.calibrated and (self.length_m is None or self.mass_kg is None):
            raise ValueError("length_m and mass_kg are required unless calibrated is true")
        if self.length_m is not None and self.grip_length_m >= 0.5 * self.length_m:
            raise ValueError("grip_length_m must be less than half of length_m")
        return self


class WrenchIn(Strict):
    """One of: ``t0_s + sample_rate_hz + samples``, ``t_s + samples``, or
    ``t0_s + sample_rate_hz + encoding + data`` (little-endian float64 rows of 6, base64)."""

    t0_s: float | None = Field(default=None, ge=-1e9, le=1e9)
    sample_rate_hz: float | None = Field(default=None, gt=0.0, le=100_000.0)
    t_s: list[float] | None = None
    samples: list[list[float]] | None = Field(
        default=None, description="[[fx, fy, fz, mx, my, mz], ...] N, N m"
    )
    encoding: Literal["f64le-base64"] | None = None
    data: str | None = None

    @field_validator("samples")
    @classmethod
    def _six_wide(cls, v: list[list[float]] | None) -> list[list[float]] | None:
        if v is not None and set(map(len, v)) - {6}:  # C-speed check, then find the first bad row
            i, row = next((i, row) for i, row in enumerate(v) if len(row) != 6)
            raise ValueError(
                f"each sample must be [fx, fy, fz, mx, my, mz]; sample {i} has {len(row)} values"
            )
        return v

    @model_validator(mode="after")
    def _one_form(self) -> WrenchIn:
        if self.encoding is not None or self.data is not None:
            if self.encoding is None or self.data is None or self.samples is not None or self.t_s is not None:
                raise ValueError(
                    "the encoded form needs encoding, data, t0_s and sample_rate_hz (and no samples or t_s)"
                )
            if self.t0_s is None or self.sample_rate_hz is None:
                raise ValueError("the encoded form needs t0_s and sample_rate_hz")
        elif self.t_s is not None:
            if self.t0_s is not None or self.sample_rate_hz is not None:
                raise ValueError("give either t_s or t0_s with sample_rate_hz, not both")
            if self.samples is not None and len(self.t_s) != len(self.samples):
                raise ValueError(f"t_s has {len(self.t_s)} times for {len(self.samples)} samples")
        elif (self.t0_s is None) != (self.sample_rate_hz is None):
            raise ValueError("t0_s and sample_rate_hz go together")
        elif self.samples is not None and self.t0_s is None:
            raise ValueError("samples need their times: give t_s, or t0_s with sample_rate_hz")
        return self

    def sample_count(self) -> int:
        """How many samples the window holds (from the base64 length for the encoded form)."""
        if self.samples is not None:
            return len(self.samples)
        return len(self.data or "") * 3 // 4 // 48

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """Times (s) and samples (N, 6); raises ValueError with a readable reason."""
        if self.data is not None:
            try:
                raw = base64.b64decode(self.data, validate=True)
            except (binascii.Error, ValueError) as err:
                raise ValueError("data is not valid base64") from err
            if len(raw) % 48:
                raise ValueError(f"data holds {len(raw)} bytes, not a whole number of 6 x float64 rows")
            w = np.frombuffer(raw, dtype="<f8").reshape(-1, 6).astype(float)
        elif self.samples is not None:  # rows are six wide (validated): one flat pass
            flat = itertools.chain.from_iterable(self.samples)
            w = np.fromiter(flat, dtype=float, count=6 * len(self.samples)).reshape(-1, 6)
        else:
            raise ValueError("no samples")
        if self.t_s is not None:
            t = np.asarray(self.t_s, dtype=float)
        elif self.t0_s is not None and self.sample_rate_hz is not None:
            t = self.t0_s + np.arange(w.shape[0]) / self.sample_rate_hz
        else:
            raise ValueError("samples need their times: give t_s, or t0_s with sample_rate_hz")
        return t, w


class GeometryIn(Strict):
    beam_axis: Vec3 = Field(default=[0.0, 0.0, 1.0], description="unit, clamp toward free end, sensor frame")
    deflection_axis: Vec3 | None = Field(
        default=None, description="unit, perpendicular to beam_axis; estimated if null"
    )
    clamp_point_m: Vec3 = Field(
        default=[0.0, 0.0, 0.0], description="where the free length begins, sensor frame (m)"
    )
    signal: Literal["moment", "force"] = "moment"


class FilterNone(Strict):
    kind: Literal["none"] = "none"


class FilterDelay(Strict):
    kind: Literal["delay"]
    delay_s: float = Field(ge=0.0, le=5.0)


class FilterJR3(Strict):
    kind: Literal["jr3"]
    stage: int = Field(ge=0, le=6, strict=False)


class FilterIIR(Strict):
    kind: Literal["iir"]
    b: list[float] = Field(min_length=1, max_length=64)
    a: list[float] = Field(min_length=1, max_length=64)
    sample_rate_hz: float = Field(gt=0.0, le=100_000.0)


SensorFilterIn = Annotated[FilterNone | FilterDelay | FilterJR3 | FilterIIR, Field(discriminator="kind")]


class FlangeToSensor(Strict):
    xyz_m: Vec3 = Field(default=[0.0, 0.0, 0.0])
    rpy_deg: Vec3 = Field(default=[0.0, 0.0, 0.0], description="roll, pitch, yaw about fixed X, Y, Z (deg)")


class RobotIn(Strict):
    joints_deg: Annotated[list[float], Field(min_length=6, max_length=6)] = Field(
        description="RX130 joints at rest (deg, DH-model convention, see README)"
    )
    flange_to_sensor: FlangeToSensor = Field(default_factory=FlangeToSensor)
    cycle_s: float = Field(default=0.016, ge=0.001, le=0.1)


class PlanOptions(Strict):
    """What a plan request and a cell share: the workpiece and how to plan for it."""

    workpiece: WorkpieceIn
    model: ModelName = "cantilever"
    half_periods: int = Field(default=2, ge=1, le=16, strict=False)
    profile: ProfileName = "smooth"
    motion_kind: MotionKind | None = None
    estimator: EstimatorName = "fit"
    geometry: GeometryIn = Field(default_factory=GeometryIn)
    sensor_filter: SensorFilterIn = Field(default_factory=FilterNone)
    program_name: str = Field(default="damp1", min_length=1, max_length=64)


class PlanRequest(PlanOptions):
    wrench: WrenchIn
    earliest_start_s: float | None = Field(default=None, ge=-1e9, le=1e9)
    robot: RobotIn | None = None
    wrench_wide: WrenchIn | None = Field(
        default=None,
        description="optional: the same window through a wider filter (e.g. JR3 filter 0), for the second mode",
    )
    sensor_filter_wide: SensorFilterIn = Field(
        default_factory=FilterNone, description="the filter of wrench_wide"
    )


class ValueUnit(BaseModel):
    value: float
    unit: str


class EstimateOut(BaseModel):
    frequency_hz: float
    omega_rad_s: float
    decay_per_s: float
    damping_ratio: float
    offset: float
    signal_amplitude: float
    amplitude: ValueUnit
    stiffness: ValueUnit
    reference_time_s: float
    deflection_axis: list[float]
    quality: dict[str, Any]
    method: str | None = None
    phase_rad: float | None = None
    uncertainty: dict[str, float] | None = None
    second_mode: dict[str, Any] | None = None
    sensed_workpiece: dict[str, Any] | None = None


class TrajectoryOut(BaseModel):
    t_s: list[float]
    value: list[float]


class MotionOut(BaseModel):
    model: str
    profile: str
    kind: MotionKind
    axis: list[float]
    amplitude: float
    phase_rad: float
    start_s: float
    end_s: float
    half_periods: int
    trajectory: TrajectoryOut
    unit: str | None = None
    peak_velocity: float | None = None
    peak_acceleration: float | None = None
    clamp_point_m: list[float] | None = None


class VplusOut(BaseModel):
    program_name: str
    text: str
    url: str


class JointSetpointsOut(BaseModel):
    cycle_s: float
    t_s: list[float]
    joints_deg: list[list[float]]
    max_joint_speed_deg_s: list[float]


class PlanResponse(BaseModel):
    id: str
    estimate: EstimateOut
    motion: MotionOut
    vplus: VplusOut
    joint_setpoints: JointSetpointsOut | None
    warnings: list[str]
    created_at: str | None = None


class PlanSummary(BaseModel):
    id: str
    created_at: str
    program_name: str


class PlanList(BaseModel):
    total: int
    limit: int
    offset: int
    items: list[PlanSummary]


class CellRobotIn(Strict):
    flange_to_sensor: FlangeToSensor = Field(default_factory=FlangeToSensor)
    cycle_s: float = Field(default=0.016, ge=0.001, le=0.1)


class CellConfig(PlanOptions):
    """A robot cell the skill runs against (the joints are read from its controller)."""

    controller_url: str = Field(
        min_length=8,
        max_length=500,
        pattern=r"^https?://[A-Za-z0-9._~\-\[\]:]+(/[A-Za-z0-9._~\-/]*)?$",
        description="e.g. http://127.0.0.1:8100 (the emulator)",
    )
    controller_kind: Literal["emulator"] = "emulator"
    robot: CellRobotIn = Field(default_factory=CellRobotIn)
    settle_s: float = Field(
        default=0.5, ge=0.0, le=10.0, description="wait after the last motion (seed: 0.5 s)"
    )
    max_window_s: float = Field(default=3.0, gt=0.1, le=30.0)
    rate_hz: float = Field(default=1000.0, ge=50.0, le=8000.0)


class DampOverrides(Strict):
    """Optional per-run overrides of the cell's configuration."""

    model: ModelName | None = None
    profile: ProfileName | None = None
    estimator: EstimatorName | None = None
    motion_kind: MotionKind | None = None
