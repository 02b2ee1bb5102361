//! The laws term by term against the printed formulas (issue 32, point 3): (46) and (43) of the
//! I&I servo, (31)/(69) of the robust law, and alpha of (59) in the certificate, each computed
//! here from the paper's equations in plain scalar arithmetic (no call into the code under test
//! but the one checked). Every test also proves its own reach: at the points it uses, dropping
//! any one term of the formula, or doubling it, moves the result by more than a thousand times
//! the tolerance, so a law with a term dropped or scaled cannot pass (scripts/mutants_listed.sh
//! applies those mutants to the code and docs/mutation.md lists what catches each).

use iivs::control::{
    stability_certificate, CertificateOptions, Form, IiOptions, IiServo, IiState, RobustLaw,
    ServoInput, Smoothing,
};
use nalgebra::{Matrix2, SVector, Vector2, Vector4};

/// A xorshift walk in [-1, 1): the points of the tests.
struct Walk(u64);

impl Walk {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
    fn v2(&mut self, scale: f64) -> [f64; 2] {
        [scale * self.next(), scale * self.next()]
    }
}

/// The relative tolerance of the comparisons (a few hundred ulps of the largest term).
const TOL: f64 = 1e-12;

/// One point of the servo: its gains and state, and the inputs, as plain numbers.
#[derive(Clone, Copy, Debug)]
struct ServoPoint {
    lambda_f: f64,
    lambda: f64,
    gamma: [[f64; 2]; 2],
    theta: [f64; 4],
    y_cf: [f64; 2],
    ystar_cf: [f64; 2],
    y_c: [f64; 2],
    ystar_c: [f64; 2],
    ystar_c_dot: [f64; 2],
}

fn servo_point(w: &mut Walk, cascade: bool) -> ServoPoint {
    let g = w.v2(0.3);
    ServoPoint {
        lambda_f: 4.0 + 8.0 * (w.next() + 1.0),
        lambda: if cascade { 0.5 + w.next().abs() } else { 0.0 },
        // Diagonally dominant, neither symmetric nor diagonal.
        gamma: [[1.0 + 0.2 * w.next(), g[0]], [g[1], 1.5 + 0.2 * w.next()]],
        theta: [
            -1.5 + 0.3 * w.next(),
            0.4 * w.next(),
            0.4 * w.next(),
            -2.5 + 0.3 * w.next(),
        ],
        y_cf: w.v2(0.05),
        ystar_cf: w.v2(0.05),
        y_c: w.v2(0.3),
        ystar_c: w.v2(0.3),
        ystar_c_dot: w.v2(0.5),
    }
}

/// The weights of the terms of (46) and of its regressor input: 1 is the printed formula,
/// 0 drops a term, 2 doubles it.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Terms46 {
    /// Psi-bar theta-hat.
    psi_theta: f64,
    /// -Psi-bar Psi-bar_f^T Gamma^-1 e_cf.
    psi_beta: f64,
    /// -Psi-bar_f Psi-bar_f^T Gamma^-1 e_c.
    psi_f_e_c: f64,
    /// lambda_f e_c, -dy*_c/dt and -lambda y_c in w of Psi-bar (the paper's (41) unfiltered).
    w_e_c: f64,
    w_ystar_dot: f64,
    w_y_c: f64,
    /// lambda_f e_cf, -dy*_cf/dt and -lambda y_cf in w_f of Psi-bar_f (41).
    wf_e_cf: f64,
    wf_ystar_dot: f64,
    wf_y_cf: f64,
}

const PRINTED: Terms46 = Terms46 {
    psi_theta: 1.0,
    psi_beta: 1.0,
    psi_f_e_c: 1.0,
    w_e_c: 1.0,
    w_ystar_dot: 1.0,
    w_y_c: 1.0,
    wf_e_cf: 1.0,
    wf_ystar_dot: 1.0,
    wf_y_cf: 1.0,
};

