//! The cascade on redundant arms (issue 37, step 2): the UR5, Panda and Zebra Zero three-joint
//! planar tasks, the plant's links 20 % heavier than the controller's URDF, the I&I servo
//! unchanged, the sliding-mode law on Khatib's task dynamics and a null-space posture law.
//! Tracks (last-quarter |e_c| below a tenth of the curve's smaller radius), every joint inside
//! its limits throughout, the posture error bounded; the Lyapunov condition of
//! control::null_space (|dLambda/dt| < 2 min K_D) measured along the run.

mod common;

use common::*;
use iivs::control::{
    camera_estimate, DesiredTrajectory, Ellipse, Form, Frame, FrameOptions, IiOptions, PostureLaw,
    RedundantBounds, RedundantCascade, RedundantOptions, RedundantRho, RhoTerms, RobustLaw,
    Smoothing, VisualState,
};
use iivs::ode::{Integrator, Rodas4, StepUnderflow, Tolerances};
use iivs::task::{
    derive_redundant_bounds, BoundsSampling, DerivedBoundsOptions, NominalLaw, RedundantTask,
    RedundantTaskSpec, RedundantWorkspace,
};
use iivs::vision::Camera;
use iivs::Model;
use nalgebra::{DVector, Matrix2, Vector2, Vector4};

const K: usize = 3;
const N: usize = 2 * K + VisualState::DIM;
/// The state length of the two-joint runs.
const N2: usize = 4 + VisualState::DIM;
/// The closed loop is integrated by RODAS4 (the boundary layer makes it stiff), sampled at
/// this period.
const STEP: f64 = 1e-2;
const DURATION: f64 = 30.0;
const RADII: [f64; 2] = [0.05, 0.03];
const K_D: f64 = 5.0;

/// The UR5's shoulder-lift, elbow and wrist-1 joints from (-1, 1.5, -0.5).
const UR5: Case = Case {
    robot: "ur5",
    end: "tool0",
    active: ["shoulder_lift_joint", "elbow_joint", "wrist_1_joint"],
    q0: [-1.0, 1.5, -0.5],
};

