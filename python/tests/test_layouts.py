"""Every array argument of the Python API is read in its logical order whatever its memory
layout (issue 31, item 1): C order, Fortran order (what `np.asfortranarray`, `X.T` and pandas'
`to_numpy()` give), strided views, negative strides, byte-swapped and unaligned buffers. Each
call is made with every array argument in one layout and must return exactly what it returns
with the same values in C order (the same numbers read give the same bits out)."""

import math

import numpy as np
import pytest

import iivs
from conftest import urdf


def fortran(x):
    return np.asfortranarray(x)


def transposed(x):
    """The transpose of a C-ordered copy of x^T: the values of x, Fortran-ordered memory."""
    return np.ascontiguousarray(x.T).T


def strided(x):
    every_other = tuple(slice(None, None, 2) for _ in x.shape)
    big = np.full(tuple(2 * s for s in x.shape), 1e300)
    big[every_other] = x
    return big[every_other]


def negative(x):
    backwards = tuple(slice(None, None, -1) for _ in x.shape)
    return x[backwards].copy()[backwards]


def swapped(x):
    return x.astype(x.dtype.newbyteorder())


def unaligned(x):
    raw = np.zeros(x.size * 8 + 1, dtype=np.uint8)
    y = np.frombuffer(raw.data, dtype=np.float64, count=x.size, offset=1).reshape(x.shape)
    y[...] = x
    return y


LAYOUTS = [fortran, transposed, strided, negative, swapped, unaligned]


def test_the_layouts_hold_the_values_in_other_memory():
    """The layouts are what they claim: the same values, in memory that a reader of the raw
    buffer in C order would get wrong."""
    x = np.arange(6.0).reshape(2, 3)
    assert not fortran(x).flags.c_contiguous and fortran(x).flags.f_contiguous
    assert not transposed(x).flags.c_contiguous
    assert strided(x).strides == (96, 16) and not strided(x).flags.contiguous
    assert all(s < 0 for s in negative(x).strides)
    assert not swapped(x).dtype.isnative
    assert not unaligned(x).flags.aligned
    for layout in LAYOUTS:
        np.testing.assert_array_equal(layout(x), x)


def two_link():
    return iivs.Model.from_urdf(urdf("two_link_planar"))


def task():
    return iivs.PlanarTask(two_link(), "ee", ["joint1", "joint2"])


def ur5_calls():
    """(name, call, C-ordered arrays): every array argument of the dynamics functions."""
    m = iivs.Model.from_urdf(urdf("ur5"))
    d = m.create_data()
    rng = np.random.default_rng(31)
    q, v, a = (rng.uniform(-2, 2, 6) for _ in range(3))
    Q, V, A = (rng.uniform(-2, 2, (5, 6)) for _ in range(3))

    def fk(q, v):
        iivs.forward_kinematics(m, d, q, v)
        return np.array(d.oMf)

    return [
        ("rnea", lambda q, v, a: iivs.rnea(m, d, q, v, a), [q, v, a]),
        ("crba", lambda q: iivs.crba(m, d, q), [q]),
        ("coriolis_matrix", lambda q, v: iivs.coriolis_matrix(m, d, q, v), [q, v]),
        ("generalized_gravity", lambda q: iivs.generalized_gravity(m, d, q), [q]),
        ("nonlinear_effects", lambda q, v: iivs.nonlinear_effects(m, d, q, v), [q, v]),
        ("aba", lambda q, v, t: iivs.aba(m, d, q, v, t), [q, v, a]),
        ("forward_kinematics", fk, [q, v]),
        ("frame_placement", lambda q: iivs.frame_placement(m, d, "tool0", q), [q]),
        ("frame_jacobian", lambda q: iivs.frame_jacobian(m, d, q, "tool0"), [q]),
        ("frame_jacobian_time_variation",
         lambda q, v: iivs.frame_jacobian_time_variation(m, d, q, v, "tool0"), [q, v]),
        ("rnea_batch", lambda q, v, a: iivs.rnea_batch(m, q, v, a), [Q, V, A]),
        ("crba_batch", lambda q: iivs.crba_batch(m, q), [Q]),
        ("coriolis_matrix_batch", lambda q, v: iivs.coriolis_matrix_batch(m, q, v), [Q, V]),
        ("generalized_gravity_batch", lambda q: iivs.generalized_gravity_batch(m, q), [Q]),
        ("nonlinear_effects_batch", lambda q, v: iivs.nonlinear_effects_batch(m, q, v), [Q, V]),
        ("aba_batch", lambda q, v, t: iivs.aba_batch(m, q, v, t), [Q, V, A]),
        ("frame_jacobian_batch", lambda q: iivs.frame_jacobian_batch(m, q, "tool0"), [Q]),
        ("with_gravity", lambda g: (lambda w: iivs.generalized_gravity(w, w.create_data(), q))(
            m.with_gravity(g)),
         [np.array([0.3, -1.0, -9.0])]),
    ]


