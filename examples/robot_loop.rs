//! The loop a user writes for their own robot: read q and qdot at 1 kHz and an image point at
//! 30 Hz, call the controller, send the torques. The library's plant (the URDF's dynamics, 20 %
//! heavier than the model, gravity as the URDF says) and an uncalibrated camera (rotation
//! 0.5 rad, scale 0.5, unknown to the controller) stand in for the robot and the camera.
//!
//! ```text
//! cargo run --release --example robot_loop -- URDF --link LINK --active J1 J2 [J3 ...] \
//!     [--locked NAME=VALUE ...] [--seconds S]
//! ```
//!
//! With three to six active joints about parallel axes (issue 37) the arm is redundant for the
//! image task and the example runs [`RedundantCascade`] instead (see [`run_redundant`]): the
//! sliding-mode law on Khatib's task dynamics (the implicit law on Lambda-hat), a posture law
//! in the null space, in its sampled form: the same 1 kHz loop with 30 Hz frames, one
//! `RedundantCascade::update` per tick. Its JSON line adds `joints`,
//! `min_limit_margin`, `max_posture_error` (rad), `min_sigma_j` and `peak_torque` (N m).
//!
//! It picks a non-singular start within the joint limits (elbow bent), draws a desired ellipse
//! in the image around the start point (radii a tenth of the arm's size in the plane, less when
//! a short joint range leaves no room), uses rho from bounds
//! derived from the URDF and the implicit sliding-mode law, and prints one JSON line:
//! `{"status": ..., "final_ec": ..., "max_ec_last_quarter": ..., "radius": ...}` (image units).
use iivs::control::*;
use iivs::task::*;
use iivs::vision::Camera;
use iivs::Model;
use nalgebra::{DVector, Matrix2, Vector2, Vector4};

/// What the example measured.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    pub status: String,
    pub final_ec: f64,
    pub max_ec_last_quarter: f64,
    pub radius: f64,
}

/// The stand-in for the real robot: the plant's dynamics and the camera.
struct World {
    plant: PlanarTask,
    ws: TaskWorkspace,
    camera: Camera,
    q: Vector2<f64>,
    qd: Vector2<f64>,
}

impl World {
    fn image(&mut self) -> Result<Vector2<f64>, TaskError> {
        Ok(self
            .camera
            .project(&self.plant.position(&mut self.ws, &self.q)?))
    }

