//! A frame for what it is (issue 35, items 3 and 4), through the `Controller` interface and in
//! the sampled Zebra Zero cascade: latency compensation predicts the image point from a frame's
//! capture stamp exactly when theta-hat is theta^*, the gate drops and counts a wrong
//! detection, the stale-frame watchdog holds the arm (the command the hold's formula gives with
//! the paper's printed M(q)), and a 2 s blackout in the middle of the Zebra Zero run is held and
//! recovered from.

use iivs::control::{
    CascadeController, CascadeOptions, Command, Controller, Desired, DesiredTrajectory,
    FrameOptions, Measurement, PaperReference,
};
use iivs::nalgebra::{Matrix2, Vector2, Vector4};
use iivs::sim::{simulate, RunControl, Scenario, SimOutcome, Status, Verdict};
use iivs::task::{PlanarTask, PlanarTaskSpec};
use iivs::Model;

mod common;
use common::paper_two_link::m_and_cqd;

/// The camera of the Controller-level tests: y_c = K_p y + y_c0.
fn kp() -> Matrix2<f64> {
    Matrix2::new(0.8776, 0.4794, -0.2397, 0.4388)
}
const YC0: [f64; 2] = [0.05, -0.02];

fn two_link() -> PlanarTask {
    let model = Model::from_urdf_file(common::robot_path("two_link_planar")).unwrap();
    PlanarTask::new(&model, &PlanarTaskSpec::new("ee", ["joint1", "joint2"])).unwrap()
}

/// A cascade at 1 ms whose theta-hat is theta^* = vec(-K_p^-1) and does not adapt, with `frames`.
fn controller(frames: FrameOptions) -> CascadeController {
    let th = -kp().try_inverse().unwrap();
    let mut o = CascadeOptions {
        period: Some(1e-3),
        ..CascadeOptions::paper_section_v()
    };
    o.servo.theta_hat0 = Vector4::new(th[(0, 0)], th[(0, 1)], th[(1, 0)], th[(1, 1)]);
    o.servo.adaptation = false;
    let desired: Desired = DesiredTrajectory::new(PaperReference::paper_section_v()).boxed();
    let mut c = CascadeController::from_task(two_link(), desired, o).unwrap();
    c.set_frame_options(frames).unwrap();
    c
}

/// The joints' motion of the tests.
fn q_at(t: f64) -> (Vector2<f64>, Vector2<f64>) {
    let q = Vector2::new(0.19 + 0.3 * (2.0 * t).sin(), 1.67 + 0.2 * (3.0 * t).cos());
    let qd = Vector2::new(0.6 * (2.0 * t).cos(), -0.6 * (3.0 * t).sin());
    (q, qd)
}

/// The true image point at time t.
fn image(task: &PlanarTask, t: f64) -> Vector2<f64> {
    let mut ws = task.workspace();
    kp() * task.position(&mut ws, &q_at(t).0).unwrap() + Vector2::from(YC0)
}

/// Runs the controller 1 s at 1 ms with frames captured every 33 ms delivered 100 ms late, and
/// returns per tick (the image point the law used, the true image point now, the held frame).
fn late_frames(c: &mut CascadeController) -> Vec<(Vector2<f64>, Vector2<f64>, Vector2<f64>)> {
    let task = two_link();
    let reading = |k: usize| {
        let t = k as f64 * 1e-3;
        let (q, qd) = q_at(t);
        Measurement::joints(t, q, qd)
    };
    c.reset(&reading(0).with_frame(image(&task, 0.0), 0.0))
        .unwrap();
    let mut held = image(&task, 0.0);
    let mut out = Vec::new();
    for k in 1..=1000 {
        let mut m = reading(k);
        // The capture at tick n (n a multiple of 33) is delivered at tick n + 100.
        if k >= 100 && (k - 100) % 33 == 0 {
            let stamp = (k - 100) as f64 * 1e-3;
            held = image(&task, stamp);
            m = m.with_frame(held, stamp);
        }
        c.update(&m).unwrap();
        out.push((c.diagnostics().y_c, image(&task, m.t), held));
    }
    out
}

