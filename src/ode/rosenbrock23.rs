//! Shampine's Rosenbrock 2(3) (the formula of MATLAB's ode23s).

use super::{
    fd_jacobian, fd_time_derivative, landing_step, Integrator, Lu, Stats, StepUnderflow, Tolerances,
};

/// Shampine's Rosenbrock 2(3) pair (the formula of MATLAB's ode23s) for the stiff closed loop:
/// linearly implicit, L-stable, so the step follows the accuracy of the slow dynamics instead
/// of the stability limit of the boundary layer (69), where rho/epsilon reaches about 1e5.
///
/// The Jacobian df/dx (and df/dt) is formed by forward differences and reused for up to
/// `jacobian_reuse` accepted steps (the second-order formula stays second order with an
/// approximate Jacobian); a rejected step forces a fresh one.
pub struct Rosenbrock23<const N: usize> {
    /// The time reached through [`Integrator::advance_to`].
    t: f64,
    h: f64,
    tol: Tolerances,
    jac: nalgebra::SMatrix<f64, N, N>,
    dfdt: [f64; N],
    jac_age: usize,
    pub jacobian_reuse: usize,
    f0: [f64; N],
    f0_valid: bool,
    pub stats: Stats,
    pub jacobians: u64,
}

impl<const N: usize> Rosenbrock23<N> {
    pub fn new(tol: Tolerances, first_step: f64) -> Self {
        Self {
            t: 0.0,
            h: first_step.min(tol.max_step),
            tol,
            jac: nalgebra::SMatrix::zeros(),
            dfdt: [0.0; N],
            jac_age: usize::MAX,
            jacobian_reuse: 4,
            f0: [0.0; N],
            f0_valid: false,
            stats: Stats {
                min_step: f64::INFINITY,
                ..Stats::default()
            },
            jacobians: 0,
        }
    }

    /// df/dx around `(t, y)` (whose f is `self.f0`), a fresh one.
    fn jacobian<E>(
        &mut self,
        t: f64,
        y: &[f64; N],
        f: &mut impl FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    ) -> Result<(), E> {
        self.stats.evaluations += fd_jacobian(t, y, &self.f0, &[false; N], &mut self.jac, f)?;
        self.jacobians += 1;
        self.jac_age = 0;
        Ok(())
    }

    /// df/dt at `(t, y)`, every step: unlike df/dx it cannot be reused, since a stale one
    /// enters the stiff stages as a forcing error of order `h d |df/dt|`.
    fn time_derivative<E>(
        &mut self,
        t: f64,
        y: &[f64; N],
        f: &mut impl FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    ) -> Result<(), E> {
        fd_time_derivative(t, y, &self.f0, &mut self.dfdt, f)?;
        self.stats.evaluations += 1;
        Ok(())
    }

    /// Advances `(t, y)` to exactly `t_end`.
    pub fn advance<E>(
        &mut self,
        t: &mut f64,
        y: &mut [f64; N],
        t_end: f64,
        f: &mut impl FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    ) -> Result<(), E> {
        let mut s = Stages::new();
        while *t < t_end {
            let (h, last) = landing_step(self.h, *t, t_end);
            self.linearise(*t, y, f)?;
            let w = nalgebra::SMatrix::<f64, N, N>::identity() - self.jac * (h * D);
            let Some(lu) = Lu::new(&w).filter(|lu| s.first(lu, h, &self.f0, &self.dfdt)) else {
                // A singular W or a first stage that is not finite: retry smaller, with a fresh
                // Jacobian.
                self.h *= 0.25;
                self.jac_age = usize::MAX;
                continue;
            };
            s.second(*t, y, h, &lu, f)?;
            let stage = f(*t + h, &s.y1, &mut s.f2);
            self.stats.evaluations += 2;
            let err = if stage.is_ok() {
                self.error_estimate(y, h, &lu, &mut s)
            } else {
                f64::INFINITY
            };
            if err <= 1.0 {
                *t = if last { t_end } else { *t + h };
                *y = s.y1;
                self.accept(h, err, last, &s.f2);
            } else {
                // A failed stage (e.g. a singular configuration reached only by the trial step)
                // or a large error: retry smaller, with a fresh Jacobian.
                if h < 1e-12 {
                    stage?;
                }
                self.reject(h, err);
            }
        }
        Ok(())
    }

    /// f at `(t, y)` (when not known from the last step), df/dx (when too old) and df/dt.
    fn linearise<E>(
        &mut self,
        t: f64,
        y: &[f64; N],
        f: &mut impl FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    ) -> Result<(), E> {
        if !self.f0_valid {
            f(t, y, &mut self.f0)?;
            self.stats.evaluations += 1;
            self.f0_valid = true;
        }
        if self.jac_age >= self.jacobian_reuse {
            self.jacobian(t, y, f)?;
        }
        self.time_derivative(t, y, f)
    }

