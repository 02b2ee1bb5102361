//! The I&I adaptive visual servo: the kinematic law of Section II-A, (4)-(24), and the cascade
//! law of Section IV-A, (41)-(46).
//!
//! # Parameterisation
//!
//! theta is the row-major vec of Theta, v = Theta w, and the regressor is
//! Psi = [w^T 0 0; 0 0 w^T] (9), so Psi theta = Theta w. The ideal value is
//! theta^* = vec(-K_p^{-1}) (6).
//!
//! # One law for both forms
//!
//! The cascade law is the kinematic law with the regressor input w shifted by -lambda y_c:
//!
//! - filtered, (10)/(41): w_f = lambda_f e_cf - dy^*_cf/dt - lambda y_cf,
//! - unfiltered, (9)/(46): w = lambda_f e_c - dy^*_c/dt - lambda y_c,
//!
//! with lambda = 0 for the kinematic form (Section II-A). The unfiltered w is the one for which
//! (8) holds, dPsi_f/dt = -lambda_f Psi_f + Psi: differentiating w_f along (4), (11), (12) gives
//! dw_f/dt = -lambda_f w_f + (lambda_f e_c - dy^*_c/dt - lambda y_c). The paper writes the
//! cascade's unfiltered regressor Psi-bar in (46) without defining it; this is its definition.
//! With it, differentiating v_rf = Psi_f (theta-hat + beta_1) of (45) along (43) gives
//! dv_rf/dt = -lambda_f v_rf + v_r with v_r of (46) exactly, so (46) is the unfiltered control
//! (the tests check this numerically).
//!
//! # Bias columns
//!
//! With y_c = K_p y + y_c0 the cascade plant is dy_c/dt = -lambda y_c + lambda y_c0 +
//! K_p (v_r + s): the term lambda y_c0, which the paper drops, asks for a constant
//! -lambda K_p^{-1} y_c0 in v_r (since v_r = v + lambda y and y = K_p^{-1}(y_c - y_c0)).
//! With `bias_columns` the regressor gets a constant 2x2 block, kappa I in the unfiltered Psi and
//! (kappa / lambda_f) I in Psi_f (the steady state of (8) for a constant input, so (8) still
//! holds exactly and no filter state is added), and theta in R^6 = [vec Theta; b] with ideal
//! b^* = -lambda K_p^{-1} y_c0 / kappa ([`ideal_parameters`]). Its adaptation (43) reduces to
//! db-hat/dt = -kappa Gamma^{-1} e_cf: integral action on the filtered error.
//!
//! kappa (`bias_scale`) only conditions the adaptation: the bias directions adapt at a rate of
//! order (kappa/lambda_f)^2 |Gamma^{-1}|, the Theta directions at |w_f|^2 |Gamma^{-1}|. When
//! kappa/lambda_f is much larger than |w_f| the fast integral action hides the error that drives
//! Theta-hat, which then converges very slowly; kappa of the order of lambda_f |w_f| (the size of
//! the image signals) balances the two. On Section V's trajectory (|w_f| about 3e-3,
//! lambda_f = 10) with Gamma scaled by 3e-3, kappa = 1 leaves |z| almost unchanged over 400 s
//! (residual |e_c| about 5e-6), while kappa = 0.03 drives theta-hat to theta^* and e_c to 1e-12.
//!
//! The velocity plant (2) of the kinematic form has no bias term, so there b^* = 0 and the bias
//! columns only add integral action.
//!
//! Without bias columns the last two entries of every [`Params`] are zero and stay zero.

use nalgebra::{Matrix2, SMatrix, SVector, Vector2, Vector4};

use super::error::{all_finite, positive, ControlError};

/// A parameter vector: [vec Theta (row-major, (6)); bias b]. b = 0 without bias columns.
pub type Params = SVector<f64, 6>;

/// A regressor Psi of (9)/(10)/(41): [w^T 0 0 c 0; 0 0 w^T 0 c], c the bias-column entry.
pub type Regressor = SMatrix<f64, 2, 6>;

/// Which law: Section II-A's kinematic law, or Section IV-A's cascade law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Form {
    /// The kinematic law (24) with (13), for the velocity plant dy_c/dt = K_p v (2).
    Kinematic,
    /// The cascade law (46) with (43), for the plant dy_c/dt = -lambda y_c + K_p (v_r + s)
    /// ((34) seen through (1)); `lambda` is that of the reference model (26), > 0.
    Cascade {
        /// lambda of (26).
        lambda: f64,
    },
}

