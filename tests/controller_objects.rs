//! The controller objects of `iivs::control` as a user sees them: measurements in, commands
//! out, nothing else.
//! - The discrete update converges to the continuous-time law as the period shrinks (one
//!   implementation of the laws, two forms).
//! - Commands are identical for two true cameras that produce the same measurements: a
//!   controller that read the truth (the true K_p, say) would tell them apart.
//! - src/control does not import src/sim.

use std::path::Path;

use iivs::control::*;
use iivs::sim::{simulate, RunControl, Scenario, DEFAULT_SCENARIO};
use iivs::task::{NominalLaw, PlanarTask, PlanarTaskSpec};
use iivs::vision::Camera;
use nalgebra::Vector2;

fn two_link() -> (iivs::Model, PlanarTaskSpec) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/two_link_planar.urdf");
    (
        iivs::Model::from_urdf_file(path).unwrap(),
        PlanarTaskSpec::new("ee", ["joint1", "joint2"]),
    )
}

/// A prescribed motion (not a closed loop: the same signals for every period) and its image
/// through a camera the controller never sees.
struct Signals {
    task: PlanarTask,
    ws: iivs::task::TaskWorkspace,
    camera: Camera,
}

impl Signals {
    fn new() -> Self {
        let (model, spec) = two_link();
        let task = PlanarTask::new(&model, &spec).unwrap();
        Self {
            ws: task.workspace(),
            task,
            camera: Camera::from_rotation_and_discrepancy(0.5, 0.5).unwrap(),
        }
    }

    fn at(&mut self, t: f64) -> Measurement {
        let q = Vector2::new(0.19 + 0.05 * (2.0 * t).sin(), 1.67 + 0.03 * (3.0 * t).cos());
        let qd = Vector2::new(0.1 * (2.0 * t).cos(), -0.09 * (3.0 * t).sin());
        let y = self.task.position(&mut self.ws, &q).unwrap();
        Measurement::joints(t, q, qd).with_frame(self.camera.project(&y), t)
    }
}

fn controller(period: Option<f64>) -> CascadeController {
    let (model, spec) = two_link();
    let desired = DesiredTrajectory::new(PaperReference::paper_section_v()).boxed();
    let options = CascadeOptions {
        period,
        ..CascadeOptions::paper_section_v()
    };
    CascadeController::new(&model, &spec, desired, options).unwrap()
}

/// The continuous form along the prescribed signals to `t_end` (RK4, 1e-4 s steps): the state
/// and the output there.
fn continuous(t_end: f64) -> (VisualState, Diagnostics) {
    let mut sig = Signals::new();
    let mut c = controller(None);
    c.reset(&sig.at(0.0)).unwrap();
    let mut x: [f64; 16] = c.state().try_into().unwrap();
    let h = 1e-4;
    let n = (t_end / h).round() as usize;
    let mut f = |c: &mut CascadeController, t: f64, x: &[f64; 16]| {
        let m = sig.at(t);
        let mut dx = [0.0; 16];
        c.derivatives(x, &m, &mut dx).unwrap();
        dx
    };
    let axpy = |x: &[f64; 16], k: &[f64; 16], a: f64| {
        let mut y = *x;
        y.iter_mut().zip(k).for_each(|(y, k)| *y += a * k);
        y
    };
    for i in 0..n {
        let t = i as f64 * h;
        let k1 = f(&mut c, t, &x);
        let k2 = f(&mut c, t + h / 2.0, &axpy(&x, &k1, h / 2.0));
        let k3 = f(&mut c, t + h / 2.0, &axpy(&x, &k2, h / 2.0));
        let k4 = f(&mut c, t + h, &axpy(&x, &k3, h));
        for j in 0..16 {
            x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
        }
    }
    c.output(&x, &Signals::new().at(t_end)).unwrap();
    (VisualState::from_slice(&x), *c.diagnostics())
}

/// The discrete form at `period`, a frame at every tick, to `t_end`.
fn discrete(period: f64, t_end: f64) -> (VisualState, Diagnostics) {
    let mut sig = Signals::new();
    let mut c = controller(Some(period));
    c.reset(&sig.at(0.0)).unwrap();
    let n = (t_end / period).round() as usize;
    for k in 0..=n {
        c.update(&sig.at(k as f64 * period)).unwrap();
    }
    (VisualState::from_slice(c.state()), *c.diagnostics())
}

