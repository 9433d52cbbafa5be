"""Without a robot model the bridge writes tool-frame offsets (MOVES, TRANS, ':'); the emulated
controller, with TOOL set to the sensor frame, moves the clamp along the planned trajectory."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from emulator.cell import Cell
from emulator.physics.workpieces import STEEL
from emulator.scenario import Scenario
from vplus_bridge.api.schemas import PlanRequest
from vplus_bridge.demo.emulated import request_for
from vplus_bridge.service import plan_from_arrays
from vplus_bridge.settings import Settings
from vplus_bridge.vplus.generator import _f, _row

TRAJECTORY_RMS = {"translation": 2e-4, "rotation": 1e-3}  # m, rad


@pytest.mark.parametrize(("model", "kind"), [("cantilever", "translation"), ("rotational", "rotation")])
def test_tool_frame_program_follows_the_plan(tmp_path, model: str, kind: str) -> None:
    sc = Scenario(strip=STEEL)
    cell = Cell(sc)
    cell.excite_deflection(0.06)
    cell.advance(1.7)
    t, w, _ = cell.wrench(0.5, cell.time_s)
    body = request_for(sc, model, "cosine")
    body.pop("robot")  # no robot model: the program moves relative to HERE
    body["earliest_start_s"] = cell.time_s + 0.05
    planned = plan_from_arrays(
        PlanRequest.model_validate(body), t, w, Settings(database_path=tmp_path / "p.sqlite3")
    )
    text = planned.program_text
    assert "MOVES pt[i]" in text and "start:TRANS(" in text and "#PPOINT" not in text
    motion = planned.response["motion"]
    assert motion["kind"] == kind
    assert cell.controller.load(text) == "."
    assert cell.controller.execute("damp1", [motion["start_s"] - cell.time_s]) == "."
    cell.advance(motion["end_s"] - cell.time_s + 0.1)
    assert cell.controller.status()["task_state"] == "done", cell.controller.log
    during = cell.truth(motion["start_s"], motion["end_s"])
    key = "clamp_u_m" if kind == "translation" else "clamp_theta_rad"
    planned_v = np.interp(during["t_s"], motion["trajectory"]["t_s"], motion["trajectory"]["value"])
    rms = float(np.sqrt(np.mean((during[key] - planned_v) ** 2)))
    assert rms <= TRAJECTORY_RMS[kind]
    assert np.max(np.abs(during[key])) == pytest.approx(np.max(np.abs(planned_v)), rel=0.05)


@given(
    st.lists(
        st.floats(min_value=-1e4, max_value=1e4, allow_nan=False) | st.sampled_from([-0.0, -4e-5, -5e-5]),
        min_size=1,
        max_size=8,
    )
)
def test_setpoint_rows_format_like_single_numbers(values: list[float]) -> None:
    """The one-call row formatter writes exactly what the per-number one does (no "-0.0000")."""
    row = _row(values)
    assert row == ", ".join(_f(v) for v in values)
    assert not any(tok == "-0.0000" for tok in row.split(", "))
