#!/usr/bin/env python3
"""The camera and friction study (issue 35, item 6; docs/robustness.md section 8).

Runs `iivs sweep` maps of the cascade, the kinematic law (kinematic_pd) and classical IBVS on
the Zebra Zero and UR5 scenarios in the sampled mode (the controller at 1 kHz, frames at
30 per second: servo.latency_compensation and the watchdog act in the controller's discrete
update only), over latency, drop-out rate, pixel noise and Coulomb friction, with and without
latency compensation, and (the cascade) with and without the friction term in rho. Each map's
sweep.csv and sweep.json go to docs/robustness/camera/<scenario>_<form>_<map>/, the tables to
docs/robustness/camera/tables.md.

Usage: scripts/camera_study.py [IIVS_BINARY] [--only SUBSTRING] [--tables]
  (default binary target/release/iivs; --only runs the maps whose name holds SUBSTRING;
  --tables only rewrites tables.md from the committed CSVs). Standard library only.
"""
import csv
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "docs", "robustness", "camera")
SCENARIOS = {
    "zebra": "scenarios/zebra_zero_cascade.toml",
    "ur5": "scenarios/ur5_planar.toml",
}
FORMS = ["cascade", "kinematic_pd", "ibvs"]

# The image unit of these scenarios' cameras (K_p of (71)) is not a pixel: the study takes the
# Section VI camera's scale, 600 px per metre in the task plane (f = 6 mm, 10 um pixels, 1 m
# away), and K_p maps 1 m to 1 image unit on its first axis, so 1 px = 1/600 image unit
# (sensor.pixel_size; sensor.noise_px is then in px).
PX = 1.0 / 600.0
LATENCY = [0.0, 0.02, 0.04, 0.06, 0.08, 0.1]
DROPOUT = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]
NOISE_PX = [0.0, 0.4, 0.8, 1.2, 1.6, 2.0]
LATENCY_LIMIT = [0.1, 0.12, 0.14, 0.16, 0.18, 0.2, 0.22, 0.24, 0.26, 0.28, 0.3]
COULOMB = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
COMPENSATION = ["false", "true"]

# Every run: the sampled mode, 30 frames/s, 20 s. The maps with random draws (drop-outs, noise)
# run three seeds of the sensor's generator per point; the tables give the worst of them.
COMMON = ['sim.mode="sampled"', "sim.duration=20", "sensor.frame_rate=30"]
SEEDS = "sensor.seed=[1,2,3]"
# The cascade's sliding-mode law in its implicit discretisation (as tests/frame_watchdog.rs);
# the kinematic forms have none (only the default smoothing is accepted there).
FORM_SETS = {"cascade": ['robust.smoothing="implicit"'], "kinematic_pd": [], "ibvs": []}


def toml_list(values):
    return "[" + ",".join(repr(float(v)) if not isinstance(v, str) else v for v in values) + "]"


def maps():
    """(name, scenario, sets, varies) of every map."""
    out = []
    for sc, path in SCENARIOS.items():
        for form in FORMS:
            sets = COMMON + [f'servo.form="{form}"'] + FORM_SETS[form]
            comp = f"servo.latency_compensation={toml_list(COMPENSATION)}"
            out.append((f"{sc}_{form}_latency", path, sets, [
                f"sensor.latency={toml_list(LATENCY)}",
                f"sensor.dropout_rate={toml_list(DROPOUT)}", comp, SEEDS]))
            out.append((f"{sc}_{form}_noise", path, sets + [f"sensor.pixel_size={PX!r}"], [
                f"sensor.noise_px={toml_list(NOISE_PX)}",
                f"sensor.latency={toml_list(LATENCY)}", comp, SEEDS]))
            friction = ["plant.coulomb=[" + ",".join(f"[{c!r},{c!r}]" for c in COULOMB) + "]"]
            if form == "cascade":
                friction.append(f"robust.rho.coulomb={toml_list(COULOMB)}")
            out.append((f"{sc}_{form}_friction", path, sets, friction))
            if form == "cascade":
                # The scenario's own continuous law (boundary layer of (69), perfect camera),
                # where rho sets the gain inside the layer.
                out.append((f"{sc}_cascade_frictioncontinuous", path,
                            ["sim.duration=20", 'servo.form="cascade"'], friction))
    # Where the Zebra Zero cascade's latency limit lies, with and without compensation (the
    # 0..100 ms axis above tracks throughout).
    sets = COMMON + ['servo.form="cascade"'] + FORM_SETS["cascade"]
    out.append(("zebra_cascade_latencylimit", SCENARIOS["zebra"], sets, [
        f"sensor.latency={toml_list(LATENCY_LIMIT)}",
        f"servo.latency_compensation={toml_list(COMPENSATION)}"]))
    return out


