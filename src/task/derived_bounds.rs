//! Norm bounds of a planar task's joint-space dynamics derived from its URDF model by sampling
//! the active joints' range (form 3 of rho, [`super::Rho::derived`]; `iivs bounds`): for two
//! joints ([`derive_bounds`], the model (25)) and for k joints ([`derive_redundant_bounds`],
//! the redundant task of issue 37, whose rho is `control::RedundantRho`).
//!
//! `C(q, qd)` is linear in `qd`, so `|C(q, qd)| <= |qd| sqrt(sum_i |C(q, e_i)|^2)`
//! (Cauchy-Schwarz over the k columns): the bound in `qd` is exact, only `q` is sampled. The
//! per-link sums (`sum_b |C_b(q, .)|`, `sum_b |G_b(q)|`) are what a plant whose links are
//! each scaled by its own factor needs (see [`super::uncertainty`]).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use nalgebra::{DMatrix, DVector, Vector2};
use serde::{Deserialize, Serialize};

use super::planar::{singular_values, PlanarTask, TaskState, TaskWorkspace};
use super::redundant::{RedundantTask, RedundantWorkspace};
use super::TaskError;

/// How [`derive_bounds`] samples the active joints' range: a grid of `per_joint^k` points
/// or random draws.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundsSampling {
    /// A regular grid with `per_joint` points per joint (ends included).
    Grid { per_joint: usize },
    /// Uniform random configurations (deterministic for a seed).
    Random { samples: usize, seed: u64 },
}

/// Options of [`derive_bounds`] and [`derive_redundant_bounds`].
#[derive(Clone, Debug, PartialEq)]
pub struct DerivedBoundsOptions {
    pub sampling: BoundsSampling,
    /// Every sampled maximum is multiplied by `1 + margin` (default 0.1), to cover the
    /// configurations between samples.
    pub margin: f64,
    /// Sampling range per active joint (one `[lower, upper]` each); `None`: the joint limits
    /// cut to one turn.
    pub range: Option<Vec<[f64; 2]>>,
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
/// rho), for `iivs bounds`, two joints or k. All values include the margin.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DerivedBounds {
    pub robot: String,
    pub end_link: String,
    /// The active joints, root first (two, or k for a redundant task).
    pub active: Vec<String>,
    pub locked: Vec<(String, f64)>,
    /// The sampled range per active joint.
    pub range: Vec<[f64; 2]>,
    pub sampling: BoundsSampling,
    pub samples: usize,
    pub margin: f64,
    /// `max |M(q)|` (largest eigenvalue) and `min` of the smallest one (divided by the margin
    /// factor: a lower bound where the maxima are upper ones).
    pub m_max: f64,
    pub m_min: f64,
    /// `max sqrt(sum_i |C(q, e_i)|^2)`: `|C(q, qd)| <= c_max |qd|` for every `qd`.
    pub c_max: f64,
    /// `max |G(q)|`.
    pub g_max: f64,
    /// The same for the per-link sums: `sum_b |C_b(q, qd)| <= c_sum_max |qd|`,
    /// `sum_b |G_b(q)| <= g_sum_max`.
    pub c_sum_max: f64,
    pub g_sum_max: f64,
    /// Where the (unmargined) maxima of `|M|`, `C` and `|G|` were found.
    pub argmax_m: Vec<f64>,
    pub argmax_c: Vec<f64>,
    pub argmax_g: Vec<f64>,
}

/// The norms of one sample (before the margin): what [`Extremes`] keeps the extremes of.
struct SampleNorms {
    /// The largest and smallest eigenvalues of `M(q)`.
    m_eig: (f64, f64),
    /// `sqrt(sum_i |C(q, e_i)|^2)` and its per-link sum `sqrt(sum_i (sum_b |C_b(q, e_i)|)^2)`.
    c: f64,
    c_sum: f64,
    /// `|G(q)|` and `sum_b |G_b(q)|`.
    g: f64,
    g_sum: f64,
}

/// What the task kinds share: the task's names and the norms at one configuration.
trait Sampled {
    type Workspace;
    fn k(&self) -> usize;
    fn names(&self) -> (String, String, Vec<String>, Vec<(String, f64)>);
    fn joint_range(&self, i: usize) -> Result<(f64, f64), TaskError>;
    fn workspace(&self) -> Self::Workspace;
    fn norms(&self, ws: &mut Self::Workspace, q: &[f64]) -> Result<SampleNorms, TaskError>;
}

