//! The implicit (backward-Euler) discretisation of the switching term of (31), after Acary and
//! Brogliato (Systems & Control Letters, 2010) and Brogliato and Polyakov's tutorial (2021).
//!
//! With the force held over a sampling period T, the nominal model predicts
//! H-hat (s_next - s) / T = -K_D s_next - u, u in rho Sgn(s_next), where Sgn is the set-valued
//! sign (s/|s| for s != 0, the closed unit ball at 0). Writing A = (H-hat + T K_D) / T (symmetric
//! positive definite) and sigma = A^{-1} (H-hat / T) s, the value s would take without the
//! switching term, the inclusion is
//!
//! ```text
//! A s_next = A sigma - u,    u in rho Sgn(s_next).
//! ```
//!
//! It has exactly one solution ([`implicit_switching`]): if |A sigma| <= rho the switching term
//! brings s to zero within the period (u = A sigma, s_next = 0: no chattering); otherwise
//! s_next = (A + mu I)^{-1} A sigma with the unique mu > 0 that makes |u| = mu |s_next| = rho.
//! The applied force is F-hat + H-hat (s_next - s) / T = F-hat - K_D s_next - u
//! ([`implicit_force`]).
//!
//! # Stability: the condition on H^-1 H-hat, and alpha
//!
//! The chattering is gone for any T and rho, but not every instability. Inside the ball
//! (|A sigma| <= rho, where a tracking loop spends its time) the law is the linear gain
//! F = F-hat - H-hat s / T. The plant's task dynamics (25), with s of (28) (dy/dt = dy_r/dt + s),
//! are H ds/dt = F - (H d^2y_r/dt^2 + D dy_r/dt + W) - D s; over one period with the force held,
//!
//! ```text
//! s_next = (I - H^-1 H-hat - T H^-1 D) s + T H^-1 (F-hat - H d^2y_r/dt^2 - D dy_r/dt - W) + O(T^2).
//! ```
//!
//! H^-1 H-hat = H^-1/2 (H^-1/2 H-hat H^-1/2) H^1/2 is similar to a symmetric positive definite
//! matrix: its eigenvalues r_i are real and positive, and those of the homogeneous map are
//! 1 - r_i (plus O(T)). The sampled loop is stable only while
//!
//! ```text
//! lambda_max(H^-1 H-hat) < 2,
//! ```
//!
//! whatever T and rho: a shorter period does not help (it removes only the O(T) terms), and a
//! plant lighter than half the model makes every sample overshoot s = 0 by more than it started
//! (measured on Section V sampled at 1 ms: plant mass 0.45 of the model chatters at up to 7.8
//! kN m, 0.25 diverges at t = 3.19 s). With J the task Jacobian, H = J^-T M J^-1 and
//! H-hat = J^-T M-hat J^-1, so H^-1 H-hat = J M^-1 M-hat J^-1 has the eigenvalues of M^-1 M-hat:
//! the condition is one on the joint inertias, and [`crate::task::inertia_ratio_bound`] bounds
//! it from the uncertainty model ((1 - f) M-hat <= M for links scaled by at most the fraction
//! f: lambda_max <= 1 / (1 - f); m_min I <= M and M-hat <= m-hat_max I: lambda_max <=
//! m-hat_max / m_min).
//!
//! The law's design parameter alpha in (0, 1] ([`super::RobustLaw::with_implicit_alpha`])
//! trades the dead-beat step for robustness: the law plans with the inertia alpha H-hat (A =
//! (alpha H-hat + T K_D) / T, sigma = A^-1 (alpha H-hat / T) s, F = F-hat + alpha H-hat (s_next -
//! s) / T). Inside the ball F = F-hat - alpha H-hat s / T: on the nominal model s_next = (1 -
//! alpha) s, on the plant the map is I - alpha H^-1 H-hat, stable for
//!
//! ```text
//! alpha lambda_max(H^-1 H-hat) < 2.
//! ```
//!
//! If the ratio's eigenvalues lie in [r_lo, r_hi], alpha = 2 / (r_lo + r_hi) makes the
//! contraction max_i |1 - alpha r_i| = (r_hi - r_lo) / (r_hi + r_lo) the smallest; for links
//! scaled within 1 +- f that is alpha = 1 - f^2. Outside the ball |u| = rho along s_next: the
//! switching part is bounded, as in (31).
//!
//! The explicit law (69) is the gain (rho/epsilon + K_D) inside its layer and needs
//! T (rho/epsilon + k_d) / lambda_min(H-hat) < 2 in addition (rho of (70) makes that number 22
//! at 1 ms in Section V).

