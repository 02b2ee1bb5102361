//! The closed loop of Section IV for the theory tests, assembled and integrated here rather than
//! by `iivs::sim`: the real [`CascadeController`] (measurements in, torques out), the plant as
//! the URDF's forward dynamics (ABA) with its own masses (link 2 20 % heavier than the
//! controller's nominal model), the true camera (1) and a classical RK4. The state carries one
//! analysis variable besides the loop's: s_f of (37).
//!
//! The robust law is configured to be moderately stiff (rho of per-link form, epsilon = 1e-3)
//! so that an explicit RK4 resolves it: each step is at most 1.5 / (the fastest rate of the
//! boundary layer), inside RK4's stability interval. Theorem 1 holds for any rho that satisfies
//! (32); the tests check (32) at every sample.
//!
//! Perturbations of the laws (for tests that must fail) go through a copy of the cascade's
//! composition ((46), (26), (28), rho, (69), tau = J^T F) built from the library's public
//! building blocks; [`Rig::copy_matches_controller`] checks that the copy, unperturbed, gives
//! the controller object's command and state derivative.
#![allow(dead_code)]

use iivs::control::*;
use iivs::task::{NominalLaw, PlanarTask, PlanarTaskSpec, Rho, RhoInputs, TaskWorkspace};
use iivs::vision::Camera;
use iivs::Model;
use nalgebra::{Matrix2, SMatrix, SVector, Vector2};

/// Loop state: q (2), qd (2), the controller's state (16), s_f of (37) (2).
pub const N: usize = 22;
pub const Q: usize = 0;
pub const QD: usize = 2;
pub const CTRL: usize = 4;
pub const SF: usize = 20;
pub type X = SVector<f64, N>;

/// Ways to get the laws wrong.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Perturbation {
    /// The laws as implemented (the controller object itself).
    None,
    /// (43) with the opposite sign: dtheta-hat/dt = +[2 lambda_f Psi_f - Psi]^T Gamma^-1 e_cf.
    FlipSign43,
    /// (43) with `k` lambda_f in place of 2 lambda_f.
    Factor43(f64),
    /// (41) without its -lambda y_cf (and (46) without -lambda y_c): the kinematic regressor of
    /// (9)-(10) inside the cascade.
    DropLambdaYc41,
    /// (31)/(69) with +K_D s.
    FlipKd,
}

/// What the tests choose.
#[derive(Clone, Debug)]
pub struct Config {
    pub options: CascadeOptions,
    pub reference: PaperReference,
    /// The plant's link masses and inertias are the nominal ones times these (link1, link2).
    pub plant_scale: [f64; 2],
    pub q0: Vector2<f64>,
    /// s(0) of (28): the joint velocities are chosen to give it.
    pub s0: Vector2<f64>,
    /// K_p of (71).
    pub phi: f64,
    pub h: f64,
    /// Start on the desired trajectory: y*_c(0) on the periodic solution of (66) (y*_c is
    /// periodic from t = 0) and y(0) = K_p^-1 y*_c(0), by inverse kinematics from `q0`.
    pub on_trajectory: bool,
}

impl Config {
    /// Section V's camera (71), Gamma, lambda_f, lambda, K_D, reference (66)-(68), theta-hat(0)
    /// and start (y(0) = 0, 0.04 from y*_c(0)); s(0) = (0.05, -0.04) instead of the paper's
    /// (qd(0) = 0 gives s(0) of about 1); a plant 20 % heavier in link 2 than the nominal URDF;
    /// rho of per-link form covering 30 % per link, k_r = 5 of (32); epsilon = 1e-3.
    pub fn paper() -> Self {
        let options = CascadeOptions {
            law: RobustLaw::new(Vector2::new(2.0, 2.0), 1e-3, Smoothing::BoundaryLayer).unwrap(),
            rho: Rho::PerBody {
                law: NominalLaw::Zero,
                fraction: 0.3,
                k_r: 5.0,
            },
            image_velocity: ImageVelocity::Sensor,
            ..CascadeOptions::paper_section_v()
        };
        Self {
            options,
            reference: PaperReference::paper_section_v(),
            plant_scale: [1.0, 1.2],
            q0: Vector2::new(0.19, 1.67),
            s0: Vector2::new(0.05, -0.04),
            phi: 0.5,
            h: 0.5,
            on_trajectory: false,
        }
    }

