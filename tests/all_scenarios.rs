//! Every scenario shipped in scenarios/ runs (for 2 s) with bounded signals and a decreasing
//! error, so that no scenario can rot; and scenarios that cannot run stop before simulating.

use std::path::{Path, PathBuf};

use iivs::sim::scenario::AnyScenario;
use iivs::sim::{simulate, simulate_redundant, RedundantPlan, Rows, RunControl, Scenario, Status};

fn scenario_files() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("scenarios/ exists")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
}

/// What the tests below read of a run of either path.
struct AnyRun {
    status: Status,
    message: Option<String>,
    verdict: iivs::sim::Verdict,
    t_end: f64,
    records: iivs::sim::Records,
}

/// Runs the scenario at `path` with `sets` on its path: two joints through `simulate`, three or
/// more through the k-joint plan (issue 37).
fn run_any(path: &Path, sets: &[String]) -> AnyRun {
    let what = path.display();
    match AnyScenario::load(Some(path), sets).unwrap_or_else(|e| panic!("{what}: {e}")) {
        AnyScenario::Planar(s) => {
            let out =
                simulate(&s, &RunControl::default()).unwrap_or_else(|e| panic!("{what}: {e}"));
            let sum = out.summary;
            AnyRun {
                status: sum.status,
                message: sum.message,
                verdict: sum.verdict,
                t_end: sum.t_end,
                records: out.records,
            }
        }
        AnyScenario::Redundant(r) => {
            let plan = RedundantPlan::new(&r).unwrap_or_else(|e| panic!("{what}: {e}"));
            let out = simulate_redundant(&plan, &RunControl::default(), Rows::in_memory())
                .unwrap_or_else(|e| panic!("{what}: {e}"));
            let sum = out.summary;
            AnyRun {
                status: sum.status,
                message: sum.message,
                verdict: sum.verdict,
                t_end: sum.t_end,
                records: out.records,
            }
        }
    }
}

fn load(name: &str, sets: &[&str]) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(name);
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scenario::from_file(&path, &sets).unwrap()
}

#[test]
fn every_scenario_runs_bounded_with_decreasing_error() {
    let files = scenario_files();
    assert!(files.len() >= 4, "scenarios found: {files:?}");
    for path in files {
        // 5 s: long enough for the transient of a start on the desired curve (the error first
        // grows while theta-hat(0) is off, then falls), short enough for CI.
        let out = run_any(&path, &["sim.duration=5".into()]);
        let sum = &out;
        assert_eq!(
            sum.status,
            Status::Completed,
            "{}: {:?}",
            path.display(),
            sum.message
        );
        let r = &out.records;
        assert!(r.len() > 100, "{}: {} rows", path.display(), r.len());
        for row in &r.rows {
            assert!(
                row.iter().all(|x| x.is_finite()),
                "{}: non-finite row {row:?}",
                path.display()
            );
        }
        let (t, e1, e2) = (
            r.column("t").unwrap(),
            r.column("ec1").unwrap(),
            r.column("ec2").unwrap(),
        );
        let e: Vec<f64> = e1.iter().zip(&e2).map(|(a, b)| a.hypot(*b)).collect();
        let peak = e.iter().copied().fold(0.0, f64::max);
        let t_end = *t.last().unwrap();
        let last = t
            .iter()
            .zip(&e)
            .filter(|(t, _)| **t >= 0.75 * t_end)
            .map(|(_, e)| *e)
            .fold(0.0, f64::max);
        assert_ne!(
            sum.verdict,
            iivs::sim::Verdict::Failed,
            "{}",
            path.display()
        );
        assert!(
            last < 0.5 * peak.max(e[0]),
            "{}: |e_c| over the last quarter {last} vs peak {peak}",
            path.display()
        );
    }
}

#[test]
fn a_joint_pair_that_is_not_planar_projectable_stops_before_simulating() {
    let s = load(
        "ur5_planar.toml",
        &[
            r#"robot.active_joints=["shoulder_pan_joint", "shoulder_lift_joint"]"#,
            "robot.q0=[0.3, -1.0]",
        ],
    );
    let err = match simulate(&s, &RunControl::default()) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("simulated a non-planar pair"),
    };
    assert!(err.contains("not planar-projectable"), "{err}");
    assert!(err.starts_with("robot"), "{err}");
}