struct Case {
    robot: &'static str,
    end: &'static str,
    active: [&'static str; K],
    q0: [f64; K],
}

/// What a run measured.
#[derive(Debug)]
struct Run {
    last_quarter_e_c: f64,
    worst_limit_margin: f64,
    max_posture_error: f64,
    last_quarter_posture_error: f64,
    min_sigma: f64,
    max_lambda_rate: f64,
    peak_torque: f64,
}

/// The nominal and plant tasks of `case` with its first `k` joints active (the third locked
/// at its start angle when k = 2: the same start pose and curve).
fn tasks(case: &Case, k: usize) -> (RedundantTask, RedundantTask) {
    let model = Model::from_urdf_file(robot_path(case.robot)).unwrap();
    let plant_model = model.clone().with_scaled_links(|_| 1.2).unwrap();
    let mut spec = RedundantTaskSpec::new(case.end, &case.active[..k]);
    if k == 2 {
        spec = spec.lock(case.active[2], case.q0[2]);
    }
    let spec = spec.with_valid_locks(&model);
    let nominal = RedundantTask::new(&model, &spec).unwrap();
    let plant = RedundantTask::new(&plant_model, &spec).unwrap();
    (nominal, plant)
}

/// The controller for `case`: the ellipse starts at the image of the start posture (its
/// centre one radius to the left), theta-hat(0) 20 % off the camera's theta^*.
fn controller(case: &Case, nominal: RedundantTask, camera: &Camera) -> RedundantCascade {
    let law = RobustLaw::new(Vector2::repeat(K_D), 1e-2, Smoothing::BoundaryLayer).unwrap();
    controller_with(case, nominal, camera, law, None)
}

/// [`controller`] with the sliding-mode law `law` and the sampled form's period.
fn controller_with(
    case: &Case,
    nominal: RedundantTask,
    camera: &Camera,
    law: RobustLaw,
    period: Option<f64>,
) -> RedundantCascade {
    let k = nominal.k();
    let q0 = DVector::from_row_slice(&case.q0[..k]);
    let y0 = nominal.position(&mut nominal.workspace(), &q0).unwrap();
    let centre = camera.project(&y0) - Vector2::new(RADII[0], 0.0);
    let ellipse = Ellipse::new(centre, Vector2::from(RADII), 0.5, 0.0).unwrap();
    let desired = DesiredTrajectory::with_rate(ellipse, 1.0).unwrap().boxed();
    let theta0: Vector4<f64> = camera.theta_star() * 0.8;
    let servo = IiOptions {
        gamma: Matrix2::new(8e-3, 0.0, 0.0, 1e-2),
        form: Form::Cascade { lambda: 1.0 },
        theta_hat0: theta0,
        ..IiOptions::paper_section_v()
    };
    let options = RedundantOptions {
        servo,
        law,
        nominal: NominalLaw::Model,
        fraction: 0.25,
        k_r: 0.1,
        terms: RhoTerms::Runtime,
        period,
    };
    let limits = (0..k).map(|i| nominal.limits(i)).collect();
    let posture = PostureLaw::new(q0, 10.0, 2.0)
        .unwrap()
        .with_limits(limits, 0.2, 50.0)
        .unwrap();
    RedundantCascade::new(nominal, desired, options, posture).unwrap()
}

/// A failure of the loop (the plant, the law or the integrator), as text.
#[derive(Debug)]
struct LoopError(String);

impl From<StepUnderflow> for LoopError {
    fn from(u: StepUnderflow) -> Self {
        LoopError(format!("step underflow at t = {}, h = {}", u.t, u.h))
    }
}

/// The closed loop's right-hand side: the plant's joints and the controller's state.
fn rhs(
    ctrl: &mut RedundantCascade,
    plant: &RedundantTask,
    pws: &mut RedundantWorkspace,
    camera: &Camera,
    t: f64,
    s: &[f64],
    ds: &mut [f64],
) -> Result<(), LoopError> {
    let k = (s.len() - VisualState::DIM) / 2;
    let (q, qd) = (
        DVector::from_row_slice(&s[..k]),
        DVector::from_row_slice(&s[k..2 * k]),
    );
    let y = plant
        .position(pws, &q)
        .map_err(|e| LoopError(e.to_string()))?;
    let x = VisualState::from_slice(&s[2 * k..]);
    let y_c = camera.project(&y);
    let tau = ctrl
        .torque(t, &x, &q, &qd, &y_c)
        .map_err(|e| LoopError(e.to_string()))?
        .clone();
    let qdd = plant
        .forward_dynamics(pws, &q, &qd, &tau)
        .map_err(|e| LoopError(e.to_string()))?;
    ds[..k].copy_from_slice(qd.as_slice());
    ds[k..2 * k].copy_from_slice(qdd.as_slice());
    ds[2 * k..].copy_from_slice(&ctrl.derivatives(t, &x, &y_c).to_array());
    Ok(())
}

/// The closed loop of `case` with its first `k = (N - 16) / 2` joints.
fn run<const N: usize>(case: &Case) -> Run {
    let k = (N - VisualState::DIM) / 2;
    let (nominal, plant) = tasks(case, k);
    let camera = Camera::from_rotation_and_discrepancy(0.5, 0.5).unwrap();
    let mut ctrl = controller(case, nominal, &camera);
    let mut pws = plant.workspace();
    let q0 = DVector::from_row_slice(&case.q0[..k]);
    let y0 = plant.position(&mut pws, &q0).unwrap();
    let x0 = ctrl.initial_state(0.0, &camera.project(&y0), &y0);
    let mut state = [0.0; N];
    state[..k].copy_from_slice(&case.q0[..k]);
    state[2 * k..].copy_from_slice(&x0.to_array());
    let limits: Vec<(f64, f64)> = (0..k).map(|i| plant.limits(i)).collect();
    let mut m = Run {
        last_quarter_e_c: 0.0,
        worst_limit_margin: f64::INFINITY,
        max_posture_error: 0.0,
        last_quarter_posture_error: 0.0,
        min_sigma: f64::INFINITY,
        max_lambda_rate: 0.0,
        peak_torque: 0.0,
    };
    let steps = (DURATION / STEP).round() as usize;
    let tol = Tolerances {
        rtol: 1e-5,
        atol: 1e-8,
        max_step: 0.05,
    };
    let mut integrator = Rodas4::new(0.0, state, tol, 1e-4);
    let mut last_lambda: Option<Matrix2<f64>> = None;
    let mut nws = ctrl.task().workspace();
    for n in 0..steps {
        let t = n as f64 * STEP;
        let mut f =
            |t: f64, s: &[f64], ds: &mut [f64]| rhs(&mut ctrl, &plant, &mut pws, &camera, t, s, ds);
        integrator
            .advance_to(t + STEP, &mut state, &mut f)
            .unwrap_or_else(|e| panic!("{}: {}", case.robot, e.0));
        let q = DVector::from_row_slice(&state[..k]);
        let qd = DVector::from_row_slice(&state[k..2 * k]);
        // The controller's signals at the new state.
        let mut ds = [0.0; N];
        rhs(
            &mut ctrl,
            &plant,
            &mut pws,
            &camera,
            t + STEP,
            &state,
            &mut ds,
        )
        .unwrap();
        let d = ctrl.diagnostics();
        let (e_c, sigma, peak) = (d.e_c.norm(), d.sigma_min, d.torque.amax());
        let posture = ctrl.posture().posture_error(&q);
        for (i, &(lo, hi)) in limits.iter().enumerate() {
            m.worst_limit_margin = m.worst_limit_margin.min(q[i] - lo).min(hi - q[i]);
        }
        m.max_posture_error = m.max_posture_error.max(posture);
        m.min_sigma = m.min_sigma.min(sigma);
        m.peak_torque = m.peak_torque.max(peak);
        if t + STEP >= 0.75 * DURATION {
            m.last_quarter_e_c = m.last_quarter_e_c.max(e_c);
            m.last_quarter_posture_error = m.last_quarter_posture_error.max(posture);
        }
        // dLambda/dt of the nominal model along the run, by differences.
        let lambda = ctrl.task().evaluate(&mut nws, &q, &qd).unwrap().lambda;
        if let Some(prev) = last_lambda {
            let rate = ((lambda - prev) / STEP).symmetric_eigenvalues().amax();
            m.max_lambda_rate = m.max_lambda_rate.max(rate);
        }
        last_lambda = Some(lambda);
    }
    m
}

/// Both runs of `case` (two and three joints) track; the three-joint one also inside the limits
/// with the posture error bounded and |dLambda/dt| below 2 min K_D. Prints the comparison rows
/// of docs/robustness.md section 7.
fn check(case: Case) {
    let two = run::<N2>(&case);
    let m = run::<N>(&case);
    println!("{}: two joints {two:?}", case.robot);
    println!("{}: three joints {m:?}", case.robot);
    let tenth = 0.1 * RADII[0].min(RADII[1]);
    for (k, r) in [(2, &two), (3, &m)] {
        assert!(
            r.last_quarter_e_c < tenth,
            "{} with {k} joints: last-quarter |e_c| {:.3e} not below {tenth:.1e}",
            case.robot,
            r.last_quarter_e_c
        );
        assert!(
            r.worst_limit_margin > 0.0,
            "{} with {k} joints: a joint left its limits: {r:?}",
            case.robot
        );
    }
    assert!(
        m.max_posture_error < 1.0,
        "{}: posture error {m:?}",
        case.robot
    );
    assert!(
        m.max_lambda_rate < 2.0 * K_D,
        "{}: |dLambda/dt| {:.3} not below 2 min K_D",
        case.robot,
        m.max_lambda_rate
    );
}

#[test]
fn ur5_three_joint_cascade_tracks_with_a_heavier_plant() {
    check(Case {
        robot: "ur5",
        end: "tool0",
        active: ["shoulder_lift_joint", "elbow_joint", "wrist_1_joint"],
        q0: [-1.0, 1.5, -0.5],
    });
}

#[test]
fn panda_three_joint_cascade_tracks_with_a_heavier_plant() {
    check(Case {
        robot: "panda",
        end: "panda_hand_tcp",
        active: ["panda_joint2", "panda_joint4", "panda_joint6"],
        q0: [0.3, -1.8, 1.5],
    });
}

#[test]
fn zebra_zero_three_joint_cascade_tracks_with_a_heavier_plant() {
    check(Case {
        robot: "zebra_zero",
        end: "tool",
        active: ["j2", "j3", "j5"],
        q0: [0.8, -0.9, 0.3],
    });
}

/// rho of control::null_space bounds the task-space uncertainty it is meant to cover, for
/// plants whose links are all the nominal ones scaled by 0.8 or 1.2, and for plants whose links
/// are each scaled by its own factor, 0.75 or 1.25 (the ends of the fraction 0.25), drawn at
/// random: with `tau = J^T F + N^^T tau_0`, the plant's `Lambda ydd + mu + p = F + d_0`, so the
/// law must dominate `Delta = Lambda ydd_r + mu + p - F^ - d_0` (plant terms,
/// `d_0 = Jbar^T N^^T tau_0`). Both sources of rho's magnitudes: the nominal model at each
/// state, and norm bounds derived over the joints' range, which give the larger rho wherever
/// they hold.
#[test]
fn rho_bounds_the_task_space_uncertainty_of_a_scaled_plant() {
    let cases = [
        (
            "ur5",
            "tool0",
            ["shoulder_lift_joint", "elbow_joint", "wrist_1_joint"],
        ),
        (
            "panda",
            "panda_hand_tcp",
            ["panda_joint2", "panda_joint4", "panda_joint6"],
        ),
        ("zebra_zero", "tool", ["j2", "j3", "j5"]),
    ];
    let mut rng = Lcg(0x0032);
    for (robot, end, active) in cases {
        let model = Model::from_urdf_file(robot_path(robot)).unwrap();
        let spec = RedundantTaskSpec::new(end, &active).with_valid_locks(&model);
        let nominal = RedundantTask::new(&model, &spec).unwrap();
        let options = DerivedBoundsOptions {
            sampling: BoundsSampling::Random {
                samples: 3000,
                seed: 7,
            },
            margin: 0.2,
            range: None,
        };
        let derived = derive_redundant_bounds(&nominal, &options).unwrap();
        let bounds = RhoTerms::Bounds(RedundantBounds::derived(&derived));
        let links: Vec<String> = model
            .body_parts
            .iter()
            .flatten()
            .map(|p| p.link.clone())
            .collect();
        let mut plants: Vec<(String, Vec<f64>)> = vec![
            ("x0.8".into(), vec![0.8; links.len()]),
            ("x1.2".into(), vec![1.2; links.len()]),
        ];
        for n in 0..8 {
            let f = links.iter().map(|_| {
                if rng.uniform(0.0, 1.0) < 0.5 {
                    0.75
                } else {
                    1.25
                }
            });
            plants.push((format!("per-link {n}"), f.collect()));
        }
        for (label, factors) in &plants {
            let plant_model = model
                .clone()
                .with_scaled_links(|l| factors[links.iter().position(|x| x == l).unwrap()])
                .unwrap();
            let plant = RedundantTask::new(&plant_model, &spec).unwrap();
            let worst = worst_rho_ratio(&nominal, &plant, bounds, &mut rng, robot, label);
            println!("{robot} {label}: largest |Delta| / rho {worst:.3}");
            assert!(
                worst > 1e-3,
                "{robot}: the bound was never approached: the test tests nothing"
            );
        }
    }
}

/// The largest `|Delta| / rho` of the runtime rho over 40 random states (asserting
/// `|Delta| <= rho` for both laws and both sources of magnitudes, the bounds' rho at least
/// the runtime one).
fn worst_rho_ratio(
    nominal: &RedundantTask,
    plant: &RedundantTask,
    bounds: RhoTerms,
    rng: &mut Lcg,
    robot: &str,
    label: &str,
) -> f64 {
    let (mut nw, mut pw) = (nominal.workspace(), plant.workspace());
    let mut worst: f64 = 0.0;
    for _ in 0..40 {
        let q = DVector::from_fn(K, |i, _| {
            let (lo, hi) = nominal.limits(i);
            rng.uniform(lo.max(-3.0), hi.min(3.0))
        });
        let qd = DVector::from_vec(rng.vec(K, -2.0, 2.0));
        let Ok(n) = nominal.evaluate(&mut nw, &q, &qd) else {
            continue;
        };
        let n = n.clone();
        let p = plant.evaluate(&mut pw, &q, &qd).unwrap();
        let ydd_r = Vector2::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0));
        let null = n.null_space_torque(&DVector::from_vec(rng.vec(K, -30.0, 30.0)));
        let d0 = p.j_bar.transpose() * &null;
        let plant_side = p.lambda * ydd_r + p.mu + p.p;
        for law in [NominalLaw::Zero, NominalLaw::Model] {
            let f_hat = match law {
                NominalLaw::Zero => Vector2::zeros(),
                NominalLaw::Model => n.lambda * ydd_r + n.mu + n.p,
            };
            let delta = (plant_side - f_hat - d0).norm();
            let rho = |terms| {
                let bound = RedundantRho {
                    nominal: law,
                    fraction: 0.25,
                    k_r: 0.0,
                    terms,
                };
                bound.value(&n, &ydd_r, null.norm())
            };
            let (runtime, bounded) = (rho(RhoTerms::Runtime), rho(bounds));
            assert!(
                delta <= runtime,
                "{robot} {label} {law:?}: |Delta| {delta:.4e} > rho {runtime:.4e}"
            );
            assert!(
                bounded >= runtime * (1.0 - 1e-12),
                "{robot} {law:?}: the bounds' rho {bounded:.4e} below the runtime one {runtime:.4e}"
            );
            worst = worst.max(delta / runtime);
        }
    }
    worst
}

