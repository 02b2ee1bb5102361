//! The range checks of a scenario that serde cannot express; each error names its key.

use super::{
    finite, grid_too_large, invalid, non_negative, positive, too_many, Anchor, ImageVelocityChoice,
    IntegratorKind, Mode, ReferenceSection, RhoSection, Scenario, ScenarioError, SmoothingChoice,
};

/// The magnitudes K_p's largest entry may take, and y_c0's at most: far from both ends of
/// f64's range, so that K_p^-1, det K_p and squared image errors stay finite and nonzero.
pub const CAMERA_SCALE: (f64, f64) = (1e-100, 1e100);

impl Scenario {
    /// Range checks that serde cannot express, section by section; each error names the key.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.validate_name()?;
        self.validate_sim()?;
        self.validate_costs()?;
        self.validate_servo()?;
        self.validate_robust()?;
        self.validate_law_and_mode()?;
        self.validate_rho()?;
        self.validate_camera()?;
        self.validate_reference()?;
        self.validate_controller_substeps()?;
        self.validate_robot()?;
        self.validate_initial()?;
        if let Some(e) = &self.experiment {
            e.validate(self)?;
        }
        self.validate_sampled_keys()?;
        self.sensor.validate(self)?;
        self.validate_frames()?;
        self.plant.validate(self)?;
        self.validate_cascade_keys()?;
        self.validate_faults()
    }

    /// Settings of the sampled driver that another run would ignore: `sim.camera_period` outside
    /// the sampled mode, `sim.mode = "sampled"` with an `[experiment]` (which has its own
    /// periods). Refused, as camera faults are, rather than silently without effect.
    fn validate_sampled_keys(&self) -> Result<(), ScenarioError> {
        let experiment = self.experiment.is_some();
        if experiment && self.sim.mode.is_sampled() {
            return Err(invalid(
                "sim.mode",
                "\"sampled\" does not apply to the [experiment] set-up, which runs at its own \
                 periods (experiment.visual_period, experiment.servo_period, \
                 experiment.frame_rate) and would ignore it",
            ));
        }
        if self.sim.camera_period.is_some() && (experiment || !self.sim.mode.is_sampled()) {
            let run = if experiment {
                "the [experiment] set-up (its camera runs at experiment.frame_rate)"
            } else {
                "the continuous mode (its controller sees the camera at every evaluation)"
            };
            return Err(invalid(
                "sim.camera_period",
                format!("is the frame period of the sampled mode (sim.mode = \"sampled\"), not of {run}, which would ignore it"),
            ));
        }
        Ok(())
    }

    /// Settings of the cascade's law that a run without it would ignore (issue 31, class 10):
    /// with `[experiment]` or a kinematic form (`servo.form` "kinematic", "kinematic_pd",
    /// "ibvs": joint-velocity set-points, no sliding-mode law and no dy_c/dt), a given
    /// `servo.image_velocity` other than "auto" and a `robust.smoothing` other than the default
    /// are refused, as `sim.camera_period` is outside the sampled mode.
    fn validate_cascade_keys(&self) -> Result<(), ScenarioError> {
        let run = if self.experiment.is_some() {
            "the [experiment] set-up (a kinematic law behind a velocity loop)".to_string()
        } else if self.servo.form.is_kinematic() {
            let form = self.servo.form.name();
            format!("servo.form = \"{form}\" (joint-velocity set-points)")
        } else {
            return Ok(());
        };
        if let Some(v) = self
            .servo
            .image_velocity
            .filter(|v| *v != ImageVelocityChoice::Auto)
        {
            return Err(invalid(
                "servo.image_velocity",
                format!("\"{}\" is where the cascade's law takes dy_c/dt from; {run} reads no image velocity and would ignore it", v.name()),
            ));
        }
        if self.robust.smoothing != SmoothingChoice::default() {
            return Err(invalid(
                "robust.smoothing",
                format!("\"{}\" smooths the cascade's sliding-mode law (31); {run} has none and would ignore it", self.robust.smoothing.name()),
            ));
        }
        Ok(())
    }

    /// `[sim]`: durations, rates, tolerances and steps > 0.
    fn validate_sim(&self) -> Result<(), ScenarioError> {
        positive("sim.duration", self.sim.duration)?;
        positive("sim.output_rate", self.sim.output_rate)?;
        positive("sim.rtol", self.sim.rtol)?;
        positive("sim.atol", self.sim.atol)?;
        positive("sim.max_step", self.sim.max_step)?;
        if let Some(step) = self.sim.step {
            positive("sim.step", step)?;
        }
        positive("sim.control_period", self.sim.control_period)?;
        if self.sim.max_evaluations == 0 {
            // The run would end "stalled" at t = 0 before its first step.
            return Err(invalid(
                "sim.max_evaluations",
                "must be a whole number >= 1, got 0 (no step could be taken)",
            ));
        }
        if let Some(d) = self.sim.divergence_limit {
            positive("sim.divergence_limit", d)?;
        }
        if let Some(d) = self.sim.tracking_tolerance {
            positive("sim.tracking_tolerance", d)?;
        }
        if let Some(p) = self.sim.camera_period {
            positive("sim.camera_period", p)?;
        }
        Ok(())
    }

    /// `name` becomes the default output folder out/NAME: letters, digits, `_`, `-` and `.`,
    /// not starting with `.` (no path can escape out/).
    fn validate_name(&self) -> Result<(), ScenarioError> {
        let ok = !self.name.is_empty()
            && self.name.len() <= 100
            && !self.name.starts_with('.')
            && self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
        if ok {
            Ok(())
        } else {
            Err(invalid(
                "name",
                format!(
                    "'{}' is used as a folder name: use letters, digits, '_', '-' and '.' (not first), at most 100",
                    self.name.escape_debug()
                ),
            ))
        }
    }

    /// Refuses a run whose cost is absurd before it starts, with the number and the limit: rows
    /// held in memory, steps a fixed-step method or a step cap implies, controller ticks,
    /// camera frames, rho's grid; and a duration that is not a whole number of output periods
    /// (or, sampled, of control periods).
    fn validate_costs(&self) -> Result<(), ScenarioError> {
        let sim = &self.sim;
        let d = sim.duration;
        cap(
            "sim.output_rate",
            "rows (sim.duration * sim.output_rate)",
            d * sim.output_rate,
            MAX_ROWS,
        )?;
        whole(
            "sim.output_rate",
            "sim.duration * sim.output_rate",
            d * sim.output_rate,
        )?;
        cap(
            "sim.max_step",
            "steps of at most sim.max_step over sim.duration",
            d / sim.max_step,
            1e9,
        )?;
        // Ticks first: the sampled sub-step defaults to the period, whose cost they name.
        self.validate_sampled_costs()?;
        let step = match sim.mode {
            Mode::Sampled => Some(sim.hold_step()),
            _ => (sim.integrator == IntegratorKind::Rk4).then(|| sim.rk4_step()),
        };
        if let Some(step) = step {
            cap(
                "sim.step",
                "RK4 steps (sim.duration / sim.step)",
                d / step,
                1e9,
            )?;
        }
        if let RhoSection::Derived { grid, .. } = &self.robust.rho {
            if let Some(why) = grid_too_large(*grid) {
                return Err(invalid("robust.rho.grid", why));
            }
        }
        Ok(())
    }

    /// The sampled mode's and the experiment's costs, and whole numbers of periods.
    fn validate_sampled_costs(&self) -> Result<(), ScenarioError> {
        let sim = &self.sim;
        let d = sim.duration;
        if sim.mode == Mode::Sampled {
            cap(
                "sim.control_period",
                "controller ticks",
                d / sim.control_period,
                1e8,
            )?;
            whole(
                "sim.control_period",
                "sim.duration / sim.control_period",
                d / sim.control_period,
            )?;
            let per_row = 1.0 / (sim.output_rate * sim.control_period);
            whole(
                "sim.output_rate",
                "control ticks per output row (1 / (sim.output_rate * sim.control_period))",
                per_row,
            )?;
            if let Some(p) = sim.camera_period {
                camera_period_fits(p, d)?;
            }
        }
        if let Some(e) = &self.experiment {
            // A period of 0 is a range error of its own key, not an infinite cost.
            positive("experiment.visual_period", e.visual_period)?;
            positive("experiment.servo_period", e.servo_period)?;
            positive("experiment.frame_rate", e.frame_rate)?;
            cap(
                "experiment.frame_rate",
                "camera frames",
                d * e.frame_rate,
                1e8,
            )?;
            let servo = d / e.servo_period * e.plant_substeps as f64;
            cap("experiment.servo_period", "plant steps", servo, 1e9)?;
            let ctrl = d / e.visual_period * e.controller_substeps as f64;
            cap(
                "experiment.controller_substeps",
                "controller steps",
                ctrl,
                1e9,
            )?;
        }
        Ok(())
    }

    /// The controller's discrete update integrates its own states over each period in RK4
    /// sub-steps of at most 0.25 / its fastest rate (`control::update_substeps`): refused when
    /// one update would take more than `control::MAX_UPDATE_SUBSTEPS` of them (the run would
    /// hang inside a tick, where no Ctrl-C is looked at), or the run more than 1e9, naming the
    /// fastest rate's key and the period's.
    fn validate_controller_substeps(&self) -> Result<(), ScenarioError> {
        let (period_key, period, min) = match (&self.experiment, self.sim.mode) {
            (Some(e), _) => (
                "experiment.visual_period",
                e.visual_period,
                e.controller_substeps,
            ),
            (None, Mode::Sampled) => ("sim.control_period", self.sim.control_period, 1),
            (None, Mode::Continuous) => return Ok(()),
        };
        let reference_rate = match self.reference {
            ReferenceSection::Paper { rate, .. } | ReferenceSection::Ellipse { rate, .. } => rate,
        };
        let mut rates = vec![
            ("servo.lambda_f", self.servo.lambda_f),
            ("reference.rate", reference_rate),
        ];
        if self.servo.form.is_cascade() {
            rates.push(("robust.lambda", self.robust.lambda));
        }
        if self.servo.resolved_image_velocity(self.sim.mode) == ImageVelocityChoice::Frames {
            rates.push((
                "servo.image_velocity_cutoff",
                self.servo.image_velocity_cutoff,
            ));
        }
        let (rate_key, rate) = rates
            .into_iter()
            .fold(("", 0.0), |a, b| if b.1 > a.1 { b } else { a });
        let per_update = crate::control::update_substeps(period, rate, min);
        let limit = crate::control::MAX_UPDATE_SUBSTEPS as f64;
        let total = per_update * (self.sim.duration / period).ceil();
        let why = if per_update > limit {
            format!(
                "{rate_key} = {rate} /s with {period_key} = {period} s takes {per_update:.3e} RK4 \
                 sub-steps of the controller's states per update (steps of 0.25 / {rate_key}), \
                 more than the {limit:.0e} an update may take"
            )
        } else if total > 1e9 {
            format!(
                "{rate_key} = {rate} /s with {period_key} = {period} s takes {total:.3e} RK4 \
                 sub-steps of the controller's states over sim.duration ({per_update} per update), \
                 more than the 1e9 a run may take"
            )
        } else {
            return Ok(());
        };
        Err(invalid(rate_key, why))
    }

    /// `[servo]`: lambda_f > 0, finite theta-hat(0) and bias, a nonsingular Gamma.
    fn validate_servo(&self) -> Result<(), ScenarioError> {
        positive("servo.lambda_f", self.servo.lambda_f)?;
        finite("servo.theta0", &self.servo.theta0)?;
        finite("servo.bias0", &self.servo.bias0)?;
        positive("servo.bias_scale", self.servo.bias_scale)?;
        let g = self.gamma();
        if !g.iter().all(|x| x.is_finite()) {
            return Err(invalid("servo.gamma", "must be finite"));
        }
        if g.determinant().abs() < 1e-300 {
            return Err(invalid(
                "servo.gamma",
                "is singular (the laws use its inverse)",
            ));
        }
        Ok(())
    }

    /// `[robust]`: lambda, epsilon, K_D > 0.
    fn validate_robust(&self) -> Result<(), ScenarioError> {
        positive("robust.lambda", self.robust.lambda)?;
        positive("robust.epsilon", self.robust.epsilon)?;
        positive("robust.k_d[0]", self.robust.k_d[0])?;
        positive("robust.k_d[1]", self.robust.k_d[1])?;
        let alpha = self.robust.implicit_alpha;
        if !(alpha > 0.0 && alpha <= 1.0) {
            return Err(invalid(
                "robust.implicit_alpha",
                format!("must be in (0, 1] (the fraction of the implicit law's dead-beat step), got {alpha}"),
            ));
        }
        self.robust.adaptive.validate()
    }

    /// The law against the mode: the implicit law is discrete, the unsmoothed sign chatters
    /// under an error-controlled integrator.
    fn validate_law_and_mode(&self) -> Result<(), ScenarioError> {
        if self.robust.smoothing == SmoothingChoice::Implicit
            && self.servo.form.is_cascade()
            && self.sim.mode != Mode::Sampled
        {
            return Err(invalid(
                "robust.smoothing",
                "\"implicit\" is the discrete-time law of a controller sampled at \
                 sim.control_period: set sim.mode = \"sampled\" (the continuous-time limit of \
                 the implicit law is the unsmoothed \"sign\")",
            ));
        }
        positive(
            "servo.image_velocity_cutoff",
            self.servo.image_velocity_cutoff,
        )?;
        if self.robust.smoothing == SmoothingChoice::Sign
            && self.servo.form.is_cascade()
            && self.sim.mode == Mode::Continuous
            && self.sim.integrator != IntegratorKind::Rk4
        {
            // Measured: no progress past a few milliseconds in a minute, with every adaptive
            // method and in both coordinates. Nor is "sign" a way out elsewhere: sampled, it
            // diverges at t = 5 ms; with rk4, at the first step. The implicit discretisation of
            // (31) is the sign law that works (sampled mode).
            return Err(invalid(
                "robust.smoothing",
                format!(
                    "\"sign\" (the unsmoothed law (31)) makes the continuous loop chatter on s = 0, \
                     where the error-controlled integrator '{}' cannot make progress (and it \
                     diverges in the sampled mode, in 5 ms, and with rk4); use \
                     \"boundary_layer\" or \"tanh\", or \"implicit\" (the implicit \
                     discretisation of the sign law) with sim.mode = \"sampled\"",
                    self.sim.integrator.name()
                ),
            ));
        }
        Ok(())
    }

    /// `[robust.rho]`: the bound's constants.
    fn validate_rho(&self) -> Result<(), ScenarioError> {
        match &self.robust.rho {
            RhoSection::Paper70 { m_bar, k, .. } => {
                positive("robust.rho.m_bar", *m_bar)?;
                non_negative("robust.rho.k", *k)?;
            }
            RhoSection::NormBounds {
                m_max,
                m_min,
                c_max,
                g_max,
                fraction,
                k_r,
                ..
            } => {
                if let Some(m) = m_min {
                    positive("robust.rho.m_min", *m)?;
                }
                for (key, x) in [
                    ("robust.rho.m_max", m_max),
                    ("robust.rho.c_max", c_max),
                    ("robust.rho.g_max", g_max),
                    ("robust.rho.fraction", fraction),
                    ("robust.rho.k_r", k_r),
                ] {
                    non_negative(key, *x)?;
                }
            }
            RhoSection::Derived {
                fraction,
                k_r,
                margin,
                grid,
                ..
            } => {
                for (key, x) in [
                    ("robust.rho.fraction", fraction),
                    ("robust.rho.k_r", k_r),
                    ("robust.rho.margin", margin),
                ] {
                    non_negative(key, *x)?;
                }
                if *grid < 2 {
                    return Err(invalid(
                        "robust.rho.grid",
                        "needs at least 2 points per joint",
                    ));
                }
            }
            RhoSection::PerBody { fraction, k_r, .. } => {
                for (key, x) in [("robust.rho.fraction", fraction), ("robust.rho.k_r", k_r)] {
                    non_negative(key, *x)?;
                }
            }
        }
        let (viscous, coulomb) = self.robust.rho.friction();
        non_negative("robust.rho.viscous", viscous)?;
        non_negative("robust.rho.coulomb", coulomb)
    }

    /// `[camera]`: exactly one of kp, (phi, h) of (71), or a pinhole; finite numbers.
    fn validate_camera(&self) -> Result<(), ScenarioError> {
        match (&self.camera.kp, self.camera.phi, self.camera.h) {
            (None, None, None) if self.camera.pinhole.is_some() => {
                let p = self.camera.pinhole.as_ref().expect("checked");
                p.validate()?;
                if self.camera.yc0 != [0.0, 0.0] {
                    return Err(invalid(
                        "camera.yc0",
                        "follows from camera.pinhole (principal point and axis point): leave it out",
                    ));
                }
            }
            (Some(kp), None, None) => {
                finite("camera.kp", &[kp[0][0], kp[0][1], kp[1][0], kp[1][1]])?
            }
            (None, Some(phi), Some(h)) => {
                finite("camera.phi", &[phi]).and(finite("camera.h", &[h]))?
            }
            _ => {
                return Err(invalid(
                    "camera",
                    "give one of kp (a 2x2 matrix), both phi and h of (71), or [camera.pinhole]",
                ))
            }
        }
        finite("camera.yc0", &self.camera.yc0)?;
        self.validate_camera_scale()
    }

    /// K_p's entries within [`CAMERA_SCALE`] and y_c0's below its upper end: past them K_p^-1,
    /// det K_p or the squared image errors overflow or underflow, and the camera would be
    /// called singular for a number that is merely too large.
    fn validate_camera_scale(&self) -> Result<(), ScenarioError> {
        let c = &self.camera;
        let (key, kp, yc0) = match (c.kp, c.h, &c.pinhole) {
            (Some(kp), _, _) => ("camera.kp", kp.concat(), c.yc0),
            (None, Some(h), _) => {
                let (s, co) = c.phi.unwrap_or(0.0).sin_cos();
                ("camera.h", vec![co, s, -h * s, h * co], c.yc0)
            }
            (None, None, Some(p)) => {
                let (kp, yc0) = p.kp_and_bias();
                ("camera.pinhole", kp.as_slice().to_vec(), yc0.into())
            }
            (None, None, None) => return Ok(()),
        };
        let (lo, hi) = CAMERA_SCALE;
        let scale = kp.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        // An all-zero K_p is singular, which the camera says.
        if scale != 0.0 && !(lo..=hi).contains(&scale) {
            return Err(invalid(
                key,
                format!("K_p's largest entry would be {scale:.3e}, outside the {lo:e} to {hi:e} a camera may have (K_p^-1 and the image errors would overflow)"),
            ));
        }
        let big = yc0.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        if big > hi {
            let key = if key == "camera.pinhole" {
                key
            } else {
                "camera.yc0"
            };
            return Err(invalid(
                key,
                format!("y_c0's largest entry would be {big:.3e}, more than the {hi:e} a camera may have (the image errors would overflow)"),
            ));
        }
        Ok(())
    }

    /// `[reference]`: finite constants, a positive rate of (66).
    fn validate_reference(&self) -> Result<(), ScenarioError> {
        match &self.reference {
            ReferenceSection::Paper {
                a,
                b,
                c,
                d,
                w_r,
                sigma,
                rate,
                anchor,
                ..
            } => {
                finite("reference", &[*a, *b, *c, *d, *w_r, *sigma])?;
                positive("reference.rate", *rate)?;
                if *anchor == Anchor::Start {
                    return Err(invalid(
                        "reference.anchor",
                        "\"start\" is for kind = \"ellipse\": (67)-(68) has one offset c for both coordinates, so it cannot be moved onto a start point",
                    ));
                }
            }
            ReferenceSection::Ellipse {
                centre,
                radii,
                omega,
                phase,
                rate,
                anchor,
                ..
            } => {
                let centre = match (centre, anchor) {
                    (Some(c), _) => *c,
                    (None, Anchor::Start) => [0.0; 2],
                    (None, Anchor::Image) => {
                        return Err(invalid(
                            "reference.centre",
                            "missing: give the ellipse's centre in image coordinates, or set reference.anchor = \"start\" to start the curve at the first image point",
                        ))
                    }
                };
                finite(
                    "reference",
                    &[centre[0], centre[1], radii[0], radii[1], *omega, *phase],
                )?;
                positive("reference.rate", *rate)?;
            }
        }
        Ok(())
    }

    /// `[robot]`: one start (q0 or start_point), finite values, positive scales.
    fn validate_robot(&self) -> Result<(), ScenarioError> {
        match (self.robot.q0, self.robot.start_point) {
            (Some(q), None) => finite("robot.q0", &q)?,
            (None, Some(p)) => finite("robot.start_point", &p)?,
            (Some(_), Some(_)) => return Err(invalid("robot", "give q0 or start_point, not both")),
            (None, None) => {
                return Err(invalid(
                    "robot",
                    "a start is needed: q0 (angles) or start_point (in-plane position)",
                ))
            }
        }
        if let Some(seed) = self.robot.ik_seed {
            finite("robot.ik_seed", &seed)?;
            if self.robot.q0.is_some() {
                return Err(invalid(
                    "robot.ik_seed",
                    "seeds the inverse kinematics of robot.start_point; the start here is robot.q0",
                ));
            }
        }
        finite("robot.qd0", &self.robot.qd0)?;
        for (key, t) in [
            (
                "robot.planar_angle_tolerance",
                self.robot.planar_angle_tolerance,
            ),
            (
                "robot.planar_distance_tolerance",
                self.robot.planar_distance_tolerance,
            ),
        ] {
            if let Some(t) = t {
                positive(key, t)?;
            }
        }
        positive("robot.plant_mass_scale", self.robot.plant_mass_scale)?;
        for (link, k) in &self.robot.plant_link_scale {
            positive(&format!("robot.plant_link_scale.{link}"), *k)?;
        }
        positive(
            "robot.singularity_threshold",
            self.robot.singularity_threshold,
        )?;
        for (j, q) in &self.robot.locked {
            finite(&format!("robot.locked.{j}"), &[*q])?;
        }
        Ok(())
    }

    /// `[initial]`: every override finite (a NaN start would only end the run at t = 0).
    fn validate_initial(&self) -> Result<(), ScenarioError> {
        let i = &self.initial;
        for (key, v) in [
            ("initial.ystar_c", i.ystar_c),
            ("initial.y_cf", i.y_cf),
            ("initial.ystar_cf", i.ystar_cf),
            ("initial.y_m", i.y_m),
        ] {
            if let Some(v) = v {
                finite(key, &v)?;
            }
        }
        Ok(())
    }

    /// `[faults]`: a probability and intervals.
    fn validate_faults(&self) -> Result<(), ScenarioError> {
        let f = &self.faults;
        let any =
            f.drop_probability != 0.0 || !f.blackouts.is_empty() || !f.nan_frames_at.is_empty();
        // Only the sampled driver has frames to lose: elsewhere the faults would be ignored.
        if any && (!self.sim.mode.is_sampled() || self.experiment.is_some()) {
            let run = if self.experiment.is_some() {
                "the [experiment] set-up"
            } else {
                "the continuous mode"
            };
            return Err(invalid(
                "faults",
                format!("camera faults apply to the sampled mode only (sim.mode = \"sampled\"), not to {run}, which would ignore them"),
            ));
        }
        if !(0.0..=1.0).contains(&f.drop_probability) {
            return Err(invalid("faults.drop_probability", "must lie in [0, 1]"));
        }
        for b in &f.blackouts {
            if !(b[0] <= b[1]) {
                return Err(invalid(
                    "faults.blackouts",
                    format!("[{}, {}] is not an interval", b[0], b[1]),
                ));
            }
        }
        self.validate_nan_frames()
    }

    /// Each time of `faults.nan_frames_at` NaNs the first frame due at or after it (frames are
    /// due every camera period from t = 0): a time must be after 0 (the frame at t = 0 is the
    /// view the controller is reset with) and at most the last frame due within the run.
    fn validate_nan_frames(&self) -> Result<(), ScenarioError> {
        let period = self.sensor.frame_rate.map(|r| 1.0 / r);
        let period = period.unwrap_or(self.sim.camera_period.unwrap_or(self.sim.control_period));
        let eps = 1e-9 * period;
        let last = ((self.sim.duration + eps) / period).floor() * period;
        for &tf in &self.faults.nan_frames_at {
            let why = if !tf.is_finite() || tf <= 0.0 {
                "must be after t = 0: the frame at t = 0 is the view the controller is reset with"
                    .to_string()
            } else if tf > last + eps {
                format!("is after the last frame due within sim.duration (t = {last} s, a frame every {period} s)")
            } else {
                continue;
            };
            return Err(invalid("faults.nan_frames_at", format!("{tf} s {why}")));
        }
        Ok(())
    }
}

