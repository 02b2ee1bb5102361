#!/usr/bin/env python3
"""Build robots/zebra_zero.urdf and robots/zebra_zero_estimates.md.

The IMI Zebra Zero has no published inertial or drive data.  Its kinematics
(joint types, axes, offsets and limits) follow the hand-measured description
summarised in the project design brief (section "The Zebra Zero").  Everything inertial here is an
*estimate* for a tabletop arm of about 15 kg (PUMA 260 class): each link is
split into a few simple solids (tubes, cylinders, boxes) whose masses are
guessed from their size and material, and the link inertia is the exact
composite of those solids (parallel-axis theorem).  The robust controller of the
paper exists precisely to cover the error in such numbers.

Run from the repository root:

    python scripts/zebra_zero_model.py            # writes both files
    python scripts/zebra_zero_model.py --check    # also loads the URDF in Pinocchio

Only numpy is needed to write the files; --check needs pinocchio.
"""

import argparse
import math
import os
import sys

import numpy as np

ALU = 2700.0  # kg/m^3, aluminium alloy

# --------------------------------------------------------------------------
# Kinematics (design.md, "The Zebra Zero").  All offsets along z at the zero
# pose, arm straight up.
# --------------------------------------------------------------------------
JOINTS = [
    # name, parent, child, offset z in parent (m), axis, lower, upper, effort (N m), velocity (rad/s), role
    ("j1", "base_link", "link1", 0.045, (0, 0, 1), -3.14, 3.14, 20.0, 2.0, "waist roll"),
    ("j2", "link1", "link2", 0.24, (0, 1, 0), -0.2, 2.2, 30.0, 2.0, "shoulder pitch"),
    ("j3", "link2", "link3", 0.30, (0, -1, 0), -1.6, 0.4, 20.0, 2.0, "elbow pitch"),
    ("j4", "link3", "link4", 0.1925, (0, 0, 1), -3.14, 3.14, 5.0, 3.0, "wrist roll"),
    ("j5", "link4", "link5", 0.045, (0, 1, 0), -1.6, 1.6, 5.0, 3.0, "wrist pitch"),
    ("j6", "link5", "link6", 0.04, (0, 0, 1), -3.14, 3.14, 3.0, 3.0, "flange roll"),
]

# Fixed frames.  marker: the white disc whose centroid the camera tracks, placed
# on the wrist-pitch (J5) axis, at the centre of the wrist, i.e. at J5's origin
# seen from link4.  Its position then depends on j1, j2, j3 only (j4 rolls about
# a line through it; j5 and j6 are beyond it).  tool: the outer face of the
# 10 mm flange plate on link6.
FIXED = [
    ("marker_joint", "link4", "marker", (0.0, 0.0, 0.045)),
    ("tool_joint", "link6", "tool", (0.0, 0.0, 0.010)),
]
FLANGE_T = 0.010


# --------------------------------------------------------------------------
# Solid primitives: inertia about the solid's own centroid, in the link frame
# (all solids here have their symmetry axes along the link frame's axes).
# --------------------------------------------------------------------------
def axis_index(ax):
    return {"x": 0, "y": 1, "z": 2}[ax]


def cylinder(m, r, h, ax):
    """Solid cylinder, radius r, length h along axis ax."""
    i_ax = 0.5 * m * r * r
    i_perp = m * (3 * r * r + h * h) / 12.0
    d = [i_perp] * 3
    d[axis_index(ax)] = i_ax
    return np.diag(d), f"solid cylinder r={r} h={h} along {ax}: I_{ax}=m r^2/2, I_perp=m(3r^2+h^2)/12"


def tube(m, ro, ri, h, ax):
    """Thick-walled tube, radii ro > ri, length h along axis ax."""
    s = ro * ro + ri * ri
    i_ax = 0.5 * m * s
    i_perp = m * (3 * s + h * h) / 12.0
    d = [i_perp] * 3
    d[axis_index(ax)] = i_ax
    return np.diag(d), (f"tube ro={ro} ri={ri} h={h} along {ax}: I_{ax}=m(ro^2+ri^2)/2, "
                        f"I_perp=m(3(ro^2+ri^2)+h^2)/12")