/// Every variant of the printed formula with one term dropped or doubled (the `w_y_c` and
/// `wf_y_cf` ones only where lambda != 0).
fn variants(cascade: bool) -> Vec<(String, Terms46)> {
    let mut out = Vec::new();
    for i in 0..9 {
        if !cascade && (i == 5 || i == 8) {
            continue;
        }
        for factor in [0.0, 2.0] {
            let mut t = [1.0; 9];
            t[i] = factor;
            let v = Terms46 {
                psi_theta: t[0],
                psi_beta: t[1],
                psi_f_e_c: t[2],
                w_e_c: t[3],
                w_ystar_dot: t[4],
                w_y_c: t[5],
                wf_e_cf: t[6],
                wf_ystar_dot: t[7],
                wf_y_cf: t[8],
            };
            out.push((format!("term {i} times {factor}"), v));
        }
    }
    out
}

/// Gamma^-1 of a 2x2 matrix by its adjugate.
fn inverse(m: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    [
        [m[1][1] / det, -m[0][1] / det],
        [-m[1][0] / det, m[0][0] / det],
    ]
}

fn mul(m: [[f64; 2]; 2], v: [f64; 2]) -> [f64; 2] {
    [
        m[0][0] * v[0] + m[0][1] * v[1],
        m[1][0] * v[0] + m[1][1] * v[1],
    ]
}

/// Psi x for Psi = [w^T 0 0; 0 0 w^T] and x in R^4: (w . x[0..2], w . x[2..4]).
fn psi_mul(w: [f64; 2], x: [f64; 4]) -> [f64; 2] {
    [w[0] * x[0] + w[1] * x[1], w[0] * x[2] + w[1] * x[3]]
}

/// Psi^T g = (w g_1, w g_2) in R^4.
fn psi_tr(w: [f64; 2], g: [f64; 2]) -> [f64; 4] {
    [w[0] * g[0], w[1] * g[0], w[0] * g[1], w[1] * g[1]]
}

/// The regressor inputs (w of Psi-bar, w_f of Psi-bar_f (41)) with the weights `k`.
fn inputs_41(p: &ServoPoint, k: &Terms46) -> ([f64; 2], [f64; 2]) {
    let (lf, l) = (p.lambda_f, p.lambda);
    let mut w = [0.0; 2];
    let mut w_f = [0.0; 2];
    for i in 0..2 {
        let e_c = p.y_c[i] - p.ystar_c[i];
        let e_cf = p.y_cf[i] - p.ystar_cf[i];
        // (11): dy*_cf/dt = -lambda_f y*_cf + y*_c.
        let ystar_cf_dot = -lf * p.ystar_cf[i] + p.ystar_c[i];
        w[i] = k.w_e_c * lf * e_c - k.w_ystar_dot * p.ystar_c_dot[i] - k.w_y_c * l * p.y_c[i];
        w_f[i] = k.wf_e_cf * lf * e_cf - k.wf_ystar_dot * ystar_cf_dot - k.wf_y_cf * l * p.y_cf[i];
    }
    (w, w_f)
}

/// v_r of (46), v_r = Psi-bar (theta-hat - Psi-bar_f^T Gamma^-1 e_cf) - Psi-bar_f
/// Psi-bar_f^T Gamma^-1 e_c (for lambda = 0, v of (24) with (9)-(10)), with the weights `k`.
fn v_r_46(p: &ServoPoint, k: &Terms46) -> [f64; 2] {
    let gi = inverse(p.gamma);
    let (w, w_f) = inputs_41(p, k);
    let e_c = [p.y_c[0] - p.ystar_c[0], p.y_c[1] - p.ystar_c[1]];
    let e_cf = [p.y_cf[0] - p.ystar_cf[0], p.y_cf[1] - p.ystar_cf[1]];
    let t1 = psi_mul(w, p.theta);
    let t2 = psi_mul(w, psi_tr(w_f, mul(gi, e_cf)));
    let t3 = psi_mul(w_f, psi_tr(w_f, mul(gi, e_c)));
    [0, 1].map(|i| k.psi_theta * t1[i] - k.psi_beta * t2[i] - k.psi_f_e_c * t3[i])
}

/// dtheta-hat/dt of (43), -[2 lambda_f Psi-bar_f - Psi-bar]^T Gamma^-1 e_cf, with the factor
/// `two` for the 2 and `sign` for the Psi-bar term.
fn theta_dot_43(p: &ServoPoint, two: f64, sign: f64) -> [f64; 4] {
    let gi = inverse(p.gamma);
    let (w, w_f) = inputs_41(p, &PRINTED);
    let g = mul(gi, [p.y_cf[0] - p.ystar_cf[0], p.y_cf[1] - p.ystar_cf[1]]);
    let a = psi_tr(w_f, g);
    let b = psi_tr(w, g);
    [0, 1, 2, 3].map(|i| -(two * p.lambda_f * a[i] - sign * b[i]))
}

