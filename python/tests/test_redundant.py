"""The redundant planar task from Python (issue 37): `PlanarTask(model, link, [j1, j2, j3])`
with three joints about parallel axes gives Khatib's task model, and `RedundantCascade` drives it. Checked against routes that do
not go through the binding's Rust task code: Pinocchio's values committed in
tests/data/redundant (M, J, Lambda, Jbar, N, mu, p, ABA under a torque), the full model's own
dynamics calls (crba, frame_jacobian, generalized_gravity, aba), the formulas recomputed in
NumPy from the same object's J and M, and for two joints (25)'s H, D, W of the square task."""

import json

import numpy as np
import pytest

import iivs
from conftest import ROOT, urdf

CASES = {
    "ur5": ("tool0", ["shoulder_lift_joint", "elbow_joint", "wrist_1_joint"]),
    "panda": ("panda_hand_tcp", ["panda_joint2", "panda_joint4", "panda_joint6"]),
    "zebra_zero": ("tool", ["j2", "j3", "j5"]),
}


def reference(robot):
    with open(ROOT / "tests" / "data" / "redundant" / f"{robot}.json") as f:
        return json.load(f)


def task_of(robot):
    """The three-joint task of `robot` with the locks and the plane of its reference file."""
    ref = reference(robot)
    plane = ref["plane"]
    task = iivs.PlanarTask(
        iivs.Model.from_urdf(urdf(robot)), ref["end_link"], ref["active"],
        locked=dict(ref["locked"]), plane=(plane["origin"], plane["e1"], plane["e2"]),
    )
    return task, ref


def states(task, rng, n):
    """n random (q, qd) inside the active joints' ranges, skipping singular ones."""
    lo, hi = np.array([task.joint_range(i) for i in range(task.k)]).T
    out = []
    while len(out) < n:
        q, qd = rng.uniform(lo, hi), rng.uniform(-2.0, 2.0, task.k)
        try:
            task.evaluate(q, qd)
        except iivs.TaskError:
            continue
        out.append((q, qd))
    return out


@pytest.mark.parametrize("robot", CASES)
def test_three_joints_give_the_redundant_task(robot):
    link, active = CASES[robot]
    task = iivs.PlanarTask(iivs.Model.from_urdf(urdf(robot)), link, active)
    assert task.is_redundant and task.k == 3 and task.active_joints == active
    assert task.model.nv == 3 and task.marker == [0.0, 0.0, 0.0]
    lo, hi = task.joint_range(2)
    q = np.array([0.5 * (a + b) for a, b in (task.joint_range(i) for i in range(3))])
    st = task.evaluate(q, np.zeros(3))
    shapes = {"y": (2,), "yd": (2,), "J": (2, 3), "Jdot": (2, 3), "M": (3, 3), "M_inv": (3, 3),
              "C": (3, 3), "G": (3,), "Lambda": (2, 2), "Jbar": (3, 2), "N": (3, 3), "mu": (2,),
              "p": (2,), "D": (2, 2)}
    for key, shape in shapes.items():
        assert st[key].shape == shape, key
        assert st[key].dtype == np.float64 and st[key].flags.c_contiguous, key
    assert lo < hi
    two = iivs.PlanarTask(iivs.Model.from_urdf(urdf(robot)), link, active[:2])
    assert not two.is_redundant and two.k == 2


@pytest.mark.parametrize("robot", CASES)
def test_against_pinocchio(robot):
    """Every quantity at the committed states equals Pinocchio 4.1's (buildReducedModel, crba,
    computeMinverse, the frame Jacobian and its time variation, the projections in NumPy) to
    1e-9, and ABA under the committed torque gives its joint and task accelerations."""
    task, ref = task_of(robot)
    for s in ref["samples"]:
        st = task.evaluate(s["q"], s["qd"])
        for ours, theirs in [("y", "y"), ("J", "J"), ("Jdot", "Jdot"), ("M", "M"),
                             ("M_inv", "M_inv"), ("C", "C"), ("G", "G"), ("Lambda", "Lambda"),
                             ("Jbar", "Jbar"), ("N", "N"), ("mu", "mu"), ("p", "p_g")]:
            np.testing.assert_allclose(st[ours], np.array(s[theirs]), rtol=0, atol=1e-9,
                                       err_msg=f"{robot} {ours}")
        np.testing.assert_allclose(st["position"], s["position"], rtol=0, atol=1e-9)
        qdd = task.forward_dynamics(s["q"], s["qd"], s["tau"])
        np.testing.assert_allclose(qdd, s["qdd"], rtol=0, atol=1e-9)