fn distance(a: &VisualState, b: &VisualState) -> f64 {
    let (a, b) = (a.to_array(), b.to_array());
    a.iter()
        .zip(&b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

#[test]
fn the_discrete_update_converges_to_the_continuous_law() {
    let t_end = 1.0;
    let (xc, dc) = continuous(t_end);
    let mut errors = Vec::new();
    for period in [0.02, 0.01, 0.005, 0.0025] {
        let (xd, dd) = discrete(period, t_end);
        let state = distance(&xd, &xc);
        let v_r = (dd.v - dc.v).norm();
        let force = (dd.force - dc.force).norm();
        errors.push((period, state, v_r, force));
    }
    // First order (the input is held over each period): halving T halves the error, in the
    // state, in v_r of (46) and in the force of (69).
    for w in errors.windows(2) {
        let (a, b) = (w[0], w[1]);
        for (name, ea, eb) in [("state", a.1, b.1), ("v_r", a.2, b.2), ("force", a.3, b.3)] {
            let ratio = ea / eb;
            assert!(
                (1.6..2.6).contains(&ratio),
                "{name}: error {ea:.3e} at T = {} vs {eb:.3e} at T = {}: ratio {ratio}",
                a.0,
                b.0
            );
        }
    }
    let last = errors.last().unwrap();
    assert!(last.2 < 1e-3 * dc.v.norm(), "{errors:?}");
    assert!(last.3 < 1e-2 * dc.force.norm(), "{errors:?}");
}

#[test]
fn reset_and_update_refuse_what_a_loop_must_not_do() {
    let mut sig = Signals::new();
    let mut c = controller(Some(1e-3));
    let no_frame = Measurement::joints(0.0, Vector2::new(0.19, 1.67), Vector2::zeros());
    assert!(matches!(
        c.update(&no_frame),
        Err(ControllerError::NotReset)
    ));
    assert!(matches!(c.reset(&no_frame), Err(ControllerError::NoFrame)));
    c.reset(&sig.at(0.5)).unwrap();
    assert!(matches!(
        c.update(&sig.at(0.4)),
        Err(ControllerError::TimeReversed { .. })
    ));
    let mut nan = sig.at(0.6);
    nan.qd.x = f64::NAN;
    assert!(matches!(c.update(&nan), Err(ControllerError::NonFinite(_))));
    // A sensor-fed image velocity without the sensor's reading is an error, not a zero.
    let (model, spec) = two_link();
    let desired = DesiredTrajectory::new(PaperReference::paper_section_v()).boxed();
    let options = CascadeOptions {
        image_velocity: ImageVelocity::Sensor,
        ..CascadeOptions::paper_section_v()
    };
    let mut s = CascadeController::new(&model, &spec, desired, options).unwrap();
    s.reset(&sig.at(0.0)).unwrap();
    let x = s.state().to_vec();
    assert!(matches!(
        s.output(&x, &sig.at(0.0)),
        Err(ControllerError::NoImageVelocity)
    ));
    // The implicit law is discrete: it needs the period.
    let desired = DesiredTrajectory::new(PaperReference::paper_section_v()).boxed();
    let options = CascadeOptions {
        law: RobustLaw::new(Vector2::new(2.0, 2.0), 1e-2, Smoothing::Implicit).unwrap(),
        ..CascadeOptions::paper_section_v()
    };
    assert!(CascadeController::new(&model, &spec, desired, options).is_err());
}

/// An update after a long gap (a loop paused for days, a clock in nanoseconds read as
/// seconds) or with a controller's own rates far above 1 / period would need an unbounded
/// number of RK4 sub-steps of the controller's states: it returns an error at once instead of
/// computing for hours (or forever, once the count saturates). The controller is left as it
/// was and takes the next reading.
#[test]
fn an_update_whose_substeps_have_no_bound_is_refused_at_once() {
    let mut sig = Signals::new();
    let mut c = controller(Some(1e-3));
    c.reset(&sig.at(0.0)).unwrap();
    c.update(&sig.at(1e-3)).unwrap();
    let before = c.state().to_vec();
    for t in [1e9, 1e300] {
        let started = std::time::Instant::now();
        let r = c.update(&sig.at(t));
        assert!(
            started.elapsed().as_secs_f64() < 2.0,
            "t = {t}: {:?}",
            started.elapsed()
        );
        match r {
            Err(e @ ControllerError::TooManySubsteps { .. }) => {
                let text = e.to_string();
                assert!(text.contains("reset"), "{text}");
            }
            other => panic!("t = {t}: {other:?}"),
        }
        assert_eq!(c.state(), &before[..]);
    }
    // The next reading in time order is taken as if the refused one never came.
    c.update(&sig.at(2e-3)).unwrap();
    assert_ne!(c.state(), &before[..]);
    // A rate of the controller's own (lambda_f) far above 1 / period: the same, at 1 ms.
    let (model, spec) = two_link();
    let desired = DesiredTrajectory::new(PaperReference::paper_section_v()).boxed();
    let mut options = CascadeOptions {
        period: Some(1e-3),
        ..CascadeOptions::paper_section_v()
    };
    options.servo.lambda_f = 1e15;
    let mut fast = CascadeController::new(&model, &spec, desired, options).unwrap();
    fast.reset(&sig.at(0.0)).unwrap();
    let started = std::time::Instant::now();
    let r = fast.update(&sig.at(1e-3));
    assert!(started.elapsed().as_secs_f64() < 2.0);
    assert!(
        matches!(r, Err(ControllerError::TooManySubsteps { .. })),
        "{r:?}"
    );
}

/// The discrete update is what a real loop sends to its drives: a command that came out NaN
/// or infinite (an estimate beyond f64's range overflows the law) is an error, never an
/// `Ok` with a NaN torque or velocity. For each controller kind.
#[test]
fn an_update_never_returns_a_non_finite_command() {
    let mut sig = Signals::new();
    let (model, spec) = two_link();
    let huge = nalgebra::Vector4::new(1e300, 0.0, 0.0, 1e300);
    let desired = || DesiredTrajectory::new(PaperReference::paper_section_v()).boxed();
    let mut options = CascadeOptions {
        period: Some(1e-3),
        ..CascadeOptions::paper_section_v()
    };
    options.servo.theta_hat0 = huge;
    let mut cascade = CascadeController::new(&model, &spec, desired(), options).unwrap();
    let kin_options = KinematicOptions::paper_section_vi(huge);
    let mut kinematic = KinematicController::new(&model, &spec, desired(), kin_options).unwrap();
    let controllers: [&mut dyn Controller; 2] = [&mut cascade, &mut kinematic];
    for c in controllers {
        c.reset(&sig.at(0.0)).unwrap();
        match c.update(&sig.at(1e-3)) {
            Ok(cmd) => assert!(
                cmd.value().iter().all(|v| v.is_finite()),
                "Ok with {:?}",
                cmd
            ),
            Err(e) => assert!(matches!(e, ControllerError::NonFiniteLaw(_)), "{e}"),
        }
    }
}

/// The two-link arm's URDF with the whole robot turned by `alpha` about the world z axis (the
/// plane's normal; no gravity in the plane): the same joint dynamics, every task-plane point
/// rotated by R(alpha).
fn turned_urdf(alpha: f64) -> std::path::PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("robots/two_link_planar.urdf")).unwrap();
    let (s, c) = alpha.sin_cos();
    let (x, y) = (c * -0.2 - s * -0.2, s * -0.2 + c * -0.2);
    let turned = text.replace(
        "<origin xyz=\"-0.2 -0.2 0\" rpy=\"0 0 0\"/>",
        &format!("<origin xyz=\"{x:.17} {y:.17} 0\" rpy=\"0 0 {alpha:.17}\"/>"),
    );
    assert_ne!(turned, text);
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("controller_objects");
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("two_link_turned.urdf");
    std::fs::write(&p, turned).unwrap();
    p
}