/// Options of [`IiServo`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IiOptions {
    /// Gamma of (13)-(15), nonsingular; the laws use Gamma^{-1}.
    pub gamma: Matrix2<f64>,
    /// lambda_f > 0 of the filters (4), (5), (11), (12).
    pub lambda_f: f64,
    /// Kinematic or cascade form.
    pub form: Form,
    /// theta-hat(0), row-major vec of Theta-hat(0).
    pub theta_hat0: Vector4<f64>,
    /// Adapt two extra constant regressor columns (six parameters).
    pub bias_columns: bool,
    /// Initial bias estimate b-hat(0); must be zero when `bias_columns` is false.
    pub bias_hat0: Vector2<f64>,
    /// kappa > 0, the entry of the unfiltered bias columns (see the module docs); 1 by default.
    pub bias_scale: f64,
    /// Adapt theta-hat by I&I (true, the paper's law). False turns the estimator off: theta-hat
    /// stays at theta-hat(0) and the law is the certainty-equivalent v = Psi theta-hat, without
    /// the beta_1 terms of (24)/(46) (the calibrated and non-adaptive baselines).
    pub adaptation: bool,
}

impl IiOptions {
    /// Section V's values: Gamma = diag(8e-3, 1e-2), lambda_f = 10, cascade with lambda = 1,
    /// theta(0) = [-1.5, 0.001, -0.008, -2.5], no bias columns.
    pub fn paper_section_v() -> Self {
        Self {
            gamma: Matrix2::new(8e-3, 0.0, 0.0, 1e-2),
            lambda_f: 10.0,
            form: Form::Cascade { lambda: 1.0 },
            theta_hat0: Vector4::new(-1.5, 0.001, -0.008, -2.5),
            bias_columns: false,
            bias_hat0: Vector2::zeros(),
            bias_scale: 1.0,
            adaptation: true,
        }
    }
}

/// The controller state: the filter states y_cf (4) and y^*_cf (11), and theta-hat.
///
/// e_cf of (12) is y_cf - y^*_cf ([`IiState::e_cf`]); then (12) holds identically.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IiState {
    /// y_cf of (4).
    pub y_cf: Vector2<f64>,
    /// y^*_cf of (11).
    pub ystar_cf: Vector2<f64>,
    /// theta-hat of (13)/(43).
    pub theta_hat: Params,
}

impl IiState {
    /// Number of scalar states.
    pub const DIM: usize = 10;

    /// e_cf = y_cf - y^*_cf of (12).
    pub fn e_cf(&self) -> Vector2<f64> {
        self.y_cf - self.ystar_cf
    }

    /// The state as one vector [y_cf; y^*_cf; theta-hat], for integrators.
    pub fn to_vector(&self) -> SVector<f64, 10> {
        let mut x = SVector::<f64, 10>::zeros();
        x.fixed_rows_mut::<2>(0).copy_from(&self.y_cf);
        x.fixed_rows_mut::<2>(2).copy_from(&self.ystar_cf);
        x.fixed_rows_mut::<6>(4).copy_from(&self.theta_hat);
        x
    }

    /// Inverse of [`IiState::to_vector`].
    pub fn from_vector(x: &SVector<f64, 10>) -> Self {
        Self {
            y_cf: x.fixed_rows::<2>(0).into_owned(),
            ystar_cf: x.fixed_rows::<2>(2).into_owned(),
            theta_hat: x.fixed_rows::<6>(4).into_owned(),
        }
    }
}

/// The servo's inputs at one instant: y_c measured, y^*_c and dy^*_c/dt desired.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoInput {
    /// y_c, the measured image position (1).
    pub y_c: Vector2<f64>,
    /// y^*_c, the desired image position.
    pub ystar_c: Vector2<f64>,
    /// dy^*_c/dt.
    pub ystar_c_dot: Vector2<f64>,
}

/// Time derivatives of the inputs, needed for dv_r/dt ([`IiServo::output_rate`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoInputRates {
    /// dy_c/dt = K_p dy/dt of the measured motion.
    pub y_c_dot: Vector2<f64>,
    /// d^2y^*_c/dt^2.
    pub ystar_c_ddot: Vector2<f64>,
}

