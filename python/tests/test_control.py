"""Controllers stepped from a Python loop: the user's loop of examples/robot_loop.rs, written in
Python, tracks on the two-link arm; from_scenario gives the simulator's controller."""

import math

import numpy as np
import pytest

import iivs
from conftest import urdf

PERIOD, FRAME_PERIOD = 1e-3, 1.0 / 30.0


class World:
    """The stand-in for the robot and the camera: the URDF's dynamics 20 % heavier than the
    controller's model, and a camera rotated 0.5 rad and scaled 0.5 (unknown to it)."""

    def __init__(self, model, q0):
        self.plant = iivs.PlanarTask(model.with_scaled_links(1.2), "ee", ["joint1", "joint2"])
        c, s = math.cos(0.5), math.sin(0.5)
        self.camera = iivs.Camera(0.5 * np.array([[c, s], [-s, c]]))
        self.q, self.qd = np.array(q0, float), np.zeros(2)

    def image(self):
        return self.camera.project(self.plant.position(self.q))

    def step(self, tau, period):
        """One period with the torque held (RK4, four substeps)."""
        h = period / 4
        f = lambda q, qd: self.plant.forward_dynamics(q, qd, tau)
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


def run_loop(ctrl, world, seconds, control=True):
    """1 kHz encoders, 30 Hz frames; returns (t, true |y_c - y*_c|) per tick."""
    errors, next_frame = [], 0.0
    for k in range(int(round(seconds / PERIOD)) + 1):
        t = k * PERIOD
        frame = t >= next_frame - 1e-9
        m = iivs.Measurement(t, world.q, world.qd, y_c=world.image() if frame else None)
        if frame:
            next_frame += FRAME_PERIOD
        if k == 0:
            ctrl.reset(m)
        tau = ctrl.update(m)
        errors.append((t, np.linalg.norm(world.image() - ctrl.diagnostics()["ystar_c"])))
        world.step(tau if control else np.zeros(2), PERIOD)
    return np.array(errors)


def make_controller(model, q0):
    task = iivs.PlanarTask(model, "ee", ["joint1", "joint2"])
    world = World(model, q0)
    # |first column of J| is the end effector's distance from the first joint's axis: the
    # desired ellipse's radius is a twentieth of it, as in examples/robot_loop.rs.
    radius = 0.05 * np.linalg.norm(task.evaluate(q0, [0.0, 0.0])["J"][:, 0])
    centre = world.image()
    reference = {"kind": "ellipse", "centre": centre.tolist(), "radii": [radius, 0.75 * radius],
                 "omega": 0.5, "phase": 0.0}
    ctrl = iivs.CascadeController(
        task, reference, period=PERIOD, gamma=np.eye(2) * 0.25 * radius**2,
        theta_hat0=[-1.0, 0.0, 0.0, -1.0], k_d=[5.0, 5.0], epsilon=1e-2, smoothing="implicit",
        rho="derived", fraction=0.3, k_r=0.1, nominal="model")
    return ctrl, world, radius


def test_python_loop_tracks_on_the_two_link_arm():
    model = iivs.Model.from_urdf(urdf("two_link_planar"))
    q0, seconds = [0.4, 1.4], 12.0
    ctrl, world, radius = make_controller(model, q0)
    assert ctrl.command_kind == "torque" and ctrl.period == PERIOD
    e = run_loop(ctrl, world, seconds)
    last = e[e[:, 0] >= 0.75 * seconds, 1]
    assert last.max() < 0.1 * radius, (last.max(), radius)
    assert e[-1, 1] < 0.1 * radius
    d = ctrl.diagnostics()
    assert d["t"] == pytest.approx(seconds) and np.all(np.isfinite(d["theta_hat"]))
    assert len(d["theta_hat"]) == ctrl.n_params == 4
    # Without the torques the same world does not follow the ellipse: the bound is not vacuous.
    idle, world0, _ = make_controller(model, q0)
    e0 = run_loop(idle, world0, 4.0, control=False)
    assert e0[e0[:, 0] >= 3.0, 1].max() > 0.3 * radius


