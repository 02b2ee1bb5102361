//! Classical RK4 with a fixed step.

use super::{Integrator, Stats, StepUnderflow};

/// One classical RK4 step of size `h` from `t`: `y` becomes the solution at `t + h`. The one
/// RK4 of the crate: the fixed-step integrator ([`rk4_advance`], [`Rk4`]), the controllers'
/// discrete updates and the experiment's servo loop all take their steps here. Allocation-free
/// (stage buffers on the stack).
pub fn rk4_step<const N: usize, E>(
    t: f64,
    y: &mut [f64; N],
    h: f64,
    f: &mut impl FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
) -> Result<(), E> {
    let (mut k1, mut k2, mut k3, mut k4, mut tmp) =
        ([0.0; N], [0.0; N], [0.0; N], [0.0; N], [0.0; N]);
    f(t, y, &mut k1)?;
    for i in 0..N {
        tmp[i] = y[i] + 0.5 * h * k1[i];
    }
    f(t + 0.5 * h, &tmp, &mut k2)?;
    for i in 0..N {
        tmp[i] = y[i] + 0.5 * h * k2[i];
    }
    f(t + 0.5 * h, &tmp, &mut k3)?;
    for i in 0..N {
        tmp[i] = y[i] + h * k3[i];
    }
    f(t + h, &tmp, &mut k4)?;
    for i in 0..N {
        y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    Ok(())
}

/// Classical RK4 with a fixed step `h` from `t` to `t_end` (the last step shortened to land),
/// in steps of [`rk4_step`].
pub fn rk4_advance<const N: usize, E>(
    t: &mut f64,
    y: &mut [f64; N],
    t_end: f64,
    h: f64,
    stats: &mut Stats,
    f: &mut impl FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
) -> Result<(), E> {
    while *t < t_end {
        let step = h.min(t_end - *t);
        let last = step >= (t_end - *t) * (1.0 - 1e-12);
        rk4_step(*t, y, step, f)?;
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
