//! Inverse kinematics of a [`RedundantTask`]: the end link at a point of the plane with k >= 2
//! joints, the solution nearest the caller's seed.
//!
//! With k > 2 joints the points of the plane are reached on a (k - 2)-dimensional set of
//! configurations, so "the" solution is chosen: the one that is locally nearest to the seed
//! (in the joint angles' Euclidean norm), which is what a start posture given by the user
//! means. Two stages:
//!
//! 1. Levenberg-Marquardt on the task residual with the 2 x k Jacobian, the minimum-norm damped
//!    step `J^T (J J^T + mu I)^-1 e`, each trial clamped into the joint limits (as the two-joint
//!    [`super::PlanarTask::inverse_kinematics`], of which it is the k-joint form: for k = 2 the
//!    step is the same);
//! 2. from that solution, steps along the null space of `J` towards the seed, `N (seed - q)`
//!    with `N = I - J^+ J`, each followed by stage 1 again to return to the target, accepted
//!    while they bring the solution nearer the seed. At the end the null-space part of
//!    `q - seed` vanishes (the first-order condition of the nearest solution), unless a joint
//!    limit stops the motion.
//!
//! If stage 1 does not reach the target from the seed (out of reach from there within the
//! limits, a singular path), it is tried from a deterministic set of seeds over the joints'
//! ranges (a Halton sequence), nearest to the seed first, and stage 2 pulls the solution found
//! towards the caller's seed.

use nalgebra::{DVector, Matrix2, Matrix2xX, Vector2};

use super::ik::interval;
use super::redundant::RedundantTask;
use super::TaskError;
use crate::multibody::Data;

/// The residual (m) at which an iteration stops: rounding level for arm-sized kinematics.
const STOP: f64 = 1e-12;
/// The residual a solution must reach (the public contract).
const TOLERANCE: f64 = 1e-9;
/// Fallback seeds per active joint.
const SEEDS_PER_JOINT: usize = 8;
/// Iterations of the projected Newton start from the seed.
const PROJECTED_ITERATIONS: usize = 30;
/// Iterations (accepted or rejected steps) of stage 1.
const ITERATIONS: usize = 100;
/// Null-space steps of stage 2 (each halved at most `HALVINGS` times).
const REFINEMENTS: usize = 50;
const HALVINGS: usize = 8;

impl RedundantTask {
    /// Joint angles that put the end link at in-plane coordinates `target_y`, the solution
    /// locally nearest to `seed` (k angles; see the module docs).
    ///
    /// The result lies within the joint limits and reproduces the target to 1e-9 m, or the
    /// call fails with [`TaskError::IkFailed`] (target out of reach within the limits). The
    /// seed is clamped into the limits first.
    ///
    /// ```
    /// use iivs::task::{RedundantTask, RedundantTaskSpec};
    /// use nalgebra::{DVector, Vector2};
    ///
    /// let path = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/ur5.urdf");
    /// let model = iivs::Model::from_urdf_file(path).unwrap();
    /// let active = ["shoulder_lift_joint", "elbow_joint", "wrist_1_joint"];
    /// let spec = RedundantTaskSpec::new("tool0", &active).with_valid_locks(&model);
    /// let task = RedundantTask::new(&model, &spec).unwrap();
    /// let seed = DVector::from_vec(vec![-1.2, 1.6, -1.9]);
    /// let target = task.position(&mut task.workspace(), &seed).unwrap() + Vector2::new(0.05, -0.02);
    /// let q = task.inverse_kinematics(&target, &seed).unwrap();
    /// assert!((task.position(&mut task.workspace(), &q).unwrap() - target).norm() < 1e-9);
    /// ```
    pub fn inverse_kinematics(
        &self,
        target_y: &Vector2<f64>,
        seed: &DVector<f64>,
    ) -> Result<DVector<f64>, TaskError> {
        if !target_y.iter().all(|x| x.is_finite()) {
            return Err(TaskError::NonFinite("target"));
        }
        self.check_state(&[(seed, "seed")])?;
        let limits: Vec<(f64, f64)> = (0..self.k()).map(|i| self.limits(i)).collect();
        let clamp = |q: DVector<f64>| {
            DVector::from_fn(q.len(), |i, _| q[i].max(limits[i].0).min(limits[i].1))
        };
        let first = clamp(seed.clone());
        let mut data = Data::new(self.model());
        let mut best = (f64::INFINITY, first.clone());
        let seeds = self.fallback_seeds(&first);
        let tried = seeds.len() + 1;
        if let Some(q) = self.projected_newton(&mut data, target_y, &first, &clamp)? {
            return self.nearest_to(&mut data, target_y, q, &first, &clamp);
        }
        for q0 in std::iter::once(first.clone()).chain(seeds) {
            let (q, residual) = self.damped_newton(&mut data, target_y, q0, &clamp)?;
            if residual <= TOLERANCE {
                return self.nearest_to(&mut data, target_y, q, &first, &clamp);
            }
            if !(residual >= best.0) {
                best = (residual, q);
            }
        }
        let (residual, q) = best;
        Err(TaskError::IkFailed {
            target: [target_y[0], target_y[1]],
            residual,
            reason: format!(
                "no convergence within the joint limits from {tried} seeds (target out of \
                 reach?); closest at q = {:?}",
                q.as_slice()
            ),
        })
    }

