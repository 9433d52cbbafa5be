"""The emulator service over HTTP (TestClient) and the console script over real HTTP."""

from __future__ import annotations

import numpy as np
import pytest
from fastapi.testclient import TestClient
from servers import running

from emulator.server.app import create_app


@pytest.fixture
def emu() -> TestClient:
    with TestClient(create_app()) as c:
        yield c


def _excited(c: TestClient, seed: int = 0) -> dict:
    sc = c.post("/v1/scenario", json={"strip": {"name": "brass"}, "seed": seed}).json()
    c.post("/v1/excite", json={"kind": "deflection", "tip_fraction": 0.08})
    c.post("/v1/clock/advance", json={"seconds": 1.0})
    return sc


def test_scenario_stream_and_truth(emu: TestClient) -> None:
    sc = _excited(emu)
    assert sc["natural_frequencies_hz"][0] == pytest.approx(2.319, rel=0.01)
    w = emu.get("/v1/wrench", params={"t0": 0.2, "rate_hz": 1000}).json()
    assert len(w["t_s"]) == 801 and w["filter_stage"] == 4 and not w["saturated"]
    assert np.diff(w["t_s"]) == pytest.approx(np.full(800, 1e-3))
    binary = emu.get("/v1/wrench", params={"t0": 0.2, "format": "f64"}).content
    rows = np.frombuffer(binary, dtype="<f8").reshape(-1, 7)
    assert rows[:, 1:] == pytest.approx(np.asarray(w["samples"]))
    truth = emu.get("/v1/truth", params={"t0": 0.0}).json()
    assert max(abs(x) for x in truth["tip_m"]) == pytest.approx(0.08 * 0.73, rel=0.02)
    raw = emu.get("/v1/wrench", params={"t0": 0.2, "raw": True}).json()
    assert raw["filter_stage"] == 0


def test_deterministic_for_a_seed(emu: TestClient) -> None:
    _excited(emu, seed=3)
    a = emu.get("/v1/wrench", params={"t0": 0.0, "raw": True}).json()["samples"]
    _excited(emu, seed=3)
    b = emu.get("/v1/wrench", params={"t0": 0.0, "raw": True}).json()["samples"]
    _excited(emu, seed=4)
    c = emu.get("/v1/wrench", params={"t0": 0.0, "raw": True}).json()["samples"]
    assert a == b and a != c


def test_programs_and_monitor(emu: TestClient) -> None:
    emu.post("/v1/scenario", json={})
    bad = emu.post("/v1/programs", json={"text": ".PROGRAM p()\n    FROB\n.END\n"}).json()
    assert not bad["ok"] and bad["reply"] == "*Unknown instruction FROB* (program p, line 2)"
    good = emu.post(
        "/v1/programs",
        json={
            "text": ".PROGRAM hop(dj)\n    MOVE #PPOINT(dj, 19.3117, -5.4094, 0, 76.0977, 0)\n    BREAK\n.END\n"
        },
    )
    assert good.json()["ok"]
    assert emu.post("/v1/monitor", json={"command": "EXECUTE hop(3)"}).json()["ok"]
    emu.post("/v1/clock/advance", json={"seconds": 1.0})
    robot = emu.get("/v1/robot").json()
    assert robot["joints_deg"][0] == pytest.approx(3.0) and robot["task_state"] == "done"
    assert emu.post("/v1/monitor", json={"command": "WHERE"}).json()["reply"].startswith("3.000")
    r = emu.post("/v1/excite", json={"kind": "motion", "joints_deg": [0, 19.3117, -5.4094, 0, 200, 0]}).json()
    assert not r["ok"] and "out of range" in r["reply"]


def test_bad_scenarios_are_refused(emu: TestClient) -> None:
    assert emu.post("/v1/scenario", json={"strip": {"name": "wood"}}).status_code == 422
    assert emu.post("/v1/scenario", json={"beam_axis": [0, 0, 2]}).status_code == 422
    assert emu.post("/v1/scenario", json={"joints_deg": [0, 0, 0, 0, 200, 0]}).status_code == 422
    custom = {
        "name": "hose",
        "length_m": 0.6,
        "width_m": 0.02,
        "thickness_m": 0.003,
        "mass_kg": 0.1,
        "youngs_pa": 2e9,
    }
    assert emu.post("/v1/scenario", json={"strip": custom}).status_code == 200


def test_console_script_serves(tmp_path) -> None:
    import httpx

    with running(["emulator.cli", "serve"], cwd=tmp_path) as url:
        assert httpx.get(url + "/healthz").json()["status"] == "ok"
        assert httpx.post(url + "/v1/clock/advance", json={"seconds": 0.1}).json()["time_s"] == pytest.approx(
            0.1
        )
