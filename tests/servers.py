"""Server fixtures for the tests: the package's own helpers (one implementation)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from vplus_bridge.demo.services import free_port, wait_healthy
from vplus_bridge.demo.services import running as _running

__all__ = ["free_port", "running", "wait_healthy"]


@contextmanager
def running(
    module_args: list[str], env: dict[str, str] | None = None, cwd: Path | None = None
) -> Iterator[str]:
    """``python -m <module> serve`` (module_args = [module, "serve"]) on a free port."""
    with _running(module_args[0], env, cwd) as url:
        yield url
