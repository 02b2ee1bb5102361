//! The reduced model in closed form when its two joints turn about parallel axes: what a
//! simulator evaluates four times per RK4 step, at a tenth of the spatial algorithms' cost.

use nalgebra::{Matrix2, Matrix3x2, Matrix6x2, Vector2, Vector3, Vector6};

use super::TaskError;
use crate::algorithms::{coriolis_matrix, crba_and_nonlinear_effects, frame_placement};
use crate::multibody::{Data, JointKind, Model};
use crate::spatial::trig::sin_cos;
use crate::spatial::Motion;

/// The joint-space dynamics `M(q)`, `C(q, qd)`, `G(q)`, the end point `p(q)` and its in-plane
/// coordinates `y(q)`, and the world joint subspaces of a planar task's reduced model whose two
/// joints are rotational about parallel axes (the arms of Sections V and VI when their URDFs
/// state the axes exactly), in closed form.
///
/// Rotations about one axis commute, so with `phi = q_1 + sigma q_2` the second body's angle
/// about it (`sigma = +1` when the two axes point the same way, `-1` when opposite):
/// - `M(q) = A + B cos q_2 + S sin q_2`: each body's inertia about the common axis is unchanged
///   by the rotation, and the offset between the axes enters through `cos q_2` and `sin q_2`;
/// - `C(q, qd)` from `M` by the Christoffel symbols (`dM/dt = C + C^T`, the split
///   [`crate::algorithms::coriolis_matrix`] makes): as `M` depends on `q_2` alone, with
///   `M' = dM/dq_2`, `C = [M'_11 qd_2 / 2, M'_11 qd_1 / 2 + M'_12 qd_2; -M'_11 qd_1 / 2,
///   M'_22 qd_2 / 2]`;
/// - `G(q) = (g_1(q_1) + g_2(phi), sigma g_2(phi))` with `g_k(x) = c_k cos x + s_k sin x`, the
///   derivatives of the bodies' potential energies;
/// - `p(q) = p_0 + a cos q_1 + b sin q_1 + c cos phi + d sin phi`, and `y` its projection;
/// - the first joint's world subspace is fixed, the second's `u_0 + u cos q_1 + v sin q_1`.
///
/// [`ParallelAxes::identify`] reads the coefficients off the spatial algorithms at a few
/// configurations and checks every form against them at sixteen others; a model they do not
/// fit to round-off (a prismatic joint, axes not parallel to the last bit) gets none, and its
/// users keep the spatial algorithms.
#[derive(Clone, Debug, PartialEq)]
pub struct ParallelAxes {
    sigma: f64,
    /// `A`, `B`, `S` of `M(q)`.
    m: [Matrix2<f64>; 3],
    /// `c_1`, `s_1`, `c_2`, `s_2` of `G(q)`.
    g: [f64; 4],
    /// `p_0`, `a`, `b`, `c`, `d` of `p(q)`, and of `y(q)`.
    p: [Vector3<f64>; 5],
    y: [Vector2<f64>; 5],
    /// The first joint's world subspace, and `u_0`, `u`, `v` of the second's.
    s0: Vector6<f64>,
    s1: [Vector6<f64>; 3],
}

/// Everything [`ParallelAxes::terms`] gives at `(q, qd)`.
#[derive(Clone, Debug, PartialEq)]
pub struct ClosedTerms {
    /// The end point `p`, its in-plane coordinates `y` and their rate `J qd`.
    pub position: Vector3<f64>,
    pub y: Vector2<f64>,
    pub yd: Vector2<f64>,
    /// `J = dy/dq` and its time derivative.
    pub j: Matrix2<f64>,
    pub jdot: Matrix2<f64>,
    pub m: Matrix2<f64>,
    pub c: Matrix2<f64>,
    pub g: Vector2<f64>,
    /// World joint subspaces and their rates.
    pub o_s: Matrix6x2<f64>,
    pub o_sdot: Matrix6x2<f64>,
}

/// What [`ParallelAxes::kinematics`] gives at `(q, qd)`: the kinematic part of
/// [`ClosedTerms`].
#[derive(Clone, Debug, PartialEq)]
pub struct ClosedKinematics {
    pub position: Vector3<f64>,
    pub y: Vector2<f64>,
    pub yd: Vector2<f64>,
    pub j: Matrix2<f64>,
    pub jdot: Matrix2<f64>,
}

/// How far (relative to each quantity's scale) the closed forms may be from the spatial
/// algorithms at the check configurations: round-off, three orders of magnitude over.
const FIT_TOLERANCE: f64 = 1e-12;

