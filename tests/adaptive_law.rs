//! The Slotine-Li adaptive inner law (issue 34, items 2): the task-space regressor against the
//! planar task's own H, D, W of (25), and the Lyapunov function
//! V = 1/2 s^T H s + 1/2 pi-tilde^T Gamma^-1 pi-tilde along a closed inner loop with the outer
//! loop's v_r given (a plant written here: the true arm's forward dynamics by ABA, heavier than
//! the law's model): dV/dt = -s^T K_D s, and with the adaptation's sign flipped it is not; the
//! discrete update of the adaptation, sampled at 1 ms and 35 ms, against the continuous loop.

mod common;

use common::*;
use iivs::control::adaptive_law::{
    AdaptiveError, AdaptiveGains, AdaptiveLaw, Projection, RobustTerm, TaskRegressor,
};
use iivs::control::{ReferenceModel, SlidingVariables};
use iivs::task::{PlanarTask, PlanarTaskSpec, TaskState};
use iivs::Model;
use nalgebra::{DVector, Vector2};

/// A planar task: robot, end link, active joints, a start q.
struct Case {
    robot: &'static str,
    end: &'static str,
    active: [&'static str; 2],
    q0: [f64; 2],
}

const CASES: [Case; 4] = [
    Case {
        robot: "two_link_planar",
        end: "ee",
        active: ["joint1", "joint2"],
        q0: [0.19, 1.67],
    },
    Case {
        robot: "zebra_zero",
        end: "marker",
        active: ["j2", "j3"],
        q0: [0.6, -1.0],
    },
    Case {
        robot: "ur5",
        end: "tool0",
        active: ["shoulder_lift_joint", "elbow_joint"],
        q0: [-1.0, 1.2],
    },
    Case {
        robot: "panda",
        end: "panda_hand_tcp",
        active: ["panda_joint2", "panda_joint4"],
        q0: [0.3, -1.8],
    },
];

fn model(robot: &str) -> Model {
    Model::from_urdf_file(robot_path(robot)).unwrap()
}

fn task_of(m: &Model, c: &Case) -> PlanarTask {
    PlanarTask::new(m, &PlanarTaskSpec::new(c.end, c.active)).unwrap()
}

/// The plant: each link's mass and inertia scaled by its own factor (1.1 to 1.9), so the true
/// parameters are not a multiple of the nominal ones.
fn plant_of(m: &Model) -> Model {
    m.clone()
        .with_scaled_links(|link| 1.1 + 0.8 * ((link.len() * 7 % 10) as f64 / 10.0))
        .unwrap()
}

#[test]
fn the_task_regressor_gives_h_d_w_of_25_for_the_nominal_and_a_heavier_arm() {
    let mut rng = Lcg(17);
    for c in &CASES {
        let nominal = model(c.robot);
        let task = task_of(&nominal, c);
        let plant = task_of(&plant_of(&nominal), c);
        let mut reg = TaskRegressor::new(&task).unwrap();
        let p = reg.n_params();
        // A 2R arm in a horizontal plane has the four of Section V (a_1 ... a_4); gravity in
        // the plane adds the two first moments it sees.
        let expected = if c.robot == "two_link_planar" { 4 } else { 6 };
        assert_eq!(p, expected, "{}: base parameters", c.robot);
        let pi_nom = reg.nominal();
        let pi_true = reg.base_parameters_of(plant.model()).unwrap();
        assert!((&pi_true - &pi_nom).norm() > 0.05 * pi_nom.norm());
        let (mut ws_n, mut ws_p) = (task.workspace(), plant.workspace());
        let mut checked = 0;
        for _ in 0..40 {
            let q = Vector2::new(
                c.q0[0] + rng.uniform(-0.4, 0.4),
                c.q0[1] + rng.uniform(-0.4, 0.4),
            );
            let qd = Vector2::new(rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0));
            let v = Vector2::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0));
            let a = Vector2::new(rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0));
            let Ok(st) = task.evaluate(&mut ws_n, &q, &qd) else {
                continue; // near a singularity of J
            };
            let y = reg.evaluate(st, &v, &a).unwrap().clone();
            for (pi, ws, t) in [(&pi_nom, &mut ws_n, &task), (&pi_true, &mut ws_p, &plant)] {
                let st = t.evaluate(ws, &q, &qd).unwrap();
                let f = st.h * a + st.d * v + st.w;
                let scale = st.h.norm() * a.norm() + st.d.norm() * v.norm() + st.w.norm();
                let got = &y * pi;
                let err = (Vector2::new(got[0], got[1]) - f).norm();
                assert!(err <= 1e-12 * scale, "{}: {err:e} of {scale:e}", c.robot);
            }
            checked += 1;
        }
        assert!(checked >= 30, "{}: only {checked} regular states", c.robot);
    }
}

