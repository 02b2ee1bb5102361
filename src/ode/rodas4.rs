//! RODAS4: Hairer and Wanner's stiffly accurate, L-stable Rosenbrock method of order 4 with an
//! embedded order-3 estimate and a continuous (dense) solution of order 3 (Hairer & Wanner,
//! "Solving ODEs II", Sect. VI.4; the coefficients of their code RODAS).
//!
//! Why this one for the closed loop: the sliding-mode law (69) with rho of (70) makes the joint
//! velocities an almost algebraic (singularly perturbed) component, with rho/epsilon up to 1e8.
//! A stiffly accurate method has no order reduction on such a component, so its error estimate
//! follows the slow motion and the step grows to what the slow motion allows; the dense output
//! lets the records be sampled at any rate without cutting steps at every output time.

use super::{fd_jacobian, fd_time_derivative, Integrator, Lu, Stats, Tolerances};

/// The step size fell below 1e-13 s without an acceptable step (the solution is not smooth
/// there at any resolution: a discontinuity, or a stiffness the linearisation misses).
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("step size {h:.1e} s at t = {t} s: no step meets the tolerances")]
pub struct StepUnderflow {
    pub t: f64,
    pub h: f64,
}

/// The stages in the transformed form (W = I/(h gamma) - J):
/// W u_i = f(t + c_i h, y + sum_j a_ij u_j) + sum_j (C_ij / h) u_j + h d_i df/dt.
const GAMMA: f64 = 0.25;
const A: [[f64; 5]; 6] = [
    [0.0; 5],
    [1.544, 0.0, 0.0, 0.0, 0.0],
    [
        0.946_678_528_081_582_6,
        0.255_701_169_898_328_4,
        0.0,
        0.0,
        0.0,
    ],
    [
        3.314_825_187_068_521,
        2.896_124_015_972_201,
        0.998_641_913_997_781_7,
        0.0,
        0.0,
    ],
    [
        1.221_224_509_226_641,
        6.019_134_481_288_629,
        12.537_083_329_320_87,
        -0.687_886_036_105_895,
        0.0,
    ],
    // Stage 6 is evaluated at the stage-5 solution plus u_5 (stiff accuracy).
    [
        1.221_224_509_226_641,
        6.019_134_481_288_629,
        12.537_083_329_320_87,
        -0.687_886_036_105_895,
        1.0,
    ],
];
const CC: [[f64; 5]; 6] = [
    [0.0; 5],
    [-5.6688, 0.0, 0.0, 0.0, 0.0],
    [
        -2.430_093_356_833_875,
        -0.206_359_915_709_191_5,
        0.0,
        0.0,
        0.0,
    ],
    [
        -0.107_352_905_815_137_5,
        -9.594_562_251_023_355,
        -20.470_286_148_096_16,
        0.0,
        0.0,
    ],
    [
        7.496_443_313_967_647,
        -10.246_804_314_643_52,
        -33.999_903_528_199_05,
        11.708_908_932_061_6,
        0.0,
    ],
    [
        8.083_246_795_921_522,
        -7.981_132_988_064_893,
        -31.521_594_328_743_71,
        16.319_305_431_231_36,
        -6.058_818_238_834_054,
    ],
];
const C: [f64; 6] = [0.0, 0.386, 0.21, 0.63, 1.0, 1.0];
const D: [f64; 6] = [0.25, -0.1043, 0.1035, -0.036_200_000_000_000_23, 0.0, 0.0];
/// Dense output: y(t + theta h) = (1 - theta) y0 + theta (y1 + (1 - theta) (g1 + theta g2)),
/// g1 = sum_i H1_i u_i, g2 = sum_i H2_i u_i.
const H1: [f64; 5] = [
    10.126_235_083_445_86,
    -7.487_995_877_610_167,
    -34.800_918_615_557_47,
    -7.992_771_707_568_823,
    1.025_137_723_295_662,
];
const H2: [f64; 5] = [
    -0.676_280_339_280_125_3,
    6.087_714_651_680_015,
    16.430_843_208_924_78,
    24.767_225_114_183_86,
    -6.594_389_125_716_872,
];

