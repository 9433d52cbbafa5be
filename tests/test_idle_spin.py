"""Idle spinners: one SCHED_IDLE process per CPU, spinning after activity, parked otherwise,
refused under a quota, gone with the service."""

from __future__ import annotations

import asyncio
import logging
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from api_support import body, steel_window
from fastapi.testclient import TestClient

from vplus_bridge.api import idlespin
from vplus_bridge.api.idlespin import IdleSpinError, IdleSpinners, cpu_quota, unavailable_reason
from vplus_bridge.app import create_app
from vplus_bridge.cli import build_parser, main
from vplus_bridge.settings import Settings

linux_only = pytest.mark.skipif(not hasattr(os, "SCHED_IDLE"), reason="SCHED_IDLE is Linux only")
#: How long a stopped or killed service's spinners may take to go (s): they exit at idle
#: priority, so on a busy CPU their exit waits for a gap.
GONE_WITHIN_S = 10.0
#: How long a spinner may take to pick up a spin or park command (s): it reads its pipe every
#: few milliseconds while spinning; parked, it blocks on it.
COMMAND_WITHIN_S = 5.0


def _gone(pid: int) -> bool:
    """The process no longer runs (it exited, or it is a zombie waiting for its reaper)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return True
    return stat.rsplit(")", 1)[1].split()[0] in ("Z", "X")


def _wait_gone(pids: list[int], timeout_s: float = GONE_WITHIN_S) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if all(_gone(p) for p in pids):
            return True
        time.sleep(0.05)
    return False


def _state(pid: int) -> str:
    """The process's scheduler state: R (running or runnable) while it spins, S parked."""
    return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]


def _wait_states(pids: list[int], states: str, timeout_s: float = COMMAND_WITHIN_S) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if all(_state(p) in states for p in pids):
            return True
        time.sleep(0.01)
    return False