#[test]
fn latency_compensation_predicts_a_late_frame_to_the_present_exactly_at_theta_star() {
    let on = late_frames(&mut controller(FrameOptions {
        latency_compensation: true,
        ..FrameOptions::default()
    }));
    // K-hat_p = K_p and the nominal kinematics are the plant's: y_c(stamp) + K_p (y(q(t)) -
    // y(q(stamp))) is the image point now (the stamps fall on readings: no interpolation).
    for (used, truth, _) in &on {
        assert!((used - truth).norm() < 1e-12, "{used} vs {truth}");
    }
    // Without it the law holds the late frame, 100 to 133 ms old.
    let off = late_frames(&mut controller(FrameOptions::default()));
    let mut worst: f64 = 0.0;
    for (used, truth, held) in &off {
        assert_eq!(used, held);
        worst = worst.max((used - truth).norm());
    }
    assert!(worst > 0.005, "the motion moves the image by {worst}");
}

#[test]
fn a_frame_beyond_the_gate_is_dropped_and_counted() {
    let task = two_link();
    let mut c = controller(FrameOptions {
        gate: 0.02,
        ..FrameOptions::default()
    });
    let (q, qd) = q_at(0.0);
    c.reset(&Measurement::joints(0.0, q, qd).with_frame(image(&task, 0.0), 0.0))
        .unwrap();
    let signal = |c: &CascadeController, name: &str| {
        let names = c.signals();
        let mut v = vec![0.0; names.len()];
        c.signal_values(&mut v).unwrap();
        v[names.iter().position(|s| s.name == name).unwrap()]
    };
    for k in 1..=60 {
        let t = k as f64 * 1e-3;
        let (q, qd) = q_at(t);
        let truth = image(&task, t);
        // Every 10th tick a frame; the one at 30 ms is a reflection 0.1 image units off.
        let m = Measurement::joints(t, q, qd);
        let m = match k {
            30 => m.with_frame(truth + Vector2::new(0.1, 0.0), t),
            k if k % 10 == 0 => m.with_frame(truth, t),
            _ => m,
        };
        c.update(&m).unwrap();
        let used = c.diagnostics().y_c;
        if (30..40).contains(&k) {
            // The frame of 20 ms is held: the reflection never reaches the law.
            assert_eq!(used, image(&task, 0.02), "t = {t}");
        }
        if k == 40 {
            assert_eq!(used, truth);
        }
    }
    assert_eq!(c.diagnostics().outliers, 1);
    assert_eq!(signal(&c, "outlier_frames"), 1.0);
}

#[test]
fn the_watchdog_holds_the_arm_after_max_frame_age_and_resumes_on_the_next_frame() {
    let task = two_link();
    let (w, age) = (8.0, 0.05);
    let mut c = controller(FrameOptions {
        max_frame_age: age,
        hold_bandwidth: w,
        ..FrameOptions::default()
    });
    let (q0, qd0) = q_at(0.0);
    c.reset(&Measurement::joints(0.0, q0, qd0).with_frame(image(&task, 0.0), 0.0))
        .unwrap();
    let mut q_h = None;
    for k in 1..=200 {
        let t = k as f64 * 1e-3;
        let (q, qd) = q_at(t);
        // Frames every 10 ms up to 20 ms, then none until 150 ms.
        let m = Measurement::joints(t, q, qd);
        let m = if (k <= 20 || k >= 150) && k % 10 == 0 {
            m.with_frame(image(&task, t), t)
        } else {
            m
        };
        let cmd = c.update(&m).unwrap();
        let engaged = c.diagnostics().watchdog;
        // The last frame at 20 ms: 70 ms is its age 0.05 (not beyond), 71 ms is.
        assert_eq!(engaged, (71..150).contains(&k), "t = {t}");
        if k == 71 {
            q_h = Some(q);
        }
        if engaged {
            // The paper's arm is horizontal (no gravity): tau = diag(M(q)) (w^2 (q_h - q) - 2 w qd)
            // with the printed M.
            let (m_paper, _) = m_and_cqd(&q, &qd);
            let a = (q_h.unwrap() - q) * (w * w) - qd * (2.0 * w);
            let expected = Vector2::new(m_paper[(0, 0)] * a.x, m_paper[(1, 1)] * a.y);
            let Command::Torque(tau) = cmd else {
                panic!("a torque command")
            };
            assert!(
                (tau - expected).norm() < 1e-9 * (1.0 + expected.norm()),
                "{tau} vs {expected}"
            );
            assert!((c.diagnostics().frame_age - (t - 0.02)).abs() < 1e-12);
        }
        if k == 150 {
            // Resumed from the new frame: y*_c = y_c, the image error restarts at zero.
            assert!(
                c.diagnostics().e_c.norm() < 1e-12,
                "{}",
                c.diagnostics().e_c
            );
        }
    }
}

