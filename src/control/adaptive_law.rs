//! The Slotine-Li adaptive inner law in task space (the paper's reference \[24\]; issue 34):
//! instead of the robust law (31), whose switching gain rho of (32)/(70) must bound what is
//! not known of the arm's dynamics, the cascade's inner loop estimates the dynamic parameters
//! online.
//!
//! # The task-space regressor
//!
//! H, D and W of (25) are `H = J^-T M J^-1`, `D = J^-T (C - M J^-1 dJ/dt) J^-1`,
//! `W = J^-T G`, and M, C, G are linear in the inertial parameters pi. With the joint-space
//! reference motion `qd_r = J^-1 v_r` and `qdd_r = J^-1 (dv_r/dt - dJ/dt qd_r)`,
//!
//! ```text
//! H dv_r/dt + D v_r + W = J^-T (M qdd_r + C qd_r + G) = J^-T Y(q, qd, qd_r, qdd_r) pi
//!                       = Y_task(q, qd, v_r, dv_r/dt) pi,
//! ```
//!
//! Y the joint-space Slotine-Li regressor ([`crate::algorithms::slotine_li_regressor`]) of the
//! task's reduced two-joint model. Here `v_r = dy_r/dt` of (28) and `dv_r/dt = d^2y_r/dt^2`.
//! Only the base parameters ([`crate::algorithms::base_parameters`] of the two active joints)
//! are estimated: the columns of Y the motion can tell apart ([`TaskRegressor`]).
//!
//! # The law
//!
//! ```text
//! F = Y_task pi-hat - K_D s - k_r s / (|s| + epsilon)          (the last term optional)
//! dpi-hat/dt = -Gamma Y_task^T s                                 (Gamma > 0, diagonal)
//! ```
//!
//! optionally projected onto a box around the nominal URDF's base parameters ([`Projection`]).
//!
//! # Lyapunov analysis
//!
//! With `H ds/dt = F - (H dv_r/dt + D v_r + W) - D s` (from (25) and `s = dy/dt - v_r`) and
//! `pi-tilde = pi-hat - pi`, the closed inner loop is
//! `H ds/dt = Y_task pi-tilde - (K_D + D) s - k_r s / (|s| + epsilon)`. Take
//!
//! ```text
//! V = 1/2 s^T H s + 1/2 pi-tilde^T Gamma^-1 pi-tilde.
//! ```
//!
//! Since `dH/dt - 2 D` is skew (it is `J^-T (dM/dt - 2 C) J^-1` for the C of
//! [`crate::algorithms::coriolis_matrix`]),
//! `dV/dt = -s^T K_D s - k_r |s|^2 / (|s| + epsilon) + pi-tilde^T (Y_task^T s + Gamma^-1 dpi-hat/dt)`
//! and the adaptation makes the last term vanish: `dV/dt <= -s^T K_D s <= 0`. The projection
//! keeps this: with Gamma diagonal and the true pi inside the box, zeroing a component that
//! would leave the box changes the last term by `pi-tilde_i (...)` of the sign that makes it
//! `<= 0`. So V is bounded, s is square-integrable, and with `v_r`, `dv_r/dt` bounded (which
//! the outer loop supplies) Barbalat's lemma gives `s -> 0`; pi-hat converges to the true base
//! parameters only on persistently exciting motions. docs/adaptive.md says what this gives the
//! cascade of Theorem 1 and what it does not.

use nalgebra::{DMatrix, DVector, Vector2};
use thiserror::Error;

use super::controller::ControllerError;
use super::inner_law::{InnerForce, InnerLaw, TaskTerms};
use super::signals::SignalInfo;
use super::sliding_mode::SlidingVariables;
use crate::algorithms::{
    base_parameters, dynamic_parameters, slotine_li_regressor, BaseParameters, Regressor,
    PARAMETER_NAMES, PARAMS_PER_BODY,
};
use crate::error::DynamicsError;
use crate::multibody::{Data, Model};
use crate::task::{PlanarTask, TaskError, TaskState};

