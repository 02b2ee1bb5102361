//! The `iivs dynamics` report: every dynamics quantity of a model at given states, as a
//! machine-readable table in the request's joint order.

use serde::{Deserialize, Serialize};

use crate::algorithms::{self, ReferenceFrame};
use crate::error::DynamicsError;
use crate::multibody::{Data, Model};

/// The `iivs dynamics` input: states given per named joint.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SampleRequest {
    pub joints: Vec<String>,
    pub q: Vec<Vec<f64>>,
    pub v: Vec<Vec<f64>>,
    pub a: Vec<Vec<f64>>,
}

/// The `iivs dynamics` output, in the request's joint order.
#[derive(Debug, Serialize)]
pub struct SampleReport {
    pub joints: Vec<String>,
    pub link: String,
    pub samples: Vec<SampleResult>,
}

#[derive(Debug, Serialize)]
pub struct SampleResult {
    pub tau: Vec<f64>,
    #[serde(rename = "M")]
    pub m: Vec<Vec<f64>>,
    #[serde(rename = "C")]
    pub c: Vec<Vec<f64>>,
    pub g: Vec<f64>,
    #[serde(rename = "J")]
    pub j: Vec<Vec<f64>>,
    #[serde(rename = "Jdot")]
    pub jdot: Vec<Vec<f64>>,
    pub position: [f64; 3],
    pub rotation: [[f64; 3]; 3],
}

/// Why a samples request cannot be evaluated.
#[derive(Debug, thiserror::Error)]
pub enum SampleError {
    #[error("joint '{0}' is not a moving joint of the model (moving joints: {1})")]
    UnknownJoint(String, String),
    #[error("joint '{0}' is listed twice")]
    DuplicateJoint(String),
    #[error(
        "joints: {given} names given, the model has {expected} moving joints; missing: {missing}"
    )]
    MissingJoints {
        given: usize,
        expected: usize,
        missing: String,
    },
    #[error("{field}[{index}] has {got} values, expected {expected} (one per listed joint)")]
    Length {
        field: &'static str,
        index: usize,
        got: usize,
        expected: usize,
    },
    #[error("'q', 'v' and 'a' hold {q}, {v} and {a} samples: they must be equally many")]
    Count { q: usize, v: usize, a: usize },
    #[error("{field}[{index}] holds a non-finite number")]
    NonFinite { field: &'static str, index: usize },
    #[error("no link named '{0}'")]
    UnknownLink(String),
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
}

/// Evaluates every quantity at each requested state; rows and columns follow `request.joints`.
pub fn evaluate_samples(
    model: &Model,
    request: &SampleRequest,
    link: Option<&str>,
    rf: ReferenceFrame,
) -> Result<SampleReport, SampleError> {
    let order = JointOrder::of_request(model, &request.joints)?;
    let (nq, nvs, na) = (request.q.len(), request.v.len(), request.a.len());
    if nq != nvs || nq != na {
        return Err(SampleError::Count {
            q: nq,
            v: nvs,
            a: na,
        });
    }
    let frame = match link {
        Some(l) => model
            .frame_id(l)
            .ok_or_else(|| SampleError::UnknownLink(l.to_string()))?,
        None => model.default_end_frame(),
    };
    let mut data = Data::new(model);
    let mut samples = Vec::with_capacity(nq);
    for k in 0..nq {
        samples.push(evaluate_sample(
            model, &mut data, &order, frame, rf, request, k,
        )?);
    }
    Ok(SampleReport {
        joints: request.joints.clone(),
        link: model.frames[frame].name.clone(),
        samples,
    })
}

