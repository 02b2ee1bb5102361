//! Inverse kinematics of a [`PlanarTask`]: damped Newton (Levenberg-Marquardt) on the task's own
//! 2 x 2 Jacobian, projected onto the joint limits, from several seeds.
//!
//! The caller's seed is tried first, so a reachable target near it is solved on the seed's
//! branch (elbow up or down). If that iteration stalls (a local minimum of the residual, a limit
//! in the way, a singular path), a deterministic grid of seeds over the limit box is tried,
//! nearest to the caller's seed first. A joint without a finite limit on one side (a continuous
//! joint) is spread one turn (pi rad, or 1 m for a prismatic joint) from the seed on that side.

use nalgebra::{Matrix2, Vector2};

use super::planar::PlanarTask;
use super::TaskError;
use crate::algorithms::{frame_jacobian, ReferenceFrame};
use crate::multibody::Data;

/// The residual (m) at which an iteration stops: rounding level for arm-sized kinematics.
const STOP: f64 = 1e-12;
/// The residual a solution must reach (the public contract).
const TOLERANCE: f64 = 1e-9;
/// Grid seeds per joint (their number is the square).
const GRID: usize = 5;
/// Iterations (accepted or rejected steps) per seed.
const ITERATIONS: usize = 100;

/// A joint's search interval: its limits, or a turn either side of the seed where unbounded.
pub(super) fn interval(lo: f64, hi: f64, seed: f64, rotational: bool) -> (f64, f64) {
    let reach = if rotational {
        std::f64::consts::PI
    } else {
        1.0
    };
    let a = if lo.is_finite() {
        lo
    } else {
        seed.min(hi) - reach
    };
    let b = if hi.is_finite() {
        hi
    } else {
        seed.max(a) + reach
    };
    (a, b)
}

