//! Dormand-Prince 5(4) with error control: explicit, for non-stiff loops.

use super::{landing_step, Integrator, Stats, StepUnderflow, Tolerances};

/// One adaptive Dormand-Prince 5(4) integrator over a state of `N` numbers; reusable buffers,
/// no allocation per step. The first-same-as-last stage is reused across accepted steps.
pub struct Dopri5<const N: usize> {
    /// The time reached through [`Integrator::advance_to`].
    t: f64,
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
            t: 0.0,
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

super::stepping_integrator!(Dopri5);