/// The quantities at the `k`-th requested state, in the request's joint order.
fn evaluate_sample(
    model: &Model,
    data: &mut Data,
    order: &JointOrder,
    frame: usize,
    rf: ReferenceFrame,
    request: &SampleRequest,
    k: usize,
) -> Result<SampleResult, SampleError> {
    let q = order.to_model("q", k, &request.q[k])?;
    let v = order.to_model("v", k, &request.v[k])?;
    let a = order.to_model("a", k, &request.a[k])?;
    let tau = algorithms::rnea(model, data, &q, &v, &a)?.clone();
    let m = algorithms::crba(model, data, &q)?.clone();
    let c = algorithms::coriolis_matrix(model, data, &q, &v)?.clone();
    let g = algorithms::generalized_gravity(model, data, &q)?.clone();
    algorithms::frame_jacobian_time_variation(model, data, &q, &v, frame, rf)?;
    let placement = algorithms::frame_placement(model, data, frame)?;
    let r = placement.rot;
    Ok(SampleResult {
        tau: order.pick(tau.as_slice()),
        m: order.square(&m),
        c: order.square(&c),
        g: order.pick(g.as_slice()),
        j: order.jacobian(&data.j),
        jdot: order.jacobian(&data.jdot),
        position: [placement.trans.x, placement.trans.y, placement.trans.z],
        rotation: [
            [r[(0, 0)], r[(0, 1)], r[(0, 2)]],
            [r[(1, 0)], r[(1, 1)], r[(1, 2)]],
            [r[(2, 0)], r[(2, 1)], r[(2, 2)]],
        ],
    })
}

/// The request's joint order: entry `k` is the model index of the `k`-th listed joint; every
/// moving joint of the model is listed exactly once.
struct JointOrder(Vec<usize>);

impl JointOrder {
    fn of_request(model: &Model, joints: &[String]) -> Result<Self, SampleError> {
        let names = model.joint_names().join(", ");
        let mut perm = Vec::with_capacity(joints.len());
        for name in joints {
            let id = model
                .joint_id(name)
                .ok_or_else(|| SampleError::UnknownJoint(name.clone(), names.clone()))?;
            if perm.contains(&id) {
                return Err(SampleError::DuplicateJoint(name.clone()));
            }
            perm.push(id);
        }
        if perm.len() != model.nv() {
            let missing: Vec<&str> = model
                .joints
                .iter()
                .enumerate()
                .filter(|(i, _)| !perm.contains(i))
                .map(|(_, j)| j.name.as_str())
                .collect();
            return Err(SampleError::MissingJoints {
                given: perm.len(),
                expected: model.nv(),
                missing: missing.join(", "),
            });
        }
        Ok(Self(perm))
    }

    /// A request vector (`field[index]`, one value per listed joint) in the model's order.
    fn to_model(
        &self,
        field: &'static str,
        index: usize,
        x: &[f64],
    ) -> Result<Vec<f64>, SampleError> {
        let n = self.0.len();
        if x.len() != n {
            return Err(SampleError::Length {
                field,
                index,
                got: x.len(),
                expected: n,
            });
        }
        if x.iter().any(|v| !v.is_finite()) {
            return Err(SampleError::NonFinite { field, index });
        }
        let mut out = vec![0.0; n];
        for (k, &i) in self.0.iter().enumerate() {
            out[i] = x[k];
        }
        Ok(out)
    }

    /// A model-ordered vector in the request's order.
    fn pick(&self, x: &[f64]) -> Vec<f64> {
        self.0.iter().map(|&i| x[i]).collect()
    }

    /// A model-ordered square matrix with rows and columns in the request's order.
    fn square(&self, mat: &nalgebra::DMatrix<f64>) -> Vec<Vec<f64>> {
        self.0
            .iter()
            .map(|&r| self.0.iter().map(|&c| mat[(r, c)]).collect())
            .collect()
    }

    /// A 6 x nv Jacobian with columns in the request's order.
    fn jacobian(&self, mat: &nalgebra::Matrix6xX<f64>) -> Vec<Vec<f64>> {
        (0..6)
            .map(|r| self.0.iter().map(|&c| mat[(r, c)]).collect())
            .collect()
    }
}
