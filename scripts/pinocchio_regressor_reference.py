#!/usr/bin/env python3
"""Reference joint-torque regressors from Pinocchio, for the Rust tests (issue 34).

For each robot, loads robots/<robot>.urdf with Pinocchio (fixed base, gravity (0, 0, -9.81)),
draws random states from a fixed seed and writes tests/data/regressor/<robot>.json with, per
state, q, v, a (one coordinate per joint, as scripts/pinocchio_reference.py writes them) and
Pinocchio's computeJointTorqueRegressor Y (nv x 10 nv, rows and column blocks in Pinocchio's
joint order, named in "joints"), plus every body's dynamic parameters (toDynamicParameters:
m, m c, I about the body frame's origin as xx, xy, yy, xz, yz, zz) in "parameters".

Run from the repository root, with Pinocchio installed (pip install pin):

    python scripts/pinocchio_regressor_reference.py
"""

import argparse
import json
import os
import sys

import numpy as np
import pinocchio as pin

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from pinocchio_reference import ALL_ROBOTS, GRAVITY, Coords, rows, urdf_joints, vec  # noqa: E402


def reference(urdf_path, n_samples, seed):
    ujoints, _ = urdf_joints(urdf_path)
    model = pin.buildModelFromUrdf(urdf_path)
    model.gravity.linear = np.array(GRAVITY)
    data = model.createData()
    coords = Coords(model, ujoints)
    nv = model.nv
    params = np.concatenate([model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)])
    rng = np.random.default_rng(seed)
    samples = []
    for _ in range(n_samples):
        q = coords.sample_q(rng)
        v = rng.uniform(-2.0, 2.0, nv)
        a = rng.uniform(-2.0, 2.0, nv)
        qp = coords.to_pin(q)
        y = pin.computeJointTorqueRegressor(model, data, qp, v, a).copy()
        tau = pin.rnea(model, data, qp, v, a)
        err = float(np.max(np.abs(y @ params - tau)))
        assert err <= 1e-9 * max(1.0, float(np.max(np.abs(tau)))), f"Y pi != rnea by {err}"
        samples.append({"q": vec(q), "v": vec(v), "a": vec(a), "Y": rows(y)})
    return {
        "pinocchio": pin.__version__,
        "joints": [model.names[i] for i in range(1, model.njoints)],
        "parameters": vec(params),
        "samples": samples,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robots", nargs="*", default=ALL_ROBOTS)
    ap.add_argument("--samples", type=int, default=4)
    ap.add_argument("--seed", type=int, default=34)
    ap.add_argument("--out", default="tests/data/regressor")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    for robot in args.robots:
        out = reference(os.path.join("robots", f"{robot}.urdf"), args.samples, args.seed)
        path = os.path.join(args.out, f"{robot}.json")
        with open(path, "w") as f:
            json.dump(out, f)
        print(f"{path}: {len(out['samples'])} samples, {len(out['joints'])} joints")


if __name__ == "__main__":
    main()