    /// k_r of (32) in the configured rho.
    pub fn k_r(&self) -> f64 {
        match self.options.rho {
            Rho::PerBody { k_r, .. } | Rho::NormBounds { k_r, .. } => k_r,
            Rho::Paper70 { .. } => 0.0,
        }
    }

    /// The periodic solution of (66) at t = 0 for the reference (67)-(68).
    pub fn periodic_ystar0(&self) -> Vector2<f64> {
        let r = &self.reference;
        let tone =
            |amp: f64, w: f64, phase: f64| amp / (1.0 + w * w).sqrt() * (phase - w.atan()).sin();
        let w = r.w_r;
        Vector2::new(
            tone(r.a, w, 0.0) + tone(r.d, 1.5 * w, 0.0) + r.c,
            tone(r.b, w, r.sigma) + tone(r.d, 1.5 * w, r.sigma) + r.c,
        )
    }
}

/// Everything at one (t, x): the plant's truth, the law's quantities and dx/dt.
#[derive(Clone, Copy, Debug)]
pub struct Point {
    pub t: f64,
    pub q: Vector2<f64>,
    pub qd: Vector2<f64>,
    /// The plant's end effector and its velocity.
    pub y: Vector2<f64>,
    pub yd: Vector2<f64>,
    /// True image point and velocity.
    pub y_c: Vector2<f64>,
    pub y_c_dot: Vector2<f64>,
    pub ctrl: VisualState,
    pub s_f: Vector2<f64>,
    pub input: ServoInput,
    pub v_r: Vector2<f64>,
    pub v_r_dot: Vector2<f64>,
    /// s of (28) from the plant's true motion, dy/dt + lambda y - v_r (34).
    pub s: Vector2<f64>,
    /// s as the law computed it (nominal kinematics at the measured q).
    pub s_law: Vector2<f64>,
    pub yr_dot: Vector2<f64>,
    pub yr_ddot: Vector2<f64>,
    pub rho: f64,
    /// F of (31)/(69) the law applies (tau = J^T F).
    pub force: Vector2<f64>,
    pub tau: Vector2<f64>,
    /// The plant's true H, D, W of (25) at (q, qd).
    pub h: Matrix2<f64>,
    pub d: Matrix2<f64>,
    pub w: Vector2<f64>,
    /// The true model uncertainty |H ydd_r + D yd_r + W - F-hat| of (32) (F-hat = 0).
    pub uncertainty: f64,
    pub dx: X,
}

impl Point {
    /// e_cf of (12).
    pub fn e_cf(&self) -> Vector2<f64> {
        self.ctrl.ii.e_cf()
    }

    /// e_c, the true image error.
    pub fn e_c(&self) -> Vector2<f64> {
        self.y_c - self.input.ystar_c
    }
}

/// The loop failed (a singular Jacobian, a non-finite state, a step that collapsed).
pub type Failure = String;

/// The law's outputs at one point, from the controller object or the copy.
struct LawOut {
    v_r: Vector2<f64>,
    v_r_dot: Vector2<f64>,
    s: Vector2<f64>,
    rho: f64,
    force: Vector2<f64>,
    tau: Vector2<f64>,
    dc: VisualState,
}

pub struct Rig {
    pub config: Config,
    pub ctrl: CascadeController,
    pub perturbation: Perturbation,
    /// The servo of (41)-(46) with the controller's gains: the analysis's Psi-bar_f, beta_1, z.
    pub servo: IiServo,
    /// The same gains in the kinematic form (regressor of (9)-(10)).
    kinematic_servo: IiServo,
    pub reference_model: ReferenceModel,
    pub desired: DesiredTrajectory<PaperReference>,
    nominal: PlanarTask,
    nominal_ws: TaskWorkspace,
    pub plant: PlanarTask,
    plant_ws: TaskWorkspace,
    pub camera: Camera,
    pub theta_star: Params,
}

fn two_link() -> (Model, PlanarTaskSpec) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/two_link_planar.urdf");
    (
        Model::from_urdf_file(path).unwrap(),
        PlanarTaskSpec::new("ee", ["joint1", "joint2"]),
    )
}

fn err(e: impl std::fmt::Display) -> Failure {
    e.to_string()
}