fn the_servo(p: &ServoPoint) -> (IiServo, IiState, ServoInput) {
    let form = if p.lambda > 0.0 {
        Form::Cascade { lambda: p.lambda }
    } else {
        Form::Kinematic
    };
    let g = p.gamma;
    let servo = IiServo::new(IiOptions {
        gamma: Matrix2::new(g[0][0], g[0][1], g[1][0], g[1][1]),
        lambda_f: p.lambda_f,
        form,
        theta_hat0: Vector4::from(p.theta),
        ..IiOptions::paper_section_v()
    })
    .unwrap();
    let mut theta = SVector::<f64, 6>::zeros();
    theta
        .fixed_rows_mut::<4>(0)
        .copy_from(&Vector4::from(p.theta));
    let x = IiState {
        y_cf: Vector2::from(p.y_cf),
        ystar_cf: Vector2::from(p.ystar_cf),
        theta_hat: theta,
    };
    let m = ServoInput {
        y_c: Vector2::from(p.y_c),
        ystar_c: Vector2::from(p.ystar_c),
        ystar_c_dot: Vector2::from(p.ystar_c_dot),
    };
    (servo, x, m)
}

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

fn norm(a: &[f64]) -> f64 {
    dist(a, &vec![0.0; a.len()])
}

/// (46) (cascade) and (24) (kinematic, lambda = 0): the servo's output against the printed
/// formula at 200 random points each; every variant with a term dropped or doubled is at
/// least 1e3 tolerances away at every point.
#[test]
fn v_r_of_46_is_the_printed_formula_term_by_term() {
    for cascade in [true, false] {
        let mut walk = Walk(0x2545_f491_4f6c_dd1d ^ cascade as u64);
        let mut closest = f64::INFINITY;
        for _ in 0..200 {
            let p = servo_point(&mut walk, cascade);
            let (servo, x, m) = the_servo(&p);
            let ours = servo.output(&x, &m);
            let printed = v_r_46(&p, &PRINTED);
            let tol = TOL * (1.0 + norm(&printed));
            assert!(
                dist(ours.as_slice(), &printed) <= tol,
                "{p:?}: {ours} against the printed {printed:?}"
            );
            for (name, k) in variants(cascade) {
                let d = dist(&v_r_46(&p, &k), &printed) / tol;
                assert!(d > 1e3, "{name} at {p:?} is only {d:e} tolerances off");
                closest = closest.min(d);
            }
        }
        println!("cascade {cascade}: the nearest variant is {closest:.2e} tolerances off");
    }
}

/// (43) against its printed form, with the 2 of 2 lambda_f and the sign of Psi-bar each
/// shown to matter; (4) and (11), the filters, by their formulas.
#[test]
fn the_adaptation_43_and_the_filters_are_the_printed_formulas() {
    let mut walk = Walk(0x9e37_79b9_7f4a_7c15);
    for _ in 0..200 {
        let p = servo_point(&mut walk, true);
        let (servo, x, m) = the_servo(&p);
        let d = servo.derivatives(&x, &m);
        let printed = theta_dot_43(&p, 2.0, 1.0);
        let tol = TOL * (1.0 + norm(&printed));
        assert!(dist(&d.theta_hat.as_slice()[..4], &printed) <= tol);
        assert!(d.theta_hat[4] == 0.0 && d.theta_hat[5] == 0.0);
        for (two, sign) in [(1.0, 1.0), (4.0, 1.0), (2.0, -1.0), (2.0, 0.0), (0.0, 1.0)] {
            assert!(dist(&theta_dot_43(&p, two, sign), &printed) > 1e3 * tol);
        }
        for i in 0..2 {
            // (4): dy_cf/dt = -lambda_f y_cf + y_c; (11): dy*_cf/dt = -lambda_f y*_cf + y*_c.
            let y_cf_dot = -p.lambda_f * p.y_cf[i] + p.y_c[i];
            let ystar_cf_dot = -p.lambda_f * p.ystar_cf[i] + p.ystar_c[i];
            assert!((d.y_cf[i] - y_cf_dot).abs() <= TOL * (1.0 + y_cf_dot.abs()));
            assert!((d.ystar_cf[i] - ystar_cf_dot).abs() <= TOL * (1.0 + ystar_cf_dot.abs()));
        }
    }
}

