"""Opt-in idle spinners: keep the machine's CPUs out of their sleep states, at idle priority.

On this kind of machine (a VM whose idle driver halts a vCPU at once) the first request after a
gap runs slower than the same request back to back, and a stream's triggering chunk always
follows a gap (the sensor's 20 ms pace). :mod:`vplus_bridge.api.busypoll` keeps the event loop
awake instead, but its spinner holds the GIL. These spinners are separate processes, one per
CPU the service may run on, each pinned to its CPU under ``SCHED_IDLE``: the kernel runs them
only when nothing else wants that CPU and preempts them the moment any normal task wakes, so
they take no time from the service (or anything else), they share no GIL with it, and the CPU
never reaches its idle loop. The cost is every CPU at 100 % as the host and ``top`` see it.

Refused (:class:`IdleSpinError`) where it cannot work or would hurt: off Linux (no
``SCHED_IDLE``), and under a cgroup CPU quota (``cpu.max``, ``cpu.cfs_quota_us``), which the spinners would spend and
so throttle the service. Each spinner asks the kernel to kill it when the service dies
(``PR_SET_PDEATHSIG``) and also exits when its parent is gone.

Run as ``python -m vplus_bridge.api.idlespin CPU PARENT_PID`` by :class:`IdleSpinners`.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

#: The cgroup file system (v2 unified, or v1 with a ``cpu`` hierarchy).
CGROUP_ROOT = Path("/sys/fs/cgroup")
#: This process's cgroups, one line per hierarchy.
PROC_CGROUP = Path("/proc/self/cgroup")
#: A spinner checks that its parent lives after this many loop passes (about 2-5 ms).
CHECK_EVERY = 100_000
PR_SET_PDEATHSIG = 1


class IdleSpinError(RuntimeError):
    """The idle spinners cannot run here (the reason is the message)."""


def _read(path: Path) -> str | None:
    try:
        return path.read_text().strip()
    except OSError:
        return None


def cpu_quota(proc_cgroup: str, root: Path = CGROUP_ROOT) -> str | None:
    """The CPU quota on this process's cgroups, as text (``"cpu.max = 200000 100000"``), or None.

    ``proc_cgroup`` is the text of ``/proc/self/cgroup``; v2 (``cpu.max``, "max" when there is
    no quota) and v1 (``cpu.cfs_quota_us``, -1 when there is none) are both read, at the
    process's own cgroup and at the root of the mount (what a container sees).
    """
    for line in proc_cgroup.splitlines():
        parts = line.split(":", 2)
        if len(parts) != 3:
            continue
        _, controllers, path = parts
        rel = path.lstrip("/")
        if controllers == "":  # v2
            for base in dict.fromkeys((root / rel, root)):
                text = _read(base / "cpu.max")
                if text and text.split()[0] != "max":
                    return f"cpu.max = {text}"
        elif "cpu" in controllers.split(","):
            for mount in (root / "cpu", root / controllers):
                for base in dict.fromkeys((mount / rel, mount)):
                    text = _read(base / "cpu.cfs_quota_us")
                    if text and text.lstrip("-").isdigit() and int(text) > 0:
                        return f"cpu.cfs_quota_us = {text}"
    return None


def unavailable_reason(proc_cgroup: Path = PROC_CGROUP, root: Path = CGROUP_ROOT) -> str | None:
    """Why idle spinners cannot run on this machine, or None when they can."""
    if not hasattr(os, "SCHED_IDLE") or not hasattr(os, "sched_setaffinity"):
        return "idle spinners need Linux (SCHED_IDLE and CPU affinity)"
    quota = cpu_quota(_read(proc_cgroup) or "", root)
    if quota is not None:
        return (
            f"the service runs under a CPU quota ({quota}): idle spinners would spend it and "
            "throttle the service; lift the quota or leave spin_idle_cpus off"
        )
    return None


class IdleSpinners:
    """One ``SCHED_IDLE`` spinner process per CPU in this process's affinity (a context manager)."""

    def __init__(
        self,
        cpus: Sequence[int] | None = None,
        proc_cgroup: Path = PROC_CGROUP,
        cgroup_root: Path = CGROUP_ROOT,
    ) -> None:
        self._cpus = cpus
        self._proc_cgroup = proc_cgroup
        self._cgroup_root = cgroup_root
        self._procs: list[subprocess.Popen[bytes]] = []

    @property
    def pids(self) -> list[int]:
        return [p.pid for p in self._procs]

    @property
    def running(self) -> bool:
        return bool(self._procs) and all(p.poll() is None for p in self._procs)

    def start(self) -> None:
        """Start the spinners (no-op when they run); raises :class:`IdleSpinError` where refused."""
        if self._procs:
            return
        reason = unavailable_reason(self._proc_cgroup, self._cgroup_root)
        if reason is not None:
            raise IdleSpinError(reason)
        cpus = sorted(self._cpus if self._cpus is not None else os.sched_getaffinity(0))
        for cpu in cpus:
            proc = subprocess.Popen(
                [sys.executable, "-m", "vplus_bridge.api.idlespin", str(cpu), str(os.getpid())],
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
            )
            self._procs.append(proc)
            try:  # at once, so the interpreter's start-up already runs at idle priority
                os.sched_setscheduler(proc.pid, os.SCHED_IDLE, os.sched_param(0))
                os.sched_setaffinity(proc.pid, {cpu})
            except OSError:
                pass  # (it exited already; the child sets both itself as well)

    def stop(self, timeout_s: float = 5.0) -> None:
        """Stop and reap every spinner (idempotent)."""
        procs, self._procs = self._procs, []
        for p in procs:
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()

    def __enter__(self) -> IdleSpinners:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def _die_with_parent() -> None:
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):
        pass  # the parent check in the loop still ends the spinner


def spin(cpu: int, parent_pid: int) -> int:
    """Pin to ``cpu``, drop to ``SCHED_IDLE`` and spin until ``parent_pid`` is gone."""
    os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
    os.sched_setaffinity(0, {cpu})
    _die_with_parent()
    while os.getppid() == parent_pid:  # (the parent may have died before the prctl)
        for _ in range(CHECK_EVERY):
            pass
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) != 2:
        print("usage: python -m vplus_bridge.api.idlespin CPU PARENT_PID", file=sys.stderr)
        return 2
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    return spin(int(args[0]), int(args[1]))


if __name__ == "__main__":
    sys.exit(main())