def box(m, a, b, c):
    """Solid box with edges a, b, c along x, y, z."""
    return (np.diag([m * (b * b + c * c) / 12.0, m * (a * a + c * c) / 12.0, m * (a * a + b * b) / 12.0]),
            f"box {a} x {b} x {c}: I_xx=m(b^2+c^2)/12 etc.")


def tube_mass(ro, ri, h, rho=ALU):
    return rho * math.pi * (ro * ro - ri * ri) * h


# --------------------------------------------------------------------------
# Mass estimates, link by link.  Each part: (description, mass, (inertia, formula), centre in link frame).
# Link frames sit at the joint origins with z along the arm at the zero pose.
# --------------------------------------------------------------------------
def parts():
    P = {}
    P["base_link"] = (
        "Base pedestal on the table, carrying the J1 motor and gear; fixed, so it does not enter the dynamics.",
        [
            ("base housing, J1 motor and gear (cast aluminium, about 0.2 m across, 45 mm to J1)",
             5.0, cylinder(5.0, 0.10, 0.045, "z"), (0, 0, 0.0225)),
        ],
    )
    P["link1"] = (
        "Waist column turning on J1, with the shoulder housing and the J2 drive at its top.",
        [
            (f"waist column: aluminium tube ro 60 mm, ri 50 mm, 0.20 m long "
             f"({tube_mass(0.06, 0.05, 0.20):.2f} kg of metal, taken as 1.9 kg)",
             1.9, tube(1.9, 0.06, 0.05, 0.20, "z"), (0, 0, 0.10)),
            ("shoulder housing with the J2 bearings (hollow casting, 0.10 m dia x 0.12 m along y)",
             0.9, cylinder(0.9, 0.05, 0.12, "y"), (0, 0, 0.24)),
            ("J2 motor and gearhead (DC servo class, ~1 kg), coaxial with J2 on the -y side",
             1.0, cylinder(1.0, 0.03, 0.12, "y"), (0, -0.09, 0.24)),
        ],
    )
    P["link2"] = (
        "Upper arm, J2 to J3 (0.30 m), with the J3 drive near the shoulder end (belt/cable to the elbow; assumed).",
        [
            (f"upper-arm tube: aluminium ro 40 mm, ri 35 mm, 0.30 m ({tube_mass(0.04, 0.035, 0.30):.2f} kg of metal), "
             f"plus covers and cabling, taken as 1.5 kg",
             1.5, tube(1.5, 0.04, 0.035, 0.30, "z"), (0, 0, 0.15)),
            ("J3 motor and gearhead (~1 kg) near the shoulder end", 1.0, cylinder(1.0, 0.03, 0.08, "y"), (0, 0, 0.06)),
            ("elbow housing with the J3 bearings and pulley (90 mm dia x 90 mm along y)",
             0.7, cylinder(0.7, 0.045, 0.09, "y"), (0, 0, 0.30)),
        ],
    )
    P["link3"] = (
        "Forearm, J3 to J4 (0.1925 m), carrying the three wrist drives near the elbow.",
        [
            ("elbow hub (80 mm dia x 80 mm along y)", 0.5, cylinder(0.5, 0.04, 0.08, "y"), (0, 0, 0.0)),
            (f"forearm tube: aluminium ro 35 mm, ri 31 mm, 0.1925 m "
             f"({tube_mass(0.035, 0.031, 0.1925):.2f} kg of metal), plus covers, taken as 0.6 kg",
             0.6, tube(0.6, 0.035, 0.031, 0.1925, "z"), (0, 0, 0.09625)),
            ("three wrist motors (J4, J5, J6, ~0.3 kg each) lumped as one cylinder 60 mm dia x 90 mm",
             0.9, cylinder(0.9, 0.03, 0.09, "z"), (0, 0, 0.05)),
        ],
    )
    P["link4"] = (
        "Wrist-roll housing (yoke carrying the J5 axis), J4 to J5 (0.045 m).",
        [
            ("wrist yoke with bearings, aluminium, 70 x 80 x 60 mm", 0.5, box(0.5, 0.07, 0.08, 0.06), (0, 0, 0.03)),
        ],
    )
    P["link5"] = (
        "Wrist-pitch body, J5 to J6 (0.04 m).",
        [
            ("pitch body with the J6 bearing, 50 x 60 x 50 mm", 0.35, box(0.35, 0.05, 0.06, 0.05), (0, 0, 0.02)),
        ],
    )
    P["link6"] = (
        "Tool flange turning on J6 (no tool or payload).",
        [
            ("flange plate, steel/aluminium, 60 mm dia x 10 mm", 0.12, cylinder(0.12, 0.03, FLANGE_T, "z"),
             (0, 0, FLANGE_T / 2)),
        ],
    )
    return P


