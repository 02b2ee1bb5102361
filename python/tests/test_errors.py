"""Bad input raises a Python exception carrying the Rust message; nothing panics (a Rust panic
would surface as pyo3's PanicException, a BaseException that is not an Exception)."""

import numpy as np
import pytest

import iivs
from conftest import urdf


@pytest.fixture(scope="module")
def ur5():
    m = iivs.Model.from_urdf(urdf("ur5"))
    return m, m.create_data()


def test_model_loading_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="cannot read .*missing.urdf"):
        iivs.Model.from_urdf(tmp_path / "missing.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text('<robot name="r"><link name="a"/><joint name="j" type="revolute">'
                   '<parent link="a"/><child link="nowhere"/></joint></robot>')
    with pytest.raises(iivs.UrdfError, match="joint 'j': child link 'nowhere' does not exist"):
        iivs.Model.from_urdf(bad)
    with pytest.raises(iivs.UrdfError, match="malformed URDF"):
        iivs.Model.from_urdf_string("<robot")
    assert issubclass(iivs.UrdfError, ValueError)


def test_wrong_shapes(ur5):
    m, d = ur5
    q = np.zeros(6)
    with pytest.raises(ValueError, match="q has length 5, the model needs 6"):
        iivs.rnea(m, d, q[:5], q, q)
    with pytest.raises(ValueError, match="a has length 7, the model needs 6"):
        iivs.rnea(m, d, q, q, np.zeros(7))
    with pytest.raises(ValueError, match=r"q must be a 1-D array, got shape \(2, 6\)"):
        iivs.crba(m, d, np.zeros((2, 6)))
    with pytest.raises(ValueError, match="tau has length 2"):
        iivs.aba(m, d, q, q, [1.0, 2.0])
    with pytest.raises(ValueError, match="q must be real: got a complex array"):
        iivs.crba(m, d, np.zeros(6, dtype=complex))
    with pytest.raises(ValueError, match="must be an array of numbers"):
        iivs.generalized_gravity(m, d, ["a"] * 6)
    with pytest.raises(ValueError, match=r"q must be an \(N, 6\) array .* got shape \(6,\)"):
        iivs.rnea_batch(m, q, q, q)
    with pytest.raises(ValueError, match="v has 3 rows, the first input has 4"):
        iivs.coriolis_matrix_batch(m, np.zeros((4, 6)), np.zeros((3, 6)))
    with pytest.raises(ValueError, match="gravity has length 2, expected 3"):
        m.with_gravity([0.0, 1.0])


def test_unknown_names_and_indices(ur5):
    m, d = ur5
    q = np.zeros(6)
    with pytest.raises(ValueError, match="no frame named 'hand'"):
        iivs.frame_jacobian(m, d, q, "hand")
    with pytest.raises(ValueError, match="frame index 99 is out of range"):
        iivs.frame_placement(m, d, 99)
    with pytest.raises(ValueError, match="frame index -1 is out of range"):
        iivs.frame_jacobian(m, d, q, -1)
    with pytest.raises(ValueError, match="unknown reference frame 'body'"):
        iivs.frame_jacobian(m, d, q, "tool0", "body")
    with pytest.raises(ValueError, match="no joint named 'elbow' in the model"):
        m.joint_id("elbow")
    with pytest.raises(iivs.TaskError, match="no joint named 'elbow' in the model"):
        iivs.PlanarTask(m, "tool0", ["shoulder_lift_joint", "elbow"])
    with pytest.raises(iivs.TaskError, match="no link named 'hand'"):
        iivs.PlanarTask(m, "hand", ["shoulder_lift_joint", "elbow_joint"])
    with pytest.raises(iivs.TaskError, match="not planar-projectable"):
        iivs.PlanarTask(m, "tool0", ["shoulder_pan_joint", "elbow_joint"])
    with pytest.raises(ValueError, match="no link named 'nope'"):
        m.with_scaled_links({"nope": 2.0})


def test_data_of_another_model(ur5):
    m, _ = ur5
    other = iivs.Model.from_urdf(urdf("panda")).create_data()
    with pytest.raises(ValueError, match="data was created for another model"):
        iivs.rnea(m, other, np.zeros(6), np.zeros(6), np.zeros(6))


def test_task_and_camera_errors():
    task = iivs.PlanarTask(iivs.Model.from_urdf(urdf("two_link_planar")), "ee", ["joint1", "joint2"])
    with pytest.raises(iivs.TaskError, match="singular Jacobian"):
        task.evaluate([0.3, 0.0], [0.0, 0.0])  # the arm stretched out
    with pytest.raises(iivs.TaskError, match="inverse kinematics failed"):
        task.inverse_kinematics([10.0, 10.0])
    with pytest.raises(ValueError, match="q has length 3, expected 2"):
        task.position([0.0, 0.0, 0.0])
    with pytest.raises(iivs.TaskError, match="non-finite"):
        task.forward_dynamics([np.nan, 0.0], [0.0, 0.0], [0.0, 0.0])
    with pytest.raises(ValueError, match="singular"):
        iivs.Camera([[1.0, 2.0], [2.0, 4.0]])
    with pytest.raises(ValueError, match=r"kp must be a \(2, 2\) array"):
        iivs.Camera([1.0, 0.0, 0.0, 1.0])


def test_no_input_panics(ur5):
    """A battery of malformed arguments: every one raises an Exception, none a panic."""
    m, d = ur5
    z = np.zeros(6)
    bad = [np.zeros(0), np.zeros((0, 6)), np.zeros((6, 1)), np.full(6, np.nan), np.zeros(1000),
           [[]], "q", None, 3.0, np.zeros(6, dtype=np.complex128), np.zeros((2, 3, 6))]
    calls = [
        lambda x: iivs.rnea(m, d, x, z, z), lambda x: iivs.crba(m, d, x),
        lambda x: iivs.aba(m, d, z, z, x), lambda x: iivs.coriolis_matrix(m, d, z, x),
        lambda x: iivs.frame_jacobian_time_variation(m, d, z, x, "tool0"),
        lambda x: iivs.frame_jacobian(m, d, z, x), lambda x: iivs.frame_placement(m, d, x),
        lambda x: iivs.forward_kinematics(m, d, x), lambda x: iivs.rnea_batch(m, x, x, x),
        lambda x: iivs.crba_batch(m, x), lambda x: iivs.frame_jacobian_batch(m, x, "tool0"),
        lambda x: iivs.Measurement(0.0, x, x), lambda x: iivs.simulate(overrides={"robot.q0": x}),
    ]
    for call in calls:
        for x in bad:
            try:
                call(x)
            except Exception:
                pass
            except BaseException as e:  # a PanicException
                pytest.fail(f"{type(e).__name__}: {e}")