/// The weights of the terms of (31)/(69): F = F-hat - rho sigma(s) - K_D s.
fn force_69(
    f_hat: [f64; 2],
    s: [f64; 2],
    rho: f64,
    k_d: [f64; 2],
    eps: f64,
    k: [f64; 4],
) -> [f64; 2] {
    let n = (s[0] * s[0] + s[1] * s[1]).sqrt();
    // k[3] weighs epsilon in the layer |s| + epsilon.
    [0, 1].map(|i| k[0] * f_hat[i] - k[1] * rho * s[i] / (n + k[3] * eps) - k[2] * k_d[i] * s[i])
}

/// (69) with F-hat, unequal K_D entries and |s| around epsilon: the law's force against the
/// printed formula, each of its terms dropped or doubled shown to matter; tanh's componentwise
/// form too.
#[test]
fn the_robust_law_69_is_the_printed_formula_term_by_term() {
    let mut walk = Walk(0x0bad_cafe_f00d_d00d);
    for _ in 0..200 {
        let k_d = [1.0 + walk.next().abs(), 3.0 + walk.next().abs()];
        let eps = 1e-2 * (1.5 + walk.next());
        let law = RobustLaw::new(Vector2::from(k_d), eps, Smoothing::BoundaryLayer).unwrap();
        let s = walk.v2(3.0 * eps);
        let rho = 0.05 + walk.next().abs() * 0.1;
        let f_hat = walk.v2(0.05);
        let ours = law.force(&Vector2::from(f_hat), &Vector2::from(s), rho);
        let one = [1.0; 4];
        let printed = force_69(f_hat, s, rho, k_d, eps, one);
        let tol = TOL * (1.0 + norm(&printed));
        assert!(
            dist(ours.as_slice(), &printed) <= tol,
            "{ours} vs {printed:?}"
        );
        for i in 0..4 {
            for factor in [0.0, 2.0] {
                let mut k = one;
                k[i] = factor;
                let d = dist(&force_69(f_hat, s, rho, k_d, eps, k), &printed);
                assert!(d > 1e3 * tol, "term {i} times {factor}: {d:e}");
            }
        }
        // tanh(s_i / epsilon), componentwise, in place of s/(|s| + epsilon).
        let tanh = RobustLaw::new(Vector2::from(k_d), eps, Smoothing::Tanh).unwrap();
        let f = tanh.force(&Vector2::from(f_hat), &Vector2::from(s), rho);
        for i in 0..2 {
            let printed = f_hat[i] - rho * (s[i] / eps).tanh() - k_d[i] * s[i];
            assert!((f[i] - printed).abs() <= TOL * (1.0 + printed.abs()));
        }
    }
}

/// The 2x2 symmetric matrix's largest eigenvalue in closed form.
fn lambda_max(m: [[f64; 2]; 2]) -> f64 {
    let (a, b, c) = (m[0][0], 0.5 * (m[0][1] + m[1][0]), m[1][1]);
    0.5 * (a + c) + (0.25 * (a - c) * (a - c) + b * b).sqrt()
}

fn mat_mul(a: [[f64; 2]; 2], b: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    [0, 1].map(|i| [0, 1].map(|j| a[i][0] * b[0][j] + a[i][1] * b[1][j]))
}

fn transpose(a: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    [[a[0][0], a[1][0]], [a[0][1], a[1][1]]]
}

