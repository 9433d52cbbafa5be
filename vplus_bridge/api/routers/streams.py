"""``WS /v1/streams``: stream a wrench window; get the plan the moment the estimate is reliable.

Protocol (JSON text frames unless noted):

1. client -> ``{plan request without wrench.samples}`` (``wrench.t0_s`` and
   ``wrench.sample_rate_hz`` are needed only for chunks without times);
2. server -> ``{"type": "ready"}``;
3. client -> chunks: ``{"t_s": [...], "samples": [[fx, fy, fz, mx, my, mz], ...]}`` or
   ``{"samples": [...]}`` (times from t0_s and the rate), or binary frames of little-endian
   float64 rows ``t, fx, fy, fz, mx, my, mz``;
4. server -> ``{"type": "progress", ...}`` after each chunk until the estimate is reliable
   (``extrema``: the third extremum is confirmed; ``fit``: at least one period with the
   frequency known to 0.2 %), then ``{"type": "plan", ...the POST /v1/plans body...,
   "trigger_time_s", "latency_ms"}`` and the server closes the stream (1000).
   Any bad input: ``{"type": "error", "field", "reason"}`` and close (1008 for auth, 1003 for
   bad data, 1011 for a server fault). Idle longer than ``stream_timeout_s``: error and close.
"""

from __future__ import annotations

import asyncio
import json
import time

import numpy as np
from fastapi import APIRouter, WebSocket, WebSocketDisconnect
from pydantic import ValidationError

from vplus_bridge.api.deps import websocket_token_ok
from vplus_bridge.api.offload import run_sized
from vplus_bridge.api.schemas import PlanRequest
from vplus_bridge.core.errors import DampingError
from vplus_bridge.core.estimate import SignalEstimate
from vplus_bridge.core.extrema import estimate_extrema
from vplus_bridge.core.fit import estimate_fit
from vplus_bridge.core.geometry import Geometry, estimate_deflection_axis, scalar_signal
from vplus_bridge.service import PlannedProgram, geometry_of, plan_from_arrays, store_plan
from vplus_bridge.settings import Settings
from vplus_bridge.storage import PlanStore
from vplus_bridge.vplus.names import check_name

router = APIRouter(tags=["streams"])

#: The fit is "reliable" once its frequency is known to this relative one-sigma uncertainty.
FIT_READY_REL_STD = 0.002
FIT_READY_PERIODS = 1.0


class StreamError(Exception):
    def __init__(self, field: str, reason: str) -> None:
        super().__init__(reason)
        self.field, self.reason = field, reason


def _numbers(values: list[object]) -> bool:
    """Every value is a JSON number: an int or a float, not a bool or a string (as POST holds them)."""
    return all(type(x) is float or type(x) is int for x in values)