impl Rig {
    pub fn new(config: Config, perturbation: Perturbation) -> Self {
        let (model, spec) = two_link();
        let scale = config.plant_scale;
        let plant_model = model
            .clone()
            .with_scaled_links(move |link| match link {
                "link1" => scale[0],
                "link2" => scale[1],
                _ => 1.0,
            })
            .unwrap();
        let desired = DesiredTrajectory::new(config.reference);
        let ctrl = CascadeController::new(&model, &spec, desired.boxed(), config.options).unwrap();
        let servo = *ctrl.servo();
        let mut kinematic = config.options.servo;
        kinematic.form = Form::Kinematic;
        let nominal = PlanarTask::new(&model, &spec).unwrap();
        let plant = PlanarTask::new(&plant_model, &spec).unwrap();
        let camera = Camera::from_rotation_and_discrepancy(config.phi, config.h).unwrap();
        let theta_star = servo.ideal_parameters(&camera.kp(), &camera.yc0()).unwrap();
        Self {
            reference_model: ReferenceModel::new(ctrl.lambda()).unwrap(),
            kinematic_servo: IiServo::new(kinematic).unwrap(),
            servo,
            desired,
            nominal_ws: nominal.workspace(),
            nominal,
            plant_ws: plant.workspace(),
            plant,
            camera,
            theta_star,
            ctrl,
            perturbation,
            config,
        }
    }

    pub fn kp(&self) -> Matrix2<f64> {
        self.camera.kp()
    }

    pub fn lambda_f(&self) -> f64 {
        self.servo.lambda_f()
    }

    pub fn lambda(&self) -> f64 {
        self.servo.lambda()
    }

    pub fn gamma_inv(&self) -> Matrix2<f64> {
        self.servo.gamma_inv()
    }

    pub fn k_d(&self) -> Vector2<f64> {
        self.config.options.law.k_d()
    }

    pub fn epsilon(&self) -> f64 {
        self.config.options.law.epsilon()
    }

    /// The initial state: the controller reset on the first reading (design notes' defaults;
    /// on the trajectory, y*_c(0) and y*_cf(0) moved to the periodic solution), qd(0) such
    /// that s(0) = `config.s0`, and s_f(0) such that the vanishing term of (38) is zero (the
    /// paper's epsilon_t = 0): (39) holds at t = 0 and, as (46) is the unfiltered (45), for all
    /// t.
    pub fn initial_state(&mut self) -> X {
        let mut q0 = self.config.q0;
        let ystar0 = self.config.periodic_ystar0();
        if self.config.on_trajectory {
            let y0 = self.camera.unproject(&ystar0);
            q0 = self.nominal.inverse_kinematics(&y0, &q0).unwrap();
        }
        let st = self
            .plant
            .evaluate(&mut self.plant_ws, &q0, &Vector2::zeros())
            .unwrap();
        let y_c = self.camera.project(&st.y);
        let m = Measurement::joints(0.0, q0, Vector2::zeros()).with_frame(y_c, 0.0);
        self.ctrl.reset(&m).unwrap();
        let mut c = VisualState::from_slice(self.ctrl.state());
        if self.config.on_trajectory {
            c.ystar_c = ystar0;
            c.ii.ystar_cf = ystar0 / self.lambda_f();
            self.ctrl.set_state(&c.to_array()).unwrap();
        }
        let qd0 = self
            .ctrl
            .joint_velocity_for(&c.to_array(), 0.0, &q0, &y_c, &self.config.s0)
            .unwrap();
        let mut x = X::zeros();
        x.fixed_rows_mut::<2>(Q).copy_from(&q0);
        x.fixed_rows_mut::<2>(QD).copy_from(&qd0);
        x.fixed_rows_mut::<16>(CTRL).copy_from_slice(&c.to_array());
        let p = self.point(0.0, &x).unwrap();
        let s_f0 = self.s_f_without_vanishing_term(&p);
        x.fixed_rows_mut::<2>(SF).copy_from(&s_f0);
        x
    }

    /// The s_f for which epsilon_t = dy_cf/dt + lambda y_cf - K_p v_rf - K_p s_f of (38)-(39)
    /// is zero at a point.
    pub fn s_f_without_vanishing_term(&self, p: &Point) -> Vector2<f64> {
        self.camera.kp_inverse() * (self.vanishing_term(p) + self.kp() * p.s_f)
    }

    /// epsilon_t of (38)-(39) at a point: dy_cf/dt + lambda y_cf - K_p (v_rf + s_f), with
    /// v_rf of (45).
    pub fn vanishing_term(&self, p: &Point) -> Vector2<f64> {
        let y_cf_dot = p.y_c - p.ctrl.ii.y_cf * self.lambda_f();
        let v_rf = self.servo.filtered_output(&p.ctrl.ii, &p.input);
        y_cf_dot + p.ctrl.ii.y_cf * self.lambda() - self.kp() * (v_rf + p.s_f)
    }