/// Why the adaptive law could not be built or evaluated.
#[derive(Debug, Clone, Error)]
pub enum AdaptiveError {
    /// The regressor of the task's reduced model failed.
    #[error("adaptive law: the regressor of the task's model failed: {0}")]
    Dynamics(#[from] DynamicsError),
    /// The task refused (an unbounded joint range, ...).
    #[error(transparent)]
    Task(#[from] TaskError),
    /// A gain vector has the wrong length.
    #[error("adaptive law: {what} has {got} entries, the task has {expected} base parameters")]
    Length {
        /// Which vector.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The number of base parameters.
        expected: usize,
    },
    /// A gain that must be positive and finite was not.
    #[error("adaptive law: {what}[{index}] must be finite and > 0, got {value}")]
    NotPositive {
        /// Which gain.
        what: &'static str,
        /// Its entry.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A box bound is not finite, or a lower bound exceeds its upper bound, or the start
    /// lies outside the box.
    #[error("adaptive law: projection box entry {index} is [{lower}, {upper}]; {why}")]
    BadBox {
        /// The base parameter.
        index: usize,
        /// Its lower bound.
        lower: f64,
        /// Its upper bound.
        upper: f64,
        /// What is wrong.
        why: &'static str,
    },
    /// Another model's parameters were asked for (a different number of joints).
    #[error("adaptive law: the model has {got} joints, the task's reduced model {expected}")]
    OtherModel {
        /// Joints of the model given.
        got: usize,
        /// Joints of the task's reduced model.
        expected: usize,
    },
}

/// Random states for the base-parameter QR: 64 samples of the two joints' ranges.
const BASE_SAMPLES: usize = 64;

/// `Y_task` of the module docs on the base parameters of the task's two active joints.
#[derive(Debug, Clone)]
pub struct TaskRegressor {
    model: Model,
    data: Data,
    reg: Regressor,
    base: BaseParameters,
    /// `2 x p` (p base parameters).
    y_task: DMatrix<f64>,
}

impl TaskRegressor {
    /// The regressor of `task`'s reduced model, with its base parameters found from
    /// `BASE_SAMPLES` quasi-random states `(q, qd, qdd)` over the active joints' ranges.
    pub fn new(task: &PlanarTask) -> Result<Self, AdaptiveError> {
        let model = task.model().clone();
        let (mut data, mut reg) = (Data::new(&model), Regressor::new(&model));
        let ranges = [task.joint_range(0)?, task.joint_range(1)?];
        let states = sample_states(&ranges);
        let base = base_parameters(&model, &mut data, &mut reg, &states, &[0, 1])?;
        let y_task = DMatrix::zeros(2, base.independent.len());
        Ok(Self {
            model,
            data,
            reg,
            base,
            y_task,
        })
    }

    /// The number p of base parameters.
    pub fn n_params(&self) -> usize {
        self.base.independent.len()
    }

    /// Which parameters of `pi` are the base ones, and how the others enter them.
    pub fn base(&self) -> &BaseParameters {
        &self.base
    }

    /// The base parameters of a model with the task's reduced kinematics: the nominal
    /// task's own ([`PlanarTask::model`]) or a plant's built from the same URDF with other
    /// masses (the true values an estimate is compared with).
    pub fn base_parameters_of(&self, model: &Model) -> Result<DVector<f64>, AdaptiveError> {
        if model.nv() != self.model.nv() {
            return Err(AdaptiveError::OtherModel {
                got: model.nv(),
                expected: self.model.nv(),
            });
        }
        Ok(self.base.reduce(&dynamic_parameters(model)))
    }

    /// The names of the base parameters, `pi_<joint>_<parameter>` after the column each one
    /// is (the body of that joint, [`PARAMETER_NAMES`]); a base parameter also holds the
    /// dependent ones of [`BaseParameters::combination`].
    pub fn names(&self) -> Vec<String> {
        self.base
            .independent
            .iter()
            .map(|&i| {
                let joint = &self.model.joints[i / PARAMS_PER_BODY].name;
                format!("pi_{joint}_{}", PARAMETER_NAMES[i % PARAMS_PER_BODY])
            })
            .collect()
    }

    /// The nominal task's base parameters.
    pub fn nominal(&self) -> DVector<f64> {
        self.base.reduce(&dynamic_parameters(&self.model))
    }

    /// `Y_task(q, qd, v_r, dv_r/dt)` at the task state `st` (its `q`, `qd`, `J^-1`, `dJ/dt`):
    /// `Y_task pi = H dv_r/dt + D v_r + W` for the base parameters pi of any model with the
    /// task's kinematics.
    pub fn evaluate(
        &mut self,
        st: &TaskState,
        v_r: &Vector2<f64>,
        v_r_dot: &Vector2<f64>,
    ) -> Result<&DMatrix<f64>, DynamicsError> {
        let qd_r = st.j_inv * v_r;
        let qdd_r = st.j_inv * (v_r_dot - st.jdot * qd_r);
        let y = slotine_li_regressor(
            &self.model,
            &mut self.data,
            &mut self.reg,
            st.q.as_slice(),
            st.qd.as_slice(),
            qd_r.as_slice(),
            qdd_r.as_slice(),
        )?;
        let inv_t = st.j_inv.transpose();
        for (c, &col) in self.base.independent.iter().enumerate() {
            let yc = inv_t * Vector2::new(y[(0, col)], y[(1, col)]);
            self.y_task[(0, c)] = yc.x;
            self.y_task[(1, c)] = yc.y;
        }
        Ok(&self.y_task)
    }
}

/// Quasi-random `(q, qd, qdd)` over `ranges` (a Kronecker sequence: deterministic, well
/// spread), velocities and accelerations in [-2, 2].
fn sample_states(ranges: &[(f64, f64); 2]) -> Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    // Fractional parts of k sqrt(p) for the first six primes: independent directions.
    let alpha = [2f64, 3.0, 5.0, 7.0, 11.0, 13.0].map(f64::sqrt);
    (1..=BASE_SAMPLES)
        .map(|k| {
            let u = |d: usize| (k as f64 * alpha[d]).fract();
            let q = (0..2)
                .map(|i| ranges[i].0 + (ranges[i].1 - ranges[i].0) * u(i))
                .collect();
            let v = (0..2).map(|i| 4.0 * u(2 + i) - 2.0).collect();
            let a = (0..2).map(|i| 4.0 * u(4 + i) - 2.0).collect();
            (q, v, a)
        })
        .collect()
}

/// The optional projection of the adaptation.
///
/// Box bounds, not physical consistency: the adaptation runs on base parameters, each a linear
/// combination of several bodies' parameters (a link's mass with the first moments of the
/// links beyond it, say), so the conditions of physical consistency (each body's mass positive,
/// its inertia about the centre of mass positive semi-definite, the triangle inequalities) are
/// not conditions on pi-hat component by component; a box is, and with a diagonal Gamma it
/// keeps `dV/dt <= -s^T K_D s` exactly whenever the true base parameters lie inside it.
#[derive(Debug, Clone, PartialEq)]
pub enum Projection {
    /// No projection.
    None,
    /// `lower <= pi-hat <= upper`, componentwise.
    Box {
        /// Lower bounds, one per base parameter.
        lower: DVector<f64>,
        /// Upper bounds.
        upper: DVector<f64>,
    },
}

impl Projection {
    /// The box that holds every plant whose bodies are the nominal ones with mass and inertia
    /// scaled by a factor in `[low, high]` (each base parameter is linear in them: between
    /// `low pi_i` and `high pi_i`), widened by `floor` on both sides (for the parameters the
    /// nominal model has at zero, and the error of a scaled-link estimate).
    pub fn scaled_box(nominal: &DVector<f64>, low: f64, high: f64, floor: f64) -> Self {
        let a = nominal * low;
        let b = nominal * high;
        let lower = a.zip_map(&b, |x, y| x.min(y) - floor);
        let upper = a.zip_map(&b, |x, y| x.max(y) + floor);
        Projection::Box { lower, upper }
    }

    /// Checks the box against `p` base parameters and a start `pi0`.
    fn check(&self, p: usize, pi0: &DVector<f64>) -> Result<(), AdaptiveError> {
        let Projection::Box { lower, upper } = self else {
            return Ok(());
        };
        for (what, v) in [("projection lower", lower), ("projection upper", upper)] {
            if v.len() != p {
                return Err(AdaptiveError::Length {
                    what,
                    got: v.len(),
                    expected: p,
                });
            }
        }
        for i in 0..p {
            let (lo, hi) = (lower[i], upper[i]);
            let why = if !(lo.is_finite() && hi.is_finite()) {
                "not finite"
            } else if lo > hi {
                "lower above upper"
            } else if !(lo <= pi0[i] && pi0[i] <= hi) {
                "the initial estimate lies outside it"
            } else {
                continue;
            };
            return Err(AdaptiveError::BadBox {
                index: i,
                lower: lo,
                upper: hi,
                why,
            });
        }
        Ok(())
    }

    /// Zeroes the components of the rate `rate` that would take `pi` out of the box (the
    /// standard parameter projection; `pi` on or beyond a bound and moving out).
    pub fn project_rate(&self, pi: &[f64], rate: &mut [f64]) {
        if let Projection::Box { lower, upper } = self {
            for i in 0..rate.len() {
                if (pi[i] <= lower[i] && rate[i] < 0.0) || (pi[i] >= upper[i] && rate[i] > 0.0) {
                    rate[i] = 0.0;
                }
            }
        }
    }

    /// Clamps `pi` into the box (after a discrete step).
    pub fn clamp(&self, pi: &mut [f64]) {
        if let Projection::Box { lower, upper } = self {
            for (i, x) in pi.iter_mut().enumerate() {
                *x = x.clamp(lower[i], upper[i]);
            }
        }
    }
}

/// The optional robust term `-k_r s / (|s| + epsilon)` for what the regressor does not model
/// (joint friction, a wrong kinematic parameter): it only makes `dV/dt` more negative.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobustTerm {
    /// Its gain (N).
    pub k_r: f64,
    /// Its boundary layer (m/s).
    pub epsilon: f64,
}

/// The gains of the adaptive law.
#[derive(Debug, Clone, PartialEq)]
pub struct AdaptiveGains {
    /// Gamma = diag(`gamma`) > 0, one entry per base parameter.
    pub gamma: DVector<f64>,
    /// K_D = diag(`k_d`) > 0.
    pub k_d: Vector2<f64>,
    /// The projection of the adaptation.
    pub projection: Projection,
    /// The robust term, if any.
    pub robust: Option<RobustTerm>,
}

/// The Slotine-Li law of the module docs on one planar task: its regressor and gains, and the
/// estimate it starts from. The estimate itself is the caller's state (`pi_hat`).
#[derive(Debug, Clone)]
pub struct AdaptiveLaw {
    regressor: TaskRegressor,
    gains: AdaptiveGains,
    initial: DVector<f64>,
    /// The rate's scratch where the caller gives none (p numbers).
    scratch: Vec<f64>,
    /// The estimate the last force was computed with (its signals).
    last_estimate: Vec<f64>,
}

impl AdaptiveLaw {
    /// The law on `task` with `gains`, starting from the nominal URDF's base parameters.
    pub fn new(task: &PlanarTask, gains: AdaptiveGains) -> Result<Self, AdaptiveError> {
        let regressor = TaskRegressor::new(task)?;
        let initial = regressor.nominal();
        Self::with_initial(regressor, gains, initial)
    }