fn run(kp: [[f64; 2]; 2], plant_urdf: Option<&Path>, mode: &str) -> Vec<Vec<f64>> {
    let text = DEFAULT_SCENARIO.replace(
        "phi = 0.5\nh = 0.5",
        &format!(
            "kp = [[{:.17}, {:.17}], [{:.17}, {:.17}]]",
            kp[0][0], kp[0][1], kp[1][0], kp[1][1]
        ),
    );
    assert_ne!(text, DEFAULT_SCENARIO);
    let mut s = Scenario::parse(&text, "test", &[]).unwrap();
    s.origin = Some(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/x.toml"));
    s.robot.plant_urdf = plant_urdf.map(|p| p.display().to_string());
    // Condition (15) is the truth's business (checked by the simulator, never by the controller).
    s.servo.allow_condition15_failure = true;
    s.sim.duration = 1.0;
    if mode == "sampled" {
        s.sim.mode = iivs::sim::scenario::Mode::Sampled;
        s.sim.control_period = 1e-3;
        s.robust.smoothing = iivs::sim::scenario::SmoothingChoice::Implicit;
    } else {
        // Tight, so that the adaptive steps' rounding-level differences stay small; the
        // torque is rho/epsilon (1e5) times s, so they still show at 1e-5 of it.
        s.sim.rtol = 1e-9;
        s.sim.atol = 1e-12;
    }
    s.validate().unwrap();
    let out = simulate(&s, &RunControl::default()).unwrap();
    assert_eq!(out.summary.status, iivs::sim::Status::Completed);
    let cols = ["tau1", "tau2", "ec1", "ec2", "theta1", "theta4"];
    let idx: Vec<usize> = cols
        .iter()
        .map(|c| out.records.index_of(c).unwrap())
        .collect();
    out.records
        .rows
        .iter()
        .map(|r| idx.iter().map(|&i| r[i]).collect())
        .collect()
}

fn max_difference(a: &[Vec<f64>], b: &[Vec<f64>]) -> (f64, f64) {
    assert_eq!(a.len(), b.len());
    let mut d: f64 = 0.0;
    let mut size: f64 = 0.0;
    for (ra, rb) in a.iter().zip(b) {
        for (x, y) in ra.iter().zip(rb) {
            d = d.max((x - y).abs());
            size = size.max(x.abs());
        }
    }
    (d, size)
}

#[test]
fn commands_are_the_same_for_two_cameras_that_see_the_same() {
    // Camera A on the two-link arm; camera B = K_A R(-alpha) on the arm turned by alpha: every
    // image, every encoder reading (and the perfect image-velocity sensor's reading) is the
    // same, K_p is not.
    let cam = Camera::from_rotation_and_discrepancy(0.5, 0.5).unwrap();
    let ka = cam.kp();
    let alpha: f64 = 0.3;
    let r_inv = nalgebra::Matrix2::new(alpha.cos(), alpha.sin(), -alpha.sin(), alpha.cos());
    let kb = ka * r_inv;
    let arr = |k: nalgebra::Matrix2<f64>| [[k[(0, 0)], k[(0, 1)]], [k[(1, 0)], k[(1, 1)]]];
    let turned = turned_urdf(alpha);
    for mode in ["sampled", "continuous"] {
        let a = run(arr(ka), None, mode);
        let b = run(arr(kb), Some(&turned), mode);
        let (d, size) = max_difference(&a, &b);
        let tol = if mode == "sampled" { 1e-9 } else { 1e-4 };
        assert!(
            d <= tol * size,
            "{mode}: commands differ by {d:.3e} (size {size:.3e})"
        );
        // The comparison can fail: camera B on the unturned arm sees differently.
        let c = run(arr(kb), None, mode);
        let (d, size) = max_difference(&a, &c);
        assert!(
            d > 1e-3 * size,
            "{mode}: a different view changed nothing ({d:.3e})"
        );
    }
}

#[test]
fn control_does_not_import_the_simulator() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/control");
    let mut checked = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        for pattern in [
            "crate::sim",
            "super::super::sim",
            "iivs::sim",
            "crate::plots",
            "crate::cli",
        ] {
            assert!(
                !text.contains(pattern),
                "{} imports {pattern}",
                path.display()
            );
        }
        checked += 1;
    }
    assert!(checked >= 8, "{checked} files");
}

