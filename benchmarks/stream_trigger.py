"""In-process cost of a stream's triggering chunk, step by step, warm and after a gap.

    python -m benchmarks.stream_trigger [--repeats 300] [--gap-s 0.02]

The stream of ``benchmarks.speed`` (the steel strip, a 300-sample backlog, then 20-sample
chunks) is replayed to find its triggering chunk; that chunk's work is then repeated and
timed per step: the readiness check (which holds the fit), the plan (model, profile, V+ text,
response), the response's JSON text, and the store's write. Three conditions:

- ``warm``: back to back;
- ``after_sleep``: after sleeping ``--gap-s`` (a stream's pace: the CPU may go idle);
- ``after_spin``: after spinning ``--gap-s`` on this thread (the CPU stays busy).

Writes benchmarks/results/stream_trigger.json (median and p99 per step, ms).
"""

from __future__ import annotations

import argparse
import gc
import json
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from benchmarks.planning_latency import steel_window
from benchmarks.speed import STREAM_BACKLOG, STREAM_CHUNK, _body
from vplus_bridge.api.routers.streams import readiness
from vplus_bridge.api.schemas import PlanRequest
from vplus_bridge.core.planner import warm_up
from vplus_bridge.service import plan_from_arrays, store_plan
from vplus_bridge.settings import Settings
from vplus_bridge.storage import PlanStore

RESULTS = Path(__file__).parent / "results"
STEPS = ("readiness", "plan", "response_json", "store", "total")


def trigger_samples(req: PlanRequest, t: np.ndarray, w: np.ndarray) -> int:
    """Samples in the window when the stream triggers (the chunking of ``benchmarks.speed``)."""
    for n in range(STREAM_BACKLOG, t.size + STREAM_CHUNK, STREAM_CHUNK):
        n = min(n, t.size)
        if readiness(req, t[:n], w[:n])[0] is not None:
            return n
    raise RuntimeError("the stream never triggers")


def _stats(ms: list[float]) -> dict[str, float]:
    a = np.asarray(ms)
    return {"median_ms": float(np.median(a)), "p99_ms": float(np.percentile(a, 99)), "n": int(a.size)}


def _spin(seconds: float) -> None:
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        pass


def measure(
    req: PlanRequest,
    t: np.ndarray,
    w: np.ndarray,
    store: PlanStore,
    repeats: int,
    before: Callable[[], None],
) -> dict[str, dict[str, float]]:
    """Time each step of the triggering chunk ``repeats`` times, calling ``before`` first."""
    settings = Settings()
    times: dict[str, list[float]] = {k: [] for k in STEPS}
    for _ in range(repeats):
        before()
        t0 = time.perf_counter()
        est, _, _ = readiness(req, t, w)
        t1 = time.perf_counter()
        planned = plan_from_arrays(req, t, w, settings, est)
        t2 = time.perf_counter()
        _ = planned.response_json
        t3 = time.perf_counter()
        store_plan(store, planned, req)
        t4 = time.perf_counter()
        for key, (a, b) in zip(STEPS, ((t0, t1), (t1, t2), (t2, t3), (t3, t4), (t0, t4)), strict=True):
            times[key].append((b - a) * 1e3)
    return {k: _stats(v) for k, v in times.items()}


def main(argv: list[str] | None = None) -> dict[str, object]:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=300)
    ap.add_argument("--gap-s", type=float, default=0.02, help="the gap before each repeat (s)")
    ap.add_argument("--out", type=Path, default=RESULTS / "stream_trigger.json", help="the results file")
    args = ap.parse_args(argv)
    t, w = steel_window()
    header = _body(t, w)
    header["wrench"] = {"t0_s": float(t[0]), "sample_rate_hz": 1000.0}
    req = PlanRequest.model_validate(header)
    n = trigger_samples(req, t, w)
    t, w = t[:n], w[:n]
    warm_up()
    gc.freeze()
    conditions: dict[str, Callable[[], None]] = {
        "warm": lambda: None,
        "after_sleep": lambda: time.sleep(args.gap_s),
        "after_spin": lambda: _spin(args.gap_s),
    }
    out: dict[str, object] = {"trigger_samples": n, "gap_s": args.gap_s, "repeats": args.repeats}
    with (
        tempfile.TemporaryDirectory(prefix="vplus-trigger-") as tmp,
        PlanStore(Path(tmp) / "p.sqlite3") as store,
    ):
        measure(req, t, w, store, 20, conditions["warm"])  # caches, the store's first pages
        for name, before in conditions.items():
            out[name] = measure(req, t, w, store, args.repeats, before)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2) + "\n")
    print(json.dumps(out, indent=2))
    return out


if __name__ == "__main__":
    main()
