"""The cascade of Section IV, built by iivs from the nominal URDF, servoing a MuJoCo simulation of
the same URDF: torques at 1 kHz, image points at 30 Hz (or --frame-rate) from a camera the
controller does not know (the end link's position from MuJoCo, in the task plane's coordinates,
projected by the K_p of (71): rotation 0.5 rad, second axis scaled 0.5).

    python python/examples/mujoco_loop.py --robot ur5 [--plant mujoco|mujoco-rigid|iivs]
        [--seconds 25] [--frame-rate 30] [--mass-scale 1.2] [--damping 0.5] [--friction 0.2]
        [--armature 0.05]

The plant: "mujoco" (masses and inertias times --mass-scale, the active joints' damping,
dry friction and armature), "mujoco-rigid" (the same scale, no extra effect) or "iivs" (the
library's own plant: the URDF's rigid-body dynamics times --mass-scale, RK4). It prints one
JSON line: final and last-quarter |e_c| = |y_c - y*_c| (image units), the radius of the desired
ellipse, the peak |torque| (N m), the wall time.
"""

import argparse
import json
import math
import pathlib
import sys
import time

import numpy as np

import iivs

ROOT = pathlib.Path(__file__).resolve().parents[2]
PERIOD = 1e-3

# The arms: a scenario of the repository (its controller, camera, reference and start), run in
# the sampled mode (1 kHz torques, frames every 1/frame_rate s, the implicit sliding-mode law,
# which is stable sampled). The two-link arm runs ur5_planar.toml's controller on its own URDF,
# the ellipse centred so that it starts on the curve, as the others do, with one change: the
# constant part of rho (32), robust.rho.k_r, 3 N instead of 0.1 N. This arm moves in a
# horizontal plane: tracking the ellipse takes about 0.3 N m, so the 0.2 N m of dry friction
# is most of the load, 1-2 N in the task space (J^-T (0.2, +-0.2) N m at the start), and rho
# must bound it (16 s runs on MuJoCo, last-quarter |e_c|: k_r = 0.1: 0.009, 1: 0.004, 3: 0.0011).
ROBOTS = {
    "two_link": dict(scenario="ur5_planar", urdf="two_link_planar", q0=[0.4, 1.4], overrides={
        "robot.urdf": str(ROOT / "robots" / "two_link_planar.urdf"), "robot.link": "ee",
        "robot.active_joints": ["joint1", "joint2"], "robot.q0": [0.4, 1.4],
        "robust.rho.k_r": 3.0}),
    "ur5": dict(scenario="ur5_planar", urdf="ur5", q0=[-1.0, 1.5]),
    "zebra_zero": dict(scenario="zebra_zero_cascade", urdf="zebra_zero", start=[0.4458, 0.5398],
                       seed=[0.5, -1.2]),
}
# The scenarios' camera: K_p of (71), phi = 0.5, h = 0.5; the controller knows none of it.
CAMERA = iivs.Camera.from_rotation_and_discrepancy(0.5, 0.5)
# The scenarios' ellipse: semi-axes 0.05 and 0.03 image units; "radius" below is the smaller.
RADII = [0.05, 0.03]


def sampled(seconds, frame_rate):
    return {"sim.mode": "sampled", "sim.control_period": PERIOD,
            "sim.camera_period": 1.0 / frame_rate, "robust.smoothing": "implicit",
            "sim.duration": seconds}


def scenario(robot, seconds, frame_rate):
    """(scenario path, overrides) of `robot`'s run."""
    spec = ROBOTS[robot]
    path = str(ROOT / "scenarios" / f"{spec['scenario']}.toml")
    overrides = {**sampled(seconds, frame_rate), **spec.get("overrides", {})}
    if robot == "two_link":
        # The UR5 scenario's ellipse, moved to the two-link arm's start: its phase-0 point is
        # the first measured image point (the UR5's curve is out of this arm's reach, which
        # the pre-flight check refuses).
        overrides["reference.anchor"] = "start"
        overrides["reference.centre"] = [0.0, 0.0]  # an offset from the start, when anchored
    return path, overrides