/// One period of the plant under a held torque: RK4 in `substeps` steps of (q, qd).
fn plant_step(
    plant: &RedundantTask,
    pws: &mut RedundantWorkspace,
    q: &mut DVector<f64>,
    qd: &mut DVector<f64>,
    tau: &DVector<f64>,
    period: f64,
    substeps: usize,
) {
    let h = period / substeps as f64;
    let mut acc =
        |q: &DVector<f64>, qd: &DVector<f64>| plant.forward_dynamics(pws, q, qd, tau).unwrap();
    for _ in 0..substeps {
        let (k1q, k1v) = (qd.clone(), acc(q, qd));
        let (q2, v2) = (&*q + &k1q * (h / 2.0), &*qd + &k1v * (h / 2.0));
        let (k2q, k2v) = (v2.clone(), acc(&q2, &v2));
        let (q3, v3) = (&*q + &k2q * (h / 2.0), &*qd + &k2v * (h / 2.0));
        let (k3q, k3v) = (v3.clone(), acc(&q3, &v3));
        let (q4, v4) = (&*q + &k3q * h, &*qd + &k3v * h);
        let (k4q, k4v) = (v4.clone(), acc(&q4, &v4));
        *q += (k1q + k2q * 2.0 + k3q * 2.0 + k4q) * (h / 6.0);
        *qd += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (h / 6.0);
    }
}