    /// The law with its regressor, gains and initial estimate (checked: lengths, positive
    /// gains, a box holding the start).
    pub fn with_initial(
        regressor: TaskRegressor,
        gains: AdaptiveGains,
        initial: DVector<f64>,
    ) -> Result<Self, AdaptiveError> {
        let p = regressor.n_params();
        for (what, got) in [("gamma", gains.gamma.len()), ("initial", initial.len())] {
            if got != p {
                return Err(AdaptiveError::Length {
                    what,
                    got,
                    expected: p,
                });
            }
        }
        check_positive("gamma", gains.gamma.as_slice())?;
        check_positive("k_d", gains.k_d.as_slice())?;
        if let Some(r) = gains.robust {
            check_positive("robust k_r", &[r.k_r])?;
            check_positive("robust epsilon", &[r.epsilon])?;
        }
        gains.projection.check(p, &initial)?;
        Ok(Self {
            regressor,
            gains,
            last_estimate: initial.as_slice().to_vec(),
            initial,
            scratch: vec![0.0; p],
        })
    }

    /// The number of estimated (base) parameters.
    pub fn n_params(&self) -> usize {
        self.regressor.n_params()
    }

    /// The estimate at reset.
    pub fn initial(&self) -> &DVector<f64> {
        &self.initial
    }