def composite(plist):
    m = sum(p[1] for p in plist)
    c = sum(p[1] * np.array(p[3], float) for p in plist) / m
    inertia = np.zeros((3, 3))
    for _, mi, (ii, _), ci in plist:
        d = np.array(ci, float) - c
        inertia += ii + mi * (d.dot(d) * np.eye(3) - np.outer(d, d))
    return m, c, inertia


def check_inertia(name, inertia):
    w = np.linalg.eigvalsh(inertia)
    assert np.all(w > 0), f"{name}: inertia not positive definite {w}"
    a, b, c = sorted(w)
    assert a + b >= c - 1e-15, f"{name}: triangle inequality fails {w}"
    return w


def fmt(x):
    # shortest repr that round-trips; clean up -0
    x = float(x)
    if abs(x) < 1e-15:
        return "0"
    return repr(round(x, 12))


def write_urdf(path, P):
    L = []
    L.append('<?xml version="1.0"?>')
    L.append("""<!--
  IMI Zebra Zero, six-dof tabletop arm, as used in Section VI of the paper.

  GENERATED by scripts/zebra_zero_model.py: edit that script, not this file.

  Kinematics: joints roll, pitch, pitch, roll, pitch, roll with axes z, y, -y, z, y, z
  at the zero pose (arm straight up); offsets base->J1 0.045 m, J1->J2 0.24 m,
  J2->J3 0.30 m, J3->J4 0.1925 m, J4->J5 0.045 m, J5->J6 0.04 m, all along z at the
  zero pose; limits as measured on a real arm (hand-measured public description, not
  a vendor sheet).

  Dynamics: NO vendor inertial or drive data exist.  Every mass, centre of mass and
  inertia below is an ESTIMATE for an arm of about 15 kg (PUMA 260 class), built from
  simple solids whose sizes and materials are guessed; each link's inertia is the
  exact composite of its solids about the link's centre of mass.  Effort and velocity
  limits are estimates for that class of arm too.  See robots/zebra_zero_estimates.md.

  Fixed frames: "marker" is the white disc tracked by the camera, at the centre of
  the wrist on the wrist-pitch (J5) axis, carried by link4; its position depends on
  j1, j2, j3 only.  "tool" is the outer face of the 10 mm flange plate of link6.
-->""")
    L.append('<robot name="zebra_zero">')
    links_done = set()

    def emit_link(name):
        desc, plist = P[name]
        m, c, inertia = composite(plist)
        w = check_inertia(name, inertia)
        L.append("")
        L.append("  <!--")
        L.append(f"    {name}: {desc}")
        L.append("    Estimated parts (positions in the link frame, which sits on the joint axis):")
        for pdesc, mi, (_, formula), ci in plist:
            L.append(f"      - {pdesc}: m = {mi} kg at ({ci[0]}, {ci[1]}, {ci[2]}); {formula}")
        L.append(f"    Composite: m = {fmt(m)} kg, centre of mass ({fmt(c[0])}, {fmt(c[1])}, {fmt(c[2])}) m;")
        L.append("    inertia about the centre of mass = sum of the parts' own inertias plus")
        L.append("    m_i (|d_i|^2 1 - d_i d_i^T), d_i = part centre - link centre of mass;")
        L.append(f"    principal moments {', '.join(f'{x:.4g}' for x in w)} kg m^2 (positive, triangle inequality holds).")
        L.append("  -->")
        L.append(f'  <link name="{name}">')
        L.append("    <inertial>")
        L.append(f'      <origin xyz="{fmt(c[0])} {fmt(c[1])} {fmt(c[2])}" rpy="0 0 0"/>')
        L.append(f'      <mass value="{fmt(m)}"/>')
        L.append(f'      <inertia ixx="{fmt(inertia[0, 0])}" ixy="{fmt(inertia[0, 1])}" ixz="{fmt(inertia[0, 2])}" '
                 f'iyy="{fmt(inertia[1, 1])}" iyz="{fmt(inertia[1, 2])}" izz="{fmt(inertia[2, 2])}"/>')
        L.append("    </inertial>")
        L.append("  </link>")
        links_done.add(name)

    emit_link("base_link")
    for (name, parent, child, dz, axis, lo, hi, eff, vel, role) in JOINTS:
        L.append("")
        L.append(f"  <!-- {name}: {role}, {dz} m along z from the {parent} frame; limits [{lo}, {hi}] rad "
                 f"(measured); effort {eff} N m and velocity {vel} rad/s (estimates). -->")
        L.append(f'  <joint name="{name}" type="revolute">')
        L.append(f'    <parent link="{parent}"/>')
        L.append(f'    <child link="{child}"/>')
        L.append(f'    <origin xyz="0 0 {dz}" rpy="0 0 0"/>')
        L.append(f'    <axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>')
        L.append(f'    <limit lower="{lo}" upper="{hi}" effort="{eff}" velocity="{vel}"/>')
        L.append("  </joint>")
        emit_link(child)
    for (name, parent, child, xyz) in FIXED:
        L.append("")
        what = ("white disc tracked by the camera: centre of the wrist, on the J5 axis"
                if child == "marker" else "tool frame at the flange face (10 mm beyond the J6 origin)")
        L.append(f"  <!-- {child}: {what}; massless. -->")
        L.append(f'  <joint name="{name}" type="fixed">')
        L.append(f'    <parent link="{parent}"/>')
        L.append(f'    <child link="{child}"/>')
        L.append(f'    <origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}" rpy="0 0 0"/>')
        L.append("  </joint>")
        L.append(f'  <link name="{child}"/>')
    L.append("</robot>")
    with open(path, "w") as f:
        f.write("\n".join(L) + "\n")


