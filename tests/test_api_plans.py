"""POST/GET /v1/plans, the program download, errors, limits, auth and persistence."""

from __future__ import annotations

import base64
import json
import math
import threading
from pathlib import Path

import numpy as np
import pytest
from api_support import REST_JOINTS, body, robot, steel_window
from fastapi.testclient import TestClient

from vplus_bridge.api.schemas import PlanResponse
from vplus_bridge.app import create_app
from vplus_bridge.robot.rx130 import forward
from vplus_bridge.robot.transforms import from_rpy
from vplus_bridge.settings import Settings

T, W = steel_window()
FREQ_TOL = 0.01  # relative, against the FE strip's first mode (1.687 Hz)
STEEL_F1_HZ = 1.6866


def test_health_and_docs(client: TestClient) -> None:
    assert client.get("/healthz").json()["status"] == "ok"
    spec = client.get("/openapi.json").json()
    assert "/v1/plans" in spec["paths"] and "/v1/plans/{plan_id}/program.v2" in spec["paths"]
    assert client.get("/docs").status_code == 200


def test_create_get_list_download(client: TestClient) -> None:
    r = client.post("/v1/plans", json=body(T, W, robot=robot(), program_name="damp.steel_1"))
    assert r.status_code == 201, r.text
    plan = r.json()
    est, motion = plan["estimate"], plan["motion"]
    assert est["frequency_hz"] == pytest.approx(STEEL_F1_HZ, rel=FREQ_TOL)
    assert est["omega_rad_s"] == pytest.approx(2 * math.pi * est["frequency_hz"])
    assert est["amplitude"]["unit"] == "m" and est["stiffness"]["unit"] == "N/m"
    assert est["deflection_axis"] == [1.0, 0.0, 0.0]
    assert (
        motion["kind"] == "translation" and motion["profile"] == "smooth" and motion["model"] == "cantilever"
    )
    assert motion["start_s"] == pytest.approx(T[-1] + 0.05)  # default controller latency
    traj = motion["trajectory"]
    assert traj["t_s"][0] == motion["start_s"] and traj["t_s"][-1] == pytest.approx(motion["end_s"])
    assert plan["vplus"]["url"] == f"/v1/plans/{plan['id']}/program.v2"
    assert plan["vplus"]["text"].startswith(".PROGRAM damp.steel_1(wait)\n")
    js = plan["joint_setpoints"]
    assert len(js["joints_deg"]) == len(traj["t_s"]) and js["t_s"] == traj["t_s"]
    assert js["joints_deg"][0] == pytest.approx(REST_JOINTS, abs=1e-9)
    assert len(js["max_joint_speed_deg_s"]) == 6

    got = client.get(f"/v1/plans/{plan['id']}").json()
    assert got == plan
    listing = client.get("/v1/plans", params={"limit": 10, "offset": 0}).json()
    assert listing["total"] == 1 and listing["items"][0]["id"] == plan["id"]

    dl = client.get(plan["vplus"]["url"])
    assert dl.status_code == 200
    assert dl.headers["content-type"].startswith("text/plain")
    assert dl.headers["content-disposition"] == "attachment; filename=damp.steel_1.v2"
    text = dl.content.decode("ascii")
    assert "\r\n" in text and "\n" not in text.replace("\r\n", "")
    assert text.endswith(".END\r\n")
    assert text.replace("\r\n", "\n") == plan["vplus"]["text"]


def test_setpoints_reproduce_the_clamp_trajectory(client: TestClient) -> None:
    """FK of every setpoint puts the clamp on the planned trajectory (0.01 mm, 0.001 deg)."""
    for model, kind in (("cantilever", "translation"), ("rotational", "rotation")):
        req = body(T, W, robot=robot(), model=model, profile="cosine")
        req["geometry"]["clamp_point_m"] = [0.0, 0.0, 0.05]
        plan = client.post("/v1/plans", json=req).json()
        fts = from_rpy([0, 0, 0.04], [0, 0, 0])
        c = np.array([0.0, 0.0, 0.05])
        rest = forward(REST_JOINTS) @ fts
        axis = np.array(plan["motion"]["axis"])
        assert plan["motion"]["kind"] == kind
        for q, v in zip(
            plan["joint_setpoints"]["joints_deg"], plan["motion"]["trajectory"]["value"], strict=True
        ):
            pose = forward(q) @ fts
            clamp = pose[:3, :3] @ c + pose[:3, 3]
            rest_clamp = rest[:3, :3] @ c + rest[:3, 3]
            if kind == "translation":
                expected = rest_clamp + rest[:3, :3] @ axis * v
                assert np.linalg.norm(clamp - expected) < 1e-5
                angle = math.acos(min(1.0, (np.trace(rest[:3, :3].T @ pose[:3, :3]) - 1) / 2))
                assert math.degrees(angle) < 1e-3
            else:
                assert np.linalg.norm(clamp - rest_clamp) < 1e-5  # rotation about the clamp point
                rel = rest[:3, :3].T @ pose[:3, :3]
                angle = math.atan2(
                    float(
                        axis @ np.array([rel[2, 1] - rel[1, 2], rel[0, 2] - rel[2, 0], rel[1, 0] - rel[0, 1]])
                    )
                    / 2,
                    (np.trace(rel) - 1) / 2,
                )
                assert math.degrees(abs(angle - v)) < 1e-3