/// The cascade's sliding coordinates at a lambda other than 1 (every scenario's is 1, where a
/// law that forgot lambda in them could not be told apart: cargo-mutants' `lambda() -> 1.0`
/// survived): the sliding variable it offers, s = J qd + lambda y - v_r of (28), is the one its
/// law computed (the diagnostics' s, from the reference model of (26)), and the joint velocity
/// it maps s back to is the reading's.
#[test]
fn the_sliding_coordinates_are_the_laws_at_a_lambda_other_than_one() {
    let (model, spec) = two_link();
    let desired = DesiredTrajectory::new(PaperReference::paper_section_v()).boxed();
    let mut options = CascadeOptions::paper_section_v();
    options.servo.form = Form::Cascade { lambda: 2.5 };
    let mut c = CascadeController::new(&model, &spec, desired, options).unwrap();
    let mut signals = Signals::new();
    c.reset(&signals.at(0.0)).unwrap();
    let x = c.state().to_vec();
    let m = signals.at(0.3);
    c.output(&x, &m).unwrap();
    let s_law = c.diagnostics().s;
    let y_c = m.frame.unwrap().y_c;
    let sc = c.sliding_coordinates().unwrap();
    let s = sc.sliding_variable(&x, &m).unwrap();
    assert!(
        (s - s_law).norm() <= 1e-12 * (1.0 + s_law.norm()),
        "offered s {s:?}, the law's {s_law:?}"
    );
    let qd = sc.joint_velocity_for(&x, m.t, &m.q, &y_c, &s).unwrap();
    assert!((qd - m.qd).norm() <= 1e-12, "{qd:?} against {:?}", m.qd);
}