def write_estimates(path, P):
    L = []
    L.append("# Zebra Zero: estimated dynamic parameters")
    L.append("")
    L.append("Generated by `scripts/zebra_zero_model.py` together with `robots/zebra_zero.urdf`.")
    L.append("")
    L.append("No inertial or drive data for the IMI Zebra Zero are published. The kinematics (joint")
    L.append("axes, offsets, limits) come from a hand-measured public description of the arm; **every")
    L.append("number in the tables below is an assumption** for a tabletop arm of about 15 kg")
    L.append("(PUMA 260 class). Each link is split into simple solids of guessed size and material;")
    L.append("masses of metal parts follow from aluminium at 2700 kg/m^3 where stated, motor masses")
    L.append("are typical of small DC servo motors with gearheads. The link inertia is the exact")
    L.append("composite of its solids about the link's centre of mass (parallel-axis theorem). The")
    L.append("paper's robust controller is designed to tolerate exactly this kind of model error;")
    L.append("its norm bounds should be set with these uncertainties in mind.")
    L.append("")
    L.append("## Kinematics (measured, not estimated)")
    L.append("")
    L.append("| joint | role | parent -> child | offset along z (m) | axis at zero pose | limits (rad) | effort (N m, est.) | velocity (rad/s, est.) |")
    L.append("|---|---|---|---|---|---|---|---|")
    for (name, parent, child, dz, axis, lo, hi, eff, vel, role) in JOINTS:
        ax = {(0, 0, 1): "z", (0, 1, 0): "y", (0, -1, 0): "-y"}[axis]
        L.append(f"| {name} | {role} | {parent} -> {child} | {dz} | {ax} | {lo} .. {hi} | {eff} | {vel} |")
    L.append("")
    L.append("Fixed frames: `marker` (the white disc the camera tracks) on link4 at the centre of the")
    L.append("wrist, on the J5 axis, 0.045 m beyond J4, so its position depends on j1, j2, j3 only; `tool`")
    L.append("on link6, 0.010 m beyond the J6 origin (outer face of the flange plate). With j1 locked,")
    L.append("j2 and j3 move the marker in a vertical plane as a 2R arm with l1 = 0.30 m and")
    L.append("l2 = 0.1925 + 0.045 = 0.2375 m.")
    L.append("")
    L.append("Effort limits: J2 must hold the outstretched arm against gravity; the static gravity")
    L.append("torques of these estimates with the arm horizontal are given under \"Derived figures\";")
    L.append("the limits leave a margin above them for acceleration and a small payload. Velocity")
    L.append("limits of 2 rad/s (arm) and 3 rad/s (wrist) are typical of geared DC arms of this size.")
    L.append("")
    L.append("## Links: composite estimates (link frame at the joint axis, z along the arm at zero pose)")
    L.append("")
    L.append("| link | mass (kg) | centre of mass (m) | ixx | iyy | izz | ixy | ixz | iyz (kg m^2, about the COM) |")
    L.append("|---|---|---|---|---|---|---|---|---|")
    total = 0.0
    for name in ["base_link"] + [j[2] for j in JOINTS]:
        m, c, I = composite(P[name][1])
        total += m
        L.append(f"| {name} | {m:.4g} | ({fmt(c[0])}, {fmt(c[1])}, {fmt(c[2])}) | {I[0,0]:.4g} | {I[1,1]:.4g} | "
                 f"{I[2,2]:.4g} | {I[0,1]:.3g} | {I[0,2]:.3g} | {I[1,2]:.3g} |")
    L.append(f"| **total** | {total:.4g} | | | | | | | |")
    L.append("")
    L.append("## Parts behind each estimate")
    L.append("")
    L.append("| link | part | mass (kg) | centre in link frame (m) | shape and formula |")
    L.append("|---|---|---|---|---|")
    for name in ["base_link"] + [j[2] for j in JOINTS]:
        for pdesc, mi, (_, formula), ci in P[name][1]:
            L.append(f"| {name} | {pdesc} | {mi} | ({ci[0]}, {ci[1]}, {ci[2]}) | {formula} |")
    L.append("")
    L.append("## Derived figures")
    L.append("")
    for line in derived_figures(P):
        L.append(line)
    L.append("")
    with open(path, "w") as f:
        f.write("\n".join(L) + "\n")


