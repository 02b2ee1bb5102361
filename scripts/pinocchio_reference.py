#!/usr/bin/env python3
"""Reference dynamics data from Pinocchio, for the Rust tests.

For each robot, loads robots/<robot>.urdf with Pinocchio (fixed base, gravity
(0, 0, -9.81)), draws random states from a fixed seed and writes
tests/data/<robot>.json with, per state: rnea, crba, Coriolis matrix, gravity,
nonlinear effects, aba, the frame Jacobian (LOCAL_WORLD_ALIGNED, LOCAL, WORLD),
its time variation, and the frame placement; plus the placement of every link
and every joint at the first state.

Conventions of the written data (those of iivs, not Pinocchio's where they differ):
  * one angle coordinate per revolute or continuous joint: "q" has nv entries.
    Pinocchio stores a continuous joint as (cos, sin); the script builds
    Pinocchio's configuration from our angles.  "q_pinocchio" is written as
    well whenever Pinocchio's nq differs from nv;
  * matrices are lists of rows; Jacobians are 6 x nv, rows [linear; angular];
  * M is the full symmetric matrix (Pinocchio's crba fills the upper triangle).

Run from the repository root:

    python scripts/pinocchio_reference.py                      # all robots
    python scripts/pinocchio_reference.py --robots ur5 --samples 5
"""

import argparse
import json
import math
import os
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

ALL_ROBOTS = ["two_link_planar", "ur5", "panda", "double_pendulum", "zebra_zero", "mixed_joints"]
GRAVITY = [0.0, 0.0, -9.81]


# ----------------------------------------------------------------------------
# URDF facts that Pinocchio's model does not keep (joint type names, mimic tags,
# raw limits).
# ----------------------------------------------------------------------------
def urdf_joints(path):
    root = ET.parse(path).getroot()
    out = {}
    for j in root.findall("joint"):
        info = {"type": j.get("type")}
        lim = j.find("limit")
        if lim is not None:
            info["lower"] = float(lim.get("lower", "nan")) if lim.get("lower") is not None else None
            info["upper"] = float(lim.get("upper", "nan")) if lim.get("upper") is not None else None
        mim = j.find("mimic")
        if mim is not None:
            info["mimic"] = {
                "joint": mim.get("joint"),
                "multiplier": float(mim.get("multiplier", "1")),
                "offset": float(mim.get("offset", "0")),
            }
        out[j.get("name")] = info
    links = [l.get("name") for l in root.findall("link")]
    return out, links


def pick_frame(robot, model, links):
    def has(name):
        return model.existFrame(name, pin.BODY)

    if robot == "two_link_planar":
        return "ee"
    if robot == "ur5":
        return "tool0" if has("tool0") else "ee_link"
    if robot == "panda":
        return "panda_hand" if has("panda_hand") else "panda_link8"
    if robot in ("zebra_zero", "mixed_joints"):
        return "tool"
    # default (double pendulum): the last link of the file
    return links[-1]


class Coords:
    """Maps our one-angle-per-joint coordinates to Pinocchio's configuration."""

    def __init__(self, model, ujoints):
        self.model = model
        self.joints = []
        for i in range(1, model.njoints):
            name = model.names[i]
            jm = model.joints[i]
            nq, nv = jm.nq, jm.nv
            if nv != 1:
                raise ValueError(f"joint {name}: nv={nv}, only one-dof joints are supported")
            uj = ujoints.get(name, {})
            kind = uj.get("type")
            if nq == 2:
                if kind not in ("continuous",):
                    raise ValueError(f"joint {name}: Pinocchio nq=2 but URDF type {kind}")
            elif nq == 1:
                if kind not in ("revolute", "prismatic"):
                    raise ValueError(f"joint {name}: Pinocchio nq=1 but URDF type {kind}")
            else:
                raise ValueError(f"joint {name}: nq={nq} unsupported")
            lo, hi = uj.get("lower"), uj.get("upper")
            limited = (kind != "continuous" and lo is not None and hi is not None
                       and math.isfinite(lo) and math.isfinite(hi) and lo < hi)
            self.joints.append({
                "name": name, "kind": kind, "idx_q": jm.idx_q, "idx_v": jm.idx_v, "nq": nq,
                "shortname": jm.shortname(),
                "lower": lo if limited else -math.pi, "upper": hi if limited else math.pi,
                "limited": limited, "urdf_lower": lo, "urdf_upper": hi,
            })

    def to_pin(self, q):
        qp = np.zeros(self.model.nq)
        for j in self.joints:
            x = q[j["idx_v"]]
            if j["nq"] == 2:
                qp[j["idx_q"]] = math.cos(x)
                qp[j["idx_q"] + 1] = math.sin(x)
            else:
                qp[j["idx_q"]] = x
        return qp

    def sample_q(self, rng):
        q = np.zeros(self.model.nv)
        for j in self.joints:
            q[j["idx_v"]] = rng.uniform(j["lower"], j["upper"])
        return q


