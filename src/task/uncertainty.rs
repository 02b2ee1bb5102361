//! The uncertainty bound rho of (31)-(32):
//! `rho >= |(H^ - H) ydd_r + (D^ - D) yd_r + (W^ - W)| + k_r`.
//!
//! # Where the bound comes from
//!
//! Let `w = J^-1 yd_r` and `a = J^-1 (ydd_r - dJ/dt w)` (the joint-space reference velocity and
//! acceleration). Substituting `H`, `D`, `W` of (25),
//!
//! ```text
//! H ydd_r + D yd_r + W = J^-T [ M a + C(q, qd) w + G ] =: J^-T tau(a, w),
//! ```
//!
//! so every form below bounds a joint-space quantity and multiplies by `|J^-T| = |J^-1| =
//! 1 / sigma_min(J)` (spectral norms throughout). The kinematics (`J`, `dJ/dt`) are known
//! exactly; only the inertial parameters are uncertain.
//!
//! `tau(a, w)` is linear in the inertial parameters of each URDF link `b` (mass, first moment,
//! rotational inertia): `tau = sum_b tau_b` with `tau_b = M_b a + C_b w + G_b`
//! ([`super::TaskState::body_matrices`]). The plant's links are taken to be the nominal URDF's with
//! every link's ten parameters scaled by one factor `k_b`, `|k_b - 1| <= f` (masses and
//! inertias uncertain by the fraction `f`, geometry and centres of mass known). Then
//!
//! - nominal law `F^ = 0` (the paper's choice): the uncertainty is
//!   `|J^-T sum_b k_b tau_b| <= |J^-T tau^| + f sum_b |J^-T tau^_b|`;
//! - nominal law `F^ = H^ ydd_r + D^ yd_r + W^` of the URDF model: the uncertainty is
//!   `|J^-T sum_b (1 - k_b) tau^_b| <= f sum_b |J^-T tau^_b|`.
//!
//! These are [`Rho::PerBody`], evaluated at run time from the nominal model's per-link terms:
//! the tightest of the rigorous forms here.
//!
//! With norm bounds instead ([`Rho::NormBounds`]): `M^_b` are positive semi-definite, so
//! `-f M^ <= sum_b (1 - k_b) M^_b <= f M^` and `sum_b k_b M^_b <= (1 + f) M^` in the Loewner
//! order, whence `|sum_b (1 - k_b) M^_b| <= f |M^|` and `|sum_b k_b M^_b| <= (1 + f) |M^|`. `C`
//! and `G` have no sign structure: their per-link sums are what can be bounded,
//! `sum_b |C^_b(q, qd)| <= c |qd|`, `sum_b |G^_b| <= g`. With `|M^| <= m`:
//!
//! ```text
//! rho = s |J^-1| ( m |a| + c |qd| |w| + g ) + k_r,     s = 1 + f  (F^ = 0),  s = f  (F^ nominal).
//! ```
//!
//! With `f = 0` and `F^ = 0` this is (32) for an exactly known plant, and `m`, `c`, `g` are the
//! plain bounds `|M| <= m`, `|C(q, qd)| <= c |qd|`, `|G| <= g`. Using `|a|` and `|w|` rather than
//! `|J^-1|^2 |ydd_r|` and `|J^-1| (|J^-1| |dJ/dt| |yd_r|)` keeps the bound rigorous and tighter
//! (`|a| <= |J^-1| (|ydd_r| + |dJ/dt| |J^-1| |yd_r|)`, `|w| <= |J^-1| |yd_r|`).
//!
//! [`derive_bounds`] computes `m`, `c`, `g` (and the per-link sums) from the URDF model by
//! sampling the active joints' range, with a stated safety margin: form 3 ([`Rho::derived`]).
//!
//! The paper's own (70) ([`Rho::Paper70`]) is a heuristic with a constant `M-bar` chosen large
//! enough; it is provided as written.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};

use super::planar::{singular_values, PlanarTask, TaskState, TaskWorkspace};
use super::TaskError;

