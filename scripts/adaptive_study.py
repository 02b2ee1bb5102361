#!/usr/bin/env python3
"""The adaptive inner law's study (issue 34, item 4; docs/robustness.md section 6).

Runs `iivs simulate` for every cell (so that the torque's total variation, the chattering
measure, can be read off the trajectory at 1 kHz), writes one CSV per study into
docs/robustness/adaptive/ and the tables to docs/robustness/adaptive/tables.md.

Usage: scripts/adaptive_study.py [IIVS_BINARY] [--only NAME]   (default target/release/iivs)
Standard library only.
"""
import csv
import json
import math
import os
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "docs", "robustness", "adaptive")
ZEBRA = os.path.join(ROOT, "scenarios", "zebra_zero_cascade.toml")

# The inner laws compared: the scenario's robust law, the adaptive law, and the adaptive law
# with the robust term (k_r of [robust.adaptive]).
ADAPTIVE = ['robust.law="adaptive"']
ADAPTIVE_ROBUST = ADAPTIVE + ["robust.adaptive.k_r=0.5"]
# Section V's light arm, small curve and K_D = 2 start the estimate 0.38 m/s off (s(0)): a
# large Gamma learns a 16-fold mass error within the run, the box keeps the transient bounded.
ADAPTIVE_S5 = ADAPTIVE + ["robust.adaptive.gamma=1000.0", 'robust.adaptive.projection="box"',
                          "robust.adaptive.box_scale=[0.2,80.0]"]
ADAPTIVE_ROBUST_S5 = ADAPTIVE_S5 + ["robust.adaptive.k_r=0.5"]


def run(binary, scenario, sets, tmp):
    """One simulate run: its summary and the torque's total variation per second."""
    args = [binary, "simulate"] + ([scenario] if scenario else [])
    for s in ["sim.output_rate=1000.0"] + sets:
        args += ["--set", s]
    out = tempfile.mkdtemp(dir=tmp)
    args += ["--out", out, "--no-figures"]
    p = subprocess.run(args, capture_output=True, text=True)
    path = os.path.join(out, "summary.json")
    if not os.path.exists(path):
        return {"status": "refused", "message": (p.stderr or p.stdout).strip().splitlines()[-1]}
    summary = json.load(open(path))
    summary["tv_per_s"] = torque_variation(os.path.join(out, "trajectory.csv"))
    return summary


def torque_variation(path):
    """sum_k |tau(t_k+1) - tau(t_k)|_1 / duration over the recorded rows."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(row for row in f if not row.startswith("#")))
    if len(rows) < 2:
        return float("nan")
    total, prev = 0.0, None
    for r in rows:
        tau = (float(r["tau1"]), float(r["tau2"]))
        if prev is not None:
            total += abs(tau[0] - prev[0]) + abs(tau[1] - prev[1])
        prev = tau
    duration = float(rows[-1]["t"]) - float(rows[0]["t"])
    return total / duration if duration > 0 else float("nan")


FIELDS = ["status", "verdict", "max_ec_norm_last_quarter", "peak_tau", "tv_per_s",
          "saturated_fraction", "wall_seconds", "message"]


def study(binary, name, cells, tmp):
    """cells: (labels dict, scenario, sets). Writes OUT/name.csv; returns the rows."""
    def one(cell):
        labels, scenario, sets = cell
        r = run(binary, scenario, sets, tmp)
        row = dict(labels)
        row.update({k: r.get(k, "") for k in FIELDS})
        print(f"[{name}] {labels} {row['status']} {row['max_ec_norm_last_quarter']}", flush=True)
        return row
    with ThreadPoolExecutor(max_workers=2) as pool:
        rows = list(pool.map(one, cells))
    keys = list(cells[0][0].keys()) + FIELDS
    with open(os.path.join(OUT, f"{name}.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    return rows


def mass_cells():
    """Section 3's sweep (Section V, calibrated camera, 40 s) for each inner law."""
    base = ["sim.duration=40.0", 'servo.form="calibrated"']
    cells = []
    for mass in [0.25, 1.0, 4.0, 16.0, 64.0]:
        m = [f"robot.plant_mass_scale={mass}"]
        for m_bar in [0.1, 1.0, 20.0, 100.0]:
            cells.append(({"mass": mass, "law": f"robust M-bar {m_bar}"}, None,
                          base + m + [f"robust.rho.m_bar={m_bar}"]))
        cells.append(({"mass": mass, "law": "adaptive"}, None, base + m + ADAPTIVE_S5))
        cells.append(({"mass": mass, "law": "adaptive + robust"}, None,
                      base + m + ADAPTIVE_ROBUST_S5))
    return cells