def run_map(binary, name, scenario, sets, varies, tmp):
    args = [binary, "sweep", scenario, "--no-figure", "--threads", "2"]
    for v in varies:
        args += ["--vary", v]
    for s in sets:
        args += ["--set", s]
    out = os.path.join(tmp, name)
    args += ["--out", out]
    start = time.time()
    p = subprocess.run(args, capture_output=True, text=True, cwd=ROOT)
    if p.returncode != 0:
        sys.exit(f"{name}: {' '.join(args)}\n{p.stderr}")
    dest = os.path.join(OUT, name)
    os.makedirs(dest, exist_ok=True)
    for f in ["sweep.csv", "sweep.json"]:
        shutil.copy(os.path.join(out, f), os.path.join(dest, f))
    print(f"[{name}] {time.time() - start:.0f} s", flush=True)


def read(name):
    with open(os.path.join(OUT, name, "sweep.csv"), newline="") as f:
        return list(csv.DictReader(f))


def num(v):
    try:
        return float(v)
    except ValueError:
        return v


def cell(rs):
    """The worst residual (max |e_c| over the last quarter) of the runs of a point (its seeds)
    that completed, and, when not every run tracked, how many did and what the others did
    ("nt": completed, not tracking)."""
    if isinstance(rs, dict):
        rs = [rs]
    done = [float(r["max_ec_last_quarter"]) for r in rs if r["status"] == "completed"]
    n, ok = len(rs), tracked(rs)
    fails = sorted({r["status"] if r["status"] != "completed" else "nt"
                    for r in rs if not r["verdict"].startswith("tracked")})
    res = f"{max(done):.2e}" if done else ""
    if ok == n:
        return res
    if n == 1:
        return f"{res} (nt)" if done else fails[0]
    return f"{res} ({ok}/{n}; {', '.join(fails)})" if done else f"{', '.join(fails)} (0/{n})"


def label(key, v):
    x = num(v)
    if key == "sensor.noise_px":
        return f"{x:.1f} px"
    if key == "sensor.latency":
        return f"{x * 1e3:.0f} ms"
    if key == "sensor.dropout_rate":
        return f"{x * 100:.0f} %"
    if key == "plant.coulomb":
        return v.strip("[]").split(",")[0] + " N m"
    if key == "robust.rho.coulomb":
        return f"{x:g} N m"
    return v


def grid(rs, row_key, col_key, title):
    rows, cols = [], []
    for r in rs:
        if r[row_key] not in rows:
            rows.append(r[row_key])
        if r[col_key] not in cols:
            cols.append(r[col_key])
    out = [f"#### {title}", "",
           f"| {row_key} \\ {col_key} | " + " | ".join(label(col_key, c) for c in cols) + " |",
           "|---|" + "---|" * len(cols)]
    for rv in rows:
        line = [label(row_key, rv)]
        for cv in cols:
            m = [r for r in rs if r[row_key] == rv and r[col_key] == cv]
            line.append(cell(m) if m else "")
        out.append("| " + " | ".join(line) + " |")
    return "\n".join(out) + "\n"


def tracked(rs):
    """Runs whose verdict is tracked (tracked_chattering included)."""
    return sum(r["verdict"].startswith("tracked") for r in rs)