/// The outer loop's v_r, given: a circle of radius 0.05 about `centre` at 1.5 rad/s, fed to
/// (26) as v_r = dy_d/dt + lambda y_d (y_m then follows y_d), with dv_r/dt.
/// With `second` > 0, a circle of that radius at 3.7 rad/s is added (a curve with two
/// frequencies, persistently exciting for the base parameters).
fn v_r(t: f64, centre: &Vector2<f64>, lambda: f64, second: f64) -> (Vector2<f64>, Vector2<f64>) {
    let mut y = *centre;
    let (mut yd, mut ydd) = (Vector2::zeros(), Vector2::zeros());
    for (r, w) in [(0.05, 1.5), (second, 3.7)] {
        let (s, c) = (w * t).sin_cos();
        y += Vector2::new(r * c, r * s);
        yd += Vector2::new(-r * w * s, r * w * c);
        ydd += Vector2::new(-r * w * w * c, -r * w * w * s);
    }
    (yd + y * lambda, ydd + yd * lambda)
}

/// The closed inner loop: the law on the nominal task, the plant's ABA, x = [q, qd, y_m,
/// pi-hat]; the adaptation's rate multiplied by `sign` (1: the law; -1: flipped).
struct Loop {
    task: PlanarTask,
    plant: PlanarTask,
    law: AdaptiveLaw,
    reference: ReferenceModel,
    centre: Vector2<f64>,
    sign: f64,
    /// The sampled loop's force, held between samples (pi-hat then constant).
    hold: Option<Vector2<f64>>,
    /// The second circle's radius of [`v_r`].
    second: f64,
}

impl Loop {
    fn sliding(&mut self, t: f64, x: &[f64]) -> Option<(SlidingVariables, TaskState)> {
        let (q, qd) = (Vector2::new(x[0], x[1]), Vector2::new(x[2], x[3]));
        let mut ws = self.task.workspace();
        let st = self.task.evaluate(&mut ws, &q, &qd).ok()?.clone();
        let (v, vd) = v_r(t, &self.centre, self.reference.lambda(), self.second);
        let y_m = Vector2::new(x[4], x[5]);
        Some((self.reference.sliding(&st.y, &st.yd, &y_m, &v, &vd), st))
    }

    /// dx/dt, or `None` where the plant or the law fails (a flipped adaptation diverges).
    fn derivative(&mut self, t: f64, x: &[f64]) -> Option<Vec<f64>> {
        if !x.iter().all(|v| v.is_finite()) {
            return None;
        }
        let (sl, st) = self.sliding(t, x)?;
        let p = self.law.n_params();
        let mut rate = vec![0.0; p];
        let f = self.law.force_and_rate(&st, &sl, &x[6..], &mut rate).ok()?;
        let f = match self.hold {
            Some(held) => {
                rate.fill(0.0);
                held
            }
            None => f,
        };
        let tau = st.force_to_torque(&f);
        let mut ws = self.plant.workspace();
        let qdd = self
            .plant
            .forward_dynamics(&mut ws, &st.q, &st.qd, &tau)
            .ok()?;
        let (v, _) = v_r(t, &self.centre, self.reference.lambda(), self.second);
        let ym_dot = self.reference.derivative(&Vector2::new(x[4], x[5]), &v);
        let mut dx = vec![x[2], x[3], qdd.x, qdd.y, ym_dot.x, ym_dot.y];
        dx.extend(rate.iter().map(|r| r * self.sign));
        Some(dx)
    }

