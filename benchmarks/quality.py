"""The seed's Figure 6 against the emulator: residual amplitude after one adjustment.

    python -m benchmarks.quality [--seeds 10] [--jobs 2] [--quick]

3 strips x (cantilever+smooth, cantilever+cosine, translational+cosine, rotational+cosine) x
initial amplitudes 2, 4, 6, 8, 10 % of L x seeds; JR3 filter 4 with the scenario's noise and
offsets; the full loop in-process (planner -> V+ program -> emulated controller -> FE strip).
Writes benchmarks/results/quality.json and benchmarks/results/figure6.png, decay.png.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from emulator.cell import Cell
from emulator.physics.workpieces import LIBRARY
from emulator.scenario import Scenario
from vplus_bridge.demo.emulated import run_emulated

RESULTS = Path(__file__).parent / "results"
CASES = (
    ("cantilever", "smooth"),
    ("cantilever", "cosine"),
    ("translational", "cosine"),
    ("rotational", "cosine"),
)
AMPLITUDES = (0.02, 0.04, 0.06, 0.08, 0.10)


def _one(job: tuple[str, str, str, float, int]) -> dict[str, float | str | int]:
    strip, model, profile, amp, seed = job
    r = run_emulated(LIBRARY[strip], amp, model, profile, seed=seed)
    return {
        "strip": strip,
        "model": model,
        "profile": profile,
        "initial": amp,
        "seed": seed,
        "start": r.start_amplitude,
        "residual": r.residual,
        "mode1_residual": r.mode1_residual,
        "skill_s": r.skill_s,
        "trajectory_rms_m": r.trajectory_rms_m,
    }


def _decay_figure(path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    strip = LIBRARY["steel"]
    free = Cell(Scenario(strip=strip))
    free.excite_deflection(0.10)
    free.advance(40.0)
    tf = free.truth(0, 40.0)
    damped = run_emulated(strip, 0.10, "cantilever", "smooth", seed=0)
    damped.cell.advance(40.0 - damped.cell.time_s)
    td = damped.cell.truth(0, 40.0)
    fig, ax = plt.subplots(2, 1, figsize=(9, 6), sharey=True)
    for a, t0, t1 in ((ax[0], 0, 40), (ax[1], 0, 4)):
        sel_f = (tf["t_s"] >= t0) & (tf["t_s"] <= t1)
        sel_d = (td["t_s"] >= t0 + 0.1) & (td["t_s"] <= t1)
        a.plot(tf["t_s"][sel_f], 100 * tf["tip_m"][sel_f] / strip.length_m, lw=0.6, label="free decay")
        a.plot(
            td["t_s"][sel_d] - 0.1,
            100 * td["tip_m"][sel_d] / strip.length_m,
            lw=0.8,
            label="with the skill (cantilever + smooth)",
        )
        a.set_xlabel("time after release (s)")
        a.set_ylabel("tip deflection (% of L)")
        a.grid(alpha=0.3)
    ax[0].legend(loc="upper right")
    ax[0].set_title("Steel strip released from 10 % of L (emulator, JR3 filter 4)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def _figure6(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 4), sharey=True)
    for ax, strip in zip(axes, LIBRARY, strict=True):
        for model, profile in CASES:
            xs, ys = [], []
            for amp in AMPLITUDES:
                sel = [
                    r["residual"]
                    for r in rows
                    if r["strip"] == strip
                    and r["model"] == model
                    and r["profile"] == profile
                    and r["initial"] == amp
                ]
                if sel:
                    xs.append(100 * amp)
                    ys.append(100 * float(np.mean(sel)))
            ax.plot(xs, ys, marker="o", label=f"{model} + {profile}")
        ax.set_title(strip)
        ax.set_xlabel("initial amplitude (% of L)")
        ax.set_yscale("log")
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel("residual amplitude (% of L), mean over seeds")
    axes[0].legend(fontsize=8)
    fig.suptitle("Residual relative amplitude after one adjustment (cf. the seed's Figure 6)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="2 seeds, amplitudes 2 and 10 %% only")
    args = ap.parse_args()
    amps = (0.02, 0.10) if args.quick else AMPLITUDES
    seeds = 2 if args.quick else args.seeds
    jobs = [(s, m, p, a, k) for s in LIBRARY for m, p in CASES for a in amps for k in range(seeds)]
    t0 = time.time()
    rows = []
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        for i, row in enumerate(pool.map(_one, jobs, chunksize=4), start=1):
            rows.append(row)
            if i % 10 == 0 or i == len(jobs):
                print(
                    f"\r{i}/{len(jobs)} runs, {time.time() - t0:.0f} s", end="", file=sys.stderr, flush=True
                )
    print(file=sys.stderr)
    table = []
    for strip in LIBRARY:
        for model, profile in CASES:
            for amp in amps:
                sel = [
                    r
                    for r in rows
                    if r["strip"] == strip
                    and r["model"] == model
                    and r["profile"] == profile
                    and r["initial"] == amp
                ]
                table.append(
                    {
                        "strip": strip,
                        "case": f"{model}+{profile}",
                        "initial_pct": 100 * amp,
                        "residual_pct": 100 * float(np.mean([r["residual"] for r in sel])),
                        "mode1_residual_pct": 100 * float(np.mean([r["mode1_residual"] for r in sel])),
                        "skill_s": float(np.mean([r["skill_s"] for r in sel])),
                        "max_trajectory_rms_mm": 1000 * float(np.max([r["trajectory_rms_m"] for r in sel])),
                    }
                )
    for row in table:
        print(
            f"{row['strip']:10} {row['case']:24} {row['initial_pct']:5.1f} % -> {row['residual_pct']:.3f} % (mode 1 {row['mode1_residual_pct']:.3f} %), skill {row['skill_s']:.2f} s"
        )
    RESULTS.mkdir(parents=True, exist_ok=True)
    out = {
        "seeds": seeds,
        "filter_stage": 4,
        "runs": len(rows),
        "seconds": time.time() - t0,
        "table": table,
        "rows": rows,
    }
    (RESULTS / "quality.json").write_text(json.dumps(out, indent=1) + "\n")
    _figure6(rows, RESULTS / "figure6.png")
    _decay_figure(RESULTS / "decay.png")
    print(f"wrote {RESULTS / 'quality.json'}, figure6.png, decay.png")
    _ = math


if __name__ == "__main__":
    main()
