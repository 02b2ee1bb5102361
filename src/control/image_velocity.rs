//! Image velocity dy_c/dt from what the controller has.
//!
//! The cascade law needs dv_r/dt (for d^2y_r/dt^2 in rho of (70) and in the nominal force
//! F-hat), and dv_r/dt contains dy_c/dt ([`super::IiServo::output_rate`]). The paper's
//! derivation treats it as known; a real camera gives positions only. Three sources:
//!
//! - [`ImageVelocity::Model`] (the default): K-hat_p J(q) qdot with the controller's own camera
//!   estimate K-hat_p = -Theta-hat^{-1} (theta^* = vec(-K_p^{-1}) of (6)) and the nominal
//!   kinematics. Noise-free (encoders), available at every tick, exact once theta-hat = theta^*;
//!   its error is that of K-hat_p, which the I&I adaptation drives down.
//! - [`ImageVelocity::Frames`]: a filtered derivative of the measured frames, independent of
//!   theta-hat but delayed by the filter and as noisy as the centroid.
//! - [`ImageVelocity::Sensor`]: the [`super::Measurement::image_velocity`] reading, which only a
//!   simulator's perfect image-velocity sensor provides: the continuous-time idealisation of
//!   the paper's analysis.

use nalgebra::{Matrix2, Vector2};

use super::ii_servo::Params;

/// Where the controller takes dy_c/dt from (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ImageVelocity {
    /// K-hat_p J(q) qdot, K-hat_p = -Theta-hat^{-1} (damped near a singular Theta-hat).
    Model,
    /// A first-order filtered derivative of the frames, bandwidth `cutoff` (rad/s): in
    /// continuous time cutoff s / (s + cutoff) applied to y_c; in the discrete update the
    /// difference of consecutive frames over their timestamps, low-passed at `cutoff`.
    Frames {
        /// Bandwidth of the filter (rad/s), > 0.
        cutoff: f64,
    },
    /// The measurement's `image_velocity` (a simulator's perfect sensor); a reading without it
    /// is an error.
    Sensor,
}

/// Below this |det Theta| / |Theta|_F^2 (about sigma_min / sigma_max) Theta-hat is treated as
/// near singular and inverted with damping.
const CONDITION_FLOOR: f64 = 1e-3;

/// The controller's camera estimate K-hat_p = -Theta-hat^{-1} from theta-hat (row-major vec of
/// Theta-hat, the first four entries of `theta`).
///
/// Where Theta-hat is near singular (|det| < 1e-3 |Theta-hat|_F^2, or zero) the exact inverse
/// would blow up the image velocity; the damped least-squares inverse
/// -(Theta^T Theta + mu^2 I)^{-1} Theta^T with mu = 1e-3 |Theta-hat|_F stays bounded by
/// 1 / (2 mu) and tends to the exact inverse as Theta-hat recovers. Theta-hat = 0 gives 0.
pub fn camera_estimate(theta: &Params) -> Matrix2<f64> {
    let th = Matrix2::new(theta[0], theta[1], theta[2], theta[3]);
    let n2 = th.norm_squared();
    if !(n2 > 0.0) || !n2.is_finite() {
        return Matrix2::zeros();
    }
    let det = th.determinant();
    if det.abs() >= CONDITION_FLOOR * n2 {
        let inv = Matrix2::new(th[(1, 1)], -th[(0, 1)], -th[(1, 0)], th[(0, 0)]) / det;
        return -inv;
    }
    let mu2 = CONDITION_FLOOR * CONDITION_FLOOR * n2;
    let a = th.transpose() * th + Matrix2::identity() * mu2;
    let det_a = a.determinant();
    let a_inv = Matrix2::new(a[(1, 1)], -a[(0, 1)], -a[(1, 0)], a[(0, 0)]) / det_a;
    -(a_inv * th.transpose())
}

/// The discrete form of [`ImageVelocity::Frames`]: the difference of consecutive frames over
/// their timestamps, low-passed with the exact first-order gain 1 - exp(-cutoff dt).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct FrameDifferences {
    last: Option<(Vector2<f64>, f64)>,
    estimate: Vector2<f64>,
}

impl FrameDifferences {
    /// Folds in a frame; frames not newer than the last one are ignored.
    pub(crate) fn push(&mut self, y_c: &Vector2<f64>, stamp: f64, cutoff: f64) {
        if let Some((y0, t0)) = self.last {
            let dt = stamp - t0;
            if !(dt > 0.0) {
                return;
            }
            let raw = (y_c - y0) / dt;
            let gain = 1.0 - (-cutoff * dt).exp();
            self.estimate += (raw - self.estimate) * gain;
        }
        self.last = Some((*y_c, stamp));
    }