# ----------------------------------------------------------------------------
# Pinocchio calls
# ----------------------------------------------------------------------------
def full_mass_matrix(model, data, qp):
    M = pin.crba(model, data, qp).copy()
    # crba writes only the upper triangle
    return np.triu(M) + np.triu(M, 1).T


def frame_jacobians(model, data, qp, v, fid):
    pin.computeJointJacobians(model, data, qp)
    pin.updateFramePlacements(model, data)
    J = {rf: pin.getFrameJacobian(model, data, fid, rf).copy()
         for rf in (pin.LOCAL_WORLD_ALIGNED, pin.LOCAL, pin.WORLD)}
    placement = data.oMf[fid].copy()
    pin.computeJointJacobiansTimeVariation(model, data, qp, v)
    pin.updateFramePlacements(model, data)
    dJ = {rf: pin.getFrameJacobianTimeVariation(model, data, fid, rf).copy()
          for rf in (pin.LOCAL_WORLD_ALIGNED, pin.LOCAL, pin.WORLD)}
    return J, dJ, placement


def rows(a):
    return [[float(x) for x in r] for r in np.asarray(a)]


def vec(a):
    return [float(x) for x in np.asarray(a).ravel()]


def close(a, b, tol, what, scale=None):
    a, b = np.asarray(a), np.asarray(b)
    s = max(1.0, float(np.max(np.abs(b)))) if scale is None else scale
    err = float(np.max(np.abs(a - b))) if a.size else 0.0
    assert err <= tol * s, f"{what}: max error {err:.3e} > {tol:.1e} x {s:.3g}"
    return err


