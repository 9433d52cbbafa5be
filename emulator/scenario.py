"""A cell scenario: the workpiece, where it sits on the robot, the sensor and the robot's pose.

Default geometry (all vectors in the sensor frame): the sensor frame is the flange frame moved
0.04 m along the flange z axis; the strip leaves the gripper at ``clamp_point_m`` = (0, 0, 0.06)
along ``beam_axis`` = sensor +z; it bends along ``deflection_axis`` = sensor +y, so
a = b x d = sensor -x. At the default rest pose (0, 19.3117, -5.4094, 0, 76.0977, 0) deg the
flange points horizontally along base +x with its x axis down: the strip is horizontal, d is
horizontal (base +y) and a is vertical (base +z): gravity acts along the strip's stiff
direction, as in the seed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from emulator.physics.workpieces import STEEL, Strip

DEFAULT_REST_JOINTS_DEG = (0.0, 19.3117, -5.4094, 0.0, 76.0977, 0.0)


@dataclass
class Scenario:
    strip: Strip = STEEL
    joints_deg: tuple[float, ...] = DEFAULT_REST_JOINTS_DEG
    flange_to_sensor_xyz_m: tuple[float, float, float] = (0.0, 0.0, 0.04)
    flange_to_sensor_rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    clamp_point_m: tuple[float, float, float] = (0.0, 0.0, 0.06)
    beam_axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    deflection_axis: tuple[float, float, float] = (0.0, 1.0, 0.0)
    tool_mass_kg: float = 0.8  # gripper between sensor and clamp
    tool_com_m: tuple[float, float, float] = (0.0, 0.0, 0.03)
    filter_stage: int = 4  # what the wrench stream returns by default
    noise_sigma: tuple[float, ...] = (0.02, 0.02, 0.02, 0.0005, 0.0005, 0.0005)  # N, N m at 8 kHz
    offset: tuple[float, ...] = (0.3, -0.2, 0.5, 0.01, -0.02, 0.005)  # uncalibrated sensor
    full_scale: tuple[float, ...] = (100.0, 100.0, 200.0, 5.0, 5.0, 5.0)
    calibrated: bool = False  # tared without the workpiece: the static load is the strip alone
    seed: int = 0
    cycle_s: float = 0.016
    gravity_m_s2: float = 9.80665
    damping_ratio: float | None = None  # None: the seed's 30 s decay
    extra: dict[str, float] = field(default_factory=dict)
