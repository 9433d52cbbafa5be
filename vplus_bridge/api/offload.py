"""Where a request's computation runs: inline on the event loop when short, else a worker thread.

Planning a typical window (2 s at 1 kHz) takes about 2 ms of CPU; a hop to the thread pool
and back costs about 0.4 ms here and buys no parallelism (the GIL). Work on more samples than
``INLINE_MAX_SAMPLES`` (tens of milliseconds and up) goes to the pool so that the loop keeps
answering health checks and streams meanwhile.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import ParamSpec, TypeVar

from fastapi.concurrency import run_in_threadpool

#: Windows up to this many samples are planned on the event loop.
INLINE_MAX_SAMPLES = 20_000

P = ParamSpec("P")
R = TypeVar("R")


async def run_sized(samples: int, fn: Callable[P, R], *args: P.args, **kwargs: P.kwargs) -> R:
    """``fn(*args, **kwargs)`` inline for ``samples <= INLINE_MAX_SAMPLES``, else in the pool."""
    if samples <= INLINE_MAX_SAMPLES:
        return fn(*args, **kwargs)
    return await run_in_threadpool(fn, *args, **kwargs)
