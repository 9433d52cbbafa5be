"""Where a request's computation runs: inline on the event loop when short, else a worker thread.

Planning a typical window (2 s at 1 kHz) takes about 2 ms of CPU; a hop to the thread pool
and back costs about 0.4 ms here and buys no parallelism (the GIL). Work on more samples than
``INLINE_MAX_SAMPLES`` (tens of milliseconds and up) goes to the pool so that the loop keeps
answering health checks and streams meanwhile.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

from fastapi.concurrency import run_in_threadpool

from vplus_bridge.api.busypoll import BusyPoll

#: Windows up to this many samples are planned on the event loop.
INLINE_MAX_SAMPLES = 20_000

R = TypeVar("R")


async def run_sized(samples: int, poll: BusyPoll | None, fn: Callable[..., R], *args: Any) -> R:
    """``fn(*args)`` inline for ``samples <= INLINE_MAX_SAMPLES``, else in the pool."""
    if samples <= INLINE_MAX_SAMPLES:
        return fn(*args)
    return await in_pool(poll, fn, *args)


async def in_pool(poll: BusyPoll | None, fn: Callable[..., R], *args: Any) -> R:
    """``fn(*args)`` in the thread pool, with busy polling (if any) paused meanwhile."""
    if poll is None:
        return await run_in_threadpool(fn, *args)
    with poll.paused():
        return await run_in_threadpool(fn, *args)