/// The sampled form of the three-joint cascade, as a robot's loop runs it: joint readings and
/// torques at 1 kHz, camera frames every `frame_every` ticks, the plant (links 20 % heavier)
/// integrated between ticks under the held torques, the sliding-mode law `law`. Returns the
/// last-quarter max |e_c| (from the true image and the desired trajectory the controller
/// holds), the smallest distance to a joint limit and the peak |tau| after the first second
/// (the first samples bring s to the layer in a step or two, at a large torque).
fn sampled_run(case: &Case, law: RobustLaw, frame_every: usize, duration: f64) -> (f64, f64, f64) {
    let (nominal, plant) = tasks(case, K);
    let camera = Camera::from_rotation_and_discrepancy(0.5, 0.5).unwrap();
    let period = 1e-3;
    let mut ctrl = controller_with(case, nominal, &camera, law, Some(period));
    let mut pws = plant.workspace();
    let (mut q, mut qd) = (DVector::from_row_slice(&case.q0), DVector::zeros(K));
    let image = |pws: &mut RedundantWorkspace, q: &DVector<f64>| {
        camera.project(&plant.position(pws, q).unwrap())
    };
    let y_c0 = image(&mut pws, &q);
    ctrl.reset(0.0, &q, &y_c0).unwrap();
    let (mut last_quarter, mut margin, mut peak): (f64, f64, f64) = (0.0, f64::INFINITY, 0.0);
    let ticks = (duration / period).round() as usize;
    for n in 0..=ticks {
        let t = n as f64 * period;
        let y_c = image(&mut pws, &q);
        let frame = (n % frame_every == 0).then_some(&y_c);
        let tau = ctrl
            .update(t, &q, &qd, frame)
            .unwrap_or_else(|e| panic!("{} at t = {t}: {e}", case.robot))
            .clone();
        if t >= 1.0 {
            peak = peak.max(tau.amax());
        }
        for i in 0..K {
            let (lo, hi) = plant.limits(i);
            margin = margin.min(q[i] - lo).min(hi - q[i]);
        }
        if t >= 0.75 * duration {
            let e_c = (y_c - ctrl.sampled_state().ystar_c).norm();
            last_quarter = last_quarter.max(e_c);
        }
        plant_step(&plant, &mut pws, &mut q, &mut qd, &tau, period, 4);
    }
    (last_quarter, margin, peak)
}