/// The I&I adaptive visual servo (Sections II-A and IV-A), a continuous-time system with state
/// [`IiState`], input [`ServoInput`] and output v (24) or v_r (46).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IiServo {
    gamma_inv: Matrix2<f64>,
    lambda_f: f64,
    lambda: f64,
    bias_columns: bool,
    bias_scale: f64,
    theta_hat0: Params,
    adaptation: bool,
}

/// Everything the law evaluates from (state, input), shared by output, derivatives and rate.
struct Terms {
    e_c: Vector2<f64>,
    e_cf: Vector2<f64>,
    psi: Sparse,
    psi_f: Sparse,
}

/// A [`Regressor`] `[w^T 0 0 c 0; 0 0 w^T 0 c]` held as its three numbers: the law's products
/// with it skip the six zeros (the products and sums of the 2 x 6 matrix's that are not zero,
/// in its order, so the same values; `sparse_products_match_the_matrix` checks it).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Sparse {
    w: Vector2<f64>,
    c: f64,
}

impl Sparse {
    /// `Psi p`.
    fn mul(&self, p: &Params) -> Vector2<f64> {
        let (w, c) = (&self.w, self.c);
        Vector2::new(
            w.x * p[0] + w.y * p[1] + c * p[4],
            w.x * p[2] + w.y * p[3] + c * p[5],
        )
    }

    /// `Psi^T g`.
    fn tr_mul(&self, g: &Vector2<f64>) -> Params {
        let (w, c) = (&self.w, self.c);
        Params::new(w.x * g.x, w.y * g.x, w.x * g.y, w.y * g.y, c * g.x, c * g.y)
    }

    /// `a Psi + b Psi'`, entry by entry.
    fn combine(&self, a: f64, other: &Sparse, b: f64) -> Sparse {
        Sparse {
            w: self.w * a + other.w * b,
            c: self.c * a + other.c * b,
        }
    }

    fn matrix(&self) -> Regressor {
        let (w, c) = (&self.w, self.c);
        Regressor::new(
            w.x, w.y, 0.0, 0.0, c, 0.0, //
            0.0, 0.0, w.x, w.y, 0.0, c,
        )
    }
}

/// The ideal parameters of the (optionally bias-augmented) law: theta^* = vec(-K_p^{-1}) of (6),
/// followed by b^* = -lambda K_p^{-1} y_c0 / kappa (the constant the bias columns represent; see
/// the module docs). Use lambda of (26) for the cascade form and 0 for the kinematic one, and
/// kappa = `bias_scale` of the options.
pub fn ideal_parameters(
    kp: &Matrix2<f64>,
    yc0: &Vector2<f64>,
    lambda: f64,
    bias_scale: f64,
) -> Result<Params, ControlError> {
    all_finite("kp", kp.iter())?;
    all_finite("yc0", yc0.iter())?;
    super::error::finite("lambda", lambda)?;
    positive("bias_scale", bias_scale)?;
    let det = kp.determinant();
    if crate::vision::singular_for_its_scale(kp) {
        return Err(ControlError::SingularKp { det });
    }
    let kp_inv = Matrix2::new(kp[(1, 1)], -kp[(0, 1)], -kp[(1, 0)], kp[(0, 0)]) / det;
    Ok(ideal_parameters_unchecked(
        &kp_inv,
        yc0,
        lambda / bias_scale,
    ))
}

/// theta^* and b^* = -lambda_over_kappa K_p^{-1} y_c0, K_p^{-1} given.
fn ideal_parameters_unchecked(
    kp_inv: &Matrix2<f64>,
    yc0: &Vector2<f64>,
    lambda_over_kappa: f64,
) -> Params {
    let b = -kp_inv * yc0 * lambda_over_kappa;
    Params::from([
        -kp_inv[(0, 0)],
        -kp_inv[(0, 1)],
        -kp_inv[(1, 0)],
        -kp_inv[(1, 1)],
        b.x,
        b.y,
    ])
}

