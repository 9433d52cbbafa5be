"""Request and response models of the emulator API."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Vec6 = Annotated[list[float], Field(min_length=6, max_length=6)]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class StripIn(Strict):
    """A library strip by name, or a user-defined uniform strip (SI units)."""

    name: str = Field(default="steel", min_length=1, max_length=40)
    length_m: float | None = Field(default=None, gt=0.05, le=5.0)
    width_m: float | None = Field(default=None, gt=0.0, le=0.5)
    thickness_m: float | None = Field(default=None, gt=0.0, le=0.05)
    mass_kg: float | None = Field(default=None, gt=0.0, le=20.0)
    youngs_pa: float | None = Field(default=None, gt=1e8, le=1e12)
    grip_m: float = Field(default=0.03, ge=0.0, le=0.5)


class ScenarioIn(Strict):
    strip: StripIn = Field(default_factory=StripIn)
    joints_deg: Vec6 | None = None
    flange_to_sensor_xyz_m: Vec3 = Field(default=[0.0, 0.0, 0.04])
    flange_to_sensor_rpy_deg: Vec3 = Field(default=[0.0, 0.0, 0.0])
    clamp_point_m: Vec3 = Field(default=[0.0, 0.0, 0.06])
    beam_axis: Vec3 = Field(default=[0.0, 0.0, 1.0])
    deflection_axis: Vec3 = Field(default=[0.0, 1.0, 0.0])
    filter_stage: int = Field(default=4, ge=0, le=6)
    noise_sigma: Vec6 | None = None
    offset: Vec6 | None = None
    full_scale: Vec6 | None = None
    calibrated: bool = False
    seed: int = Field(default=0, ge=0, le=2**31)
    cycle_s: float = Field(default=0.016, ge=0.001, le=0.1)
    damping_ratio: float | None = Field(default=None, ge=0.0, le=0.5)
    tool_mass_kg: float = Field(default=0.8, ge=0.0, le=20.0)


class ExciteIn(Strict):
    kind: Literal["deflection", "motion"]
    tip_fraction: float = Field(default=0.1, ge=-0.3, le=0.3, description="deflection: tip / L toward +d")
    joints_deg: Vec6 | None = Field(default=None, description="motion: joint targets (deg)")
    speed_pct: float = Field(default=100.0, gt=0.0, le=100.0)


class AdvanceIn(Strict):
    seconds: float = Field(gt=0.0, le=600.0)
    realtime: float | None = Field(default=None, gt=0.0, le=100.0, description="1 = wall-clock speed")


class MonitorIn(Strict):
    command: str = Field(min_length=1, max_length=10_000)


class ProgramIn(Strict):
    text: str = Field(min_length=1, max_length=2_000_000)


class MonitorOut(BaseModel):
    reply: str
    ok: bool
    time_s: float