use nalgebra::{Matrix2, SymmetricEigen, Vector2};

/// One sample of the implicit law: the sliding part of the force, F - F-hat = alpha H-hat
/// (s_next - s) / T, the planned s_next and the switching term u (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImplicitStep {
    /// F - F-hat.
    pub force: Vector2<f64>,
    /// The s_next the law plans for (with the inertia alpha H-hat).
    pub s_next: Vector2<f64>,
    /// u in rho Sgn(s_next).
    pub u: Vector2<f64>,
}

/// Why [`implicit_force`] gave no force.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImplicitFailure {
    /// H-hat + T K_D is not symmetric positive definite (or not finite).
    IndefiniteMetric,
    /// sigma = A^-1 (alpha H-hat / T) s is not finite (s or the product overflowed).
    NonFiniteSigma,
}

/// The implicit law at one sample: with H_e = alpha H-hat, A = (H_e + T K_D) / T and
/// sigma = A^-1 H_e s / T, solves A s_next = A sigma - u, u in rho Sgn(s_next)
/// ([`implicit_switching`]) and returns F - F-hat = H_e (s_next - s) / T = -K_D s_next - u.
/// alpha = 1 is the dead-beat law; see the module docs for the stability condition
/// alpha lambda_max(H^-1 H-hat) < 2.
pub fn implicit_force(
    h_hat: &Matrix2<f64>,
    k_d: &Vector2<f64>,
    s: &Vector2<f64>,
    rho: f64,
    period: f64,
    alpha: f64,
) -> Result<ImplicitStep, ImplicitFailure> {
    let h_e = h_hat * alpha;
    let a = (h_e + Matrix2::from_diagonal(k_d) * period) / period;
    let a_inv = a.try_inverse().ok_or(ImplicitFailure::IndefiniteMetric)?;
    let sigma = a_inv * (h_e * s) / period;
    if !sigma.iter().all(|v| v.is_finite()) && h_e.iter().all(|v| v.is_finite()) {
        return Err(ImplicitFailure::NonFiniteSigma);
    }
    let (s_next, u) =
        implicit_switching(&a, &sigma, rho).ok_or(ImplicitFailure::IndefiniteMetric)?;
    Ok(ImplicitStep {
        force: h_e * (s_next - s) / period,
        s_next,
        u,
    })
}

/// Solves A s = A sigma - u, u in rho Sgn(s), for symmetric positive definite A and rho >= 0.
/// Returns (s_next, u). `None` if A is not positive definite or an input is not finite.
///
/// Outside the ball (|A sigma| > rho) the solution is s = (A + mu I)^{-1} A sigma, u = mu s,
/// with the unique mu > 0 where |u| = rho. The root is sought in t = 1/mu, where, in A's
/// eigenbasis (eigenvalues l_i, b = A sigma with components c_i), u_i = c_i / (1 + l_i t):
/// phi(t) = 1/|u(t)| - 1/rho is exactly linear for a scalar metric and close to it otherwise
/// (the secular-equation form of Moré and Sorensen), so a Newton step safeguarded by a bracket
/// converges in a few iterations whatever the conditioning.
pub fn implicit_switching(
    a: &Matrix2<f64>,
    sigma: &Vector2<f64>,
    rho: f64,
) -> Option<(Vector2<f64>, Vector2<f64>)> {
    if !(rho >= 0.0) || !rho.is_finite() || !a.iter().chain(sigma.iter()).all(|x| x.is_finite()) {
        return None;
    }
    let sym = (a + a.transpose()) * 0.5;
    // Positive definite (Sylvester) before anything else; the eigenvectors only outside the
    // ball, where the root is sought (inside, the common case of a tracking loop, they cost
    // more than the rest of the solve).
    if !(sym[(0, 0)] > 0.0 && sym.determinant() > 0.0) {
        return None;
    }
    let b = sym * sigma;
    let nb = b.norm();
    if nb <= rho {
        return Some((Vector2::zeros(), b));
    }
    if rho == 0.0 {
        return Some((sigma.to_owned(), Vector2::zeros()));
    }
    let eig = SymmetricEigen::new(sym);
    let l = eig.eigenvalues;
    if !(l[0] > 0.0 && l[1] > 0.0) {
        return None;
    }
    let c = eig.eigenvectors.transpose() * b;
    let (t, _) = switching_root(&l, &c, nb, rho);
    // u = c_i / (1 + l_i t) in the eigenbasis; s = t u. Scaled onto |u| = rho exactly (the root
    // is found to a few ulps of rho; the scale removes the rest).
    let ue = Vector2::new(c[0] / (1.0 + l[0] * t), c[1] / (1.0 + l[1] * t));
    let u_norm = ue.norm();
    if !(u_norm > 0.0) || !t.is_finite() {
        return None;
    }
    let u = eig.eigenvectors * (ue * (rho / u_norm));
    Some((u * t, u))
}

