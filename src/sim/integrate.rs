//! Integrators, separate from the systems they integrate: Dormand-Prince 5(4) with error
//! control, Shampine's Rosenbrock 2(3) and classical fixed-step RK4; RODAS4, the default for the
//! continuous closed loop, is in [`super::rodas`]. The adaptive ones step to each output time.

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
    pub(super) fn accept(&mut self, h: f64) {
        self.accepted += 1;
        self.min_step = self.min_step.min(h);
        self.max_step = self.max_step.max(h);
    }
}

/// The step an adaptive method tries from `t` towards `t_end` with proposed size `h`, and
/// whether it lands on `t_end` (a step within rounding of the rest takes all of it).
fn landing_step(h: f64, t: f64, t_end: f64) -> (f64, bool) {
    let remaining = t_end - t;
    if h >= remaining * (1.0 - 1e-12) {
        (remaining, true)
    } else {
        (h, false)
    }
}

/// Error-control settings of [`Dopri5`].
#[derive(Clone, Copy, Debug)]
pub struct Tolerances {
    pub rtol: f64,
    pub atol: f64,
    pub max_step: f64,
}

/// One adaptive Dormand-Prince 5(4) integrator over a state of `N` numbers; reusable buffers,
/// no allocation per step. The first-same-as-last stage is reused across accepted steps.
pub struct Dopri5<const N: usize> {
    k: [[f64; N]; 7],
    y_stage: [f64; N],
    y_new: [f64; N],
    h: f64,
    fsal_valid: bool,
    pub stats: Stats,
    tol: Tolerances,
}

// Dormand-Prince coefficients.
const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// 5th-order weights minus the embedded 4th-order ones.
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

impl<const N: usize> Dopri5<N> {
    pub fn new(tol: Tolerances, first_step: f64) -> Self {
        Self {
            k: [[0.0; N]; 7],
            y_stage: [0.0; N],
            y_new: [0.0; N],
            h: first_step.min(tol.max_step),
            fsal_valid: false,
            stats: Stats {
                min_step: f64::INFINITY,
                ..Stats::default()
            },
            tol,
        }
    }

