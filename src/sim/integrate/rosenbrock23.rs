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
        let d = 1.0 / (2.0 + std::f64::consts::SQRT_2);
        let e32 = 6.0 + std::f64::consts::SQRT_2;
        let mut f1 = [0.0; N];
        let mut f2 = [0.0; N];
        let mut tmp = [0.0; N];
        while *t < t_end {
            let (h, last) = landing_step(self.h, *t, t_end);
            if !self.f0_valid {
                f(*t, y, &mut self.f0)?;
                self.stats.evaluations += 1;
                self.f0_valid = true;
            }
            if self.jac_age >= self.jacobian_reuse {
                self.jacobian(*t, y, f)?;
            }
            self.time_derivative(*t, y, f)?;
            let w = nalgebra::SMatrix::<f64, N, N>::identity() - self.jac * (h * d);
            let lu = Lu::new(&w);
            let solve = |rhs: &[f64; N]| lu.as_ref().map(|lu| lu.solve(rhs));
            for i in 0..N {
                tmp[i] = self.f0[i] + h * d * self.dfdt[i];
            }
            let Some(k1) = solve(&tmp).filter(|k| k.iter().all(|v| v.is_finite())) else {
                self.h *= 0.25;
                self.jac_age = usize::MAX;
                continue;
            };
            for i in 0..N {
                tmp[i] = y[i] + 0.5 * h * k1[i];
            }
            f(*t + 0.5 * h, &tmp, &mut f1)?;
            for i in 0..N {
                tmp[i] = f1[i] - k1[i];
            }
            let mut k2 = solve(&tmp).unwrap_or([f64::NAN; N]);
            for i in 0..N {
                k2[i] += k1[i];
            }
            let mut y1 = [0.0; N];
            for i in 0..N {
                y1[i] = y[i] + h * k2[i];
            }
            let stage = f(*t + h, &y1, &mut f2);
            self.stats.evaluations += 2;
            let mut err = f64::INFINITY;
            if stage.is_ok() {
                for i in 0..N {
                    tmp[i] = f2[i] - e32 * (k2[i] - f1[i]) - 2.0 * (k1[i] - self.f0[i])
                        + h * d * self.dfdt[i];
                }
                let k3 = solve(&tmp).unwrap_or([f64::NAN; N]);
                let mut acc = 0.0;
                for i in 0..N {
                    let e = h / 6.0 * (k1[i] - 2.0 * k2[i] + k3[i]);
                    let sc = self.tol.atol + self.tol.rtol * y[i].abs().max(y1[i].abs());
                    acc += (e / sc).powi(2);
                }
                err = (acc / N as f64).sqrt();
                if !err.is_finite() {
                    err = f64::INFINITY;
                }
            }
            if err <= 1.0 {
                *t = if last { t_end } else { *t + h };
                *y = y1;
                self.f0 = f2;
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
            } else {
                // A failed stage (e.g. a singular configuration reached only by the trial step)
                // or a large error: retry smaller, with a fresh Jacobian.
                if h < 1e-12 {
                    stage?;
                }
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
        Ok(())
    }
}

super::stepping_integrator!(Rosenbrock23);