def step_both(a, b, n=50):
    """Steps two controllers with the same readings; returns the largest command difference."""
    cam = iivs.Camera.from_rotation_and_discrepancy(0.5, 0.5)
    task = a.task
    worst = 0.0
    for k in range(n):
        t = 1e-3 * k
        q = np.array([0.19 + 0.3 * t, 1.67 - 0.2 * t])
        qd = np.array([0.3, -0.2])
        y_c = cam.project(task.position(q))
        m = iivs.Measurement(t, q, qd, y_c=y_c, image_velocity=cam.project_velocity(
            task.evaluate(q, qd)["yd"]))
        if k == 0:
            a.reset(m)
            b.reset(m)
        ua, ub = a.update(m), b.update(m)
        assert np.all(np.isfinite(ua))
        worst = max(worst, float(np.max(np.abs(ua - ub))))
    return worst


def test_from_scenario_is_the_constructor_with_the_scenarios_numbers():
    """The Section V scenario's controller is the constructor's defaults (Section V, with the
    perfect image-velocity sensor of the continuous scenario); an override reaches it."""
    model = iivs.Model.from_urdf(urdf("two_link_planar"))
    task = iivs.PlanarTask(model, "ee", ["joint1", "joint2"])
    ctrl = iivs.CascadeController.from_scenario()
    assert ctrl.command_kind == "torque" and ctrl.n_params == 4 and ctrl.period is None
    assert step_both(ctrl, iivs.CascadeController(task, image_velocity="sensor")) == 0.0
    tuned = iivs.CascadeController.from_scenario(overrides={"robust.k_d": [3.0, 3.0]})
    assert step_both(tuned, iivs.CascadeController(task, image_velocity="sensor", k_d=[3, 3])) == 0.0
    assert step_both(tuned, iivs.CascadeController(task, image_velocity="sensor")) > 1e-6
    state = ctrl.state
    # The state is the declared vector: n_states numbers, one name each.
    assert ctrl.n_states == 16 and state.shape == (16,)
    assert len(ctrl.state_names) == 16 and ctrl.state_names[6] == "theta_hat_1"
    ctrl.state = state + 1.0  # the setter takes the declared number of states
    np.testing.assert_array_equal(ctrl.state, state + 1.0)
    with pytest.raises(ValueError, match="state has length 3, expected 16"):
        ctrl.state = [1.0, 2.0, 3.0]


def test_signals_are_read_by_name():
    """The controller's named signals: listed once with units, values after each update, the
    measured image error e_c = y_c - y*_c among them and theta-hat equal to its states."""
    ctrl = iivs.CascadeController.from_scenario(overrides={"servo.image_velocity": "model"})
    names = [n for n, _, _ in ctrl.signal_info]
    assert len(set(names)) == len(names)
    assert dict((n, u) for n, u, _ in ctrl.signal_info)["rho"] == "N"
    m0 = iivs.Measurement(0.0, [0.19, 1.67], [0.0, 0.0], y_c=[0.01, 0.02], stamp=0.0)
    ctrl.reset(m0)
    ctrl.update(iivs.Measurement(1e-3, [0.19, 1.67], [0.1, 0.0], y_c=[0.012, 0.018], stamp=1e-3))
    sig = ctrl.signals()
    assert list(sig) == names
    for axis in "xy":
        assert sig[f"e_c_{axis}"] == pytest.approx(sig[f"y_c_{axis}"] - sig[f"ystar_c_{axis}"], abs=1e-15)
    state = dict(zip(ctrl.state_names, ctrl.state))
    for i in range(1, ctrl.n_params + 1):
        assert sig[f"theta_hat_{i}"] == state[f"theta_hat_{i}"]
    assert sig["y_c_x"] == 0.012 and sig["rho"] > 0


def test_kinematic_controller_commands_joint_velocities():
    model = iivs.Model.from_urdf(urdf("two_link_planar"))
    task = iivs.PlanarTask(model, "ee", ["joint1", "joint2"])
    ctrl = iivs.KinematicController(task, velocity_limit=[0.5, 0.5])
    assert ctrl.command_kind == "joint_velocity"
    q = np.array([0.4, 1.4])
    y_c = iivs.Camera.from_rotation_and_discrepancy(0.5, 0.5).project(task.position(q))
    ctrl.reset(iivs.Measurement(0.0, q, [0, 0], y_c=y_c))
    v = ctrl.update(iivs.Measurement(1e-3, q, [0, 0]))
    assert v.shape == (2,) and np.all(np.abs(v) <= 0.5)
    with pytest.raises(ValueError, match="cascade"):
        iivs.KinematicController.from_scenario()