    /// Seeds spread over the joints' ranges (a Halton sequence of bases 2, 3, 5, ...), nearest
    /// to `first` first, distances in units of each joint's interval.
    fn fallback_seeds(&self, first: &DVector<f64>) -> Vec<DVector<f64>> {
        const PRIMES: [u32; 8] = [2, 3, 5, 7, 11, 13, 17, 19];
        let k = self.k();
        let boxes: Vec<(f64, f64)> = (0..k)
            .map(|i| {
                let (lo, hi) = self.limits(i);
                interval(
                    lo,
                    hi,
                    first[i],
                    self.model().joints[i].kind.is_rotational(),
                )
            })
            .collect();
        let width = |i: usize| (boxes[i].1 - boxes[i].0).max(f64::MIN_POSITIVE);
        let mut seeds: Vec<DVector<f64>> = (1..=SEEDS_PER_JOINT * k)
            .map(|n| {
                DVector::from_fn(k, |i, _| {
                    let (a, _) = boxes[i];
                    a + width(i) * radical_inverse(n as u32, PRIMES[i % PRIMES.len()])
                })
            })
            .collect();
        let scaled = |q: &DVector<f64>| {
            (0..k)
                .map(|i| ((q[i] - first[i]) / width(i)).powi(2))
                .sum::<f64>()
        };
        seeds.sort_by(|a, b| scaled(a).total_cmp(&scaled(b)));
        seeds
    }

    /// The nearest point to `seed` on the target's linearisation, iterated from the seed:
    /// `q <- seed + J^+ (e + J (q - seed))` (Gauss-Newton on the constrained least-distance
    /// problem). Its fixed point is a solution whose `q - seed` has no null-space part. `None`
    /// if it does not reach the target (far from the seed it need not converge; stage 1 takes
    /// over).
    fn projected_newton(
        &self,
        data: &mut Data,
        target: &Vector2<f64>,
        seed: &DVector<f64>,
        clamp: &impl Fn(DVector<f64>) -> DVector<f64>,
    ) -> Result<Option<DVector<f64>>, TaskError> {
        let mut q = seed.clone();
        for _ in 0..PROJECTED_ITERATIONS {
            let (y, j) = self.position_and_jacobian(data, &q)?;
            let Some(inv) = (&j * j.transpose()).try_inverse() else {
                return Ok(None);
            };
            let e = target - y;
            let next = clamp(seed + j.transpose() * (inv * (e + &j * (&q - seed))));
            if !next.iter().all(|x| x.is_finite()) {
                return Ok(None);
            }
            let moved = (&next - &q).norm();
            q = next;
            if e.norm() <= STOP && moved <= 1e-12 * (1.0 + q.norm()) {
                break;
            }
        }
        let (y, _) = self.position_and_jacobian(data, &q)?;
        Ok(((target - y).norm() <= TOLERANCE).then_some(q))
    }

