"""In-process planning latency: a 2 s window at 1 kHz from the FE steel strip, JR3-like delay.

    python benchmarks/planning_latency.py [--calls 1000]

Writes benchmarks/results/planning_latency.json (median and p99 per estimator and profile).
Target (issue "Damping core"): p99 <= 2 ms on the project machine for the default plan.
"""

from __future__ import annotations

import argparse
import gc
import json
import platform
import time
from pathlib import Path

import numpy as np
from scipy.signal import butter, lfilter

from emulator.physics.beam import StripBeam, StripProperties, decay_damping_ratio
from vplus_bridge.core.filters import SensorFilter
from vplus_bridge.core.geometry import Geometry
from vplus_bridge.core.planner import Workpiece, plan

RESULTS = Path(__file__).parent / "results"
#: Repeats of the fixed workload: about the default plan's duration (0.9 ms) here.
FIXED_REPEATS = 50


def steel_window(
    seed: int = 0, lowpass: tuple[np.ndarray, np.ndarray] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """2 s of the steel strip's clamp load at 1 kHz, from 10 % of L, 0.5 % noise.

    ``lowpass`` = (b, a) filters the load from the release on, as a sensor filter would.
    """
    ei = 200e9 * 0.018 * 0.0005**3 / 12.0
    props = StripProperties(0.50, 0.035 / 0.53, ei)
    probe = StripBeam(props, [0.0] * 6)
    beam = StripBeam(props, [decay_damping_ratio(float(probe.omega_n[0]), 0.1, 0.02, 30.0)] * 6)
    beam.reset(0.053)
    dt = 0.001
    history = np.zeros((2500, 6))
    for i in range(history.shape[0]):
        beam.step(dt, 0.0, 0.0)
        history[i, 0], history[i, 4] = beam.load_on_clamp()
    if lowpass is not None:
        history = lfilter(lowpass[0], lowpass[1], history, axis=0)
    rng = np.random.default_rng(seed)
    t = 0.5 + dt * np.arange(2000)
    w = history[500:].copy()
    w[:, 4] += rng.normal(0.0, 0.005 * np.max(np.abs(w[:, 4])), t.size)
    w[:, 0] += rng.normal(0.0, 0.005 * np.max(np.abs(w[:, 0])), t.size)
    return t, w


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--calls", type=int, default=1000)
    args = ap.parse_args()
    t, w = steel_window()
    # The extrema method needs the second mode filtered out (the seed used JR3 filter 4).
    lp_b, lp_a = butter(4, 4.0, fs=1000.0)
    t_lp, w_lp = steel_window(lowpass=(lp_b, lp_a))
    lowpass = SensorFilter("iir", b=tuple(lp_b), a=tuple(lp_a), sample_rate_hz=1000.0)
    geometry = Geometry.build([0, 0, 1], [1, 0, 0], [0, 0, 0])
    work = Workpiece(0.53, 0.035)
    gc.freeze()  # as the service does after start-up: no full collections over the loaded modules
    out: dict[str, object] = {
        "window": "2 s at 1 kHz (2000 samples), steel strip FE model, 0.5 % noise; "
        "fit: 128 ms delay; extrema: 4th-order 4 Hz Butterworth (declared as iir)",
        "calls": args.calls,
        "machine": {"python": platform.python_version(), "processor": platform.machine()},
        "results": {},
    }
    results: dict[str, dict[str, float]] = {}
    x = np.linspace(0.0, 1.0, 2000)

    def fixed_workload() -> None:
        """Single-threaded element-wise numpy work of about the default plan's duration."""
        for _ in range(FIXED_REPEATS):
            np.cos(np.exp(x) * 3.0)

    for estimator in ("fit", "extrema"):
        for profile in ("smooth", "cosine"):
            flt = SensorFilter("delay", delay_s=0.128) if estimator == "fit" else lowpass
            tt, ww = (t, w) if estimator == "fit" else (t_lp, w_lp)
            kw = dict(estimator=estimator, profile=profile, sensor_filter=flt)
            for _ in range(10):
                plan(tt, ww, work, geometry, **kw)  # warm-up
            times, fixed = [], []
            for _ in range(args.calls):
                t0 = time.perf_counter()
                plan(tt, ww, work, geometry, **kw)
                t1 = time.perf_counter()
                fixed_workload()  # interleaved: it sees the same machine as the plan
                fixed.append(time.perf_counter() - t1)
                times.append(t1 - t0)
            ms, fx = np.array(times) * 1e3, np.array(fixed) * 1e3
            key = f"{estimator}+{profile}"
            results[key] = {
                "median_ms": float(np.median(ms)),
                "p99_ms": float(np.percentile(ms, 99)),
                "max_ms": float(np.max(ms)),
                "fixed_workload_median_ms": float(np.median(fx)),
                "fixed_workload_p99_ms": float(np.percentile(fx, 99)),
            }
            r = results[key]
            print(
                f"{key:16s} median {r['median_ms']:.3f} ms  p99 {r['p99_ms']:.3f} ms   "
                f"(fixed workload interleaved: median {r['fixed_workload_median_ms']:.3f}, "
                f"p99 {r['fixed_workload_p99_ms']:.3f})"
            )
    out["results"] = results
    out["fixed_workload"] = (
        f"{FIXED_REPEATS} x cos(exp(x) * 3) on 2000 samples, single-threaded, timed after every plan: "
        "the machine's own jitter at the same moments"
    )
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "planning_latency.json").write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {RESULTS / 'planning_latency.json'}")


if __name__ == "__main__":
    main()
