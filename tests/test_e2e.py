"""End to end over real HTTP: vplus-emulator serve + vplus-bridge serve, two processes.

The bridge drives the emulated cell through POST /v1/cells/{id}/damp; the emulator's ground
truth judges the result.
"""

from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import numpy as np
import pytest
from servers import free_port, running, wait_healthy

from vplus_bridge.demo.services import cell_config as _cell_config
from vplus_bridge.demo.services import serve_command

SMOOTH_MODE1 = 0.001  # of L
SMOOTH_TOTAL = 0.001  # of L: the bound, the whole tip
COSINE_MODE1 = 0.003  # of L: the first mode, which the cosine damps
COSINE_TOTAL = 0.003  # of L: the bound, the whole tip
TRAJECTORY_RMS_M = 2e-4
STRIPS = {"steel": (0.53, 0.035), "aluminium": (1.00, 0.080), "brass": (0.73, 0.118)}
EMU_URL_ENV = "VPLUS_E2E_EMULATOR_URL"
BRIDGE_URL_ENV = "VPLUS_E2E_BRIDGE_URL"


TOKEN = os.environ.get("VPLUS_E2E_TOKEN", "")
HEADERS = {"Authorization": f"Bearer {TOKEN}"} if TOKEN else {}


@pytest.fixture(scope="module")
def services(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, str]]:
    """Both services: the ones named by the environment (the compose stack), or local processes."""
    if os.environ.get(EMU_URL_ENV) and os.environ.get(BRIDGE_URL_ENV):
        emu, bridge = os.environ[EMU_URL_ENV], os.environ[BRIDGE_URL_ENV]
        for url in (emu, bridge):
            wait_healthy(url, float(os.environ.get("VPLUS_E2E_WAIT_S", "60")))
        yield emu, bridge
        return
    tmp = tmp_path_factory.mktemp("e2e")
    env = {"VPLUS_BRIDGE_DATABASE_PATH": str(tmp / "bridge.sqlite3")}
    with (
        running(["emulator.cli", "serve"], cwd=tmp) as emu,
        running(["vplus_bridge.cli", "serve"], env, tmp) as bridge,
    ):
        yield emu, bridge


def cell_config(emu: str, strip: str, model: str, profile: str) -> dict:
    return _cell_config(emu, *STRIPS[strip], model, profile)


def _skill(
    emu: str, bridge: str, strip: str, model: str, profile: str, seed: int = 0
) -> tuple[dict, dict, float]:
    with httpx.Client(timeout=120, headers=HEADERS) as c:
        c.post(emu + "/v1/scenario", json={"strip": {"name": strip}, "seed": seed}).raise_for_status()
        c.post(emu + "/v1/clock/advance", json={"seconds": 0.1})
        c.post(emu + "/v1/excite", json={"kind": "deflection", "tip_fraction": 0.10}).raise_for_status()
        cell_id = f"{strip}-{model}-{profile}"
        c.put(f"{bridge}/v1/cells/{cell_id}", json=cell_config(emu, strip, model, profile)).raise_for_status()
        r = c.post(f"{bridge}/v1/cells/{cell_id}/damp")
        assert r.status_code == 200, r.text
        result = r.json()
        motion = result["motion"]
        period = 1.0 / result["estimate"]["frequency_hz"]
        c.post(emu + "/v1/clock/advance", json={"seconds": 2 * period})
        truth = c.get(emu + "/v1/truth", params={"t0": motion["end_s"]}).json()
        during = c.get(emu + "/v1/truth", params={"t0": motion["start_s"], "t1": motion["end_s"]}).json()
    key = "clamp_u_m" if motion["kind"] == "translation" else "clamp_theta_rad"
    planned = np.interp(during["t_s"], motion["trajectory"]["t_s"], motion["trajectory"]["value"])
    rms = float(np.sqrt(np.mean((np.asarray(during[key]) - planned) ** 2)))
    return result, truth, rms


@pytest.mark.parametrize("strip", list(STRIPS))
def test_skill_damps_each_strip(services: tuple[str, str], strip: str) -> None:
    emu, bridge = services
    L = STRIPS[strip][0]
    result, truth, rms = _skill(emu, bridge, strip, "cantilever", "smooth")
    assert max(abs(x) for x in truth["tip_m"]) / L <= SMOOTH_TOTAL
    decay = np.exp(2 * np.pi * 0.005 * 2)  # the first mode's envelope two periods back, at the motion's end
    assert truth["mode_amplitudes_m"][0] * decay / L <= SMOOTH_MODE1
    assert rms <= TRAJECTORY_RMS_M
    assert set(result["phases"]) >= {"settle_s", "stream_s", "plan_wall_s", "motion_s", "skill_s"}
    assert 1.5 <= result["phases"]["skill_s"] <= 3.0
    assert result["after"]["signal_reduction"] < 0.05
    result, truth, rms = _skill(emu, bridge, strip, "cantilever", "cosine")
    assert truth["mode_amplitudes_m"][0] * decay / L <= COSINE_MODE1
    assert max(abs(x) for x in truth["tip_m"]) / L <= COSINE_TOTAL
    assert rms <= TRAJECTORY_RMS_M


