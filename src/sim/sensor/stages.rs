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