/// What rho needs at one instant: the nominal task state at `(q, qd)` (it carries `qd`, `J`,
/// `dJ/dt` and the nominal model's per-link terms) and the reference `yd_r`, `ydd_r` of (28).
#[derive(Clone, Copy, Debug)]
pub struct RhoInputs<'a> {
    pub state: &'a TaskState,
    pub yd_r: Vector2<f64>,
    pub ydd_r: Vector2<f64>,
}

impl RhoInputs<'_> {
    /// `(a, w)`: `w = J^-1 yd_r`, `a = J^-1 (ydd_r - dJ/dt w)`.
    pub fn joint_reference(&self) -> (Vector2<f64>, Vector2<f64>) {
        let s = self.state;
        let w = s.j_inv * self.yd_r;
        let a = s.j_inv * (self.ydd_r - s.jdot * w);
        (a, w)
    }
}

/// The nominal law `F^` of (31).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NominalLaw {
    /// `F^ = 0`, as in the paper's simulation.
    Zero,
    /// `F^ = H^ ydd_r + D^ yd_r + W^` of the nominal (URDF) model.
    Model,
}

/// Norm bounds of the nominal model over the working range (see the module docs):
/// `|M^(q)| <= m_max`, `sum_b |C^_b(q, qd)| <= c_max |qd|`, `sum_b |G^_b(q)| <= g_max`
/// (for `F^ = 0` and an exactly known plant, the plain `|C|` and `|G|` suffice).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct NormBounds {
    pub m_max: f64,
    pub c_max: f64,
    pub g_max: f64,
}

/// The bound rho in one of its forms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rho {
    /// The paper's (70): `M-bar / |det J|^2 [ |ydd_r| + (1 + |det J|^-1) |qd| |yd_r| + k ]`.
    Paper70 { m_bar: f64, k: f64 },
    /// Form 2: `s |J^-1| (m |a| + c |qd| |w| + g) + k_r` with `s = 1 + fraction` (`F^ = 0`) or
    /// `s = fraction` (`F^` nominal). Form 3 is this with derived bounds ([`Rho::derived`]).
    NormBounds {
        bounds: NormBounds,
        law: NominalLaw,
        fraction: f64,
        k_r: f64,
    },
    /// Form 2 with per-link runtime terms (the tightest): `|J^-T tau^| + f sum_b |J^-T tau^_b|`
    /// (`F^ = 0`) or `f sum_b |J^-T tau^_b|` (`F^` nominal), plus `k_r`.
    PerBody {
        law: NominalLaw,
        fraction: f64,
        k_r: f64,
    },
}

/// The paper's (70) as a plain function.
pub fn rho_paper70(m_bar: f64, k: f64, det_j: f64, ydd_r: f64, qd: f64, yd_r: f64) -> f64 {
    let det = det_j.abs();
    m_bar / (det * det) * (ydd_r + (1.0 + 1.0 / det) * qd * yd_r + k)
}

impl Rho {
    /// Form 3: [`Rho::NormBounds`] with bounds derived from the URDF model, chosen for the law:
    /// for `F^ = 0`, `(1 + f) |M^|`, `|C^| + f sum_b |C^_b|` and `|G^| + f sum_b |G^_b|` bound the
    /// plant's `|M|`, `|C|`, `|G|`; for `F^` nominal the per-link sums are used.
    pub fn derived(bounds: &DerivedBounds, law: NominalLaw, fraction: f64, k_r: f64) -> Rho {
        let nb = match law {
            NominalLaw::Zero => NormBounds {
                m_max: bounds.m_max,
                c_max: (bounds.c_max + fraction * bounds.c_sum_max) / (1.0 + fraction),
                g_max: (bounds.g_max + fraction * bounds.g_sum_max) / (1.0 + fraction),
            },
            NominalLaw::Model => NormBounds {
                m_max: bounds.m_max,
                c_max: bounds.c_sum_max,
                g_max: bounds.g_sum_max,
            },
        };
        Rho::NormBounds {
            bounds: nb,
            law,
            fraction,
            k_r,
        }
    }