/// The sampled form (`RedundantCascade::reset` / `update`), 1 kHz torques: with the boundary
/// layer and a frame every tick it is the continuous run's loop sampled on the UR5 (residual
/// within 5 % of the continuous run's), and the implicit law on Lambda-hat (alpha = 1 - f^2)
/// tracks on the UR5, the Panda and the Zebra Zero three-joint tasks with 30 Hz frames, every
/// joint inside its limits, its peak torque after the first second at most 1.5 times the
/// continuous run's over the whole run (no chattering). (The sampled boundary layer chatters on
/// the Panda's light wrist: printed, not asserted.)
#[test]
fn the_sampled_form_tracks_at_1_khz_with_30_hz_frames() {
    let cases = [
        Case {
            robot: "ur5",
            end: "tool0",
            active: ["shoulder_lift_joint", "elbow_joint", "wrist_1_joint"],
            q0: [-1.0, 1.5, -0.5],
        },
        Case {
            robot: "panda",
            end: "panda_hand_tcp",
            active: ["panda_joint2", "panda_joint4", "panda_joint6"],
            q0: [0.3, -1.8, 1.5],
        },
        Case {
            robot: "zebra_zero",
            end: "tool",
            active: ["j2", "j3", "j5"],
            q0: [0.8, -0.9, 0.3],
        },
    ];
    let tenth = 0.1 * RADII[0].min(RADII[1]);
    let layer = RobustLaw::new(Vector2::repeat(K_D), 1e-2, Smoothing::BoundaryLayer).unwrap();
    let implicit = RobustLaw::new(Vector2::repeat(K_D), 1e-2, Smoothing::Implicit)
        .unwrap()
        .with_implicit_alpha(1.0 - 0.25 * 0.25)
        .unwrap();
    for case in cases {
        let continuous = run::<N>(&case);
        // The boundary layer sampled at 1 kHz diverges within milliseconds on the Zebra
        // Zero's light wrist (its gain rho / epsilon over Lambda's smallest eigenvalue).
        let layer_every_tick = if case.robot == "zebra_zero" {
            (f64::NAN, f64::NAN, f64::NAN)
        } else {
            sampled_run(&case, layer, 1, DURATION)
        };
        let implicit_30 = sampled_run(&case, implicit, 33, DURATION);
        println!(
            "{}: continuous last-quarter |e_c| {:.3e}, peak |tau| {:.1}; sampled boundary layer, frames every tick {layer_every_tick:?}; implicit, 30 Hz frames {implicit_30:?}",
            case.robot, continuous.last_quarter_e_c, continuous.peak_torque
        );
        let (e_c, margin, peak) = implicit_30;
        assert!(e_c < tenth, "{}: last-quarter |e_c| {e_c:.3e}", case.robot);
        assert!(margin > 0.0, "{}: a joint left its limits", case.robot);
        assert!(
            peak < 1.5 * continuous.peak_torque,
            "{}: peak |tau| {peak:.1}",
            case.robot
        );
        if case.robot == "ur5" {
            let ratio = layer_every_tick.0 / continuous.last_quarter_e_c;
            assert!(
                (ratio - 1.0).abs() < 0.05,
                "sampled / continuous {ratio:.4}"
            );
        }
    }
}