class WindowBuffer:
    """The samples received so far, checked as they arrive."""

    def __init__(self, req: PlanRequest, max_samples: int) -> None:
        self.t0, self.rate = req.wrench.t0_s, req.wrench.sample_rate_hz
        self.max_samples = max_samples
        self._t: list[np.ndarray] = []
        self._w: list[np.ndarray] = []
        self.count = 0
        self.last_t = -np.inf

    def add_json(self, text: str) -> None:
        try:
            msg = json.loads(text)
        except json.JSONDecodeError as err:
            raise StreamError("chunk", f"not JSON: {err.msg}") from err
        if not isinstance(msg, dict) or set(msg) - {"t_s", "samples"} or "samples" not in msg:
            raise StreamError("chunk", 'a JSON chunk is {"t_s": [...], "samples": [[6 values], ...]}')
        rows = msg["samples"]
        if not isinstance(rows, list) or not all(isinstance(r, list) and _numbers(r) for r in rows):
            raise StreamError("chunk.samples", "samples must be rows of 6 numbers (not strings or booleans)")
        try:
            w = np.asarray(rows, dtype=float)
        except (TypeError, ValueError, OverflowError) as err:  # ragged rows; an integer beyond float
            raise StreamError("chunk.samples", "samples must be rows of 6 finite numbers") from err
        if w.ndim != 2 or w.shape[1] != 6:
            raise StreamError(
                "chunk.samples", f"each sample must be [fx, fy, fz, mx, my, mz]; got shape {w.shape}"
            )
        if "t_s" in msg:
            if not isinstance(msg["t_s"], list) or not _numbers(msg["t_s"]):
                raise StreamError("chunk.t_s", "t_s must be numbers (not strings or booleans)")
            try:
                t = np.asarray(msg["t_s"], dtype=float)
            except OverflowError as err:  # an integer beyond float
                raise StreamError("chunk.t_s", "t_s must be finite numbers") from err
            if t.shape != (w.shape[0],):
                raise StreamError("chunk.t_s", f"{t.size} times for {w.shape[0]} samples")
        else:
            if self.t0 is None or self.rate is None:
                raise StreamError(
                    "chunk.t_s", "no t_s, and the first message gave no wrench.t0_s and sample_rate_hz"
                )
            t = self.t0 + (self.count + np.arange(w.shape[0])) / self.rate
        self._append(t, w)

    def add_binary(self, data: bytes) -> None:
        if len(data) % 56:
            raise StreamError(
                "chunk", f"a binary chunk is float64 rows of 7 (t + 6 wrench); got {len(data)} bytes"
            )
        rows = np.frombuffer(data, dtype="<f8").reshape(-1, 7)
        self._append(rows[:, 0].astype(float), rows[:, 1:].astype(float))

    def _append(self, t: np.ndarray, w: np.ndarray) -> None:
        if t.size == 0:
            return
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(w))):
            raise StreamError("chunk.samples", "non-finite value in the chunk")
        if t[0] <= self.last_t or np.any(np.diff(t) <= 0):
            raise StreamError("chunk.t_s", "time must increase strictly, also across chunks")
        if self.count + t.size > self.max_samples:
            raise StreamError(
                "chunk.samples", f"more than {self.max_samples} samples without a reliable estimate"
            )
        self._t.append(t)
        self._w.append(w)
        self.count += t.size
        self.last_t = float(t[-1])

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        if len(self._t) > 1:
            self._t, self._w = [np.concatenate(self._t)], [np.vstack(self._w)]
        return self._t[0], self._w[0]


def readiness(
    req: PlanRequest,
    t: np.ndarray,
    w: np.ndarray,
    min_periods: float = FIT_READY_PERIODS,
    geometry: Geometry | None = None,
) -> tuple[SignalEstimate | None, str, float]:
    """Is the estimate reliable yet? ``(estimate or None, status, trigger_time_s)``.

    ``geometry``: the request's, made once per stream (:func:`vplus_bridge.service.geometry_of`).
    """
    geometry = geometry or geometry_of(req)
    try:
        d = geometry.deflection_axis
        if d is None:
            d, _ = estimate_deflection_axis(w, geometry)
        s = scalar_signal(w, geometry, d)
        if req.estimator == "extrema":
            est = estimate_extrema(t, s)
            return est, "third extremum confirmed", float(est.quality["confirmed_at_s"])
        est = estimate_fit(t, s)
    except DampingError as err:
        return None, err.reason, float("nan")
    rel = est.std["frequency_hz"] / est.frequency_hz
    periods = float(est.quality["window_periods"])
    if periods >= min_periods and rel <= FIT_READY_REL_STD:
        return est, "fit reliable", float(t[-1])
    return None, f"fit: {periods:.2f} periods, frequency +-{100 * rel:.2f} %", float("nan")


def _plan_when_ready(
    req: PlanRequest,
    geometry: Geometry,
    t: np.ndarray,
    w: np.ndarray,
    settings: Settings,
    store: PlanStore,
) -> tuple[PlannedProgram | None, str, float]:
    """Per chunk, in one go: the readiness check and, once ready, plan and storage."""
    ready, status, trigger = readiness(req, t, w, geometry=geometry)
    if ready is None:
        return None, status, trigger
    planned = plan_from_arrays(req, t, w, settings, ready, geometry=geometry)
    store_plan(store, planned, req)
    return planned, status, trigger


