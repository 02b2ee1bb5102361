//! Each URDF link's share of a redundant task's joint-space dynamics (issue 37). A plant whose
//! links are each the nominal one scaled by its own factor `k_b` (mass, first moment and
//! rotational inertia together) has `M = sum_b k_b M_b`, `C = sum_b k_b C_b`,
//! `G = sum_b k_b G_b`: rho of (32) for k joints bounds it through these shares
//! (`control::RedundantRho`), and the derived bounds for k joints sum their norms
//! ([`super::derive_redundant_bounds`]). The two-joint task's counterpart is
//! [`super::TaskState::body_matrices`].
//!
//! With `J_b` the world-frame Jacobian of link `b` (the world joint subspaces `o_s` of the
//! joints that carry it, the others' columns zero), `I_b` its world inertia at the world
//! origin and `B_b` its Coriolis factor ([`crate::spatial::BodyCoriolis`]):
//! `M_b = J_b^T I_b J_b`, `C_b = J_b^T (I_b dJ_b/dt + B_b J_b)`, `G_b = J_b^T I_b a_g`, each
//! linear in the link's ten inertial parameters.

use nalgebra::{DMatrix, DVector, Matrix6, Matrix6xX, Vector3, Vector6};

use crate::multibody::{Data, Model};
use crate::spatial::{BodyCoriolis, Motion, OriginInertia};

/// One URDF link of the reduced k-joint model at a state.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkTerm {
    pub link: String,
    /// The joint whose body the link is part of: the link moves with it and its ancestors.
    pub carrier: usize,
    /// The link's spatial inertia in world coordinates at the world origin.
    pub inertia: Matrix6<f64>,
    /// Its Coriolis factor `B_b` at the body's twist.
    pub coriolis: Matrix6<f64>,
}

/// The links of a redundant task's reduced model at the state of the last evaluation
/// ([`super::RedundantTask::evaluate`]), with what their shares of `M`, `C`, `G` need.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkTerms {
    pub links: Vec<LinkTerm>,
    /// World joint subspaces (6 x k) and their time derivatives.
    pub o_s: Matrix6xX<f64>,
    pub o_sdot: Matrix6xX<f64>,
    /// Gravity as a spatial base acceleration `(-g, 0)`.
    pub a_gravity: Vector6<f64>,
    /// `carries[c][i]`: joint `i` moves the body of joint `c` (`i == c` or an ancestor).
    carries: Vec<Vec<bool>>,
}

impl LinkTerms {
    /// The links of `model` (those with mass; see [`Model::body_parts`]), terms zero.
    pub(super) fn new(model: &Model) -> Self {
        let k = model.nv();
        let links = model
            .body_parts
            .iter()
            .enumerate()
            .flat_map(|(c, parts)| {
                parts.iter().map(move |p| LinkTerm {
                    link: p.link.clone(),
                    carrier: c,
                    inertia: Matrix6::zeros(),
                    coriolis: Matrix6::zeros(),
                })
            })
            .collect();
        let carries = (0..k)
            .map(|c| (0..k).map(|i| model.supports(i, c)).collect())
            .collect();
        Self {
            links,
            o_s: Matrix6xX::zeros(k),
            o_sdot: Matrix6xX::zeros(k),
            a_gravity: Vector6::zeros(),
            carries,
        }
    }

    /// The terms at the state `data` holds after `mass_coriolis_gravity` (world placements,
    /// twists, joint subspaces and their rates of one `(q, qd)`).
    pub(super) fn update(&mut self, model: &Model, data: &Data) {
        for i in 0..self.o_s.ncols() {
            self.o_s.set_column(i, &data.o_s[i].to_vector());
            self.o_sdot.set_column(i, &data.o_sdot[i].to_vector());
        }
        self.a_gravity = Motion::new(-model.gravity, Vector3::zeros()).to_vector();
        let mut b = 0;
        for (c, parts) in model.body_parts.iter().enumerate() {
            for part in parts {
                let inertia = OriginInertia::from_inertia_in(&part.inertia, &data.o_m_i[c]);
                let link = &mut self.links[b];
                link.coriolis = BodyCoriolis::new(&data.o_v[c], &inertia).matrix();
                link.inertia = inertia.matrix();
                b += 1;
            }
        }
    }

    /// The number of links.
    pub fn len(&self) -> usize {
        self.links.len()
    }

    /// Whether the model has no link with mass.
    pub fn is_empty(&self) -> bool {
        self.links.is_empty()
    }

    /// `J_b` and `dJ_b/dt` of link `b`: the columns of the joints that carry it.
    fn jacobians(&self, b: usize) -> (Matrix6xX<f64>, Matrix6xX<f64>) {
        let carries = &self.carries[self.links[b].carrier];
        let (mut jb, mut jbd) = (self.o_s.clone(), self.o_sdot.clone());
        for (i, &moves) in carries.iter().enumerate() {
            if !moves {
                jb.column_mut(i).fill(0.0);
                jbd.column_mut(i).fill(0.0);
            }
        }
        (jb, jbd)
    }

    /// Link `b`'s share `(M_b, C_b, G_b)` of `M`, `C(q, qd)` and `G` (see the module docs).
    pub fn matrices(&self, b: usize) -> (DMatrix<f64>, DMatrix<f64>, DVector<f64>) {
        let (jb, jbd) = self.jacobians(b);
        let l = &self.links[b];
        let mb = jb.tr_mul(&(l.inertia * &jb));
        let cb = jb.tr_mul(&(l.inertia * &jbd + l.coriolis * &jb));
        let gb = jb.tr_mul(&(l.inertia * self.a_gravity));
        (mb, cb, gb)
    }

    /// Link `b`'s share `C_b(q, qd) qd + G_b(q)` of the bias torque at the evaluated `qd`
    /// (given again here): `J_b^T (I_b (dJ_b/dt qd + a_g) + B_b J_b qd)`.
    pub fn bias_torque(&self, b: usize, qd: &DVector<f64>) -> DVector<f64> {
        let (jb, jbd) = self.jacobians(b);
        let l = &self.links[b];
        let v: Vector6<f64> = &jb * qd;
        let a: Vector6<f64> = &jbd * qd + self.a_gravity;
        jb.tr_mul(&(l.inertia * a + l.coriolis * v))
    }
}