/// The sampled form's refusals: the implicit law without a period at construction, through the
/// continuous form's `torque`, and over a gap outside [T / 2, 2 T]; an update before `reset`.
#[test]
fn the_sampled_forms_refusals_name_the_cause() {
    let case = UR5;
    let (nominal, _) = tasks(&case, K);
    let camera = Camera::from_rotation_and_discrepancy(0.5, 0.5).unwrap();
    let implicit = RobustLaw::new(Vector2::repeat(K_D), 1e-2, Smoothing::Implicit).unwrap();
    let build = |period| {
        let servo = IiOptions {
            form: Form::Cascade { lambda: 1.0 },
            ..IiOptions::paper_section_v()
        };
        let desired = DesiredTrajectory::new(
            Ellipse::new(Vector2::zeros(), Vector2::from(RADII), 0.5, 0.0).unwrap(),
        )
        .boxed();
        let options = RedundantOptions {
            servo,
            law: implicit,
            nominal: NominalLaw::Model,
            fraction: 0.25,
            k_r: 0.1,
            terms: RhoTerms::Runtime,
            period,
        };
        let posture = PostureLaw::new(DVector::from_row_slice(&case.q0), 10.0, 2.0).unwrap();
        RedundantCascade::new(nominal.clone(), desired, options, posture)
    };
    let e = build(None).unwrap_err().to_string();
    assert!(e.contains("needs the sampling period"), "{e}");
    assert!(build(Some(-1e-3)).is_err());
    let mut c = build(Some(1e-3)).unwrap();
    let (q, qd) = (DVector::from_row_slice(&case.q0), DVector::zeros(K));
    let y_c = camera.project(&nominal.position(&mut nominal.workspace(), &q).unwrap());
    let e = c.update(0.0, &q, &qd, Some(&y_c)).unwrap_err().to_string();
    assert!(e.contains("reset"), "update before reset: {e}");
    c.reset(0.0, &q, &y_c).unwrap();
    let x = c.sampled_state();
    let e = c.torque(0.0, &x, &q, &qd, &y_c).unwrap_err().to_string();
    assert!(e.contains("sampled form"), "{e}");
    assert!(c.update(1e-3, &q, &qd, None).is_ok());
    let e = c
        .update(1e-3 + 5e-3, &q, &qd, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("period"), "a 5 ms gap at T = 1 ms: {e}");
}