async def _send_error(ws: WebSocket, field: str, reason: str, code: int) -> None:
    try:
        await ws.send_json({"type": "error", "field": field, "reason": reason})
        await ws.close(code=code)
    except (RuntimeError, WebSocketDisconnect):
        pass


@router.websocket("/v1/streams")
async def stream(ws: WebSocket) -> None:
    if not websocket_token_ok(ws):
        await ws.close(code=1008, reason="missing or wrong bearer token")
        return
    await ws.accept()
    settings: Settings = ws.app.state.settings
    store: PlanStore = ws.app.state.store
    try:
        first = await asyncio.wait_for(ws.receive_text(), settings.stream_timeout_s)
        try:
            header = json.loads(first)
            if isinstance(header, dict) and "wrench" not in header:
                header["wrench"] = {}
            req = PlanRequest.model_validate(header)
        except (json.JSONDecodeError, ValidationError) as err:
            reason = str(err) if isinstance(err, json.JSONDecodeError) else _validation_reason(err)
            await _send_error(ws, "request", reason, 1003)
            return
        if req.wrench.samples is not None or req.wrench.data is not None or req.wrench.t_s is not None:
            await _send_error(ws, "wrench", "the first message carries no samples; send them as chunks", 1003)
            return
        try:
            check_name(req.program_name)
            geometry = geometry_of(req)
        except DampingError as err:
            await _send_error(ws, err.field, err.reason, 1003)
            return
        await ws.send_json({"type": "ready"})
        buf = WindowBuffer(req, settings.max_samples)
        while True:
            async with asyncio.timeout(settings.stream_timeout_s):  # no task per chunk (wait_for)
                msg = await ws.receive()
            if msg["type"] == "websocket.disconnect":
                return
            received = time.perf_counter()
            try:
                if msg.get("bytes") is not None:
                    buf.add_binary(msg["bytes"])
                else:
                    buf.add_json(msg.get("text") or "")
            except StreamError as err:
                await _send_error(ws, err.field, err.reason, 1003)
                return
            t, w = buf.arrays()
            if t.size < 16:
                await ws.send_json({"type": "progress", "samples": int(t.size), "status": "collecting"})
                continue
            window_s = float(t[-1] - t[0])
            try:
                planned, status, trigger = await run_sized(
                    t.size, ws.app.state.busy_poll, _plan_when_ready, req, geometry, t, w, settings, store
                )
            except DampingError as err:
                await _send_error(ws, err.field, err.reason, 1003)
                return
            if planned is None:
                if window_s > settings.stream_max_s:
                    await _send_error(
                        ws, "chunk", f"no reliable estimate after {window_s:.1f} s: {status}", 1003
                    )
                    return
                await ws.send_json(
                    {"type": "progress", "samples": int(t.size), "window_s": window_s, "status": status}
                )
                continue
            # the stored JSON text of the response, with the stream's fields in front
            head = {"type": "plan", "trigger_time_s": trigger}
            head["latency_ms"] = (time.perf_counter() - received) * 1e3
            await ws.send_text(json.dumps(head, separators=(",", ":"))[:-1] + "," + planned.response_json[1:])
            await ws.close(code=1000)
            return
    except TimeoutError:
        await _send_error(ws, "stream", f"nothing received for {settings.stream_timeout_s:g} s", 1003)
    except WebSocketDisconnect:
        return
    except Exception as err:  # a server fault must still end the stream cleanly
        await _send_error(ws, "server", f"internal error: {type(err).__name__}", 1011)


def _validation_reason(err: ValidationError) -> str:
    parts = []
    for e in err.errors()[:5]:
        loc = ".".join(str(x) for x in e.get("loc", ()))
        parts.append(f"{loc}: {e.get('msg')}")
    return "; ".join(parts)