/// `y` and its parts `a cos q_1 + b sin q_1` and `c cos phi + d sin phi`, with their derivatives
/// by `q_1` and by `phi`.
struct InPlane {
    y: Vector2<f64>,
    first: Vector2<f64>,
    second: Vector2<f64>,
    first_rate: Vector2<f64>,
    second_rate: Vector2<f64>,
}

/// The cosines and sines of one configuration.
struct Angles {
    c1: f64,
    s1: f64,
    c2: f64,
    s2: f64,
    cphi: f64,
    sphi: f64,
}

impl ParallelAxes {
    /// The closed forms of a two-joint `model` with end frame `end_frame` and in-plane axes
    /// `e` about `origin` (`y = e^T (p - origin)`), or `None` when they do not hold for it (see
    /// the type's documentation).
    pub fn identify(
        model: &Model,
        end_frame: usize,
        e: &Matrix3x2<f64>,
        origin: &Vector3<f64>,
    ) -> Option<Self> {
        let rotational = |k: &JointKind| matches!(k, JointKind::Revolute | JointKind::Continuous);
        let chain = model.joints.len() == 2 && model.joints[1].parent == Some(0);
        if !chain || !model.joints.iter().all(|j| rotational(&j.kind)) {
            return None;
        }
        let mut sp = Spatial {
            model,
            data: Data::new(model),
            end_frame,
        };
        let fit = Self::fit(&mut sp, e, origin).ok()?;
        fit.check(&mut sp, e).ok()?.then_some(fit)
    }

    /// The coefficients from the spatial algorithms (at rest) at the configurations that
    /// isolate them.
    fn fit(sp: &mut Spatial, e: &Matrix3x2<f64>, origin: &Vector3<f64>) -> Result<Self, TaskError> {
        use std::f64::consts::{FRAC_PI_2 as HALF_PI, PI};
        // At rest at q = 0, i.e. (q_1, phi) = (0, 0).
        let t00 = sp.at(&Vector2::zeros(), &Vector2::zeros())?;
        // Spatial vectors are (linear; angular).
        let axes = (
            t00.o_s.fixed_view::<3, 1>(3, 0),
            t00.o_s.fixed_view::<3, 1>(3, 1),
        );
        let sigma = if axes.0.dot(&axes.1) >= 0.0 {
            1.0
        } else {
            -1.0
        };
        // Every term at (q_1, phi), q_2 = sigma (phi - q_1); at rest h = G.
        let mut at = |q1: f64, phi: f64| {
            let q = Vector2::new(q1, sigma * (phi - q1));
            sp.at(&q, &Vector2::zeros())
        };
        let (tpp, t0p) = (at(PI, PI)?, at(0.0, PI)?);
        let (th0, t0h, thh) = (at(HALF_PI, 0.0)?, at(0.0, HALF_PI)?, at(HALF_PI, HALF_PI)?);
        // M at q_2 = 0, pi, sigma pi/2: A + B, A - B, A + sigma S.
        let a = (t00.m + t0p.m) * 0.5;
        let m = [a, (t00.m - t0p.m) * 0.5, (t0h.m - a) * sigma];
        // G at (q_1, phi) = (0, 0), (0, pi/2), (pi/2, 0).
        let (c2, s2) = (sigma * t00.h.y, sigma * t0h.h.y);
        let g = [t00.h.x - c2, th0.h.x - c2, c2, s2];
        // p at (q_1, phi) = (0, 0), (pi, pi), (0, pi), (pi/2, 0), (0, pi/2).
        let p0 = (t00.p + tpp.p) * 0.5;
        let (a_plus_c, a_minus_c) = (t00.p - p0, t0p.p - p0);
        let (pa, pc) = ((a_plus_c + a_minus_c) * 0.5, (a_plus_c - a_minus_c) * 0.5);
        let p = [p0, pa, th0.p - p0 - pc, pc, t0h.p - p0 - pa];
        let project = |v: &Vector3<f64>| e.tr_mul(v);
        let y = [
            project(&(p0 - origin)),
            project(&p[1]),
            project(&p[2]),
            project(&p[3]),
            project(&p[4]),
        ];
        // The second subspace at q_1 = 0, pi, pi/2.
        let (s_0, s_pi, s_half) = (t00.o_s.column(1), tpp.o_s.column(1), thh.o_s.column(1));
        let u0 = (s_0 + s_pi) * 0.5;
        Ok(Self {
            sigma,
            m,
            g,
            p,
            y,
            s0: t00.o_s.column(0).into_owned(),
            s1: [u0, s_0 - u0, s_half - u0],
        })
    }

