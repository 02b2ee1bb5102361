"""Calls that accepted what they cannot mean (issue 31, item 10): scale factors of 0, below 0,
NaN or 1e308; a PlanarTask's active joints given leaf first (q read swapped); and a one-line
TOML text taken for a file name (FileNotFoundError instead of the TOML error); a joint locked at
0 outside its limits because it was not listed (issue 33)."""

import math

import pytest

import iivs
from conftest import urdf


@pytest.mark.parametrize("k", [0.0, -1.0, math.nan, math.inf, 1e308])
def test_bad_scale_factors_are_value_errors(k):
    m = iivs.Model.from_urdf(urdf("two_link_planar"))
    with pytest.raises(ValueError, match="scale"):
        m.with_scaled_links(k)
    with pytest.raises(ValueError, match="link 'link2'"):
        m.with_scaled_links({"link2": k})


def test_a_good_scale_factor_scales_the_mass_matrix():
    m = iivs.Model.from_urdf(urdf("two_link_planar"))
    q = [0.3, 1.1]
    a = iivs.crba(m, m.create_data(), q)
    h = m.with_scaled_links(1.2)
    b = iivs.crba(h, h.create_data(), q)
    assert abs(b - 1.2 * a).max() < 1e-12


def test_active_joints_given_leaf_first_are_refused():
    m = iivs.Model.from_urdf(urdf("two_link_planar"))
    with pytest.raises(iivs.TaskError, match=r"root first .*\['joint1', 'joint2'\]"):
        iivs.PlanarTask(m, "ee", ["joint2", "joint1"])
    assert iivs.PlanarTask(m, "ee", ["joint1", "joint2"]).active_joints == ["joint1", "joint2"]


def test_one_line_toml_text_is_parsed_not_taken_for_a_file():
    with pytest.raises(iivs.ScenarioError):
        iivs.simulate("not = [ toml")
    with pytest.raises(FileNotFoundError):
        iivs.simulate("no_such_scenario.toml")


def test_a_joint_locked_at_0_outside_its_limits_is_refused_listed_or_not():
    """Panda's joint4 has limits [-3.0718, -0.0698]: not listed, it would be locked at 0, the arm
    folded through itself (issue 33: the task refuses it, as scenarios and the CLI do)."""
    m = iivs.Model.from_urdf(urdf("panda"))
    with pytest.raises(iivs.TaskError, match=r"panda_joint4.*locked at 0 \(not listed.*\[-3.0718, -0.0698\]"):
        iivs.PlanarTask(m, "panda_link7", ["panda_joint2", "panda_joint6"])
    with pytest.raises(iivs.TaskError, match=r"panda_joint4.*locked at 0.5, outside"):
        iivs.PlanarTask(m, "panda_link7", ["panda_joint2", "panda_joint6"],
                        locked={"panda_joint4": 0.5})
    t = iivs.PlanarTask(m, "panda_link7", ["panda_joint2", "panda_joint6"],
                        locked={"panda_joint4": -1.5})
    assert t.active_joints == ["panda_joint2", "panda_joint6"]