/// An adaptive RODAS4 integrator over `N` numbers that keeps its own state and answers any
/// time inside its last step from the continuous solution. No allocation per step.
pub struct Rodas4<const N: usize> {
    t: f64,
    y: [f64; N],
    f0: [f64; N],
    f0_valid: bool,
    /// The last accepted step [t_prev, t] and its dense-output data.
    t_prev: f64,
    y_prev: [f64; N],
    g1: [f64; N],
    g2: [f64; N],
    h: f64,
    tol: Tolerances,
    jac: nalgebra::SMatrix<f64, N, N>,
    dfdt: [f64; N],
    /// Columns of the Jacobian that are known to be zero (states nothing depends on).
    pub frozen: [bool; N],
    pub stats: Stats,
    pub jacobians: u64,
}

impl<const N: usize> Rodas4<N> {
    pub fn new(t0: f64, y0: [f64; N], tol: Tolerances, first_step: f64) -> Self {
        Self {
            t: t0,
            y: y0,
            f0: [0.0; N],
            f0_valid: false,
            t_prev: t0,
            y_prev: y0,
            g1: [0.0; N],
            g2: [0.0; N],
            h: first_step.min(tol.max_step),
            tol,
            jac: nalgebra::SMatrix::zeros(),
            dfdt: [0.0; N],
            frozen: [false; N],
            stats: Stats {
                min_step: f64::INFINITY,
                ..Stats::default()
            },
            jacobians: 0,
        }
    }

    /// The time the integrator has reached.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// A fresh df/dx and df/dt at the integrator's point (whose f is `self.f0`).
    fn linearise<E: From<StepUnderflow>>(
        &mut self,
        f: &mut impl FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    ) -> Result<(), E> {
        self.stats.evaluations +=
            fd_jacobian(self.t, &self.y, &self.f0, &self.frozen, &mut self.jac, f)?;
        fd_time_derivative(self.t, &self.y, &self.f0, &mut self.dfdt, f)?;
        self.stats.evaluations += 1;
        self.jacobians += 1;
        Ok(())
    }

    /// The continuous solution at `t` within the last accepted step (its end when no step was
    /// taken yet).
    pub fn interpolate(&self, t: f64, out: &mut [f64; N]) {
        let span = self.t - self.t_prev;
        if span <= 0.0 || t >= self.t {
            *out = self.y;
            return;
        }
        let th = ((t - self.t_prev) / span).clamp(0.0, 1.0);
        let th1 = 1.0 - th;
        for i in 0..N {
            out[i] = th1 * self.y_prev[i] + th * (self.y[i] + th1 * (self.g1[i] + th * self.g2[i]));
        }
    }

    /// One accepted step (after as many rejected tries as needed).
    pub fn step<E: From<StepUnderflow>>(
        &mut self,
        f: &mut impl FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    ) -> Result<(), E> {
        const MIN_H: f64 = 1e-13;
        if !self.f0_valid {
            f(self.t, &self.y, &mut self.f0)?;
            self.stats.evaluations += 1;
            self.f0_valid = true;
        }
        // A fresh Jacobian every step, as the method's order assumes (reusing one for 2-8 steps
        // was measured on Section V: 1.6-2.2 times the steps, and far worse torques). Retries
        // after a rejection start from the same point and keep it.
        self.linearise(f)?;
        let mut stage_failure: Option<E> = None;
        let mut u = [[0.0; N]; 6];
        loop {
            let h = self.h;
            let (ok, failed) = match self.stages(h, &mut u, f) {
                Ok(ok) => (ok, None),
                Err(e) => (false, Some(e)),
            };
            let (y1, err) = if ok {
                self.solution_and_error(&u)
            } else {
                ([0.0; N], f64::INFINITY)
            };
            if err <= 1.0 {
                self.accept(h, err, &u, y1);
                return Ok(());
            }
            if failed.is_some() {
                stage_failure = failed;
            }
            if h < MIN_H {
                // A stage that failed on the way (e.g. a singular configuration just ahead) says
                // more than the step size does.
                return Err(match stage_failure {
                    Some(e) => e,
                    None => StepUnderflow { t: self.t, h }.into(),
                });
            }
            self.reject(h, err);
        }
    }