impl IiServo {
    /// Validates the options: lambda_f > 0, Gamma nonsingular, lambda > 0 for the cascade form,
    /// all finite, and no bias estimate without bias columns.
    pub fn new(opts: IiOptions) -> Result<Self, ControlError> {
        let lambda_f = positive("lambda_f", opts.lambda_f)?;
        let bias_scale = positive("bias_scale", opts.bias_scale)?;
        all_finite("gamma", opts.gamma.iter())?;
        all_finite("theta_hat0", opts.theta_hat0.iter())?;
        all_finite("bias_hat0", opts.bias_hat0.iter())?;
        let lambda = match opts.form {
            Form::Kinematic => 0.0,
            Form::Cascade { lambda } => positive("lambda", lambda)?,
        };
        let g = &opts.gamma;
        let det = g.determinant();
        if det == 0.0 || det.abs() <= 1e-14 * g.norm_squared() {
            return Err(ControlError::SingularGamma { det });
        }
        let gamma_inv = Matrix2::new(g[(1, 1)], -g[(0, 1)], -g[(1, 0)], g[(0, 0)]) / det;
        if !opts.bias_columns && opts.bias_hat0 != Vector2::zeros() {
            return Err(ControlError::BiasWithoutColumns);
        }
        let t = opts.theta_hat0;
        let b = opts.bias_hat0;
        Ok(Self {
            gamma_inv,
            lambda_f,
            lambda,
            bias_columns: opts.bias_columns,
            bias_scale,
            theta_hat0: Params::from([t[0], t[1], t[2], t[3], b.x, b.y]),
            adaptation: opts.adaptation,
        })
    }

    /// Whether theta-hat is adapted (see [`IiOptions::adaptation`]).
    pub fn adapts(&self) -> bool {
        self.adaptation
    }

    /// Gamma^{-1}.
    pub fn gamma_inv(&self) -> Matrix2<f64> {
        self.gamma_inv
    }

    /// lambda_f of (4).
    pub fn lambda_f(&self) -> f64 {
        self.lambda_f
    }

    /// lambda of (26) for the cascade form, 0 for the kinematic form.
    pub fn lambda(&self) -> f64 {
        self.lambda
    }

    /// Whether the two bias columns are adapted.
    pub fn bias_columns(&self) -> bool {
        self.bias_columns
    }

    /// kappa of the bias columns.
    pub fn bias_scale(&self) -> f64 {
        self.bias_scale
    }

    /// The ideal parameters of this law for a camera (K_p, y_c0), [`ideal_parameters`] with this
    /// law's lambda and kappa (b^* = 0 without bias columns).
    pub fn ideal_parameters(
        &self,
        kp: &Matrix2<f64>,
        yc0: &Vector2<f64>,
    ) -> Result<Params, ControlError> {
        let yc0 = if self.bias_columns {
            *yc0
        } else {
            Vector2::zeros()
        };
        ideal_parameters(kp, &yc0, self.lambda, self.bias_scale)
    }

    /// Number of adapted parameters, 4 or 6.
    pub fn n_params(&self) -> usize {
        if self.bias_columns {
            6
        } else {
            4
        }
    }

    /// The default initial state: every filter at the steady state of its input,
    /// y_cf(0) = y_c(0)/lambda_f, y^*_cf(0) = y^*_c(0)/lambda_f, and theta-hat(0) from the options.
    pub fn initial_state(&self, y_c0: &Vector2<f64>, ystar_c0: &Vector2<f64>) -> IiState {
        IiState {
            y_cf: y_c0 / self.lambda_f,
            ystar_cf: ystar_c0 / self.lambda_f,
            theta_hat: self.theta_hat0,
        }
    }

    /// Psi of (9) for input w, with bias-column entry kappa c: [w^T 0 0 kc 0; 0 0 w^T 0 kc].
    fn regressor_of(&self, w: &Vector2<f64>, c: f64) -> Sparse {
        let c = if self.bias_columns {
            c * self.bias_scale
        } else {
            0.0
        };
        Sparse { w: *w, c }
    }

    /// dy^*_cf/dt of (11), algebraic in the state.
    fn ystar_cf_dot(&self, x: &IiState, m: &ServoInput) -> Vector2<f64> {
        m.ystar_c - x.ystar_cf * self.lambda_f
    }

    /// Filtered regressor input w_f = lambda_f e_cf - dy^*_cf/dt - lambda y_cf of (10)/(41).
    pub fn w_f(&self, x: &IiState, m: &ServoInput) -> Vector2<f64> {
        x.e_cf() * self.lambda_f - self.ystar_cf_dot(x, m) - x.y_cf * self.lambda
    }

    /// Unfiltered regressor input w = lambda_f e_c - dy^*_c/dt - lambda y_c of (9)/(46), the
    /// input whose filter (8) is w_f.
    pub fn w(&self, m: &ServoInput) -> Vector2<f64> {
        (m.y_c - m.ystar_c) * self.lambda_f - m.ystar_c_dot - m.y_c * self.lambda
    }