fn zebra(sets: &[&str]) -> SimOutcome {
    let text =
        std::fs::read_to_string(common::repo_path("scenarios/zebra_zero_cascade.toml")).unwrap();
    let mut all = vec![
        "sim.mode=\"sampled\"",
        "robust.smoothing=\"implicit\"",
        "sensor.frame_rate=30",
    ];
    all.extend_from_slice(sets);
    let sets: Vec<String> = all.iter().map(|s| s.to_string()).collect();
    let s = Scenario::parse(&text, "zebra", &sets).unwrap();
    simulate(&s, &RunControl::default()).unwrap()
}

fn col(o: &SimOutcome, name: &str) -> Vec<f64> {
    o.records.column(name).unwrap().to_vec()
}

/// The largest |e_c| (true) over the rows with t in [a, b].
fn max_ec(o: &SimOutcome, a: f64, b: f64) -> f64 {
    let (t, e1, e2) = (col(o, "t"), col(o, "ec1"), col(o, "ec2"));
    (0..t.len())
        .filter(|&k| t[k] >= a && t[k] <= b)
        .map(|k| e1[k].hypot(e2[k]))
        .fold(0.0, f64::max)
}

/// The done-criterion of issue 35 item 4: a 2 s blackout from 5 s in the sampled Zebra Zero
/// cascade at 30 frames/s. The watchdog engages within max_frame_age of the last frame
/// (default 5 frame periods: 0.1667 s), no joint moves more than 0.15 rad while it holds (the
/// hold's stiffness w^2 M-hat against the plant's 20 % more gravity), the run tracks again
/// within 5 s of the blackout's end as the fault-free run does; without the watchdog the
/// same blackout ends the run at a joint limit.
#[test]
fn a_two_second_blackout_is_held_by_the_watchdog_and_tracking_returns() {
    let dark = zebra(&["sim.duration=14", "faults.blackouts=[[5.0, 7.0]]"]);
    assert_eq!(
        dark.summary.status,
        Status::Completed,
        "{:?}",
        dark.summary.message
    );
    let events = &dark.summary.watchdog;
    assert_eq!(events.len(), 1, "{events:?}");
    let last_frame = 149.0 / 30.0; // the last capture before 5 s
    let max_age = 5.0 / 30.0;
    let engaged = events[0].engaged;
    assert!(
        engaged > last_frame + max_age && engaged <= last_frame + max_age + 1e-3 + 1e-9,
        "engaged at {engaged}"
    );
    // The first frame of 7 s resumes it (frames at n / 30 s, 7 s = 210 / 30).
    let resumed = events[0].resumed.expect("resumed");
    assert!((resumed - 7.0).abs() < 1e-9, "resumed at {resumed}");
    // The joints while held.
    let (t, q1, q2) = (col(&dark, "t"), col(&dark, "q1"), col(&dark, "q2"));
    let held: Vec<usize> = (0..t.len())
        .filter(|&k| t[k] >= engaged && t[k] <= resumed)
        .collect();
    let k0 = held[0];
    let moved = held
        .iter()
        .map(|&k| (q1[k] - q1[k0]).abs().max((q2[k] - q2[k0]).abs()))
        .fold(0.0, f64::max);
    assert!(moved < 0.15, "a joint moved {moved} rad while held");
    // Tracking returns within 5 s of the blackout's end, as close as the fault-free run's.
    let base = zebra(&["sim.duration=14"]);
    let (after, clean) = (max_ec(&dark, 12.0, 14.0), max_ec(&base, 12.0, 14.0));
    assert!(after < 1.2 * clean + 1e-4, "{after} vs {clean}");
    assert!(after < dark.summary.tracking_tolerance);
    assert_eq!(dark.summary.verdict, Verdict::Tracked);
    // The watchdog-free controller takes the stale frame at face value through the blackout.
    let blind = zebra(&[
        "sim.duration=14",
        "faults.blackouts=[[5.0, 7.0]]",
        "servo.max_frame_age=inf",
    ]);
    assert!(blind.summary.watchdog.is_empty());
    assert_ne!(
        blind.summary.verdict,
        Verdict::Tracked,
        "{:?}",
        blind.summary.status
    );
}