def speed_cells():
    """Section 2's Zebra Zero speed sweep (plant 20 % heavier, 30 s) for each inner law."""
    cells = []
    for omega in [0.1, 0.2, 0.5, 1.0, 2.0, 5.0]:
        base = ["sim.duration=30.0", f"reference.omega={omega}"]
        for law, sets in [("robust", []), ("adaptive", ADAPTIVE),
                          ("adaptive + robust", ADAPTIVE_ROBUST)]:
            cells.append(({"omega": omega, "law": law}, ZEBRA, base + sets))
    return cells


def headline_cells():
    """The issue's "Done means" runs on the Zebra Zero cascade scenario (60 s)."""
    m16 = ["robot.plant_mass_scale=16.0", "robot.torque_limits=false"]
    m_bar = ['robust.rho={form="paper70", m_bar=0.1}']
    sampled = ['sim.mode="sampled"', "sim.control_period=0.001"]
    return [
        ({"case": "plant 1.2x", "law": "robust"}, ZEBRA, []),
        ({"case": "plant 1.2x", "law": "adaptive"}, ZEBRA, ADAPTIVE),
        ({"case": "plant 1.2x", "law": "adaptive + robust"}, ZEBRA, ADAPTIVE_ROBUST),
        ({"case": "plant 1.2x sampled 1 ms", "law": "adaptive"}, ZEBRA, ADAPTIVE + sampled),
        ({"case": "plant 1.2x sampled 35 ms (63 s)", "law": "adaptive"}, ZEBRA,
         ADAPTIVE + ['sim.mode="sampled"', "sim.control_period=0.035", "sim.duration=63.0",
                     f"sim.output_rate={1 / 0.035!r}"]),
        ({"case": "plant 1.2x sampled 1 ms", "law": "robust (implicit)"}, ZEBRA,
         sampled + ['robust.smoothing="implicit"']),
        ({"case": "plant 16x, no torque limits", "law": "robust M-bar 0.1"}, ZEBRA, m16 + m_bar),
        ({"case": "plant 16x, no torque limits", "law": "adaptive"}, ZEBRA, m16 + ADAPTIVE),
        ({"case": "plant 16x, no torque limits", "law": "adaptive + robust"}, ZEBRA,
         m16 + ADAPTIVE_ROBUST),
    ]


def fmt(v):
    try:
        x = float(v)
    except (TypeError, ValueError):
        return str(v)
    return "-" if math.isnan(x) else f"{x:.3g}"


def table(rows, keys, title):
    cols = keys + ["status", "verdict", "max_ec_norm_last_quarter", "peak_tau", "tv_per_s"]
    heads = keys + ["status", "verdict", "max \\|e_c\\| last quarter", "peak \\|tau\\| (N m)",
                    "TV(tau) / s (N m/s)"]
    out = [f"### {title}", "", "| " + " | ".join(heads) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        out.append("| " + " | ".join(fmt(r[c]) for c in cols) + " |")
    return "\n".join(out) + "\n"


def main():
    args = sys.argv[1:]
    only = None
    if "--only" in args:
        i = args.index("--only")
        only = args[i + 1]
        del args[i:i + 2]
    binary = args[0] if args else os.path.join(ROOT, "target", "release", "iivs")
    os.makedirs(OUT, exist_ok=True)
    studies = [("headline", headline_cells, ["case", "law"], "The Zebra Zero cascade (60 s)"),
               ("mass", mass_cells, ["mass", "law"],
                "Plant mass error (Section V, calibrated camera, 40 s)"),
               ("speed", speed_cells, ["omega", "law"],
                "Trajectory speed (Zebra Zero, plant 20 % heavier, 30 s)")]
    with tempfile.TemporaryDirectory() as tmp:
        for name, cells, keys, title in studies:
            if only in (None, name):
                study(binary, name, cells(), tmp)
    parts = []
    for name, _, keys, title in studies:
        path = os.path.join(OUT, f"{name}.csv")
        if os.path.exists(path):
            with open(path, newline="") as f:
                parts.append(table(list(csv.DictReader(f)), keys, title))
    with open(os.path.join(OUT, "tables.md"), "w") as f:
        f.write("# The adaptive inner law's study (scripts/adaptive_study.py)\n\n"
                + "\n".join(parts))
    print(f"wrote {OUT}/tables.md")


if __name__ == "__main__":
    main()