    /// Whether every form matches the spatial algorithms at configurations and velocities
    /// spread over a turn of each joint.
    fn check(&self, sp: &mut Spatial, e: &Matrix3x2<f64>) -> Result<bool, TaskError> {
        let mut worst = Fit::default();
        for k in 0..16 {
            // A fixed, irregular spread (golden-ratio steps): no two points alike.
            let u = |i: f64| ((k as f64 + 1.0) * (0.618_033_988_749_895 * i)).fract() * 2.0 - 1.0;
            let q = Vector2::new(u(1.0), u(2.0)) * std::f64::consts::PI;
            let qd = Vector2::new(u(3.0), u(5.0)) * 4.0;
            let (s, c) = (sp.at(&q, &qd)?, self.terms(&q, &qd));
            let h = c.c * qd + c.g;
            worst.add(&[
                (s.m - c.m).amax(),
                (s.c - c.c).amax().max((s.h - h).amax()),
                (s.p - c.position)
                    .amax()
                    .max((e.tr_mul(&s.pd) - c.yd).amax()),
                (s.o_s - c.o_s).amax().max((s.o_sdot - c.o_sdot).amax()),
            ]);
            // Velocities up to 4 rad/s: C qd and the rates up to 16 and 4 times M and p.
            let (m, p, o_s) = (s.m.amax(), s.p.amax(), s.o_s.amax());
            worst.scale(&[m, s.h.amax() + 16.0 * m, 4.0 * p, 4.0 * o_s]);
        }
        Ok(worst.within(FIT_TOLERANCE))
    }

    fn angles(&self, q: &Vector2<f64>) -> Angles {
        let (s1, c1) = sin_cos(q.x);
        let (s2, c2) = sin_cos(q.y);
        let s2s = self.sigma * s2;
        Angles {
            c1,
            s1,
            c2,
            s2,
            cphi: c1 * c2 - s1 * s2s,
            sphi: s1 * c2 + c1 * s2s,
        }
    }

    /// `M(q)` and `dM/dq_2`.
    fn mass_and_rate(&self, t: &Angles) -> (Matrix2<f64>, Matrix2<f64>) {
        let [a, b, s] = &self.m;
        (a + b * t.c2 + s * t.s2, s * t.c2 - b * t.s2)
    }

    /// `M(q)` and `h(q, qd) = C(q, qd) qd + G(q)`: what forward dynamics needs.
    pub fn dynamics(&self, q: &Vector2<f64>, qd: &Vector2<f64>) -> (Matrix2<f64>, Vector2<f64>) {
        let t = self.angles(q);
        let (m, dm) = self.mass_and_rate(&t);
        let g = self.gravity_at(&t);
        let h = Vector2::new(
            qd.y * (dm[(0, 0)] * qd.x + dm[(0, 1)] * qd.y) + g.x,
            0.5 * (dm[(1, 1)] * qd.y * qd.y - dm[(0, 0)] * qd.x * qd.x) + g.y,
        );
        (m, h)
    }

    /// `G(q)`.
    pub fn gravity(&self, q: &Vector2<f64>) -> Vector2<f64> {
        self.gravity_at(&self.angles(q))
    }

    fn gravity_at(&self, t: &Angles) -> Vector2<f64> {
        let [c1, s1, c2, s2] = self.g;
        let second = c2 * t.cphi + s2 * t.sphi;
        Vector2::new(c1 * t.c1 + s1 * t.s1 + second, self.sigma * second)
    }

    /// `y(q)`.
    pub fn position(&self, q: &Vector2<f64>) -> Vector2<f64> {
        self.in_plane(&self.angles(q)).y
    }

    /// `y(q)` and its rate `J(q) qd`.
    pub fn position_velocity(
        &self,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
    ) -> (Vector2<f64>, Vector2<f64>) {
        let plane = self.in_plane(&self.angles(q));
        (plane.y, self.jacobian(&plane) * qd)
    }

    /// `y` and its two rotating parts with their derivatives.
    fn in_plane(&self, t: &Angles) -> InPlane {
        let [y0, a, b, c, d] = &self.y;
        let (first, second) = (a * t.c1 + b * t.s1, c * t.cphi + d * t.sphi);
        InPlane {
            y: y0 + first + second,
            first,
            second,
            // d/dx (u cos x + v sin x) = v cos x - u sin x.
            first_rate: b * t.c1 - a * t.s1,
            second_rate: d * t.cphi - c * t.sphi,
        }
    }

    /// `J = [dy/dq_1, dy/dq_2]`, with `d phi / dq_2 = sigma`.
    fn jacobian(&self, plane: &InPlane) -> Matrix2<f64> {
        let second = plane.second_rate;
        Matrix2::from_columns(&[plane.first_rate + second, second * self.sigma])
    }

    /// The kinematic terms at `(q, qd)` alone: `p`, `y`, `J qd`, `J` and its rate.
    pub fn kinematics(&self, q: &Vector2<f64>, qd: &Vector2<f64>) -> ClosedKinematics {
        self.kinematics_at(&self.angles(q), qd)
    }

