"""The dynamics bindings agree with the Rust library reached another way: the `iivs dynamics`
command (JSON out of the same library), the Pinocchio values committed in tests/data, and the
identities that tie the calls together (rnea = M a + nle, aba inverts rnea, batch = single)."""

import json
import subprocess

import numpy as np
import pytest

import iivs
from conftest import ROOT, sample_states, urdf

ROBOTS = ["two_link_planar", "ur5", "panda", "double_pendulum", "zebra_zero", "mixed_joints"]
FRAMES = {"local_world_aligned": "", "local": "_local", "world": "_world"}


def reference_data(robot):
    with open(ROOT / "tests" / "data" / f"{robot}.json") as f:
        return json.load(f)


def cli_dynamics(iivs_bin, tmp_path, robot, model, q, v, a, link, rf):
    request = {"joints": model.joint_names, "q": q.tolist(), "v": v.tolist(), "a": a.tolist()}
    path = tmp_path / f"{robot}_{rf}.json"
    path.write_text(json.dumps(request))
    out = subprocess.run(
        [iivs_bin, "dynamics", urdf(robot), "--samples", str(path), "--link", link, "--frame", rf],
        check=True, capture_output=True, text=True,
    )
    report = json.loads(out.stdout)
    assert report["joints"] == model.joint_names
    assert report["link"] == link
    return report["samples"]


@pytest.mark.parametrize("robot", ROBOTS)
def test_against_the_cli(iivs_bin, tmp_path, robot):
    """tau, M, C, g, J, dJ/dt and the placement equal `iivs dynamics` on random states (the
    CLI prints shortest round-trip decimals, so equality is to the last bit up to 1e-12)."""
    model = iivs.Model.from_urdf(urdf(robot))
    data = model.create_data()
    link = reference_data(robot)["frame"]
    q, v, a = sample_states(model, np.random.default_rng(11), 6)
    for rf in FRAMES:
        rows = cli_dynamics(iivs_bin, tmp_path, robot, model, q, v, a, link, rf)
        assert len(rows) == len(q)
        for k, r in enumerate(rows):
            close = dict(rtol=1e-12, atol=1e-12, err_msg=f"{robot} sample {k} ({rf})")
            J = iivs.frame_jacobian(model, data, q[k], link, rf)
            np.testing.assert_allclose(J, r["J"], **close)
            dJ = iivs.frame_jacobian_time_variation(model, data, q[k], v[k], link, rf)
            np.testing.assert_allclose(dJ, r["Jdot"], **close)
            if rf != "local_world_aligned":
                continue
            np.testing.assert_allclose(iivs.rnea(model, data, q[k], v[k], a[k]), r["tau"], **close)
            np.testing.assert_allclose(iivs.crba(model, data, q[k]), r["M"], **close)
            np.testing.assert_allclose(iivs.coriolis_matrix(model, data, q[k], v[k]), r["C"], **close)
            np.testing.assert_allclose(iivs.generalized_gravity(model, data, q[k]), r["g"], **close)
            iivs.forward_kinematics(model, data, q[k])
            H = iivs.frame_placement(model, data, link)
            np.testing.assert_allclose(H[:3, 3], r["position"], **close)
            np.testing.assert_allclose(H[:3, :3], r["rotation"], **close)
            np.testing.assert_array_equal(H[3], [0.0, 0.0, 0.0, 1.0])


