"""Opt-in busy polling: keep the event loop awake for a while after the last request or message.

An idle process sleeps in ``epoll_wait``; the next request then wakes a CPU that has left its
fast state (here, a VM: the same computation runs about 40 % slower just after a gap of
0.5 ms). A stream sends a chunk every few tens of milliseconds, so its triggering chunk always
pays that wake-up. With ``busy_poll_s > 0`` the loop does not sleep for ``busy_poll_s`` after
any HTTP request or WebSocket message: a spinner task yields (``asyncio.sleep(0)``) over and
over, so the loop polls its sockets with a zero timeout (touched by
:class:`vplus_bridge.api.activity.ActivityMiddleware`). The cost is one core kept busy during
that time; other work on the loop is not delayed (the spinner is one more ready callback per
loop pass). The spinner holds the GIL, so it pauses while a worker thread computes (see
:meth:`BusyPoll.paused`): a thread would otherwise wait up to the interpreter's switch interval
(5 ms) for the GIL at every turn. Off by default (``busy_poll_s = 0``).
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress


class BusyPoll:
    """A spinner that runs until ``hold_s`` after the last :meth:`touch` (monotonic clock, s)."""

    def __init__(self, hold_s: float, clock: Callable[[], float] = time.monotonic) -> None:
        if hold_s < 0:
            raise ValueError("hold_s must be >= 0")
        self.hold_s = hold_s
        self._clock = clock
        self._until = -float("inf")
        self._task: asyncio.Task[None] | None = None
        self._pauses = 0
        self._resumed: asyncio.Event | None = None
        self.passes = 0  # loop passes spent spinning, for tests and diagnostics

    @property
    def spinning(self) -> bool:
        return self._task is not None and not self._task.done()

    def touch(self) -> None:
        """Activity now: keep the loop awake until ``hold_s`` from now (no-op when off)."""
        if self.hold_s <= 0:
            return
        self._until = self._clock() + self.hold_s
        if not self.spinning:
            self._task = asyncio.get_running_loop().create_task(self._spin(), name="busy-poll")

    @contextmanager
    def paused(self) -> Iterator[None]:
        """No spinning inside this block (on the loop's thread, around work in another thread)."""
        self._pauses += 1
        try:
            yield
        finally:
            self._pauses -= 1
            if self._pauses == 0 and self._resumed is not None:
                self._resumed.set()

    async def _spin(self) -> None:
        self._resumed = asyncio.Event()
        while self._clock() < self._until:
            if self._pauses:
                self._resumed.clear()
                await self._resumed.wait()  # the loop sleeps until the thread's work is done
                continue
            self.passes += 1
            await asyncio.sleep(0)

    async def stop(self) -> None:
        """Stop spinning now (the app's shutdown)."""
        self._until = -float("inf")
        if self._task is not None:
            self._task.cancel()
            with suppress(asyncio.CancelledError):
                await self._task
            self._task = None