    /// rho at one instant (`inputs.state` must come from the nominal task).
    pub fn evaluate(&self, inputs: &RhoInputs) -> f64 {
        let s = inputs.state;
        match *self {
            Rho::Paper70 { m_bar, k } => rho_paper70(
                m_bar,
                k,
                s.det_j,
                inputs.ydd_r.norm(),
                s.qd.norm(),
                inputs.yd_r.norm(),
            ),
            Rho::NormBounds {
                bounds,
                law,
                fraction,
                k_r,
            } => {
                let (a, w) = inputs.joint_reference();
                let scale = match law {
                    NominalLaw::Zero => 1.0 + fraction,
                    NominalLaw::Model => fraction,
                };
                let inner =
                    bounds.m_max * a.norm() + bounds.c_max * s.qd.norm() * w.norm() + bounds.g_max;
                scale * s.j_inv_norm() * inner + k_r
            }
            Rho::PerBody { law, fraction, k_r } => {
                let (a, w) = inputs.joint_reference();
                let mut sum = 0.0;
                for body in &s.bodies {
                    sum += s.j_inv.tr_mul(&s.body_torque(body, &a, &w)).norm();
                }
                let base = match law {
                    NominalLaw::Zero => s.j_inv.tr_mul(&(s.m * a + s.c * w + s.g)).norm(),
                    NominalLaw::Model => 0.0,
                };
                base + fraction * sum + k_r
            }
        }
    }
}

/// The part of rho that covers the plant's joint friction (`[robust.rho]`'s `viscous` and
/// `coulomb`), which the rigid-body terms of (32) do not: with |tau_f,i| <= b |qd_i| + c per
/// active joint, the task-space force it takes is J^-T tau_f, and
/// |J^-T tau_f| <= |J^-1| |tau_f| <= |J^-1| (b |qd| + sqrt(2) c) (the triangle inequality on
/// b |qd_i| + c over the two joints). Added to rho in every form.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrictionBound {
    /// b (N m s/rad): |viscous torque_i| <= b |qd_i|.
    pub viscous: f64,
    /// c (N m): |Coulomb torque_i| <= c.
    pub coulomb: f64,
}

impl FrictionBound {
    /// |J^-1| (b |qd| + sqrt(2) c) at the task state `st` (0 without friction).
    pub fn evaluate(&self, st: &TaskState) -> f64 {
        if self.viscous == 0.0 && self.coulomb == 0.0 {
            return 0.0;
        }
        st.j_inv_norm() * (self.viscous * st.qd.norm() + std::f64::consts::SQRT_2 * self.coulomb)
    }
}

/// An upper bound on lambda_max(H^-1 H-hat) = lambda_max(M^-1 M-hat) (the plant's inertia M,
/// the nominal M-hat: the quantity the sampled implicit law's stability depends on, see
/// [`crate::control::implicit`]) from the uncertainty model of the module docs, `None` when
/// that model bounds nothing:
///
/// - links scaled by `k_b` with `|k_b - 1| <= fraction`: `M = sum_b k_b M-hat_b >= (1 - f) M-hat`
///   in the Loewner order (each `M-hat_b` positive semi-definite), so `M^-1/2 M-hat M^-1/2 <=
///   I / (1 - f)` and the bound is `1 / (1 - f)` for `f < 1` (none for `f >= 1`: a link may
///   weigh nothing);
/// - `m_min I <= M` and `M-hat <= m_hat_max I` (given): `m_hat_max / m_min`.
///
/// The smaller of the two applies when both are given.
pub fn inertia_ratio_bound(fraction: f64, spectral: Option<(f64, f64)>) -> Option<f64> {
    let scaled = (0.0..1.0)
        .contains(&fraction)
        .then(|| 1.0 / (1.0 - fraction));
    let spectral = spectral
        .filter(|&(m_hat_max, m_min)| m_min > 0.0 && m_hat_max.is_finite())
        .map(|(m_hat_max, m_min)| m_hat_max / m_min);
    match (scaled, spectral) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

/// lambda_max(M^-1 M-hat) for symmetric positive definite `m` (the plant's) and `m_hat`: the
/// largest generalised eigenvalue, from `L^-1 M-hat L^-T` with `M = L L^T`. `None` if `m` is not
/// positive definite.
pub fn inertia_ratio(m: &Matrix2<f64>, m_hat: &Matrix2<f64>) -> Option<f64> {
    let l_inv = m.cholesky()?.l().try_inverse()?;
    let w = l_inv * m_hat * l_inv.transpose();
    let w = (w + w.transpose()) * 0.5;
    Some(w.symmetric_eigenvalues().max())
}

/// The true model uncertainty of (32), `|(H^ - H) ydd_r + (D^ - D) yd_r + (W^ - W)|`, from the
/// nominal state (`None`: `F^ = 0`) and the plant's state at the same `(q, qd)`.
pub fn model_uncertainty(
    nominal: Option<&TaskState>,
    plant: &TaskState,
    yd_r: &Vector2<f64>,
    ydd_r: &Vector2<f64>,
) -> f64 {
    let true_part = plant.h * ydd_r + plant.d * yd_r + plant.w;
    match nominal {
        Some(n) => (n.h * ydd_r + n.d * yd_r + n.w - true_part).norm(),
        None => true_part.norm(),
    }
}

/// How [`derive_bounds`] samples the active joints' range.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundsSampling {
    /// A regular grid with `per_joint` points per joint (ends included).
    Grid { per_joint: usize },
    /// Uniform random configurations (deterministic for a seed).
    Random { samples: usize, seed: u64 },
}