/// The root t > 0 of |u(t)| = rho, |u(t)|^2 = sum_i (c_i / (1 + l_i t))^2, for |c| = nb > rho,
/// and the iterations it took (its tests hold the count to the few the module docs promise).
fn switching_root(l: &Vector2<f64>, c: &Vector2<f64>, nb: f64, rho: f64) -> (f64, usize) {
    let (lmin, lmax) = (l[0].min(l[1]), l[0].max(l[1]));
    // nb / (1 + lmax t) <= |u(t)| <= nb / (1 + lmin t): the root lies in [lo, hi].
    let mut lo = (nb / rho - 1.0) / lmax;
    let mut hi = (nb / rho - 1.0) / lmin;
    // Start from the bracket end whose bound is the tighter one near the root: the geometric
    // mean is within the bracket and good for any conditioning.
    let mut t = (lo * hi).sqrt();
    if !(t > lo && t < hi) {
        t = 0.5 * (lo + hi);
    }
    for iteration in 1..=ROOT_ITERATIONS {
        let (d0, d1) = (1.0 + l[0] * t, 1.0 + l[1] * t);
        let (u0, u1) = (c[0] / d0, c[1] / d1);
        let h = (u0 * u0 + u1 * u1).sqrt();
        if (h - rho).abs() <= 4.0 * f64::EPSILON * rho {
            return (t, iteration);
        }
        // |u| falls as t grows.
        if h > rho {
            lo = t;
        } else {
            hi = t;
        }
        if hi - lo <= 4.0 * f64::EPSILON * hi {
            return (0.5 * (lo + hi), iteration);
        }
        // phi = 1/h - 1/rho; dphi/dt = -h'/h^2, h' = -sum_i l_i u_i^2 / d_i / h.
        let dh = -(l[0] * u0 * u0 / d0 + l[1] * u1 * u1 / d1) / h;
        let phi = 1.0 / h - 1.0 / rho;
        let dphi = -dh / (h * h);
        let newton = t - phi / dphi;
        t = if newton >= lo && newton <= hi && newton.is_finite() {
            newton
        } else {
            0.5 * (lo + hi)
        };
    }
    (t, ROOT_ITERATIONS)
}