/// The sampled form's frames (`set_frame_options`), on the UR5's three joints at 1 kHz with
/// the plant 20 % heavier:
/// - latency compensation: at a tick without a frame the law's image point is the held
///   frame's carried by K-hat_p (y(q(t)) - y(q(stamp))), K-hat_p = -Theta-hat^-1 from the
///   controller's theta-hat and y the nominal task position;
/// - the gate: a frame 0.05 away from the prediction is dropped and counted;
/// - the watchdog (no frame for 25 ms): the torques are G-hat(q) + diag(M-hat(q)) (w^2 (q_h -
///   q) - 2 w qdot) about the angles of the engagement, written out from the nominal model,
///   and the states stand still; the next frame resumes the servo from it (y*_c = y_c).
#[test]
fn the_sampled_forms_frames_are_compensated_gated_and_watched() {
    let case = UR5;
    let (nominal, plant) = tasks(&case, K);
    let camera = Camera::from_rotation_and_discrepancy(0.5, 0.5).unwrap();
    let (period, w) = (1e-3, 10.0);
    let law = RobustLaw::new(Vector2::repeat(K_D), 1e-2, Smoothing::Implicit)
        .unwrap()
        .with_implicit_alpha(0.9375)
        .unwrap();
    let mut c = controller_with(&case, nominal.clone(), &camera, law, Some(period));
    assert_eq!(c.frame_options(), FrameOptions::default());
    let options = FrameOptions {
        latency_compensation: true,
        gate: 0.02,
        max_frame_age: 0.025,
        hold_bandwidth: w,
    };
    assert!(c
        .set_frame_options(FrameOptions {
            gate: -1.0,
            ..options
        })
        .is_err());
    c.set_frame_options(options).unwrap();
    assert_eq!(c.frame_options(), options);
    let (mut pws, mut nws) = (plant.workspace(), nominal.workspace());
    let (mut q, mut qd) = (DVector::from_row_slice(&case.q0), DVector::zeros(K));
    let image = |pws: &mut RedundantWorkspace, q: &DVector<f64>| {
        camera.project(&plant.position(pws, q).unwrap())
    };
    c.reset(0.0, &q, &image(&mut pws, &q)).unwrap();
    let (mut held, mut q_at_stamp) = (image(&mut pws, &q), q.clone());
    let (mut q_h, mut x_held, mut engaged_at) = (None, None, None);
    for n in 0..=400usize {
        let t = n as f64 * period;
        let y_c = image(&mut pws, &q);
        // Frames every 10 ticks, but none from 0.2 s to 0.25 s; an outlier at 0.1 s.
        let due = n % 10 == 0 && !(200..250).contains(&n);
        let frame = due.then(|| Frame {
            y_c: if n == 100 {
                y_c + Vector2::new(0.05, 0.0)
            } else {
                y_c
            },
            stamp: t,
        });
        let tau = c.update_stamped(t, &q, &qd, frame).unwrap().clone();
        let d = c.diagnostics().clone();
        if n == 100 {
            assert_eq!(d.outliers, 1, "the outlier at 0.1 s");
        } else if due && n > 0 {
            (held, q_at_stamp) = (y_c, q.clone());
        }
        if !due && !d.watchdog && n > 0 {
            // The law's image point, y*_c + e_c, against the prediction written out.
            let y = |q: &DVector<f64>| nominal.position(&mut nominal.workspace(), q).unwrap();
            let theta = c.sampled_state().ii.theta_hat;
            let want = held + camera_estimate(&theta) * (y(&q) - y(&q_at_stamp));
            let got = c.sampled_state().ystar_c + d.e_c;
            assert!((got - want).norm() < 1e-12, "t = {t}: {got} against {want}");
        }
        if d.watchdog {
            let q_h = q_h.get_or_insert_with(|| q.clone());
            engaged_at.get_or_insert(t);
            let st = nominal.evaluate(&mut nws, &q, &qd).unwrap();
            let want = DVector::from_fn(K, |i, _| {
                st.g[i] + st.m[(i, i)] * (w * w * (q_h[i] - q[i]) - 2.0 * w * qd[i])
            });
            assert!(
                (&tau - &want).amax() < 1e-9,
                "t = {t}: the hold {tau} against {want}"
            );
            let x = c.sampled_state().to_array();
            assert!(
                *x_held.get_or_insert(x) == x,
                "t = {t}: the states moved in the hold"
            );
        } else if n == 250 {
            assert!(q_h.is_some(), "the watchdog never held");
            assert_eq!(c.sampled_state().ystar_c, y_c, "resumed from the frame");
        }
        plant_step(&plant, &mut pws, &mut q, &mut qd, &tau, period, 4);
    }
    // Engaged once the newest frame (0.19 s) is older than 25 ms.
    let t_engaged = engaged_at.expect("the watchdog never held");
    assert!((t_engaged - 0.215).abs() < 1.5e-3, "engaged at {t_engaged}");
}