    pub(crate) fn estimate(&self) -> Vector2<f64> {
        self.estimate
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn camera_estimate_inverts_theta_star() {
        let kp = Matrix2::new(0.8776, 0.4794, -0.2397, 0.4388);
        let th = -kp.try_inverse().unwrap();
        let theta = Params::from([th[(0, 0)], th[(0, 1)], th[(1, 0)], th[(1, 1)], 0.0, 0.0]);
        assert_relative_eq!(camera_estimate(&theta), kp, epsilon = 1e-12);
    }

    #[test]
    fn camera_estimate_stays_bounded_near_singular_theta() {
        // Rank one: the exact inverse does not exist.
        let theta = Params::from([1.0, 2.0, 2.0, 4.0, 0.0, 0.0]);
        let k = camera_estimate(&theta);
        assert!(k.iter().all(|x| x.is_finite()));
        let bound = 1.0 / (2.0 * CONDITION_FLOOR * 5.0);
        assert!(k.norm() <= 2.0 * bound, "{}", k.norm());
        assert_eq!(camera_estimate(&Params::zeros()), Matrix2::zeros());
    }

    #[test]
    fn frame_differences_converge_to_a_ramp_slope() {
        let mut f = FrameDifferences::default();
        let v = Vector2::new(3.0, -1.5);
        for k in 0..200 {
            let t = k as f64 / 30.0;
            f.push(&(v * t), t, 20.0);
        }
        assert_relative_eq!(f.estimate(), v, epsilon = 1e-9);
        // A repeated frame (same stamp) changes nothing.
        let before = f.estimate();
        f.push(&Vector2::new(1e3, 1e3), 199.0 / 30.0, 20.0);
        assert_eq!(f.estimate(), before);
    }

    /// Below the conditioning floor the estimate is the damped least-squares inverse of its
    /// rustdoc, computed here independently (nalgebra's general inverse of Theta^T Theta +
    /// mu^2 I): on a Theta-hat whose |det| lies between 1e-3 |Theta|_F^2 and 1e-3 / |Theta|_F^2,
    /// so that the floor's scaling with the norm decides the branch, and on one of rank one.
    #[test]
    fn camera_estimate_is_the_damped_inverse_below_the_floor() {
        let damped = |th: &Matrix2<f64>| {
            let mu = CONDITION_FLOOR * th.norm();
            let a = th.transpose() * th + Matrix2::identity() * (mu * mu);
            -(a.try_inverse().unwrap() * th.transpose())
        };
        // |Theta|_F^2 = 40.08, det = 0.02: 1e-3 / 40.08 = 2.5e-5 < 0.02 < 1e-3 * 40.08 = 0.04.
        let near = Matrix2::new(2.0, 4.0, 2.0, 4.01);
        let rank_one = Matrix2::new(1.0, 2.0, 2.0, 4.0);
        for th in [near, rank_one] {
            let theta = Params::from([th[(0, 0)], th[(0, 1)], th[(1, 0)], th[(1, 1)], 0.0, 0.0]);
            let k = camera_estimate(&theta);
            assert_relative_eq!(k, damped(&th), max_relative = 1e-12);
            // Far from the exact inverse, which the damping exists to avoid.
            if let Some(inv) = th.try_inverse() {
                assert!((k + inv).norm() > 0.5 * inv.norm(), "{k} {inv}");
            }
        }
        // Above the floor: the exact inverse, -Theta^-1.
        let well = Matrix2::new(2.0, 4.0, 2.0, 4.5);
        let theta = Params::from([2.0, 4.0, 2.0, 4.5, 0.0, 0.0]);
        assert_relative_eq!(
            camera_estimate(&theta),
            -well.try_inverse().unwrap(),
            max_relative = 1e-12
        );
    }

    /// The filter's gain is the exact first-order one, 1 - exp(-cutoff dt): from rest, a ramp's
    /// second frame gives its slope times that gain, the third the next step of the same
    /// recursion (an independent value for each).
    #[test]
    fn frame_differences_take_the_exact_first_order_gain() {
        let (v, cutoff, dt) = (Vector2::new(3.0, -1.5), 7.0, 0.04);
        let mut f = FrameDifferences::default();
        f.push(&Vector2::zeros(), 1.0, cutoff);
        assert_eq!(f.estimate(), Vector2::zeros());
        f.push(&(v * dt), 1.0 + dt, cutoff);
        let g = 1.0 - (-cutoff * dt).exp();
        assert_relative_eq!(f.estimate(), v * g, max_relative = 1e-12);
        // Uneven spacing: a gap of 2 dt has its own gain.
        f.push(&(v * (3.0 * dt)), 1.0 + 3.0 * dt, cutoff);
        let g2 = 1.0 - (-cutoff * 2.0 * dt).exp();
        assert_relative_eq!(f.estimate(), v * g + (v - v * g) * g2, max_relative = 1e-12);
    }
}