/// Options of [`derive_bounds`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DerivedBoundsOptions {
    pub sampling: BoundsSampling,
    /// Every sampled maximum is multiplied by `1 + margin` (default 0.1), to cover the
    /// configurations between samples.
    pub margin: f64,
    /// Sampling range per active joint; `None`: the joint limits cut to one turn.
    pub range: Option<[[f64; 2]; 2]>,
}

impl Default for DerivedBoundsOptions {
    fn default() -> Self {
        Self {
            sampling: BoundsSampling::Grid { per_joint: 61 },
            margin: 0.1,
            range: None,
        }
    }
}

/// Norm bounds of a planar task's joint-space dynamics derived from its URDF model (form 3 of
/// rho), for `iivs bounds`. All values include the margin.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DerivedBounds {
    pub robot: String,
    pub end_link: String,
    pub active: [String; 2],
    pub locked: Vec<(String, f64)>,
    /// The sampled range per active joint.
    pub range: [[f64; 2]; 2],
    pub sampling: BoundsSampling,
    pub samples: usize,
    pub margin: f64,
    /// `max |M(q)|` (largest eigenvalue) and, for information, `min` of the smallest one
    /// (the latter divided by the margin factor).
    pub m_max: f64,
    pub m_min: f64,
    /// `max sqrt(|C(q, e1)|^2 + |C(q, e2)|^2)`: `|C(q, qd)| <= c_max |qd|` for every `qd`.
    pub c_max: f64,
    /// `max |G(q)|`.
    pub g_max: f64,
    /// The same for the per-link sums: `sum_b |C_b(q, qd)| <= c_sum_max |qd|`,
    /// `sum_b |G_b(q)| <= g_sum_max`.
    pub c_sum_max: f64,
    pub g_sum_max: f64,
    /// Where the (unmargined) maxima of `|M|`, `C` and `|G|` were found.
    pub argmax_m: [f64; 2],
    pub argmax_c: [f64; 2],
    pub argmax_g: [f64; 2],
}

impl DerivedBounds {
    /// The plain bounds `|M| <= m_max`, `|C| <= c_max |qd|`, `|G| <= g_max`.
    pub fn norm_bounds(&self) -> NormBounds {
        NormBounds {
            m_max: self.m_max,
            c_max: self.c_max,
            g_max: self.g_max,
        }
    }
}

