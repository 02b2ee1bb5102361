"""The marker point of a planar task (issue 33, `PlanarTask(..., marker=)`, the scenario key
robot.marker): y, J, Jdot and the task model (25) are those of a point fixed in the end link's
frame. Checked on the two-link arm against its closed form: the ee frame turns with
q1 + q2 about world z, so the marker m adds R(q1 + q2) m to y and R(q1 + q2 + pi/2) m to both
columns of J; H = J^-T M J^-1 with the joint-space M, which does not depend on the point."""

import math

import numpy as np
import pytest

import iivs
from conftest import urdf


def rot(a):
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


def test_a_marker_is_a_point_fixed_in_the_end_link():
    m = iivs.Model.from_urdf(urdf("two_link_planar"))
    plain = iivs.PlanarTask(m, "ee", ["joint1", "joint2"])
    mk = np.array([0.05, 0.02])
    marked = iivs.PlanarTask(m, "ee", ["joint1", "joint2"], marker=[mk[0], mk[1], 0.0])
    assert list(marked.marker) == [mk[0], mk[1], 0.0]
    assert list(plain.marker) == [0.0, 0.0, 0.0]
    q, qd = np.array([0.3, 1.1]), np.array([0.7, -0.4])
    a, b = plain.evaluate(q, qd), marked.evaluate(q, qd)
    phi = q.sum()
    assert np.allclose(b["y"], a["y"] + rot(phi) @ mk, atol=1e-12)
    extra = rot(phi + math.pi / 2) @ mk
    assert np.allclose(b["J"], a["J"] + np.column_stack([extra, extra]), atol=1e-12)
    # d/dt of R(phi + pi/2) m is -R(phi) m phi_dot, in both columns.
    extra_dot = -(rot(phi) @ mk) * qd.sum()
    assert np.allclose(b["Jdot"], a["Jdot"] + np.column_stack([extra_dot, extra_dot]), atol=1e-12)
    inv = np.linalg.inv(b["J"])
    assert np.allclose(b["M"], a["M"], atol=1e-14)
    assert np.allclose(b["H"], inv.T @ a["M"] @ inv, rtol=1e-9, atol=1e-12)
    assert np.allclose(b["W"], inv.T @ a["G"], rtol=1e-9, atol=1e-12)
    assert np.allclose(marked.position(q), b["y"], atol=1e-12)


def test_a_marker_off_the_axis_makes_the_double_pendulum_a_task():
    m = iivs.Model.from_urdf(urdf("double_pendulum"))
    with pytest.raises(iivs.TaskError, match="joint 'joint2' never moves the end link"):
        iivs.PlanarTask(m, "link2", ["joint1", "joint2"])
    t = iivs.PlanarTask(m, "link2", ["joint1", "joint2"], marker=[-0.0050107, 0.0, 0.10088])
    st = t.evaluate([0.4, 0.6], [0.0, 0.0])
    assert abs(np.linalg.norm(st["J"][:, 1]) - 0.10088) < 1e-9
    with pytest.raises(iivs.TaskError, match="marker"):
        iivs.PlanarTask(m, "link2", ["joint1", "joint2"], marker=[math.nan, 0.0, 0.0])