def loop_torques_follow_the_inner_law(loop, inner, bandwidth, n=40):
    """Steps a VelocityLoopController and a KinematicController built alike with the same
    readings; asserts tau = K_v (qdot_cmd - qdot) + G-hat(q) with K_v = bandwidth diag(M-hat(q0))
    from the task's own M and G, and returns how many torques were checked."""
    cam = iivs.Camera.from_rotation_and_discrepancy(0.5, 0.5)
    task = loop.task
    q0 = np.array([0.19, 1.67])
    kv = bandwidth * np.diag(np.diag(task.evaluate(q0, [0.0, 0.0])["M"]))
    for k in range(n):
        t = PERIOD * k
        q = q0 + np.array([0.3, -0.2]) * t
        qd = np.array([0.3, -0.2])
        m = iivs.Measurement(t, q, qd, y_c=cam.project(task.position(q)) if k % 33 == 0 else None)
        if k == 0:
            loop.reset(m)
            inner.reset(m)
            continue
        tau, v = loop.update(m), inner.update(m)
        g = task.evaluate(q, qd)["G"]
        np.testing.assert_allclose(tau, kv @ (v - qd) + g, rtol=1e-12, atol=1e-12)
        assert loop.diagnostics()["command"] == pytest.approx(tau, abs=0.0)
    return n - 1


def test_velocity_loop_controller_is_the_kinematic_law_through_a_pd_loop():
    model = iivs.Model.from_urdf(urdf("two_link_planar"))
    task = iivs.PlanarTask(model, "ee", ["joint1", "joint2"])
    loop = iivs.VelocityLoopController(task, velocity_bandwidth=20.0, lambda_f=15.0)
    assert loop.command_kind == "torque" and loop.velocity_bandwidth == 20.0 and loop.n_params == 4
    inner = iivs.KinematicController(task, lambda_f=15.0)
    assert loop_torques_follow_the_inner_law(loop, inner, 20.0) == 39
    with pytest.raises(ValueError, match="velocity_bandwidth"):
        iivs.VelocityLoopController(task, velocity_bandwidth=0.0)
    with pytest.raises(iivs.ControllerError, match="not been reset"):
        iivs.VelocityLoopController(task).update(iivs.Measurement(0.0, [0.4, 1.4], [0, 0]))


def test_velocity_loop_from_scenario_is_the_simulators_kinematic_pd():
    """kinematic_pd from the Section V scenario: the scenario's bandwidth, and the torques of
    the same scenario's kinematic law (form "kinematic") through the loop."""
    loop = iivs.VelocityLoopController.from_scenario(
        overrides={"servo.form": "kinematic_pd", "servo.velocity_bandwidth": 30.0})
    inner = iivs.KinematicController.from_scenario(overrides={"servo.form": "kinematic"})
    assert loop.velocity_bandwidth == 30.0
    assert loop_torques_follow_the_inner_law(loop, inner, 30.0) == 39
    with pytest.raises(ValueError, match="VelocityLoopController.from_scenario"):
        iivs.KinematicController.from_scenario(overrides={"servo.form": "kinematic_pd"})
    with pytest.raises(ValueError, match="KinematicController.from_scenario"):
        iivs.VelocityLoopController.from_scenario(overrides={"servo.form": "kinematic"})
    with pytest.raises(ValueError, match="CascadeController.from_scenario"):
        iivs.VelocityLoopController.from_scenario()


def test_a_constant_jacobian_maps_the_same_v_through_the_reset_configuration():
    """IBVS's constant image Jacobian: J(q0) qdot_ibvs = J(q) qdot_kinematic for the same law
    stepped with the same readings (the image drives both laws' states, not the Jacobian)."""
    model = iivs.Model.from_urdf(urdf("two_link_planar"))
    task = iivs.PlanarTask(model, "ee", ["joint1", "joint2"])
    ibvs = iivs.KinematicController(task, constant_jacobian=True)
    kin = iivs.KinematicController(task)
    cam = iivs.Camera.from_rotation_and_discrepancy(0.5, 0.5)
    q0 = np.array([0.4, 1.4])
    j0 = task.evaluate(q0, [0.0, 0.0])["J"]
    moved = 0.0
    for k in range(30):
        q = q0 + np.array([0.02, -0.03]) * k
        m = iivs.Measurement(PERIOD * k, q, [0.0, 0.0], y_c=cam.project(task.position(q)))
        if k == 0:
            ibvs.reset(m)
            kin.reset(m)
            continue
        a, b = ibvs.update(m), kin.update(m)
        j = task.evaluate(q, [0.0, 0.0])["J"]
        np.testing.assert_allclose(j0 @ a, j @ b, rtol=1e-9, atol=1e-12)
        moved = max(moved, float(np.max(np.abs(a - b))))
    assert moved > 1e-6  # the two maps differ away from q0
    loop = iivs.VelocityLoopController.from_scenario(overrides={"servo.form": "ibvs"})
    assert loop.command_kind == "torque"


