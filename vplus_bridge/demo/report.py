"""The main job: the seed's experiment through the two services, as users would run it.

``vplus-bridge demo`` starts ``vplus-emulator serve`` and ``vplus-bridge serve`` on free
127.0.0.1 ports, configures one cell per strip, excites each strip with a fast robot motion and
runs the skill through ``POST /v1/cells/{id}/damp``; then a small sweep over initial amplitudes
(released deflections) for the residual-against-amplitude figure. Prints the table and writes
``demo.json``, the plots and the generated ``.v2`` programs to the output folder.
"""

from __future__ import annotations

import json
import math
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx

from vplus_bridge.demo.services import cell_config, running

STRIPS = {"steel": (0.53, 0.035), "aluminium": (1.00, 0.080), "brass": (0.73, 0.118)}
CASES = (
    ("cantilever", "smooth"),
    ("cantilever", "cosine"),
    ("translational", "cosine"),
    ("rotational", "cosine"),
)
EXCITE_JOINT1_DEG = 1.5  # a fast joint-1 move leaves the strips at roughly 6-10 % of L
SWEEP = (0.02, 0.06, 0.10)
SWEEP_CASES = (("cantilever", "smooth"), ("translational", "cosine"))
REST = [0.0, 19.3117, -5.4094, 0.0, 76.0977, 0.0]


def _cell(emu: str, strip: str, model: str, profile: str) -> dict[str, Any]:
    L, m = STRIPS[strip]
    return cell_config(emu, L, m, model, profile)


def _run_case(
    c: httpx.Client,
    emu: str,
    bridge: str,
    strip: str,
    model: str,
    profile: str,
    excite: str,
    amp: float,
    seed: int,
) -> dict[str, Any]:
    L = STRIPS[strip][0]
    sc = c.post(emu + "/v1/scenario", json={"strip": {"name": strip}, "seed": seed}).json()
    zeta, omega = sc["damping_ratios"][0], 2 * math.pi * sc["natural_frequencies_hz"][0]
    c.post(emu + "/v1/clock/advance", json={"seconds": 0.1})
    if excite == "motion":
        target = [REST[0] + EXCITE_JOINT1_DEG, *REST[1:]]
        c.post(emu + "/v1/excite", json={"kind": "motion", "joints_deg": target, "speed_pct": 100})
        for _ in range(100):  # the skill is called right after the motion: let it finish
            c.post(emu + "/v1/clock/advance", json={"seconds": 0.05})
            if not c.get(emu + "/v1/robot").json()["moving"]:
                break
    else:
        c.post(emu + "/v1/excite", json={"kind": "deflection", "tip_fraction": amp})
    t_call = c.get(emu + "/v1/clock").json()["time_s"]
    cell_id = f"{strip}.{model}.{profile}"
    c.put(f"{bridge}/v1/cells/{cell_id}", json=_cell(emu, strip, model, profile)).raise_for_status()
    r = c.post(f"{bridge}/v1/cells/{cell_id}/damp")
    r.raise_for_status()
    res = r.json()
    motion = res["motion"]
    period = 1.0 / res["estimate"]["frequency_hz"]
    c.post(emu + "/v1/clock/advance", json={"seconds": 2 * period})
    before = c.get(emu + "/v1/truth", params={"t0": t_call + 0.5, "t1": motion["start_s"]}).json()
    after = c.get(emu + "/v1/truth", params={"t0": motion["end_s"]}).json()
    start = max(abs(x) for x in before["tip_m"][-int(1000 * period) :]) / L
    residual = max(abs(x) for x in after["tip_m"]) / L
    program = c.get(bridge + res["vplus"]["url"]).text
    full = c.get(emu + "/v1/truth", params={"t0": 0.1}).json()  # from the excitation on
    return {
        "strip": strip,
        "model": model,
        "profile": profile,
        "excitation": excite,
        "initial_pct_L": 100 * start,
        "residual_pct_L": 100 * residual,
        "skill_s": res["phases"]["skill_s"],
        "free_decay_s": math.log(start / residual) / (zeta * omega) if residual > 0 else math.inf,
        "plan_id": res["plan_id"],
        "program": program,
        "tip_t_s": [t - 0.1 for t in full["t_s"]],
        "tip_m": full["tip_m"],
    }


