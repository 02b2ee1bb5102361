//! A small ODE library at the bottom of the crate, separate from the systems it integrates (it
//! imports nothing else of the crate; control and the simulator both use it): RODAS4 (the
//! default for the continuous closed loop, [`rodas4`]), Shampine's Rosenbrock 2(3)
//! ([`rosenbrock23`]), Dormand-Prince 5(4) with error control ([`dopri5`]) and classical RK4
//! ([`rk4`]: [`rk4_step`] is the crate's one RK4 step), all behind the [`Integrator`]
//! interface; [`Method`] is the one place that chooses among them by [`IntegratorKind`].

/// The [`Integrator`] interface of a method whose inherent `advance(&mut t, y, t_end, f)`
/// takes the time from its caller: the time is kept in the method's field `t`.
macro_rules! stepping_integrator {
    ($name:ident) => {
        impl<const N: usize> $name<N> {
            /// The same integrator starting at `t0` (for [`Integrator::advance_to`]).
            pub fn starting_at(mut self, t0: f64) -> Self {
                self.t = t0;
                self
            }
        }

        impl<const N: usize> Integrator<N> for $name<N> {
            fn advance_to<E: From<StepUnderflow>>(
                &mut self,
                t_end: f64,
                y: &mut [f64; N],
                f: &mut impl FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
            ) -> Result<(), E> {
                let mut t = self.t;
                let r = self.advance(&mut t, y, t_end, f);
                self.t = t;
                r
            }

            fn stats(&self) -> Stats {
                self.stats
            }
        }
    };
}
pub(crate) use stepping_integrator;

pub mod dopri5;
pub mod rk4;
pub mod rodas4;
pub mod rosenbrock23;

pub use dopri5::Dopri5;
pub use rk4::{rk4_advance, rk4_step, Rk4};
pub use rodas4::{Rodas4, StepUnderflow};
pub use rosenbrock23::Rosenbrock23;

/// Counters of one integration.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct Stats {
    pub accepted: u64,
    pub rejected: u64,
    pub evaluations: u64,
    pub min_step: f64,
    pub max_step: f64,
}

impl Stats {
    /// Adds the counters of another integration (a restart of the same run).
    pub fn merge(&mut self, o: &Stats) {
        self.accepted += o.accepted;
        self.rejected += o.rejected;
        self.evaluations += o.evaluations;
        self.min_step = self.min_step.min(o.min_step);
        self.max_step = self.max_step.max(o.max_step);
    }

    /// Counts an accepted step of size `h`.
    pub(crate) fn accept(&mut self, h: f64) {
        self.accepted += 1;
        self.min_step = self.min_step.min(h);
        self.max_step = self.max_step.max(h);
    }
}

/// The step an adaptive method tries from `t` towards `t_end` with proposed size `h`, and
/// whether it lands on `t_end` (a step within rounding of the rest takes all of it).
pub(crate) fn landing_step(h: f64, t: f64, t_end: f64) -> (f64, bool) {
    let remaining = t_end - t;
    if h >= remaining * (1.0 - 1e-12) {
        (remaining, true)
    } else {
        (h, false)
    }
}

/// Error-control settings of the adaptive methods.
#[derive(Clone, Copy, Debug)]
pub struct Tolerances {
    pub rtol: f64,
    pub atol: f64,
    pub max_step: f64,
}

/// An integrator of y' = f(t, y) over `N` numbers.
pub trait Integrator<const N: usize> {
    /// Advances the solution to exactly `t_end`. `y` holds the solution at the integrator's
    /// time on entry (methods that keep their own copy ignore it) and at `t_end` on return. A
    /// failure of `f` is returned with the integrator at its last accepted step.
    fn advance_to<E: From<StepUnderflow>>(
        &mut self,
        t_end: f64,
        y: &mut [f64; N],
        f: &mut impl FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    ) -> Result<(), E>;

    /// The counters so far.
    fn stats(&self) -> Stats;
}

/// Which method (the scenario's `sim.integrator`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IntegratorKind {
    /// [`Rodas4`], stiffly accurate with dense output.
    #[default]
    Rodas4,
    /// [`Rosenbrock23`].
    Rosenbrock23,
    /// [`Dopri5`].
    Dopri5,
    /// [`Rk4`] with a fixed step.
    Rk4,
}

