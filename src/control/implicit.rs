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
//! The applied force is F-hat + H-hat (s_next - s) / T = F-hat - K_D s_next - u. The gain rho
//! never limits the period: for any T and rho the discrete loop has no chattering and no
//! instability of its own (the explicit law (69) needs T (rho/epsilon + k_d) / lambda_min(H)
//! below 2).

use nalgebra::{Matrix2, SymmetricEigen, Vector2};

/// Solves A s = A sigma - u, u in rho Sgn(s), for symmetric positive definite A and rho >= 0.
/// Returns (s_next, u). `None` if A is not positive definite or an input is not finite.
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
    let eig = SymmetricEigen::new(sym);
    let (l0, l1) = (eig.eigenvalues[0], eig.eigenvalues[1]);
    if !(l0 > 0.0 && l1 > 0.0) {
        return None;
    }
    // In A's eigenbasis, h(mu)^2 = sum_i (mu c_i / (l_i + mu))^2 rises from 0 to |b|^2.
    let c = eig.eigenvectors.transpose() * b;
    let h2 = |mu: f64| {
        let a0 = mu * c[0] / (l0 + mu);
        let a1 = mu * c[1] / (l1 + mu);
        a0 * a0 + a1 * a1
    };
    let (lmin, lmax) = (l0.min(l1), l0.max(l1));
    // |b| mu / (lmax + mu) <= h(mu) <= |b| mu / (lmin + mu): a bracket of the root.
    let mut lo = rho * lmin / (nb - rho);
    let mut hi = rho * lmax / (nb - rho);
    let target = rho * rho;
    let mut mu = 0.5 * (lo + hi);
    for _ in 0..200 {
        let f = h2(mu) - target;
        if f > 0.0 {
            hi = mu;
        } else {
            lo = mu;
        }
        // Newton step, kept inside the bracket.
        let d0 = 2.0 * mu * l0 * c[0] * c[0] / (l0 + mu).powi(3);
        let d1 = 2.0 * mu * l1 * c[1] * c[1] / (l1 + mu).powi(3);
        let newton = mu - f / (d0 + d1);
        mu = if newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        if hi - lo <= 1e-15 * hi || f.abs() <= 1e-15 * target {
            break;
        }
    }
    let m = sym + Matrix2::identity() * mu;
    let s = m.try_inverse()? * b;
    Some((s, s * mu))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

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
}
