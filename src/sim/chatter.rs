//! The chattering figure of a run (issue 31): how much the joint torque jumps from one control
//! tick to the next, against its peak,
//!
//! chattering = mean_k |tau_k - tau_(k-1)| / max_k |tau_k|
//!
//! (Euclidean norms of the two active joints' torques; in the sampled mode k runs over the
//! controller's ticks, the torque held between them; elsewhere, with no ticks, over the output
//! rows). A smooth law changes its torque by about omega T |tau| a tick (omega the torque's
//! bandwidth, T the period: 5e-4 for the 0.5 rad/s curves at 1 kHz), a law that chatters about
//! s = 0 (the sign of (31) unsmoothed, or a boundary layer far thinner than the period allows)
//! flips it, by up to twice the peak. The mean over ticks says how much of the run chatters,
//! the peak makes it a fraction whatever the arm's size. Above [`CHATTER_THRESHOLD`] a run
//! that tracked has the verdict `tracked_chattering` (summary.json's `chattering`).

use nalgebra::Vector2;

/// The chattering figure above which a run that tracked is `tracked_chattering`: the torque
/// moves on average 5 % of its peak a tick, a hundred times what a smooth law at 1 kHz does.
pub const CHATTER_THRESHOLD: f64 = 0.05;

/// The running sums of the figure.
#[derive(Clone, Debug, Default)]
pub struct Chatter {
    sum: f64,
    steps: usize,
    last: Option<Vector2<f64>>,
    peak: f64,
}

impl Chatter {
    /// One tick's (or row's) torque.
    pub fn push(&mut self, tau: &Vector2<f64>) {
        if let Some(last) = self.last {
            self.sum += (tau - last).norm();
            self.steps += 1;
        }
        self.peak = self.peak.max(tau.norm());
        self.last = Some(*tau);
    }

    /// The figure; `None` before two torques or while every torque is zero.
    pub fn figure(&self) -> Option<f64> {
        (self.steps > 0 && self.peak > 0.0).then(|| self.sum / self.steps as f64 / self.peak)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sine_sampled_finely_is_smooth_and_a_flipping_sign_is_not() {
        // tau = A sin(w t) at period T: mean |delta| = (2/pi) w T A over whole periods.
        let (w, period, amp) = (0.5, 1e-3, 3.0);
        let mut smooth = Chatter::default();
        let n = (std::f64::consts::TAU / (w * period)).round() as usize * 4;
        for k in 0..=n {
            let s = amp * (w * k as f64 * period).sin();
            smooth.push(&Vector2::new(s, 0.0));
        }
        let expected = 2.0 / std::f64::consts::PI * w * period;
        let f = smooth.figure().unwrap();
        assert!(
            (f - expected).abs() < 1e-3 * expected,
            "{f} against {expected}"
        );
        // +-A every tick: |delta| = 2A, peak A.
        let mut flips = Chatter::default();
        for k in 0..1000 {
            let s = if k % 2 == 0 { amp } else { -amp };
            flips.push(&Vector2::new(0.0, s));
        }
        assert!((flips.figure().unwrap() - 2.0).abs() < 1e-12);
        assert!(Chatter::default().figure().is_none());
    }
}
