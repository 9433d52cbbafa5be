"""docker-compose.yml matches what the code defines: console scripts, ports, settings."""

from __future__ import annotations

import tomllib
from pathlib import Path

import yaml

from emulator.server.app import EmulatorSettings
from vplus_bridge.settings import Settings

ROOT = Path(__file__).resolve().parent.parent
COMPOSE = yaml.safe_load((ROOT / "docker-compose.yml").read_text())
LANE = yaml.safe_load((ROOT / "scripts" / "compose.lane.yml").read_text())
SCRIPTS = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]


def _port(cmd: list[str]) -> int:
    return int(cmd[cmd.index("--port") + 1])


def test_services_and_commands() -> None:
    services = COMPOSE["services"]
    assert set(services) == {"bridge", "emulator", "e2e"}
    assert services["bridge"]["command"][:2] == ["vplus-bridge", "serve"]
    assert services["emulator"]["command"][:2] == ["vplus-emulator", "serve"]
    assert {"vplus-bridge", "vplus-emulator"} <= set(SCRIPTS)
    assert services["e2e"]["command"][-1] == "tests/test_e2e.py"
    assert (ROOT / services["e2e"]["command"][-1]).exists()


def test_ports_match_the_commands_and_healthchecks() -> None:
    for name in ("bridge", "emulator"):
        svc = COMPOSE["services"][name]
        port = _port(svc["command"])
        assert svc["ports"] == [f"127.0.0.1:{port}:{port}"]
        assert f"127.0.0.1:{port}/healthz" in " ".join(svc["healthcheck"]["test"])
        lane = LANE["services"][name]
        assert f"127.0.0.1:{_port(lane['command'])}/healthz" in " ".join(lane["healthcheck"]["test"])
    assert _port(COMPOSE["services"]["bridge"]["command"]) == Settings.model_fields["port"].default
    assert _port(COMPOSE["services"]["emulator"]["command"]) == EmulatorSettings.model_fields["port"].default


def test_environment_names_real_settings() -> None:
    bridge_env = COMPOSE["services"]["bridge"]["environment"]
    for key in bridge_env:
        assert key.startswith("VPLUS_BRIDGE_")
        assert key.removeprefix("VPLUS_BRIDGE_").lower() in Settings.model_fields, key
    assert "VPLUS_BRIDGE_API_TOKEN" in bridge_env  # a non-loopback bind needs the token
    for key in COMPOSE["services"]["emulator"].get("environment", {}):
        assert key.removeprefix("VPLUS_EMULATOR_").lower() in EmulatorSettings.model_fields, key
    e2e = COMPOSE["services"]["e2e"]["environment"]
    assert e2e["VPLUS_E2E_EMULATOR_URL"] == "http://emulator:8100"
    assert e2e["VPLUS_E2E_BRIDGE_URL"] == "http://bridge:8000"
    lane = LANE["services"]["e2e"]["environment"]
    assert lane["VPLUS_E2E_EMULATOR_URL"].endswith(str(_port(LANE["services"]["emulator"]["command"])))
    assert lane["VPLUS_E2E_BRIDGE_URL"].endswith(str(_port(LANE["services"]["bridge"]["command"])))


def test_health_ordering_and_volume() -> None:
    services = COMPOSE["services"]
    assert services["bridge"]["depends_on"]["emulator"]["condition"] == "service_healthy"
    assert {k: v["condition"] for k, v in services["e2e"]["depends_on"].items()} == {
        "emulator": "service_healthy",
        "bridge": "service_healthy",
    }
    assert "bridge-data:/data" in services["bridge"]["volumes"]
    assert "bridge-data" in COMPOSE["volumes"]
    assert services["bridge"]["environment"]["VPLUS_BRIDGE_DATABASE_PATH"].startswith("/data/")


def test_dockerfile_conventions() -> None:
    text = (ROOT / "Dockerfile").read_text()
    assert "ARG BASE_IMAGE=python:3.11-slim" in text and "FROM ${BASE_IMAGE}" in text
    assert text.count("FROM ") >= 2  # multi-stage
    assert "USER app" in text
    assert (ROOT / ".dockerignore").exists()
