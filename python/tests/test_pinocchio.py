"""Agreement with Pinocchio's own Python API (the `pin` package), when it is installed:
every dynamics call on UR5 and Panda to 1e-9, joints mapped by name. Pinocchio stores a
continuous joint as (cos, sin); iivs as one angle (the mapping handles both)."""

import math

import numpy as np
import pytest

import iivs
from conftest import sample_states, urdf

pin = pytest.importorskip("pinocchio")

CASES = [("ur5", "tool0"), ("panda", "panda_hand")]
TOL = 1e-9


class Mapping:
    """iivs coordinates (model.joint_names order, one per joint) <-> Pinocchio's q and v."""

    def __init__(self, model, pmodel):
        self.joints = []
        for i, name in enumerate(model.joint_names):
            jid = pmodel.getJointId(name)
            assert jid < pmodel.njoints, f"Pinocchio has no joint {name}"
            j = pmodel.joints[jid]
            self.joints.append((i, j.idx_q, j.idx_v, j.nq))
        assert pmodel.nv == model.nv
        self.nq, self.nv = pmodel.nq, pmodel.nv

    def q(self, q):
        out = np.zeros(self.nq)
        for i, iq, _, nq in self.joints:
            if nq == 2:
                out[iq], out[iq + 1] = math.cos(q[i]), math.sin(q[i])
            else:
                out[iq] = q[i]
        return out

    def v(self, v):
        """A velocity-like vector (v, a, tau) in Pinocchio's order."""
        out = np.zeros(self.nv)
        for i, _, iv, _ in self.joints:
            out[iv] = v[i]
        return out

    def back(self, x):
        """A Pinocchio velocity-like vector in iivs order."""
        return np.array([x[iv] for _, _, iv, _ in self.joints])

    def back_matrix(self, m):
        idx = [iv for _, _, iv, _ in self.joints]
        return np.asarray(m)[np.ix_(idx, idx)]

    def back_columns(self, m):
        idx = [iv for _, _, iv, _ in self.joints]
        return np.asarray(m)[:, idx]


@pytest.mark.parametrize("robot,link", CASES)
def test_agrees_with_pinocchio(robot, link):
    model = iivs.Model.from_urdf(urdf(robot))
    data = model.create_data()
    pmodel = pin.buildModelFromUrdf(urdf(robot))
    pmodel.gravity.linear = np.array([0.0, 0.0, -9.81])
    pdata = pmodel.createData()
    mp = Mapping(model, pmodel)
    fid = pmodel.getFrameId(link, pin.BODY)
    rfs = {"local_world_aligned": pin.LOCAL_WORLD_ALIGNED, "local": pin.LOCAL, "world": pin.WORLD}
    worst = {}

    def check(what, ours, theirs):
        ours, theirs = np.asarray(ours), np.asarray(theirs)
        scale = max(1.0, float(np.max(np.abs(theirs))))
        err = float(np.max(np.abs(ours - theirs))) / scale
        worst[what] = max(worst.get(what, 0.0), err)
        assert err <= TOL, f"{robot} {what}: relative error {err:.3e}"

    rng = np.random.default_rng(2024)
    qs, vs, as_ = sample_states(model, rng, 20)
    taus = rng.uniform(-5.0, 5.0, size=qs.shape)
    for q, v, a, tau in zip(qs, vs, as_, taus):
        pq, pv, pa, ptau = mp.q(q), mp.v(v), mp.v(a), mp.v(tau)
        check("rnea", iivs.rnea(model, data, q, v, a), mp.back(pin.rnea(pmodel, pdata, pq, pv, pa)))
        pM = pin.crba(pmodel, pdata, pq).copy()
        pM = np.triu(pM) + np.triu(pM, 1).T  # Pinocchio fills the upper triangle
        check("crba", iivs.crba(model, data, q), mp.back_matrix(pM))
        check("coriolis_matrix", iivs.coriolis_matrix(model, data, q, v),
              mp.back_matrix(pin.computeCoriolisMatrix(pmodel, pdata, pq, pv)))
        check("generalized_gravity", iivs.generalized_gravity(model, data, q),
              mp.back(pin.computeGeneralizedGravity(pmodel, pdata, pq)))
        check("nonlinear_effects", iivs.nonlinear_effects(model, data, q, v),
              mp.back(pin.nonLinearEffects(pmodel, pdata, pq, pv)))
        check("aba", iivs.aba(model, data, q, v, tau), mp.back(pin.aba(pmodel, pdata, pq, pv, ptau)))
        pin.forwardKinematics(pmodel, pdata, pq)
        pin.updateFramePlacements(pmodel, pdata)
        iivs.forward_kinematics(model, data, q)
        check("frame_placement", iivs.frame_placement(model, data, link),
              pdata.oMf[fid].homogeneous)
        pin.computeJointJacobiansTimeVariation(pmodel, pdata, pq, pv)
        pin.updateFramePlacements(pmodel, pdata)
        for name, rf in rfs.items():
            check(f"frame_jacobian {name}", iivs.frame_jacobian(model, data, q, link, name),
                  mp.back_columns(pin.computeFrameJacobian(pmodel, pdata, pq, fid, rf)))
            check(f"frame_jacobian_time_variation {name}",
                  iivs.frame_jacobian_time_variation(model, data, q, v, link, name),
                  mp.back_columns(pin.getFrameJacobianTimeVariation(pmodel, pdata, fid, rf)))
    # Batches run the same code as single calls; check one against Pinocchio too.
    tb = iivs.rnea_batch(model, qs, vs, as_)
    for k in range(len(qs)):
        check("rnea_batch", tb[k],
              mp.back(pin.rnea(pmodel, pdata, mp.q(qs[k]), mp.v(vs[k]), mp.v(as_[k]))))
    print(f"\n{robot}: worst relative deviation from Pinocchio {pin.__version__}: "
          + ", ".join(f"{k} {e:.1e}" for k, e in sorted(worst.items())))