    /// The gains.
    pub fn gains(&self) -> &AdaptiveGains {
        &self.gains
    }

    /// The regressor.
    pub fn regressor(&self) -> &TaskRegressor {
        &self.regressor
    }

    /// The regressor, for evaluating it.
    pub fn regressor_mut(&mut self) -> &mut TaskRegressor {
        &mut self.regressor
    }

    /// F of the law and the projected rate dpi-hat/dt (written into `rate`) at the nominal
    /// task state `st`, the sliding variables `sl` of (28) and the estimate `pi_hat`.
    pub fn force_and_rate(
        &mut self,
        st: &TaskState,
        sl: &SlidingVariables,
        pi_hat: &[f64],
        rate: &mut [f64],
    ) -> Result<Vector2<f64>, DynamicsError> {
        let y = self.regressor.evaluate(st, &sl.yr_dot, &sl.yr_ddot)?;
        let s = &sl.s;
        let mut force = -self.gains.k_d.component_mul(s);
        for (c, &pc) in pi_hat.iter().enumerate() {
            let (y0, y1) = (y[(0, c)], y[(1, c)]);
            force.x += y0 * pc;
            force.y += y1 * pc;
            rate[c] = -self.gains.gamma[c] * (y0 * s.x + y1 * s.y);
        }
        if let Some(r) = self.gains.robust {
            force -= s * (r.k_r / (s.norm() + r.epsilon));
        }
        self.gains.projection.project_rate(pi_hat, rate);
        Ok(force)
    }