    /// The six stages `u` of a trial step of size `h` from the integrator's point:
    /// `W u_s = f(t + c_s h, y + sum_j a_sj u_j) + sum_j (C_sj / h) u_j + h d_s df/dt`.
    /// `Ok(false)` when `W` is singular or a stage is not finite; a failure of `f` is returned.
    fn stages<E>(
        &mut self,
        h: f64,
        u: &mut [[f64; N]; 6],
        f: &mut impl FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    ) -> Result<bool, E> {
        let mut w = -self.jac;
        for i in 0..N {
            w[(i, i)] += 1.0 / (h * GAMMA);
        }
        let Some(lu) = Lu::new(&w) else {
            return Ok(false);
        };
        let mut stage = [0.0; N];
        let mut fs = [0.0; N];
        for s in 0..6 {
            if s == 0 {
                fs = self.f0;
            } else {
                for i in 0..N {
                    let mut acc = self.y[i];
                    for j in 0..s {
                        acc += A[s][j] * u[j][i];
                    }
                    stage[i] = acc;
                }
                f(self.t + C[s] * h, &stage, &mut fs)?;
                self.stats.evaluations += 1;
            }
            let mut rhs = fs;
            for i in 0..N {
                let mut acc = rhs[i] + h * D[s] * self.dfdt[i];
                for j in 0..s {
                    acc += CC[s][j] / h * u[j][i];
                }
                rhs[i] = acc;
            }
            u[s] = lu.solve(&rhs);
            if !u[s].iter().all(|v| v.is_finite()) {
                return Ok(false);
            }
        }
        Ok(true)
    }

    /// The solution at the end of the trial step (the stage-6 argument plus `u_6`) and the
    /// scaled RMS norm of `u_6`, which is the error estimate (infinite when not finite).
    fn solution_and_error(&self, u: &[[f64; N]; 6]) -> ([f64; N], f64) {
        let mut y1 = [0.0; N];
        let mut acc = 0.0;
        for i in 0..N {
            let mut v = self.y[i];
            for j in 0..5 {
                v += A[5][j] * u[j][i];
            }
            y1[i] = v + u[5][i];
            let sc = self.tol.atol + self.tol.rtol * self.y[i].abs().max(y1[i].abs());
            acc += (u[5][i] / sc).powi(2);
        }
        let mut err = (acc / N as f64).sqrt();
        if !err.is_finite() {
            err = f64::INFINITY;
        }
        (y1, err)
    }

    /// Takes the trial step of size `h` (error `err`, stages `u`, solution `y1`): keeps the
    /// dense-output data of the step, moves to its end and grows the next step.
    fn accept(&mut self, h: f64, err: f64, u: &[[f64; N]; 6], y1: [f64; N]) {
        self.t_prev = self.t;
        self.y_prev = self.y;
        for i in 0..N {
            let (mut a, mut b) = (0.0, 0.0);
            for j in 0..5 {
                a += H1[j] * u[j][i];
                b += H2[j] * u[j][i];
            }
            self.g1[i] = a;
            self.g2[i] = b;
        }
        self.t += h;
        self.y = y1;
        self.f0_valid = false;
        self.stats.accept(h);
        let factor = if err == 0.0 {
            6.0
        } else {
            (0.9 * err.powf(-0.25)).clamp(0.2, 6.0)
        };
        self.h = (h * factor).min(self.tol.max_step);
    }

    /// Rejects the trial step of size `h` (error `err`, infinite after a failed stage): the
    /// retry is smaller.
    fn reject(&mut self, h: f64, err: f64) {
        self.stats.rejected += 1;
        let factor = if err.is_finite() {
            (0.9 * err.powf(-0.25)).clamp(0.1, 0.5)
        } else {
            0.25
        };
        self.h = h * factor;
    }
}

impl<const N: usize> Integrator<N> for Rodas4<N> {
    /// Takes accepted steps until the integrator's time reaches `t_end` (it may pass it by up
    /// to one step), then writes the continuous solution at `t_end` to `out`. A failure of `f`
    /// is returned with the integrator at its last accepted step.
    fn advance_to<E: From<StepUnderflow>>(
        &mut self,
        t_end: f64,
        out: &mut [f64; N],
        f: &mut impl FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    ) -> Result<(), E> {
        while self.t < t_end * (1.0 - 1e-15) - 1e-300 {
            self.step(f)?;
        }
        self.interpolate(t_end, out);
        Ok(())
    }

    fn stats(&self) -> Stats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tol(rtol: f64, atol: f64, max_step: f64) -> Tolerances {
        Tolerances {
            rtol,
            atol,
            max_step,
        }
    }