class LibraryPlant:
    """The library's own plant: the URDF's rigid-body dynamics, links scaled, RK4 (4 substeps
    a period), as python/tests/test_control.py and examples/robot_loop.rs."""

    def __init__(self, urdf, task, mass_scale):
        model = iivs.Model.from_urdf(urdf).with_scaled_links(mass_scale)
        self.task = iivs.PlanarTask(model, task.end_link, task.active_joints,
                                    locked=dict(task.locked_joints))
        self.q, self.qd = np.zeros(2), np.zeros(2)

    def reset(self, q):
        self.q, self.qd = np.array(q, float), np.zeros(2)

    def y(self):
        return self.task.position(self.q)

    def step(self, tau, period):
        h, f = period / 4, lambda q, qd: self.task.forward_dynamics(q, qd, tau)
        for _ in range(4):
            q, qd = self.q, self.qd
            a1 = f(q, qd)
            v2 = qd + a1 * h / 2
            a2 = f(q + qd * h / 2, v2)
            v3 = qd + a2 * h / 2
            a3 = f(q + v2 * h / 2, v3)
            v4 = qd + a3 * h
            a4 = f(q + v3 * h, v4)
            self.q = q + (qd + 2 * v2 + 2 * v3 + v4) * h / 6
            self.qd = qd + (a1 + 2 * a2 + 2 * a3 + a4) * h / 6


def make_plant(kind, urdf, task, args):
    """The plant named `kind`: "iivs", "mujoco" or "mujoco-rigid"."""
    if kind == "iivs":
        return LibraryPlant(urdf, task, args.mass_scale)
    import iivs.mujoco

    extra = kind == "mujoco"
    return iivs.mujoco.Plant(urdf, task, mass_scale=args.mass_scale,
                             damping=args.damping if extra else 0.0,
                             friction=args.friction if extra else 0.0,
                             armature=args.armature if extra else 0.0)


def run(robot="two_link", plant="mujoco", seconds=25.0, frame_rate=30.0, mass_scale=1.2,
        damping=0.5, friction=0.2, armature=0.05):
    """One run; returns the figures main() prints and (t, y_c1, y_c2, |e_c|) of every tick."""
    args = argparse.Namespace(mass_scale=mass_scale, damping=damping, friction=friction,
                              armature=armature)
    spec = ROBOTS[robot]
    path, overrides = scenario(robot, seconds, frame_rate)
    # The scenario's cascade, built from the nominal URDF (not reset: the first reading does).
    ctrl = iivs.CascadeController.from_scenario(path, overrides)
    task = ctrl.task
    q0 = (np.array(spec["q0"], float) if "q0" in spec
          else task.inverse_kinematics(spec["start"], spec["seed"]))
    world = make_plant(plant, str(ROOT / "robots" / f"{spec['urdf']}.urdf"), task, args)
    world.reset(q0)
    started = time.perf_counter()
    errors, peak = loop(ctrl, world, CAMERA, seconds, frame_rate)
    last = errors[errors[:, 0] >= 0.75 * seconds, 3]
    return {"robot": robot, "plant": plant, "frame_rate": frame_rate, "seconds": seconds,
            "final_ec": float(errors[-1, 3]), "max_ec_last_quarter": float(last.max()),
            "radius": float(min(overrides.get("reference.radii", RADII))),
            "peak_torque": float(peak),
            "wall_seconds": round(time.perf_counter() - started, 2)}, errors


def loop(ctrl, world, camera, seconds, frame_rate):
    """The user's loop: encoders every tick, a camera frame every 1/frame_rate s, the torque
    held until the next tick. Returns (t, y_c, true |y_c - y*_c|) per tick and the peak
    |torque|."""
    errors, peak, next_frame = [], 0.0, 0.0
    for k in range(int(round(seconds / PERIOD)) + 1):
        t = k * PERIOD
        y_c = camera.project(world.y())
        frame = t >= next_frame - 1e-9
        if frame:
            next_frame += 1.0 / frame_rate
        m = iivs.Measurement(t, world.q, world.qd, y_c=y_c if frame else None)
        if k == 0:
            ctrl.reset(m)
        tau = ctrl.update(m)
        peak = max(peak, float(np.max(np.abs(tau))))
        errors.append((t, *y_c, float(np.linalg.norm(y_c - ctrl.diagnostics()["ystar_c"]))))
        world.step(tau, PERIOD)
    return np.array(errors), peak


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--robot", choices=sorted(ROBOTS), default="two_link")
    p.add_argument("--plant", choices=["mujoco", "mujoco-rigid", "iivs"], default="mujoco")
    p.add_argument("--seconds", type=float, default=25.0)
    p.add_argument("--frame-rate", type=float, default=30.0)
    p.add_argument("--mass-scale", type=float, default=1.2)
    p.add_argument("--damping", type=float, default=0.5)
    p.add_argument("--friction", type=float, default=0.2)
    p.add_argument("--armature", type=float, default=0.05)
    a = p.parse_args(argv)
    figures, _ = run(a.robot, a.plant, a.seconds, a.frame_rate, a.mass_scale, a.damping,
                     a.friction, a.armature)
    print(json.dumps(figures))
    return 0 if math.isfinite(figures["final_ec"]) else 1


if __name__ == "__main__":
    sys.exit(main())
