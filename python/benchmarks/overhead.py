"""Per-call cost of the Python binding against the Rust call and Pinocchio's Python binding:
rnea and crba on UR5, single calls and the batch form.

    python python/benchmarks/overhead.py [--iivs-bin target/release/iivs] [--n 1000]

Build the module in release first (`pip install ./python` or `maturin develop --release`) and
the CLI (`cargo build --release`), whose `iivs bench` gives the Rust figure (median ns per call).
Prints one table (median of repeats, ns per state); Pinocchio columns when `pin` is installed.
"""

import argparse
import json
import pathlib
import statistics
import subprocess
import time

import numpy as np

import iivs

ROOT = pathlib.Path(__file__).resolve().parents[2]
URDF = str(ROOT / "robots" / "ur5.urdf")


def per_call(fn, calls, repeats=15):
    """Median over repeats of the time per call (ns) of `calls` calls of fn(k)."""
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        for k in range(calls):
            fn(k)
        out.append((time.perf_counter_ns() - t0) / calls)
    return statistics.median(out)


def per_state(fn, n, repeats=15):
    """Median over repeats of one call of fn() over n states, per state (ns)."""
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        fn()
        out.append((time.perf_counter_ns() - t0) / n)
    return statistics.median(out)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--iivs-bin", default=str(ROOT / "target" / "release" / "iivs"))
    p.add_argument("--n", type=int, default=1000, help="states (batch size)")
    args = p.parse_args()

    rust = json.loads(subprocess.run(
        [args.iivs_bin, "bench", URDF, "--link", "tool0", "--only", "rnea,crba"],
        check=True, capture_output=True, text=True).stdout)["ns_per_call"]

    model = iivs.Model.from_urdf(URDF)
    data = model.create_data()
    rng = np.random.default_rng(7)
    n = args.n
    q = rng.uniform(-np.pi, np.pi, (n, model.nv))
    v = rng.uniform(-2, 2, (n, model.nv))
    a = rng.uniform(-2, 2, (n, model.nv))
    rows = {
        "rnea": {
            "rust": rust["rnea"],
            "iivs single": per_call(lambda k: iivs.rnea(model, data, q[k], v[k], a[k]), n),
            "iivs batch": per_state(lambda: iivs.rnea_batch(model, q, v, a), n),
        },
        "crba": {
            "rust": rust["crba"],
            "iivs single": per_call(lambda k: iivs.crba(model, data, q[k]), n),
            "iivs batch": per_state(lambda: iivs.crba_batch(model, q), n),
        },
    }
    try:
        import pinocchio as pin
    except ImportError:
        pin = None
    if pin is not None:
        pm = pin.buildModelFromUrdf(URDF)
        pd = pm.createData()
        # UR5's joints are revolute with the same order in both: q maps one to one.
        assert list(pm.names)[1:] == model.joint_names and pm.nq == model.nv
        rows["rnea"]["pin single"] = per_call(lambda k: pin.rnea(pm, pd, q[k], v[k], a[k]), n)
        rows["crba"]["pin single"] = per_call(lambda k: pin.crba(pm, pd, q[k]), n)

        def pin_loop_rnea():
            out = np.empty((n, pm.nv))
            for k in range(n):
                out[k] = pin.rnea(pm, pd, q[k], v[k], a[k])

        def pin_loop_crba():
            out = np.empty((n, pm.nv, pm.nv))
            for k in range(n):
                out[k] = pin.crba(pm, pd, q[k])

        rows["rnea"]["pin loop"] = per_state(pin_loop_rnea, n)
        rows["crba"]["pin loop"] = per_state(pin_loop_crba, n)
    cols = ["rust", "iivs single", "iivs batch", "pin single", "pin loop"]
    print(f"UR5, ns per state (median of 15; batch of {n}); iivs {iivs.__version__}"
          + (f", Pinocchio {pin.__version__}" if pin else ""))
    print("| call | " + " | ".join(c for c in cols) + " |")
    print("|---" * (len(cols) + 1) + "|")
    for name, r in rows.items():
        print(f"| {name} | " + " | ".join(f"{r[c]:.0f}" if c in r else "-" for c in cols) + " |")


if __name__ == "__main__":
    main()