/// A sampled camera period: at most 1e8 frames, and shorter than the run (else only the frame
/// at t = 0 arrives).
fn camera_period_fits(p: f64, duration: f64) -> Result<(), ScenarioError> {
    cap("sim.camera_period", "camera frames", duration / p, 1e8)?;
    if p < duration {
        return Ok(());
    }
    let why = "only the frame at t = 0 would arrive, and the servo would run blind after it";
    Err(invalid(
        "sim.camera_period",
        format!("{p} s is not less than sim.duration = {duration} s: {why}"),
    ))
}

/// The most rows a run may write (streamed to disk, about 8 GB of CSV); a run that keeps its
/// rows in memory may hold fewer ([`crate::sim::log::MAX_ROWS_IN_MEMORY`]).
pub const MAX_ROWS: f64 = 2e7;

/// Refuses `n` above `limit`, naming both.
fn cap(key: &str, what: &str, n: f64, limit: f64) -> Result<(), ScenarioError> {
    match too_many(what, n, limit) {
        Some(why) => Err(invalid(key, why)),
        None => Ok(()),
    }
}

/// Refuses an `n` that is not a whole number >= 1.
fn whole(key: &str, what: &str, n: f64) -> Result<(), ScenarioError> {
    if n < 1.0 - 1e-9 || (n - n.round()).abs() > 1e-6 * n.max(1.0) {
        Err(invalid(
            key,
            format!("{what} = {n} must be a whole number >= 1"),
        ))
    } else {
        Ok(())
    }
}