    /// The discrete update of the estimate over a period `period` from the rate of
    /// [`AdaptiveLaw::force_and_rate`]: `pi-hat += period rate / (1 + period^2 g)` with
    /// `g = lambda_max(Y_task Gamma Y_task^T) / lambda_min(H)` (H the nominal task inertia),
    /// then clamped into the box. See docs/adaptive.md: the adaptation acts on s as an
    /// integral gain `Y Gamma Y^T` against the inertia H, a loop of natural frequency
    /// `omega = sqrt(g)`; the normalisation keeps the sampled `omega T` below 1 at any period
    /// (`period^2 g` is the relative change from the plain Euler step).
    pub fn discrete_step(&self, st: &TaskState, pi_hat: &mut [f64], rate: &[f64], period: f64) {
        let g = self.stiffness(st);
        let scale = period / (1.0 + period * period * g);
        for (x, r) in pi_hat.iter_mut().zip(rate) {
            *x += scale * r;
        }
        self.gains.projection.clamp(pi_hat);
    }

    /// `lambda_max(Y Gamma Y^T) / lambda_min(H)` at the last evaluated regressor (0 where H is
    /// not positive definite, where the sampled loop has bigger problems).
    fn stiffness(&self, st: &TaskState) -> f64 {
        let y = &self.regressor.y_task;
        let mut k = nalgebra::Matrix2::zeros();
        for c in 0..y.ncols() {
            let col = Vector2::new(y[(0, c)], y[(1, c)]);
            k += col * col.transpose() * self.gains.gamma[c];
        }
        let h_min = st.h.symmetric_eigenvalues().min();
        if h_min > 0.0 {
            k.symmetric_eigenvalues().max() / h_min
        } else {
            0.0
        }
    }

