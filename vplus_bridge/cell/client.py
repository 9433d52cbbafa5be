"""The controller client interface, and its first implementation: the emulator over HTTP.

A second implementation, a real Adept V+ controller over its monitor terminal (TCP or serial),
maps the same calls onto monitor commands: ``load_program`` -> a file transfer then ``LOAD``,
``execute`` -> ``EXECUTE name(args)``, ``status`` -> ``STATUS``, ``joints_deg`` -> ``WHERE``,
``abort`` -> ``ABORT``, ``wait`` -> sleeping in wall-clock time, and ``read_wrench`` -> the JR3
stream the cell's PC receives. The skill (:mod:`vplus_bridge.cell.skill`) only uses this
interface, so it runs unchanged against either.
"""

from __future__ import annotations

from types import TracebackType
from typing import Any, Protocol

import httpx
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


class ControllerError(RuntimeError):
    """The controller could not be reached or refused a command; ``phase`` says when."""

    def __init__(self, phase: str, reason: str) -> None:
        super().__init__(f"{phase}: {reason}")
        self.phase, self.reason = phase, reason


class ControllerClient(Protocol):
    def time_s(self) -> float: ...
    def wait(self, seconds: float) -> float: ...
    def read_wrench(
        self, t0_s: float, t1_s: float, rate_hz: float, raw: bool = False
    ) -> tuple[FloatArray, FloatArray]: ...
    def joints_deg(self) -> list[float]: ...
    def load_program(self, text: str) -> str: ...
    def execute(self, name: str, args: list[float]) -> str: ...
    def status(self) -> dict[str, Any]: ...
    def abort(self) -> str: ...
    def close(self) -> None: ...


class EmulatorClient:
    """The emulator service as a controller; its clock only moves when ``wait`` advances it."""

    def __init__(self, base_url: str, timeout_s: float = 30.0, realtime: float | None = None) -> None:
        self.base_url = base_url.rstrip("/")
        self.realtime = realtime
        self.phase = "connect"
        try:
            self._http = httpx.Client(base_url=self.base_url, timeout=timeout_s)
        except (httpx.InvalidURL, ValueError) as err:
            raise ControllerError(self.phase, f"invalid controller URL {base_url!r}: {err}") from err

    def __enter__(self) -> EmulatorClient:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def close(self) -> None:
        self._http.close()

    def _call(self, method: str, path: str, **kw: Any) -> httpx.Response:
        try:
            r = self._http.request(method, path, **kw)
        except (httpx.HTTPError, httpx.InvalidURL, ValueError) as err:
            raise ControllerError(
                self.phase, f"controller at {self.base_url} unreachable ({type(err).__name__}: {err})"
            ) from err
        if r.status_code >= 400:
            raise ControllerError(self.phase, f"controller answered {r.status_code}: {r.text[:300]}")
        return r

    def time_s(self) -> float:
        return float(self._call("GET", "/v1/clock").json()["time_s"])

    def wait(self, seconds: float) -> float:
        if seconds <= 0:
            return self.time_s()
        body: dict[str, Any] = {"seconds": round(seconds, 6)}
        if self.realtime is not None:
            body["realtime"] = self.realtime
        return float(self._call("POST", "/v1/clock/advance", json=body).json()["time_s"])

    def read_wrench(
        self, t0_s: float, t1_s: float, rate_hz: float, raw: bool = False
    ) -> tuple[FloatArray, FloatArray]:
        """The configured filter stage, or with ``raw`` the unfiltered filter 0 (N, N m)."""
        params = {"t0": t0_s, "t1": t1_s, "rate_hz": rate_hz, "format": "f64", "raw": raw}
        r = self._call("GET", "/v1/wrench", params=params)
        rows = np.frombuffer(r.content, dtype="<f8").reshape(-1, 7)
        return rows[:, 0].copy(), rows[:, 1:].copy()

    def joints_deg(self) -> list[float]:
        return [float(x) for x in self._call("GET", "/v1/robot").json()["joints_deg"]]

    def load_program(self, text: str) -> str:
        return str(self._call("POST", "/v1/programs", json={"text": text}).json()["reply"])

    def execute(self, name: str, args: list[float]) -> str:
        cmd = f"EXECUTE {name}(" + ", ".join(f"{a:.6f}" for a in args) + ")"
        return str(self._call("POST", "/v1/monitor", json={"command": cmd}).json()["reply"])

    def status(self) -> dict[str, Any]:
        data: dict[str, Any] = self._call("GET", "/v1/robot").json()
        return data

    def abort(self) -> str:
        return str(self._call("POST", "/v1/monitor", json={"command": "ABORT"}).json()["reply"])
