//! The library's sensor stages, each one camera effect (see [`super::SensorStage`]).
//!
//! Every stage is seeded through the sensor's one generator ([`super::CameraSensor`]), so a run
//! is reproducible; a stage draws from it only when its effect is on, so turning one effect on
//! leaves the others' draws where they were.

use nalgebra::Vector2;
use rand::rngs::SmallRng;
use rand::Rng;

use super::{Capture, SensorStage};

/// A standard normal deviate (Box-Muller, the cosine branch; two uniforms per deviate).
pub fn gaussian(rng: &mut SmallRng) -> f64 {
    let u1: f64 = rng.gen::<f64>().max(1e-300);
    let u2: f64 = rng.gen();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Exposure: a frame's point is the centroid of the image's motion over the exposure, the mean of
/// the true image over [stamp - time, stamp] (the trapezoid rule over the driver's stops, the
/// window's start interpolated; a window before the first stop starts there), not the instant's.
/// The first stage of the chain (noise and the rest act on the exposed centroid).
#[derive(Clone, Debug)]
pub struct Exposure {
    pub time: f64,
    /// (t, y_c) of the last [`EXPOSURE_TRAIL`] stops, a ring (allocated once).
    trail: Vec<(f64, Vector2<f64>)>,
    head: usize,
    len: usize,
}

/// The stops an [`Exposure`] keeps (4096: 4 s at a 1 ms control period).
pub const EXPOSURE_TRAIL: usize = 4096;

impl Exposure {
    /// An exposure of `time` s.
    pub fn new(time: f64) -> Self {
        Self {
            time,
            trail: vec![(f64::NEG_INFINITY, Vector2::zeros()); EXPOSURE_TRAIL],
            head: 0,
            len: 0,
        }
    }

    /// The k-th newest stop (0 = newest).
    fn newest(&self, k: usize) -> (f64, Vector2<f64>) {
        let n = self.trail.len();
        self.trail[(self.head + n - 1 - k) % n]
    }

    /// The mean of the piecewise-linear image over [a, b] (b at or before the newest stop), or
    /// the image at b for an empty window; `None` without a stop.
    pub fn mean(&self, a: f64, b: f64) -> Option<Vector2<f64>> {
        if self.len == 0 {
            return None;
        }
        let (mut integral, mut covered) = (Vector2::zeros(), 0.0);
        let mut at_b = self.newest(0).1;
        for k in 0..self.len.saturating_sub(1) {
            let ((t1, y1), (t0, y0)) = (self.newest(k), self.newest(k + 1));
            let y = |t: f64| {
                if t1 > t0 {
                    y0 + (y1 - y0) * ((t - t0) / (t1 - t0))
                } else {
                    y1
                }
            };
            if t0 <= b && b <= t1 {
                at_b = y(b);
            }
            let (lo, hi) = (t0.max(a), t1.min(b));
            if hi > lo {
                integral += (y(lo) + y(hi)) * (0.5 * (hi - lo));
                covered += hi - lo;
            }
            if t0 <= a {
                break;
            }
        }
        Some(if covered > 0.0 {
            integral / covered
        } else {
            at_b
        })
    }
}

impl SensorStage for Exposure {
    fn frame(&mut self, c: &mut Capture, _rng: &mut SmallRng) -> bool {
        if let Some(m) = self.mean(c.stamp - self.time, c.stamp) {
            c.y_c = m;
        }
        true
    }

    fn wants_images(&self) -> bool {
        true
    }

    fn image(&mut self, t: f64, y_c: &Vector2<f64>) {
        self.trail[self.head] = (t, *y_c);
        self.head = (self.head + 1) % self.trail.len();
        self.len = (self.len + 1).min(self.trail.len());
    }
}

/// Gaussian pixel noise of standard deviation `std` (px) on each coordinate of the centroid.
#[derive(Clone, Debug)]
pub struct Noise {
    pub std: f64,
}

impl SensorStage for Noise {
    fn frame(&mut self, c: &mut Capture, rng: &mut SmallRng) -> bool {
        if self.std > 0.0 {
            c.y_c.x += self.std * gaussian(rng);
            c.y_c.y += self.std * gaussian(rng);
        }
        true
    }
}

/// The centroid rounded to a multiple of `step` px (0: exact).
#[derive(Clone, Debug)]
pub struct Quantisation {
    pub step: f64,
}

impl SensorStage for Quantisation {
    fn frame(&mut self, c: &mut Capture, _rng: &mut SmallRng) -> bool {
        if self.step > 0.0 {
            c.y_c = c.y_c.map(|u| (u / self.step).round() * self.step);
        }
        true
    }
}

/// A frame whose point is replaced, with probability `rate`, by a wrong detection uniform in the
/// image (the `resolution` in px; a disc of `spread` px about the true point when the image is
/// unbounded).
#[derive(Clone, Debug)]
pub struct Outliers {
    pub rate: f64,
    pub resolution: [f64; 2],
    pub spread: f64,
}

impl SensorStage for Outliers {
    fn frame(&mut self, c: &mut Capture, rng: &mut SmallRng) -> bool {
        if self.rate > 0.0 && rng.gen::<f64>() < self.rate {
            let (a, b): (f64, f64) = (rng.gen(), rng.gen());
            c.y_c = if self.resolution.iter().all(|r| r.is_finite()) {
                Vector2::new(
                    a * (self.resolution[0] - 1.0),
                    b * (self.resolution[1] - 1.0),
                )
            } else {
                c.y_c + self.spread * Vector2::new(2.0 * a - 1.0, 2.0 * b - 1.0)
            };
            c.outlier = true;
        }
        true
    }
}

/// Frames lost: at random with probability `rate` each, in bursts (a loss starts a run of
/// `burst` consecutive lost captures, the first included), and all those captured inside a
/// blackout `[start, end)` (s).
#[derive(Clone, Debug, Default)]
pub struct Dropout {
    pub rate: f64,
    pub burst: usize,
    pub blackouts: Vec<[f64; 2]>,
    /// Captures still to lose in the current burst.
    left: usize,
}

impl Dropout {
    pub fn new(rate: f64, burst: usize, blackouts: Vec<[f64; 2]>) -> Self {
        Self {
            rate,
            burst: burst.max(1),
            blackouts,
            left: 0,
        }
    }
}

impl SensorStage for Dropout {
    fn frame(&mut self, c: &mut Capture, rng: &mut SmallRng) -> bool {
        let t = c.instant;
        let blackout = self.blackouts.iter().any(|b| t >= b[0] && t < b[1]);
        if self.left > 0 {
            self.left -= 1;
            return false;
        }
        let random = self.rate > 0.0 && rng.gen::<f64>() < self.rate;
        if random {
            self.left = self.burst - 1;
        }
        !(random || blackout)
    }
}

/// Failed centroids: each time of `at` NaNs the first frame due at or after it (the capture
/// that stands for the frames due in ((first - 1) T, (next - 1) T]).
#[derive(Clone, Debug)]
pub struct NanFrames {
    pub at: Vec<f64>,
}

impl SensorStage for NanFrames {
    fn frame(&mut self, c: &mut Capture, _rng: &mut SmallRng) -> bool {
        let eps = 1e-9 * c.period;
        let from = (c.frames.0 as f64 - 1.0) * c.period;
        let to = (c.frames.1 as f64 - 1.0) * c.period;
        if self.at.iter().any(|&tf| tf > from + eps && tf <= to + eps) {
            c.y_c = Vector2::repeat(f64::NAN);
            return false;
        }
        true
    }
}

/// A centroid outside the image (`resolution`, px) or not finite is no detection: lost.
#[derive(Clone, Debug)]
pub struct ImageBounds {
    pub resolution: [f64; 2],
}

impl SensorStage for ImageBounds {
    fn frame(&mut self, c: &mut Capture, _rng: &mut SmallRng) -> bool {
        let (y, r) = (c.y_c, self.resolution);
        let inside = y.x >= 0.0 && y.x <= r[0] - 1.0 && y.y >= 0.0 && y.y <= r[1] - 1.0;
        inside && y.iter().all(|u| u.is_finite())
    }
}

/// Delivery `latency` s after capture, plus a jitter uniform in [0, `jitter`] s per frame.
#[derive(Clone, Debug)]
pub struct Latency {
    pub latency: f64,
    pub jitter: f64,
}

impl SensorStage for Latency {
    fn frame(&mut self, c: &mut Capture, rng: &mut SmallRng) -> bool {
        c.available_at = c.stamp + self.latency;
        if self.jitter > 0.0 {
            c.available_at += self.jitter * rng.gen::<f64>();
        }
        true
    }
}

/// Backlash: a dead band of full width `width` (rad) per joint between the motor side (the
/// encoders, where the dynamics act) and the link side (what the camera sees): the link angle is
/// the play operator of the motor angle, so at every reversal the link stands still until the
/// motor has crossed the band.
#[derive(Clone, Debug)]
pub struct Backlash {
    pub width: Vector2<f64>,
    link: Option<Vector2<f64>>,
}

impl Backlash {
    pub fn new(width: [f64; 2]) -> Self {
        Self {
            width: Vector2::from(width),
            link: None,
        }
    }
}

/// The play operator: the link angle moves only when the motor angle leaves the band around it.
pub fn play(link: f64, motor: f64, width: f64) -> f64 {
    link.clamp(motor - 0.5 * width, motor + 0.5 * width)
}

impl SensorStage for Backlash {
    fn frame(&mut self, _c: &mut Capture, _rng: &mut SmallRng) -> bool {
        true
    }

    fn observe(&mut self, q: &Vector2<f64>) {
        let link = self.link.get_or_insert(*q);
        for i in 0..2 {
            link[i] = play(link[i], q[i], self.width[i]);
        }
    }

    fn seen_joints(&self, q: &Vector2<f64>) -> Vector2<f64> {
        // A joint without play is seen where it is (its link state is the motor's anyway,
        // and a driver that never calls `observe` must not freeze it).
        let link = self.link.unwrap_or(*q);
        Vector2::from_fn(|i, _| if self.width[i] > 0.0 { link[i] } else { q[i] })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn play_operator_holds_inside_the_band() {
        assert_eq!(play(0.0, 0.004, 0.01), 0.0);
        assert!((play(0.0, 0.008, 0.01) - 0.003).abs() < 1e-15);
        assert!((play(0.003, -0.01, 0.01) + 0.005).abs() < 1e-15);
        assert_eq!(play(0.2, 0.7, 0.0), 0.7);
    }

    /// The exposure's centroid of a linear motion is its midpoint (the trapezoid rule is exact),
    /// of a quadratic one the mean (1/T) int y within the rule's error; a window before the
    /// first stop starts there.
    #[test]
    fn an_exposure_averages_the_image_over_its_window() {
        let mut e = Exposure::new(0.02);
        let y = |t: f64| Vector2::new(3.0 * t + 1.0, -2.0 * t);
        for k in 0..=100 {
            let t = k as f64 * 1e-3;
            e.image(t, &y(t));
        }
        let mut c = capture(0.1);
        assert!(e.frame(&mut c, &mut SmallRng::seed_from_u64(0)));
        assert!((c.y_c - y(0.09)).norm() < 1e-12, "{}", c.y_c);
        // A window starting between stops: [0.0755, 0.0955] has its midpoint at 0.0855.
        let m = e.mean(0.0755, 0.0955).unwrap();
        assert!((m - y(0.0855)).norm() < 1e-12, "{m}");
        // Before the first stop: the window [-0.01, 0.01] is taken from 0, midpoint 0.005.
        assert!((e.mean(-0.01, 0.01).unwrap() - y(0.005)).norm() < 1e-12);
        // An empty window: the point at its end.
        assert!((e.mean(0.05, 0.05).unwrap() - y(0.05)).norm() < 1e-12);
        // Quadratic: the mean of t^2 over [0.08, 0.1] is (0.1^3 - 0.08^3) / (3 0.02), the
        // trapezoid's error h^2 / 6 = 1.7e-7 for the second derivative 2.
        let mut q = Exposure::new(0.02);
        for k in 0..=100 {
            let t = k as f64 * 1e-3;
            q.image(t, &Vector2::new(t * t, 0.0));
        }
        let exact = (0.1f64.powi(3) - 0.08f64.powi(3)) / 0.06;
        let got = q.mean(0.08, 0.1).unwrap().x;
        assert!(
            (got - exact).abs() < 2e-7 && (got - exact).abs() > 1e-8,
            "{got} vs {exact}"
        );
    }

    fn capture(t: f64) -> Capture {
        Capture::at(t, t, Vector2::new(100.3, 200.7), (0, 1), 0.1)
    }

    /// A burst of 3 loses the capture that started it and the two after it; the fraction lost
    /// at rate p with bursts of b is p b / (1 + p (b - 1)) (a renewal: a loss costs b captures).
    #[test]
    fn dropout_bursts_lose_runs_of_the_burst_length() {
        let mut rng = SmallRng::seed_from_u64(7);
        let mut d = Dropout::new(0.1, 3, vec![]);
        let n = 200_000;
        let mut lost = Vec::with_capacity(n);
        for k in 0..n {
            lost.push(!d.frame(&mut capture(k as f64), &mut rng));
        }
        let runs: Vec<usize> = lost
            .split(|l| !l)
            .filter(|r| !r.is_empty())
            .map(|r| r.len())
            .collect();
        assert!(runs.iter().all(|&r| r % 3 == 0), "runs of whole bursts");
        let frac = lost.iter().filter(|&&l| l).count() as f64 / n as f64;
        let expected = 0.1 * 3.0 / (1.0 + 0.1 * 2.0);
        assert!((frac - expected).abs() < 0.005, "{frac} vs {expected}");
    }

    /// Quantisation rounds to the grid; noise has the asked standard deviation.
    #[test]
    fn quantisation_and_noise_have_their_formulas() {
        let mut rng = SmallRng::seed_from_u64(1);
        let mut c = capture(0.0);
        Quantisation { step: 0.5 }.frame(&mut c, &mut rng);
        assert_eq!(c.y_c, Vector2::new(100.5, 200.5));
        let mut n = Noise { std: 2.0 };
        let (mut s1, mut s2, k) = (0.0, 0.0, 100_000);
        for _ in 0..k {
            let mut c = capture(0.0);
            n.frame(&mut c, &mut rng);
            let e = c.y_c.x - 100.3;
            s1 += e;
            s2 += e * e;
        }
        let (mean, var) = (s1 / k as f64, s2 / k as f64 - (s1 / k as f64).powi(2));
        assert!(
            mean.abs() < 0.03 && (var.sqrt() - 2.0).abs() < 0.02,
            "{mean} {var}"
        );
    }

    /// Outliers replace the point at the asked rate, inside the image.
    #[test]
    fn outliers_replace_the_point_at_their_rate_inside_the_image() {
        let mut rng = SmallRng::seed_from_u64(3);
        let mut o = Outliers {
            rate: 0.2,
            resolution: [640.0, 480.0],
            spread: 0.0,
        };
        let k = 50_000;
        let mut hits = 0;
        for _ in 0..k {
            let mut c = capture(0.0);
            o.frame(&mut c, &mut rng);
            if c.outlier {
                hits += 1;
                assert!(c.y_c.x >= 0.0 && c.y_c.x <= 639.0 && c.y_c.y <= 479.0);
            } else {
                assert_eq!(c.y_c, Vector2::new(100.3, 200.7));
            }
        }
        assert!((hits as f64 / k as f64 - 0.2).abs() < 0.01);
    }

    /// Latency delays delivery by its value plus a jitter within [0, jitter].
    #[test]
    fn latency_and_jitter_bound_the_delivery() {
        let mut rng = SmallRng::seed_from_u64(5);
        let mut l = Latency {
            latency: 0.035,
            jitter: 0.01,
        };
        for k in 0..1000 {
            let mut c = capture(k as f64 * 0.1);
            l.frame(&mut c, &mut rng);
            let d = c.available_at - c.stamp;
            assert!((0.035..=0.045).contains(&d), "{d}");
        }
    }
}
