#!/usr/bin/env python3
"""A scaled default for the adaptive law's Gamma, measured (docs/robustness.md section 6).

Gamma = 1 (the default) treats every base parameter alike, though they differ by orders of
magnitude. The scaled choice measured here is gamma_i = c * max(|pi0_i|, 0.05 max_j |pi0_j|)^2
(pi0 the nominal URDF's base parameters, read off the run's first row of trajectory.csv's
pi_hat_* columns): with it, 1/2 pi-tilde^T Gamma^-1 pi-tilde weighs each parameter's relative
error alike. For each run: the status, the last-quarter max |e_c|, the peak |tau|, the largest
relative deviation of an estimate from the plant's base parameter over the run
(|pi-hat_i - pi_i| / max(|pi_i|, 0.05 max_j |pi_j|)), and the relative distance of pi-hat from
pi at the start and at the end (summary.json's `estimates`).

Usage: scripts/adaptive_gamma_scale.py [IIVS_BINARY]   (default target/release/iivs)
Standard library only; about a minute on 2 cores.
"""
import csv
import json
import math
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ZEBRA = os.path.join(ROOT, "scenarios", "zebra_zero_cascade.toml")
CASES = [("Section V, 40 s", None, "sim.duration=40"), ("Zebra Zero cascade, 60 s", ZEBRA, "sim.duration=60")]
SCALES = [1.0, 10.0]


def run(binary, out, scenario, sets):
    cmd = [binary, "simulate", "--no-figures", "--out", out] + ([scenario] if scenario else [])
    for s in sets:
        cmd += ["--set", s]
    subprocess.run(cmd, check=True, capture_output=True)
    summary = json.load(open(os.path.join(out, "summary.json")))
    with open(os.path.join(out, "trajectory.csv")) as f:
        rows = list(csv.reader(f))
    header, data = rows[0], [[float(x) for x in r] for r in rows[1:]]
    est = summary["estimates"]
    idx = [header.index(e["column"]) for e in est]
    truth = [e["plant"] for e in est]
    floor = 0.05 * max(abs(t) for t in truth)
    dev = max(max(abs(r[i] - t) / max(abs(t), floor) for i, t in zip(idx, truth)) for r in data)
    norm = math.sqrt(sum(t * t for t in truth))
    dist = lambda v: math.sqrt(sum((a - t) ** 2 for a, t in zip(v, truth))) / norm
    nominal = [data[0][i] for i in idx]
    final = [e["final_value"] for e in est]
    return summary, dev, dist(nominal), dist(final), nominal


def main():
    binary = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "target", "release", "iivs")
    print("| case | Gamma | status | max \\|e_c\\| last quarter | peak \\|tau\\| (N m) "
          "| largest relative deviation | \\|pi-hat - pi\\| / \\|pi\\| start -> end |")
    print("|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for case, scenario, duration in CASES:
            base = ['robust.law="adaptive"', duration]
            gammas = [("1 (default)", [])]
            nominal = None
            for k, (label, extra) in enumerate(gammas + [(c, None) for c in SCALES]):
                if extra is None:
                    floor = 0.05 * max(abs(x) for x in nominal)
                    g = [label * max(abs(x), floor) ** 2 for x in nominal]
                    extra = ["robust.adaptive.gamma=[" + ",".join(f"{x:.6g}" for x in g) + "]"]
                    label = f"{label:g} max(\\|pi0_i\\|, floor)^2"
                out = os.path.join(tmp, f"{len(case)}_{k}")
                s, dev, start, end, nom = run(binary, out, scenario, base + extra)
                nominal = nominal or nom
                print(f"| {case} | {label} | {s['status']} | {s['max_ec_norm_last_quarter']:.3e} "
                      f"| {s['peak_tau']:.1f} | {dev:.2f} | {start:.3f} -> {end:.3f} |", flush=True)


if __name__ == "__main__":
    main()