@pytest.mark.parametrize("strip", list(STRIPS))
@pytest.mark.parametrize("model", ["translational", "rotational"])
def test_seed_models_through_the_cell(services: tuple[str, str], strip: str, model: str) -> None:
    emu, bridge = services
    result, truth, rms = _skill(emu, bridge, strip, model, "cosine")
    residual = max(abs(x) for x in truth["tip_m"]) / STRIPS[strip][0]
    assert 0.008 <= residual <= 0.025  # about the seed's 1.5-2 % of L: faithful, not better
    assert result["motion"]["kind"] == ("rotation" if model == "rotational" else "translation")
    assert rms <= (TRAJECTORY_RMS_M if model == "translational" else 1e-3)


def test_guard_refuses_to_move_from_the_wrong_pose(services: tuple[str, str]) -> None:
    emu, bridge = services
    with httpx.Client(timeout=60, headers=HEADERS) as c:
        c.post(emu + "/v1/scenario", json={"strip": {"name": "steel"}}).raise_for_status()
        c.post(emu + "/v1/excite", json={"kind": "deflection", "tip_fraction": 0.05})
        c.post(emu + "/v1/clock/advance", json={"seconds": 1.5})
        w = c.get(emu + "/v1/wrench", params={"t0": 0.5}).json()
        joints = c.get(emu + "/v1/robot").json()["joints_deg"]
        planned_for = [joints[0] + 1.0, *joints[1:]]  # one degree off on joint 1
        body = {
            "workpiece": {"length_m": 0.53, "mass_kg": 0.035},
            "wrench": {"t_s": w["t_s"], "samples": w["samples"]},
            "geometry": {"beam_axis": [0, 0, 1], "deflection_axis": [0, 1, 0], "clamp_point_m": [0, 0, 0.06]},
            "sensor_filter": {"kind": "jr3", "stage": 4},
            "robot": {
                "joints_deg": planned_for,
                "flange_to_sensor": {"xyz_m": [0, 0, 0.04], "rpy_deg": [0, 0, 0]},
            },
            "program_name": "guarded",
        }
        plan = c.post(bridge + "/v1/plans", json=body)
        assert plan.status_code == 201, plan.text
        text = c.get(bridge + plan.json()["vplus"]["url"]).text
        assert c.post(emu + "/v1/programs", json={"text": text}).json()["ok"]
        assert c.post(emu + "/v1/monitor", json={"command": "EXECUTE guarded(0)"}).json()["ok"]
        c.post(emu + "/v1/clock/advance", json={"seconds": 1.0})
        robot = c.get(emu + "/v1/robot").json()
    assert robot["joints_deg"] == pytest.approx(joints, abs=1e-9)
    assert any("not at the planned rest pose" in line for line in robot["log"])


def test_losing_the_controller_mid_skill(tmp_path: Path) -> None:
    port = free_port()
    emu = subprocess.Popen(serve_command("emulator.cli", port), cwd=tmp_path)
    emu_url = f"http://127.0.0.1:{port}"
    try:
        wait_healthy(emu_url, 60.0, emu)
        env = {"VPLUS_BRIDGE_DATABASE_PATH": str(tmp_path / "b.sqlite3")}
        with (
            running(["vplus_bridge.cli", "serve"], env, tmp_path) as bridge,
            httpx.Client(timeout=120, headers=HEADERS) as c,
        ):
            c.post(emu_url + "/v1/scenario", json={"strip": {"name": "aluminium"}}).raise_for_status()
            c.post(emu_url + "/v1/excite", json={"kind": "deflection", "tip_fraction": 0.1})
            config = cell_config(emu_url, "aluminium", "cantilever", "smooth")
            config["settle_s"] = 3.0  # a long settle: the kill lands inside the skill
            c.put(bridge + "/v1/cells/doomed", json=config).raise_for_status()
            box: dict[str, httpx.Response] = {}
            th = threading.Thread(
                target=lambda: box.setdefault("r", c.post(bridge + "/v1/cells/doomed/damp"))
            )
            th.start()
            time.sleep(0.4)
            emu.send_signal(signal.SIGKILL)
            th.join(timeout=60)
            r = box["r"]
            assert r.status_code == 502
            assert "controller" in r.json()["detail"] and "unreachable" in r.json()["detail"]
            assert c.get(bridge + "/v1/plans").json()["total"] == 0
    finally:
        if emu.poll() is None:
            emu.kill()
        emu.wait(timeout=10)