/// The most iterations of [`switching_root`] (bisection alone halves the bracket to rounding
/// in about 60).
const ROOT_ITERATIONS: usize = 100;

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use rand::rngs::SmallRng;
    use rand::{Rng, SeedableRng};

    fn check(a: Matrix2<f64>, sigma: Vector2<f64>, rho: f64) {
        let (s, u) = implicit_switching(&a, &sigma, rho).unwrap();
        // The inclusion itself: A s + u = A sigma, u in rho Sgn(s).
        assert_relative_eq!(
            a * s + u,
            a * sigma,
            epsilon = 1e-12 * (1.0 + (a * sigma).norm())
        );
        if s.norm() > 0.0 && rho > 0.0 {
            assert_relative_eq!(u.norm(), rho, epsilon = 1e-10 * rho.max(1.0));
            assert_relative_eq!(u / u.norm(), s / s.norm(), epsilon = 1e-9);
        } else {
            assert!(u.norm() <= rho * (1.0 + 1e-12));
        }
    }

    #[test]
    fn solves_the_inclusion_inside_and_outside_the_ball() {
        let a = Matrix2::new(3.0, 0.7, 0.7, 0.4);
        check(a, Vector2::new(0.01, -0.02), 1.0); // |A sigma| < rho: s_next = 0
        check(a, Vector2::new(2.0, -5.0), 1.0);
        check(a, Vector2::new(2.0, -5.0), 1e-9);
        check(
            Matrix2::new(1e6, 0.0, 0.0, 1e-3),
            Vector2::new(1.0, 1.0),
            10.0,
        );
        check(Matrix2::identity(), Vector2::new(0.3, 0.4), 0.0);
        let (s, _) = implicit_switching(&a, &Vector2::new(0.01, -0.02), 1.0).unwrap();
        assert_eq!(s, Vector2::zeros());
    }

    /// A random symmetric positive definite metric: eigenvalues 10^U(-3, 3) with a condition
    /// number up to 1e5, eigenvectors at a uniform angle.
    fn random_metric(rng: &mut SmallRng) -> Matrix2<f64> {
        let l0 = 10f64.powf(rng.gen_range(-3.0..3.0));
        let l1 = l0 * 10f64.powf(rng.gen_range(0.0..5.0));
        let (sn, cs) = rng.gen_range(0.0..std::f64::consts::PI).sin_cos();
        let r = Matrix2::new(cs, -sn, sn, cs);
        let a = r * Matrix2::new(l0, 0.0, 0.0, l1) * r.transpose();
        (a + a.transpose()) * 0.5 // exactly symmetric, as the solver reads it
    }

    /// The inclusion itself, not only its residual: outside the ball |u| = rho with u along
    /// s (u = rho s/|s|) and A s + u = A sigma; inside, s = 0 and u = A sigma.
    fn assert_inclusion(a: &Matrix2<f64>, sigma: &Vector2<f64>, rho: f64) {
        let (s, u) = implicit_switching(a, sigma, rho).unwrap();
        let b = a * sigma;
        let cond = {
            let e = a.symmetric_eigenvalues();
            e.max() / e.min()
        };
        assert_relative_eq!(a * s + u, b, epsilon = 1e-13 * cond * b.norm().max(rho));
        if b.norm() <= rho {
            assert_eq!(s, Vector2::zeros(), "inside the ball: {a} {sigma} {rho}");
            assert_eq!(u, b);
        } else {
            assert!(s.norm() > 0.0, "outside the ball s != 0: {a} {sigma} {rho}");
            assert_relative_eq!(u.norm(), rho, max_relative = 1e-13);
            assert_relative_eq!(u, s * (rho / s.norm()), epsilon = 1e-12 * rho);
        }
    }

    #[test]
    fn random_metrics_satisfy_the_inclusion() {
        let mut rng = SmallRng::seed_from_u64(0x1d5);
        for case in 0..100_000 {
            let a = random_metric(&mut rng);
            let sigma = Vector2::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0))
                * 10f64.powf(rng.gen_range(-4.0..4.0));
            let nb = (a * sigma).norm();
            // Mostly outside the ball, by factors from 1 + 1e-9 to 1e6, some inside, and some
            // on its boundary |A sigma| = rho.
            let rho = match case % 10 {
                0 => nb * rng.gen_range(1.0..10.0),
                1 => nb,
                2 => nb * (1.0 - 1e-12),
                3 => nb * (1.0 - 1e-9),
                _ => nb / 10f64.powf(rng.gen_range(0.0..6.0)),
            };
            assert_inclusion(&a, &sigma, rho);
        }
    }

    /// The root search converges in a few iterations whatever the conditioning (the module
    /// docs' claim): over 1e5 random eigenvalue pairs with condition numbers up to 1e5 and
    /// |c| / rho from 1 + 1e-9 to 1e6, |u(t)| = rho to 1e-13 and no search takes more than
    /// `MAX` iterations, `MEAN` on average (the measured 15 and 3.81, with a margin); a
    /// search that falls back to bisection takes 40 or more.
    #[test]
    fn the_root_search_takes_a_few_newton_steps() {
        const MAX: usize = 20;
        const MEAN: f64 = 4.2;
        let mut rng = SmallRng::seed_from_u64(0x2007);
        let (mut worst, mut total) = (0, 0usize);
        let n = 100_000;
        for _ in 0..n {
            let l0 = 10f64.powf(rng.gen_range(-3.0..3.0));
            let l = Vector2::new(l0, l0 * 10f64.powf(rng.gen_range(0.0..5.0)));
            let l = if rng.gen_bool(0.5) {
                l
            } else {
                Vector2::new(l.y, l.x)
            };
            let c = Vector2::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0));
            let nb = c.norm();
            let rho = nb / (1.0 + 1e-9 + 10f64.powf(rng.gen_range(-9.0..6.0)));
            let (t, iterations) = switching_root(&l, &c, nb, rho);
            let h = (c[0] / (1.0 + l[0] * t)).hypot(c[1] / (1.0 + l[1] * t));
            assert_relative_eq!(h, rho, max_relative = 1e-13);
            worst = worst.max(iterations);
            total += iterations;
        }
        let mean = total as f64 / n as f64;
        eprintln!("root search: at most {worst} iterations, {mean:.2} on average");
        assert!(
            worst <= MAX && mean <= MEAN,
            "{worst} at most, {mean} on average"
        );
    }

    /// Far outside the ball (|A sigma| / rho from 1e6 to 1e30, the root t up to 1e33) the
    /// search still ends on |u| = rho, before its iteration cap: a bracket test that fired on
    /// a narrow ratio rather than a narrow width would return the bracket's midpoint there.
    #[test]
    fn the_root_search_holds_far_outside_the_ball() {
        let mut rng = SmallRng::seed_from_u64(0x2612);
        let mut worst = 0;
        for _ in 0..100_000 {
            let l0 = 10f64.powf(rng.gen_range(-3.0..3.0));
            let l = Vector2::new(l0, l0 * 10f64.powf(rng.gen_range(0.0..5.0)));
            let c = Vector2::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0));
            let nb = c.norm();
            let rho = nb / 10f64.powf(rng.gen_range(6.0..30.0));
            let (t, iterations) = switching_root(&l, &c, nb, rho);
            let h = (c[0] / (1.0 + l[0] * t)).hypot(c[1] / (1.0 + l[1] * t));
            assert_relative_eq!(h, rho, max_relative = 1e-13);
            worst = worst.max(iterations);
        }
        assert!(worst < ROOT_ITERATIONS, "{worst} iterations");
    }

    /// An independent check on diagonal metrics: mu by plain bisection on |u(mu)| =
    /// |(mu b_i / (a_i + mu))_i| = rho, with no eigenbasis and no Newton step.
    #[test]
    fn diagonal_metrics_match_a_bisection() {
        let mut rng = SmallRng::seed_from_u64(7);
        for _ in 0..20_000 {
            let a = [
                10f64.powf(rng.gen_range(-3.0..3.0)),
                10f64.powf(rng.gen_range(-3.0..3.0)),
            ];
            let sigma = Vector2::new(rng.gen_range(-2.0..2.0), rng.gen_range(-2.0..2.0));
            let b = [a[0] * sigma[0], a[1] * sigma[1]];
            let nb = b[0].hypot(b[1]);
            let rho = nb / 10f64.powf(rng.gen_range(0.01..4.0));
            let u_of = |mu: f64| [mu * b[0] / (a[0] + mu), mu * b[1] / (a[1] + mu)];
            let (mut lo, mut hi) = (0.0, 1.0);
            while u_of(hi)[0].hypot(u_of(hi)[1]) < rho {
                hi *= 2.0;
            }
            for _ in 0..400 {
                let mid = 0.5 * (lo + hi);
                let u = u_of(mid);
                if u[0].hypot(u[1]) < rho {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let mu = 0.5 * (lo + hi);
            let expect_s = Vector2::new(b[0] / (a[0] + mu), b[1] / (a[1] + mu));
            let am = Matrix2::new(a[0], 0.0, 0.0, a[1]);
            let (s, u) = implicit_switching(&am, &sigma, rho).unwrap();
            assert_relative_eq!(s, expect_s, epsilon = 1e-10 * expect_s.norm());
            assert_relative_eq!(u.norm(), rho, max_relative = 1e-13);
            // Along an axis the solve is the scalar one: s = sigma (1 - rho / (a |sigma|)).
            let axis = Vector2::new(sigma[0], 0.0);
            if a[0] * sigma[0].abs() > rho {
                let (s, _) = implicit_switching(&am, &axis, rho).unwrap();
                let expect = sigma[0] * (1.0 - rho / (a[0] * sigma[0].abs()));
                assert_relative_eq!(s[0], expect, max_relative = 1e-12);
                assert_eq!(s[1], 0.0);
            }
        }
    }

    #[test]
    fn scalar_metric_is_the_radial_shrink() {
        // A = a I: s_next = sigma (1 - rho / (a |sigma|)) outside the ball.
        let sigma = Vector2::new(3.0, 4.0);
        let (s, _) = implicit_switching(&(Matrix2::identity() * 2.0), &sigma, 4.0).unwrap();
        assert_relative_eq!(s, sigma * (1.0 - 4.0 / 10.0), epsilon = 1e-13);
    }

    #[test]
    fn refuses_an_indefinite_metric_and_nan() {
        assert!(
            implicit_switching(&Matrix2::new(1.0, 0.0, 0.0, -1.0), &Vector2::x(), 1.0).is_none()
        );
        assert!(implicit_switching(&Matrix2::identity(), &Vector2::x(), f64::NAN).is_none());
        // Each input checked on its own: a negative or infinite rho, a non-finite metric entry
        // or sigma, every other input fine (outside the ball, and inside it).
        let (a, x) = (Matrix2::new(2.0, 0.5, 0.5, 1.0), Vector2::new(0.3, -0.2));
        for rho in [0.1, 10.0] {
            assert!(implicit_switching(&a, &x, rho).is_some());
            assert!(implicit_switching(&a, &x, -rho).is_none(), "rho = {}", -rho);
            let bad_a = Matrix2::new(2.0, f64::INFINITY, 0.5, 1.0);
            assert!(implicit_switching(&bad_a, &x, rho).is_none());
            let bad_x = Vector2::new(0.3, f64::NAN);
            assert!(implicit_switching(&a, &bad_x, rho).is_none());
        }
        assert!(implicit_switching(&a, &x, f64::INFINITY).is_none());
        // Refused inside the ball too (where no root is sought), definite of the wrong sign and
        // semi-definite included.
        for a in [
            Matrix2::new(1.0, 0.0, 0.0, -1.0),
            Matrix2::new(-1.0, 0.0, 0.0, -2.0),
            Matrix2::new(1.0, 1.0, 1.0, 1.0),
            Matrix2::new(1.0, 3.0, -1.0, 1.0 + 1e-9),
        ] {
            let sym = (a + a.transpose()) * 0.5;
            let definite = SymmetricEigen::new(sym)
                .eigenvalues
                .iter()
                .all(|&l| l > 0.0);
            let solved = implicit_switching(&a, &Vector2::new(1e-3, 2e-3), 10.0);
            assert_eq!(solved.is_some(), definite, "{a}");
        }
    }

    /// A random symmetric positive definite 2 x 2 with eigenvalues in [lo, hi].
    fn random_spd(rng: &mut SmallRng, lo: f64, hi: f64) -> Matrix2<f64> {
        let (l0, l1) = (rng.gen_range(lo..hi), rng.gen_range(lo..hi));
        let (sn, cs) = rng.gen_range(0.0..std::f64::consts::PI).sin_cos();
        let r = Matrix2::new(cs, -sn, sn, cs);
        let a = r * Matrix2::new(l0, 0.0, 0.0, l1) * r.transpose();
        (a + a.transpose()) * 0.5
    }

    /// The force is what the module docs say: H_e (s_next - s) / T = -K_D s_next - u with
    /// H_e = alpha H-hat, u in rho Sgn(s_next) of the inclusion in the metric
    /// (H_e + T K_D) / T; inside the ball exactly -alpha H-hat s / T.
    #[test]
    fn implicit_force_is_the_backward_euler_step_with_alpha() {
        let mut rng = SmallRng::seed_from_u64(32);
        for case in 0..2000 {
            let h = random_spd(&mut rng, 0.1, 5.0);
            let k_d = Vector2::new(rng.gen_range(0.5..5.0), rng.gen_range(0.5..5.0));
            let s = Vector2::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0));
            let (t, alpha) = (
                10f64.powf(rng.gen_range(-4.0..-1.0)),
                rng.gen_range(0.05..1.0),
            );
            let h_e = h * alpha;
            // Inside the ball half of the time.
            let rho = if case % 2 == 0 {
                1e3 * (h_e * s).norm() / t
            } else {
                1e-2 * (h_e * s).norm() / t
            };
            let step = implicit_force(&h, &k_d, &s, rho, t, alpha).unwrap();
            let scale = (h_e * s).norm() / t;
            assert_relative_eq!(
                step.force,
                h_e * (step.s_next - s) / t,
                epsilon = 1e-9 * scale
            );
            assert_relative_eq!(
                step.force,
                -k_d.component_mul(&step.s_next) - step.u,
                epsilon = 1e-9 * scale
            );
            if case % 2 == 0 {
                assert_eq!(step.s_next, Vector2::zeros());
                assert_relative_eq!(step.force, -h_e * s / t, epsilon = 1e-12 * scale);
            } else {
                assert_relative_eq!(step.u.norm(), rho, max_relative = 1e-12);
                assert_relative_eq!(
                    step.u,
                    step.s_next * (rho / step.s_next.norm()),
                    epsilon = 1e-9 * rho
                );
            }
        }
        assert_eq!(
            implicit_force(
                &Matrix2::new(1.0, 0.0, 0.0, -1.0),
                &Vector2::new(1.0, 1.0),
                &Vector2::x(),
                1.0,
                1e-3,
                1.0
            ),
            Err(ImplicitFailure::IndefiniteMetric)
        );
    }

    /// The stability condition of the module docs, on the plant H ds/dt = F held over each
    /// period (exact: s_next = s + T H^-1 F): inside the ball the sampled loop is
    /// s_next = (I - alpha H^-1 H-hat) s, whose growth per sample is max_i |1 - alpha r_i| with
    /// r_i the roots of det(H-hat - r H) = 0 (computed here from the quadratic, independently of
    /// the law): it diverges exactly when alpha lambda_max(H^-1 H-hat) > 2, at any period.
    #[test]
    fn the_sampled_loop_is_stable_iff_alpha_times_the_inertia_ratio_is_below_two() {
        let mut rng = SmallRng::seed_from_u64(2);
        let (mut stable, mut unstable) = (0, 0);
        for _ in 0..400 {
            let h = random_spd(&mut rng, 0.05, 2.0);
            let h_hat = random_spd(&mut rng, 0.05, 2.0);
            let alpha = rng.gen_range(0.1..1.0);
            let t = 10f64.powf(rng.gen_range(-4.0..-1.0));
            let k_d = Vector2::new(2.0, 2.0);
            // det(H-hat - r H) = det(H) r^2 - (h11 H22 + H11 h22 - 2 h12 H12) r + det(H-hat).
            let (a2, a0) = (h.determinant(), h_hat.determinant());
            let a1 = h_hat[(0, 0)] * h[(1, 1)] + h[(0, 0)] * h_hat[(1, 1)]
                - 2.0 * h_hat[(0, 1)] * h[(0, 1)];
            let disc = (a1 * a1 - 4.0 * a2 * a0).max(0.0).sqrt();
            let r = [(a1 - disc) / (2.0 * a2), (a1 + disc) / (2.0 * a2)];
            let growth = r
                .iter()
                .map(|ri| (1.0 - alpha * ri).abs())
                .fold(0.0, f64::max);
            if (growth - 1.0).abs() < 0.02 {
                continue; // too close to the boundary to tell in a few hundred samples
            }
            let h_inv = h.try_inverse().unwrap();
            let mut s =
                Vector2::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0)).normalize();
            let n = 300;
            let mut log_growth = 0.0;
            for _ in 0..n {
                // rho far above |A sigma|: the linear regime inside the ball.
                let step = implicit_force(&h_hat, &k_d, &s, 1e300, t, alpha).unwrap();
                assert_eq!(step.s_next, Vector2::zeros());
                let next = s + h_inv * step.force * t;
                log_growth += (next.norm() / s.norm()).ln();
                s = next.normalize();
            }
            let measured = (log_growth / n as f64).exp();
            assert_relative_eq!(measured, growth, max_relative = 0.02);
            let ratio_max = r[1];
            assert_eq!(
                measured > 1.0,
                alpha * ratio_max > 2.0,
                "alpha {alpha} r {ratio_max}"
            );
            if measured > 1.0 {
                unstable += 1;
            } else {
                stable += 1;
            }
        }
        assert!(
            stable > 50 && unstable > 50,
            "{stable} stable, {unstable} unstable"
        );
    }
}