/// Samples the active joints' range and returns the norm bounds of the task's joint-space
/// dynamics, each multiplied by `1 + margin`.
///
/// `C(q, qd)` is linear in `qd`, so `|C(q, qd)| <= |qd| sqrt(|C(q, e1)|^2 + |C(q, e2)|^2)`
/// (Cauchy-Schwarz over the two columns): the bound in `qd` is exact, only `q` is sampled.
///
/// Each sample costs one evaluation of the task's M, C and G and of the per-link terms; the
/// samples are made one at a time, so memory does not grow with their number (the time does:
/// `iivs bounds --grid` and a scenario's `robust.rho.grid` cap the grid at 4e6 points).
///
/// A Ctrl-C is acted on within a row of the grid: the derivation stops with
/// [`TaskError::Interrupted`] once the flag of [`with_cancel`] (set around a run's build by
/// [`crate::sim::simulate_with`] from its `RunControl::cancel`) is set.
pub fn derive_bounds(
    task: &PlanarTask,
    options: &DerivedBoundsOptions,
) -> Result<DerivedBounds, TaskError> {
    if !(options.margin >= 0.0 && options.margin.is_finite()) {
        return Err(TaskError::InvalidOption(format!(
            "margin {} must be a finite number >= 0",
            options.margin
        )));
    }
    let range = sampled_range(task, options.range)?;
    let mut ws = task.workspace();
    let mut ext = Extremes::new();
    let mut samples = 0;
    let total = match options.sampling {
        BoundsSampling::Grid { per_joint } => per_joint.saturating_mul(per_joint),
        BoundsSampling::Random { samples, .. } => samples,
    };
    let cancel = CANCEL.with(|c| c.borrow().clone());
    for q in sample_configurations(options.sampling, range)? {
        // Every 1024 samples (about 3 ms): the flag costs nothing next to a sample.
        if samples % 1024 == 0 && cancel.as_ref().is_some_and(|c| c.load(Ordering::Relaxed)) {
            return Err(TaskError::Interrupted { samples, total });
        }
        ext.sample(task, &mut ws, &q)?;
        samples += 1;
    }
    let k = 1.0 + options.margin;
    Ok(DerivedBounds {
        robot: task.robot_name().to_string(),
        end_link: task.end_link().to_string(),
        active: task.active_joints().clone(),
        locked: task.locked_joints().to_vec(),
        range,
        sampling: options.sampling,
        samples,
        margin: options.margin,
        m_max: ext.m_max * k,
        m_min: ext.m_min / k,
        c_max: ext.c_max * k,
        g_max: ext.g_max * k,
        c_sum_max: ext.cs_max * k,
        g_sum_max: ext.gs_max * k,
        argmax_m: ext.argmax_m,
        argmax_c: ext.argmax_c,
        argmax_g: ext.argmax_g,
    })
}

std::thread_local! {
    /// The cancel flag [`derive_bounds`] polls on this thread (see [`with_cancel`]).
    static CANCEL: std::cell::RefCell<Option<Arc<AtomicBool>>> = const { std::cell::RefCell::new(None) };
}

/// Runs `f` (a run's build, which may derive bounds over a grid of millions of points) so that
/// [`derive_bounds`] on this thread stops with [`TaskError::Interrupted`] once `cancel` is set.
/// The caller's flag is a borrowed one: a watcher thread copies it into a shared flag every
/// 10 ms while `f` runs (nothing is started without a flag), and is woken when `f` returns, so
/// a short `f` (a sweep's run) waits for no poll.
pub fn with_cancel<R>(cancel: Option<&AtomicBool>, f: impl FnOnce() -> R) -> R {
    let Some(flag) = cancel else {
        return f();
    };
    let shared = Arc::new(AtomicBool::new(flag.load(Ordering::SeqCst)));
    let done = AtomicBool::new(false);
    std::thread::scope(|scope| {
        let watcher = scope.spawn(|| {
            while !done.load(Ordering::SeqCst) {
                if flag.load(Ordering::SeqCst) {
                    shared.store(true, Ordering::SeqCst);
                    return;
                }
                std::thread::park_timeout(std::time::Duration::from_millis(10));
            }
        });
        let before = CANCEL.with(|c| c.replace(Some(shared.clone())));
        // Restored and the watcher stopped (woken at once) even if `f` panics.
        struct Restore<'a>(Option<Arc<AtomicBool>>, &'a AtomicBool, std::thread::Thread);
        impl Drop for Restore<'_> {
            fn drop(&mut self) {
                CANCEL.with(|c| *c.borrow_mut() = self.0.take());
                self.1.store(true, Ordering::SeqCst);
                self.2.unpark();
            }
        }
        let _restore = Restore(before, &done, watcher.thread().clone());
        f()
    })
}