    /// V = 1/2 s^T H s + 1/2 pi-tilde^T Gamma^-1 pi-tilde of the module docs, for the plant's
    /// task inertia `h`, its base parameters `pi` and the estimate `pi_hat`.
    pub fn lyapunov(
        &self,
        h: &nalgebra::Matrix2<f64>,
        s: &Vector2<f64>,
        pi: &[f64],
        pi_hat: &[f64],
    ) -> f64 {
        let kinetic = 0.5 * s.dot(&(h * s));
        let estimate: f64 = (0..pi.len())
            .map(|i| (pi_hat[i] - pi[i]).powi(2) / self.gains.gamma[i])
            .sum();
        kinetic + 0.5 * estimate
    }
}

/// Every entry finite and > 0.
fn check_positive(what: &'static str, v: &[f64]) -> Result<(), AdaptiveError> {
    match v.iter().position(|x| !(x.is_finite() && *x > 0.0)) {
        Some(index) => Err(AdaptiveError::NotPositive {
            what,
            index,
            value: v[index],
        }),
        None => Ok(()),
    }
}

/// The adaptive law as the cascade's inner law: its states are the base-parameter estimates
/// pi-hat (named `pi_<joint>_<parameter>` after the first parameter of each base column), their
/// derivatives the adaptation, their discrete update [`AdaptiveLaw::discrete_step`].
impl InnerLaw for AdaptiveLaw {
    fn task_terms(&self) -> TaskTerms {
        // Y_task reads q, qd, J^-1, dJ/dt; the discrete step reads H.
        TaskTerms {
            dynamics: true,
            per_body: false,
        }
    }

    fn force(
        &mut self,
        x: &[f64],
        st: &TaskState,
        sl: &SlidingVariables,
        _period: Option<f64>,
    ) -> Result<InnerForce, ControllerError> {
        let mut rate = std::mem::take(&mut self.scratch);
        let force = self.force_and_rate(st, sl, x, &mut rate);
        self.scratch = rate;
        self.last_estimate.copy_from_slice(x);
        Ok(InnerForce {
            force: force.map_err(runtime)?,
            rho: 0.0,
        })
    }

    fn n_states(&self) -> usize {
        self.n_params()
    }

    fn state_names(&self) -> Vec<String> {
        self.regressor.names()
    }

    /// The estimates pi-hat, `pi_hat_<joint>_<parameter>` (the run's table has a column for
    /// each).
    fn signals(&self) -> Vec<SignalInfo> {
        self.regressor
            .names()
            .iter()
            .map(|n| {
                let base = n.strip_prefix("pi_").unwrap_or(n);
                SignalInfo::new(
                    format!("pi_hat_{base}"),
                    "SI (kg, kg m, kg m^2)",
                    format!("the estimate pi-hat of the base parameter {n} (docs/adaptive.md)"),
                )
            })
            .collect()
    }

    fn signal_values(&self, out: &mut [f64]) {
        out.copy_from_slice(&self.last_estimate);
    }

    /// The plant's base parameters: `plant`'s inertial parameters through the regressor's
    /// base-parameter map ([`TaskRegressor::base_parameters_of`]).
    fn signal_truth(&self, plant: &Model) -> Option<Vec<f64>> {
        let pi = self.regressor.base_parameters_of(plant).ok()?;
        Some(pi.as_slice().to_vec())
    }

    fn initial_state(&self, x: &mut [f64]) {
        x.copy_from_slice(self.initial.as_slice());
    }

    fn derivatives(
        &mut self,
        x: &[f64],
        st: &TaskState,
        sl: &SlidingVariables,
        dx: &mut [f64],
    ) -> Result<(), ControllerError> {
        self.force_and_rate(st, sl, x, dx).map_err(runtime)?;
        Ok(())
    }

    fn update(
        &mut self,
        x: &mut [f64],
        st: &TaskState,
        sl: &SlidingVariables,
        dt: f64,
        dx: &mut [f64],
    ) -> Result<(), ControllerError> {
        self.force_and_rate(st, sl, x, dx).map_err(runtime)?;
        self.discrete_step(st, x, dx, dt);
        Ok(())
    }
}

/// A regressor failure at run time (a state the nominal model cannot evaluate) as the
/// controller's error.
fn runtime(e: DynamicsError) -> ControllerError {
    ControllerError::Task(TaskError::Dynamics(e))
}