/// alpha of (59): alpha lambda_f = margin lambda_max{K_p M^-1 K_p^T}, M of (21) the symmetric
/// part of Gamma^-1 K_p, computed here, for cameras (71) and three Gammas. With the paper's
/// diagonal Gamma the transposed form K_p^T M^-1 K_p has the same largest eigenvalue at every
/// camera tried (a mutant (59) with K_p^T is equivalent there, asserted below); with Gammas
/// that are not symmetric it differs by 1-50 %, and the certificate must give (59)'s.
#[test]
fn alpha_of_59_is_the_printed_bound_with_k_p_and_not_its_transpose() {
    let (lambda_f, margin) = (10.0, CertificateOptions::default().margin);
    let cameras = [
        (0.5, 0.5),
        (0.9, 0.7),
        (-0.6, 1.3),
        (0.3, 2.0),
        (0.8, 0.3),
        (0.6, 3.0),
    ];
    let gammas = [
        [[8e-3, 0.0], [0.0, 1e-2]],
        [[8e-3, 4e-3], [-3e-3, 1e-2]],
        [[1e-2, -5e-3], [2e-3, 6e-3]],
    ];
    let (mut certified, mut apart) = (0, 0);
    for (gi_index, gamma) in gammas.into_iter().enumerate() {
        for (phi, h) in cameras {
            let camera = iivs::vision::Camera::from_rotation_and_discrepancy(phi, h).unwrap();
            let k = camera.kp();
            let kp = [[k[(0, 0)], k[(0, 1)]], [k[(1, 0)], k[(1, 1)]]];
            let n = mat_mul(inverse(gamma), kp);
            let m = [0, 1].map(|i| [0, 1].map(|j| 0.5 * (n[i][j] + n[j][i])));
            if m[0][0] <= 0.0 || m[0][0] * m[1][1] - m[0][1] * m[1][0] <= 0.0 {
                continue; // condition (15) fails: no certificate to check
            }
            let mi = inverse(m);
            let printed = margin * lambda_max(mat_mul(mat_mul(kp, mi), transpose(kp))) / lambda_f;
            let transposed =
                margin * lambda_max(mat_mul(mat_mul(transpose(kp), mi), kp)) / lambda_f;
            let g = Matrix2::new(gamma[0][0], gamma[0][1], gamma[1][0], gamma[1][1]);
            let cert = stability_certificate(
                &k,
                &g,
                lambda_f,
                &Vector2::new(2.0, 2.0),
                CertificateOptions::default(),
            )
            .unwrap();
            assert!(
                (cert.alpha - printed).abs() <= 1e-12 * printed,
                "Gamma {gamma:?}, phi {phi}, h {h}: alpha {} against (59)'s {printed}",
                cert.alpha
            );
            certified += 1;
            let differ = (transposed - printed).abs() > 1e-2 * printed;
            if gi_index == 0 {
                assert!((transposed - printed).abs() <= 1e-9 * printed);
            } else if differ {
                apart += 1;
            }
        }
    }
    assert!(certified >= 15, "{certified} certificates");
    assert!(apart >= 8, "only {apart} cases tell K_p from K_p^T");
}

