"""MuJoCo as the plant of an iivs controller: the same URDF the controller was built from,
simulated by MuJoCo (its integrator, joint damping, dry friction, armature), stepped from a
Python loop.

`import iivs` does not need MuJoCo; `import iivs.mujoco` does (``pip install "mujoco>=4,<5"``).

What this module settles for the user (docs/python.md, section "MuJoCo as the plant"):

- joints are mapped by name: MuJoCo keeps the URDF joint names, so each active joint of the
  task is found in MuJoCo's model by its name, never by position;
- the task's locked joints are welded: each becomes a fixed joint whose origin is the joint's
  origin composed with its motion at the lock angle. The controller's model (the reduced model
  of `PlanarTask`, the paper's (25)) holds them rigidly, and so does MuJoCo then; the test
  ``mj_inverse == iivs.rnea(task.model)`` checks that both describe one arm. A real robot
  holds them with its own joint servo instead, which complies a little; this module does not
  model that servo: its gains are the robot's, and a stiff PD on a wrist of 1e-4 kg m^2 or
  less needs MuJoCo's implicit position actuators, not torques applied from Python, to be
  stable at a 1 ms step;
- ``<visual>`` and ``<collision>`` are stripped (meshes the machine may not have; the plant
  needs the inertias only) and contacts are off;
- MuJoCo's compiler options: ``fusestatic="false"`` (a link attached by a fixed joint, such as
  the end link the camera sees, stays a body of its own), ``inertiafromgeom="false"`` (the
  URDF's inertias, not the geometry's), ``balanceinertia="false"``, ``discardvisual="true"``;
- the task plane's coordinates come from ``PlanarTask.plane`` ([origin, e1, e2], world): the
  end link's world position ``p`` from MuJoCo gives ``y = [e1, e2]^T (p - origin)``, the
  coordinates the controller's y of (25) uses.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping

import mujoco
import numpy as np

__all__ = ["Plant", "urdf_for_mujoco"]

COMPILER = {"fusestatic": "false", "inertiafromgeom": "false", "balanceinertia": "false",
            "discardvisual": "true", "angle": "radian"}
INTEGRATORS = {"euler": mujoco.mjtIntegrator.mjINT_EULER,
               "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
               "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
               "rk4": mujoco.mjtIntegrator.mjINT_RK4}
# mj_inverse with these off is the rigid body's M qdd + C qd + G (plus the armature, which has
# no disable bit: a model for that comparison has none): constraints (joint limits, the dry
# friction loss) and passive forces (springs, damping).
RIGID_ONLY = (mujoco.mjtDisableBit.mjDSBL_CONSTRAINT | mujoco.mjtDisableBit.mjDSBL_SPRING
              | mujoco.mjtDisableBit.mjDSBL_DAMPER)


def _floats(text, default):
    return np.array([float(x) for x in text.split()]) if text else np.array(default, float)


def _rpy_matrix(rpy):
    """URDF's rpy: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    (cr, cp, cy), (sr, sp, sy) = np.cos(rpy), np.sin(rpy)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _matrix_rpy(r):
    """The rpy of a rotation matrix (the inverse of _rpy_matrix, gimbal lock included)."""
    pitch = math.atan2(-r[2, 0], math.hypot(r[0, 0], r[1, 0]))
    if math.hypot(r[0, 0], r[1, 0]) < 1e-12:
        return np.array([0.0, pitch, math.atan2(-r[0, 1], r[1, 1])])
    return np.array([math.atan2(r[2, 1], r[2, 2]), pitch, math.atan2(r[1, 0], r[0, 0])])


def _axis_rotation(axis, angle):
    """Rodrigues: the rotation by `angle` about the unit `axis`."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def _weld(joint, angle):
    """Turns a revolute, continuous or prismatic joint into a fixed one at `angle`."""
    origin = joint.find("origin")
    if origin is None:
        origin = ET.SubElement(joint, "origin")
    xyz = _floats(origin.get("xyz"), [0, 0, 0])
    rot = _rpy_matrix(_floats(origin.get("rpy"), [0, 0, 0]))
    axis_el = joint.find("axis")
    axis = _floats(axis_el.get("xyz") if axis_el is not None else None, [1, 0, 0])
    axis = axis / np.linalg.norm(axis)
    if joint.get("type") == "prismatic":
        xyz = xyz + rot @ axis * angle
    else:
        rot = rot @ _axis_rotation(axis, angle)
    origin.set("xyz", " ".join(repr(float(x)) for x in xyz))
    origin.set("rpy", " ".join(repr(float(x)) for x in _matrix_rpy(rot)))
    joint.set("type", "fixed")
    for tag in ("axis", "limit", "dynamics", "mimic", "safety_controller", "calibration"):
        for el in joint.findall(tag):
            joint.remove(el)


def urdf_for_mujoco(urdf: str, welded: Mapping[str, float] | None = None) -> str:
    """URDF text MuJoCo loads without the meshes: `urdf` (a path, or URDF text starting with
    '<'), its visual and collision elements removed, the joints of `welded` ({name: angle})
    made fixed at those angles, and the compiler options of this module's docstring."""
    text = urdf if urdf.lstrip().startswith("<") else open(urdf, encoding="utf-8").read()
    root = ET.fromstring(text)
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                link.remove(el)
    # The robot's own <joint> elements: a <transmission> names joints too.
    joints = {j.get("name"): j for j in root.findall("joint")}
    for name, angle in (welded or {}).items():
        if name not in joints or joints[name].get("type") == "fixed":
            raise ValueError(f"cannot weld joint '{name}': the URDF has no moving joint of "
                             f"that name (it has {sorted(joints)})")
        _weld(joints[name], float(angle))
    for old in root.findall("mujoco"):
        root.remove(old)
    ET.SubElement(ET.SubElement(root, "mujoco"), "compiler", COMPILER)
    return ET.tostring(root, encoding="unicode")


