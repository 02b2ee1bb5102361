#!/usr/bin/env python3
"""Reference data for the redundant planar tasks (issue 37), from Pinocchio and NumPy.

For each robot's three-joint planar task (UR5: shoulder_lift, elbow, wrist_1 to tool0;
Panda: joint2, joint4, joint6 to panda_hand_tcp; Zebra Zero: j2, j3, j5 to tool) the script
locks every other joint (at 0 when 0 lies within its URDF limits, else at the middle of them,
as iivs's `valid_lock_angle`) with Pinocchio's `buildReducedModel`, draws random states of the
three active joints (q uniform in the limits cut to [-pi, pi], qd uniform in [-2, 2]) and
writes tests/data/redundant/<robot>.json with, per state:

  from Pinocchio (fixed base, gravity (0, 0, -9.81), the reduced model):
    M      crba, symmetrised                        M_inv  computeMinverse, symmetrised
    C      computeCoriolisMatrix                    G      computeGeneralizedGravity
    J6     frame Jacobian, LOCAL_WORLD_ALIGNED      J6dot  its time variation
    p      the frame's world position
  and in NumPy, with E = [e1 e2] the plane's axes (written at the top level):
    y = E^T (p - origin), J = E^T J6[0:3], Jdot = E^T J6dot[0:3] (2 x k)
    Lambda = (J M^-1 J^T)^-1               (Khatib's task-space inertia)
    Jbar   = M^-1 J^T Lambda               (the dynamically consistent inverse, k x 2)
    N      = I - Jbar J                    (k x k; the torque projector is N^T = I - J^T Jbar^T)
    mu     = Jbar^T C qd - Lambda Jdot qd  (task Coriolis and centrifugal force)
    p_g    = Jbar^T G                      (task gravity force)
    tau0   random null-space input in [-20, 20] N m
    tau    = J^T (mu + p_g) + N^T tau0
    task_acceleration = J qdd + Jdot qd with qdd = Pinocchio's aba(q, qd, tau): zero up to
           rounding, since J M^-1 N^T = 0 and Lambda's dynamics with F = mu + p_g give 0.

The plane: n the first active joint's world axis (the angular part of its Jacobian column),
e1 world X projected on the plane and normalised (world Y if |X . n| > 0.9), e2 = n x e1,
origin the world origin. The Rust test passes this plane to the task, so nothing of iivs's
default-plane rule is assumed.

Run from the repository root (Pinocchio's `pin` wheel, numpy):

    python scripts/redundant_reference.py --samples 10 --seed 11 --out tests/data/redundant
"""

import argparse
import json
import math
import os
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

TASKS = {
    "ur5": ("tool0", ["shoulder_lift_joint", "elbow_joint", "wrist_1_joint"]),
    "panda": ("panda_hand_tcp", ["panda_joint2", "panda_joint4", "panda_joint6"]),
    "zebra_zero": ("tool", ["j2", "j3", "j5"]),
}
GRAVITY = [0.0, 0.0, -9.81]


def urdf_limits(path):
    out = {}
    for j in ET.parse(path).getroot().findall("joint"):
        lim = j.find("limit")
        if lim is not None and lim.get("lower") is not None and lim.get("upper") is not None:
            out[j.get("name")] = (float(lim.get("lower")), float(lim.get("upper")))
    return out


def lock_angle(limits):
    lo, hi = limits
    return 0.0 if lo <= 0.0 <= hi else 0.5 * (lo + hi)


def rows(a):
    return [[float(x) for x in r] for r in np.atleast_2d(np.asarray(a))]


def vec(a):
    return [float(x) for x in np.asarray(a).ravel()]


def symmetric(a):
    return np.triu(a) + np.triu(a, 1).T


def plane_of(normal):
    n = normal / np.linalg.norm(normal)
    first = np.array([1.0, 0.0, 0.0])
    if abs(n @ first) > 0.9:
        first = np.array([0.0, 1.0, 0.0])
    e1 = first - n * (n @ first)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    return e1, e2