    /// One period with the torque held (RK4, four substeps).
    fn step(&mut self, tau: &Vector2<f64>, period: f64) -> Result<(), TaskError> {
        let h = period / 4.0;
        for _ in 0..4 {
            let (q, qd) = (self.q, self.qd);
            let mut f = |q: Vector2<f64>, qd: Vector2<f64>| {
                self.plant.forward_dynamics(&mut self.ws, &q, &qd, tau)
            };
            let a1 = f(q, qd)?;
            let a2 = f(q + qd * (h / 2.0), qd + a1 * (h / 2.0))?;
            let v2 = qd + a1 * (h / 2.0);
            let a3 = f(q + v2 * (h / 2.0), qd + a2 * (h / 2.0))?;
            let v3 = qd + a2 * (h / 2.0);
            let a4 = f(q + v3 * h, qd + a3 * h)?;
            let v4 = qd + a3 * h;
            self.q += (qd + v2 * 2.0 + v3 * 2.0 + v4) * (h / 6.0);
            self.qd += (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (h / 6.0);
        }
        Ok(())
    }
}

/// The joint range used for the search: the limits, or one turn for a continuous joint.
fn range(task: &PlanarTask, i: usize) -> (f64, f64) {
    use std::f64::consts::PI;
    let (lo, hi) = task.joint_range(i).unwrap_or((-PI, PI));
    (lo.max(-PI), hi.min(PI))
}

/// A start within the limits, away from them and from singularities (elbow bent): the grid
/// point with the best conditioned J whose ellipse (a tenth of the arm's size) stays
/// reachable and well conditioned.
fn pick_start(task: &PlanarTask) -> Result<(Vector2<f64>, f64), Box<dyn std::error::Error>> {
    let mut ws = task.workspace();
    ws.dynamics_terms = false;
    let (r0, r1) = (range(task, 0), range(task, 1));
    let n = 24;
    let at = |r: (f64, f64), k: usize| r.0 + (r.1 - r.0) * (0.15 + 0.7 * k as f64 / n as f64);
    // The arm's size in the plane: the first joint's reach, and twice the second's (an
    // ellipse must fit in the annulus the second link sweeps, narrow when it is short).
    let (mut reach, mut second): (f64, f64) = (0.0, 0.0);
    let mut candidates: Vec<(f64, Vector2<f64>)> = Vec::new();
    for i in 0..=n {
        for j in 0..=n {
            let q = Vector2::new(at(r0, i), at(r1, j));
            if let Ok(st) = task.evaluate_kinematics(&mut ws, &q, &Vector2::zeros()) {
                reach = reach.max(st.j.column(0).norm());
                second = second.max(st.j.column(1).norm());
                candidates.push((st.sigma_min / st.sigma_max, q));
            }
        }
    }
    // Conditioning to nine digits: configurations alike by symmetry (for a two-link arm every
    // q_1 at one q_2) tie, and the one nearest the middle of the ranges wins, not whichever
    // round-off puts first.
    let digits = |c: f64| (c * 1e9).round();
    let middle = Vector2::new(0.5 * (r0.0 + r0.1), 0.5 * (r1.0 + r1.1));
    let off = |q: &Vector2<f64>| (q - middle).norm();
    candidates.sort_by(|a, b| {
        (digits(b.0).total_cmp(&digits(a.0))).then(off(&a.1).total_cmp(&off(&b.1)))
    });
    // A tenth of the arm's size, halved (twice at most) when no start has room for it: a
    // joint with a short range, such as a wrist, sweeps only a thin band.
    for radius in [1.0, 0.5, 0.25].map(|f| f * 0.1 * reach.min(2.0 * second)) {
        if let Some(q) = candidates
            .iter()
            .find(|(cond, q)| ellipse_fits(task, &mut ws, q, *cond, radius).unwrap_or(false))
        {
            return Ok((q.1, radius));
        }
    }
    Err("no start configuration with room for the ellipse".into())
}

/// Whether every point of the ellipse of `radius` around `q`'s point (with a fifth to spare)
/// has an inverse kinematics solution within the limits, at least half as well conditioned.
fn ellipse_fits(
    task: &PlanarTask,
    ws: &mut TaskWorkspace,
    q: &Vector2<f64>,
    cond: f64,
    radius: f64,
) -> Result<bool, TaskError> {
    let y0 = task.position(ws, q)?;
    Ok((0..12).all(|k| {
        let a = k as f64 * std::f64::consts::TAU / 12.0;
        let target = y0 + Vector2::new(a.cos(), 0.75 * a.sin()) * (1.2 * radius);
        task.inverse_kinematics(&target, q).is_ok_and(|qk| {
            task.evaluate_kinematics(ws, &qk, &Vector2::zeros())
                .is_ok_and(|st| st.sigma_min > 0.5 * cond * st.sigma_max)
        })
    }))
}

/// Sets up the task, the controller and the stand-in world, runs `seconds`, and reports.
pub fn run(
    urdf: &str,
    link: &str,
    active: [&str; 2],
    locked: &[(String, f64)],
    seconds: f64,
) -> Result<Outcome, Box<dyn std::error::Error>> {
    let model = Model::from_urdf_file(urdf)?;
    let mut spec = PlanarTaskSpec::new(link, active);
    for (name, q) in locked {
        spec = spec.lock(name, *q);
    }
    let task = PlanarTask::new(&model, &spec)?;
    let (q0, reach_radius) = pick_start(&task)?;
    // Task-plane coordinates with their origin at the start point.
    let mut plane = *task.plane();
    plane.origin = task.lift(&task.position(&mut task.workspace(), &q0)?);
    let task = PlanarTask::new(&model, &spec.clone().with_plane(plane))?;
    let camera = Camera::from_matrix(
        Matrix2::new(0.5f64.cos(), 0.5f64.sin(), -0.5f64.sin(), 0.5f64.cos()) * 0.5,
        Vector2::zeros(),
    )?;
    let plant = PlanarTask::new(&model.with_scaled_links(|_| 1.2)?, &spec.with_plane(plane))?;
    let mut world = World {
        ws: plant.workspace(),
        plant,
        camera,
        q: q0,
        qd: Vector2::zeros(),
    };
    // The user's desired curve, drawn in the image around the first frame's point.
    let first = world.image()?;
    let radius = 0.5 * reach_radius;
    let ellipse = Ellipse::new(first, Vector2::new(radius, 0.75 * radius), 0.5, 0.0)?;
    let bounds = derive_bounds(&task, &DerivedBoundsOptions::default())?;
    let options = CascadeOptions {
        servo: IiOptions {
            // The adaptation's natural scale: Gamma grows with the square of the image signals
            // (and of the arm's size, which sets both here); measured best near 0.25 r^2.
            gamma: Matrix2::identity() * (0.25 * radius * radius),
            // The image error's own rate, 2/s: four times the ellipse's 0.5 rad/s. At the
            // paper's 1/s the smallest arm (the two-link one) lagged by a tenth of the radius
            // once per lap; at 2/s all four arms stay under 0.05 of it.
            form: Form::Cascade { lambda: 2.0 },
            theta_hat0: Vector4::new(-1.0, 0.0, 0.0, -1.0),
            ..IiOptions::paper_section_v()
        },
        law: RobustLaw::new(Vector2::new(5.0, 5.0), 1e-2, Smoothing::Implicit)?,
        rho: Rho::derived(&bounds, NominalLaw::Model, 0.3, 0.1),
        nominal: NominalLaw::Model,
        period: Some(1e-3),
        ..CascadeOptions::paper_section_v()
    };
    let ctrl =
        CascadeController::from_task(task, DesiredTrajectory::new(ellipse).boxed(), options)?;
    let errors = control_loop(ctrl, &mut world, seconds)?;
    let last = errors.iter().filter(|(t, _)| *t >= 0.75 * seconds);
    Ok(Outcome {
        status: "completed".into(),
        final_ec: errors.last().map_or(f64::NAN, |e| e.1),
        max_ec_last_quarter: last.map(|e| e.1).fold(0.0, f64::max),
        radius,
    })
}

/// The user's part: 1 kHz encoders, 30 Hz frames, one controller call per tick. Returns the
/// true image error at every tick (the stand-in world knows it; a real loop would not).
fn control_loop(
    mut ctrl: CascadeController,
    world: &mut World,
    seconds: f64,
) -> Result<Vec<(f64, f64)>, Box<dyn std::error::Error>> {
    let (period, frame_period) = (1e-3, 1.0 / 30.0);
    let n = (seconds / period).round() as usize;
    let mut errors = Vec::with_capacity(n);
    let mut next_frame = 0.0;
    for k in 0..=n {
        let t = k as f64 * period;
        let mut m = Measurement::joints(t, world.q, world.qd); // read the encoders
        if t >= next_frame - 1e-9 {
            m = m.with_frame(world.image()?, t); // a new camera frame
            next_frame += frame_period;
        }
        if k == 0 {
            ctrl.reset(&m)?;
        }
        let tau = ctrl.update(&m)?.value(); // the controller's one call
        errors.push((t, (world.image()? - ctrl.diagnostics().ystar_c).norm()));
        world.step(&tau, period)?; // send the torques; the robot moves for one period
    }
    Ok(errors)
}

// ---- Three or more joints (issue 37): the redundant arm ----------------------------------

/// What a k-joint run measured besides the image error.
#[derive(Debug, Clone, PartialEq)]
pub struct RedundantMeasures {
    /// The number of active joints.
    pub joints: usize,
    /// The smallest distance of any joint to one of its limits along the run (rad).
    pub min_limit_margin: f64,
    /// The largest `|q - q_rest|` along the run (rad; the rest posture is the start).
    pub max_posture_error: f64,
    /// The smallest singular value of `J` along the run.
    pub min_sigma: f64,
    /// The largest joint torque (N m).
    pub peak_torque: f64,
}

/// The sampling range of active joint `i` of a k-joint task, cut to one turn.
fn redundant_range(task: &RedundantTask, i: usize) -> (f64, f64) {
    use std::f64::consts::PI;
    let (lo, hi) = task.joint_range(i).unwrap_or((-PI, PI));
    (lo.max(-PI), hi.min(PI))
}

/// The k-joint start: over a grid of the joints' ranges (0.15 to 0.85 of each, at most 4096
/// points), the best conditioned `J` (ties to nine digits go to the point nearest the ranges'
/// middle), and the radius a tenth of the first joint's largest reach.
fn redundant_start(
    task: &RedundantTask,
) -> Result<(DVector<f64>, f64), Box<dyn std::error::Error>> {
    let k = task.k();
    let ranges: Vec<(f64, f64)> = (0..k).map(|i| redundant_range(task, i)).collect();
    let n = (2..=9usize)
        .rev()
        .find(|n| n.checked_pow(k as u32).is_some_and(|p| p <= 4096))
        .ok_or("too many active joints for the start search")?;
    let middle = DVector::from_fn(k, |i, _| 0.5 * (ranges[i].0 + ranges[i].1));
    let mut ws = task.workspace();
    let mut reach: f64 = 0.0;
    let mut best: Option<(f64, f64, DVector<f64>)> = None;
    for index in 0..n.pow(k as u32) {
        let q = DVector::from_fn(k, |i, _| {
            let digit = (index / n.pow(i as u32)) % n;
            let (lo, hi) = ranges[i];
            lo + (hi - lo) * (0.15 + 0.7 * digit as f64 / (n - 1) as f64)
        });
        let Ok(st) = task.evaluate(&mut ws, &q, &DVector::zeros(k)) else {
            continue;
        };
        reach = reach.max(st.j.column(0).norm());
        let cond = (st.sigma_min / st.sigma_max * 1e9).round();
        let off = (&q - &middle).norm();
        if best
            .as_ref()
            .map_or(true, |b| cond > b.0 || (cond == b.0 && off < b.1))
        {
            best = Some((cond, off, q));
        }
    }
    let (_, _, q) = best.ok_or("no regular start configuration")?;
    Ok((q, 0.1 * reach))
}

/// The stand-in for the real k-joint robot: the plant's dynamics and the camera.
struct RedundantWorld {
    plant: RedundantTask,
    ws: RedundantWorkspace,
    camera: Camera,
    q: DVector<f64>,
    qd: DVector<f64>,
}

impl RedundantWorld {
    fn image(&mut self) -> Result<Vector2<f64>, TaskError> {
        Ok(self
            .camera
            .project(&self.plant.position(&mut self.ws, &self.q)?))
    }

