"""MuJoCo as the plant (iivs.mujoco, python/examples/mujoco_loop.py): MuJoCo's inverse dynamics
of the URDFs equals iivs.rnea (which checks the joint mapping by name and the welds of the
locked joints), the plant's extra effects sit on the joints they are given to, and the cascade
built from the nominal URDF tracks on MuJoCo's simulation of the two-link arm, the UR5 and the
Zebra Zero with masses 1.2x, damping 0.5, friction 0.2 N m and armature 0.05.

CI installs mujoco (.ci/run); elsewhere these tests are skipped without it."""

import os
import re
import sys

import numpy as np
import pytest

import iivs
from conftest import ROOT, sample_states, urdf

if os.environ.get("CI"):
    import mujoco  # CI must run these tests: a missing package fails, not skips.
else:
    mujoco = pytest.importorskip("mujoco")
import iivs.mujoco as imj  # noqa: E402

sys.path.insert(0, str(ROOT / "python" / "examples"))
import mujoco_loop  # noqa: E402

ROBOTS = ["two_link_planar", "ur5", "zebra_zero"]
SECONDS = 16.0  # a period of the ellipse (12.6 s) and a quarter
# Locks away from 0 (the task stays planar: the locked joints only move the plane).
TASKS = {
    "two_link_planar": ("ee", ["joint1", "joint2"], {}),
    "ur5": ("tool0", ["shoulder_lift_joint", "elbow_joint"],
            {"shoulder_pan_joint": 0.3, "wrist_1_joint": -0.5, "wrist_2_joint": 0.4,
             "wrist_3_joint": 1.0}),
    "zebra_zero": ("marker", ["j2", "j3"], {"j1": 0.2, "j4": 0.3, "j5": -0.2, "j6": 0.5}),
}


def rigid_inverse(m, q, v, a):
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:], d.qacc[:] = q, v, a
    m.opt.disableflags |= imj.RIGID_ONLY
    mujoco.mj_inverse(m, d)
    return d.qfrc_inverse.copy()


@pytest.mark.parametrize("name", ROBOTS)
def test_mj_inverse_equals_rnea_on_the_whole_urdf(name):
    model = iivs.Model.from_urdf(urdf(name))
    m = mujoco.MjModel.from_xml_string(imj.urdf_for_mujoco(urdf(name)))
    np.testing.assert_array_equal(m.opt.gravity, model.gravity)
    # iivs's coordinate i is MuJoCo's joint of the same name.
    ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in model.joint_names]
    assert min(ids) >= 0 and m.nv == model.nv
    dof = np.array([m.jnt_dofadr[i] for i in ids])
    data = model.create_data()
    q, v, a = sample_states(model, np.random.default_rng(7), 20)
    worst, shuffled = 0.0, 0.0
    for qi, vi, ai in zip(q, v, a):
        x = [np.zeros(m.nv) for _ in range(3)]
        for xk, val in zip(x, (qi, vi, ai)):
            xk[dof] = val
        tau_mj = rigid_inverse(m, *x)[dof]
        tau = iivs.rnea(model, data, qi, vi, ai)
        worst = max(worst, np.max(np.abs(tau_mj - tau)) / max(1.0, np.max(np.abs(tau))))
        shuffled = max(shuffled, np.max(np.abs(rigid_inverse(m, *(xk[::-1] for xk in x))[::-1]
                                               - tau)))
    assert worst < 1e-9, worst
    # The same states given in the reversed joint order do not match: the check sees a mapping.
    assert shuffled > 1e-3


@pytest.mark.parametrize("name", ROBOTS)
def test_welded_plant_is_the_tasks_reduced_model(name):
    link, joints, locked = TASKS[name]
    model = iivs.Model.from_urdf(urdf(name))
    task = iivs.PlanarTask(model, link, joints, locked=locked)
    plant = imj.Plant(urdf(name), task)
    assert plant.model.nv == 2  # the locked joints are welded
    reduced = task.model
    data = reduced.create_data()
    q, v, a = sample_states(reduced, np.random.default_rng(3), 10)
    for qi, vi, ai in zip(q, v, a):
        tau = iivs.rnea(reduced, data, qi, vi, ai)
        np.testing.assert_allclose(plant.inverse_dynamics(qi, vi, ai), tau, rtol=1e-9,
                                   atol=1e-9)
        plant.reset(qi, vi)
        # The end link's MuJoCo position in PlanarTask.plane's coordinates is the task's y.
        np.testing.assert_allclose(plant.y(), task.position(qi), rtol=0, atol=1e-12)
        np.testing.assert_array_equal(plant.q, qi)