    /// Psi_f of (10) (kinematic) or Psi-bar_f of (41) (cascade), built algebraically from the
    /// filtered states; bias block (kappa/lambda_f) I.
    pub fn psi_f(&self, x: &IiState, m: &ServoInput) -> Regressor {
        self.sparse_psi_f(x, m).matrix()
    }

    fn sparse_psi_f(&self, x: &IiState, m: &ServoInput) -> Sparse {
        self.regressor_of(&self.w_f(x, m), 1.0 / self.lambda_f)
    }

    /// Psi of (9) (kinematic) or Psi-bar of (46) (cascade); bias block kappa I.
    pub fn psi(&self, m: &ServoInput) -> Regressor {
        self.regressor_of(&self.w(m), 1.0).matrix()
    }

    fn terms(&self, x: &IiState, m: &ServoInput) -> Terms {
        Terms {
            e_c: m.y_c - m.ystar_c,
            e_cf: x.e_cf(),
            psi: self.regressor_of(&self.w(m), 1.0),
            psi_f: self.sparse_psi_f(x, m),
        }
    }

    /// beta_1 = -Psi_f^T Gamma^{-1} e_cf of (14)/(42).
    pub fn beta1(&self, x: &IiState, m: &ServoInput) -> Params {
        -self.sparse_psi_f(x, m).tr_mul(&(self.gamma_inv * x.e_cf()))
    }

    /// z = theta-hat - theta^* + beta_1 of (16)/(44), for a known theta^* (analysis only).
    pub fn z(&self, x: &IiState, m: &ServoInput, theta_star: &Params) -> Params {
        x.theta_hat - theta_star + self.beta1(x, m)
    }

    /// The filtered control v_f = Psi_f (theta-hat + beta_1) of (7), or v_rf of (45).
    pub fn filtered_output(&self, x: &IiState, m: &ServoInput) -> Vector2<f64> {
        self.sparse_psi_f(x, m)
            .mul(&(x.theta_hat + self.beta1(x, m)))
    }

    /// The control: v of (24) (kinematic) or v_r of (46) (cascade),
    /// Psi (theta-hat - Psi_f^T Gamma^{-1} e_cf) - Psi_f Psi_f^T Gamma^{-1} e_c.
    pub fn output(&self, x: &IiState, m: &ServoInput) -> Vector2<f64> {
        let t = self.terms(x, m);
        if !self.adaptation {
            return t.psi.mul(&x.theta_hat);
        }
        let a = x.theta_hat - t.psi_f.tr_mul(&(self.gamma_inv * t.e_cf));
        t.psi.mul(&a) - t.psi_f.mul(&t.psi_f.tr_mul(&(self.gamma_inv * t.e_c)))
    }

    /// Time derivatives of the controller state: (4), (11), and
    /// dtheta-hat/dt = -[2 lambda_f Psi_f - Psi]^T Gamma^{-1} e_cf of (13)/(43).
    pub fn derivatives(&self, x: &IiState, m: &ServoInput) -> IiState {
        let t = self.terms(x, m);
        let theta_hat = if self.adaptation {
            -t.psi_f
                .combine(2.0 * self.lambda_f, &t.psi, -1.0)
                .tr_mul(&(self.gamma_inv * t.e_cf))
        } else {
            Params::zeros()
        };
        IiState {
            y_cf: m.y_c - x.y_cf * self.lambda_f,
            ystar_cf: self.ystar_cf_dot(x, m),
            theta_hat,
        }
    }

