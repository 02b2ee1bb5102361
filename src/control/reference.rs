//! The external reference r(t) of (67)-(68) and the desired image trajectory model (66).

use nalgebra::Vector2;

use super::error::{finite, positive, ControlError};

/// A reference signal r(t) with exact first and second time derivatives.
pub trait ReferenceSignal {
    /// (r(t), dr/dt(t), d^2r/dt^2(t)).
    fn eval(&self, t: f64) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>);
}

impl<R: ReferenceSignal + ?Sized> ReferenceSignal for Box<R> {
    fn eval(&self, t: f64) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
        (**self).eval(t)
    }
}

impl<R: ReferenceSignal + ?Sized> ReferenceSignal for &R {
    fn eval(&self, t: f64) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
        (**self).eval(t)
    }
}

/// The two-tone reference of Section V, (67)-(68):
/// r_1 = a sin(w_r t) + c + d sin(1.5 w_r t),
/// r_2 = b sin(w_r t + sigma) + c + d sin(1.5 w_r t + sigma).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperReference {
    /// Amplitude a of (67).
    pub a: f64,
    /// Amplitude b of (68).
    pub b: f64,
    /// Offset c of (67)-(68).
    pub c: f64,
    /// Amplitude d of the 1.5 w_r tone of (67)-(68).
    pub d: f64,
    /// Angular frequency w_r (rad/s).
    pub w_r: f64,
    /// Phase sigma of (68) (rad).
    pub sigma: f64,
}

impl PaperReference {
    /// A reference (67)-(68) with the given constants; all must be finite.
    pub fn new(a: f64, b: f64, c: f64, d: f64, w_r: f64, sigma: f64) -> Result<Self, ControlError> {
        Ok(Self {
            a: finite("a", a)?,
            b: finite("b", b)?,
            c: finite("c", c)?,
            d: finite("d", d)?,
            w_r: finite("w_r", w_r)?,
            sigma: finite("sigma", sigma)?,
        })
    }

    /// Section V's values: a = b = d = 0.02, c = 0, w_r = 0.5 rad/s, sigma = 1.6 rad.
    pub fn paper_section_v() -> Self {
        Self {
            a: 0.02,
            b: 0.02,
            c: 0.0,
            d: 0.02,
            w_r: 0.5,
            sigma: 1.6,
        }
    }
}

/// One tone A sin(w t + p) and its two derivatives (sin and cos by the crate's own kernel,
/// within 1 ulp of 1 for |w t + p| <= 1e5 and a third of the C library's cost: the reference is
/// evaluated at every stage of the controller's update).
fn tone(amp: f64, w: f64, phase: f64, t: f64) -> (f64, f64, f64) {
    let (s, c) = crate::spatial::trig::sin_cos(w * t + phase);
    (amp * s, amp * w * c, -amp * w * w * s)
}

impl ReferenceSignal for PaperReference {
    fn eval(&self, t: f64) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
        let w = self.w_r;
        let (p1, d1, a1) = tone(self.a, w, 0.0, t);
        let (q1, e1, b1) = tone(self.d, 1.5 * w, 0.0, t);
        let (p2, d2, a2) = tone(self.b, w, self.sigma, t);
        let (q2, e2, b2) = tone(self.d, 1.5 * w, self.sigma, t);
        (
            Vector2::new(p1 + self.c + q1, p2 + self.c + q2),
            Vector2::new(d1 + e1, d2 + e2),
            Vector2::new(a1 + b1, a2 + b2),
        )
    }
}

/// An ellipse (a circle when the radii are equal) traversed at constant angular rate:
/// r(t) = centre + [r_x cos(omega t + phase), r_y sin(omega t + phase)].
///
/// Not in the paper; a pixel-space trajectory for the experiments.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipse {
    /// Centre of the ellipse.
    pub centre: Vector2<f64>,
    /// Semi-axes (r_x, r_y).
    pub radii: Vector2<f64>,
    /// Angular rate (rad/s); negative runs clockwise.
    pub omega: f64,
    /// Phase at t = 0 (rad).
    pub phase: f64,
}

impl Ellipse {
    /// An ellipse; every value must be finite.
    pub fn new(
        centre: Vector2<f64>,
        radii: Vector2<f64>,
        omega: f64,
        phase: f64,
    ) -> Result<Self, ControlError> {
        super::error::all_finite("centre", centre.iter())?;
        super::error::all_finite("radii", radii.iter())?;
        Ok(Self {
            centre,
            radii,
            omega: finite("omega", omega)?,
            phase: finite("phase", phase)?,
        })
    }
}