# ----------------------------------------------------------------------------
# One robot
# ----------------------------------------------------------------------------
def reference(robot, urdf_path, n_samples, seed, checks):
    ujoints, links = urdf_joints(urdf_path)
    model = pin.buildModelFromUrdf(urdf_path)  # mimic=False (Pinocchio's default)
    model.gravity.linear = np.array(GRAVITY)
    data = model.createData()
    coords = Coords(model, ujoints)
    nv = model.nv

    fname = pick_frame(robot, model, links)
    fid = model.getFrameId(fname, pin.BODY)
    assert fid < len(model.frames), f"{robot}: no body frame {fname}"

    notes = []
    mimic = {n: j["mimic"] for n, j in ujoints.items() if "mimic" in j}
    for n, m in mimic.items():
        notes.append(f"joint {n} carries <mimic joint=\"{m['joint']}\" multiplier={m['multiplier']} "
                     f"offset={m['offset']}>; Pinocchio's URDF parser is called with mimic=False (its "
                     f"default), so {n} is an independent degree of freedom in this data")
    for j in coords.joints:
        if not j["limited"] and j["kind"] != "continuous":
            notes.append(f"joint {j['name']}: URDF limits [{j['urdf_lower']}, {j['urdf_upper']}] are not a usable "
                         f"interval; q sampled in [-pi, pi]")
        if j["kind"] == "continuous":
            notes.append(f"joint {j['name']} is continuous: Pinocchio stores (cos q, sin q); 'q' holds the angle")
        jid = model.getJointId(j["name"])
        iv = model.joints[jid].idx_v
        if model.damping[iv] != 0.0 or model.friction[iv] != 0.0:
            notes.append(f"joint {j['name']}: URDF <dynamics> damping={model.damping[iv]} "
                         f"friction={model.friction[iv]}; Pinocchio keeps them in the model but rnea, aba, "
                         f"crba, nle and the Coriolis matrix ignore them, and so does this data")
        if "Unaligned" in j["shortname"]:
            notes.append(f"joint {j['name']}: axis not a positive unit axis, Pinocchio uses {j['shortname']}")

    rng = np.random.default_rng(seed)
    samples = []
    stats = {"mdot_vs_c_ct": 0.0, "jdot_fd": {}}
    for k in range(n_samples):
        q = coords.sample_q(rng)
        v = rng.uniform(-2.0, 2.0, nv)
        a = rng.uniform(-2.0, 2.0, nv)
        tau_aba = rng.uniform(-5.0, 5.0, nv)
        qp = coords.to_pin(q)

        tau = pin.rnea(model, data, qp, v, a).copy()
        M = full_mass_matrix(model, data, qp)
        C = pin.computeCoriolisMatrix(model, data, qp, v).copy()
        g = pin.computeGeneralizedGravity(model, data, qp).copy()
        nle = pin.nonLinearEffects(model, data, qp, v).copy()
        ddq = pin.aba(model, data, qp, v, tau_aba).copy()
        J, dJ, oMf = frame_jacobians(model, data, qp, v, fid)

        if checks:
            Mraw = pin.crba(model, data, qp)
            assert np.allclose(np.triu(Mraw), np.triu(M)), "crba upper triangle"
            close(M, M.T, 1e-14, f"{robot}: M symmetric")
            close(tau, M @ a + nle, 1e-9, f"{robot}: rnea = M a + nle")
            close(nle, C @ v + g, 1e-9, f"{robot}: nle = C v + g")
            close(g, pin.rnea(model, data, qp, np.zeros(nv), np.zeros(nv)), 1e-12, f"{robot}: g = rnea(q,0,0)")
            close(M @ ddq + nle, tau_aba, 1e-9, f"{robot}: M aba + nle = tau")
            # Mdot (central difference of crba along v) = C + C^T
            eps = 1e-6
            Mp = full_mass_matrix(model, data, pin.integrate(model, qp, v * eps))
            Mm = full_mass_matrix(model, data, pin.integrate(model, qp, -v * eps))
            Mdot = (Mp - Mm) / (2 * eps)
            e = close(Mdot, C + C.T, 1e-6, f"{robot}: Mdot = C + C^T")
            stats["mdot_vs_c_ct"] = max(stats["mdot_vs_c_ct"], e)
            # Jacobians: J v equals the frame velocity; report how close dJ is to d/dt J.
            for rf, name in ((pin.LOCAL_WORLD_ALIGNED, "LOCAL_WORLD_ALIGNED"), (pin.LOCAL, "LOCAL"),
                             (pin.WORLD, "WORLD")):
                pin.forwardKinematics(model, data, qp, v)
                pin.updateFramePlacements(model, data)
                close(J[rf] @ v, pin.getFrameVelocity(model, data, fid, rf).vector, 1e-12,
                      f"{robot}: J v = frame velocity ({name})")
                Jp, _, _ = frame_jacobians(model, data, pin.integrate(model, qp, v * eps), v, fid)
                Jm, _, _ = frame_jacobians(model, data, pin.integrate(model, qp, -v * eps), v, fid)
                fd = (Jp[rf] - Jm[rf]) / (2 * eps)
                err = float(np.max(np.abs(fd - dJ[rf])))
                stats["jdot_fd"][name] = max(stats["jdot_fd"].get(name, 0.0), err)
            if robot == "two_link_planar":
                check_two_link_paper(q, v, M, C)

        s = {
            "q": vec(q), "v": vec(v), "a": vec(a),
            "tau": vec(tau), "M": rows(M), "C": rows(C), "g": vec(g), "nle": vec(nle),
            "tau_aba": vec(tau_aba), "ddq": vec(ddq),
            "J": rows(J[pin.LOCAL_WORLD_ALIGNED]), "J_local": rows(J[pin.LOCAL]), "J_world": rows(J[pin.WORLD]),
            "Jdot": rows(dJ[pin.LOCAL_WORLD_ALIGNED]), "Jdot_local": rows(dJ[pin.LOCAL]),
            "Jdot_world": rows(dJ[pin.WORLD]),
            "position": vec(oMf.translation), "rotation": rows(oMf.rotation),
        }
        if model.nq != model.nv:
            s["q_pinocchio"] = vec(qp)
        samples.append(s)

    # Placements of every link (body frame) and joint at the first sample.
    qp0 = coords.to_pin(np.array(samples[0]["q"]))
    pin.framesForwardKinematics(model, data, qp0)
    frames = {}
    for i, f in enumerate(model.frames):
        if f.type == pin.BODY:
            frames[f.name] = {"parent_joint": model.names[f.parentJoint],
                              "position": vec(data.oMf[i].translation), "rotation": rows(data.oMf[i].rotation)}
    missing = [l for l in links if l not in frames]
    assert not missing, f"{robot}: links without a body frame: {missing}"
    joint_placements = {model.names[i]: {"position": vec(data.oMi[i].translation),
                                         "rotation": rows(data.oMi[i].rotation)}
                        for i in range(1, model.njoints)}

    f = model.frames[fid]
    out = {
        "robot": robot,
        "urdf": urdf_path,
        "pinocchio_version": pin.__version__,
        "seed": seed,
        "gravity": GRAVITY,
        "nq_pinocchio": model.nq,
        "nv": nv,
        "joints": [j["name"] for j in coords.joints],
        "joint_kinds": [j["kind"] for j in coords.joints],
        "pinocchio_joint_models": [j["shortname"] for j in coords.joints],
        "sampling": {
            "q": [[j["lower"], j["upper"]] for j in coords.joints],
            "v": [-2.0, 2.0], "a": [-2.0, 2.0], "tau_aba": [-5.0, 5.0],
            "generator": "numpy.random.default_rng(seed); per sample: q (joint by joint), v, a, tau_aba",
        },
        "mimic": mimic,
        "notes": notes,
        "frame": fname,
        "frame_parent_joint": model.names[f.parentJoint],
        "frames_at_first_sample": "frames and joint_placements are at samples[0].q",
        "frames": frames,
        "joint_placements": joint_placements,
        "samples": samples,
    }
    return out, stats


