"""The demo's table: per strip and model, the seed's experiment and what the skill achieves."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

from vplus_bridge.demo.inprocess import STRIPS, run

CASES = (
    ("cantilever", "smooth"),
    ("cantilever", "cosine"),
    ("translational", "cosine"),
    ("rotational", "cosine"),
)
SETTLE_S = 0.5


def free_decay_time_s(start_fraction: float, residual_fraction: float, zeta: float, omega: float) -> float:
    """Time the free decay needs from one amplitude to another (s)."""
    if residual_fraction <= 0:
        return math.inf
    return math.log(start_fraction / residual_fraction) / (zeta * omega)


def run_in_process_demo(out_dir: str, seeds: int = 1) -> int:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    total = len(STRIPS) * len(CASES) * seeds
    done = 0
    for strip in STRIPS:
        beam = strip.beam()
        zeta, omega = float(beam.zeta[0]), float(beam.damped_omega[0])
        for model, profile in CASES:
            residuals, starts, durations = [], [], []
            for seed in range(seeds):
                result = run(strip, 0.10, model, profile, seed=seed)
                residuals.append(result.residual)
                starts.append(result.start_amplitude)
                durations.append(
                    result.plan.profile.end_s
                )  # the release is at t = 0, the skill starts at SETTLE_S
                done += 1
                print(
                    f"\r[{done}/{total}] {strip.name} {model}+{profile}", end="", file=sys.stderr, flush=True
                )
            res = sum(residuals) / seeds
            start = sum(starts) / seeds
            rows.append(
                {
                    "strip": strip.name,
                    "model": model,
                    "profile": profile,
                    "initial_pct_L": 10.0,
                    "start_pct_L": 100 * start,
                    "residual_pct_L": 100 * res,
                    "skill_s": sum(durations) / seeds - 0.0,
                    "free_decay_s": free_decay_time_s(start, res, zeta, omega),
                }
            )
    print(file=sys.stderr)
    header = f"{'strip':10} {'model+profile':24} {'start %L':>8} {'resid %L':>9} {'skill s':>8} {'free decay s':>12}"
    print(header)
    for r in rows:
        print(
            f"{r['strip']:10} {r['model'] + '+' + r['profile']:24} {r['start_pct_L']:8.2f} "
            f"{r['residual_pct_L']:9.3f} {r['skill_s']:8.2f} {r['free_decay_s']:12.1f}"
        )
    print(
        "skill s: from the end of the robot motion (release) to the end of the adjustment; the seed reports 2.3-2.7 s"
    )
    (out / "demo.json").write_text(json.dumps(rows, indent=2) + "\n")
    print(f"wrote {out / 'demo.json'}")
    return 0