def sample(rmodel, rdata, fid, E, q, qd, tau0):
    M = symmetric(pin.crba(rmodel, rdata, q).copy())
    m_inv = symmetric(pin.computeMinverse(rmodel, rdata, q).copy())
    C = pin.computeCoriolisMatrix(rmodel, rdata, q, qd).copy()
    G = pin.computeGeneralizedGravity(rmodel, rdata, q).copy()
    pin.computeJointJacobians(rmodel, rdata, q)
    pin.updateFramePlacements(rmodel, rdata)
    J6 = pin.getFrameJacobian(rmodel, rdata, fid, pin.LOCAL_WORLD_ALIGNED).copy()
    p = rdata.oMf[fid].translation.copy()
    pin.computeJointJacobiansTimeVariation(rmodel, rdata, q, qd)
    pin.updateFramePlacements(rmodel, rdata)
    J6dot = pin.getFrameJacobianTimeVariation(rmodel, rdata, fid, pin.LOCAL_WORLD_ALIGNED).copy()
    J, Jdot = E.T @ J6[:3], E.T @ J6dot[:3]
    lam = np.linalg.inv(J @ m_inv @ J.T)
    jbar = m_inv @ J.T @ lam
    k = len(q)
    N = np.eye(k) - jbar @ J
    mu = jbar.T @ C @ qd - lam @ Jdot @ qd
    p_g = jbar.T @ G
    tau = J.T @ (mu + p_g) + N.T @ tau0
    qdd = pin.aba(rmodel, rdata, q, qd, tau).copy()
    return {
        "q": vec(q), "qd": vec(qd), "tau0": vec(tau0),
        "M": rows(M), "M_inv": rows(m_inv), "C": rows(C), "G": vec(G),
        "J6": rows(J6), "J6dot": rows(J6dot), "position": vec(p),
        "y": vec(E.T @ p), "J": rows(J), "Jdot": rows(Jdot),
        "Lambda": rows(lam), "Jbar": rows(jbar), "N": rows(N), "mu": vec(mu), "p_g": vec(p_g),
        "tau": vec(tau), "qdd": vec(qdd), "task_acceleration": vec(J @ qdd + Jdot @ qd),
    }


def reference(robot, urdf, n_samples, seed):
    end_link, active = TASKS[robot]
    model = pin.buildModelFromUrdf(urdf)
    model.gravity.linear = np.array(GRAVITY)
    limits = urdf_limits(urdf)
    names = [model.names[i] for i in range(1, model.njoints)]
    assert all(model.joints[i].nq == 1 for i in range(1, model.njoints)), robot
    q_ref = np.zeros(model.nq)
    locked = []
    for i, name in enumerate(names):
        if name not in active:
            q_ref[i] = lock_angle(limits[name])
            locked.append((name, float(q_ref[i])))
    lock_ids = [model.getJointId(n) for n, _ in locked]
    rmodel = pin.buildReducedModel(model, lock_ids, q_ref)
    rmodel.gravity.linear = np.array(GRAVITY)
    rdata = rmodel.createData()
    assert [rmodel.names[i] for i in range(1, rmodel.njoints)] == active, robot
    fid = rmodel.getFrameId(end_link, pin.BODY)
    assert fid < len(rmodel.frames), f"{robot}: no body frame {end_link}"
    ranges = [(max(limits[n][0], -math.pi), min(limits[n][1], math.pi)) for n in active]
    pin.computeJointJacobians(rmodel, rdata, np.zeros(rmodel.nq))
    J6 = pin.getFrameJacobian(rmodel, rdata, fid, pin.LOCAL_WORLD_ALIGNED)
    normal = J6[3:, 0].copy()
    e1, e2 = plane_of(normal)
    E = np.column_stack([e1, e2])
    rng = np.random.default_rng(seed)
    samples = []
    while len(samples) < n_samples:
        q = np.array([rng.uniform(lo, hi) for lo, hi in ranges])
        qd = rng.uniform(-2.0, 2.0, len(active))
        tau0 = rng.uniform(-20.0, 20.0, len(active))
        s = sample(rmodel, rdata, fid, E, q, qd, tau0)
        # Keep away from singular J (the smallest singular value above 0.05 m/rad).
        if np.linalg.svd(np.array(s["J"]), compute_uv=False).min() > 0.05:
            samples.append(s)
    return {
        "robot": robot, "urdf": f"robots/{robot}.urdf", "pinocchio_version": pin.__version__,
        "seed": seed, "gravity": GRAVITY, "end_link": end_link, "active": active,
        "locked": locked, "plane": {"origin": [0.0, 0.0, 0.0], "e1": vec(e1), "e2": vec(e2)},
        "samples": samples,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robots", nargs="*", default=list(TASKS))
    ap.add_argument("--samples", type=int, default=10)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--out", default="tests/data/redundant")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    for i, robot in enumerate(a.robots):
        out = reference(robot, f"robots/{robot}.urdf", a.samples, a.seed + i)
        worst = max(max(abs(x) for x in s["task_acceleration"]) for s in out["samples"])
        with open(os.path.join(a.out, f"{robot}.json"), "w") as f:
            json.dump(out, f, indent=1)
        print(f"{robot}: {len(out['samples'])} states, locked {out['locked']}, "
              f"max |task acceleration| under J^T(mu + p) + N^T tau0: {worst:.2e}")


if __name__ == "__main__":
    main()