impl IntegratorKind {
    /// Every method, the default first (the key reference lists `sim.integrator` from it).
    pub const ALL: [IntegratorKind; 4] = [
        IntegratorKind::Rodas4,
        IntegratorKind::Rosenbrock23,
        IntegratorKind::Dopri5,
        IntegratorKind::Rk4,
    ];

    /// What it is, for the key reference.
    pub fn about(&self) -> &'static str {
        match self {
            IntegratorKind::Rodas4 => "the default: stiffly accurate Rosenbrock 4(3) with dense output, for the stiff boundary layer",
            IntegratorKind::Rosenbrock23 => "Rosenbrock 2(3), stepping to every output time",
            IntegratorKind::Dopri5 => "explicit, error-controlled",
            IntegratorKind::Rk4 => "fixed step `step`",
        }
    }

    /// The name in scenario files.
    pub fn name(&self) -> &'static str {
        match self {
            IntegratorKind::Rodas4 => "rodas4",
            IntegratorKind::Rosenbrock23 => "rosenbrock23",
            IntegratorKind::Dopri5 => "dopri5",
            IntegratorKind::Rk4 => "rk4",
        }
    }
}

/// Any of the methods, chosen by kind: the one place that matches on [`IntegratorKind`].
pub enum Method<const N: usize> {
    Rodas4(Box<Rodas4<N>>),
    Rosenbrock23(Box<Rosenbrock23<N>>),
    Dopri5(Box<Dopri5<N>>),
    Rk4(Rk4<N>),
}

impl<const N: usize> Method<N> {
    /// A fresh integrator at `(t0, y0)`: `first_step` for the adaptive methods, `rk4_step` the
    /// fixed step of RK4; `frozen` marks states nothing depends on (RODAS4's Jacobian skips
    /// them).
    pub fn new(
        kind: IntegratorKind,
        t0: f64,
        y0: &[f64; N],
        tol: Tolerances,
        first_step: f64,
        rk4_step: f64,
        frozen: [bool; N],
    ) -> Self {
        match kind {
            IntegratorKind::Rodas4 => {
                let mut r = Rodas4::new(t0, *y0, tol, first_step);
                r.frozen = frozen;
                Method::Rodas4(Box::new(r))
            }
            IntegratorKind::Rosenbrock23 => {
                Method::Rosenbrock23(Box::new(Rosenbrock23::new(tol, first_step).starting_at(t0)))
            }
            IntegratorKind::Dopri5 => {
                Method::Dopri5(Box::new(Dopri5::new(tol, first_step).starting_at(t0)))
            }
            IntegratorKind::Rk4 => Method::Rk4(Rk4::new(t0, rk4_step)),
        }
    }
}

impl<const N: usize> Integrator<N> for Method<N> {
    fn advance_to<E: From<StepUnderflow>>(
        &mut self,
        t_end: f64,
        y: &mut [f64; N],
        f: &mut impl FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    ) -> Result<(), E> {
        match self {
            Method::Rodas4(m) => m.advance_to(t_end, y, f),
            Method::Rosenbrock23(m) => m.advance_to(t_end, y, f),
            Method::Dopri5(m) => m.advance_to(t_end, y, f),
            Method::Rk4(m) => m.advance_to(t_end, y, f),
        }
    }

    fn stats(&self) -> Stats {
        match self {
            Method::Rodas4(m) => m.stats(),
            Method::Rosenbrock23(m) => m.stats(),
            Method::Dopri5(m) => m.stats(),
            Method::Rk4(m) => m.stats(),
        }
    }
}

/// df/dx by forward differences around `(t, y)`, whose f is `f0` (steps 1e-7 max(|y_j|, 1e-5)),
/// into `jac`; the columns marked in `frozen` (states nothing depends on) are zero and cost no
/// evaluation. Returns the evaluations made.
pub(crate) fn fd_jacobian<const N: usize, E>(
    t: f64,
    y: &[f64; N],
    f0: &[f64; N],
    frozen: &[bool; N],
    jac: &mut nalgebra::SMatrix<f64, N, N>,
    f: &mut impl FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
) -> Result<u64, E> {
    let mut yp = *y;
    let mut fp = [0.0; N];
    let mut evaluations = 0;
    for j in 0..N {
        if frozen[j] {
            jac.column_mut(j).fill(0.0);
            continue;
        }
        let dy = 1e-7 * y[j].abs().max(1e-5);
        yp[j] = y[j] + dy;
        f(t, &yp, &mut fp)?;
        evaluations += 1;
        for i in 0..N {
            jac[(i, j)] = (fp[i] - f0[i]) / dy;
        }
        yp[j] = y[j];
    }
    Ok(evaluations)
}