    #[test]
    fn rodas4_is_fourth_order_on_a_smooth_problem() {
        // y' = -y + sin t, with fixed steps (max_step forces h): error ratio 2^4 per halving.
        let exact = |t: f64| (t.sin() - t.cos()) / 2.0 + 1.5 * (-t).exp();
        let err = |h: f64| {
            let mut r = Rodas4::<1>::new(0.0, [1.0], tol(1.0, 1.0, h), h);
            let mut f = |t: f64, y: &[f64], dy: &mut [f64]| -> Result<(), StepUnderflow> {
                dy[0] = -y[0] + t.sin();
                Ok(())
            };
            while r.time() < 2.0 - 1e-12 {
                r.step(&mut f).unwrap();
            }
            (r.y[0] - exact(r.time())).abs()
        };
        let ratio = err(0.1) / err(0.05);
        assert!((12.0..20.0).contains(&ratio), "error ratio {ratio}");
    }

    #[test]
    fn rodas4_dense_output_is_accurate_inside_steps() {
        // A harmonic oscillator sampled every 25 ms: fewer steps than samples, every sample on
        // the continuous solution.
        let mut f = |_t: f64, y: &[f64], dy: &mut [f64]| -> Result<(), StepUnderflow> {
            dy[0] = y[1];
            dy[1] = -y[0];
            Ok(())
        };
        let mut r = Rodas4::<2>::new(0.0, [0.0, 1.0], tol(1e-8, 1e-10, 1.0), 1e-3);
        let mut out = [0.0; 2];
        for k in 1..=400 {
            let t = k as f64 * 0.025;
            r.advance_to(t, &mut out, &mut f).unwrap();
            assert!(r.time() >= t);
            assert!(
                (out[0] - t.sin()).abs() < 1e-6,
                "t = {t}: {}",
                out[0] - t.sin()
            );
            assert!(
                (out[1] - t.cos()).abs() < 1e-6,
                "t = {t}: {}",
                out[1] - t.cos()
            );
        }
        assert!(r.stats.accepted < 350, "{:?}", r.stats);
    }

    #[test]
    fn rodas4_is_stiffly_accurate_with_large_steps() {
        // y0' = -1e8 (y0 - cos t) - sin t has the smooth solution cos t: at every step end the
        // stiff component is on it to far below the tolerance (stiff accuracy, L-stability),
        // with steps an explicit method would need 1e8 times more of.
        let mut f = |t: f64, y: &[f64], dy: &mut [f64]| -> Result<(), StepUnderflow> {
            dy[0] = -1e8 * (y[0] - t.cos()) - t.sin();
            dy[1] = -y[1];
            Ok(())
        };
        let mut r = Rodas4::<2>::new(0.0, [1.0, 1.0], tol(1e-6, 1e-9, 0.5), 1e-4);
        while r.time() < 10.0 {
            r.step(&mut f).unwrap();
            let t = r.time();
            assert!(
                (r.y[0] - t.cos()).abs() < 1e-9,
                "t = {t}: {}",
                r.y[0] - t.cos()
            );
            assert!((r.y[1] - (-t).exp()).abs() < 1e-6, "t = {t}");
        }
        assert!(r.stats.accepted < 300, "{:?}", r.stats);
        assert!(r.stats.max_step > 0.2, "{:?}", r.stats);
    }

    #[test]
    fn rodas4_retries_failed_stages_and_reports_an_underflow() {
        // A derivative that fails beyond x = 1: the trial steps that reach it are retried
        // smaller, and the integration reaches t = 0.9 exactly (x = t).
        let mut f = |_t: f64, y: &[f64], dy: &mut [f64]| -> Result<(), StepUnderflow> {
            if y[0] > 1.0 {
                return Err(StepUnderflow { t: -1.0, h: 0.0 });
            }
            dy[0] = 1.0;
            Ok(())
        };
        let mut r = Rodas4::<1>::new(0.0, [0.0], tol(1e-6, 1e-9, 0.5), 0.4);
        let mut out = [0.0];
        r.advance_to(0.9, &mut out, &mut f).unwrap();
        assert!((out[0] - 0.9).abs() < 1e-12);
        // A derivative that is never finite ends in StepUnderflow, not in a hang.
        let mut g = |_t: f64, _y: &[f64], dy: &mut [f64]| -> Result<(), StepUnderflow> {
            dy[0] = f64::NAN;
            Ok(())
        };
        let mut r = Rodas4::<1>::new(0.0, [0.0], tol(1e-6, 1e-9, 0.5), 0.1);
        let e = r.advance_to(1.0, &mut out, &mut g).unwrap_err();
        assert!(e.h < 1e-13 && e.t == 0.0, "{e:?}");
    }
}