    // The perturbed I&I law: output (46), derivatives (4), (11), (43) and d(46)/dt.
    fn law_servo(&self) -> &IiServo {
        match self.perturbation {
            Perturbation::DropLambdaYc41 => &self.kinematic_servo,
            _ => &self.servo,
        }
    }

    fn law_derivatives(&self, ii: &IiState, input: &ServoInput) -> IiState {
        let sv = self.law_servo();
        let mut d = sv.derivatives(ii, input);
        match self.perturbation {
            Perturbation::FlipSign43 => d.theta_hat = -d.theta_hat,
            Perturbation::Factor43(k) => {
                // -(k lf Psi_f - Psi)^T G e = -(2 lf Psi_f - Psi)^T G e + (2 - k) lf Psi_f^T G e.
                let g = sv.gamma_inv() * ii.e_cf();
                d.theta_hat += sv.psi_f(ii, input).transpose() * g * ((2.0 - k) * sv.lambda_f());
            }
            _ => {}
        }
        d
    }

    fn law_output_rate(
        &self,
        ii: &IiState,
        input: &ServoInput,
        rates: &ServoInputRates,
    ) -> Vector2<f64> {
        let sv = self.law_servo();
        // (46) holds theta-hat linearly through Psi-bar theta-hat: a changed dtheta-hat/dt
        // changes dv_r/dt by Psi-bar times the change.
        let change =
            self.law_derivatives(ii, input).theta_hat - sv.derivatives(ii, input).theta_hat;
        sv.output_rate(ii, input, rates) + sv.psi(input) * change
    }

    /// The cascade's composition from the building blocks, with the perturbation applied.
    fn copy(
        &mut self,
        c: &VisualState,
        input: &ServoInput,
        rates: &ServoInputRates,
        ystar_c_dot: &Vector2<f64>,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
    ) -> Result<LawOut, Failure> {
        let v_r = self.law_servo().output(&c.ii, input);
        let v_r_dot = self.law_output_rate(&c.ii, input, rates);
        let dii = self.law_derivatives(&c.ii, input);
        let st = self
            .nominal
            .evaluate(&mut self.nominal_ws, q, qd)
            .map_err(err)?;
        let sl = self
            .reference_model
            .sliding(&st.y, &st.yd, &c.y_m, &v_r, &v_r_dot);
        let rho = self.config.options.rho.evaluate(&RhoInputs {
            state: st,
            yd_r: sl.yr_dot,
            ydd_r: sl.yr_ddot,
        });
        let law = self.config.options.law;
        let mut force = law.force(&Vector2::zeros(), &sl.s, rho);
        if self.perturbation == Perturbation::FlipKd {
            force += law.k_d().component_mul(&sl.s) * 2.0;
        }
        Ok(LawOut {
            v_r,
            v_r_dot,
            s: sl.s,
            rho,
            force,
            tau: st.force_to_torque(&force),
            dc: VisualState {
                ystar_c: *ystar_c_dot,
                ii: dii,
                y_m: self.reference_model.derivative(&c.y_m, &v_r),
                y_c_filter: Vector2::zeros(),
            },
        })
    }

