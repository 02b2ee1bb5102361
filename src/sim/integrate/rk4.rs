//! Classical RK4 with a fixed step.

use super::{Integrator, Stats, StepUnderflow};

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

/// [`rk4_advance`] behind the [`Integrator`] interface: a fixed step `h`.
pub struct Rk4<const N: usize> {
    t: f64,
    h: f64,
    stats: Stats,
}

impl<const N: usize> Rk4<N> {
    /// RK4 from `t0` with steps of `h`.
    pub fn new(t0: f64, h: f64) -> Self {
        Self {
            t: t0,
            h,
            stats: Stats::default(),
        }
    }
}

impl<const N: usize> Integrator<N> for Rk4<N> {
    fn advance_to<E: From<StepUnderflow>>(
        &mut self,
        t_end: f64,
        y: &mut [f64; N],
        f: &mut impl FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    ) -> Result<(), E> {
        rk4_advance(&mut self.t, y, t_end, self.h, &mut self.stats, f)
    }

    fn stats(&self) -> Stats {
        self.stats
    }
}