def check_two_link_paper(q, v, M, C):
    """The paper's closed-form M and C (Section V) for the two-link arm."""
    m1, L1, Me, I1, Ie, Lc1, Lce, de = 9.5, 0.25, 5.0, 4.3e-3, 6.1e-3, 0.2, 0.14, 0.0
    a1 = I1 + m1 * Lc1 ** 2 + Ie + Me * Lce ** 2 + Me * L1 ** 2
    a2 = Ie + Me * Lce ** 2
    a3 = Me * L1 * Lce * math.cos(de)
    a4 = Me * L1 * Lce * math.sin(de)
    c2, s2 = math.cos(q[1]), math.sin(q[1])
    Mp = np.array([[a1 + 2 * a3 * c2 + 2 * a4 * s2, a2 + a3 * c2 + a4 * s2],
                   [a2 + a3 * c2 + a4 * s2, a2]])
    h2 = a3 * s2 - a4 * c2
    Cp = np.array([[-h2 * v[1], -h2 * (v[0] + v[1])], [h2 * v[0], 0.0]])
    close(M, Mp, 1e-12, "two_link_planar: M = paper's M")
    close(C @ v, Cp @ v, 1e-12, "two_link_planar: C v = paper's C v")
    close(C, Cp, 1e-12, "two_link_planar: C = paper's C")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robots", nargs="+", default=ALL_ROBOTS)
    ap.add_argument("--samples", type=int, default=20)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--out", default="tests/data")
    ap.add_argument("--robots-dir", default="robots")
    ap.add_argument("--no-checks", action="store_true", help="skip the consistency asserts")
    args = ap.parse_args()

    os.makedirs(args.out, exist_ok=True)
    for robot in args.robots:
        urdf = os.path.join(args.robots_dir, f"{robot}.urdf")
        out, stats = reference(robot, urdf, args.samples, args.seed, not args.no_checks)
        path = os.path.join(args.out, f"{robot}.json")
        with open(path, "w") as f:
            json.dump(out, f)
            f.write("\n")
        size = os.path.getsize(path)
        print(f"{robot}: nq_pin={out['nq_pinocchio']} nv={out['nv']} frame={out['frame']} "
              f"joints={out['joints']} -> {path} ({size / 1024:.0f} KiB)")
        if not args.no_checks:
            print(f"  max |Mdot_fd - (C + C^T)| = {stats['mdot_vs_c_ct']:.2e}; "
                  f"max |dJ_fd - Jdot|: " + ", ".join(f"{k} {v:.2e}" for k, v in stats["jdot_fd"].items()))
        for n in out["notes"]:
            print("  note:", n)
    return 0


if __name__ == "__main__":
    sys.exit(main())