impl ReferenceSignal for Ellipse {
    fn eval(&self, t: f64) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
        let w = self.omega;
        let (s, c) = crate::spatial::trig::sin_cos(w * t + self.phase);
        let (rx, ry) = (self.radii.x, self.radii.y);
        (
            self.centre + Vector2::new(rx * c, ry * s),
            Vector2::new(-rx * w * s, ry * w * c),
            Vector2::new(-rx * w * w * c, -ry * w * w * s),
        )
    }
}

/// y^*_c and its first two time derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesiredSample {
    /// y^*_c.
    pub y: Vector2<f64>,
    /// dy^*_c/dt.
    pub y_dot: Vector2<f64>,
    /// d^2y^*_c/dt^2.
    pub y_ddot: Vector2<f64>,
}

/// The reference r and dr/dt at time `t` (see [`DesiredTrajectory::reference_at`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceAt {
    pub t: f64,
    pub r: Vector2<f64>,
    pub r_dot: Vector2<f64>,
}

/// The desired-trajectory model (66), generalised to a rate k > 0:
/// dy^*_c/dt = k (r - y^*_c); the paper's (66) is k = 1.
///
/// A continuous-time system with state y^*_c; its derivatives are exact in closed form:
/// d^2y^*_c/dt^2 = k (dr/dt - dy^*_c/dt).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesiredTrajectory<R> {
    reference: R,
    rate: f64,
}

impl<R: ReferenceSignal> DesiredTrajectory<R> {
    /// The paper's (66): dy^*_c/dt = -y^*_c + r.
    pub fn new(reference: R) -> Self {
        Self {
            reference,
            rate: 1.0,
        }
    }

    /// dy^*_c/dt = rate (r - y^*_c); `rate` must be > 0.
    pub fn with_rate(reference: R, rate: f64) -> Result<Self, ControlError> {
        Ok(Self {
            reference,
            rate: positive("rate", rate)?,
        })
    }

    /// The same trajectory with its reference boxed, the form a controller object owns.
    pub fn boxed(self) -> DesiredTrajectory<Box<dyn ReferenceSignal + Send>>
    where
        R: Send + 'static,
    {
        DesiredTrajectory {
            reference: Box::new(self.reference),
            rate: self.rate,
        }
    }

    /// The reference signal r.
    pub fn reference(&self) -> &R {
        &self.reference
    }

    /// The rate k (1 in (66)).
    pub fn rate(&self) -> f64 {
        self.rate
    }

    /// The default initial state y^*_c(t0) = r(t0) (design brief).
    pub fn initial_state(&self, t0: f64) -> Vector2<f64> {
        self.reference.eval(t0).0
    }

    /// dy^*_c/dt of (66) at time `t` and state `y_star`.
    pub fn derivative(&self, t: f64, y_star: &Vector2<f64>) -> Vector2<f64> {
        (self.reference.eval(t).0 - y_star) * self.rate
    }

    /// y^*_c, dy^*_c/dt and d^2y^*_c/dt^2 = k (dr/dt - dy^*_c/dt) at time `t` and state `y_star`.
    pub fn eval(&self, t: f64, y_star: &Vector2<f64>) -> DesiredSample {
        self.sample(&self.reference_at(t), y_star)
    }

    /// r and dr/dt at time `t`: what [`DesiredTrajectory::sample`] needs of the reference, for
    /// callers that use one time at several states (the stages of an integration step).
    pub fn reference_at(&self, t: f64) -> ReferenceAt {
        let (r, r_dot, _) = self.reference.eval(t);
        ReferenceAt { t, r, r_dot }
    }