@pytest.mark.parametrize("robot", CASES)
def test_against_the_full_model(robot):
    """M, G and J of the three active joints are the full model's crba, generalized_gravity and
    frame Jacobian (projected on the plane) at full_configuration(q), rows and columns of the
    active joints: the locking and the reduction are not in this route."""
    task, _ = task_of(robot)
    full = iivs.Model.from_urdf(urdf(robot))
    data = full.create_data()
    idx = [full.joint_id(n) for n in task.active_joints]
    _, e1, e2 = task.plane
    e = np.stack([e1, e2])
    for q, qd in states(task, np.random.default_rng(37), 20):
        st = task.evaluate(q, qd)
        qf = task.full_configuration(q)
        np.testing.assert_allclose(qf[idx], q, rtol=0, atol=0)
        m = iivs.crba(full, data, qf)
        np.testing.assert_allclose(st["M"], m[np.ix_(idx, idx)], rtol=0, atol=1e-9)
        g = iivs.generalized_gravity(full, data, qf)
        np.testing.assert_allclose(st["G"], g[idx], rtol=0, atol=1e-9)
        j6 = iivs.frame_jacobian(full, data, qf, task.end_link)
        np.testing.assert_allclose(st["J"], e @ j6[:3, idx], rtol=0, atol=1e-9)
        np.testing.assert_allclose(st["yd"], st["J"] @ qd, rtol=0, atol=1e-12)


@pytest.mark.parametrize("robot", CASES)
def test_khatib_model_recomputed_in_numpy(robot):
    """From the object's own J, Jdot, M, C, G: Lambda = (J M^-1 J^T)^-1 (M^-1 by NumPy's
    inverse, not the object's), Jbar = M^-1 J^T Lambda with J Jbar = I, N = I - Jbar J with
    J N = 0, N^T J^T = 0 (N^T removes a task force's torque J^T F entirely), N N = N, and
    M^-1 N^T = N M^-1 (dynamic consistency); mu = Jbar^T C qd - Lambda Jdot qd, p = Jbar^T G."""
    task, _ = task_of(robot)
    for q, qd in states(task, np.random.default_rng(7), 20):
        st = task.evaluate(q, qd)
        j, m = st["J"], st["M"]
        m_inv = np.linalg.inv(m)
        lam = np.linalg.inv(j @ m_inv @ j.T)
        scale = np.abs(lam).max()
        np.testing.assert_allclose(st["Lambda"], lam, rtol=0, atol=1e-9 * scale)
        jbar = m_inv @ j.T @ lam
        np.testing.assert_allclose(st["Jbar"], jbar, rtol=0, atol=1e-9 * np.abs(jbar).max())
        np.testing.assert_allclose(j @ st["Jbar"], np.eye(2), rtol=0, atol=1e-9)
        n = st["N"]
        np.testing.assert_allclose(n, np.eye(3) - jbar @ j, rtol=0, atol=1e-9)
        np.testing.assert_allclose(j @ n, np.zeros((2, 3)), rtol=0, atol=1e-9)
        np.testing.assert_allclose(n.T @ j.T, np.zeros((3, 2)), rtol=0, atol=1e-9)
        np.testing.assert_allclose(n @ n, n, rtol=0, atol=1e-9)
        np.testing.assert_allclose(m_inv @ n.T, n @ m_inv, rtol=0, atol=1e-9)
        mu = jbar.T @ st["C"] @ qd - lam @ st["Jdot"] @ qd
        np.testing.assert_allclose(st["mu"], mu, rtol=0, atol=1e-9 * max(1.0, np.abs(mu).max()))
        np.testing.assert_allclose(st["p"], jbar.T @ st["G"], rtol=0, atol=1e-9 * scale)