    /// Advances `(t, y)` to exactly `t_end` with as many error-controlled steps as needed.
    /// `f(t, y, dy)` may fail; the failure is returned with the state at the last accepted step.
    pub fn advance<E>(
        &mut self,
        t: &mut f64,
        y: &mut [f64; N],
        t_end: f64,
        f: &mut impl FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    ) -> Result<(), E> {
        const MIN_H: f64 = 1e-14;
        while *t < t_end {
            let (h, last) = landing_step(self.h, *t, t_end);
            if !self.fsal_valid {
                f(*t, y, &mut self.k[0])?;
                self.stats.evaluations += 1;
            }
            for s in 1..7 {
                for i in 0..N {
                    let mut acc = y[i];
                    for (j, a) in A[s].iter().enumerate().take(s) {
                        acc += h * a * self.k[j][i];
                    }
                    self.y_stage[i] = acc;
                }
                let (head, tail) = self.k.split_at_mut(s);
                let _ = head;
                f(*t + C[s] * h, &self.y_stage, &mut tail[0])?;
                self.stats.evaluations += 1;
            }
            // Stage 7 was evaluated at the 5th-order solution (y_stage at s = 6).
            self.y_new.copy_from_slice(&self.y_stage);
            let mut err = 0.0;
            for i in 0..N {
                let mut e = 0.0;
                for (s, w) in E.iter().enumerate() {
                    e += w * self.k[s][i];
                }
                let sc = self.tol.atol + self.tol.rtol * y[i].abs().max(self.y_new[i].abs());
                err += (h * e / sc).powi(2);
            }
            let err = (err / N as f64).sqrt();
            if err <= 1.0 || h <= MIN_H {
                *t = if last { t_end } else { *t + h };
                y.copy_from_slice(&self.y_new);
                self.k[0] = self.k[6];
                self.fsal_valid = true;
                self.stats.accept(h);
                let factor = if err == 0.0 {
                    5.0
                } else {
                    (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
                };
                // A short final step to hit t_end says nothing about the step the dynamics allow.
                if !last || h >= 0.5 * self.h {
                    self.h = (h * factor).min(self.tol.max_step);
                }
            } else {
                self.stats.rejected += 1;
                self.h = h * (0.9 * err.powf(-0.2)).clamp(0.1, 0.9);
                // The FSAL stage still belongs to (t, y).
            }
        }
        Ok(())
    }
}

/// Classical RK4 with a fixed step `h` from `t` to `t_end` (the last step shortened to land).
pub fn rk4_advance<const N: usize, E>(
    t: &mut f64,
    y: &mut [f64; N],
    t_end: f64,
    h: f64,
    stats: &mut Stats,
    f: &mut impl FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
) -> Result<(), E> {
    let (mut k1, mut k2, mut k3, mut k4, mut tmp) =
        ([0.0; N], [0.0; N], [0.0; N], [0.0; N], [0.0; N]);
    while *t < t_end {
        let step = h.min(t_end - *t);
        let last = step >= (t_end - *t) * (1.0 - 1e-12);
        f(*t, y, &mut k1)?;
        for i in 0..N {
            tmp[i] = y[i] + 0.5 * step * k1[i];
        }
        f(*t + 0.5 * step, &tmp, &mut k2)?;
        for i in 0..N {
            tmp[i] = y[i] + 0.5 * step * k2[i];
        }
        f(*t + 0.5 * step, &tmp, &mut k3)?;
        for i in 0..N {
            tmp[i] = y[i] + step * k3[i];
        }
        f(*t + step, &tmp, &mut k4)?;
        for i in 0..N {
            y[i] += step / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        *t = if last { t_end } else { *t + step };
        stats.accepted += 1;
        stats.evaluations += 4;
        stats.min_step = if stats.min_step == 0.0 {
            step
        } else {
            stats.min_step.min(step)
        };
        stats.max_step = stats.max_step.max(step);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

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

/// Shampine's Rosenbrock 2(3) pair (the formula of MATLAB's ode23s) for the stiff closed loop:
/// linearly implicit, L-stable, so the step follows the accuracy of the slow dynamics instead
/// of the stability limit of the boundary layer (69), where rho/epsilon reaches about 1e5.
///
/// The Jacobian df/dx (and df/dt) is formed by forward differences and reused for up to
/// `jacobian_reuse` accepted steps (the second-order formula stays second order with an
/// approximate Jacobian); a rejected step forces a fresh one.
pub struct Rosenbrock23<const N: usize> {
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

/// df/dx by forward differences around `(t, y)`, whose f is `f0` (steps 1e-7 max(|y_j|, 1e-5)),
/// into `jac`; the columns marked in `frozen` (states nothing depends on) are zero and cost no
/// evaluation. Returns the evaluations made.
pub(super) fn fd_jacobian<const N: usize, E>(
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
pub(super) fn fd_time_derivative<const N: usize, E>(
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
pub(super) struct Lu<const N: usize> {
    a: [[f64; N]; N],
    perm: [usize; N],
}

impl<const N: usize> Lu<N> {
    /// `None` when the matrix is singular to working precision.
    pub(super) fn new(m: &nalgebra::SMatrix<f64, N, N>) -> Option<Self> {
        let mut a = [[0.0; N]; N];
        for (i, row) in a.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = m[(i, j)];
            }
        }
        let mut perm = [0usize; N];
        for (i, p) in perm.iter_mut().enumerate() {
            *p = i;
        }
        for k in 0..N {
            let p = (k..N).max_by(|&x, &y| a[x][k].abs().total_cmp(&a[y][k].abs()))?;
            if !(a[p][k].abs() > 1e-300) {
                return None;
            }
            a.swap(k, p);
            perm.swap(k, p);
            for i in k + 1..N {
                let l = a[i][k] / a[k][k];
                a[i][k] = l;
                for j in k + 1..N {
                    a[i][j] -= l * a[k][j];
                }
            }
        }
        Some(Self { a, perm })
    }

    pub(super) fn solve(&self, b: &[f64; N]) -> [f64; N] {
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