    fn kinematics_at(&self, t: &Angles, qd: &Vector2<f64>) -> ClosedKinematics {
        let phi_rate = qd.x + self.sigma * qd.y;
        let plane = self.in_plane(t);
        let j = self.jacobian(&plane);
        // The second derivatives of u cos x + v sin x are minus the terms themselves.
        let second_acc = -plane.second * phi_rate;
        let jdot =
            Matrix2::from_columns(&[-plane.first * qd.x + second_acc, second_acc * self.sigma]);
        let [p0, pa, pb, pc, pd] = &self.p;
        ClosedKinematics {
            position: p0 + pa * t.c1 + pb * t.s1 + pc * t.cphi + pd * t.sphi,
            y: plane.y,
            yd: j * qd,
            j,
            jdot,
        }
    }

    /// Every term at `(q, qd)`.
    pub fn terms(&self, q: &Vector2<f64>, qd: &Vector2<f64>) -> ClosedTerms {
        let t = self.angles(q);
        let k = self.kinematics_at(&t, qd);
        let (m, dm) = self.mass_and_rate(&t);
        let half = 0.5 * dm[(0, 0)];
        let c = Matrix2::new(
            half * qd.y,
            half * qd.x + dm[(0, 1)] * qd.y,
            -half * qd.x,
            0.5 * dm[(1, 1)] * qd.y,
        );
        let [u0, u, v] = &self.s1;
        let o_s = Matrix6x2::from_columns(&[self.s0, u0 + u * t.c1 + v * t.s1]);
        let o_sdot = Matrix6x2::from_columns(&[Vector6::zeros(), (v * t.c1 - u * t.s1) * qd.x]);
        ClosedTerms {
            position: k.position,
            y: k.y,
            yd: k.yd,
            j: k.j,
            jdot: k.jdot,
            m,
            c,
            g: self.gravity_at(&t),
            o_s,
            o_sdot,
        }
    }
}

/// The largest misfit of each checked quantity and its scale.
#[derive(Default)]
struct Fit {
    error: [f64; 4],
    scale: [f64; 4],
}

impl Fit {
    fn add(&mut self, errors: &[f64; 4]) {
        for (w, e) in self.error.iter_mut().zip(errors) {
            // NaN stays: it fails the comparison below.
            *w = if e.is_nan() { f64::NAN } else { w.max(*e) };
        }
    }

    fn scale(&mut self, scales: &[f64; 4]) {
        for (w, s) in self.scale.iter_mut().zip(scales) {
            *w = w.max(*s);
        }
    }

    fn within(&self, tolerance: f64) -> bool {
        self.error
            .iter()
            .zip(&self.scale)
            .all(|(e, s)| *e <= tolerance * s.max(f64::MIN_POSITIVE))
    }
}

/// The spatial algorithms' values, for the fit and its check.
struct SpatialTerms {
    m: Matrix2<f64>,
    h: Vector2<f64>,
    c: Matrix2<f64>,
    /// The end point and its world velocity.
    p: Vector3<f64>,
    pd: Vector3<f64>,
    o_s: Matrix6x2<f64>,
    o_sdot: Matrix6x2<f64>,
}

/// The spatial algorithms on the two-joint model.
struct Spatial<'a> {
    model: &'a Model,
    data: Data,
    end_frame: usize,
}

impl Spatial<'_> {
    fn at(&mut self, q: &Vector2<f64>, qd: &Vector2<f64>) -> Result<SpatialTerms, TaskError> {
        let (model, data) = (self.model, &mut self.data);
        let (q, qd) = (q.as_slice(), qd.as_slice());
        let (m, h) = crba_and_nonlinear_effects(model, data, q, qd)?;
        let (m, h) = (Matrix2::from_fn(|r, c| m[(r, c)]), Vector2::new(h[0], h[1]));
        let p = frame_placement(model, data, self.end_frame)?.trans;
        let twist = model.frames[self.end_frame]
            .parent_joint
            .map_or(Motion::zero(), |j| data.o_v[j]);
        let pd = twist.linear + twist.angular.cross(&p);
        let c = coriolis_matrix(model, data, q, qd)?;
        let c = Matrix2::from_fn(|r, k| c[(r, k)]);
        let column = |s: &[Motion], i: usize| s[i].to_vector();
        let o_s = Matrix6x2::from_columns(&[column(&data.o_s, 0), column(&data.o_s, 1)]);
        let o_sdot = Matrix6x2::from_columns(&[column(&data.o_sdot, 0), column(&data.o_sdot, 1)]);
        Ok(SpatialTerms {
            m,
            h,
            c,
            p,
            pd,
            o_s,
            o_sdot,
        })
    }
}