def map_tables(name):
    rs = read(name)
    sc, rest = name.split("_", 1)
    form, kind = rest.rsplit("_", 1)
    head = f"{'Zebra Zero' if sc == 'zebra' else 'UR5'}, {form}"
    parts = []
    if kind == "latencylimit":
        t = f"{head}: beyond 100 ms, latency compensation off and on ({tracked(rs)}/{len(rs)} tracked)"
        parts.append(grid(rs, "servo.latency_compensation", "sensor.latency", t))
    elif kind in ("latency", "noise"):
        row = "sensor.dropout_rate" if kind == "latency" else "sensor.noise_px"
        for comp in COMPENSATION:
            sub = [r for r in rs if r["servo.latency_compensation"] == comp]
            t = f"{head}: {kind} map, latency compensation {'on' if comp == 'true' else 'off'}"
            t += f" ({tracked(sub)}/{len(sub)} tracked)"
            parts.append(grid(sub, row, "sensor.latency", t))
    elif form == "cascade":
        how = ("continuous mode, boundary layer, perfect camera" if kind == "frictioncontinuous"
               else "sampled, implicit law")
        t = (f"{head} ({how}): Coulomb friction in the plant against its bound in rho "
             f"({tracked(rs)}/{len(rs)} tracked)")
        parts.append(grid(rs, "plant.coulomb", "robust.rho.coulomb", t))
    else:
        rows = ["| plant.coulomb | " + " | ".join(label("plant.coulomb", r["plant.coulomb"])
                                                  for r in rs) + " |",
                "|---|" + "---|" * len(rs),
                "| residual | " + " | ".join(cell(r) for r in rs) + " |",
                "| peak \\|tau\\| (N m) | " + " | ".join(f"{float(r['peak_tau']):.3g}"
                                                        for r in rs) + " |"]
        parts.append(f"#### {head}: Coulomb friction in the plant ({tracked(rs)}/{len(rs)} tracked)\n\n"
                     + "\n".join(rows) + "\n")
    return "\n".join(parts)


def pick(rs, **kv):
    """The rows whose columns (keys with "__" for ".") hold these values."""
    return [r for r in rs if all(r[k.replace("__", ".")] == v for k, v in kv.items())]


def summary():
    """One row per robot and form: the runs that tracked per map (compensation off / on) and the
    worst residual at the maps' 100 ms corners."""
    heads = ["robot, form", "latency map off / on (of 108)", "noise map off / on (of 108)",
             "100 ms, no drops, off / on", "100 ms, 50 % drops, off / on",
             "100 ms, 2 px, off / on", "friction map (sampled)"]
    out = ["| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
    for sc in SCENARIOS:
        for form in FORMS:
            lat, noise = read(f"{sc}_{form}_latency"), read(f"{sc}_{form}_noise")
            fr = read(f"{sc}_{form}_friction")
            line = [f"{'Zebra Zero' if sc == 'zebra' else 'UR5'}, {form}"]
            for rs in (lat, noise):
                line.append(" / ".join(str(tracked(pick(rs, servo__latency_compensation=c)))
                                       for c in COMPENSATION))
            corners = [(lat, {"sensor__dropout_rate": "0.0"}),
                       (lat, {"sensor__dropout_rate": "0.5"}),
                       (noise, {"sensor__noise_px": repr(NOISE_PX[-1])})]
            for rs, kv in corners:
                line.append(" / ".join(cell(pick(rs, sensor__latency="0.1",
                                                 servo__latency_compensation=c, **kv))
                                       for c in COMPENSATION))
            line.append(f"{tracked(fr)}/{len(fr)}")
            out.append("| " + " | ".join(line) + " |")
    return "\n".join(out) + "\n"


def tables():
    names = [m[0] for m in maps() if os.path.exists(os.path.join(OUT, m[0], "sweep.csv"))]
    text = ["# The camera and friction study (scripts/camera_study.py)", "",
            "Sampled mode (1 kHz controller, the cascade's implicit law), 30 frames/s, 20 s per run "
            "(the continuous friction maps: the scenario's own law and camera). Each cell: the "
            "worst true max |e_c| over the last quarter (image units) over the point's runs "
            "(three sensor seeds in the latency and noise maps), then, when not every run "
            "tracked, how many did and what the others did ('nt': completed, not tracking). "
            "Noise: 1 px = 1/600 image unit.",
            "", "#### Runs that tracked, and the worst residual at the 100 ms corners", "",
            summary()]
    text += [map_tables(n) for n in names]
    with open(os.path.join(OUT, "tables.md"), "w") as f:
        f.write("\n".join(text))
    print(f"wrote {OUT}/tables.md")


def main():
    args = sys.argv[1:]
    only = None
    if "--only" in args:
        i = args.index("--only")
        only = args[i + 1]
        del args[i:i + 2]
    if "--tables" in args:
        tables()
        return
    binary = os.path.abspath(args[0]) if args else os.path.join(ROOT, "target", "release", "iivs")
    os.makedirs(OUT, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        for name, scenario, sets, varies in maps():
            if only is None or only in name:
                run_map(binary, name, scenario, sets, varies, tmp)
    tables()


if __name__ == "__main__":
    main()