    /// Stage 1: Levenberg-Marquardt from `q` (within the limits) with the minimum-norm damped
    /// step; each trial point is clamped into the limits. Returns the last accepted point and
    /// its residual.
    fn damped_newton(
        &self,
        data: &mut Data,
        target: &Vector2<f64>,
        mut q: DVector<f64>,
        clamp: &impl Fn(DVector<f64>) -> DVector<f64>,
    ) -> Result<(DVector<f64>, f64), TaskError> {
        let (y, mut j) = self.position_and_jacobian(data, &q)?;
        let mut err = target - y;
        let mut residual = err.norm();
        // The damping starts relative to J J^T's scale (m^2/rad^2 or dimensionless).
        let scale = (&j * j.transpose()).diagonal().max().max(1e-12);
        let mut mu = 1e-3 * scale;
        for _ in 0..ITERATIONS {
            if residual <= STOP {
                break;
            }
            let step = damped_step(&j, &err, mu);
            let trial = step.map(|s| clamp(&q + s)).filter(|t| *t != q);
            let Some(trial) = trial else {
                // The step vanished or went out of the limits entirely: stalled, unless more
                // damping (a shorter, more downhill step) helps.
                mu *= 10.0;
                if mu > 1e12 * scale {
                    break;
                }
                continue;
            };
            let (y_t, j_t) = self.position_and_jacobian(data, &trial)?;
            let err_t = target - y_t;
            let r_t = err_t.norm();
            if r_t < residual {
                let gain = residual - r_t;
                (q, j, err, residual) = (trial, j_t, err_t, r_t);
                mu = (mu * 0.2).max(1e-15 * scale);
                // A step that gains nothing relative to the residual: a local minimum.
                if gain <= 1e-14 * residual && residual > TOLERANCE {
                    break;
                }
            } else {
                mu *= 10.0;
                if mu > 1e12 * scale {
                    break;
                }
            }
        }
        Ok((q, residual))
    }

    /// Stage 2: from the solution `q`, null-space steps towards `seed`, each returned to the
    /// target by stage 1 and kept while the solution comes nearer the seed.
    fn nearest_to(
        &self,
        data: &mut Data,
        target: &Vector2<f64>,
        mut q: DVector<f64>,
        seed: &DVector<f64>,
        clamp: &impl Fn(DVector<f64>) -> DVector<f64>,
    ) -> Result<DVector<f64>, TaskError> {
        for _ in 0..REFINEMENTS {
            let (_, j) = self.position_and_jacobian(data, &q)?;
            let away = seed - &q;
            let Some(d) = null_space_part(&j, &away) else {
                break;
            };
            if d.norm() <= 1e-12 * (1.0 + away.norm()) {
                break;
            }
            let distance = away.norm();
            let mut step = 1.0;
            let mut moved = false;
            for _ in 0..HALVINGS {
                let (t, r) = self.damped_newton(data, target, clamp(&q + &d * step), clamp)?;
                if r <= TOLERANCE && (seed - &t).norm() < distance {
                    (q, moved) = (t, true);
                    break;
                }
                step *= 0.5;
            }
            if !moved {
                break;
            }
        }
        Ok(q)
    }
}

/// `J^T (J J^T + mu I)^-1 e`, the minimum-norm damped least-squares step (`None` if not
/// finite).
fn damped_step(j: &Matrix2xX<f64>, err: &Vector2<f64>, mu: f64) -> Option<DVector<f64>> {
    let inv = (j * j.transpose() + Matrix2::identity() * mu).try_inverse()?;
    let step = j.transpose() * (inv * err);
    step.iter().all(|x| x.is_finite()).then_some(step)
}

/// `(I - J^+ J) v` with `J^+ = J^T (J J^T)^-1` (`None` where `J` has not rank 2).
fn null_space_part(j: &Matrix2xX<f64>, v: &DVector<f64>) -> Option<DVector<f64>> {
    let inv = (j * j.transpose()).try_inverse()?;
    let part = v - j.transpose() * (inv * (j * v));
    part.iter().all(|x| x.is_finite()).then_some(part)
}

/// The radical inverse of `n` in `base`: the n-th point of the van der Corput sequence in
/// [0, 1).
fn radical_inverse(mut n: u32, base: u32) -> f64 {
    let (mut x, mut f) = (0.0, 1.0 / base as f64);
    while n > 0 {
        x += (n % base) as f64 * f;
        n /= base;
        f /= base as f64;
    }
    x
}

#[cfg(test)]
mod tests {
    use super::radical_inverse;

    #[test]
    fn the_radical_inverse_is_the_van_der_corput_sequence() {
        let base2: Vec<f64> = (1..=4).map(|n| radical_inverse(n, 2)).collect();
        assert_eq!(base2, [0.5, 0.25, 0.75, 0.125]);
        for (n, x) in [
            (1, 1.0 / 3.0),
            (2, 2.0 / 3.0),
            (3, 1.0 / 9.0),
            (4, 4.0 / 9.0),
        ] {
            assert!((radical_inverse(n, 3) - x).abs() < 1e-15);
        }
    }
}
