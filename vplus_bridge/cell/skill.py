"""The damping skill against a controller: settle, stream, plan, load, execute, observe.

Phases and their timing are reported (controller clock for the robot's phases, wall clock for
the bridge's own work). Nothing is stored here: the caller stores the plan only once the whole
skill has run, so a controller lost mid-skill leaves no half-stored plan.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vplus_bridge.api.routers.streams import readiness
from vplus_bridge.api.schemas import PlanRequest
from vplus_bridge.cell.client import ControllerClient, ControllerError
from vplus_bridge.core.errors import DampingError
from vplus_bridge.core.geometry import Geometry, scalar_signal
from vplus_bridge.service import PlannedProgram, plan_from_arrays, sensor_filter_of
from vplus_bridge.settings import Settings

#: How far the window grows per look (controller time) until the estimate is reliable.
STREAM_STEP_S = 0.05
#: The skill's fit waits for 2.5 periods (the streaming endpoint's default is one): the
#: adjustment then lands within 0.1 % (smooth) / 0.3 % (cosine) of L for the seed's strips,
#: for ~0.5 s more skill time.
SKILL_FIT_PERIODS = 2.5


@dataclass
class SkillResult:
    planned: PlannedProgram
    phases: dict[str, float] = field(default_factory=dict)
    after: dict[str, Any] = field(default_factory=dict)
    replies: dict[str, str] = field(default_factory=dict)


def run_skill(
    client: ControllerClient,
    req_template: dict[str, Any],
    settings: Settings,
    settle_s: float = 0.5,
    max_window_s: float = 3.0,
    rate_hz: float = 1000.0,
    observe_periods: float = 2.0,
    use_wide: bool = True,
) -> SkillResult:
    """Run the skill right after a robot motion; raises ControllerError or DampingError."""
    phases: dict[str, float] = {}
    setter = getattr(client, "phase", None)

    def phase(name: str) -> None:
        if setter is not None:
            client.phase = name  # type: ignore[attr-defined]

    phase("settle")
    t_start = client.time_s()
    t_window = client.wait(settle_s)
    phases["settle_s"] = t_window - t_start

    phase("stream")
    req_body = dict(req_template)
    req_body["wrench"] = {}
    req_body.setdefault("robot", {})
    joints = client.joints_deg()
    req_body["robot"] = {**req_body["robot"], "joints_deg": joints}
    req = PlanRequest.model_validate(req_body)
    now = t_window
    est = None
    t = w = np.zeros(0)
    wall_plan = 0.0
    while True:
        now = client.wait(STREAM_STEP_S)
        t, w = client.read_wrench(t_window, now, rate_hz)
        if t.size >= 16:
            w0 = time.perf_counter()
            est, _, _ = readiness(req, t, w, SKILL_FIT_PERIODS)
            wall_plan += time.perf_counter() - w0
            if est is not None:
                break
        if now - t_window > max_window_s:
            raise DampingError("wrench", f"no reliable estimate after {max_window_s:g} s of streaming")
    phases["stream_s"] = now - t_window

    phase("plan")
    req = req.model_copy(update={"earliest_start_s": now + settings.controller_latency_s})
    # The JR3 gives every filter at once: filter 0 shows the second mode that filter 4 hides.
    wide = client.read_wrench(t_window, now, rate_hz, raw=True) if use_wide else None
    w0 = time.perf_counter()
    planned = plan_from_arrays(req, t, w, settings, est, wide)
    phases["plan_wall_s"] = wall_plan + time.perf_counter() - w0
    motion = planned.response["motion"]

    phase("load")
    replies = {"load": client.load_program(planned.program_text)}
    if replies["load"] != ".":
        raise ControllerError("load", f"the controller refused the program: {replies['load']}")
    t_exec = client.time_s()
    wait = motion["start_s"] - t_exec
    if wait < 0:
        raise ControllerError(
            "execute",
            f"the plan reached the controller {-wait:.3f} s after its start time; raise controller_latency_s",
        )
    phase("execute")
    replies["execute"] = client.execute(req.program_name, [wait])
    if replies["execute"] != ".":
        raise ControllerError("execute", f"EXECUTE failed: {replies['execute']}")
    phases["to_motion_s"] = motion["start_s"] - now

    phase("motion")
    period = 1.0 / planned.response["estimate"]["frequency_hz"]
    t_end = client.wait(motion["end_s"] - client.time_s())
    phases["motion_s"] = motion["end_s"] - motion["start_s"]
    robot_status = client.status()
    if robot_status.get("error"):
        raise ControllerError("motion", f"the program stopped with {robot_status['error']}")

    phase("observe")
    # the sensor filter still shows the motion's own loads for its settling time: skip it
    settle_filter = sensor_filter_of(req).settle_time_s()
    t_obs = client.wait(settle_filter + observe_periods * period)
    ta, wa = client.read_wrench(t_end + settle_filter, t_obs, rate_hz)
    phases["observe_s"] = t_obs - t_end
    phases["skill_s"] = motion["end_s"] - t_start
    g = req.geometry
    geometry = Geometry.build(g.beam_axis, g.deflection_axis, g.clamp_point_m, g.signal)
    d = np.asarray(planned.response["estimate"]["deflection_axis"])  # the axis the plan used
    signal = scalar_signal(wa, geometry, d) if ta.size else np.zeros(0)
    after = {
        "t0_s": float(ta[0]) if ta.size else t_end,
        "t1_s": float(ta[-1]) if ta.size else t_obs,
        "samples": int(ta.size),
        "signal_peak_to_peak": float(np.ptp(signal)) if signal.size else 0.0,
        "signal_std": float(np.std(signal)) if signal.size else 0.0,
        "task": robot_status.get("task_state"),
    }
    before = planned.response["estimate"]["signal_amplitude"]
    after["signal_reduction"] = float(after["signal_peak_to_peak"] / (2 * before)) if before else math.nan
    return SkillResult(planned, phases, after, replies)