def test_extra_effects_sit_on_the_named_joints():
    model = iivs.Model.from_urdf(urdf("ur5"))
    link, joints, locked = TASKS["ur5"]
    task = iivs.PlanarTask(model, link, joints, locked=locked)
    plain = imj.Plant(urdf("ur5"), task)
    plant = imj.Plant(urdf("ur5"), task, mass_scale=1.2,
                      damping={"elbow_joint": 0.7, "shoulder_lift_joint": 0.5},
                      armature={"elbow_joint": 0.05}, friction=0.2)
    q, qd, qdd = np.array([-1.0, 1.5]), np.array([0.3, -0.4]), np.array([1.0, 2.0])
    rigid = plant.inverse_dynamics(q, qd, qdd)
    # Heavier links, and the armature on the elbow's acceleration only.
    expected = 1.2 * plain.inverse_dynamics(q, qd, qdd) + np.array([0.0, 0.05 * 2.0])
    np.testing.assert_allclose(rigid, expected, rtol=1e-9, atol=1e-9)
    # With the passive forces and constraints on: each joint's damping torque on its own
    # velocity, and the dry friction (saturated: moving at 0.3 rad/s) opposing it.
    passive = plant.inverse_dynamics(q, qd, qdd, rigid=False)
    np.testing.assert_allclose(passive - rigid, [0.5 * 0.3 + 0.2, 0.7 * -0.4 - 0.2], rtol=0,
                               atol=1e-6)
    with pytest.raises(ValueError, match="unknown joints"):
        imj.Plant(urdf("ur5"), task, damping={"wrist_1_joint": 1.0})


def test_dry_friction_holds_below_its_level():
    """A torque below the friction loss leaves the two-link arm (moving in a horizontal plane)
    almost still; the same torque moves the frictionless arm."""
    model = iivs.Model.from_urdf(urdf("two_link_planar"))
    task = iivs.PlanarTask(model, "ee", ["joint1", "joint2"])
    speeds = []
    for friction in (0.2, 0.0):
        plant = imj.Plant(urdf("two_link_planar"), task, friction=friction)
        plant.reset([0.4, 1.4])
        plant.step(np.array([0.1, 0.0]), 0.2)
        speeds.append(np.abs(plant.qd).max())
    assert speeds[0] < 1e-2 * speeds[1], speeds


@pytest.mark.parametrize("robot", ["two_link", "ur5", "zebra_zero"])
def test_cascade_tracks_on_mujoco(robot):
    """Masses 1.2x, damping 0.5 N m s, dry friction 0.2 N m, armature 0.05 kg m^2 (the
    example's defaults); 30 Hz frames; last-quarter |e_c| below a tenth of the ellipse's
    smaller semi-axis."""
    figures, e = mujoco_loop.run(robot, "mujoco", seconds=SECONDS)
    assert (figures["plant"], figures["frame_rate"]) == ("mujoco", 30.0)
    bound = 0.1 * figures["radius"]
    assert figures["max_ec_last_quarter"] < bound, figures
    assert figures["final_ec"] < bound, figures
    # The arm followed the ellipse (0.1 x 0.06 image units across): the bound is not met by
    # standing still.
    extent = np.ptp(e[:, 1:3], axis=0)
    assert extent[0] > 0.09 and extent[1] > 0.05, extent
    assert 0.0 < figures["peak_torque"] < 1e3


def test_the_loop_on_the_librarys_plant_is_simulate():
    """The example's loop on the library's own plant is the scenario's sampled run of
    iivs.simulate (frames, camera, controller and plant alike), to rounding."""
    seconds = 3.0
    figures, e = mujoco_loop.run("zebra_zero", "iivs", seconds=seconds)
    path, overrides = mujoco_loop.scenario("zebra_zero", seconds, 30.0)
    summary, trajectory = iivs.simulate(path, overrides)
    assert summary["status"] == "completed"
    assert figures["final_ec"] == pytest.approx(summary["final_ec_norm"], rel=1e-9, abs=1e-12)
    assert figures["peak_torque"] == pytest.approx(summary["peak_tau"], rel=1e-9)


def test_the_docs_loop_runs_as_written(monkeypatch, capsys):
    """docs/python.md's MuJoCo loop (the UR5 scenario, 50 Hz frames), run as written from the
    repository root, ends on the ellipse."""
    text = (ROOT / "docs" / "python.md").read_text()
    section = text[text.index("## MuJoCo as the plant"):]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    monkeypatch.chdir(ROOT)
    scope = {}
    exec(compile(code, "docs/python.md", "exec"), scope)
    assert scope["plant"].t == pytest.approx(16.0)
    assert np.abs(scope["e_c"]).max() < 0.003
    assert float(capsys.readouterr().out) == np.abs(scope["e_c"]).max()