/// rho of (32) in its runtime forms (`task::Rho`, task/uncertainty.rs's module docs), on the
/// UR5's shoulder-lift and elbow task at a state where every term is nonzero: form 2,
/// `s |J^-1| (m |a| + c |qd| |w| + g) + k_r` with `s = 1 + f` (F-hat = 0) or `f` (F-hat
/// nominal); form 3's combination of the derived bounds; and the per-link form,
/// `|J^-T (M a + C w + G)| + f sum_b |J^-T (M_b a + C_b w + G_b)| + k_r` (or without the first
/// term), here from the links' matrices (`TaskState::body_matrices`) where the code sums
/// `body_torque`; and the joint friction's part. Each term moves rho by more than a thousand
/// times the tolerance.
#[test]
fn rho_forms_are_their_formulas() {
    use iivs::task::{
        BoundsSampling, DerivedBounds, NominalLaw, NormBounds, PlanarTask, PlanarTaskSpec, Rho,
        RhoInputs,
    };
    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/ur5.urdf");
    let model = iivs::Model::from_urdf_file(urdf).unwrap();
    let spec = PlanarTaskSpec::new("tool0", ["shoulder_lift_joint", "elbow_joint"])
        .with_valid_locks(&model);
    let task = PlanarTask::new(&model, &spec).unwrap();
    let mut ws = task.workspace();
    let (q, qd) = (Vector2::new(-1.0, 1.5), Vector2::new(0.7, -0.5));
    let st = task.evaluate(&mut ws, &q, &qd).unwrap().clone();
    let (yd_r, ydd_r) = (Vector2::new(0.3, -0.2), Vector2::new(-0.6, 0.9));
    let inputs = RhoInputs {
        state: &st,
        yd_r,
        ydd_r,
    };
    // The joint-space reference of the module docs, written out.
    let w = st.j_inv * yd_r;
    let a = st.j_inv * (ydd_r - st.jdot * w);
    let j_inv = 1.0 / st.sigma_min;
    let close = |got: f64, want: f64, what: &str| {
        assert!(
            (got - want).abs() <= TOL * want.abs(),
            "{what}: {got} against {want}"
        );
    };
    // Form 2.
    let (m, c, g, f, k_r) = (7.0, 3.0, 11.0, 0.5, 0.25);
    let terms = [m * a.norm(), c * qd.norm() * w.norm(), g];
    for (law, scale) in [(NominalLaw::Zero, 1.0 + f), (NominalLaw::Model, f)] {
        let rho = Rho::NormBounds {
            bounds: NormBounds {
                m_max: m,
                c_max: c,
                g_max: g,
            },
            law,
            fraction: f,
            k_r,
        }
        .evaluate(&inputs);
        let want = scale * j_inv * terms.iter().sum::<f64>() + k_r;
        close(rho, want, "form 2");
        for t in terms {
            assert!(scale * j_inv * t > 1e3 * TOL * want, "a term out of reach");
        }
    }
    // Form 3: the derived bounds combined for the law.
    let derived = DerivedBounds {
        robot: "r".into(),
        end_link: "e".into(),
        active: vec!["a".into(), "b".into()],
        locked: vec![],
        range: vec![[0.0, 1.0]; 2],
        sampling: BoundsSampling::Grid { per_joint: 2 },
        samples: 4,
        margin: 0.0,
        m_max: 7.0,
        m_min: 1.0,
        c_max: 1.0,
        g_max: 3.0,
        c_sum_max: 2.0,
        g_sum_max: 5.0,
        argmax_m: vec![0.0; 2],
        argmax_c: vec![0.0; 2],
        argmax_g: vec![0.0; 2],
    };
    let bounds_of = |law| match Rho::derived(&derived, law, f, k_r) {
        Rho::NormBounds { bounds, .. } => bounds,
        other => panic!("{other:?}"),
    };
    let zero = bounds_of(NominalLaw::Zero);
    close(
        zero.c_max,
        (1.0 + f * 2.0) / (1.0 + f),
        "form 3 c, F-hat = 0",
    );
    close(
        zero.g_max,
        (3.0 + f * 5.0) / (1.0 + f),
        "form 3 g, F-hat = 0",
    );
    assert_eq!(
        (
            zero.m_max,
            bounds_of(NominalLaw::Model).c_max,
            bounds_of(NominalLaw::Model).g_max
        ),
        (7.0, 2.0, 5.0)
    );
    // The per-link form, from the links' matrices.
    assert!(
        st.g.norm() > 1.0 && st.bodies.len() >= 2,
        "gravity and links in reach"
    );
    let sum: f64 = st
        .bodies
        .iter()
        .map(|b| {
            let (mb, cb, gb) = st.body_matrices(b);
            st.j_inv.tr_mul(&(mb * a + cb * w + gb)).norm()
        })
        .sum();
    let base = st.j_inv.tr_mul(&(st.m * a + st.c * w + st.g)).norm();
    let without_g = st.j_inv.tr_mul(&(st.m * a + st.c * w - st.g)).norm();
    assert!(
        (base - without_g).abs() > 1e3 * TOL * base,
        "G out of reach"
    );
    for (law, want) in [
        (NominalLaw::Zero, base + f * sum + k_r),
        (NominalLaw::Model, f * sum + k_r),
    ] {
        let rho = Rho::PerBody {
            law,
            fraction: f,
            k_r,
        }
        .evaluate(&inputs);
        close(rho, want, "per-link form");
    }
    // The joint friction's part: |J^-1| (b |qd| + sqrt(2) c).
    let friction = iivs::task::FrictionBound {
        viscous: 0.4,
        coulomb: 1.5,
    };
    let want = j_inv * (0.4 * qd.norm() + 2f64.sqrt() * 1.5);
    close(friction.evaluate(&st), want, "friction");
    assert_eq!(iivs::task::FrictionBound::default().evaluate(&st), 0.0);
    // Each part alone: the shortcut for a joint without friction takes neither away.
    for (viscous, coulomb) in [(0.4, 0.0), (0.0, 1.5)] {
        let one = iivs::task::FrictionBound { viscous, coulomb };
        let want = j_inv * (viscous * qd.norm() + 2f64.sqrt() * coulomb);
        close(one.evaluate(&st), want, "friction, one part");
    }
}