    /// One period with the torques held (RK4, four substeps).
    fn step(&mut self, tau: &DVector<f64>, period: f64) -> Result<(), TaskError> {
        let h = period / 4.0;
        for _ in 0..4 {
            let (q, qd) = (self.q.clone(), self.qd.clone());
            let mut f = |q: &DVector<f64>, qd: &DVector<f64>| {
                self.plant.forward_dynamics(&mut self.ws, q, qd, tau)
            };
            let a1 = f(&q, &qd)?;
            let v2 = &qd + &a1 * (h / 2.0);
            let a2 = f(&(&q + &qd * (h / 2.0)), &v2)?;
            let v3 = &qd + &a2 * (h / 2.0);
            let a3 = f(&(&q + &v2 * (h / 2.0)), &v3)?;
            let v4 = &qd + &a3 * h;
            let a4 = f(&(&q + &v3 * h), &v4)?;
            self.q += (&qd + &v2 * 2.0 + &v3 * 2.0 + &v4) * (h / 6.0);
            self.qd += (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (h / 6.0);
        }
        Ok(())
    }
}

/// `(t, |e_c|)` at every tick.
type Trace = Vec<(f64, f64)>;

/// The user's part for k joints, as [`control_loop`] for two: 1 kHz encoders, 30 Hz frames, one
/// `update` of the sampled form per tick, the torques held until the next. Returns the image
/// error at every tick and the measures.
fn redundant_control_loop(
    world: &mut RedundantWorld,
    ctrl: &mut RedundantCascade,
    seconds: f64,
) -> Result<(Trace, RedundantMeasures), Box<dyn std::error::Error>> {
    let (period, frame_period) = (1e-3, 1.0 / 30.0);
    let k = world.plant.k();
    let limits: Vec<(f64, f64)> = (0..k).map(|i| world.plant.limits(i)).collect();
    let mut m = RedundantMeasures {
        joints: k,
        min_limit_margin: f64::INFINITY,
        max_posture_error: 0.0,
        min_sigma: f64::INFINITY,
        peak_torque: 0.0,
    };
    let first = world.image()?;
    ctrl.reset(0.0, &world.q, &first)?;
    let ticks = (seconds / period).round() as usize;
    let mut errors = Vec::with_capacity(ticks + 1);
    let mut next_frame = 0.0;
    for n in 0..=ticks {
        let t = n as f64 * period;
        let y_c = world.image()?;
        let frame = (t >= next_frame - 1e-9).then_some(&y_c); // a new camera frame
        if frame.is_some() {
            next_frame += frame_period;
        }
        let tau = ctrl.update(t, &world.q, &world.qd, frame)?.clone();
        errors.push((t, (y_c - ctrl.sampled_state().ystar_c).norm()));
        for (j, &(lo, hi)) in limits.iter().enumerate() {
            m.min_limit_margin = m.min_limit_margin.min(world.q[j] - lo).min(hi - world.q[j]);
        }
        m.max_posture_error = m
            .max_posture_error
            .max(ctrl.posture().posture_error(&world.q));
        m.min_sigma = m.min_sigma.min(ctrl.diagnostics().sigma_min);
        m.peak_torque = m.peak_torque.max(tau.amax());
        world.step(&tau, period)?;
    }
    Ok((errors, m))
}

/// The controller of the k-joint arm on the nominal `task`: the I&I servo as in [`run`], the
/// sliding-mode law on Khatib's task dynamics with the nominal model and rho of
/// [`RedundantRho`] (the links within 25 % of the URDF's), and the posture law in the null space
/// (rest at the start, stiffness 10 N m/rad, damping 2 N m s/rad, springs of 50 N m/rad within
/// 0.2 rad of each limit).
fn redundant_controller(
    task: RedundantTask,
    q0: &DVector<f64>,
    ellipse: Ellipse,
    radius: f64,
) -> Result<RedundantCascade, Box<dyn std::error::Error>> {
    let options = RedundantOptions {
        servo: IiOptions {
            gamma: Matrix2::identity() * (0.25 * radius * radius),
            form: Form::Cascade { lambda: 2.0 },
            theta_hat0: Vector4::new(-1.0, 0.0, 0.0, -1.0),
            ..IiOptions::paper_section_v()
        },
        // The implicit law over the 1 ms period, planning with 1 - f^2 of Lambda-hat: stable
        // for links within 1 +- f of the URDF's (control::null_space).
        law: RobustLaw::new(Vector2::new(5.0, 5.0), 1e-2, Smoothing::Implicit)?
            .with_implicit_alpha(1.0 - 0.25 * 0.25)?,
        nominal: NominalLaw::Model,
        fraction: 0.25,
        k_r: 0.1,
        terms: RhoTerms::Runtime,
        period: Some(1e-3),
    };
    let limits = (0..task.k()).map(|i| task.limits(i)).collect();
    let posture = PostureLaw::new(q0.clone(), 10.0, 2.0)?.with_limits(limits, 0.2, 50.0)?;
    let desired = DesiredTrajectory::new(ellipse).boxed();
    Ok(RedundantCascade::new(task, desired, options, posture)?)
}

/// [`run`] for three to six active joints about parallel axes (issue 37): the cascade on the
/// redundant arm, [`RedundantCascade`], in its sampled form (the implicit law on Lambda-hat)
/// with the plant and camera of [`run`], the same 1 kHz loop and 30 Hz frames.
pub fn run_redundant(
    urdf: &str,
    link: &str,
    active: &[&str],
    locked: &[(String, f64)],
    seconds: f64,
) -> Result<(Outcome, RedundantMeasures), Box<dyn std::error::Error>> {
    if !(3..=6).contains(&active.len()) {
        return Err(format!("{} active joints: robot_loop runs 2 to 6", active.len()).into());
    }
    let model = Model::from_urdf_file(urdf)?;
    let mut spec = RedundantTaskSpec::new(link, active);
    for (name, q) in locked {
        spec = spec.lock(name, *q);
    }
    let task = RedundantTask::new(&model, &spec)?;
    let (q0, reach_radius) = redundant_start(&task)?;
    let plant = RedundantTask::new(&model.with_scaled_links(|_| 1.2)?, &spec)?;
    let camera = Camera::from_matrix(
        Matrix2::new(0.5f64.cos(), 0.5f64.sin(), -0.5f64.sin(), 0.5f64.cos()) * 0.5,
        Vector2::zeros(),
    )?;
    let k = q0.len();
    let mut world = RedundantWorld {
        ws: plant.workspace(),
        plant,
        camera,
        q: q0.clone(),
        qd: DVector::zeros(k),
    };
    let first = world.image()?;
    let radius = 0.5 * reach_radius;
    let ellipse = Ellipse::new(first, Vector2::new(radius, 0.75 * radius), 0.5, 0.0)?;
    let mut ctrl = redundant_controller(task, &q0, ellipse, radius)?;
    let (errors, m) = redundant_control_loop(&mut world, &mut ctrl, seconds)?;
    let last = errors.iter().filter(|(t, _)| *t >= 0.75 * seconds);
    let outcome = Outcome {
        status: "completed".into(),
        final_ec: errors.last().map_or(f64::NAN, |e| e.1),
        max_ec_last_quarter: last.map(|e| e.1).fold(0.0, f64::max),
        radius,
    };
    Ok((outcome, m))
}

/// The command line.
#[allow(dead_code)]
struct Args {
    urdf: String,
    link: String,
    active: Vec<String>,
    locked: Vec<(String, f64)>,
    seconds: f64,
}

#[allow(dead_code)]
fn parse() -> Result<Args, String> {
    let usage =
        "usage: robot_loop URDF --link LINK --active J1 J2 [J3 ...] [--locked NAME=VALUE ...] [--seconds S]";
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (mut urdf, mut link, mut active, mut locked, mut seconds) =
        (None, None, None, Vec::new(), 30.0f64);
    let mut i = 0;
    while i < args.len() {
        let value = |k: usize| {
            args.get(k)
                .cloned()
                .ok_or(format!("{} needs a value; {usage}", args[i]))
        };
        match args[i].as_str() {
            "--link" => link = Some(value(i + 1)?),
            "--active" => {
                // Every value up to the next flag: two joints, or three to six (redundant).
                let names: Vec<String> = args[i + 1..]
                    .iter()
                    .take_while(|a| !a.starts_with("--"))
                    .cloned()
                    .collect();
                if names.len() < 2 {
                    return Err(format!("--active needs two or more joints; {usage}"));
                }
                i += names.len() - 1;
                active = Some(names);
            }
            "--locked" => {
                let v = value(i + 1)?;
                let (name, q) = v
                    .split_once('=')
                    .ok_or(format!("--locked {v}: want NAME=VALUE"))?;
                let q = q.parse().map_err(|e| format!("--locked {v}: {e}"))?;
                locked.push((name.to_string(), q));
            }
            "--seconds" => {
                seconds = value(i + 1)?
                    .parse()
                    .map_err(|e| format!("--seconds: {e}"))?
            }
            a if urdf.is_none() && !a.starts_with("--") => {
                urdf = Some(a.to_string());
                i += 1;
                continue;
            }
            a => return Err(format!("unexpected argument '{a}'; {usage}")),
        }
        i += 2;
    }
    match (urdf, link, active) {
        (Some(urdf), Some(link), Some(active)) if seconds > 0.0 && seconds.is_finite() => {
            Ok(Args {
                urdf,
                link,
                active,
                locked,
                seconds,
            })
        }
        _ => Err(usage.to_string()),
    }
}

/// The JSON line of an outcome, with `more` (", key: value" pairs) before its end.
#[allow(dead_code)]
fn json(o: &Outcome, more: &str) -> String {
    format!(
        "{{\"status\": \"{}\", \"final_ec\": {:e}, \"max_ec_last_quarter\": {:e}, \"radius\": {:e}{more}}}",
        o.status, o.final_ec, o.max_ec_last_quarter, o.radius
    )
}

#[allow(dead_code)]
fn main() {
    let a = match parse() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    let active: Vec<&str> = a.active.iter().map(String::as_str).collect();
    let line = match active.as_slice() {
        [j1, j2] => run(&a.urdf, &a.link, [j1, j2], &a.locked, a.seconds).map(|o| json(&o, "")),
        _ => run_redundant(&a.urdf, &a.link, &active, &a.locked, a.seconds).map(|(o, m)| {
            let more = format!(
                ", \"joints\": {}, \"min_limit_margin\": {:e}, \"max_posture_error\": {:e}, \"min_sigma_j\": {:e}, \"peak_torque\": {:e}",
                m.joints, m.min_limit_margin, m.max_posture_error, m.min_sigma, m.peak_torque
            );
            json(&o, &more)
        }),
    };
    let line = line
        .unwrap_or_else(|e| format!("{{\"status\": \"failed\", \"error\": {:?}}}", e.to_string()));
    println!("{line}");
}