/// df/dt at `(t, y)`, whose f is `f0`, by a forward difference (step 1e-7 max(|t|, 1e-3)).
pub(crate) fn fd_time_derivative<const N: usize, E>(
    t: f64,
    y: &[f64; N],
    f0: &[f64; N],
    dfdt: &mut [f64; N],
    f: &mut impl FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
) -> Result<(), E> {
    let mut fp = [0.0; N];
    let dt = 1e-7 * t.abs().max(1e-3);
    f(t + dt, y, &mut fp)?;
    for i in 0..N {
        dfdt[i] = (fp[i] - f0[i]) / dt;
    }
    Ok(())
}

/// LU factors with partial pivoting of a small fixed-size matrix (no allocation).
///
/// A row whose only nonzero is its diagonal (in a Rosenbrock matrix `1/(gamma h) - df/dy`: a
/// state whose derivative depends on no state, such as the estimate of a non-adaptive law) is
/// always its own column's pivot: it then stays as it is, and the solution's entry is exactly
/// `b_i / a_ii`, where the largest-entry pivot could have mixed it with other rows by a rounding
/// (a zero derivative moved such a state by one unit in the last place).
pub(crate) struct Lu<const N: usize> {
    a: [[f64; N]; N],
    perm: [usize; N],
}

impl<const N: usize> Lu<N> {
    /// `None` when the matrix is singular to working precision.
    pub(crate) fn new(m: &nalgebra::SMatrix<f64, N, N>) -> Option<Self> {
        // Built in place (no zeroed array filled after) and rows swapped only when they
        // differ: at the loops' sizes the copies were a fifth of the factorisation's cost.
        let mut a: [[f64; N]; N] = std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]));
        let mut perm: [usize; N] = std::array::from_fn(|i| i);
        let decoupled: [bool; N] =
            std::array::from_fn(|i| (0..N).all(|j| j == i || a[i][j] == 0.0));
        for k in 0..N {
            // The decoupled row k: never an earlier pivot (its entry in every other column is
            // zero), nor changed by an earlier step (its multipliers were zero).
            let own = decoupled[k]
                .then(|| (k..N).find(|&r| perm[r] == k))
                .flatten();
            let largest = || (k..N).max_by(|&x, &y| a[x][k].abs().total_cmp(&a[y][k].abs()));
            let p = own.or_else(largest)?;
            if !(a[p][k].abs() > 1e-300) {
                return None;
            }
            if p != k {
                a.swap(k, p);
                perm.swap(k, p);
            }
            for i in k + 1..N {
                let l = a[i][k] / a[k][k];
                a[i][k] = l;
                // The loops' Jacobians are sparse: a zero multiplier changes nothing in its row
                // (but for the sign of a zero entry) and its update is skipped.
                if l == 0.0 {
                    continue;
                }
                for j in k + 1..N {
                    a[i][j] -= l * a[k][j];
                }
            }
        }
        Some(Self { a, perm })
    }

    pub(crate) fn solve(&self, b: &[f64; N]) -> [f64; N] {
        let mut x = [0.0; N];
        for i in 0..N {
            x[i] = b[self.perm[i]];
            for j in 0..i {
                x[i] -= self.a[i][j] * x[j];
            }
        }
        for i in (0..N).rev() {
            for j in i + 1..N {
                x[i] -= self.a[i][j] * x[j];
            }
            x[i] /= self.a[i][i];
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_decoupled_row_solves_exactly_whatever_the_pivots() {
        let mut worst = 0.0f64;
        for seed in 0..20u32 {
            // Entries in [-5, 5], a dominant diagonal; row 3 only its diagonal (0.3), while
            // column 3 has larger entries elsewhere, which the largest-entry pivot would take.
            let mut a = nalgebra::SMatrix::<f64, 6, 6>::from_fn(|i, j| {
                let x = ((seed * 37 + i as u32 * 11 + j as u32 * 5) as f64 * 0.618).fract();
                10.0 * x - 5.0 + if i == j { 20.0 } else { 0.0 }
            });
            for j in 0..6 {
                a[(3, j)] = if j == 3 { 0.3 } else { 0.0 };
            }
            let lu = Lu::new(&a).unwrap();
            for b3 in [0.0, 0.7, -1e-9] {
                let b = [1.0, -2.0, 0.5, b3, 3.0, -0.25];
                let x = lu.solve(&b);
                assert_eq!(x[3], b3 / 0.3, "seed {seed}, b3 {b3}");
                let r = a * nalgebra::SVector::<f64, 6>::from(x) - nalgebra::SVector::from(b);
                worst = worst.max(r.amax());
            }
        }
        assert!(worst < 1e-12, "residual {worst}");
    }

    /// y' = -y + sin t has y = (sin t - cos t)/2 + (y0 + 1/2) e^-t.
    fn exact(t: f64) -> f64 {
        (t.sin() - t.cos()) / 2.0 + 1.5 * (-t).exp()
    }

    fn rhs(t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), ()> {
        dy[0] = -y[0] + t.sin();
        Ok(())
    }

    #[test]
    fn dopri5_meets_its_tolerance() {
        let mut d = Dopri5::<1>::new(
            Tolerances {
                rtol: 1e-10,
                atol: 1e-12,
                max_step: 1.0,
            },
            1e-3,
        );
        let (mut t, mut y) = (0.0, [1.0]);
        for k in 1..=10 {
            d.advance(&mut t, &mut y, k as f64, &mut rhs).unwrap();
            assert_eq!(t, k as f64);
            assert!(
                (y[0] - exact(t)).abs() < 1e-9,
                "t = {t}: {}",
                y[0] - exact(t)
            );
        }
        assert!(d.stats.accepted < 400, "{:?}", d.stats);
    }

    #[test]
    fn rk4_is_fourth_order() {
        let err = |h: f64| {
            let (mut t, mut y, mut st) = (0.0, [1.0], Stats::default());
            rk4_advance(&mut t, &mut y, 2.0, h, &mut st, &mut rhs).unwrap();
            (y[0] - exact(2.0)).abs()
        };
        // h = 0.1 is not yet asymptotic for this problem (ratio ~10); h = 0.05 -> 0.025 is (~15).
        let ratio = err(0.05) / err(0.025);
        assert!((12.0..20.0).contains(&ratio), "error ratio {ratio}");
    }

    #[test]
    fn dopri5_handles_a_stiff_decay_by_shrinking_the_step() {
        // y' = -1e4 (y - cos t): explicit stability bounds the step near 3.3e-4.
        let mut f = |t: f64, y: &[f64], dy: &mut [f64]| -> Result<(), ()> {
            dy[0] = -1e4 * (y[0] - t.cos());
            Ok(())
        };
        let mut d = Dopri5::<1>::new(
            Tolerances {
                rtol: 1e-6,
                atol: 1e-9,
                max_step: 0.1,
            },
            1e-4,
        );
        let (mut t, mut y) = (0.0, [1.0]);
        d.advance(&mut t, &mut y, 1.0, &mut f).unwrap();
        assert!((y[0] - 1f64.cos()).abs() < 1e-3);
        assert!(d.stats.max_step < 1e-3);
    }
}

#[cfg(test)]
mod rosenbrock_tests {
    use super::*;

    #[test]
    fn rosenbrock23_is_accurate_on_a_stiff_problem_with_large_steps() {
        // y' = -1e6 (y - cos t) - sin t has the smooth solution y = cos t from y(0) = 1.
        let mut f = |t: f64, y: &[f64], dy: &mut [f64]| -> Result<(), ()> {
            dy[0] = -1e6 * (y[0] - t.cos()) - t.sin();
            dy[1] = -y[1];
            Ok(())
        };
        let mut r = Rosenbrock23::<2>::new(
            Tolerances {
                rtol: 1e-6,
                atol: 1e-9,
                max_step: 0.5,
            },
            1e-4,
        );
        let (mut t, mut y) = (0.0, [1.0, 1.0]);
        r.advance(&mut t, &mut y, 10.0, &mut f).unwrap();
        assert!((y[0] - 10f64.cos()).abs() < 1e-6, "{}", y[0] - 10f64.cos());
        assert!(
            (y[1] - (-10f64).exp()).abs() < 1e-5,
            "{}",
            y[1] - (-10f64).exp()
        );
        // An explicit method needs about 3e6 steps here (stability: h < 3.3e-6).
        assert!(r.stats.accepted < 10_000, "{:?}", r.stats);
    }
}