/// The sampled range of the active joints: the given one (finite, lower <= upper), else the
/// joints' ranges (limits, cut to one turn).
fn sampled_range(
    task: &PlanarTask,
    given: Option<[[f64; 2]; 2]>,
) -> Result<[[f64; 2]; 2], TaskError> {
    match given {
        Some(r) => {
            // The width finite too: an overflowing one makes the grid NaN and random draws panic.
            if !r.iter().all(|[lo, hi]| lo <= hi && (hi - lo).is_finite()) {
                return Err(TaskError::InvalidOption(format!(
                    "bad range {r:?}: each must be lower <= upper with a finite width"
                )));
            }
            Ok(r)
        }
        None => {
            let (a, b) = (task.joint_range(0)?, task.joint_range(1)?);
            Ok([[a.0, a.1], [b.0, b.1]])
        }
    }
}

/// The configurations sampled over `range`: a grid (row by row of the first joint) or seeded
/// uniform random draws, made one at a time, so that memory stays constant however many are
/// asked for (their number is the caller's time budget; the CLI and the scenario cap it).
fn sample_configurations(
    sampling: BoundsSampling,
    range: [[f64; 2]; 2],
) -> Result<Box<dyn Iterator<Item = [f64; 2]>>, TaskError> {
    match sampling {
        BoundsSampling::Grid { per_joint } => {
            if per_joint < 2 {
                return Err(TaskError::InvalidOption(
                    "grid needs >= 2 points per joint".into(),
                ));
            }
            let at = move |k: usize, r: [f64; 2]| {
                r[0] + (r[1] - r[0]) * k as f64 / (per_joint - 1) as f64
            };
            Ok(Box::new((0..per_joint).flat_map(move |a| {
                (0..per_joint).map(move |b| [at(a, range[0]), at(b, range[1])])
            })))
        }
        BoundsSampling::Random { samples, seed } => {
            if samples == 0 {
                return Err(TaskError::InvalidOption(
                    "random sampling needs >= 1 sample".into(),
                ));
            }
            let mut rng = SplitMix64(seed);
            Ok(Box::new((0..samples).map(move |_| {
                [rng.uniform(range[0]), rng.uniform(range[1])]
            })))
        }
    }
}

/// SplitMix64 (Steele, Lea and Flood, "Fast splittable pseudorandom number generators",
/// OOPSLA 2014): a 64-bit counter advanced by the golden-ratio increment and mixed. Enough for
/// spreading samples over a box, and it keeps the lean library free of a random-number crate.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `[r[0], r[1]]` (53 random bits; the upper end is reached only by rounding).
    fn uniform(&mut self, r: [f64; 2]) -> f64 {
        let u = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        (r[0] + (r[1] - r[0]) * u).clamp(r[0], r[1])
    }
}

/// The extremes of the sampled norms (before the margin) and where the maxima occur.
struct Extremes {
    m_max: f64,
    m_min: f64,
    c_max: f64,
    g_max: f64,
    /// Of the per-link sums `sum_b |C_b(q, .)|` and `sum_b |G_b|`.
    cs_max: f64,
    gs_max: f64,
    argmax_m: [f64; 2],
    argmax_c: [f64; 2],
    argmax_g: [f64; 2],
}

impl Extremes {
    fn new() -> Self {
        Self {
            m_max: 0.0,
            m_min: f64::INFINITY,
            c_max: 0.0,
            g_max: 0.0,
            cs_max: 0.0,
            gs_max: 0.0,
            argmax_m: [0.0; 2],
            argmax_c: [0.0; 2],
            argmax_g: [0.0; 2],
        }
    }

