"""Opt-in idle spinners: one SCHED_IDLE process per CPU, refused under a quota, gone with the service."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from vplus_bridge.api import idlespin
from vplus_bridge.api.idlespin import IdleSpinError, IdleSpinners, cpu_quota, unavailable_reason
from vplus_bridge.app import create_app
from vplus_bridge.cli import build_parser, main
from vplus_bridge.settings import Settings

linux_only = pytest.mark.skipif(not hasattr(os, "SCHED_IDLE"), reason="SCHED_IDLE is Linux only")
#: How long a killed service's spinners may take to go (s); they are killed by the kernel.
GONE_WITHIN_S = 10.0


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
    spinners = IdleSpinners(proc_cgroup=proc_cgroup, cgroup_root=root)
    with pytest.raises(IdleSpinError, match="CPU quota"):
        spinners.start()
    assert spinners.pids == [] and not spinners.running


@linux_only
def test_one_idle_priority_spinner_pinned_per_cpu_and_stop_reaps_them() -> None:
    cpus = sorted(os.sched_getaffinity(0))
    with IdleSpinners() as spinners:
        pids = spinners.pids
        assert len(pids) == len(cpus) and spinners.running
        assert [os.sched_getscheduler(p) for p in pids] == [os.SCHED_IDLE] * len(cpus)
        assert [os.sched_getaffinity(p) for p in pids] == [{c} for c in cpus]
        spinners.start()  # idempotent
        assert spinners.pids == pids
    assert not spinners.running and spinners.pids == []
    assert all(_gone(p) for p in pids)


@linux_only
def test_spinners_die_with_a_killed_service() -> None:
    code = (
        "from vplus_bridge.api.idlespin import IdleSpinners\n"
        "import sys, time\n"
        "s = IdleSpinners(cpus=[0]); s.start(); print(*s.pids, flush=True); time.sleep(60)\n"
    )
    service = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert service.stdout is not None
        pids = [int(x) for x in service.stdout.readline().split()]
        assert len(pids) == 1 and not _gone(pids[0])
    finally:
        service.send_signal(signal.SIGKILL)  # no cleanup code runs
        service.wait()
    assert _wait_gone(pids), f"spinner {pids} outlived its service"


@linux_only
def test_app_lifespan_starts_and_stops_the_spinners(tmp_path: Path) -> None:
    app = create_app(Settings(database_path=tmp_path / "p.sqlite3", spin_idle_cpus=True))
    spinners: IdleSpinners = app.state.idle_spinners
    assert not spinners.running
    with TestClient(app) as c:
        assert spinners.running and len(spinners.pids) == len(os.sched_getaffinity(0))
        assert c.get("/healthz").status_code == 200
        pids = spinners.pids
    assert not spinners.running and all(_gone(p) for p in pids)


def test_off_by_default(tmp_path: Path) -> None:
    assert Settings().spin_idle_cpus is False
    app = create_app(Settings(database_path=tmp_path / "p.sqlite3"))
    with TestClient(app):
        assert app.state.idle_spinners.pids == []


def test_settings_and_cli_carry_spin_idle_cpus(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("VPLUS_BRIDGE_SPIN_IDLE_CPUS", "true")
    assert Settings().spin_idle_cpus is True
    assert build_parser().parse_args(["serve", "--spin-idle-cpus"]).spin_idle_cpus is True
    assert build_parser().parse_args(["serve"]).spin_idle_cpus is False


def test_serve_refuses_with_the_reason_where_spinners_cannot_run(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(idlespin, "unavailable_reason", lambda: "no SCHED_IDLE on this test's machine")
    assert main(["serve", "--spin-idle-cpus", "--port", "1"]) == 2
    assert "no SCHED_IDLE on this test's machine" in capsys.readouterr().err


def test_spinner_entry_point_wants_cpu_and_parent() -> None:
    assert idlespin.main([]) == 2