def task_calls():
    """(name, call, C-ordered arrays): the planar task, the camera and the measurement."""
    t = task()
    q, qd = np.array([0.4, 1.4]), np.array([0.3, -0.2])
    kp = np.array([[0.5, 0.2], [-0.1, 0.7]])  # not symmetric: K^T differs

    def evaluate(q, qd):
        return np.concatenate([np.ravel(v) for v in t.evaluate(q, qd).values()
                               if isinstance(v, np.ndarray)])

    def camera(kp, yc0, y):
        c = iivs.Camera(kp, yc0)
        return np.concatenate([c.kp.ravel(), c.yc0, c.theta_star, c.project(y),
                               c.project_velocity(y), c.unproject(y)])

    def measurement(q, qd, y, w):
        m = iivs.Measurement(0.5, q, qd, y_c=y, stamp=0.4, image_velocity=w)
        return np.concatenate([m.q, m.qd, m.y_c])

    return [
        ("PlanarTask.full_configuration", t.full_configuration, [q]),
        ("PlanarTask.position", t.position, [q]),
        ("PlanarTask.evaluate", evaluate, [q, qd]),
        ("PlanarTask.forward_dynamics", t.forward_dynamics, [q, qd, np.array([1.0, -2.0])]),
        ("PlanarTask.force_to_torque", t.force_to_torque, [q, np.array([3.0, 1.0])]),
        ("PlanarTask.inverse_kinematics", t.inverse_kinematics,
         [t.position(q), np.array([0.5, 1.2])]),
        ("Camera", camera, [kp, np.array([0.1, -0.3]), np.array([0.2, 0.6])]),
        ("Measurement", measurement, [q, qd, np.array([0.1, 0.2]), np.array([0.0, 0.5])]),
    ]


def run_controller(make, q0, n=40):
    """Resets the controller made by `make` at q0 and returns its commands over n ticks."""
    ctrl = make()
    t = task()
    y = t.position(q0)
    ctrl.reset(iivs.Measurement(0.0, q0, np.zeros(2), y_c=y))
    out = [ctrl.update(iivs.Measurement(k * 1e-3, q0, np.zeros(2), y_c=y)) for k in range(1, n)]
    return np.concatenate([np.ravel(out), ctrl.state])


def controller_calls():
    """(name, call, C-ordered arrays): the controllers' array keywords, and `state`."""
    q0 = np.array([0.4, 1.4])
    gamma = np.array([[0.02, 0.005], [0.001, 0.03]])  # not symmetric
    theta = np.array([-1.0, 0.1, -0.2, -0.9])
    radius = 0.05 * np.linalg.norm(task().evaluate(q0, [0.0, 0.0])["J"][:, 0])
    ref = {"kind": "ellipse", "centre": task().position(q0).tolist(),
           "radii": [radius, 0.75 * radius], "omega": 0.5, "phase": 0.0}

    def cascade(gamma, theta, k_d, limit):
        return run_controller(lambda: iivs.CascadeController(
            task(), ref, period=1e-3, gamma=gamma, theta_hat0=theta, k_d=k_d,
            torque_limit=limit), q0)

    def kinematic(gamma, theta, limit):
        return run_controller(lambda: iivs.KinematicController(
            task(), ref, gamma=gamma, theta_hat0=theta, velocity_limit=limit), q0)

    def velocity_loop(gamma, theta, limit):
        return run_controller(lambda: iivs.VelocityLoopController(
            task(), ref, gamma=gamma, theta_hat0=theta, velocity_limit=limit), q0)

    def set_state(state):
        c = iivs.CascadeController(task(), ref, period=1e-3)
        c.reset(iivs.Measurement(0.0, q0, np.zeros(2), y_c=task().position(q0)))
        c.state = state
        return c.state

    limit = np.array([30.0, 2.0])
    return [
        ("CascadeController", cascade, [gamma, theta, np.array([5.0, 3.0]), limit]),
        ("CascadeController diagonal gamma", cascade,
         [np.array([0.02, 0.03]), theta, np.array([5.0, 3.0]), limit]),
        ("KinematicController", kinematic, [gamma, theta, np.array([0.5, 0.05])]),
        ("VelocityLoopController", velocity_loop, [gamma, theta, np.array([0.5, 0.05])]),
        ("state", set_state, [np.linspace(0.1, 1.6, 16)]),
    ]


CALLS = ur5_calls() + task_calls() + controller_calls()


@pytest.mark.parametrize("layout", LAYOUTS, ids=lambda f: f.__name__)
@pytest.mark.parametrize("name,call,arrays", CALLS, ids=[c[0] for c in CALLS])
def test_every_array_argument_is_read_in_its_logical_order(name, call, arrays, layout):
    expected = np.asarray(call(*[np.ascontiguousarray(x) for x in arrays]))
    got = np.asarray(call(*[layout(x) for x in arrays]))
    np.testing.assert_array_equal(got, expected, err_msg=f"{name}, {layout.__name__}")


def test_a_fortran_batch_is_not_its_transpose():
    """The reported case: Q.T of a C-ordered (6, N) array is (N, 6) in Fortran order; rnea_batch
    gives each row's torque, the row-by-row rnea (an independent path: one 1-D row each)."""
    m = iivs.Model.from_urdf(urdf("ur5"))
    d = m.create_data()
    rng = np.random.default_rng(7)
    Q = rng.uniform(-math.pi, math.pi, (6, 6)).T
    assert Q.flags.f_contiguous and not Q.flags.c_contiguous
    z = np.zeros((6, 6))
    rows = np.array([iivs.rnea(m, d, np.array(q), z[0], z[0]) for q in Q.tolist()])
    np.testing.assert_allclose(iivs.rnea_batch(m, Q, z, z), rows, rtol=0, atol=1e-12)