/// The continuous form's anti-windup: where the command at (x, m) is clipped at a torque limit,
/// theta-hat and y_m stand still (their rates are exactly zero) and the rest of the state moves
/// as without a limit; where the limit is not reached, every rate is the unlimited law's. Both
/// with and without the output evaluated first at the same point (the controller keeps whether
/// its last output was clipped; cargo-mutants' "clipped: always" and "clipped: never" for that
/// memo survived every law test).
#[test]
fn the_continuous_anti_windup_holds_the_estimates_exactly_where_the_command_is_clipped() {
    let limited = |limit: f64| {
        let (model, spec) = two_link();
        let desired = DesiredTrajectory::new(PaperReference::paper_section_v()).boxed();
        let options = CascadeOptions {
            torque_limit: Vector2::repeat(limit),
            ..CascadeOptions::paper_section_v()
        };
        CascadeController::new(&model, &spec, desired, options).unwrap()
    };
    let mut signals = Signals::new();
    let (m0, m) = (signals.at(0.0), signals.at(0.3));
    let rates = |c: &mut CascadeController, output_first: bool| {
        c.reset(&m0).unwrap();
        let x = c.state().to_vec();
        if output_first {
            c.output(&x, &m).unwrap();
        }
        let mut dx = vec![0.0; x.len()];
        c.derivatives(&x, &m, &mut dx).unwrap();
        dx
    };
    let mut free = controller(None);
    let free_rates = rates(&mut free, true);
    let held = VisualState::THETA..VisualState::FILTER;
    assert!(
        free_rates[held.clone()].iter().any(|r| r.abs() > 1e-6),
        "{free_rates:?}"
    );
    let tau = free.diagnostics().command.amax();
    for output_first in [false, true] {
        let above = rates(&mut limited(2.0 * tau), output_first);
        assert_eq!(
            above, free_rates,
            "limit above the command, output first: {output_first}"
        );
        let clipped = rates(&mut limited(0.5 * tau), output_first);
        assert!(
            clipped[held.clone()].iter().all(|r| *r == 0.0),
            "{clipped:?}"
        );
        assert_eq!(clipped[..held.start], free_rates[..held.start]);
        assert_eq!(clipped[held.end..], free_rates[held.end..]);
    }
    // The kept flag belongs to its point alone: after a clipped output at (x, m0), the rates at
    // another reading whose command is not clipped are the unlimited law's: at m (another
    // frame) and at readings with m0's frame and other joint velocities (the same image point).
    let mut f = controller(None);
    f.reset(&m0).unwrap();
    let x = f.state().to_vec();
    let command_at = |f: &mut CascadeController, x: &[f64], m: &Measurement| {
        f.output(x, m).unwrap();
        f.diagnostics().command.amax()
    };
    // (state, reading) pairs: another frame; m0's frame with other joint velocities; m0 itself
    // at states with other theta-hat (y_m would not do: it cancels from s).
    let y_c0 = m0.frame.unwrap().y_c;
    let mut others = vec![(x.clone(), m)];
    for k in 0..24 {
        let qd = m0.qd * (1.0 - k as f64 / 8.0);
        let o = Measurement::joints(0.0, m0.q, qd).with_frame(y_c0, 0.0);
        let mut x2 = x.clone();
        x2[VisualState::THETA + k % 4] *= 1.0 + 0.1 * (k / 4 + 1) as f64;
        others.extend([(x.clone(), o), (x2, m0)]);
    }
    let peak = command_at(&mut f, &x, &m0);
    let mut checked = [false; 3];
    for (x2, o) in &others {
        let below = command_at(&mut f, x2, o);
        if below >= 0.99 * peak {
            continue;
        }
        let mut expected = vec![0.0; x.len()];
        f.derivatives(x2, o, &mut expected).unwrap();
        // A limit between the two commands: m0's clipped, o's not.
        let mut c = limited(0.5 * (below + peak));
        c.reset(&m0).unwrap();
        c.output(&x, &m0).unwrap();
        assert!(c.diagnostics().saturated);
        let mut dx = vec![0.0; x.len()];
        c.derivatives(x2, o, &mut dx).unwrap();
        assert_eq!(
            dx, expected,
            "rates at {o:?} after a clipped output at {m0:?}"
        );
        let kind = if o == &m0 {
            2
        } else {
            (o.frame == m0.frame) as usize
        };
        checked[kind] = true;
    }
    assert_eq!(
        checked,
        [true, true, true],
        "no unclipped reading of each kind to compare with"
    );
}

/// A torque limit must be positive: zero (which would clip every command to nothing), negative
/// and NaN are refused naming the option; a positive or infinite one is taken.
#[test]
fn a_torque_limit_that_is_not_positive_is_refused() {
    let build = |limit: f64| {
        let (model, spec) = two_link();
        let desired = DesiredTrajectory::new(PaperReference::paper_section_v()).boxed();
        let options = CascadeOptions {
            torque_limit: Vector2::new(50.0, limit),
            ..CascadeOptions::paper_section_v()
        };
        CascadeController::new(&model, &spec, desired, options)
    };
    for bad in [0.0, -0.0, -1.0, f64::NAN] {
        let e = build(bad).expect_err("refused").to_string();
        assert!(e.contains("torque_limit"), "{bad}: {e}");
    }
    for good in [1e-6, 50.0, f64::INFINITY] {
        assert!(build(good).is_ok(), "{good}");
    }
}