def test_controller_errors_are_exceptions():
    model = iivs.Model.from_urdf(urdf("two_link_planar"))
    task = iivs.PlanarTask(model, "ee", ["joint1", "joint2"])
    ctrl = iivs.CascadeController(task)
    q = [0.4, 1.4]
    with pytest.raises(iivs.ControllerError, match="not been reset"):
        ctrl.update(iivs.Measurement(0.0, q, [0, 0]))
    with pytest.raises(iivs.ControllerError, match="camera frame"):
        ctrl.reset(iivs.Measurement(0.0, q, [0, 0]))
    ctrl.reset(iivs.Measurement(1.0, q, [0, 0], y_c=[0.0, 0.0]))
    with pytest.raises(iivs.ControllerError, match="earlier than the previous"):
        ctrl.update(iivs.Measurement(0.5, q, [0, 0]))
    with pytest.raises(iivs.ControllerError, match="period"):
        iivs.CascadeController(task, smoothing="implicit")
    with pytest.raises(ValueError, match="smoothing"):
        iivs.CascadeController(task, smoothing="fuzzy")
    with pytest.raises(ValueError, match="reference"):
        iivs.CascadeController(task, {"kind": "spiral"})
    with pytest.raises(ValueError, match="q has length 3"):
        iivs.Measurement(0.0, [1, 2, 3], [0, 0])


def test_implicit_alpha_is_the_fraction_of_the_dead_beat_step():
    """robust.implicit_alpha as a keyword: inside the ball (rho of (70) with a huge M-bar) the
    implicit law is F = -alpha H-hat s / T, with H-hat the task's own H at the reading."""
    model = iivs.Model.from_urdf(urdf("two_link_planar"))
    task = iivs.PlanarTask(model, "ee", ["joint1", "joint2"])
    cam = iivs.Camera.from_rotation_and_discrepancy(0.5, 0.5)
    forces = {}
    for alpha in (1.0, 0.4):
        ctrl = iivs.CascadeController(task, period=PERIOD, smoothing="implicit",
                                      implicit_alpha=alpha, m_bar=1e6, image_velocity="sensor")
        checked = 0
        for k in range(20):
            t = PERIOD * k
            q = np.array([0.19 + 0.3 * t, 1.67 - 0.2 * t])
            qd = np.array([0.3, -0.2])
            st = task.evaluate(q, qd)
            m = iivs.Measurement(t, q, qd, y_c=cam.project(task.position(q)),
                                 image_velocity=cam.project_velocity(st["yd"]))
            if k == 0:
                ctrl.reset(m)
            ctrl.update(m)
            d = ctrl.diagnostics()
            assert np.linalg.norm(st["H"] @ d["s"]) / PERIOD < d["rho"]  # inside the ball
            np.testing.assert_allclose(d["force"], -alpha * st["H"] @ d["s"] / PERIOD,
                                       rtol=1e-9, atol=1e-12)
            checked += 1
        forces[alpha] = d["force"]
        assert checked == 20
    assert np.linalg.norm(forces[1.0] - forces[0.4]) > 0.1 * np.linalg.norm(forces[1.0])
    for bad in (0.0, -0.5, 1.5, float("nan")):
        with pytest.raises((ValueError, iivs.ControllerError), match="implicit_alpha"):
            iivs.CascadeController(task, period=PERIOD, smoothing="implicit", implicit_alpha=bad)