def _per_joint(value, names, what):
    """A float for every joint, or a {joint: value} dict (the others 0)."""
    if isinstance(value, Mapping):
        unknown = set(value) - set(names)
        if unknown:
            raise ValueError(f"{what}: unknown joints {sorted(unknown)} (the joints are {names})")
        return np.array([float(value.get(n, 0.0)) for n in names])
    return np.full(len(names), float(value))


class Plant:
    """MuJoCo's simulation of `urdf` as the plant of the planar task `task` (an
    iivs.PlanarTask built from the same URDF): its active joints driven, found by name, its
    locked joints welded.

    mass_scale: every link's mass and rotational inertia times this factor (a plant heavier
    than the controller's model, as `Model.with_scaled_links`). damping (N m s/rad), friction
    (dry friction loss, N m) and armature (kg m^2): the active joints' extra effects, a float
    for both or a {joint: value} dict. timestep: MuJoCo's step; `step(tau, period)` takes
    round(period / timestep) of them with tau held. integrator: MuJoCo's ("implicitfast":
    damping implicit; "euler", "implicit", "rk4").
    """

    def __init__(self, urdf, task, *, mass_scale=1.0, damping=0.0, friction=0.0, armature=0.0,
                 timestep=1e-3, integrator="implicitfast"):
        if integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {sorted(INTEGRATORS)}, not {integrator!r}")
        self.task = task
        self.locked = dict(task.locked_joints)
        self.model = mujoco.MjModel.from_xml_string(urdf_for_mujoco(urdf, self.locked))
        self.data = mujoco.MjData(self.model)
        self.active = list(task.active_joints)
        self._qadr, self._dadr = self._addresses(self.active)
        self.end_body = self._id(mujoco.mjtObj.mjOBJ_BODY, task.end_link, "body (URDF link)")
        origin, e1, e2 = (np.asarray(v, float) for v in task.plane)
        self.plane_origin, self.plane_axes = origin, np.column_stack([e1, e2])
        self._configure(mass_scale, damping, friction, armature, timestep, integrator)
        self.reset(np.zeros(2))

    def _id(self, kind, name, what):
        i = mujoco.mj_name2id(self.model, kind, name)
        if i < 0:
            raise ValueError(f"MuJoCo's model of the URDF has no {what} named '{name}'")
        return i

    def _addresses(self, names):
        ids = [self._id(mujoco.mjtObj.mjOBJ_JOINT, n, "joint") for n in names]
        return (np.array([self.model.jnt_qposadr[i] for i in ids], int),
                np.array([self.model.jnt_dofadr[i] for i in ids], int))

    def _configure(self, mass_scale, damping, friction, armature, timestep, integrator):
        m = self.model
        m.body_mass[1:] *= mass_scale
        m.body_inertia[1:] *= mass_scale
        m.dof_damping[:] = m.dof_frictionloss[:] = m.dof_armature[:] = 0.0
        m.dof_damping[self._dadr] = _per_joint(damping, self.active, "damping")
        m.dof_frictionloss[self._dadr] = _per_joint(friction, self.active, "friction")
        m.dof_armature[self._dadr] = _per_joint(armature, self.active, "armature")
        m.opt.timestep = timestep
        m.opt.integrator = INTEGRATORS[integrator]
        m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
        # The constants derived from the masses (subtree masses, the solver's weights).
        mujoco.mj_setConst(m, self.data)

    def reset(self, q, qd=None):
        """The active joints at q (task order) with velocities qd (default 0)."""
        d = self.data
        mujoco.mj_resetData(self.model, d)
        d.qpos[self._qadr] = q
        d.qvel[self._dadr] = np.zeros(2) if qd is None else qd
        mujoco.mj_forward(self.model, d)

    @property
    def q(self):
        """The active joints' angles, in task.active_joints order."""
        return self.data.qpos[self._qadr].copy()

    @property
    def qd(self):
        return self.data.qvel[self._dadr].copy()

    @property
    def t(self):
        return self.data.time

    def end_position(self):
        """World position of the end link (URDF link frame origin) at the current state."""
        mujoco.mj_kinematics(self.model, self.data)
        return self.data.xpos[self.end_body].copy()

    def y(self):
        """The end link in the task plane's coordinates: [e1, e2]^T (p - origin), the y of (25)."""
        return self.plane_axes.T @ (self.end_position() - self.plane_origin)

    def step(self, tau, period):
        """Holds the active joints' torques tau for `period` seconds (MuJoCo steps of
        model.opt.timestep)."""
        d, n = self.data, max(1, round(period / self.model.opt.timestep))
        d.qfrc_applied[:] = 0.0
        d.qfrc_applied[self._dadr] = tau
        for _ in range(n):
            mujoco.mj_step(self.model, d)

    def inverse_dynamics(self, q, qd, qdd, *, rigid=True):
        """MuJoCo's inverse dynamics (mj_inverse) of the active joints at (q, qd, qdd), all in
        task order; rigid=True: constraints and passive forces off (with the model's
        armature), which leaves M(q) qdd + C(q, qd) qd + G(q) of the URDF."""
        m, d = self.model, mujoco.MjData(self.model)
        d.qpos[:] = self.data.qpos
        d.qpos[self._qadr], d.qvel[self._dadr], d.qacc[self._dadr] = q, qd, qdd
        flags = m.opt.disableflags
        if rigid:
            m.opt.disableflags = flags | RIGID_ONLY
        try:
            mujoco.mj_inverse(m, d)
        finally:
            m.opt.disableflags = flags
        return d.qfrc_inverse[self._dadr].copy()