/// The discrete form's options reach its update: `set_update_substeps(n)` integrates the
/// controller's own states over a tick in at least n RK4 steps (the state after a 50 ms tick
/// moves from the default count's towards the converged one, 2000 steps against 4000 agreeing
/// to 1e-10), `start_desired_at_measurement` starts y^*_c at the first frame (e_c(0) = 0, and
/// the state's y^*_c is that frame's point), and `period` reports what was set.
#[test]
fn the_discrete_forms_options_reach_its_update() {
    let period = 0.05;
    let mut signals = Signals::new();
    let (m0, m1) = (signals.at(0.0), signals.at(period));
    let after_one_tick = |n: Option<usize>| {
        let mut c = controller(Some(period));
        if let Some(n) = n {
            c.set_update_substeps(n);
        }
        c.reset(&m0).unwrap();
        c.update(&m0).unwrap();
        c.update(&m1).unwrap();
        VisualState::from_slice(c.state())
    };
    let (default, fine, finer) = (
        after_one_tick(None),
        after_one_tick(Some(2000)),
        after_one_tick(Some(4000)),
    );
    assert!(
        distance(&fine, &finer) < 1e-10,
        "{}",
        distance(&fine, &finer)
    );
    assert!(
        distance(&default, &fine) > 1e3 * distance(&fine, &finer),
        "{}",
        distance(&default, &fine)
    );

    let mut c = controller(Some(1e-3));
    assert_eq!(c.period(), Some(1e-3));
    assert_eq!(controller(None).period(), None);
    c.start_desired_at_measurement(true);
    c.reset(&m0).unwrap();
    let y_c0 = m0.frame.unwrap().y_c;
    assert_eq!(VisualState::from_slice(c.state()).ystar_c, y_c0);
    c.update(&m0).unwrap();
    assert_eq!(c.diagnostics().e_c, Vector2::zeros());
    // Without it, y^*_c(0) is the curve's r(0), away from the first frame.
    let mut plain = controller(Some(1e-3));
    plain.reset(&m0).unwrap();
    assert!((VisualState::from_slice(plain.state()).ystar_c - y_c0).norm() > 1e-3);
}

/// The continuous law's diagnostics are its signals at (x, m): e_c = y_c - y^*_c with y^*_c the
/// state's, and with the frames estimate of the image velocity, dy_c/dt = cutoff (y_c - the
/// filter's state) of its rustdoc (a state whose filter lags the frame).
#[test]
fn the_continuous_laws_image_error_and_frames_velocity_are_their_formulas() {
    let cutoff = 15.0;
    let (model, spec) = two_link();
    let desired = DesiredTrajectory::new(PaperReference::paper_section_v()).boxed();
    let options = CascadeOptions {
        image_velocity: ImageVelocity::Frames { cutoff },
        ..CascadeOptions::paper_section_v()
    };
    let mut c = CascadeController::new(&model, &spec, desired, options).unwrap();
    let mut signals = Signals::new();
    c.reset(&signals.at(0.0)).unwrap();
    let mut x = c.state().to_vec();
    x[VisualState::FILTER] -= 0.01;
    x[VisualState::FILTER + 1] += 0.02;
    let m = signals.at(0.2);
    c.output(&x, &m).unwrap();
    let (d, v, y_c) = (
        *c.diagnostics(),
        VisualState::from_slice(&x),
        m.frame.unwrap().y_c,
    );
    assert_eq!(d.y_c, y_c);
    assert!((d.e_c - (y_c - v.ystar_c)).norm() <= 1e-15, "{:?}", d.e_c);
    let expected = (y_c - v.y_c_filter) * cutoff;
    assert!(
        (d.y_c_dot - expected).norm() <= 1e-12 * expected.norm(),
        "{:?}",
        d.y_c_dot
    );
}

/// The stale-frame watchdog's hold, against its rustdoc's formula computed here from the
/// nominal model: once no frame came for longer than `max_frame_age`, the command is
/// tau = G-hat(q) + diag(M-hat(q)) (w^2 (q_h - q) - 2 w qdot) with q_h the joint angles at the
/// engagement, clipped at the torque limit; the controller reports the hold in its diagnostics.
#[test]
fn the_watchdogs_hold_is_nominal_gravity_and_a_critically_damped_joint_stiffness() {
    let period = 1e-3;
    let (model, spec) = two_link();
    let task = PlanarTask::new(&model, &spec).unwrap();
    let mut ws = task.workspace();
    let mut c = controller(Some(period));
    let w = 20.0;
    let mut o = c.frame_options();
    (o.max_frame_age, o.hold_bandwidth) = (0.004, w);
    c.set_frame_options(o).unwrap();
    let mut signals = Signals::new();
    c.reset(&signals.at(0.0)).unwrap();
    c.update(&signals.at(0.0)).unwrap();
    let mut q_h = None;
    let mut held = 0;
    for k in 1..=30 {
        let m = signals.at(k as f64 * period);
        let m = Measurement::joints(m.t, m.q, m.qd);
        let tau = c.update(&m).unwrap().value();
        if !c.diagnostics().watchdog {
            assert!(
                q_h.is_none(),
                "the hold let go at t = {} without a frame",
                m.t
            );
            continue;
        }
        let q_h = *q_h.get_or_insert(m.q);
        let st = task.evaluate(&mut ws, &m.q, &m.qd).unwrap();
        let a = (q_h - m.q) * (w * w) - m.qd * (2.0 * w);
        let expected = st.g + Vector2::new(st.m[(0, 0)] * a.x, st.m[(1, 1)] * a.y);
        assert!(
            (tau - expected).norm() <= 1e-9 * (1.0 + expected.norm()),
            "{tau:?} {expected:?}"
        );
        let d = c.diagnostics();
        assert_eq!((d.command, d.e_c), (tau, d.y_c - d.ystar_c));
        held += 1;
    }
    assert!(held >= 20, "held at {held} ticks of 30");
}

