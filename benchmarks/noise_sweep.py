"""Where each estimator breaks down: frequency, amplitude and damping errors against noise.

    python benchmarks/noise_sweep.py [--seeds 20]

Synthetic windows of 2 periods at 1 kHz (f = 1.9 Hz, zeta = 0.005, no second mode), white
noise sigma = a fraction of the amplitude. "Breaks down" = the 95th-percentile frequency error
exceeds 1 % or the estimator refuses. Writes benchmarks/results/noise_sweep.json.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from vplus_bridge.core.errors import DampingError
from vplus_bridge.core.extrema import estimate_extrema
from vplus_bridge.core.fit import estimate_fit

RESULTS = Path(__file__).parent / "results"
LEVELS = [0.001, 0.003, 0.01, 0.03, 0.1, 0.2, 0.3, 0.5]
F_HZ, ZETA = 1.9, 0.005


def window(noise: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    w = 2 * math.pi * F_HZ
    a = ZETA * w / math.sqrt(1 - ZETA**2)
    t = 5.0 - np.arange(int(2 / F_HZ * 1000))[::-1] / 1000.0
    tau = t - 5.0
    y = 0.3 + np.exp(-a * tau) * np.cos(w * tau - 0.7) + rng.normal(0, noise, t.size)
    return t, y


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", type=int, default=20)
    args = ap.parse_args()
    table: dict[str, list[dict[str, float]]] = {}
    for name, fn in (("fit", estimate_fit), ("extrema", estimate_extrema)):
        rows = []
        for noise in LEVELS:
            f_err, a_err, z_err, refused = [], [], [], 0
            for seed in range(args.seeds):
                t, y = window(noise, seed)
                try:
                    est = fn(t, y)
                except DampingError:
                    refused += 1
                    continue
                f_err.append(abs(est.frequency_hz / F_HZ - 1))
                a_err.append(abs(est.oscillation.rereferenced(5.0).amplitude - 1))  # truth: 1 at t = 5 s
                z_err.append(abs(est.oscillation.damping_ratio - ZETA))

            def p95(x: list[float]) -> float:
                return float(np.percentile(x, 95)) if x else math.inf

            rows.append(
                {
                    "noise_fraction": noise,
                    "freq_err_p95": p95(f_err),
                    "amp_err_p95": p95(a_err),
                    "zeta_err_p95": p95(z_err),
                    "refused": refused,
                }
            )
        table[name] = rows
    breakdown = {
        name: next((r["noise_fraction"] for r in rows if r["freq_err_p95"] > 0.01 or r["refused"] > 0), None)
        for name, rows in table.items()
    }
    print(f"{'noise':>6} | {'fit f/A/zeta p95':>28} | {'extrema f/A/zeta p95':>28}")
    for i, noise in enumerate(LEVELS):
        cells = []
        for name in ("fit", "extrema"):
            r = table[name][i]
            cells.append(
                f"{r['freq_err_p95']:.1e}/{r['amp_err_p95']:.1e}/{r['zeta_err_p95']:.1e} r{r['refused']}"
            )
        print(f"{noise:6.3f} | {cells[0]:>28} | {cells[1]:>28}")
    print("breakdown (first noise level with p95 frequency error > 1 % or a refusal):", breakdown)
    RESULTS.mkdir(parents=True, exist_ok=True)
    out = {"seeds": args.seeds, "levels": LEVELS, "table": table, "breakdown": breakdown}
    (RESULTS / "noise_sweep.json").write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