    /// [`DesiredTrajectory::eval`] at the reference's time and state `y_star`.
    pub fn sample(&self, reference: &ReferenceAt, y_star: &Vector2<f64>) -> DesiredSample {
        let ReferenceAt { r, r_dot, .. } = *reference;
        let y_dot = (r - y_star) * self.rate;
        DesiredSample {
            y: *y_star,
            y_dot,
            y_ddot: (r_dot - y_dot) * self.rate,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn check_derivatives(sig: &dyn ReferenceSignal) {
        let h = 1e-5;
        for &t in &[0.0, 0.7, 3.1, 12.9] {
            let (r, rd, rdd) = sig.eval(t);
            let (rp, rdp, _) = sig.eval(t + h);
            let (rm, rdm, _) = sig.eval(t - h);
            assert_relative_eq!((rp - rm) / (2.0 * h), rd, epsilon = 1e-9);
            assert_relative_eq!((rdp - rdm) / (2.0 * h), rdd, epsilon = 1e-9);
            assert_relative_eq!((rp - 2.0 * r + rm) / (h * h), rdd, epsilon = 1e-5);
        }
    }

    #[test]
    fn paper_reference_matches_67_68_and_derivatives() {
        let p = PaperReference::paper_section_v();
        let t = 2.3;
        let (r, _, _) = p.eval(t);
        let r1 = 0.02 * (0.5 * t).sin() + 0.02 * (0.75 * t).sin();
        let r2 = 0.02 * (0.5 * t + 1.6).sin() + 0.02 * (0.75 * t + 1.6).sin();
        assert_relative_eq!(r, Vector2::new(r1, r2), epsilon = 1e-15);
        check_derivatives(&p);
        assert!(PaperReference::new(0.0, 0.0, 0.0, 0.0, f64::NAN, 0.0).is_err());
        // Every parameter its own value, the offset c included (Section V's is 0, where a
        // dropped or negated c changes nothing: cargo-mutants let `+ c -> - c` through).
        let (a, b, c, d, w, sigma) = (0.03, 0.05, 0.2, 0.01, 0.7, 0.4);
        let p = PaperReference::new(a, b, c, d, w, sigma).unwrap();
        let (r, _, _) = p.eval(t);
        let r1 = a * (w * t).sin() + c + d * (1.5 * w * t).sin();
        let r2 = b * (w * t + sigma).sin() + c + d * (1.5 * w * t + sigma).sin();
        assert_relative_eq!(r, Vector2::new(r1, r2), epsilon = 1e-15);
        check_derivatives(&p);
    }

    #[test]
    fn ellipse_is_on_its_curve_with_exact_derivatives() {
        let e = Ellipse::new(
            Vector2::new(320.0, 240.0),
            Vector2::new(80.0, 40.0),
            0.4,
            0.3,
        )
        .unwrap();
        for &t in &[0.0, 1.0, 5.5] {
            let d = e.eval(t).0 - e.centre;
            assert_relative_eq!(
                (d.x / 80.0).powi(2) + (d.y / 40.0).powi(2),
                1.0,
                epsilon = 1e-12
            );
        }
        // The phase where the printed form puts it: r(t) = c + (a cos(w t + phase), b sin(w t
        // + phase)) (a phase of the other sign is on the curve too).
        let (t, phase): (f64, f64) = (1.7, 0.3);
        let want = Vector2::new(
            320.0 + 80.0 * (0.4 * t + phase).cos(),
            240.0 + 40.0 * (0.4 * t + phase).sin(),
        );
        assert_relative_eq!(e.eval(t).0, want, epsilon = 1e-12);
        // Derivatives do not depend on the centre; a small one keeps the differences exact.
        let small = Ellipse::new(Vector2::new(3.2, 2.4), e.radii / 100.0, 0.4, 0.3).unwrap();
        check_derivatives(&small);
    }

    /// (66) with the paper's rate 1 and with rate k = 2.5 (dy^*_c/dt = k (r - y^*_c)): the
    /// sample's rate is k (r - y), `derivative` agrees, and d^2y^*_c/dt^2 is the central
    /// difference of dy^*_c/dt along the flow (a rate of 1 could not tell `* k` from `/ k`).
    #[test]
    fn desired_trajectory_66_second_derivative_is_exact() {
        for rate in [1.0, 2.5] {
            let traj =
                DesiredTrajectory::with_rate(PaperReference::paper_section_v(), rate).unwrap();
            assert_eq!(traj.rate(), rate);
            let y = Vector2::new(0.01, -0.02);
            let t = 1.3;
            let s = traj.eval(t, &y);
            let want = (traj.reference().eval(t).0 - y) * rate;
            assert_relative_eq!(s.y_dot, want, epsilon = 1e-15);
            assert_relative_eq!(traj.derivative(t, &y), want, epsilon = 1e-15);
            // d/dt of y_dot along the flow: central difference in (t, y).
            let h = 1e-6;
            let yp = y + s.y_dot * h;
            let ym = y - s.y_dot * h;
            let fd = (traj.derivative(t + h, &yp) - traj.derivative(t - h, &ym)) / (2.0 * h);
            assert_relative_eq!(fd, s.y_ddot, epsilon = 1e-8);
        }
        assert_eq!(
            DesiredTrajectory::new(PaperReference::paper_section_v()).rate(),
            1.0
        );
        assert!(DesiredTrajectory::with_rate(PaperReference::paper_section_v(), 0.0).is_err());
    }
}