@pytest.mark.parametrize("robot", ROBOTS)
def test_identities_and_batches(robot):
    """nle = C v + g, rnea = M a + nle, aba inverts rnea, data holds the last results, and
    every batch call equals its single calls row by row."""
    model = iivs.Model.from_urdf(urdf(robot))
    data = model.create_data()
    q, v, a = sample_states(model, np.random.default_rng(5), 8)
    tau_b = iivs.rnea_batch(model, q, v, a)
    M_b = iivs.crba_batch(model, q)
    C_b = iivs.coriolis_matrix_batch(model, q, v)
    g_b = iivs.generalized_gravity_batch(model, q)
    nle_b = iivs.nonlinear_effects_batch(model, q, v)
    ddq_b = iivs.aba_batch(model, q, v, tau_b)
    J_b = iivs.frame_jacobian_batch(model, q, model.frame_names[-1], "world")
    assert tau_b.shape == (8, model.nv) and M_b.shape == (8, model.nv, model.nv)
    assert J_b.shape == (8, 6, model.nv)
    for k in range(len(q)):
        tau = iivs.rnea(model, data, q[k], v[k], a[k])
        np.testing.assert_array_equal(data.tau, tau)
        M = iivs.crba(model, data, q[k])
        np.testing.assert_array_equal(data.M, M)
        C = iivs.coriolis_matrix(model, data, q[k], v[k])
        g = iivs.generalized_gravity(model, data, q[k])
        nle = iivs.nonlinear_effects(model, data, q[k], v[k])
        ddq = iivs.aba(model, data, q[k], v[k], tau)
        np.testing.assert_array_equal(data.ddq, ddq)
        J = iivs.frame_jacobian(model, data, q[k], len(model.frame_names) - 1, "world")
        scale = max(1.0, np.abs(tau).max())
        np.testing.assert_allclose(M, M.T, atol=1e-12 * scale)
        np.testing.assert_allclose(nle, C @ v[k] + g, atol=1e-9 * scale)
        np.testing.assert_allclose(tau, M @ a[k] + nle, atol=1e-9 * scale)
        np.testing.assert_allclose(ddq, a[k], atol=1e-7)
        for batch, single in [(tau_b, tau), (M_b, M), (C_b, C), (g_b, g), (nle_b, nle),
                              (ddq_b, ddq), (J_b, J)]:
            np.testing.assert_array_equal(batch[k], single)


@pytest.mark.parametrize("robot", ROBOTS)
def test_against_committed_pinocchio_data(robot):
    """The Pinocchio values of tests/data (Pinocchio 4.1.0), joints mapped by name: every call
    to 1e-9 (relative to the quantity's size)."""
    ref = reference_data(robot)
    model = iivs.Model.from_urdf(urdf(robot))
    data = model.create_data()
    # ref's coordinates are in Pinocchio's joint order; ours are model.joint_names.
    perm = [ref["joints"].index(n) for n in model.joint_names]
    vec = lambda x: np.asarray(x)[perm]
    mat = lambda x: np.asarray(x)[np.ix_(perm, perm)]
    cols = lambda x: np.asarray(x)[:, perm]
    link = ref["frame"]
    worst = 0.0

    def check(ours, theirs, what):
        nonlocal worst
        err = float(np.max(np.abs(ours - theirs)))
        scale = max(1.0, float(np.max(np.abs(theirs))))
        worst = max(worst, err / scale)
        assert err <= 1e-9 * scale, f"{robot} {what}: {err:.3e}"

    for s in ref["samples"]:
        q, v, a = vec(s["q"]), vec(s["v"]), vec(s["a"])
        check(iivs.rnea(model, data, q, v, a), vec(s["tau"]), "rnea")
        check(iivs.crba(model, data, q), mat(s["M"]), "crba")
        check(iivs.coriolis_matrix(model, data, q, v), mat(s["C"]), "C")
        check(iivs.generalized_gravity(model, data, q), vec(s["g"]), "g")
        check(iivs.nonlinear_effects(model, data, q, v), vec(s["nle"]), "nle")
        check(iivs.aba(model, data, q, v, vec(s["tau_aba"])), vec(s["ddq"]), "aba")
        for rf, suffix in FRAMES.items():
            check(iivs.frame_jacobian(model, data, q, link, rf), cols(s["J" + suffix]), f"J {rf}")
            check(iivs.frame_jacobian_time_variation(model, data, q, v, link, rf),
                  cols(s["Jdot" + suffix]), f"dJ {rf}")
        H = iivs.frame_placement(model, data, link, q)
        check(H[:3, 3], np.asarray(s["position"]), "position")
        check(H[:3, :3], np.asarray(s["rotation"]), "rotation")
    print(f"{robot}: worst relative deviation from the committed Pinocchio data {worst:.2e}")