/// The sampled form's torque limits (`set_torque_limits`): the torques are clipped at them,
/// `saturated` says so, and over a period that follows a clipped command theta-hat and y_m
/// stand still (anti-windup, as the two-joint discrete update) while the other states move;
/// after an unclipped one they move (the limits lifted at 0.1 s). Limits of the wrong length or
/// not positive are refused.
#[test]
fn the_sampled_forms_torque_limits_clip_and_hold_the_estimates() {
    let case = UR5;
    let (nominal, plant) = tasks(&case, K);
    let camera = Camera::from_rotation_and_discrepancy(0.5, 0.5).unwrap();
    let law = RobustLaw::new(Vector2::repeat(K_D), 1e-2, Smoothing::Implicit)
        .unwrap()
        .with_implicit_alpha(0.9375)
        .unwrap();
    let mut c = controller_with(&case, nominal, &camera, law, Some(1e-3));
    assert!(c.torque_limits().iter().all(|l| l.is_infinite()));
    assert!(c.set_torque_limits(&DVector::repeat(2, 10.0)).is_err());
    assert!(c
        .set_torque_limits(&DVector::from_vec(vec![10.0, 0.0, 10.0]))
        .is_err());
    assert!(c
        .set_torque_limits(&DVector::from_vec(vec![10.0, f64::NAN, 10.0]))
        .is_err());
    // The shoulder's limit below the arm's gravity torque there: clipped at every tick.
    let limits = DVector::from_vec(vec![5.0, 1e3, 1e3]);
    c.set_torque_limits(&limits).unwrap();
    let mut pws = plant.workspace();
    let (mut q, mut qd) = (DVector::from_row_slice(&case.q0), DVector::zeros(K));
    let image = |pws: &mut RedundantWorkspace, q: &DVector<f64>| {
        camera.project(&plant.position(pws, q).unwrap())
    };
    c.reset(0.0, &q, &image(&mut pws, &q)).unwrap();
    let (mut held, mut moved) = (0, 0);
    let mut before = c.sampled_state();
    let mut clipped = false;
    for n in 0..200usize {
        let t = n as f64 * 1e-3;
        if n == 100 {
            c.set_torque_limits(&DVector::repeat(K, f64::INFINITY))
                .unwrap();
        }
        let y_c = image(&mut pws, &q);
        let tau = c.update(t, &q, &qd, Some(&y_c)).unwrap().clone();
        let x = c.sampled_state();
        if n > 0 {
            let still = x.ii.theta_hat == before.ii.theta_hat && x.y_m == before.y_m;
            assert_eq!(
                still, clipped,
                "t = {t}: the estimates after a clipped period {clipped}"
            );
            assert!(x.ystar_c != before.ystar_c, "t = {t}: y*_c stood still");
            (held, moved) = (held + still as usize, moved + !still as usize);
        }
        clipped = c.diagnostics().saturated;
        assert_eq!(clipped, n < 100 && tau[0].abs() == 5.0, "t = {t}: {tau}");
        assert!(
            n >= 100 || (0..K).all(|i| tau[i].abs() <= limits[i]),
            "t = {t}: {tau}"
        );
        before = x;
        plant_step(&plant, &mut pws, &mut q, &mut qd, &tau, 1e-3, 4);
    }
    assert!(held == 100 && moved == 99, "held {held}, moved {moved}");
}
