"""Idle spinners: keep the CPUs out of their sleep states while the service is in use.

On this kind of machine (a VM whose idle driver halts a vCPU at once) the first request after a
gap runs slower than the same request back to back (the stream's triggering chunk: 1.4 ms back
to back, 3.1 ms after a 20 ms sleep, ``benchmarks/stream_trigger.py``), and a stream's
triggering chunk always follows a gap (the sensor's 20 ms pace).

The spinners are separate processes, one per CPU the service may run on, each pinned to its CPU
under ``SCHED_IDLE``: the kernel runs them only when nothing else wants that CPU and preempts
them the moment any normal task wakes, so they take no time from the service (or anything
else), and they share no GIL with it (unlike :mod:`vplus_bridge.api.busypoll`). They spin for
``hold_s`` after any request or stream message (:meth:`IdleSpinners.touch`) and are parked,
blocked on a pipe, otherwise: an idle service costs nothing. While they spin, every CPU shows
100 % busy, and a VM's host may account some steal time.

Refused (:class:`IdleSpinError`) where they cannot work or would hurt: off Linux (no
``SCHED_IDLE``), and under a cgroup CPU quota (``cpu.max``, ``cpu.cfs_quota_us``), which they
would spend and so throttle the service. A spinner exits when its pipe closes (the service
stopped or died) and is killed by the kernel when the service dies (``PR_SET_PDEATHSIG``).

A spinner is ``python -m vplus_bridge.api.idlespin CPU``; it reads ``s`` (spin) and ``p``
(park) from its standard input.
"""

from __future__ import annotations

import asyncio
import ctypes
import os
import select
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from contextlib import suppress
from pathlib import Path

#: The cgroup file system (v2 unified, or v1 with a ``cpu`` hierarchy).
CGROUP_ROOT = Path("/sys/fs/cgroup")
#: This process's cgroups, one line per hierarchy.
PROC_CGROUP = Path("/proc/self/cgroup")
#: A spinning spinner looks at its pipe after this many loop passes (about 2-5 ms).
CHECK_EVERY = 100_000
#: How long :meth:`IdleSpinners.stop` waits for a killed spinner to be reaped (s). A spinner on
#: a busy CPU runs at idle priority, so its exit may be slow; the kernel reaps it later.
REAP_TIMEOUT_S = 1.0
PR_SET_PDEATHSIG = 1
SPIN, PARK = b"s", b"p"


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
            "throttle the service; lift the quota or set idle_spin_s = 0"
        )
    return None


class IdleSpinners:
    """One ``SCHED_IDLE`` spinner per CPU in this process's affinity, spinning for ``hold_s``
    after each :meth:`touch` and parked otherwise (a context manager; ``clock`` in s)."""

    def __init__(
        self,
        hold_s: float,
        cpus: Sequence[int] | None = None,
        proc_cgroup: Path = PROC_CGROUP,
        cgroup_root: Path = CGROUP_ROOT,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if hold_s < 0:
            raise ValueError("hold_s must be >= 0")
        self.hold_s = hold_s
        self._cpus = cpus
        self._proc_cgroup = proc_cgroup
        self._cgroup_root = cgroup_root
        self._clock = clock
        self._procs: list[subprocess.Popen[bytes]] = []
        self._until = -float("inf")
        self._parker: asyncio.Task[None] | None = None
        self.spinning = False  # the spinners were told to spin and not yet to park
        self.spins = 0  # park-to-spin transitions, for tests and diagnostics

    @property
    def pids(self) -> list[int]:
        return [p.pid for p in self._procs]

    @property
    def running(self) -> bool:
        """The spinner processes are alive (spinning or parked)."""
        return bool(self._procs) and all(p.poll() is None for p in self._procs)

    def start(self) -> None:
        """Start the spinners, parked (no-op when they run); :class:`IdleSpinError` where refused."""
        if self._procs:
            return
        reason = unavailable_reason(self._proc_cgroup, self._cgroup_root)
        if reason is not None:
            raise IdleSpinError(reason)
        cpus = sorted(self._cpus if self._cpus is not None else os.sched_getaffinity(0))
        for cpu in cpus:
            try:
                proc = subprocess.Popen(
                    [sys.executable, "-m", "vplus_bridge.api.idlespin", str(cpu)],
                    stdin=subprocess.PIPE,
                    stdout=subprocess.DEVNULL,
                )
            except OSError as err:
                self.stop()  # all or none
                raise IdleSpinError(f"could not start the idle spinner for CPU {cpu}: {err}") from err
            self._procs.append(proc)
            try:  # at once, so the interpreter's start-up already runs at idle priority
                os.sched_setscheduler(proc.pid, os.SCHED_IDLE, os.sched_param(0))
                os.sched_setaffinity(proc.pid, {cpu})
            except OSError:
                pass  # (it exited already; the child sets both itself as well)

    def touch(self) -> None:
        """Activity now: spin until ``hold_s`` from now (on the event loop; no-op when not started)."""
        if not self._procs or self.hold_s <= 0:
            return
        self._until = self._clock() + self.hold_s
        if not self.spinning:
            self._send(SPIN)
            self.spinning = True
            self.spins += 1
        if self._parker is None or self._parker.done():
            self._parker = asyncio.get_running_loop().create_task(self._park_when_idle(), name="idle-spin")

    def park(self) -> None:
        """Park the spinners now."""
        self._until = -float("inf")
        if self.spinning:
            self._send(PARK)
            self.spinning = False

    async def _park_when_idle(self) -> None:
        while (left := self._until - self._clock()) > 0:
            await asyncio.sleep(left)
        self.park()

    def _send(self, command: bytes) -> None:
        for p in self._procs:
            if p.stdin is not None:
                with suppress(OSError):  # a spinner that died; stop() reaps it
                    os.write(p.stdin.fileno(), command)

    def stop(self) -> None:
        """Kill and reap every spinner (idempotent; safe on or off the event loop)."""
        if self._parker is not None:
            self._parker.cancel()
            self._parker = None
        self.spinning = False
        procs, self._procs = self._procs, []
        for p in procs:
            if p.stdin is not None:
                p.stdin.close()
            if p.poll() is None:
                p.kill()
        for p in procs:
            with suppress(subprocess.TimeoutExpired):  # dying at idle priority: reaped later
                p.wait(timeout=REAP_TIMEOUT_S)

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
        pass  # the closed pipe still ends the spinner


def spin(cpu: int, commands: int = 0) -> int:
    """Pin to ``cpu`` under ``SCHED_IDLE``; spin or park as told on fd ``commands``, until EOF.

    Never spins at normal priority: where the policy or the pinning is refused, it says so in
    one line and exits with 1.
    """
    try:
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
        os.sched_setaffinity(0, {cpu})
    except OSError as err:
        print(f"vplus-bridge idle spinner (CPU {cpu}): not started: {err}", file=sys.stderr)
        return 1
    _die_with_parent()
    spinning = False
    while True:
        if spinning:
            for _ in range(CHECK_EVERY):
                pass
            if not select.select([commands], [], [], 0)[0]:
                continue
        data = os.read(commands, 64)  # parked: blocks here until told
        if not data:
            return 0  # the service closed the pipe or died
        spinning = data[-1:] == SPIN


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) != 1 or not args[0].isdigit():
        print("usage: python -m vplus_bridge.api.idlespin CPU  (commands s/p on stdin)", file=sys.stderr)
        return 2
    return spin(int(args[0]))


if __name__ == "__main__":
    sys.exit(main())