    /// Everything at (t, x), with the controller object (unperturbed) or the copy of its
    /// composition (perturbed).
    pub fn point(&mut self, t: f64, x: &X) -> Result<Point, Failure> {
        if !x.iter().all(|v| v.is_finite()) {
            return Err("non-finite state".into());
        }
        let (q, qd) = (get(x, Q), get(x, QD));
        let c = VisualState::from_slice(&x.as_slice()[CTRL..CTRL + 16]);
        let s_f = get(x, SF);
        let st = self
            .plant
            .evaluate(&mut self.plant_ws, &q, &qd)
            .map_err(err)?;
        let (y, yd, h, d_mat, w_vec) = (st.y, st.yd, st.h, st.d, st.w);
        let y_c = self.camera.project(&y);
        let y_c_dot = self.camera.project_velocity(&yd);
        let ds = self.desired.eval(t, &c.ystar_c);
        let input = ServoInput {
            y_c,
            ystar_c: ds.y,
            ystar_c_dot: ds.y_dot,
        };
        let rates = ServoInputRates {
            y_c_dot,
            ystar_c_ddot: ds.y_ddot,
        };
        let law = match self.perturbation {
            Perturbation::None => {
                let m = Measurement::joints(t, q, qd)
                    .with_frame(y_c, t)
                    .with_image_velocity(y_c_dot);
                let ca = c.to_array();
                let cmd = self.ctrl.output(&ca, &m).map_err(err)?;
                let mut dca = [0.0; VisualState::DIM];
                self.ctrl.derivatives(&ca, &m, &mut dca).map_err(err)?;
                let dc = VisualState::from_slice(&dca);
                let dg = *self.ctrl.diagnostics();
                LawOut {
                    v_r: dg.v,
                    v_r_dot: self.servo.output_rate(&c.ii, &input, &rates),
                    s: dg.s,
                    rho: dg.rho,
                    force: dg.force,
                    tau: cmd.value(),
                    dc,
                }
            }
            _ => self.copy(&c, &input, &rates, &ds.y_dot, &q, &qd)?,
        };
        let s = yd + y * self.lambda() - law.v_r;
        let sl = self
            .reference_model
            .sliding(&y, &yd, &c.y_m, &law.v_r, &law.v_r_dot);
        let qdd = self
            .plant
            .forward_dynamics(&mut self.plant_ws, &q, &qd, &law.tau)
            .map_err(err)?;
        let uncertainty = (h * sl.yr_ddot + d_mat * sl.yr_dot + w_vec).norm();
        let mut dx = X::zeros();
        dx.fixed_rows_mut::<2>(Q).copy_from(&qd);
        dx.fixed_rows_mut::<2>(QD).copy_from(&qdd);
        dx.fixed_rows_mut::<16>(CTRL)
            .copy_from_slice(&law.dc.to_array());
        dx.fixed_rows_mut::<2>(SF)
            .copy_from(&(s - s_f * self.lambda_f()));
        Ok(Point {
            t,
            q,
            qd,
            y,
            yd,
            y_c,
            y_c_dot,
            ctrl: c,
            s_f,
            input,
            v_r: law.v_r,
            v_r_dot: law.v_r_dot,
            s,
            s_law: law.s,
            yr_dot: sl.yr_dot,
            yr_ddot: sl.yr_ddot,
            rho: law.rho,
            force: law.force,
            tau: law.tau,
            h,
            d: d_mat,
            w: w_vec,
            uncertainty,
            dx,
        })
    }

    /// With no perturbation, the copy's command and state derivative against the controller
    /// object's at (t, x): the largest relative difference.
    pub fn copy_matches_controller(&mut self, t: f64, x: &X) -> f64 {
        assert_eq!(self.perturbation, Perturbation::None);
        let p = self.point(t, x).unwrap();
        let ds = self.desired.eval(t, &p.ctrl.ystar_c);
        let rates = ServoInputRates {
            y_c_dot: p.y_c_dot,
            ystar_c_ddot: ds.y_ddot,
        };
        let c = self
            .copy(&p.ctrl, &p.input, &rates, &ds.y_dot, &p.q, &p.qd)
            .unwrap();
        let rel = |a: f64, b: f64| (a - b).abs() / a.abs().max(b.abs()).max(1e-300);
        let mut worst = rel(c.rho, p.rho);
        for i in 0..2 {
            worst = worst.max(rel(c.tau[i], p.tau[i]));
        }
        let a = c.dc.to_array();
        let b = &p.dx.as_slice()[CTRL..CTRL + 16];
        for i in 0..16 {
            worst = worst.max((a[i] - b[i]).abs() / (1e-12 + b[i].abs()));
        }
        worst
    }

    pub fn f(&mut self, t: f64, x: &X) -> Result<X, Failure> {
        Ok(self.point(t, x)?.dx)
    }