def derived_figures(P):
    """Gravity torques with the arm horizontal, from the composite estimates (no Pinocchio needed)."""
    g = 9.81
    # Arm stretched horizontally (j2 = pi/2): lever arms are the z positions along the arm.
    z_j = {"link2": 0.0, "link3": 0.30, "link4": 0.30 + 0.1925, "link5": 0.30 + 0.1925 + 0.045,
           "link6": 0.30 + 0.1925 + 0.045 + 0.04}
    t2 = 0.0
    t3 = 0.0
    for name, z0 in z_j.items():
        m, c, _ = composite(P[name][1])
        t2 += m * g * (z0 + c[2])
        if name != "link2":
            t3 += m * g * (z0 + c[2] - 0.30)
    moving = sum(composite(P[j[2]][1])[0] for j in JOINTS)
    return [
        f"- moving mass (link1..link6): {moving:.3g} kg; with the base: "
        f"{moving + composite(P['base_link'][1])[0]:.3g} kg.",
        f"- static gravity torque with the arm horizontal (j2 = pi/2, others 0): J2 about {t2:.1f} N m "
        f"(limit {JOINTS[1][7]:g}, {JOINTS[1][7] / t2:.1f}x), J3 about {t3:.1f} N m "
        f"(limit {JOINTS[2][7]:g}, {JOINTS[2][7] / t3:.1f}x).",
    ]


def check_pinocchio(path):
    import pinocchio as pin
    model = pin.buildModelFromUrdf(path)
    print(f"{path}: nq={model.nq} nv={model.nv} joints={list(model.names)[1:]}")
    print("  joint models:", [model.joints[i].shortname() for i in range(1, model.njoints)])
    data = model.createData()
    q = np.zeros(model.nq)
    q[1] = math.pi / 2
    print("  gravity torque, arm horizontal (j2 = pi/2):", pin.computeGeneralizedGravity(model, data, q))
    pin.framesForwardKinematics(model, data, np.zeros(model.nq))
    for fname in ["marker", "tool"]:
        print(f"  {fname} at zero pose:", data.oMf[model.getFrameId(fname)].translation)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--urdf", default="robots/zebra_zero.urdf")
    ap.add_argument("--estimates", default="robots/zebra_zero_estimates.md")
    ap.add_argument("--check", action="store_true", help="load the URDF in Pinocchio and print a summary")
    args = ap.parse_args()
    P = parts()
    write_urdf(args.urdf, P)
    write_estimates(args.estimates, P)
    print(f"wrote {args.urdf} and {args.estimates}")
    for line in derived_figures(P):
        print(line)
    if args.check:
        check_pinocchio(args.urdf)
    return 0


if __name__ == "__main__":
    sys.exit(main())