    /// dv/dt of (24), or dv_r/dt of (46), exactly from the closed-loop quantities, by the chain
    /// rule through (4), (8), (11), (12), (13)/(43), given dy_c/dt and d^2y^*_c/dt^2.
    ///
    /// This is what d^2y_r/dt^2 in rho of (70) needs (via d^2y_m/dt^2 = -lambda dy_m/dt +
    /// dv_r/dt); no differencing of a sampled signal.
    pub fn output_rate(&self, x: &IiState, m: &ServoInput, r: &ServoInputRates) -> Vector2<f64> {
        let t = self.terms(x, m);
        let gi = &self.gamma_inv;
        let (lf, l) = (self.lambda_f, self.lambda);
        let e_c_dot = r.y_c_dot - m.ystar_c_dot;
        let e_cf_dot = t.e_cf * (-lf) + t.e_c;
        // (8): dPsi_f/dt = -lambda_f Psi_f + Psi; dPsi/dt from dw/dt (bias blocks are constant).
        let w_dot = e_c_dot * lf - r.ystar_c_ddot - r.y_c_dot * l;
        let psi_dot = self.regressor_of(&w_dot, 0.0);
        if !self.adaptation {
            return psi_dot.mul(&x.theta_hat);
        }
        let psi_f_dot = t.psi_f.combine(-lf, &t.psi, 1.0);
        let theta_dot = self.derivatives(x, m).theta_hat;
        // v = Psi a - Psi_f b, a = theta-hat - Psi_f^T G e_cf, b = Psi_f^T G e_c.
        let g_f = gi * t.e_cf;
        let g = gi * t.e_c;
        let a = x.theta_hat - t.psi_f.tr_mul(&g_f);
        let a_dot = theta_dot - psi_f_dot.tr_mul(&g_f) - t.psi_f.tr_mul(&(gi * e_cf_dot));
        let b = t.psi_f.tr_mul(&g);
        let b_dot = psi_f_dot.tr_mul(&g) + t.psi_f.tr_mul(&(gi * e_c_dot));
        psi_dot.mul(&a) + t.psi.mul(&a_dot) - psi_f_dot.mul(&b) - t.psi_f.mul(&b_dot)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Section V's values as the paper prints them: Gamma = diag(8e-3, 1e-2), lambda_f = 10,
    /// lambda = 1, theta(0) = [-1.5, 0.001, -0.008, -2.5] (a sign of theta(0) lost moves the
    /// committed run by less than its tests' tolerances).
    #[test]
    fn section_v_options_are_the_papers() {
        let o = IiOptions::paper_section_v();
        assert_eq!(o.gamma, Matrix2::new(8e-3, 0.0, 0.0, 1e-2));
        assert_eq!(o.lambda_f, 10.0);
        assert_eq!(o.form, Form::Cascade { lambda: 1.0 });
        assert_eq!(o.theta_hat0, Vector4::new(-1.5, 0.001, -0.008, -2.5));
        assert!(o.adaptation && !o.bias_columns && o.bias_hat0 == Vector2::zeros());
        assert_eq!(o.bias_scale, 1.0);
    }

    /// The servo reports the options it was built with (the simulator's summaries and the
    /// bindings read them back), at values other than the defaults.
    #[test]
    fn the_servo_reports_its_options() {
        for (adaptation, bias, lambda, kappa) in [(false, true, 2.5, 0.3), (true, false, 0.7, 4.0)]
        {
            let o = IiOptions {
                gamma: Matrix2::new(2.0, 0.5, 0.0, 4.0),
                lambda_f: 3.0,
                form: Form::Cascade { lambda },
                adaptation,
                bias_columns: bias,
                bias_scale: kappa,
                ..IiOptions::paper_section_v()
            };
            let servo = IiServo::new(o).unwrap();
            assert_eq!(servo.adapts(), adaptation);
            assert_eq!(servo.bias_columns(), bias);
            assert_eq!(servo.lambda(), lambda);
            assert_eq!(servo.bias_scale(), kappa);
            assert_eq!(servo.lambda_f(), 3.0);
            assert_eq!(servo.gamma_inv(), Matrix2::new(0.5, -0.0625, 0.0, 0.25));
        }
        let kinematic = IiOptions {
            form: Form::Kinematic,
            ..IiOptions::paper_section_v()
        };
        assert_eq!(IiServo::new(kinematic).unwrap().lambda(), 0.0);
    }

    #[test]
    fn sparse_products_match_the_matrix() {
        // Assorted magnitudes and signs, zeros included (the bias entry off).
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            let u = (seed >> 11) as f64 / (1u64 << 53) as f64;
            (u - 0.5) * 10f64.powi((seed % 7) as i32 - 3)
        };
        for k in 0..500 {
            let c = if k % 3 == 0 { 0.0 } else { next() };
            let a = Sparse {
                w: Vector2::new(next(), next()),
                c,
            };
            let b = Sparse {
                w: Vector2::new(next(), next()),
                c: next(),
            };
            let p = Params::from_fn(|_, _| next());
            let g = Vector2::new(next(), next());
            let (s, t) = (next(), next());
            let m = a.matrix();
            assert_eq!(a.mul(&p), m * p);
            assert_eq!(a.tr_mul(&g), m.transpose() * g);
            assert_eq!(a.combine(s, &b, t).matrix(), m * s + b.matrix() * t);
        }
    }
}