#[test]
fn experiment_settings_are_validated_by_key() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/zebra_zero_section6.toml");
    for (set, key) in [
        ("experiment.servo_period=0", "experiment.servo_period"),
        ("experiment.servo_period=0.1", "experiment.servo_period"),
        ("experiment.backlash=[-0.01, 0]", "experiment.backlash[0]"),
        (
            "experiment.velocity_gain=[10, 0]",
            "experiment.velocity_gain[1]",
        ),
        ("experiment.quantization=-1", "experiment.quantization"),
        ("camera.pinhole.distance=0", "camera.pinhole.distance"),
        ("camera.yc0=[1, 2]", "camera.yc0"),
        ("servo.form=cascade", "servo.form"),
    ] {
        let err = Scenario::from_file(&path, &[set.to_string()]).unwrap_err();
        assert!(err.to_string().starts_with(key), "{set}: {err}");
    }
    let err = Scenario::from_file(&path, &["experiment.colour=1".into()]).unwrap_err();
    assert!(err.to_string().contains("colour"), "{err}");
}

#[test]
fn backlash_makes_the_pixel_error_larger() {
    let run = |b: f64| {
        let s = load(
            "zebra_zero_section6.toml",
            &["sim.duration=8", &format!("experiment.backlash=[{b}, {b}]")],
        );
        let out = simulate(&s, &RunControl::default()).unwrap();
        assert_eq!(out.summary.status, Status::Completed);
        out.summary.max_ec_norm_last_quarter
    };
    let (clean, play) = (run(0.0), run(0.04));
    assert!(play > clean, "backlash {play} px vs none {clean} px");
}

/// `iivs check`, `iivs bounds` and `iivs simulate` on every shipped scenario: no panic (a
/// panic exits with 101), and each either succeeds or says why in one `iivs: error:` line.
#[test]
fn the_cli_commands_run_on_every_scenario() {
    let out_dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("all_scenarios_cli");
    for path in scenario_files() {
        let p = path.display().to_string();
        let out = out_dir.join(path.file_stem().unwrap());
        let runs: [Vec<String>; 3] = [
            vec!["check".into(), p.clone()],
            vec!["bounds".into(), p.clone(), "--grid".into(), "9".into()],
            vec![
                "simulate".into(),
                p.clone(),
                "--set".into(),
                "sim.duration=0.5".into(),
                "--no-figures".into(),
                "--out".into(),
                out.display().to_string(),
            ],
        ];
        for args in runs {
            let o = std::process::Command::new(env!("CARGO_BIN_EXE_iivs"))
                .args(&args)
                .output()
                .unwrap();
            let stderr = String::from_utf8_lossy(&o.stderr);
            assert!(
                o.status.code() == Some(0)
                    || (o.status.code() == Some(1) && stderr.contains("iivs: error:")),
                "iivs {args:?}: exit {:?}\n{stderr}",
                o.status.code()
            );
            assert!(!stderr.contains("panicked"), "iivs {args:?}: {stderr}");
        }
    }
}

/// Every scenario's run ends at `sim.duration`, its last row there: the Section VI experiment
/// shortens the servo step that would pass it (its 35 ms visual period does not divide 0.5 s or
/// 1.01 s, and divides 0.07 s), the other drivers stop on their grids.
#[test]
fn every_run_ends_at_its_duration() {
    for path in scenario_files() {
        for duration in ["0.5", "1.01", "0.07"] {
            let set = format!("sim.duration={duration}");
            let out = run_any(&path, &[set]);
            let t = out.records.column("t").unwrap();
            let d: f64 = duration.parse().unwrap();
            let what = format!("{} at {duration}", path.display());
            assert_eq!(out.status, Status::Completed, "{what}");
            assert!((out.t_end - d).abs() <= 1e-9, "{what}: {}", out.t_end);
            assert!((t.last().unwrap() - d).abs() <= 1e-9, "{what}: {t:?}");
        }
    }
}