    pub fn step(&mut self, t: f64, x: &X, h: f64) -> Result<X, Failure> {
        let k1 = self.f(t, x)?;
        let k2 = self.f(t + 0.5 * h, &(x + k1 * (0.5 * h)))?;
        let k3 = self.f(t + 0.5 * h, &(x + k2 * (0.5 * h)))?;
        let k4 = self.f(t + h, &(x + k3 * h))?;
        Ok(x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0))
    }

    /// d/dt of `g` along the loop at (t, x) by central differences over RK4 steps of +-`d`
    /// (independent of any error equation).
    pub fn rate_of<const K: usize>(
        &mut self,
        t: f64,
        x: &X,
        d: f64,
        g: impl Fn(&Self, &Point) -> SVector<f64, K>,
    ) -> Result<SVector<f64, K>, Failure> {
        let xp = self.step(t, x, d)?;
        let xm = self.step(t, x, -d)?;
        let pp = self.point(t + d, &xp)?;
        let pm = self.point(t - d, &xm)?;
        Ok((g(self, &pp) - g(self, &pm)) / (2.0 * d))
    }

    /// The fastest rate of the loop at a point: the boundary layer's gain rho / (|s| + epsilon)
    /// plus K_D, through the smallest eigenvalue of H (ds/dt ~ -H^-1 (rho/(|s|+eps) + K_D) s).
    pub fn fast_rate(&self, p: &Point) -> f64 {
        let gain = p.rho / (p.s.norm() + self.epsilon()) + self.k_d().max();
        gain / p.h.symmetric_eigenvalues().min()
    }

    /// Integrates from (0, x0) to `t_end` with RK4 steps of at most `h_max` and at most
    /// 1.5 / [`Rig::fast_rate`], landing on every multiple of `sample`; calls `at` at t = 0 and
    /// at each multiple of `sample` and stops early when it returns false. Returns the last
    /// state and its time.
    pub fn run(
        &mut self,
        x0: &X,
        t_end: f64,
        h_max: f64,
        sample: f64,
        mut at: impl FnMut(&mut Self, f64, &X) -> bool,
    ) -> Result<(f64, X), Failure> {
        let mut x = *x0;
        let n = (t_end / sample).round() as usize;
        if !at(self, 0.0, &x) {
            return Ok((0.0, x));
        }
        for k in 0..n {
            let (t0, t1) = (k as f64 * sample, (k + 1) as f64 * sample);
            let mut t = t0;
            while t < t1 - 1e-9 * sample {
                let p = self.point(t, &x)?;
                let h = h_max.min(1.5 / self.fast_rate(&p)).min(t1 - t);
                if h < 1e-7 && h < t1 - t {
                    return Err(format!("step {h:e} at t = {t}"));
                }
                x = self.step(t, &x, h)?;
                t += h;
            }
            if !at(self, t1, &x) {
                return Ok((t1, x));
            }
        }
        Ok((n as f64 * sample, x))
    }

    /// z of (44) at a point (theta^* of the true camera).
    pub fn z(&self, p: &Point) -> Params {
        self.servo.z(&p.ctrl.ii, &p.input, &self.theta_star)
    }

    /// Psi-bar_f of (41) at a point.
    pub fn psi_f(&self, p: &Point) -> Regressor {
        self.servo.psi_f(&p.ctrl.ii, &p.input)
    }

    /// V_r = s^T H s / 2 of (29), with the plant's H.
    pub fn v_r(&self, p: &Point) -> f64 {
        0.5 * p.s.dot(&(p.h * p.s))
    }

    /// V of (50) with the weights of a certificate: (|e_cf|^2 + alpha |z|^2 + delta |s_f|^2)/2
    /// + gamma V_r (V_r with the weight that (51) and B_44 = gamma K_D of (55) give it).
    pub fn v50(&self, p: &Point, cert: &Certificate) -> f64 {
        v50_filter_part(&p.e_cf(), &self.z(p), &p.s_f, cert.alpha, cert.delta)
            + cert.gamma * self.v_r(p)
    }

    /// eta of (54).
    pub fn eta(&self, p: &Point) -> SVector<f64, 8> {
        let z_psi = self.psi_f(p) * self.z(p);
        eta(&p.e_cf(), &z_psi, &p.s_f, &p.s)
    }

    /// The certificate of `iivs check` for this loop (default options).
    pub fn certificate(&self) -> Certificate {
        stability_certificate(
            &self.kp(),
            &self.config.options.servo.gamma,
            self.lambda_f(),
            &self.k_d(),
            CertificateOptions::default(),
        )
        .unwrap()
    }

    /// sigma(s) of the robust law ((69): s / (|s| + epsilon)).
    pub fn switching(&self, s: &Vector2<f64>) -> Vector2<f64> {
        self.config.options.law.switching(s)
    }
}

pub fn get(x: &X, i: usize) -> Vector2<f64> {
    Vector2::new(x[i], x[i + 1])
}

/// The quadratic form eta^T B eta.
pub fn quad(b: &SMatrix<f64, 8, 8>, e: &SVector<f64, 8>) -> f64 {
    (e.transpose() * b * e)[0]
}