def test_wrench_forms_agree(client: TestClient) -> None:
    base = client.post("/v1/plans", json=body(T, W)).json()
    explicit = body(T, W)
    explicit["wrench"] = {"t_s": T.tolist(), "samples": W.tolist()}
    encoded = body(T, W)
    encoded["wrench"] = {
        "t0_s": float(T[0]),
        "sample_rate_hz": 1000.0,
        "encoding": "f64le-base64",
        "data": base64.b64encode(W.astype("<f8").tobytes()).decode(),
    }
    for other in (explicit, encoded):
        r = client.post("/v1/plans", json=other)
        assert r.status_code == 201, r.text
        assert r.json()["estimate"]["frequency_hz"] == pytest.approx(
            base["estimate"]["frequency_hz"], rel=1e-9
        )


def _fails(client: TestClient, req: dict, field: str, reason: str) -> None:
    # json.dumps writes NaN as the token NaN, which some clients send; it must still be a 422
    r = client.post("/v1/plans", content=json.dumps(req), headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    text = " ".join(str(d["loc"]) + " " + d["msg"] for d in detail)
    assert field in text, text
    assert reason.lower() in text.lower(), text


def test_bad_inputs_name_the_field_and_the_reason(client: TestClient) -> None:
    w_nan = W.tolist()
    w_nan[5][4] = float("nan")
    _fails(
        client,
        body(T, W) | {"wrench": {"t0_s": 0.0, "sample_rate_hz": 1000.0, "samples": w_nan}},
        "samples",
        "finite",
    )
    _fails(client, body(T, W[:, :5]), "samples", "sample 0 has 5 values")
    t_bad = T.copy()
    t_bad[100] = t_bad[99]
    _fails(
        client,
        body(T, W) | {"wrench": {"t_s": t_bad.tolist(), "samples": W.tolist()}},
        "t_s",
        "increase strictly",
    )
    _fails(client, body(T[:300], W[:300]), "samples", "window too short")
    noise = np.random.default_rng(0).normal(0, 1e-3, W.shape)
    _fails(client, body(T, noise), "samples", "no oscillation")
    clipped = W.copy()
    clipped[:, 4] = np.minimum(clipped[:, 4], 0.5 * clipped[:, 4].max())
    _fails(client, body(T, clipped), "samples", "clipped")
    _fails(
        client,
        body(T, W) | {"geometry": {"beam_axis": [0, 0, 2], "deflection_axis": [1, 0, 0]}},
        "beam_axis",
        "unit vector",
    )
    _fails(
        client,
        body(T, W) | {"geometry": {"beam_axis": [0, 0, 1], "deflection_axis": [0, 0.6, 0.8]}},
        "deflection_axis",
        "perpendicular",
    )
    _fails(
        client,
        body(T, W) | {"workpiece": {"length_m": 20.0, "mass_kg": 0.035}},
        "length_m",
        "less than or equal",
    )
    _fails(client, body(T, W) | {"workpiece": {"length_m": 0.53, "mass_kg": -1}}, "mass_kg", "greater than")
    _fails(client, body(T, W) | {"half_periods": 0}, "half_periods", "greater than or equal to 1")
    _fails(client, body(T, W) | {"robot": robot([0, 170, 0, 0, 0, 0])}, "joints_deg", "outside its range")
    _fails(client, body(T, W) | {"unknown": 1}, "unknown", "extra")


def test_numbers_sent_as_strings_or_booleans_are_refused(client: TestClient) -> None:
    as_text = W.tolist()
    as_text[3][1] = "0.25"
    _fails(
        client,
        body(T, W) | {"wrench": {"t0_s": 0.0, "sample_rate_hz": 1000.0, "samples": as_text}},
        "samples",
        "valid number",
    )
    as_bool = W.tolist()
    as_bool[0][0] = True
    _fails(
        client,
        body(T, W) | {"wrench": {"t0_s": 0.0, "sample_rate_hz": 1000.0, "samples": as_bool}},
        "samples",
        "valid number",
    )
    _fails(
        client, body(T, W) | {"workpiece": {"length_m": "0.53", "mass_kg": 0.035}}, "length_m", "valid number"
    )
    _fails(client, body(T, W) | {"half_periods": 2.5}, "half_periods", "integer")
    # integers stay lax about a whole float, and floats take JSON integers
    ok = client.post("/v1/plans", json=body(T, W) | {"half_periods": 2.0, "earliest_start_s": int(T[-1]) + 1})
    assert ok.status_code == 201, ok.text
    assert ok.json()["motion"]["half_periods"] == 2
    _fails(client, body(T, W) | {"program_name": "9lives"}, "program_name", "start with a letter")
    _fails(client, body(T, W) | {"program_name": "a_very_long_program"}, "program_name", "1 to 15 characters")
    _fails(client, body(T, W) | {"program_name": "MOVE"}, "program_name", "reserved")
    _fails(client, body(T, W) | {"earliest_start_s": 0.0}, "earliest_start_s", "must not precede")


def _oriented(b: list[float], d: list[float], **extra) -> dict:
    """The steel window with the strip along b oscillating along d (sensor frame)."""
    bv, dv = np.array(b, float), np.array(d, float)
    w = np.zeros_like(W)
    w[:, :3] = np.outer(W[:, 0], dv)
    w[:, 3:] = np.outer(W[:, 4], np.cross(bv, dv))
    req = body(T, w, **extra)
    req["geometry"] = {"beam_axis": b, "deflection_axis": d, "clamp_point_m": [0, 0, 0]}
    return req


def test_motion_beyond_the_robot_is_refused(client: TestClient) -> None:
    # Wrist singular (q5 = 0, joints 4 and 6 aligned): a rotation about the flange x axis
    # needs q4 and q6 to turn far faster than they can.
    r = client.post(
        "/v1/plans",
        json=_oriented([0, 0, 1], [0, 1, 0], robot=robot([0, 30, 60, 0, 0.0, 0]), model="rotational"),
    )
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"][:2] == ["body", "robot"]
    assert "speed limit" in r.text or "workspace" in r.text
    # Arm stretched out (q3 = 90 deg: full reach) and pushed further outward.
    q = [0.0, 0.0, 90.0, 0.0, 0.0, 0.0]
    flange = forward(q) @ from_rpy([0, 0, 0.04], [0, 0, 0])
    outward = flange[:3, :3].T @ np.array([1.0, 0.0, 0.0])  # world +x in the sensor frame
    beam = np.cross(outward, [0.0, 1.0, 0.0] if abs(outward[1]) < 0.9 else [1.0, 0.0, 0.0])
    beam /= np.linalg.norm(beam)
    r = client.post("/v1/plans", json=_oriented(beam.tolist(), outward.tolist(), robot=robot(q)))
    assert r.status_code == 422, r.text
    assert "workspace" in r.text


def test_limits(tmp_path: Path) -> None:
    s = Settings(database_path=tmp_path / "p.sqlite3", max_body_bytes=64 * 1024, max_samples=1000)
    with TestClient(create_app(s)) as c:
        r = c.post("/v1/plans", json=body(T, W))
        assert r.status_code == 413 and "larger than" in r.json()["detail"]
    s = Settings(database_path=tmp_path / "q.sqlite3", max_samples=1000)
    with TestClient(create_app(s)) as c:
        r = c.post("/v1/plans", json=body(T, W))
        assert r.status_code == 422 and "at most 1000" in r.text
        # the wide window (second-mode estimate) is held to the same limit
        short = body(T[:800], W[:800])
        short["wrench_wide"] = {"t0_s": float(T[0]), "sample_rate_hz": 1000.0, "samples": W.tolist()}
        r = c.post("/v1/plans", json=short)
        assert r.status_code == 422, r.text
        (error,) = r.json()["detail"]
        assert error["loc"] == ["body", "wrench_wide", "samples"]
        assert error["msg"] == f"{T.size} samples; at most 1000 per window"


def test_token(tmp_path: Path) -> None:
    s = Settings(database_path=tmp_path / "p.sqlite3", api_token="s3cret")
    with TestClient(create_app(s)) as c:
        assert c.get("/healthz").status_code == 200
        assert c.get("/v1/plans").status_code == 401
        assert c.get("/v1/plans", headers={"Authorization": "Bearer nope"}).status_code == 401
        ok = c.get("/v1/plans", headers={"Authorization": "Bearer s3cret"})
        assert ok.status_code == 200
        assert c.post("/v1/plans", json=body(T, W)).status_code == 401


def test_plans_survive_a_restart_and_concurrent_writes(tmp_path: Path) -> None:
    s = Settings(database_path=tmp_path / "p.sqlite3")
    with TestClient(create_app(s)) as c:
        ids: list[str] = []
        lock = threading.Lock()

        def post() -> None:
            r = c.post("/v1/plans", json=body(T, W))
            assert r.status_code == 201
            with lock:
                ids.append(r.json()["id"])

        threads = [threading.Thread(target=post) for _ in range(8)]
        for th in threads:
            th.start()
        for th in threads:
            th.join(timeout=60)
        assert len(ids) == 8
    with TestClient(create_app(s)) as c:  # a new app on the same database
        assert c.get("/v1/plans").json()["total"] == 8
        for plan_id in ids:
            got = c.get(f"/v1/plans/{plan_id}")
            assert got.status_code == 200 and got.json()["id"] == plan_id
            assert c.get(f"/v1/plans/{plan_id}/program.v2").status_code == 200
        assert c.get("/v1/plans/nope").status_code == 404
        assert c.get("/v1/plans/nope/program.v2").status_code == 404


def test_failed_plan_stores_nothing(client: TestClient) -> None:
    client.post("/v1/plans", json=body(T[:300], W[:300]))
    assert client.get("/v1/plans").json()["total"] == 0


def test_samples_without_times_are_a_422(client: TestClient) -> None:
    """Found by schemathesis: samples with neither t_s nor t0_s/sample_rate_hz."""
    r = client.post(
        "/v1/plans", json={"workpiece": {"length_m": 1.0, "mass_kg": 1.0}, "wrench": {"samples": []}}
    )
    assert r.status_code == 422 and "need their times" in r.text


def test_cells_from_the_settings_file(tmp_path: Path) -> None:
    cells = {
        "line-3": {
            "controller_url": "http://127.0.0.1:8100",
            "workpiece": {"length_m": 0.53, "mass_kg": 0.035},
            "sensor_filter": {"kind": "jr3", "stage": 4},
        }
    }
    path = tmp_path / "cells.json"
    path.write_text(json.dumps(cells))
    s = Settings(database_path=tmp_path / "p.sqlite3", cells_file=path)
    with TestClient(create_app(s)) as c:
        got = c.get("/v1/cells/line-3").json()
        assert (
            got["id"] == "line-3"
            and got["settle_s"] == 0.5
            and got["sensor_filter"] == {"kind": "jr3", "stage": 4}
        )
        assert [x["id"] for x in c.get("/v1/cells").json()] == ["line-3"]
        assert c.post("/v1/cells/nope/damp").status_code == 404
        assert c.delete("/v1/cells/line-3").status_code == 204
        assert c.get("/v1/cells/line-3").status_code == 404


@pytest.mark.parametrize(
    "extra",
    [
        {},
        {"robot": robot()},
        {"profile": "cosine", "model": "translational"},
        {"model": "rotational", "robot": robot()},
        {"workpiece": {"length_m": 0.53, "mass_kg": 0.035, "grip_length_m": 0.03, "calibrated": True}},
        {"wrench_wide": {"t0_s": float(T[0]), "sample_rate_hz": 1000.0, "samples": W.tolist()}},
    ],
    ids=["default", "robot", "cosine-translational", "rotational-robot", "calibrated", "wide"],
)
def test_post_body_is_the_response_model_and_the_stored_plan(client: TestClient, extra: dict) -> None:
    # POST sends the stored JSON text as it is (no second serialisation): it must be exactly
    # what the response model writes, every optional field included, and what GET returns
    r = client.post("/v1/plans", json=body(T, W, **extra))
    assert r.status_code == 201, r.text
    assert r.headers["content-type"] == "application/json"
    plan = r.json()
    assert PlanResponse.model_validate(plan).model_dump(mode="json") == plan
    assert client.get(f"/v1/plans/{plan['id']}").json() == plan
