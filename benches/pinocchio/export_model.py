#!/usr/bin/env python3
"""Python half of the Pinocchio timing benchmark.

Loads a URDF with Python Pinocchio and writes two files:

  * <model-out>: a plain-text description of the Pinocchio model that bench.cpp
    rebuilds with Model::addJoint / appendBodyToJoint / addFrame, so the C++
    program needs neither Pinocchio's URDF parser nor its compiled library.
    It also carries a few reference results at the first state, which bench.cpp
    reproduces before timing anything (a wrongly rebuilt model fails loudly).
  * benches/pinocchio/states_<robot>.csv: 1000 random states (q, v, a, tau), one
    row each, header q_<joint>..., v_<joint>..., a_<joint>..., tau_<joint>....
    q holds one angle per revolute or continuous joint (iivs's convention);
    bench.cpp turns a continuous joint's angle into Pinocchio's (cos, sin).
    The Rust benchmarks read the very same file.

Model file format (whitespace-separated, one record per line, angles in rad,
SI units, rotations as 9 numbers row by row):

    iivs-pinocchio-model 1
    robot <name>
    urdf <path>
    nq <nq> nv <nv>
    joint <name> <parent index> <type> <axis x y z> <translation 3> <rotation 9>
          <mass> <com 3> <inertia about com: xx xy xz yy yz zz>
    frame <name> <parent joint index> <translation 3> <rotation 9>
    check <what> <n> <n numbers>      (what: rnea crba aba J Jdot position)

<type> is one of RX RY RZ RU (revolute, unaligned axis), PX PY PZ PU, RUBX RUBY
RUBZ RUBU (continuous).  Joint i (1-based, in Pinocchio's order) has parent
index < i; 0 is the universe.  The body inertia is Pinocchio's model.inertias[i],
i.e. the inertia of the joint's link with every link fixed to it merged in.
"""

import argparse
import csv
import math
import os
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))

DEFAULT_LINK = {"two_link_planar": ["ee"], "ur5": ["tool0", "ee_link"], "panda": ["panda_hand", "panda_link8"],
                "zebra_zero": ["tool"]}


def joint_type(jm):
    s = jm.shortname()
    table = {"JointModelRX": "RX", "JointModelRY": "RY", "JointModelRZ": "RZ",
             "JointModelRevoluteUnaligned": "RU",
             "JointModelPX": "PX", "JointModelPY": "PY", "JointModelPZ": "PZ",
             "JointModelPrismaticUnaligned": "PU",
             "JointModelRUBX": "RUBX", "JointModelRUBY": "RUBY", "JointModelRUBZ": "RUBZ",
             "JointModelRevoluteUnboundedUnaligned": "RUBU"}
    if s not in table:
        raise SystemExit(f"joint model {s} is not supported by the benchmark")
    return table[s]


def joint_axis(model, i):
    """Axis of a one-dof joint, read off its motion subspace."""
    jm = model.joints[i]
    jd = jm.createData()
    jm.calc(jd, pin.neutral(model))  # takes the full configuration vector
    S = np.array(jd.S).reshape(6, -1)[:, 0]
    t = joint_type(jm)
    ax = S[:3] if t.startswith("P") else S[3:]
    return ax / np.linalg.norm(ax)


def limits(urdf_path):
    root = ET.parse(urdf_path).getroot()
    out = {}
    for j in root.findall("joint"):
        lim = j.find("limit")
        if j.get("type") in ("revolute", "prismatic") and lim is not None:
            lo, hi = lim.get("lower"), lim.get("upper")
            if lo is not None and hi is not None:
                lo, hi = float(lo), float(hi)
                if math.isfinite(lo) and math.isfinite(hi) and lo < hi:
                    out[j.get("name")] = (lo, hi)
    return out


def to_pin_q(model, q):
    qp = np.zeros(model.nq)
    for i in range(1, model.njoints):
        jm = model.joints[i]
        x = q[jm.idx_v]
        if jm.nq == 2:
            qp[jm.idx_q], qp[jm.idx_q + 1] = math.cos(x), math.sin(x)
        else:
            qp[jm.idx_q] = x
    return qp