def test_the_adaptive_inner_law_tracks_and_its_estimates_are_states():
    """inner="adaptive" (Slotine-Li, issue 34) in the same Python loop: with the plant 20 %
    heavier than the model it tracks, and its estimates (states of the controller, after the
    cascade's) move; the scenario's robust.law = "adaptive" builds the same controller.
    K_D = 100: with no switching term the damping carries the transient (K_D = 5 leaves
    0.32 radius, K_D = 50 0.087, 100 0.073, measured on this loop)."""
    model = iivs.Model.from_urdf(urdf("two_link_planar"))
    q0, seconds = [0.4, 1.4], 12.0
    _, world, radius = make_controller(model, q0)
    task = iivs.PlanarTask(model, "ee", ["joint1", "joint2"])
    plain = iivs.CascadeController(task, period=PERIOD)
    centre = world.image()
    reference = {"kind": "ellipse", "centre": centre.tolist(), "radii": [radius, 0.75 * radius],
                 "omega": 0.5, "phase": 0.0}
    ctrl = iivs.CascadeController(
        task, reference, period=PERIOD, gamma=np.eye(2) * 0.25 * radius**2,
        theta_hat0=[-1.0, 0.0, 0.0, -1.0], k_d=[100.0, 100.0], inner="adaptive",
        adaptive={"gamma": 1.0})
    # The horizontal two-link arm has four base parameters; they are the only added states.
    extra = ctrl.n_states - plain.n_states
    assert extra == 4 and len(ctrl.state) == ctrl.n_states == len(ctrl.state_names)
    assert ctrl.state_names[: plain.n_states] == plain.state_names
    x0 = np.array(ctrl.state)[plain.n_states:]
    e = run_loop(ctrl, world, seconds)
    last = e[e[:, 0] >= 0.75 * seconds, 1]
    assert last.max() < 0.1 * radius, (last.max(), radius)
    moved = np.array(ctrl.state)[plain.n_states:] - x0
    assert np.all(np.isfinite(moved)) and np.linalg.norm(moved) > 1e-6
    # The scenario's key builds the same law, and it is not the sliding-mode one.
    scen = iivs.CascadeController.from_scenario(
        overrides={"robust.law": "adaptive", "robust.adaptive.gamma": 2.0})
    same = iivs.CascadeController(scen.task, image_velocity="sensor", inner="adaptive",
                                  adaptive={"gamma": 2.0})
    assert step_both(scen, same) == 0.0
    assert step_both(scen, iivs.CascadeController(scen.task, image_velocity="sensor")) > 1e-6
    with pytest.raises(ValueError, match="inner"):
        iivs.CascadeController(task, inner="learned")
    with pytest.raises((ValueError, iivs.ScenarioError), match="gamma"):
        iivs.CascadeController(task, inner="adaptive", adaptive={"gamma": -1.0})


def test_frame_options_hold_the_arm_without_frames_and_resume():
    """set_frame_options on the two-joint controllers (CascadeController, KinematicController,
    VelocityLoopController):
    with no frame captured within max_frame_age the watchdog holds (diagnostics' watchdog; the
    kinematic law's hold is zero joint velocity), a frame resumes; a gate that is not positive
    is refused; frame_options() reads them back."""
    model = iivs.Model.from_urdf(urdf("two_link_planar"))
    task = iivs.PlanarTask(model, "ee", ["joint1", "joint2"])
    q, qd = [0.19, 1.67], [0.0, 0.0]
    controllers = [iivs.CascadeController(task, period=1e-3), iivs.KinematicController(task),
                   iivs.VelocityLoopController.from_scenario(overrides={"servo.form": "kinematic_pd"})]
    for ctrl in controllers:
        assert ctrl.frame_options()["max_frame_age"] == math.inf
        with pytest.raises(iivs.ControllerError):
            ctrl.set_frame_options(gate=0.0)
        ctrl.set_frame_options(latency_compensation=True, max_frame_age=0.01)
        assert ctrl.frame_options() == {"latency_compensation": True, "gate": math.inf,
                                        "max_frame_age": 0.01, "hold_bandwidth": 10.0}
        y_c = [0.01, 0.02]
        ctrl.reset(iivs.Measurement(0.0, q, qd, y_c=y_c))
        held_at = None
        for n in range(1, 30):
            command = ctrl.update(iivs.Measurement(n * 1e-3, q, qd))
            if ctrl.diagnostics()["watchdog"]:
                held_at = n * 1e-3
                break
        assert held_at is not None and 0.01 < held_at <= 0.012, held_at
        if isinstance(ctrl, iivs.KinematicController):
            assert np.all(command == 0.0)
        ctrl.update(iivs.Measurement(held_at + 1e-3, q, qd, y_c=y_c))
        assert not ctrl.diagnostics()["watchdog"]