/// The sliding coordinates' rate ds/dt (what a simulator integrates in their place) is the
/// derivative of the offered s along a motion, at lambda = 2.5 (at 1 a law that dropped or
/// misplaced lambda in it could not be told apart): the central difference of
/// s(x(t), m(t)) over t +- 1e-5, with the controller's state moved along its own derivatives
/// and the prescribed joint motion and its true image, against `sliding_rate` at t.
#[test]
fn the_sliding_rate_is_the_derivative_of_the_sliding_variable() {
    let (model, spec) = two_link();
    let desired = DesiredTrajectory::new(PaperReference::paper_section_v()).boxed();
    let mut options = CascadeOptions::paper_section_v();
    options.servo.form = Form::Cascade { lambda: 2.5 };
    let mut c = CascadeController::new(&model, &spec, desired, options).unwrap();
    let mut signals = Signals::new();
    c.reset(&signals.at(0.0)).unwrap();
    let x = c.state().to_vec();
    let t = 0.3;
    let m = signals.at(t);
    let mut dx = vec![0.0; x.len()];
    c.derivatives(&x, &m, &mut dx).unwrap();
    let s_at = |c: &mut CascadeController, signals: &mut Signals, dt: f64| {
        let xs: Vec<f64> = x.iter().zip(&dx).map(|(x, d)| x + dt * d).collect();
        let m = signals.at(t + dt);
        c.sliding_coordinates()
            .unwrap()
            .sliding_variable(&xs, &m)
            .unwrap()
    };
    let h = 1e-5;
    let fd = (s_at(&mut c, &mut signals, h) - s_at(&mut c, &mut signals, -h)) / (2.0 * h);
    // The prescribed motion's acceleration and its true image velocity (Signals::at).
    let qdd = Vector2::new(-0.2 * (2.0 * t).sin(), -0.27 * (3.0 * t).cos());
    let st = signals.task.evaluate(&mut signals.ws, &m.q, &m.qd).unwrap();
    let y_c_dot = signals.camera.project_velocity(&(st.j * m.qd));
    let rate = c
        .sliding_coordinates()
        .unwrap()
        .sliding_rate(&x, &m, &qdd, &y_c_dot)
        .unwrap();
    assert!(
        (rate - fd).norm() <= 1e-6 * (1.0 + fd.norm()),
        "ds/dt {rate:?}, difference {fd:?}"
    );
}

/// The cascade's declared state and signals are what it computes with: its state names are
/// VisualState's, `set_state` replaces the state (and refuses another length), its signals
/// are listed once with their values by name equal to the diagnostics', `own_signals` counts
/// none for the sliding-mode law, and a slice of another length is refused.
#[test]
fn the_cascades_declared_state_and_signals_are_the_ones_it_computes_with() {
    let mut c = controller(None);
    let mut signals = Signals::new();
    c.reset(&signals.at(0.0)).unwrap();
    let names = c.state_names();
    assert_eq!(names, VisualState::NAMES.map(String::from).to_vec());
    let mut x = c.state().to_vec();
    x[VisualState::THETA] += 0.25;
    c.set_state(&x).unwrap();
    assert_eq!(c.state(), &x[..]);
    assert!(c.set_state(&x[..10]).is_err());
    let m = signals.at(0.1);
    c.output(&x, &m).unwrap();
    let d = *c.diagnostics();
    let list = c.signals();
    assert!(list.len() >= 20, "{} signals", list.len());
    let mut values = vec![f64::NAN; list.len()];
    c.signal_values(&mut values).unwrap();
    let value = |name: &str| values[list.iter().position(|s| s.name == name).unwrap()];
    assert_eq!(value("e_c_x"), d.e_c.x);
    assert_eq!(value("e_c_y"), d.e_c.y);
    assert_eq!(value("s_x"), d.s.x);
    assert_eq!(value("rho"), d.rho);
    assert_eq!(value("ystar_c_y"), d.ystar_c.y);
    assert!(values.iter().all(|v| v.is_finite()), "{values:?}");
    assert_eq!(c.own_signals(), 0);
    assert!(c.signal_values(&mut vec![0.0; list.len() + 1]).is_err());
}