def _plots(out: Path, rows: list[dict[str, Any]], sweep: list[dict[str, Any]], free: dict[str, Any]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 4))
    ax.plot(free["t_s"], [100 * x / 0.53 for x in free["tip_m"]], lw=0.6, label="free decay (no skill)")
    steel = next(
        r for r in rows if r["strip"] == "steel" and r["model"] == "cantilever" and r["profile"] == "smooth"
    )
    ax.plot(
        steel["tip_t_s"],
        [100 * x / 0.53 for x in steel["tip_m"]],
        lw=0.8,
        label="with the skill (cantilever + smooth)",
    )
    ax.set_xlabel("time after the excitation (s)")
    ax.set_ylabel("steel tip deflection (% of L)")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "tip_deflection.png", dpi=120)
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), sharey=True)
    for ax, strip in zip(axes, STRIPS, strict=True):
        for model, profile in SWEEP_CASES:
            pts = sorted(
                (r["initial_pct_L"], r["residual_pct_L"])
                for r in sweep
                if r["strip"] == strip and r["model"] == model and r["profile"] == profile
            )
            ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o", label=f"{model} + {profile}")
        ax.set_title(strip)
        ax.set_xlabel("initial amplitude (% of L)")
        ax.set_yscale("log")
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel("residual amplitude (% of L)")
    axes[0].legend(fontsize=8)
    fig.suptitle("Residual against initial amplitude (cf. the seed's Figure 6)")
    fig.tight_layout()
    fig.savefig(out / "residual_vs_initial.png", dpi=120)


def run_demo(out_dir: str, seeds: int = 1) -> int:
    out = Path(out_dir)
    (out / "programs").mkdir(parents=True, exist_ok=True)
    t_start = time.monotonic()
    tmp = Path(tempfile.mkdtemp(prefix="vplus-demo-"))
    env = {"VPLUS_BRIDGE_DATABASE_PATH": str(tmp / "bridge.sqlite3")}
    rows: list[dict[str, Any]] = []
    sweep: list[dict[str, Any]] = []
    with (
        running("emulator.cli", {}, tmp) as emu,
        running("vplus_bridge.cli", env, tmp) as bridge,
        httpx.Client(timeout=300) as c,
    ):
        print(f"emulator {emu}, bridge {bridge}", file=sys.stderr)
        jobs = [(s, m, p, "motion", 0.0, k) for s in STRIPS for m, p in CASES for k in range(seeds)]
        jobs += [(s, m, p, "deflection", a, 0) for s in STRIPS for m, p in SWEEP_CASES for a in SWEEP]
        for i, (strip, model, profile, excite, amp, seed) in enumerate(jobs, start=1):
            print(
                f"\r[{i}/{len(jobs)}] {strip} {model}+{profile} ({excite})      ",
                end="",
                file=sys.stderr,
                flush=True,
            )
            row = _run_case(c, emu, bridge, strip, model, profile, excite, amp, seed)
            (rows if excite == "motion" else sweep).append(row)
            name = f"{strip}_{model}_{profile}_{excite}{'' if excite == 'motion' else int(100 * amp)}.v2"
            (out / "programs" / name).write_bytes(row.pop("program").encode("ascii"))
        print("\r[free decay]" + " " * 40, end="", file=sys.stderr, flush=True)
        c.post(emu + "/v1/scenario", json={"strip": {"name": "steel"}}).raise_for_status()
        c.post(emu + "/v1/clock/advance", json={"seconds": 0.1})
        c.post(
            emu + "/v1/excite",
            json={"kind": "motion", "joints_deg": [REST[0] + EXCITE_JOINT1_DEG, *REST[1:]], "speed_pct": 100},
        )
        c.post(emu + "/v1/clock/advance", json={"seconds": 12.0})
        truth = c.get(emu + "/v1/truth", params={"t0": 0.1}).json()
        free = {"t_s": [t - 0.1 for t in truth["t_s"]], "tip_m": truth["tip_m"]}
    print(file=sys.stderr)
    _plots(out, rows, sweep, free)
    print(
        f"{'strip':10} {'model + profile':26} {'initial %L':>10} {'residual %L':>11} {'skill s':>8} {'free decay s':>12}"
    )
    for r in rows:
        print(
            f"{r['strip']:10} {r['model'] + ' + ' + r['profile']:26} {r['initial_pct_L']:10.2f} {r['residual_pct_L']:11.3f} "
            f"{r['skill_s']:8.2f} {r['free_decay_s']:12.1f}"
        )
    print("skill s: from the end of the excitation motion to the end of the adjustment (seed: 2.3-2.7 s);")
    print("free decay s: what the undamped strip needs to reach the same residual.")
    summary = [{k: v for k, v in r.items() if k not in ("tip_t_s", "tip_m")} for r in rows + sweep]
    (out / "demo.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(
        f"wrote {out}/demo.json, tip_deflection.png, residual_vs_initial.png, programs/*.v2 in {time.monotonic() - t_start:.0f} s"
    )
    return 0