@pytest.mark.parametrize("robot", CASES)
def test_null_space_torque_leaves_the_task_alone(robot):
    """Under tau = J^T (mu + p) + N^T tau_0 the plant's task acceleration J qdd + Jdot qd (ABA
    on the object's reduced model) is zero to 1e-9 for any tau_0, while tau_0 unprojected moves
    it (the check can fail); and J^T F adds Lambda^-1 F."""
    task, _ = task_of(robot)
    rng = np.random.default_rng(11)
    moved = 0.0
    for q, qd in states(task, rng, 20):
        st = task.evaluate(q, qd)
        j, n = st["J"], st["N"]
        tau0 = rng.uniform(-30.0, 30.0, 3)
        base = j.T @ (st["mu"] + st["p"])
        np.testing.assert_allclose(task.force_to_torque(q, st["mu"] + st["p"]), base,
                                   rtol=0, atol=1e-12)
        qdd = task.forward_dynamics(q, qd, base + n.T @ tau0)
        np.testing.assert_allclose(j @ qdd + st["Jdot"] @ qd, 0.0, rtol=0, atol=1e-9)
        raw = task.forward_dynamics(q, qd, base + tau0)
        moved = max(moved, np.abs(j @ raw + st["Jdot"] @ qd).max())
        f = rng.uniform(-5.0, 5.0, 2)
        qdd = task.forward_dynamics(q, qd, j.T @ (st["mu"] + st["p"] + f) + n.T @ tau0)
        np.testing.assert_allclose(j @ qdd + st["Jdot"] @ qd, np.linalg.solve(st["Lambda"], f),
                                   rtol=0, atol=1e-9)
    assert moved > 1e-3, "tau_0 alone never moved the task: the check tests nothing"


@pytest.mark.parametrize("robot", CASES)
def test_two_joints_reduce_to_25(robot):
    """PlanarTask.redundant with two joints is (25): Lambda = H, D = D, p = W, Jbar = J^-1,
    N = 0, to 1e-12 relative against the square task, at states with cond(J) <= 10."""
    link, active = CASES[robot]
    model = iivs.Model.from_urdf(urdf(robot))
    locked = {active[2]: 0.5 * sum(iivs.PlanarTask(model, link, active).joint_range(2))}
    square = iivs.PlanarTask(model, link, active[:2], locked=locked)
    khatib = iivs.PlanarTask.redundant(model, link, active[:2], locked=locked)
    assert khatib.is_redundant and khatib.k == 2 and not square.is_redundant
    rng = np.random.default_rng(25)
    checked = 0
    for q, qd in states(square, rng, 200):
        a = square.evaluate(q, qd)
        if a["sigma_max"] / a["sigma_min"] > 10.0:
            continue
        b = khatib.evaluate(q, qd)
        for ours, theirs in [("Lambda", "H"), ("D", "D"), ("p", "W"), ("Jbar", "J_inv")]:
            scale = np.abs(a[theirs]).max()
            np.testing.assert_allclose(b[ours], a[theirs], rtol=0, atol=1e-12 * scale,
                                       err_msg=f"{robot} {ours}")
        np.testing.assert_allclose(b["N"], 0.0, rtol=0, atol=1e-12)
        np.testing.assert_allclose(b["mu"], a["D"] @ a["yd"], rtol=0,
                                   atol=1e-12 * max(1.0, np.abs(b["mu"]).max()))
        checked += 1
    assert checked >= 20, checked


def test_inputs_in_any_layout():
    """q, qd, tau read in logical order whatever their memory (Fortran, strided, reversed)."""
    task, ref = task_of("ur5")
    s = ref["samples"][0]
    q, qd, tau = (np.array(s[k]) for k in ("q", "qd", "tau"))
    want = task.evaluate(q, qd)
    wide = np.zeros((3, 2))
    wide[:, 1] = q
    for view in (wide[:, 1], q[::-1].copy()[::-1], np.asfortranarray(q.reshape(3, 1))[:, 0]):
        got = task.evaluate(view, qd)
        for key in ("Lambda", "Jbar", "N"):
            np.testing.assert_array_equal(got[key], want[key])
    np.testing.assert_array_equal(task.forward_dynamics(q[::-1].copy()[::-1], qd, tau),
                                  task.forward_dynamics(q, qd, tau))


