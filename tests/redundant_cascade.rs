//! The cascade on redundant arms (issue 37, step 2): the UR5, Panda and Zebra Zero three-joint
//! planar tasks, the plant's links 20 % heavier than the controller's URDF, the I&I servo
//! unchanged, the sliding-mode law on Khatib's task dynamics and a null-space posture law.
//! Tracks (last-quarter |e_c| below a tenth of the curve's smaller radius), every joint inside
//! its limits throughout, the posture error bounded; the Lyapunov condition of
//! control::null_space (|dLambda/dt| < 2 min K_D) measured along the run.

mod common;

use common::*;
use iivs::control::{
    DesiredTrajectory, Ellipse, Form, IiOptions, PostureLaw, RedundantBounds, RedundantCascade,
    RedundantOptions, RedundantRho, RhoTerms, RobustLaw, Smoothing, VisualState,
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
        law: RobustLaw::new(Vector2::repeat(K_D), 1e-2, Smoothing::BoundaryLayer).unwrap(),
        nominal: NominalLaw::Model,
        fraction: 0.25,
        k_r: 0.1,
        terms: RhoTerms::Runtime,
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