    /// V and s^T K_D s at (t, x), V with the plant's H and base parameters.
    fn lyapunov(&mut self, t: f64, x: &[f64], pi_true: &[f64]) -> (f64, f64) {
        let (sl, st) = self.sliding(t, x).unwrap();
        let mut ws = self.plant.workspace();
        let h = self.plant.evaluate(&mut ws, &st.q, &st.qd).unwrap().h;
        let kd = self.law.gains().k_d;
        let dissipation = sl.s.dot(&kd.component_mul(&sl.s));
        (self.law.lyapunov(&h, &sl.s, pi_true, &x[6..]), dissipation)
    }

    fn rk4(&mut self, t: f64, x: &[f64], h: f64) -> Option<Vec<f64>> {
        let add = |x: &[f64], k: &[f64], a: f64| -> Vec<f64> {
            x.iter().zip(k).map(|(x, k)| x + a * k).collect()
        };
        let k1 = self.derivative(t, x)?;
        let k2 = self.derivative(t + h / 2.0, &add(x, &k1, h / 2.0))?;
        let k3 = self.derivative(t + h / 2.0, &add(x, &k2, h / 2.0))?;
        let k4 = self.derivative(t + h, &add(x, &k3, h))?;
        let next: Vec<f64> = (0..x.len())
            .map(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
            .collect();
        // Stop before the plant leaves the range the task evaluates in, or diverges.
        let (sl, _) = self.sliding(t + h, &next)?;
        (sl.s.norm() < 10.0).then_some(next)
    }
}

/// The loop on case `c`, its start (off the curve and moving: s(0) != 0) and the plant's base
/// parameters.
fn setup(c: &Case, sign: f64, projection: bool, robust: bool) -> (Loop, Vec<f64>, DVector<f64>) {
    let nominal = model(c.robot);
    let task = task_of(&nominal, c);
    let plant = task_of(&plant_of(&nominal), c);
    let reg = TaskRegressor::new(&task).unwrap();
    let pi_true = reg.base_parameters_of(plant.model()).unwrap();
    let pi0 = reg.nominal();
    let p = reg.n_params();
    let projection = if projection {
        // The tightest box holding the start and the truth (with 1e-6 to spare): the
        // estimate meets it on the way.
        let lower = pi0.zip_map(&pi_true, |a, b| a.min(b) - 1e-6);
        let upper = pi0.zip_map(&pi_true, |a, b| a.max(b) + 1e-6);
        Projection::Box { lower, upper }
    } else {
        Projection::None
    };
    let gains = AdaptiveGains {
        gamma: DVector::repeat(p, 2.0),
        k_d: Vector2::new(8.0, 6.0),
        projection,
        robust: robust.then_some(RobustTerm {
            k_r: 0.5,
            epsilon: 0.01,
        }),
    };
    let law = AdaptiveLaw::with_initial(reg, gains, pi0.clone()).unwrap();
    let mut ws = task.workspace();
    let q0 = Vector2::new(c.q0[0], c.q0[1]);
    let y0 = task.evaluate(&mut ws, &q0, &Vector2::zeros()).unwrap().y;
    let lp = Loop {
        task,
        plant,
        law,
        reference: ReferenceModel::new(2.0).unwrap(),
        centre: y0 - Vector2::new(0.05, 0.0),
        sign,
        hold: None,
        second: 0.0,
    };
    let mut x = vec![q0.x, q0.y, 0.3, -0.2, y0.x - 0.02, y0.y + 0.01];
    x.extend(pi0.iter());
    (lp, x, pi_true)
}

/// The largest `(dV/dt + s^T K_D s) / (1 + s^T K_D s)` (differences of V over steps of 0.5 ms)
/// along 3 s of the loop (until it diverges), and the final |s|.
fn worst_excess(c: &Case, sign: f64, projection: bool, robust: bool) -> (f64, f64) {
    let (mut lp, mut x, pi_true) = setup(c, sign, projection, robust);
    let p = pi_true.len();
    let boxed = lp.law.gains().projection.clone();
    let dt = 5e-4;
    let mut traj = vec![x.clone()];
    for k in 0..6000 {
        match lp.rk4(k as f64 * dt, &x, dt) {
            Some(next) => x = next,
            None => break, // diverged (the flipped law): judge what ran
        }
        traj.push(x.clone());
    }
    assert!(traj.len() > 100, "{}: the loop failed at once", c.robot);
    let vals: Vec<(f64, f64)> = (0..traj.len())
        .map(|k| lp.lyapunov(k as f64 * dt, &traj[k], pi_true.as_slice()))
        .collect();
    // dV/dt by the fourth-order central difference (error O(dt^4)), relative to
    // 1 + s^T K_D s at the sample.
    let worst = (2..vals.len() - 2)
        .map(|k| {
            let v = |j: usize| vals[j].0;
            let dv = (v(k - 2) - 8.0 * v(k - 1) + 8.0 * v(k + 1) - v(k + 2)) / (12.0 * dt);
            (dv + vals[k].1) / (1.0 + vals[k].1)
        })
        .fold(f64::NEG_INFINITY, f64::max);
    let last = traj.len() - 1;
    let s_end = lp
        .sliding(last as f64 * dt, &traj[last])
        .map_or(f64::NAN, |(sl, _)| sl.s.norm());
    if let Projection::Box { lower, upper } = boxed {
        let met = traj
            .iter()
            .any(|x| (0..p).any(|i| x[6 + i] <= lower[i] + 1e-9 || x[6 + i] >= upper[i] - 1e-9));
        assert!(met, "{}: the estimate never met the box", c.robot);
    }
    (worst, s_end)
}

#[test]
fn along_the_closed_inner_loop_dv_dt_is_at_most_minus_s_kd_s() {
    for c in &CASES[..2] {
        for (projection, robust) in [(false, false), (true, true)] {
            let (excess, s_end) = worst_excess(c, 1.0, projection, robust);
            assert!(
                excess <= 1e-6,
                "{} (projection {projection}, robust {robust}): dV/dt + s'K_D s reaches {excess:e}",
                c.robot
            );
            assert!(s_end.is_finite(), "{}", c.robot);
        }
    }
}

#[test]
fn with_the_adaptation_sign_flipped_dv_dt_exceeds_minus_s_kd_s() {
    for c in &CASES[..2] {
        let (excess, _) = worst_excess(c, -1.0, false, false);
        assert!(
            excess > 1e-3,
            "{}: flipped adaptation, yet dV/dt + s'K_D s stays at {excess:e}",
            c.robot
        );
    }
}

#[test]
fn bad_gains_and_boxes_are_refused_naming_what() {
    let c = &CASES[0];
    let task = task_of(&model(c.robot), c);
    let reg = TaskRegressor::new(&task).unwrap();
    let p = reg.n_params();
    let pi0 = reg.nominal();
    let gains = |gamma: DVector<f64>, projection| AdaptiveGains {
        gamma,
        k_d: Vector2::new(1.0, 1.0),
        projection,
        robust: None,
    };
    let try_law = |g| AdaptiveLaw::with_initial(reg.clone(), g, pi0.clone());
    let e = try_law(gains(DVector::repeat(p + 1, 1.0), Projection::None)).unwrap_err();
    assert!(
        matches!(e, AdaptiveError::Length { what: "gamma", .. }),
        "{e}"
    );
    let mut gamma = DVector::repeat(p, 1.0);
    gamma[1] = -1.0;
    let e = try_law(gains(gamma, Projection::None)).unwrap_err();
    assert!(e.to_string().contains("gamma[1]"), "{e}");
    // A box that excludes the start (every parameter at least twice the nominal).
    let far = Projection::scaled_box(&pi0, 2.0, 3.0, 0.0);
    let e = try_law(gains(DVector::repeat(p, 1.0), far)).unwrap_err();
    assert!(e.to_string().contains("outside"), "{e}");
}

/// The largest tracking error |y - y_m| over the last 2 s of 8 s of the loop on case `c`: in
/// the continuous form (`period` None, RK4 steps of 0.5 ms) or sampled at `period` with the
/// discrete update of the adaptation ([`AdaptiveLaw::discrete_step`], at the new reading,
/// before its force) and the force held between samples (the plant integrated in steps of at
/// most 0.5 ms). `None` if the loop diverges.
fn late_error(c: &Case, period: Option<f64>) -> Option<f64> {
    let (mut lp, mut x, _) = setup(c, 1.0, false, false);
    let (duration, late) = (8.0, 6.0);
    let t_step = period.unwrap_or(5e-4);
    let n = (t_step / 5e-4).ceil() as usize;
    let h = t_step / n as f64;
    let mut worst: f64 = 0.0;
    let samples = (duration / t_step).round() as usize;
    for k in 0..samples {
        let t = k as f64 * t_step;
        if let Some(p) = period {
            let (sl, st) = lp.sliding(t, &x)?;
            let mut rate = vec![0.0; lp.law.n_params()];
            lp.law.force_and_rate(&st, &sl, &x[6..], &mut rate).ok()?;
            lp.law.discrete_step(&st, &mut x[6..], &rate, p);
            lp.hold = Some(lp.law.force_and_rate(&st, &sl, &x[6..], &mut rate).ok()?);
        }
        for j in 0..n {
            x = lp.rk4(t + j as f64 * h, &x, h)?;
        }
        if t + t_step >= late {
            let (sl, _) = lp.sliding(t + t_step, &x)?;
            worst = worst.max(sl.e.norm());
        }
    }
    Some(worst)
}

#[test]
fn the_sampled_adaptation_is_stable_at_1_ms_and_at_35_ms() {
    for c in &CASES[..2] {
        let continuous = late_error(c, None).expect("the continuous loop diverged");
        let at_1ms = late_error(c, Some(1e-3)).expect("the 1 ms loop diverged");
        let at_35ms = late_error(c, Some(35e-3)).expect("the 35 ms loop diverged");
        // Measured: 9.67e-3, 9.66e-3, 9.45e-3 (two-link); 7.64e-4, 7.66e-4, 3.17e-3 (Zebra Zero).
        assert!(
            at_1ms <= 1.5 * continuous,
            "{}: {at_1ms:e} vs {continuous:e}",
            c.robot
        );
        assert!(
            at_35ms <= 5.0 * continuous,
            "{}: {at_35ms:e} at 35 ms",
            c.robot
        );
    }
}

#[test]
fn on_a_persistently_exciting_curve_the_estimates_converge_to_the_plants_base_parameters() {
    // The two-link arm only: on the Zebra Zero the same curve and Gamma move the estimate
    // from 0.739 to 0.714 of the plant's in 60 s (measured; its six base parameters include
    // gravity's, which a small curve in a vertical plane barely excites).
    for c in &CASES[..1] {
        let (mut lp, mut x, pi_true) = setup(c, 1.0, false, false);
        lp.second = 0.02;
        let pi0: Vec<f64> = x[6..].to_vec();
        let dt = 1e-3;
        let distance = |x: &[f64]| {
            (0..pi_true.len())
                .map(|i| (x[6 + i] - pi_true[i]).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        let start = distance(&x);
        let mut mid = f64::NAN;
        for k in 0..60_000 {
            x = lp.rk4(k as f64 * dt, &x, dt).expect("the loop diverged");
            if k == 29_999 {
                mid = distance(&x);
            }
        }
        let end = distance(&x);
        // Measured: 0.497 -> 0.097 at 60 s (two-link); still falling between 30 and 60 s.
        assert!(
            end < 0.25 * start && end < 0.9 * mid,
            "{}: |pi-hat - pi| {start:e} -> {mid:e} -> {end:e}",
            c.robot
        );
        assert!(pi0 != x[6..], "{}: the estimates did not move", c.robot);
    }
}