def nums(a):
    return " ".join(repr(float(x)) for x in np.asarray(a).ravel())


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("urdf")
    ap.add_argument("--link", help="frame for the Jacobian benchmarks (default: per robot, else the last link)")
    ap.add_argument("--model-out", required=True)
    ap.add_argument("--states-out", help="default benches/pinocchio/states_<robot>.csv")
    ap.add_argument("--n-states", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()

    robot = os.path.splitext(os.path.basename(args.urdf))[0]
    model = pin.buildModelFromUrdf(args.urdf)
    model.gravity.linear = np.array([0.0, 0.0, -9.81])
    data = model.createData()
    for i in range(1, model.njoints):
        if model.joints[i].nv != 1:
            raise SystemExit(f"{model.names[i]}: only one-dof joints are supported")

    root = ET.parse(args.urdf).getroot()
    link_names = [l.get("name") for l in root.findall("link")]
    if args.link:
        link = args.link
    else:
        cands = [c for c in DEFAULT_LINK.get(robot, []) if model.existFrame(c, pin.BODY)]
        link = cands[0] if cands else link_names[-1]
    if not model.existFrame(link, pin.BODY):
        raise SystemExit(f"no link named {link} in {args.urdf}")
    fid = model.getFrameId(link, pin.BODY)
    frame = model.frames[fid]

    # ---- states (same sampling rules as scripts/pinocchio_reference.py) ----
    lim = limits(args.urdf)
    rng = np.random.default_rng(args.seed)
    names = list(model.names)[1:]
    nv = model.nv
    states = []
    for _ in range(args.n_states):
        q = np.array([rng.uniform(*lim.get(n, (-math.pi, math.pi))) for n in names])
        v = rng.uniform(-2.0, 2.0, nv)
        a = rng.uniform(-2.0, 2.0, nv)
        tau = rng.uniform(-5.0, 5.0, nv)
        states.append((q, v, a, tau))
    states_out = args.states_out or os.path.join(HERE, f"states_{robot}.csv")
    with open(states_out, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow([f"{p}_{n}" for p in ("q", "v", "a", "tau") for n in names])
        for s in states:
            w.writerow([repr(float(x)) for x in np.concatenate(s)])

    # ---- model ----
    L = ["iivs-pinocchio-model 1", f"robot {robot}", f"urdf {args.urdf}", f"nq {model.nq} nv {model.nv}"]
    for i in range(1, model.njoints):
        jm = model.joints[i]
        M = model.jointPlacements[i]
        I = model.inertias[i]
        Ic = I.inertia
        L.append(" ".join([
            "joint", model.names[i], str(model.parents[i]), joint_type(jm), nums(joint_axis(model, i)),
            nums(M.translation), nums(M.rotation), repr(float(I.mass)), nums(I.lever),
            nums([Ic[0, 0], Ic[0, 1], Ic[0, 2], Ic[1, 1], Ic[1, 2], Ic[2, 2]])]))
    L.append(" ".join(["frame", link, str(frame.parentJoint), nums(frame.placement.translation),
                       nums(frame.placement.rotation)]))

    # ---- checks at the first state ----
    q, v, a, tau = states[0]
    qp = to_pin_q(model, q)
    rnea = pin.rnea(model, data, qp, v, a).copy()
    M = pin.crba(model, data, qp).copy()
    M = np.triu(M) + np.triu(M, 1).T
    ddq = pin.aba(model, data, qp, v, tau).copy()
    J = pin.computeFrameJacobian(model, data, qp, fid, pin.LOCAL_WORLD_ALIGNED)
    pin.computeJointJacobiansTimeVariation(model, data, qp, v)
    dJ = pin.getFrameJacobianTimeVariation(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
    pos = data.oMf[fid].translation
    for what, arr in (("rnea", rnea), ("crba", M), ("aba", ddq), ("J", J), ("Jdot", dJ), ("position", pos)):
        arr = np.asarray(arr)
        L.append(f"check {what} {arr.size} {nums(arr)}")

    os.makedirs(os.path.dirname(os.path.abspath(args.model_out)), exist_ok=True)
    with open(args.model_out, "w") as f:
        f.write("\n".join(L) + "\n")
    print(f"export_model: {robot}: nq={model.nq} nv={nv} link={link} (parent joint "
          f"{model.names[frame.parentJoint]}); wrote {args.model_out} and {states_out}", file=sys.stderr)


if __name__ == "__main__":
    main()