/// Samples the active joints' range of a two-joint task and returns the norm bounds of its
/// joint-space dynamics, each multiplied by `1 + margin` (see the module docs).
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
    derive(task, options)
}

/// [`derive_bounds`] for a redundant task of k joints: `M` is k x k, `C(q, .)` has k columns
/// (k evaluations of the Coriolis matrix per sample), the per-link terms are those of
/// [`super::LinkTerms`]. A grid has `per_joint^k` points: the caller keeps it within its time
/// budget (`iivs bounds` and `robust.rho.grid` cap it at 4e6; random sampling suits k > 3).
pub fn derive_redundant_bounds(
    task: &RedundantTask,
    options: &DerivedBoundsOptions,
) -> Result<DerivedBounds, TaskError> {
    derive(task, options)
}

fn derive<T: Sampled>(
    task: &T,
    options: &DerivedBoundsOptions,
) -> Result<DerivedBounds, TaskError> {
    if !(options.margin >= 0.0 && options.margin.is_finite()) {
        return Err(TaskError::InvalidOption(format!(
            "margin {} must be a finite number >= 0",
            options.margin
        )));
    }
    let range = sampled_range(task, options.range.as_deref())?;
    let total = sample_count(options.sampling, range.len());
    let mut ws = task.workspace();
    let mut ext = Extremes::new(range.len());
    let mut samples = 0;
    let cancel = CANCEL.with(|c| c.borrow().clone());
    let mut configurations = Configurations::new(options.sampling, range.clone())?;
    let mut q = vec![0.0; range.len()];
    while configurations.next_into(&mut q) {
        // Every 1024 samples (about 3 ms): the flag costs nothing next to a sample.
        if samples % 1024 == 0 && cancel.as_ref().is_some_and(|c| c.load(Ordering::Relaxed)) {
            return Err(TaskError::Interrupted { samples, total });
        }
        let norms = task.norms(&mut ws, &q)?;
        ext.take(&q, &norms)?;
        samples += 1;
    }
    let k = 1.0 + options.margin;
    let (robot, end_link, active, locked) = task.names();
    Ok(DerivedBounds {
        robot,
        end_link,
        active,
        locked,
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

/// The number of configurations a sampling makes over k joints (saturating).
pub fn sample_count(sampling: BoundsSampling, k: usize) -> usize {
    match sampling {
        BoundsSampling::Grid { per_joint } => {
            (0..k).fold(1usize, |n, _| n.saturating_mul(per_joint))
        }
        BoundsSampling::Random { samples, .. } => samples,
    }
}

impl Sampled for PlanarTask {
    type Workspace = TaskWorkspace;
    fn k(&self) -> usize {
        2
    }
    fn names(&self) -> (String, String, Vec<String>, Vec<(String, f64)>) {
        (
            self.robot_name().to_string(),
            self.end_link().to_string(),
            self.active_joints().to_vec(),
            self.locked_joints().to_vec(),
        )
    }
    fn joint_range(&self, i: usize) -> Result<(f64, f64), TaskError> {
        PlanarTask::joint_range(self, i)
    }
    fn workspace(&self) -> TaskWorkspace {
        PlanarTask::workspace(self)
    }

    /// Evaluates the dynamics at `q` with `qd = e1`, then `e2` (the two columns of `C`);
    /// `M` and `G` come from the first evaluation.
    fn norms(&self, ws: &mut TaskWorkspace, q: &[f64]) -> Result<SampleNorms, TaskError> {
        let q = Vector2::new(q[0], q[1]);
        let (mut c_cols, mut cs_cols) = ([0.0; 2], [0.0; 2]);
        let (mut m_eig, mut g, mut g_sum) = ((0.0, 0.0), 0.0, 0.0);
        for (i, e) in [Vector2::x(), Vector2::y()].iter().enumerate() {
            self.joint_dynamics(ws, &q, e, i == 0)?;
            let st: &TaskState = &ws.state;
            c_cols[i] = singular_values(&st.c).0;
            for b in &st.bodies {
                let (_, cb, gb) = st.body_matrices(b);
                cs_cols[i] += singular_values(&cb).0;
                if i == 0 {
                    g_sum += gb.norm();
                }
            }
            if i == 0 {
                let eig = st.m.symmetric_eigenvalues();
                // NaN entries give NaN eigenvalues, which Extremes::take refuses.
                m_eig = if st.m.iter().all(|x| x.is_finite()) {
                    (eig.max(), eig.min())
                } else {
                    (f64::NAN, f64::NAN)
                };
                g = st.g.norm();
            }
        }
        Ok(SampleNorms {
            m_eig,
            c: c_cols[0].hypot(c_cols[1]),
            c_sum: cs_cols[0].hypot(cs_cols[1]),
            g,
            g_sum,
        })
    }
}

impl Sampled for RedundantTask {
    type Workspace = RedundantWorkspace;
    fn k(&self) -> usize {
        RedundantTask::k(self)
    }
    fn names(&self) -> (String, String, Vec<String>, Vec<(String, f64)>) {
        (
            self.model().name.clone(),
            self.end_link().to_string(),
            self.active_joints().to_vec(),
            self.locked_joints().to_vec(),
        )
    }
    fn joint_range(&self, i: usize) -> Result<(f64, f64), TaskError> {
        RedundantTask::joint_range(self, i)
    }
    fn workspace(&self) -> RedundantWorkspace {
        RedundantTask::workspace(self)
    }

    /// Evaluates the joint dynamics at `q` with `qd = e_i` for each of the k columns of `C`;
    /// `M` and `G` come from the first evaluation.
    fn norms(&self, ws: &mut RedundantWorkspace, q: &[f64]) -> Result<SampleNorms, TaskError> {
        let k = Sampled::k(self);
        let q = DVector::from_column_slice(q);
        let (mut c2, mut cs2) = (0.0, 0.0);
        let (mut m_eig, mut g, mut g_sum) = ((0.0, 0.0), 0.0, 0.0);
        for i in 0..k {
            let e = DVector::from_fn(k, |r, _| if r == i { 1.0 } else { 0.0 });
            self.joint_dynamics(ws, &q, &e)?;
            let st = &ws.state;
            c2 += spectral_norm(&st.c).powi(2);
            let mut cs = 0.0;
            for b in 0..st.links.len() {
                let (_, cb, gb) = st.links.matrices(b);
                cs += spectral_norm(&cb);
                if i == 0 {
                    g_sum += gb.norm();
                }
            }
            cs2 += cs * cs;
            if i == 0 {
                m_eig = if st.m.iter().all(|x| x.is_finite()) {
                    let eig = st.m.clone().symmetric_eigenvalues();
                    (eig.max(), eig.min())
                } else {
                    (f64::NAN, f64::NAN)
                };
                g = st.g.norm();
            }
        }
        Ok(SampleNorms {
            m_eig,
            c: c2.sqrt(),
            c_sum: cs2.sqrt(),
            g,
            g_sum,
        })
    }
}

/// The spectral norm of a square matrix (NaN if it has a non-finite entry).
fn spectral_norm(a: &DMatrix<f64>) -> f64 {
    if !a.iter().all(|x| x.is_finite()) {
        return f64::NAN;
    }
    a.clone().singular_values().max()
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

/// The sampled range of the active joints: the given one (one finite `lower <= upper` per
/// joint), else the joints' ranges (limits, cut to one turn).
fn sampled_range<T: Sampled>(
    task: &T,
    given: Option<&[[f64; 2]]>,
) -> Result<Vec<[f64; 2]>, TaskError> {
    match given {
        Some(r) => {
            if r.len() != task.k() {
                return Err(TaskError::InvalidOption(format!(
                    "bad range {r:?}: one [lower, upper] per active joint ({}), got {}",
                    task.k(),
                    r.len()
                )));
            }
            // The width finite too: an overflowing one makes the grid NaN and random draws panic.
            if !r.iter().all(|[lo, hi]| lo <= hi && (hi - lo).is_finite()) {
                return Err(TaskError::InvalidOption(format!(
                    "bad range {r:?}: each must be lower <= upper with a finite width"
                )));
            }
            Ok(r.to_vec())
        }
        None => (0..task.k())
            .map(|i| task.joint_range(i).map(|(a, b)| [a, b]))
            .collect(),
    }
}

/// The configurations sampled over `range` (k joints): a grid (the last joint fastest) or
/// seeded uniform random draws, made one at a time into the caller's buffer, so that neither
/// memory nor allocations grow with their number (their number is the caller's time budget;
/// the CLI and the scenario cap it).
struct Configurations {
    sampling: BoundsSampling,
    range: Vec<[f64; 2]>,
    next: usize,
    total: usize,
    rng: SplitMix64,
}

impl Configurations {
    fn new(sampling: BoundsSampling, range: Vec<[f64; 2]>) -> Result<Self, TaskError> {
        let seed = match sampling {
            BoundsSampling::Grid { per_joint } if per_joint < 2 => {
                return Err(TaskError::InvalidOption(
                    "grid needs >= 2 points per joint".into(),
                ))
            }
            BoundsSampling::Random { samples: 0, .. } => {
                return Err(TaskError::InvalidOption(
                    "random sampling needs >= 1 sample".into(),
                ))
            }
            BoundsSampling::Random { seed, .. } => seed,
            BoundsSampling::Grid { .. } => 0,
        };
        Ok(Self {
            total: sample_count(sampling, range.len()),
            sampling,
            range,
            next: 0,
            rng: SplitMix64(seed),
        })
    }

    /// The next configuration into `q` (k long); false when all have been made.
    fn next_into(&mut self, q: &mut [f64]) -> bool {
        if self.next >= self.total {
            return false;
        }
        match self.sampling {
            BoundsSampling::Grid { per_joint } => {
                let mut n = self.next;
                for j in (0..q.len()).rev() {
                    let [lo, hi] = self.range[j];
                    q[j] = lo + (hi - lo) * (n % per_joint) as f64 / (per_joint - 1) as f64;
                    n /= per_joint;
                }
            }
            BoundsSampling::Random { .. } => {
                for (x, &r) in q.iter_mut().zip(&self.range) {
                    *x = self.rng.uniform(r);
                }
            }
        }
        self.next += 1;
        true
    }
}

/// SplitMix64 (Steele, Lea and Flood, "Fast splittable pseudorandom number generators",
/// OOPSLA 2014): a 64-bit counter advanced by the golden-ratio increment and mixed. Enough for
/// spreading samples over a box, and it keeps the lean library free of a random-number crate.
pub(super) struct SplitMix64(pub(super) u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `[r[0], r[1]]` (53 random bits; the upper end is reached only by rounding).
    pub(super) fn uniform(&mut self, r: [f64; 2]) -> f64 {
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
    argmax_m: Vec<f64>,
    argmax_c: Vec<f64>,
    argmax_g: Vec<f64>,
}

impl Extremes {
    fn new(k: usize) -> Self {
        Self {
            m_max: 0.0,
            m_min: f64::INFINITY,
            c_max: 0.0,
            g_max: 0.0,
            cs_max: 0.0,
            gs_max: 0.0,
            argmax_m: vec![0.0; k],
            argmax_c: vec![0.0; k],
            argmax_g: vec![0.0; k],
        }
    }

    /// Takes in one sample's norms at `q`; a non-finite one is refused, since a NaN would
    /// fail every comparison and silently drop out of the maxima.
    fn take(&mut self, q: &[f64], n: &SampleNorms) -> Result<(), TaskError> {
        for (quantity, x) in [
            ("M(q)", n.m_eig.0 + n.m_eig.1),
            ("|C(q, .)|", n.c),
            ("the per-link sum of |C_b(q, .)|", n.c_sum),
            ("|G(q)|", n.g),
            ("the per-link sum of |G_b(q)|", n.g_sum),
        ] {
            if !x.is_finite() {
                return Err(TaskError::NonFiniteSample {
                    quantity,
                    q: q.to_vec(),
                });
            }
        }
        if n.m_eig.0 > self.m_max {
            self.m_max = n.m_eig.0;
            self.argmax_m.copy_from_slice(q);
        }
        self.m_min = self.m_min.min(n.m_eig.1);
        if n.c > self.c_max {
            self.c_max = n.c;
            self.argmax_c.copy_from_slice(q);
        }
        if n.g > self.g_max {
            self.g_max = n.g;
            self.argmax_g.copy_from_slice(q);
        }
        self.cs_max = self.cs_max.max(n.c_sum);
        self.gs_max = self.gs_max.max(n.g_sum);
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