    /// Evaluates the dynamics at `q` with `qd = e1`, then `e2` (the two columns of `C`), and
    /// takes in the norms; `M` and `G` come from the first evaluation.
    fn sample(
        &mut self,
        task: &PlanarTask,
        ws: &mut TaskWorkspace,
        q: &[f64; 2],
    ) -> Result<(), TaskError> {
        let q = Vector2::new(q[0], q[1]);
        let mut c_cols = [0.0; 2];
        let mut cs_cols = [0.0; 2];
        for (i, e) in [Vector2::x(), Vector2::y()].iter().enumerate() {
            task.joint_dynamics(ws, &q, e, i == 0)?;
            let st = &ws.state;
            c_cols[i] = singular_values(&st.c).0;
            let mut gs = 0.0;
            for b in &st.bodies {
                let (_, cb, gb) = st.body_matrices(b);
                cs_cols[i] += singular_values(&cb).0;
                gs += gb.norm();
            }
            if i == 0 {
                self.take_mass_and_gravity(st, &q, gs)?;
            }
        }
        let c = c_cols[0].hypot(c_cols[1]);
        let cs = cs_cols[0].hypot(cs_cols[1]);
        for (quantity, x) in [("|C(q, .)|", c), ("the per-link sum of |C_b(q, .)|", cs)] {
            if !x.is_finite() {
                return Err(TaskError::NonFiniteSample {
                    quantity,
                    q: [q[0], q[1]],
                });
            }
        }
        if c > self.c_max {
            self.c_max = c;
            self.argmax_c = [q[0], q[1]];
        }
        self.cs_max = self.cs_max.max(cs);
        Ok(())
    }

    /// The extremes of `M`'s eigenvalues, `|G|` and the per-link sum `gs = sum_b |G_b|` at `q`.
    fn take_mass_and_gravity(
        &mut self,
        st: &TaskState,
        q: &Vector2<f64>,
        gs: f64,
    ) -> Result<(), TaskError> {
        let m: Matrix2<f64> = st.m;
        let g = st.g.norm();
        // A NaN would fail every comparison below and silently drop out of the maxima.
        for (quantity, finite) in [
            ("M(q)", m.iter().all(|x| x.is_finite())),
            ("|G(q)|", g.is_finite()),
            ("the per-link sum of |G_b(q)|", gs.is_finite()),
        ] {
            if !finite {
                return Err(TaskError::NonFiniteSample {
                    quantity,
                    q: [q[0], q[1]],
                });
            }
        }
        let eig = m.symmetric_eigenvalues();
        if eig.max() > self.m_max {
            self.m_max = eig.max();
            self.argmax_m = [q[0], q[1]];
        }
        self.m_min = self.m_min.min(eig.min());
        if g > self.g_max {
            self.g_max = g;
            self.argmax_g = [q[0], q[1]];
        }
        self.gs_max = self.gs_max.max(gs);
        Ok(())
    }
}

#[cfg(test)]
mod rng_tests {
    use super::SplitMix64;