/// The discrete form's frames estimate of the image velocity is the low-passed difference of
/// consecutive frames over their stamps, est += (raw - est)(1 - exp(-cutoff dt)), computed here
/// from the frames the controller was given (the continuous form's filter state is another
/// estimate; a law that used it at a tick would be caught).
#[test]
fn the_discrete_frames_estimate_is_the_filtered_frame_difference() {
    let (cutoff, period) = (12.0, 0.01);
    let (model, spec) = two_link();
    let desired = DesiredTrajectory::new(PaperReference::paper_section_v()).boxed();
    let options = CascadeOptions {
        image_velocity: ImageVelocity::Frames { cutoff },
        period: Some(period),
        ..CascadeOptions::paper_section_v()
    };
    let mut c = CascadeController::new(&model, &spec, desired, options).unwrap();
    let mut signals = Signals::new();
    let m0 = signals.at(0.0);
    c.reset(&m0).unwrap();
    let (mut last, mut est) = (m0.frame.unwrap(), Vector2::zeros());
    c.update(&m0).unwrap();
    for k in 1..=40 {
        let m = signals.at(k as f64 * period);
        c.update(&m).unwrap();
        let f = m.frame.unwrap();
        let dt = f.stamp - last.stamp;
        est += ((f.y_c - last.y_c) / dt - est) * (1.0 - (-cutoff * dt).exp());
        last = f;
        let got = c.diagnostics().y_c_dot;
        assert!(
            (got - est).norm() <= 1e-12 * (1.0 + est.norm()),
            "tick {k}: {got:?} against {est:?}"
        );
    }
    assert!(
        est.norm() > 1e-3,
        "the image moved too little to tell: {est:?}"
    );
}

/// After a watchdog hold ends (frames again), the law is the one of a controller that never
/// held: at every tick of the 50 after the resumption its command equals that of such a
/// controller given the same state at the resumption, frames and readings. Two laws: the
/// implicit one (its metric the nominal H-hat / T) and the boundary layer with the nominal
/// model's F-hat = H-hat ydd_r + D-hat yd_r + W-hat, whose command moves with H-hat and D-hat
/// at every reading: a hold that left the workspace's dynamics flag off would freeze them at
/// the hold's last reading (cargo-mutants at cascade.rs:411 and :420, which the implicit law
/// alone let through: outside its ball the command does not read H-hat).
#[test]
fn after_a_hold_the_law_is_the_one_of_a_controller_that_never_held() {
    let period = 1e-3;
    let options = |c: &mut CascadeController| {
        let mut o = c.frame_options();
        o.max_frame_age = 0.004;
        c.set_frame_options(o).unwrap();
    };
    let make = |smoothing: Smoothing, nominal: NominalLaw| {
        let (model, spec) = two_link();
        let desired = DesiredTrajectory::new(PaperReference::paper_section_v()).boxed();
        let options = CascadeOptions {
            law: RobustLaw::new(Vector2::new(2.0, 2.0), 1e-2, smoothing).unwrap(),
            nominal,
            period: Some(period),
            ..CascadeOptions::paper_section_v()
        };
        CascadeController::new(&model, &spec, desired, options).unwrap()
    };
    // Holds of an even and an odd number of ticks (a flag inverted at each hold tick would
    // come back after an even number).
    for (smoothing, nominal, hold_ticks) in [
        (Smoothing::Implicit, NominalLaw::Zero, 10),
        (Smoothing::BoundaryLayer, NominalLaw::Model, 10),
        (Smoothing::BoundaryLayer, NominalLaw::Model, 11),
    ] {
        let (mut a, mut b) = (make(smoothing, nominal), make(smoothing, nominal));
        options(&mut a);
        options(&mut b);
        let mut signals = Signals::new();
        let m0 = signals.at(0.0);
        for c in [&mut a, &mut b] {
            c.reset(&m0).unwrap();
            c.update(&m0).unwrap();
        }
        let mut k = 0;
        // a: no frames until it holds for `hold_ticks` ticks; b: every frame.
        let mut held = 0;
        while held < hold_ticks {
            k += 1;
            let m = signals.at(k as f64 * period);
            a.update(&Measurement::joints(m.t, m.q, m.qd)).unwrap();
            b.update(&m).unwrap();
            held += a.diagnostics().watchdog as usize;
            assert!(k < 100, "the watchdog never held");
        }
        // The resumption: both take the same frame; b then gets a's state.
        let m_r = signals.at((k + 1) as f64 * period);
        a.update(&m_r).unwrap();
        assert!(
            !a.diagnostics().watchdog,
            "the hold did not end with a frame"
        );
        b.update(&m_r).unwrap();
        let x = a.state().to_vec();
        b.set_state(&x).unwrap();
        for j in 2..=50 {
            let m = signals.at((k + j) as f64 * period);
            let (ta, tb) = (a.update(&m).unwrap().value(), b.update(&m).unwrap().value());
            assert!(
                (ta - tb).norm() <= 1e-9 * (1.0 + tb.norm()),
                "{smoothing:?}, {nominal:?}, {hold_ticks} held, tick {j} after the resumption: \
                 {ta:?} against {tb:?}"
            );
        }
    }
}