def test_refusals_name_what_to_do():
    model = iivs.Model.from_urdf(urdf("ur5"))
    link, active = CASES["ur5"]
    with pytest.raises(iivs.TaskError, match="shoulder_pan_joint"):
        iivs.PlanarTask(model, link, ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"])
    with pytest.raises(ValueError, match="marker"):
        iivs.PlanarTask(model, link, active, marker=[0.0, 0.0, 0.1])
    with pytest.raises(ValueError, match="determinant"):
        iivs.PlanarTask(model, link, active, singularity_measure="determinant")
    with pytest.raises(iivs.TaskError):
        iivs.PlanarTask(model, link, ["elbow_joint"])
    task = iivs.PlanarTask(model, link, active)
    with pytest.raises(iivs.TaskError, match="out of reach"):
        task.inverse_kinematics([10.0, 10.0])
    with pytest.raises(ValueError, match="length 2, expected 3"):
        task.inverse_kinematics([0.3, 0.2], [0.1, 0.2])
    with pytest.raises(ValueError, match="length 2, expected 3"):
        task.evaluate([0.1, 0.2], [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="index 3"):
        task.joint_range(3)
    with pytest.raises(ValueError, match="RedundantCascade"):
        iivs.CascadeController(task)
    with pytest.raises(ValueError, match="RedundantKinematic"):
        iivs.KinematicController(task)


def test_a_scenario_with_three_joints_runs_and_from_scenario_names_what_runs_it():
    # simulate() takes a k-joint scenario as `iivs simulate` does: the same summary and rows
    # as the CLI's run (k-joint columns q1 ... q3, tau1 ... tau3); a two-joint file given a third
    # joint is refused for its two-joint start; from_scenario() (a two-joint controller) names
    # what runs three joints.
    scenario = str(ROOT / "scenarios" / "ur5_three_joint.toml")
    summary, rows = iivs.simulate(scenario, {"sim.duration": 2.0})
    assert summary["status"] == "completed" and len(summary["active_joints"]) == 3
    assert summary["rows"] == len(rows["t"]) == 201
    for c in ("q3", "tau3", "sigma_min_j", "posture_error"):
        assert c in rows, c
    last = len(rows["t"]) - 1
    assert summary["final_ec_norm"] == np.hypot(rows["ec1"][last], rows["ec2"][last])
    three = ["shoulder_lift_joint", "elbow_joint", "wrist_1_joint"]
    planar = str(ROOT / "scenarios" / "ur5_planar.toml")
    with pytest.raises(iivs.ScenarioError, match="robot.q0: 2 values for the 3"):
        iivs.simulate(planar, {"robot.active_joints": three})
    with pytest.raises(iivs.ScenarioError, match=r"iivs.PlanarTask\(model, link, \[j1, j2, j3\]\)"):
        iivs.CascadeController.from_scenario(planar, {"robot.active_joints": three})


def test_redundant_controllers_from_a_k_joint_scenario():
    """RedundantCascade.from_scenario / RedundantKinematic.from_scenario build the controller
    of a k-joint scenario as simulate() does: its nominal task's joints and rest posture (the
    file's start), its sampled period with sim.mode = "sampled" (the implicit law runs in
    update() without a period given, and torque() refuses it), and the first torques equal the
    first row of simulate()'s run (the continuous form at the start state). A two-joint
    scenario, or the other servo.form, raises ValueError naming the class that runs it."""
    scenario = str(ROOT / "scenarios" / "ur5_three_joint.toml")
    three = ["shoulder_lift_joint", "elbow_joint", "wrist_1_joint"]
    c = iivs.RedundantCascade.from_scenario(scenario)
    assert c.task.active_joints == three
    np.testing.assert_array_equal(c.rest, [-1.0, 1.5, -0.5])
    summary, rows = iivs.simulate(scenario, {"sim.duration": 0.1})
    q0 = np.array([rows[f"q{i}"][0] for i in (1, 2, 3)])
    y_c0 = np.array([rows["yc1"][0], rows["yc2"][0]])
    y0 = c.task.position(q0)
    x0 = c.initial_state(0.0, y_c0, y0)
    tau = c.torque(0.0, x0, q0, np.zeros(3), y_c0)
    np.testing.assert_allclose(tau, [rows[f"tau{i}"][0] for i in (1, 2, 3)], rtol=1e-12)
    sampled = {"sim.mode": "sampled", "robust.smoothing": "implicit",
               "robust.implicit_alpha": 0.9375}
    s = iivs.RedundantCascade.from_scenario(scenario, sampled)
    s.reset(0.0, q0, y_c0)
    assert np.all(np.isfinite(s.update(1e-3, q0, np.zeros(3), y_c0)))
    with pytest.raises(iivs.ControllerError, match="sampled form"):
        s.torque(0.0, x0, q0, np.zeros(3), y_c0)
    kinematic = {"servo.form": "kinematic", "servo.gamma": 8e-3}
    k = iivs.RedundantKinematic.from_scenario(scenario, kinematic)
    assert k.task.active_joints == three
    with pytest.raises(ValueError, match="RedundantKinematic.from_scenario"):
        iivs.RedundantCascade.from_scenario(scenario, kinematic)
    with pytest.raises(ValueError, match="RedundantCascade.from_scenario"):
        iivs.RedundantKinematic.from_scenario(scenario)
    with pytest.raises(ValueError, match="CascadeController.from_scenario"):
        iivs.RedundantCascade.from_scenario(str(ROOT / "scenarios" / "ur5_planar.toml"))


def cascade_on(robot, **kw):
    """A RedundantCascade on the nominal three-joint task of `robot` with its rest posture at
    the middle of the ranges, the plant the URDF's links 20 % heavier, the camera of (71)."""
    task, ref = task_of(robot)
    plane = ref["plane"]
    heavy = iivs.Model.from_urdf(urdf(robot)).with_scaled_links(1.2)
    plant = iivs.PlanarTask(heavy, ref["end_link"], ref["active"], locked=dict(ref["locked"]),
                            plane=(plane["origin"], plane["e1"], plane["e2"]))
    camera = iivs.Camera.from_rotation_and_discrepancy(0.5, 0.5)
    return task, plant, camera


def test_redundant_cascade_torque_is_its_parts():
    """torque = J^T F + N^T tau_0 with J, N from the task's own evaluate; with F-hat = 0 the
    force is the boundary-layer law -rho s / (|s| + epsilon) - K_D s; tau_0 is the posture law
    -d qd - k (q - rest) (no limit spring in the middle of the ranges)."""
    task, _, camera = cascade_on("zebra_zero")
    c = iivs.RedundantCascade(task, nominal="zero", k_d=[4.0, 6.0], epsilon=0.02,
                              posture_stiffness=3.0, posture_damping=1.5)
    assert c.n_states == 16 and c.task.k == 3
    rest = c.rest
    rng = np.random.default_rng(5)
    for q, qd in states(task, rng, 10):
        q = rest + 0.3 * (q - rest) / np.abs(q - rest).max()
        y = task.position(q)
        x = c.initial_state(0.0, camera.project(y), y) + rng.uniform(-1e-2, 1e-2, 16)
        tau = c.torque(0.3, x, q, qd, camera.project(y))
        d = c.diagnostics()
        st = task.evaluate(q, qd)
        np.testing.assert_allclose(d["tau0"], -1.5 * qd - 3.0 * (q - rest), rtol=0, atol=1e-12)
        np.testing.assert_allclose(d["null_torque"], st["N"].T @ d["tau0"], rtol=0, atol=1e-9)
        np.testing.assert_allclose(tau, st["J"].T @ d["force"] + d["null_torque"], rtol=0,
                                   atol=1e-9)
        s = d["s"]
        law = -d["rho"] * s / (np.linalg.norm(s) + 0.02) - np.array([4.0, 6.0]) * s
        np.testing.assert_allclose(d["force"], law, rtol=0, atol=1e-9)
        assert d["rho"] > 0.0 and np.linalg.norm(s) > 0.0


def test_redundant_cascade_tracks_from_python():
    """The user's loop in Python: the UR5's three joints, the plant 20 % heavier, an ellipse
    starting at the start posture's image, RK4 at 0.5 ms over 16 s on [q, qd, x] (explicit:
    the Zebra Zero's light wrist, M's smallest eigenvalue 4e-4, would need a stiff integrator):
    last-quarter |e_c| below a tenth of the smaller radius, every joint inside its limits."""
    task, plant, camera = cascade_on("ur5")
    q0 = np.array([-1.0, 1.5, -0.5])
    y0 = plant.position(q0)
    radii = [0.05, 0.03]
    centre = camera.project(y0) - np.array([radii[0], 0.0])
    reference = {"kind": "ellipse", "centre": centre.tolist(), "radii": radii, "omega": 0.5}
    c = iivs.RedundantCascade(task, reference, gamma=[8e-3, 1e-2],
                              theta_hat0=0.8 * camera.theta_star, rest=q0)
    k = 3

    def rhs(t, s):
        q, qd, x = s[:k], s[k:2 * k], s[2 * k:]
        y_c = camera.project(plant.position(q))
        tau = c.torque(t, x, q, qd, y_c)
        return np.concatenate([qd, plant.forward_dynamics(q, qd, tau), c.derivatives(t, x, y_c)])

    s = np.concatenate([q0, np.zeros(k), c.initial_state(0.0, camera.project(y0), y0)])
    h, duration = 5e-4, 16.0
    lo = np.array([plant.model.lower_limits]).ravel()
    hi = np.array([plant.model.upper_limits]).ravel()
    worst, margin = 0.0, np.inf
    for n in range(int(round(duration / h))):
        t = n * h
        k1 = rhs(t, s)
        k2 = rhs(t + h / 2, s + h / 2 * k1)
        k3 = rhs(t + h / 2, s + h / 2 * k2)
        k4 = rhs(t + h, s + h * k3)
        s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        margin = min(margin, np.min(s[:k] - lo), np.min(hi - s[:k]))
        if t + h >= 0.75 * duration:
            rhs(t + h, s)
            worst = max(worst, np.linalg.norm(c.diagnostics()["e_c"]))
    assert np.all(np.isfinite(s))
    print(f"last-quarter max |e_c| {worst:.3e}, smallest limit margin {margin:.3f} rad")
    assert worst < 0.1 * min(radii), worst
    assert margin > 0.0, margin


def test_redundant_cascade_sampled_form_tracks_a_zebra_zero_at_1_khz_with_30_hz_frames():
    """The robot's loop in Python, as a real robot runs it: joint readings and torques at
    1 kHz, a camera frame every 33 ticks, reset() once, update() once a tick, the implicit law
    on Lambda-hat (alpha = 1 - f^2); the plant (links 20 % heavier) integrated between ticks
    under the held torques by RK4 in four steps. The Zebra Zero's light wrist, which the
    continuous law in an explicit RK4 loop cannot take (above), tracks: last-quarter |e_c|
    below a tenth of the smaller radius, every joint inside its limits. Its refusals: the
    implicit law without a period, or through torque()."""
    task, plant, camera = cascade_on("zebra_zero")
    q0 = np.array([0.8, -0.9, 0.3])
    y0 = plant.position(q0)
    radii = [0.05, 0.03]
    centre = camera.project(y0) - np.array([radii[0], 0.0])
    reference = {"kind": "ellipse", "centre": centre.tolist(), "radii": radii, "omega": 0.5}
    kw = dict(gamma=[8e-3, 1e-2], theta_hat0=0.8 * camera.theta_star, rest=q0,
              smoothing="implicit", implicit_alpha=1.0 - 0.25 ** 2)
    with pytest.raises(iivs.ControllerError, match="period"):
        iivs.RedundantCascade(task, reference, **kw)
    period = 1e-3
    c = iivs.RedundantCascade(task, reference, period=period, **kw)
    k, q, qd = 3, q0.copy(), np.zeros(3)
    c.reset(0.0, q, camera.project(y0))
    with pytest.raises(iivs.ControllerError, match="sampled form"):
        c.torque(0.0, c.state(), q, qd, camera.project(y0))
    lo = np.array([plant.model.lower_limits]).ravel()
    hi = np.array([plant.model.upper_limits]).ravel()
    duration, worst, margin = 30.0, 0.0, np.inf
    h = period / 4
    for n in range(int(round(duration / period)) + 1):
        t = n * period
        y_c = camera.project(plant.position(q))
        tau = c.update(t, q, qd, y_c if n % 33 == 0 else None)
        if t >= 0.75 * duration:
            worst = max(worst, np.linalg.norm(y_c - c.state()[:2]))
        margin = min(margin, np.min(q - lo), np.min(hi - q))
        for _ in range(4):
            a1 = plant.forward_dynamics(q, qd, tau)
            v2 = qd + h / 2 * a1
            a2 = plant.forward_dynamics(q + h / 2 * qd, v2, tau)
            v3 = qd + h / 2 * a2
            a3 = plant.forward_dynamics(q + h / 2 * v2, v3, tau)
            v4 = qd + h * a3
            a4 = plant.forward_dynamics(q + h * v3, v4, tau)
            q = q + h / 6 * (qd + 2 * v2 + 2 * v3 + v4)
            qd = qd + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
    assert np.all(np.isfinite(q)) and np.all(np.isfinite(qd))
    print(f"sampled, 30 Hz frames: last-quarter max |e_c| {worst:.3e}, limit margin {margin:.3f}")
    assert worst < 0.1 * min(radii), worst
    assert margin > 0.0, margin


def test_redundant_cascade_sampled_frames_watchdog_and_stamps():
    """set_frame_options: the watchdog holds the arm once no frame came for max_frame_age
    (diagnostics' watchdog, the hold's torques G-hat(q) + diag(M-hat(q)) (w^2 (q_h - q) -
    2 w qdot) from the task's own evaluate at the engagement's q_h = q), the next frame
    resumes; a frame off the prediction beyond the gate is dropped and counted; a stamp
    without a frame, a gate that is not positive, are refused."""
    task, plant, camera = cascade_on("zebra_zero")
    q0 = np.array([0.8, -0.9, 0.3])
    y0 = plant.position(q0)
    reference = {"kind": "ellipse", "centre": (camera.project(y0) - [0.05, 0.0]).tolist(),
                 "radii": [0.05, 0.03], "omega": 0.5}
    c = iivs.RedundantCascade(task, reference, theta_hat0=0.8 * camera.theta_star, rest=q0,
                              smoothing="implicit", implicit_alpha=0.9375, period=1e-3)
    assert c.frame_options()["max_frame_age"] == np.inf
    with pytest.raises(iivs.ControllerError):
        c.set_frame_options(gate=-1.0)
    c.set_frame_options(latency_compensation=True, gate=0.02, max_frame_age=0.01,
                        hold_bandwidth=10.0)
    assert c.frame_options() == {"latency_compensation": True, "gate": 0.02,
                                 "max_frame_age": 0.01, "hold_bandwidth": 10.0}
    q, qd = q0.copy(), np.zeros(3)
    c.reset(0.0, q, camera.project(y0))
    with pytest.raises(ValueError, match="stamp"):
        c.update(1e-3, q, qd, None, stamp=0.0)
    y_c = camera.project(plant.position(q))
    c.update(1e-3, q, qd, y_c + [0.05, 0.0], stamp=5e-4)
    assert c.diagnostics()["outliers"] == 1
    held = None
    for n in range(2, 20):
        tau = c.update(n * 1e-3, q, qd)
        d = c.diagnostics()
        if d["watchdog"]:
            held = tau
            break
    assert held is not None and n * 1e-3 > 0.01, n
    st = task.evaluate(q, qd)
    hold = st["G"] + np.diag(st["M"]) * (100.0 * (q - q) - 20.0 * qd)
    np.testing.assert_allclose(held, hold, rtol=1e-12, atol=1e-12)
    c.update((n + 1) * 1e-3, q, qd, y_c)
    assert not c.diagnostics()["watchdog"]
    # Torque limits: the command clipped, saturated said.
    with pytest.raises(iivs.ControllerError):
        c.set_torque_limits([1.0, 0.0, 1.0])
    c.set_torque_limits([0.5, 0.5, 0.5])
    tau = c.update((n + 2) * 1e-3, q, qd, y_c)
    assert np.all(np.abs(tau) <= 0.5) and c.diagnostics()["saturated"]


def test_redundant_cascade_refuses_a_two_joint_task():
    model = iivs.Model.from_urdf(urdf("two_link_planar"))
    with pytest.raises(ValueError, match="PlanarTask.redundant"):
        iivs.RedundantCascade(iivs.PlanarTask(model, "ee", ["joint1", "joint2"]))
    two = iivs.PlanarTask.redundant(model, "ee", ["joint1", "joint2"])
    assert iivs.RedundantCascade(two).task.k == 2
    task, _ = task_of("ur5")
    with pytest.raises(ValueError, match="implicit"):
        iivs.RedundantCascade(task, smoothing="sign")
    with pytest.raises(iivs.ControllerError, match="period"):
        iivs.RedundantCascade(task, smoothing="implicit")


def test_inverse_kinematics_of_three_joints_is_nearest_the_seed():
    # The target made from a configuration; the seed 0.05 rad from it: the solution reaches
    # the target to 1e-9 m within the limits, no farther from the seed than that configuration,
    # with no null-space part of q - seed left (the first-order condition of the nearest one).
    model = iivs.Model.from_urdf(urdf("ur5"))
    link, active = CASES["ur5"]
    task = iivs.PlanarTask(model, link, active)
    rng = np.random.default_rng(37)
    for _ in range(10):
        q_true = np.array([-1.0, 1.5, -0.5]) + rng.uniform(-0.3, 0.3, 3)
        target = task.position(q_true)
        seed = q_true + rng.uniform(-0.05, 0.05, 3)
        q = task.inverse_kinematics(target, seed)
        assert q.shape == (3,)
        assert np.linalg.norm(task.position(q) - target) <= 1e-9
        assert np.linalg.norm(q - seed) <= np.linalg.norm(q_true - seed) + 1e-9
        j = task.evaluate(q, np.zeros(3))["J"]
        away = q - seed
        null = away - j.T @ np.linalg.solve(j @ j.T, j @ away)
        assert np.linalg.norm(null) <= 1e-6 * np.linalg.norm(away)
        for i in range(3):
            lo, hi = task.joint_range(i)
            assert lo - 1e-12 <= q[i] <= hi + 1e-12


def test_redundant_kinematic_tracks_on_a_velocity_controlled_arm():
    """RedundantKinematic from Python on the UR5's three joints: the joints follow the
    command (an ideal velocity-controlled arm), RK4 at 5 ms over 20 s on [q, x]; the link
    moves at the damped pseudo-inverse's task velocity J J^T (J J^T + d^2 I)^-1 v (the
    null-space motion adds nothing to it), the last-quarter |e_c| is below a tenth of the
    smaller radius and every joint stays inside its limits."""
    task, plant, camera = cascade_on("ur5")
    q0 = np.array([-1.0, 1.5, -0.5])
    y0 = plant.position(q0)
    radii = [0.05, 0.03]
    centre = camera.project(y0) - np.array([radii[0], 0.0])
    reference = {"kind": "ellipse", "centre": centre.tolist(), "radii": radii, "omega": 0.5}
    d = 0.01
    c = iivs.RedundantKinematic(task, reference, gamma=[8e-3, 8e-3],
                                theta_hat0=0.8 * camera.theta_star, damping=d, rest=q0)
    assert c.n_states == 16 and c.task.k == 3
    k = 3

    def rhs(t, s):
        q, x = s[:k], s[k:]
        y_c = camera.project(plant.position(q))
        return np.concatenate([c.joint_velocity(t, x, q, y_c), c.derivatives(t, x, y_c)])

    s = np.concatenate([q0, c.initial_state(0.0, camera.project(y0))])
    h, duration = 5e-3, 20.0
    lo = np.array([plant.model.lower_limits]).ravel()
    hi = np.array([plant.model.upper_limits]).ravel()
    worst, margin = 0.0, np.inf
    for n in range(int(round(duration / h))):
        t = n * h
        if n % 100 == 0:
            q, x = s[:k], s[k:]
            y_c = camera.project(plant.position(q))
            v = c.task_velocity(t, x, y_c)
            j = task.evaluate(q, np.zeros(k))["J"]
            jjt = j @ j.T
            want = jjt @ np.linalg.solve(jjt + d * d * np.eye(2), v)
            got = j @ c.joint_velocity(t, x, q, y_c)
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15 * np.abs(v).max())
        k1 = rhs(t, s)
        k2 = rhs(t + h / 2, s + h / 2 * k1)
        k3 = rhs(t + h / 2, s + h / 2 * k2)
        k4 = rhs(t + h, s + h * k3)
        s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        margin = min(margin, np.min(s[:k] - lo), np.min(hi - s[:k]))
        if t + h >= 0.75 * duration:
            e_c = camera.project(plant.position(s[:k])) - s[k:k + 2]
            worst = max(worst, np.linalg.norm(e_c))
    assert np.all(np.isfinite(s))
    print(f"kinematic: last-quarter max |e_c| {worst:.3e}, smallest limit margin {margin:.3f} rad")
    assert worst < 0.1 * min(radii), worst
    assert margin > 0.0, margin
    with pytest.raises(ValueError, match="PlanarTask.redundant"):
        model = iivs.Model.from_urdf(urdf("two_link_planar"))
        iivs.RedundantKinematic(iivs.PlanarTask(model, "ee", ["joint1", "joint2"]))
    with pytest.raises(iivs.ControllerError):
        iivs.RedundantKinematic(task, damping=-1.0)