    #[test]
    fn splitmix64_matches_the_published_sequence_and_is_uniform() {
        // The first outputs for seed 0 of the reference C implementation (Vigna's splitmix64.c).
        let mut g = SplitMix64(0);
        assert_eq!(g.next_u64(), 0xe220_a839_7b1d_cdaf);
        assert_eq!(g.next_u64(), 0x6e78_9e6a_a1b9_65f4);
        assert_eq!(g.next_u64(), 0x06c4_5d18_8009_454f);
        // Mean 1/2 and variance 1/12 of U(0, 1) within 4 standard errors over 1e5 draws.
        let n = 100_000;
        let mut g = SplitMix64(7);
        let u: Vec<f64> = (0..n).map(|_| g.uniform([-1.0, 3.0])).collect();
        assert!(u.iter().all(|x| (-1.0..=3.0).contains(x)));
        let mean = u.iter().sum::<f64>() / n as f64;
        let var = u.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(
            (mean - 1.0).abs() < 4.0 * (16.0 / 12.0 / n as f64).sqrt(),
            "{mean}"
        );
        assert!((var - 16.0 / 12.0).abs() < 0.02, "{var}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn random_psd(rng: &mut SplitMix64) -> Matrix2<f64> {
        let v = Vector2::new(rng.uniform([-1.0, 1.0]), rng.uniform([-1.0, 1.0]));
        let w = Vector2::new(rng.uniform([-1.0, 1.0]), rng.uniform([-1.0, 1.0]));
        v * v.transpose() + w * w.transpose() * rng.uniform([0.0, 1.0])
    }

    /// (70) written out: M-bar / det(J)^2 [ |ydd_r| + (1 + 1 / |det J|) |qd| |yd_r| + k ], at
    /// numbers whose value is exact in binary (det J = -0.5: 80 (2 + 3 * 12 + 0.5) = 3080): a
    /// rho halved or doubled, |det J| for det J^2, or a sign-sensitive det J is caught.
    #[test]
    fn rho_70_is_the_printed_formula() {
        assert_eq!(rho_paper70(20.0, 0.5, -0.5, 2.0, 3.0, 4.0), 3080.0);
        assert_eq!(rho_paper70(20.0, 0.5, 0.5, 2.0, 3.0, 4.0), 3080.0);
        // det J = 2: 5 (1 + 1.5 * 1 + 0) = 12.5.
        assert_eq!(rho_paper70(20.0, 0.0, 2.0, 1.0, 1.0, 1.0), 12.5);
    }

    /// Links scaled by k_b within 1 +- f: lambda_max(M^-1 M-hat) <= 1 / (1 - f), reached when
    /// every link is at 1 - f; inertia_ratio against the roots of det(M-hat - r M) = 0.
    #[test]
    fn inertia_ratio_is_bounded_by_the_scaled_link_model() {
        let mut rng = SplitMix64(5);
        for _ in 0..5000 {
            let f = rng.uniform([0.0, 0.95]);
            let parts: Vec<Matrix2<f64>> = (0..3).map(|_| random_psd(&mut rng)).collect();
            let m_hat: Matrix2<f64> = parts.iter().sum();
            let m: Matrix2<f64> = parts
                .iter()
                .map(|p| p * rng.uniform([1.0 - f, 1.0 + f]))
                .sum();
            let r = inertia_ratio(&m, &m_hat).unwrap();
            let (a2, a0) = (m.determinant(), m_hat.determinant());
            let a1 = m_hat[(0, 0)] * m[(1, 1)] + m[(0, 0)] * m_hat[(1, 1)]
                - 2.0 * m_hat[(0, 1)] * m[(0, 1)];
            let root = (a1 + (a1 * a1 - 4.0 * a2 * a0).max(0.0).sqrt()) / (2.0 * a2);
            assert_relative_eq!(r, root, max_relative = 1e-7);
            let bound = inertia_ratio_bound(f, None).unwrap();
            assert!(r <= bound * (1.0 + 1e-12), "f {f}: {r} > {bound}");
            let lightest: Matrix2<f64> = parts.iter().map(|p| p * (1.0 - f)).sum();
            assert_relative_eq!(
                inertia_ratio(&lightest, &m_hat).unwrap(),
                bound,
                max_relative = 1e-9
            );
            // The spectral form: lambda_max(M-hat) / lambda_min(M) bounds it too.
            let (hat_max, m_min) = (
                m_hat.symmetric_eigenvalues().max(),
                m.symmetric_eigenvalues().min(),
            );
            let spectral = inertia_ratio_bound(1.0, Some((hat_max, m_min))).unwrap();
            assert!(r <= spectral * (1.0 + 1e-9));
        }
        assert_eq!(inertia_ratio_bound(1.0, None), None);
        assert_eq!(inertia_ratio_bound(0.5, Some((3.0, 1.0))), Some(2.0));
        assert_eq!(inertia_ratio_bound(0.0, Some((3.0, 1.0))), Some(1.0));
        assert!(inertia_ratio(&Matrix2::new(1.0, 0.0, 0.0, -1.0), &Matrix2::identity()).is_none());
    }
}