def _tree(root: Path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    return root


def test_cpu_quota_reads_cgroup_v2(tmp_path: Path) -> None:
    root = _tree(tmp_path, {"cpu.max": "max 100000\n", "svc/cpu.max": "200000 100000\n"})
    assert cpu_quota("0::/\n", root) is None
    assert cpu_quota("0::/svc\n", root) == "cpu.max = 200000 100000"
    assert cpu_quota("0::/elsewhere\n", root) is None  # no such cgroup dir, the root has none
    assert cpu_quota("", root) is None


def test_cpu_quota_reads_cgroup_v1(tmp_path: Path) -> None:
    root = _tree(
        tmp_path,
        {"cpu/cpu.cfs_quota_us": "-1\n", "cpu/box/cpu.cfs_quota_us": "50000\n"},
    )
    assert cpu_quota("1:cpu:/\n4:memory:/box\n", root) is None
    assert cpu_quota("1:cpu:/box\n", root) == "cpu.cfs_quota_us = 50000"
    combined = _tree(tmp_path / "c", {"cpu,cpuacct/cpu.cfs_quota_us": "150000\n"})
    assert cpu_quota("3:cpu,cpuacct:/\n", combined) == "cpu.cfs_quota_us = 150000"


@linux_only
def test_refused_under_a_quota_and_nothing_is_started(tmp_path: Path) -> None:
    root = _tree(tmp_path, {"cpu.max": "100000 100000\n"})
    proc_cgroup = _tree(tmp_path, {"self-cgroup": "0::/\n"}) / "self-cgroup"
    reason = unavailable_reason(proc_cgroup, root)
    assert reason is not None and "CPU quota" in reason and "100000 100000" in reason
    spinners = IdleSpinners(1.0, proc_cgroup=proc_cgroup, cgroup_root=root)
    with pytest.raises(IdleSpinError, match="CPU quota"):
        spinners.start()
    assert spinners.pids == [] and not spinners.running


@linux_only
def test_one_idle_priority_spinner_pinned_per_cpu_parked_until_touched() -> None:
    cpus = sorted(os.sched_getaffinity(0))
    now = [0.0]

    async def main(spinners: IdleSpinners) -> None:
        pids = spinners.pids
        assert _wait_states(pids, "S"), "a new spinner must start parked"
        spinners.touch()
        assert spinners.spinning and spinners.spins == 1
        assert _wait_states(pids, "R"), "touched spinners spin"
        now[0] = 0.5
        spinners.touch()  # extends the hold to 1.5 s: no second spin command
        assert spinners.spins == 1
        now[0] = 1.4
        await asyncio.sleep(0)  # the parker sees 0.1 s left and sleeps
        assert spinners.spinning
        now[0] = 1.6
        await asyncio.sleep(0.15)
        assert not spinners.spinning
        assert _wait_states(pids, "S"), "spinners park after the hold"

    with IdleSpinners(1.0, clock=lambda: now[0]) as spinners:
        pids = spinners.pids
        assert len(pids) == len(cpus) and spinners.running
        assert [os.sched_getscheduler(p) for p in pids] == [os.SCHED_IDLE] * len(cpus)
        assert [os.sched_getaffinity(p) for p in pids] == [{c} for c in cpus]
        spinners.start()  # idempotent
        assert spinners.pids == pids
        asyncio.run(main(spinners))
    assert not spinners.running and spinners.pids == []
    assert _wait_gone(pids)


def test_touch_is_a_no_op_before_start_and_when_off() -> None:
    async def main() -> None:
        never_started = IdleSpinners(1.0)
        never_started.touch()
        assert not never_started.spinning and never_started.spins == 0
        off = IdleSpinners(0.0, cpus=[0])
        off.touch()
        assert not off.spinning

    asyncio.run(main())
    with pytest.raises(ValueError, match="hold_s"):
        IdleSpinners(-1.0)


@linux_only
def test_spinners_die_with_a_killed_service() -> None:
    code = (
        "import asyncio, time\n"
        "from vplus_bridge.api.idlespin import IdleSpinners\n"
        "s = IdleSpinners(60.0, cpus=[0]); s.start()\n"
        "async def go():\n"
        "    s.touch(); print(*s.pids, flush=True); await asyncio.sleep(60)\n"
        "asyncio.run(go())\n"
    )
    service = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert service.stdout is not None
        pids = [int(x) for x in service.stdout.readline().split()]
        assert len(pids) == 1 and _wait_states(pids, "R")  # spinning when the service dies
    finally:
        service.send_signal(signal.SIGKILL)  # no cleanup code runs
        service.wait()
    assert _wait_gone(pids), f"spinner {pids} outlived its service"


@linux_only
def test_the_app_starts_them_requests_spin_them_and_shutdown_stops_them(tmp_path: Path) -> None:
    t, w = steel_window()
    app = create_app(Settings(database_path=tmp_path / "p.sqlite3", idle_spin_s=60.0))
    spinners: IdleSpinners = app.state.idle_spinners
    assert not spinners.running
    with TestClient(app) as c:
        assert spinners.running and len(spinners.pids) == len(os.sched_getaffinity(0))
        assert not spinners.spinning  # nothing has happened yet
        assert c.post("/v1/plans", json=body(t, w)).status_code == 201
        assert spinners.spinning and spinners.spins == 1
        pids = spinners.pids
    assert not spinners.running and _wait_gone(pids)


def test_on_by_default_and_off_with_zero(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("VPLUS_BRIDGE_IDLE_SPIN_S", raising=False)
    assert Settings().idle_spin_s == 1.0
    app = create_app(Settings(database_path=tmp_path / "p.sqlite3", idle_spin_s=0.0))
    with TestClient(app) as c:
        assert c.get("/healthz").status_code == 200
        assert app.state.idle_spinners.pids == [] and not app.state.idle_spinners.spinning


def test_a_default_that_cannot_run_only_warns(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    monkeypatch.delenv("VPLUS_BRIDGE_IDLE_SPIN_S", raising=False)
    monkeypatch.setattr(idlespin, "unavailable_reason", lambda *a: "no SCHED_IDLE on this test's machine")
    app = create_app(Settings(database_path=tmp_path / "p.sqlite3"))  # the default, not asked for
    with caplog.at_level(logging.WARNING, logger="vplus_bridge"), TestClient(app) as c:
        assert c.get("/healthz").status_code == 200
        assert app.state.idle_spinners.pids == []
    assert "idle spinners off: no SCHED_IDLE on this test's machine" in caplog.text


def test_an_explicit_setting_that_cannot_run_fails_the_start_up(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(idlespin, "unavailable_reason", lambda *a: "no SCHED_IDLE on this test's machine")
    app = create_app(Settings(database_path=tmp_path / "p.sqlite3", idle_spin_s=1.0))
    with pytest.raises(IdleSpinError, match="no SCHED_IDLE"), TestClient(app):
        pass


def test_settings_and_cli_carry_idle_spin_s(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("VPLUS_BRIDGE_IDLE_SPIN_S", "2.5")
    assert Settings().idle_spin_s == 2.5
    assert build_parser().parse_args(["serve", "--idle-spin-s", "0"]).idle_spin_s == 0.0
    assert build_parser().parse_args(["serve"]).idle_spin_s is None


def test_serve_refuses_an_explicit_setting_with_the_reason(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(idlespin, "unavailable_reason", lambda: "no SCHED_IDLE on this test's machine")
    assert main(["serve", "--idle-spin-s", "1", "--port", "1"]) == 2
    assert "no SCHED_IDLE on this test's machine" in capsys.readouterr().err


def test_spinner_entry_point_wants_a_cpu() -> None:
    assert idlespin.main([]) == 2
    assert idlespin.main(["zero"]) == 2


@linux_only
def test_a_spinner_that_cannot_start_stops_the_others(monkeypatch: pytest.MonkeyPatch) -> None:
    started: list[subprocess.Popen[bytes]] = []
    real_popen = subprocess.Popen

    def popen_once(*args: object, **kwargs: object) -> subprocess.Popen[bytes]:
        if started:
            raise OSError("no more processes")
        started.append(real_popen(*args, **kwargs))  # type: ignore[call-overload]
        return started[0]

    monkeypatch.setattr(idlespin.subprocess, "Popen", popen_once)
    spinners = IdleSpinners(1.0, cpus=[0, 0])
    with pytest.raises(IdleSpinError, match="CPU 0: no more processes"):
        spinners.start()
    assert spinners.pids == [] and _wait_gone([started[0].pid])


@linux_only
def test_a_spinner_refused_its_policy_exits_instead_of_spinning(monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse(*args: object) -> None:
        raise PermissionError("not allowed here")

    monkeypatch.setattr(idlespin.os, "sched_setscheduler", refuse)
    assert idlespin.spin(0) == 1