impl PlanarTask {
    /// Joint angles that put the end link at in-plane coordinates `target_y`, starting from
    /// `seed`.
    ///
    /// Levenberg-Marquardt steps on this task's kinematics, kept within the joint limits, from
    /// the seed (clamped into the limits) and then, if that fails, from a grid of seeds over the
    /// limits, nearest to `seed` first. The result lies within the limits and reproduces the
    /// target to 1e-9 m, or the call fails with [`TaskError::IkFailed`] (target out of reach
    /// within the limits).
    pub fn inverse_kinematics(
        &self,
        target_y: &Vector2<f64>,
        seed: &Vector2<f64>,
    ) -> Result<Vector2<f64>, TaskError> {
        if !target_y.iter().all(|x| x.is_finite()) {
            return Err(TaskError::NonFinite("target"));
        }
        if !seed.iter().all(|x| x.is_finite()) {
            return Err(TaskError::NonFinite("seed"));
        }
        let joints = &self.model.joints[..2];
        let lo = Vector2::new(joints[0].limits.lower, joints[1].limits.lower);
        let hi = Vector2::new(joints[0].limits.upper, joints[1].limits.upper);
        let clamp = |q: Vector2<f64>| q.zip_zip_map(&lo, &hi, |x, l, h| x.max(l).min(h));
        let first = clamp(*seed);
        let box_ = [0, 1].map(|i| interval(lo[i], hi[i], first[i], joints[i].kind.is_rotational()));
        let mut grid: Vec<Vector2<f64>> = (0..GRID * GRID)
            .map(|k| {
                let at =
                    |(a, b): (f64, f64), i: usize| a + (b - a) * (i as f64 + 0.5) / GRID as f64;
                Vector2::new(at(box_[0], k / GRID), at(box_[1], k % GRID))
            })
            .collect();
        // Nearest to the seed first, distances in units of each joint's interval.
        let scaled = |q: &Vector2<f64>| {
            let d = q - first;
            let w = |i: usize| (box_[i].1 - box_[i].0).max(f64::MIN_POSITIVE);
            (d[0] / w(0)).hypot(d[1] / w(1))
        };
        grid.sort_by(|a, b| scaled(a).total_cmp(&scaled(b)));

        let mut data = Data::new(&self.model);
        let mut best = (f64::INFINITY, first);
        for q0 in std::iter::once(first).chain(grid) {
            let (q, residual) = self.damped_newton(&mut data, target_y, q0, &clamp)?;
            if residual <= TOLERANCE {
                return Ok(q);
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
                "no convergence within the joint limits from {} seeds (target out of reach?); \
                 closest at q = [{}, {}]",
                GRID * GRID + 1,
                q[0],
                q[1]
            ),
        })
    }

    /// In-plane position and 2 x 2 Jacobian at `q`.
    fn position_and_jacobian(
        &self,
        data: &mut Data,
        q: &Vector2<f64>,
    ) -> Result<(Vector2<f64>, Matrix2<f64>), TaskError> {
        let jac = frame_jacobian(
            &self.model,
            data,
            q.as_slice(),
            self.end_frame,
            ReferenceFrame::LocalWorldAligned,
        )?;
        let j = self.e.tr_mul(&jac.fixed_view::<3, 2>(0, 0));
        Ok((self.project(&data.o_m_f[self.end_frame].trans), j))
    }

    /// Levenberg-Marquardt from `q` (within the limits); each trial point is clamped into the
    /// limits. Returns the last accepted point and its residual.
    fn damped_newton(
        &self,
        data: &mut Data,
        target: &Vector2<f64>,
        mut q: Vector2<f64>,
        clamp: &impl Fn(Vector2<f64>) -> Vector2<f64>,
    ) -> Result<(Vector2<f64>, f64), TaskError> {
        let (y, mut j) = self.position_and_jacobian(data, &q)?;
        let mut err = target - y;
        let mut residual = err.norm();
        // The damping starts relative to J^T J's scale (m^2/rad^2 or dimensionless).
        let scale = j.tr_mul(&j).diagonal().max().max(1e-12);
        let mut mu = 1e-3 * scale;
        for _ in 0..ITERATIONS {
            if residual <= STOP {
                break;
            }
            let jtj = j.tr_mul(&j);
            let g = j.tr_mul(&err);
            let step = (jtj + Matrix2::identity() * mu)
                .try_inverse()
                .map(|inv| inv * g)
                .filter(|s| s.iter().all(|x| x.is_finite()));
            let trial = step.map(|s| clamp(q + s)).filter(|t| *t != q);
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
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector2;

    use crate::task::{PlanarTask, PlanarTaskSpec, TaskError};
    use crate::Model;

    /// A horizontal 2R arm (links 0.3 m and 0.2 m, axes z) with the two joints' types and limits.
    fn arm(j1: &str, j2: &str) -> PlanarTask {
        let link = |name: &str| {
            format!(
                r#"<link name="{name}"><inertial><mass value="1"/>
                   <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
                   </inertial></link>"#
            )
        };
        let urdf = format!(
            r#"<robot name="arm">{}{}{}<link name="ee"/>
               <joint name="j1" {j1}><parent link="base"/><child link="l1"/>
                 <axis xyz="0 0 1"/></joint>
               <joint name="j2" {j2}><parent link="l1"/><child link="l2"/>
                 <origin xyz="0.3 0 0"/><axis xyz="0 0 1"/></joint>
               <joint name="tip" type="fixed"><parent link="l2"/><child link="ee"/>
                 <origin xyz="0.2 0 0"/></joint></robot>"#,
            link("base"),
            link("l1"),
            link("l2")
        );
        let model = Model::from_urdf_str(&urdf).unwrap();
        PlanarTask::new(&model, &PlanarTaskSpec::new("ee", ["j1", "j2"])).unwrap()
    }

    const CONTINUOUS: &str = r#"type="continuous""#;

    fn revolute(lo: f64, hi: f64) -> String {
        format!(r#"type="revolute"><limit lower="{lo}" upper="{hi}" effort="1" velocity="1"/"#)
    }

    #[test]
    fn continuous_joints_from_any_seed() {
        let t = arm(CONTINUOUS, CONTINUOUS);
        let mut ws = t.workspace();
        for (q, seed) in [
            ([0.4, 1.1], [0.0, 0.0]),
            ([2.9, -2.0], [-3.0, 3.0]),
            ([7.0, 0.5], [0.0, -0.5]),
            ([-1.0, 2.8], [100.0, -40.0]),
        ] {
            let target = t.position(&mut ws, &Vector2::from(q)).unwrap();
            let found = t.inverse_kinematics(&target, &Vector2::from(seed)).unwrap();
            let err = (t.position(&mut ws, &found).unwrap() - target).norm();
            assert!(err <= 1e-9, "{q:?} from {seed:?}: {err:e}");
        }
    }

    #[test]
    fn the_limits_pick_the_branch_and_bound_the_reach() {
        // The elbow bends one way only: a seed on the other branch must still give q2 >= 0.
        let t = arm(&revolute(-3.0, 3.0), &revolute(0.0, 2.5));
        let mut ws = t.workspace();
        let target = t.position(&mut ws, &Vector2::new(0.2, 1.0)).unwrap();
        let q = t
            .inverse_kinematics(&target, &Vector2::new(1.2, -1.0))
            .unwrap();
        assert!((0.0..=2.5).contains(&q[1]), "{q:?}");
        assert!((t.position(&mut ws, &q).unwrap() - target).norm() <= 1e-9);
        // A seed outside the limits is clamped into them.
        let q = t
            .inverse_kinematics(&target, &Vector2::new(9.0, 9.0))
            .unwrap();
        assert!((q - Vector2::new(0.2, 1.0)).norm() < 1e-9, "{q:?}");
        // Reachable by the arm, not within j1's limits: a typed failure.
        let t = arm(&revolute(0.0, 0.5), &revolute(-2.5, 2.5));
        let target = Vector2::new(-0.4, 0.1);
        match t.inverse_kinematics(&target, &Vector2::new(0.2, 0.3)) {
            Err(TaskError::IkFailed { residual, .. }) => assert!(residual > 1e-3),
            other => panic!("{other:?}"),
        }
        // Out of reach, and non-finite input.
        assert!(matches!(
            t.inverse_kinematics(&Vector2::new(0.6, 0.0), &Vector2::zeros()),
            Err(TaskError::IkFailed { .. })
        ));
        assert!(matches!(
            t.inverse_kinematics(&Vector2::new(f64::NAN, 0.0), &Vector2::zeros()),
            Err(TaskError::NonFinite("target"))
        ));
    }
}