/// Latency compensation on the sampled Zebra Zero cascade at 30 frames/s: at 200 ms the
/// uncompensated law fails (singular here), the compensated one tracks; at 100 ms both track,
/// the compensated residual below half the uncompensated one.
#[test]
fn latency_compensation_keeps_the_zebra_zero_tracking_where_the_late_frames_fail() {
    let run = |latency: &str, on: bool| {
        let l = format!("sensor.latency={latency}");
        let c = format!("servo.latency_compensation={on}");
        zebra(&["sim.duration=20", &l, &c]).summary
    };
    let (late, compensated) = (run("0.2", false), run("0.2", true));
    assert_ne!(late.verdict, Verdict::Tracked, "{:?}", late.status);
    assert_eq!(
        compensated.verdict,
        Verdict::Tracked,
        "{:?}",
        compensated.message
    );
    let (late, compensated) = (run("0.1", false), run("0.1", true));
    assert_eq!(late.verdict, Verdict::Tracked);
    assert!(
        compensated.max_ec_norm_last_quarter < 0.5 * late.max_ec_norm_last_quarter,
        "{} vs {}",
        compensated.max_ec_norm_last_quarter,
        late.max_ec_norm_last_quarter
    );
}

#[test]
fn the_frame_keys_are_checked_and_refused_in_the_continuous_mode() {
    let parse = |sets: &[&str]| {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        Scenario::parse(iivs::sim::DEFAULT_SCENARIO, "t", &sets).map_err(|e| e.to_string())
    };
    for key in [
        "servo.latency_compensation=true",
        "servo.frame_gate=0.1",
        "servo.max_frame_age=0.2",
    ] {
        let e = parse(&[key]).unwrap_err();
        let name = key.split('=').next().unwrap();
        assert!(e.contains(name) && e.contains("sampled"), "{e}");
    }
    for (key, name) in [
        ("servo.frame_gate=0", "servo.frame_gate"),
        ("servo.frame_gate=nan", "servo.frame_gate"),
        ("servo.max_frame_age=-1", "servo.max_frame_age"),
    ] {
        let e = parse(&["sim.mode=\"sampled\"", key]).unwrap_err();
        assert!(e.contains(name), "{e}");
    }
    let s = parse(&["sim.mode=\"sampled\"", "sim.camera_period=0.04"]).unwrap();
    // Five frame periods (0.2 s) beyond the latency.
    assert!((s.frame_options().max_frame_age - 0.2).abs() < 1e-12);
    let s = parse(&["sim.mode=\"sampled\""]).unwrap();
    assert_eq!(s.frame_options().max_frame_age, 0.1);
    assert!(parse(&[])
        .unwrap()
        .frame_options()
        .max_frame_age
        .is_infinite());
}