    /// The scaled RMS norm of the embedded error estimate `h/6 (k1 - 2 k2 + k3)` of the trial
    /// step from `y` (infinite when not finite), with
    /// `W k3 = f2 - e32 (k2 - f1) - 2 (k1 - f0) + h d df/dt`.
    fn error_estimate(&self, y: &[f64; N], h: f64, lu: &Lu<N>, s: &mut Stages<N>) -> f64 {
        for i in 0..N {
            s.tmp[i] = s.f2[i] - E32 * (s.k2[i] - s.f1[i]) - 2.0 * (s.k1[i] - self.f0[i])
                + h * D * self.dfdt[i];
        }
        let k3 = lu.solve(&s.tmp);
        let mut acc = 0.0;
        for i in 0..N {
            let e = h / 6.0 * (s.k1[i] - 2.0 * s.k2[i] + k3[i]);
            let sc = self.tol.atol + self.tol.rtol * y[i].abs().max(s.y1[i].abs());
            acc += (e / sc).powi(2);
        }
        let err = (acc / N as f64).sqrt();
        if err.is_finite() {
            err
        } else {
            f64::INFINITY
        }
    }

    /// After an accepted step of size `h` (error `err`; `last`: the one landing on the end
    /// time) whose end has derivative `f2`: the next step size.
    fn accept(&mut self, h: f64, err: f64, last: bool, f2: &[f64; N]) {
        self.f0 = *f2;
        self.jac_age += 1;
        self.stats.accept(h);
        let factor = if err == 0.0 {
            5.0
        } else {
            (0.8 * err.powf(-1.0 / 3.0)).clamp(0.2, 5.0)
        };
        if !last || h >= 0.5 * self.h {
            self.h = (h * factor).min(self.tol.max_step);
        }
    }

    /// After a rejected step of size `h` (error `err`, infinite after a failed stage): a smaller
    /// retry with a fresh Jacobian.
    fn reject(&mut self, h: f64, err: f64) {
        self.stats.rejected += 1;
        let factor = if err.is_finite() {
            (0.8 * err.powf(-1.0 / 3.0)).clamp(0.1, 0.5)
        } else {
            0.25
        };
        self.h = h * factor;
        self.jac_age = usize::MAX;
    }
}

/// `d = 1 / (2 + sqrt 2)` and `e32 = 6 + sqrt 2` of the formula.
const D: f64 = 1.0 / (2.0 + std::f64::consts::SQRT_2);
const E32: f64 = 6.0 + std::f64::consts::SQRT_2;

/// The stage vectors of a trial step, kept from step to step (no allocation per step).
struct Stages<const N: usize> {
    k1: [f64; N],
    k2: [f64; N],
    f1: [f64; N],
    f2: [f64; N],
    /// The solution at the end of the trial step.
    y1: [f64; N],
    tmp: [f64; N],
}

impl<const N: usize> Stages<N> {
    fn new() -> Self {
        Self {
            k1: [0.0; N],
            k2: [0.0; N],
            f1: [0.0; N],
            f2: [0.0; N],
            y1: [0.0; N],
            tmp: [0.0; N],
        }
    }

    /// `W k1 = f0 + h d df/dt`; false when `k1` is not finite.
    fn first(&mut self, lu: &Lu<N>, h: f64, f0: &[f64; N], dfdt: &[f64; N]) -> bool {
        for i in 0..N {
            self.tmp[i] = f0[i] + h * D * dfdt[i];
        }
        let k1 = lu.solve(&self.tmp);
        if !k1.iter().all(|v| v.is_finite()) {
            return false;
        }
        self.k1 = k1;
        true
    }

    /// `f1 = f(t + h/2, y + h/2 k1)`, `W (k2 - k1) = f1 - k1` and the solution `y1 = y + h k2`.
    fn second<E>(
        &mut self,
        t: f64,
        y: &[f64; N],
        h: f64,
        lu: &Lu<N>,
        f: &mut impl FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    ) -> Result<(), E> {
        for i in 0..N {
            self.tmp[i] = y[i] + 0.5 * h * self.k1[i];
        }
        f(t + 0.5 * h, &self.tmp, &mut self.f1)?;
        for i in 0..N {
            self.tmp[i] = self.f1[i] - self.k1[i];
        }
        self.k2 = lu.solve(&self.tmp);
        for i in 0..N {
            self.k2[i] += self.k1[i];
        }
        for i in 0..N {
            self.y1[i] = y[i] + h * self.k2[i];
        }
        Ok(())
    }
}

super::stepping_integrator!(Rosenbrock23);
