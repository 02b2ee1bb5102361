//! Every run ends in bounded time and memory, and its status tells the truth (issue 13): one
//! test per class of defect, through the binary where the behaviour is the binary's.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::iivs;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use iivs::sim::{simulate, RunControl, Scenario, Status, Verdict, DEFAULT_SCENARIO};

fn tmp(name: &str) -> PathBuf {
    common::scratch_dir("reliability", name)
}

fn scenario(sets: &[&str]) -> Result<Scenario, String> {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scenario::parse(DEFAULT_SCENARIO, "test", &sets).map_err(|e| e.to_string())
}

#[test]
fn a_missing_urdf_path_is_an_error_naming_it_never_a_built_in_substitute() {
    let o = iivs()
        .args([
            "simulate",
            "--set",
            "robot.urdf=\"/typo/dir/zebra_zero.urdf\"",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("robot.urdf") && err.contains("/typo/dir/zebra_zero.urdf"),
        "{err}"
    );
    // The summary records the file actually used and its fingerprint.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let file = root.join("scenarios/ur5_planar.toml");
    let s = Scenario::from_file(&file, &["sim.duration=0.2".into()]).unwrap();
    let sum = simulate(&s, &RunControl::default()).unwrap().summary;
    let urdf = std::fs::canonicalize(root.join("robots/ur5.urdf")).unwrap();
    assert_eq!(sum.model_files.urdf, urdf.display().to_string());
    let text = std::fs::read_to_string(&urdf).unwrap();
    assert_eq!(sum.model_files.urdf_fnv1a64, iivs::files::fnv1a64(&text));
}

/// Sends SIGINT to `child` 1.5 s after it started and waits for it (at most 5 s, or the test
/// fails): its exit status and the moment the signal was sent.
fn ctrl_c_after_1_5_s(child: &mut std::process::Child) -> (std::process::ExitStatus, Instant) {
    std::thread::sleep(Duration::from_millis(1500));
    let sent = Instant::now();
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(
            sent.elapsed() < Duration::from_secs(5),
            "still running 5 s after Ctrl-C"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    (status, sent)
}

#[test]
fn the_first_ctrl_c_ends_a_stiff_run_within_a_second_with_its_rows() {
    // epsilon = 1e-10 makes rho/epsilon about 1e13: the integrator crawls. One SIGINT ends it.
    let out = tmp("ctrl_c");
    let mut child = iivs()
        .args([
            "simulate",
            "--set",
            "robust.epsilon=1e-10",
            "--no-figures",
            "--out",
        ])
        .arg(&out)
        .spawn()
        .unwrap();
    let (status, sent) = ctrl_c_after_1_5_s(&mut child);
    assert!(
        sent.elapsed() < Duration::from_secs(2),
        "{:?}",
        sent.elapsed()
    );
    assert_eq!(status.code(), Some(1));
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("\"status\": \"interrupted\""), "{summary}");
    assert!(out.join("trajectory.csv").exists());
}

#[test]
fn a_run_that_cannot_progress_stops_stalled_and_cancellation_is_checked_inside_steps() {
    let s = scenario(&["sim.max_evaluations=2000"]).unwrap();
    let sum = simulate(&s, &RunControl::default()).unwrap().summary;
    assert_eq!(sum.status, Status::Stalled, "{:?}", sum.message);
    assert_eq!(sum.verdict, Verdict::Failed);
    assert!(sum.message.unwrap().contains("sim.max_evaluations"));
    // A flag set before the run: it stops at the first evaluation, not the first output row.
    let cancel = AtomicBool::new(true);
    let control = RunControl {
        cancel: Some(&cancel),
        ..RunControl::default()
    };
    let s = scenario(&["robust.epsilon=1e-10"]).unwrap();
    let started = Instant::now();
    let sum = simulate(&s, &control).unwrap().summary;
    assert_eq!(sum.status, Status::Interrupted);
    assert!(started.elapsed() < Duration::from_secs(2));
    cancel.store(false, Ordering::Relaxed);
}

#[test]
fn inputs_whose_cost_is_absurd_are_refused_with_the_number_and_the_limit() {
    for (set, key) in [
        ("sim.output_rate=1e7", "sim.output_rate"),
        ("sim.max_step=1e-12", "sim.max_step"),
        (
            "robust.rho={form=\"derived\",grid=100000}",
            "robust.rho.grid",
        ),
        ("sim.duration=1e-9", "sim.output_rate"),
    ] {
        let e = scenario(&[set])
            .err()
            .unwrap_or_else(|| panic!("{set} accepted"));
        assert!(e.contains(key) && e.contains("e"), "{set}: {e}");
    }
    let e = scenario(&["sim.mode=\"sampled\"", "sim.control_period=1e-12"]).unwrap_err();
    assert!(e.contains("controller ticks") && e.contains("1e8"), "{e}");
    // Input files are read with a size limit: /dev/zero is refused, not read forever.
    if Path::new("/dev/zero").exists() {
        let o = iivs().args(["simulate", "/dev/zero"]).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(err.contains("/dev/zero") && err.contains("MiB"), "{err}");
    }
}

#[test]
fn sampled_rows_lie_on_the_output_grid_and_end_at_the_duration() {
    // A period that does not divide the output period is refused ...
    let e = scenario(&["sim.mode=\"sampled\"", "sim.control_period=0.3"]).unwrap_err();
    assert!(
        e.contains("sim.control_period") || e.contains("sim.output_rate"),
        "{e}"
    );
    // ... and an accepted one writes rows on the grid, strictly increasing, to the end.
    let s = scenario(&[
        "sim.mode=\"sampled\"",
        "robust.smoothing=\"implicit\"",
        "sim.control_period=2e-3",
        "sim.output_rate=50",
        "sim.duration=30",
    ])
    .unwrap();
    let out = simulate(&s, &RunControl::default()).unwrap();
    let t = out.records.column("t").unwrap();
    assert_eq!(t.len(), 1501);
    for (k, tk) in t.iter().enumerate() {
        assert!((tk - k as f64 / 50.0).abs() < 1e-9, "row {k} at t = {tk}");
    }
    assert_eq!(*t.last().unwrap(), 30.0);
}

#[test]
fn the_verdict_says_whether_a_run_tracked() {
    let quick = ["sim.duration=20"];
    let ok = simulate(&scenario(&quick).unwrap(), &RunControl::default())
        .unwrap()
        .summary;
    assert_eq!(
        (ok.status, ok.verdict),
        (Status::Completed, Verdict::Tracked)
    );
    assert!(ok.max_ec_norm_last_quarter <= ok.tracking_tolerance);
    // The same run against a tolerance it does not meet: completed, but not tracking.
    let strict = simulate(
        &scenario(&["sim.duration=20", "sim.tracking_tolerance=1e-6"]).unwrap(),
        &RunControl::default(),
    )
    .unwrap()
    .summary;
    assert_eq!(
        (strict.status, strict.verdict),
        (Status::Completed, Verdict::NotTracking)
    );
    // A run that stops early reports its last quarter, not zero.
    let early = simulate(
        &scenario(&["sim.max_evaluations=20000"]).unwrap(),
        &RunControl::default(),
    )
    .unwrap()
    .summary;
    assert_eq!(early.status, Status::Stalled);
    assert!(early.t_end < 0.75 * early.duration);
    assert!(early.max_ec_norm_last_quarter > 0.0, "{early:?}");
}

#[test]
fn a_fixed_target_is_tracked_once_the_error_has_fallen_a_thousandfold() {
    // r(t) constant: the desired curve has no extent, so the tolerance comes from the error.
    let fixed = ["reference.w_r=0", "reference.sigma=0", "sim.duration=10"];
    let s = simulate(&scenario(&fixed).unwrap(), &RunControl::default())
        .unwrap()
        .summary;
    assert_eq!(
        (s.status, s.verdict),
        (Status::Completed, Verdict::Tracked),
        "{s:?}"
    );
    let thousandth = 1e-3 * s.peak_ec_norm;
    assert!(
        (s.tracking_tolerance - thousandth).abs() <= 1e-12 * thousandth,
        "{s:?}"
    );
    assert!(s.max_ec_norm_last_quarter <= s.tracking_tolerance, "{s:?}");
}

#[test]
fn the_divergence_limit_scales_with_the_curve_and_the_start_error_not_the_image_origin() {
    use iivs::sim::closed_loop::Signals;
    use iivs::sim::log::RunLog;
    use nalgebra::Vector2;
    // In pixels: the image at (320, 240) px, 10 px off the curve. The default limit is 1000
    // times the larger of the curve's extent (Section V's 0.08) and |e_c(0)| = 10 px: 1e4 px,
    // wherever the image origin is (it was 1000 |y_c(0)|, 4e5 px here).
    let plan = iivs::sim::Plan::new(&scenario(&[]).unwrap()).unwrap();
    let mut log = RunLog::new(
        iivs::sim::columns::Layout::fixed(0, false),
        &plan,
        Instant::now(),
        iivs::sim::Rows::in_memory(),
    )
    .unwrap();
    let sig = |e: f64| Signals {
        y_c: Vector2::new(320.0, 240.0),
        ystar_c: Vector2::new(320.0 - e, 240.0),
        e_c: Vector2::new(e, 0.0),
        ..Signals::default()
    };
    log.push(vec![0.0], 0.0, &sig(10.0));
    log.push(vec![1.0], 1.0, &sig(5e3)); // a fixed limit of 1000 px would stop here
    assert_eq!(log.status, Status::Completed);
    log.push(vec![2.0], 2.0, &sig(5e4));
    assert_eq!(log.status, Status::Diverged);
    assert!(
        log.message.as_ref().unwrap().contains("1.000e4"),
        "{:?}",
        log.message
    );
    // In metres (Section V's 0.04 image units at the start) the same rule gives 40.
    let sum = simulate(
        &scenario(&["sim.duration=1"]).unwrap(),
        &RunControl::default(),
    )
    .unwrap()
    .summary;
    assert_eq!(sum.status, Status::Completed);
}

/// Two runs into one folder (the same `--out` typed twice, a script started twice): the second
/// removed the first's files, its temporary trajectory among them, and the first ended on
/// "trajectory.csv: No such file or directory" after simulating, or the folder mixed the two
/// runs' files. While a run holds its folder, simulate, animate and sweep into it are refused
/// at once, naming it; the first run keeps its files.
#[test]
fn a_folder_in_use_by_a_run_is_refused_to_a_second_and_the_first_keeps_its_files() {
    let out = tmp("in_use");
    let mut first = iivs()
        .args([
            "simulate",
            "--set",
            "robust.epsilon=1e-10",
            "--no-figures",
            "--out",
        ])
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let partial = out.join(format!(".trajectory.csv.partial-{}", first.id()));
    let waited = Instant::now();
    while !partial.exists() {
        assert!(waited.elapsed() < Duration::from_secs(20), "no run started");
        std::thread::sleep(Duration::from_millis(20));
    }
    let sweep_args = [
        "sweep",
        "--vary",
        "camera.phi=[0.1,0.2]",
        "--set",
        "sim.duration=1",
    ];
    let simulate_args = ["simulate", "--set", "sim.duration=1", "--no-figures"];
    for args in [&simulate_args[..], &["animate"][..], &sweep_args[..]] {
        let started = Instant::now();
        let mut c = iivs();
        c.args(args);
        if args[0] == "animate" {
            c.arg(&out);
        } else {
            c.arg("--out").arg(&out);
        }
        let o = c.output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(
            err.contains(&out.display().to_string()) && err.contains("in use"),
            "{args:?}: {err}"
        );
        assert!(o.stdout.is_empty(), "{args:?}");
        assert!(started.elapsed() < Duration::from_secs(5), "{args:?}");
        assert!(partial.exists(), "{args:?} removed the running run's rows");
    }
    let kill = Command::new("kill")
        .args(["-INT", &first.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    assert_eq!(first.wait().unwrap().code(), Some(1));
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("\"status\": \"interrupted\""), "{summary}");
    let ran = std::fs::read_to_string(out.join("scenario.toml")).unwrap();
    assert!(ran.contains("epsilon = 0.0000000001"), "{ran}");
    assert!(out.join("trajectory.csv").exists());
    // Once the run is over the folder is free again.
    let o = iivs()
        .args(simulate_args)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// A trajectory.csv that cannot be written to the end (a full disk; here a file-size limit,
/// `ulimit -f`, which fails the same write calls with EFBIG): the run used to end on
/// "trajectory.csv: an earlier write failed", the cause lost, with no summary.json and the
/// rows written so far deleted. Now summary.json says "output_failed" with the cause and
/// where the rows stop, trajectory.csv keeps the complete rows written before the failure (no
/// partial last line, no temporary file), and the error names the file and the cause.
#[cfg(target_os = "linux")]
#[test]
fn a_trajectory_that_cannot_be_written_leaves_its_complete_rows_and_a_true_summary() {
    let out = tmp("file_size_limit");
    // 64 KiB per file (bash counts ulimit -f in KiB): summary.json and scenario.toml fit, the
    // 20 s of rows (about 1.2 MB) do not. SIGXFSZ ignored, as a full disk sends no signal.
    let script = format!(
        "ulimit -f 64 && trap '' XFSZ && exec '{}' simulate --set sim.duration=20 --no-figures --out '{}'",
        env!("CARGO_BIN_EXE_iivs"),
        out.display()
    );
    let o = Command::new("bash").args(["-c", &script]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("trajectory.csv") && err.contains("File too large"),
        "{err}"
    );
    let summary = std::fs::read_to_string(out.join("summary.json")).expect("summary.json");
    let json: serde_json::Value = serde_json::from_str(&summary).unwrap();
    assert_eq!(json["status"], "output_failed", "{summary}");
    assert_eq!(json["verdict"], "failed", "{summary}");
    let message = json["message"].as_str().unwrap();
    assert!(message.contains("File too large"), "{message}");
    let text = std::fs::read_to_string(out.join("trajectory.csv")).expect("the rows kept");
    assert!(text.ends_with('\n'), "a partial last line");
    let mut lines = text.lines();
    let width = lines.next().unwrap().split(',').count();
    let rows: Vec<&str> = lines.collect();
    assert!(rows.len() > 10 && rows.len() < 2001, "{} rows", rows.len());
    for r in &rows {
        assert_eq!(r.split(',').count(), width, "{r}");
    }
    let t_last = rows.last().unwrap().split(',').next().unwrap();
    assert!(
        message.contains(&format!("t = {t_last}")),
        "{message} ({t_last})"
    );
    // The summary describes the rows on disk (issue 31, class 9), not the 2001 simulated...
    assert_eq!(json["rows"].as_u64(), Some(rows.len() as u64), "{summary}");
    assert_eq!(
        json["t_end"].as_f64(),
        Some(t_last.parse::<f64>().unwrap()),
        "{summary}"
    );
    // ... and the run stopped at the first failed write (its own status, the time it stopped
    // first in the message), within the writer's queue of rows (the failing batch and 4 more
    // queued, then the one being filled: 256 rows each, 0.01 s apart), not at the end.
    assert!(message.starts_with("t = "), "{message}");
    let stopped: f64 = message
        .split("t = ")
        .nth(1)
        .and_then(|m| m.split(' ').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("{message}"));
    let t_last: f64 = t_last.parse().unwrap();
    assert!(
        stopped >= t_last && stopped <= t_last + 6.0 * 256.0 * 0.01 + 1e-9 && stopped < 20.0,
        "{message}"
    );
    let left: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".partial-"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn the_output_directory_is_checked_first_and_holds_one_run() {
    // A file where the directory should be: refused before simulating, naming the path.
    let dir = tmp("output");
    let file = dir.join("not_a_dir");
    std::fs::write(&file, "x").unwrap();
    let started = Instant::now();
    let o = iivs()
        .args(["simulate", "--out"])
        .arg(&file)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains(&file.display().to_string()), "{err}");
    assert!(
        started.elapsed() < Duration::from_secs(5),
        "it simulated first"
    );
    // A directory where the run writes one of its files: refused before simulating too (the
    // rows of a whole run were lost at the end, when trajectory.csv could not be renamed).
    for name in ["trajectory.csv", "summary.json", "fig2.png"] {
        let out = dir.join(format!("taken_{name}"));
        std::fs::create_dir_all(out.join(name)).unwrap();
        let started = Instant::now();
        let o = iivs()
            .args(["simulate", "--set", "sim.duration=20", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(
            err.contains(&out.join(name).display().to_string()) && err.contains("not a file"),
            "{err}"
        );
        assert!(o.stdout.is_empty(), "it simulated first");
        assert!(started.elapsed() < Duration::from_secs(5));
    }
    // An earlier run's figures do not stay beside a new run's data.
    let out = dir.join("run");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("fig1.png"), "old").unwrap();
    std::fs::write(out.join("animation.gif"), "old").unwrap();
    std::fs::write(out.join(".trajectory.csv.partial-1"), "old").unwrap();
    // Files that are not a run's are the user's: they stay (fig*.png once matched these).
    let theirs = [
        "figure_overview.png",
        "fig.png",
        "notes.txt",
        ".notes.partial-3",
    ];
    for name in theirs {
        std::fs::write(out.join(name), "mine").unwrap();
    }
    let o = iivs()
        .args([
            "simulate",
            "--set",
            "sim.duration=0.5",
            "--no-figures",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&o.stdout).contains("removed an earlier run's"));
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let mut expected = ["scenario.toml", "summary.json", "trajectory.csv"].to_vec();
    expected.extend(theirs);
    expected.sort();
    assert_eq!(names, expected);
    // A scenario name is a folder name, never a path.
    for bad in ["../../x", "/abs", "a/b", ".hidden", ""] {
        let e = scenario(&[&format!("name=\"{bad}\"")]).unwrap_err();
        assert!(e.starts_with("name:"), "{bad}: {e}");
    }
}

#[test]
fn joint_position_limits_stop_the_run_or_are_counted() {
    // Driven from q1 = 3.1 rad the arm leaves joint1's [-pi, pi] within a tenth of a second.
    let s = scenario(&["robot.q0=[3.1,1.67]", "sim.duration=20"]).unwrap();
    let sum = simulate(&s, &RunControl::default()).unwrap().summary;
    assert_eq!(sum.status, Status::JointLimit, "{:?}", sum.message);
    assert!(sum.message.unwrap().contains("joint1"));
    assert!(sum.t_end < 1.0);
    // "ignore": the run goes on, and the summary counts the rows outside the limits.
    let s = scenario(&[
        "robot.q0=[3.1,1.67]",
        "sim.duration=2",
        "robot.position_limits=\"ignore\"",
    ])
    .unwrap();
    let sum = simulate(&s, &RunControl::default()).unwrap().summary;
    assert_ne!(sum.status, Status::JointLimit);
    assert!(sum.joint_limit_rows > 0, "{sum:?}");
    // "end_stop": rigid stops hold the joint at pi against torques of 1e9 N m; the controller
    // then folds the arm until the Jacobian is singular, and says so.
    let s = scenario(&[
        "robot.q0=[3.1,1.67]",
        "sim.duration=20",
        "robot.position_limits=\"end_stop\"",
    ])
    .unwrap();
    let out = simulate(&s, &RunControl::default()).unwrap();
    let sum = &out.summary;
    assert_ne!(sum.status, Status::JointLimit);
    assert!(sum.peak_tau > 1e6 && sum.joint_limit_rows > 0, "{sum:?}");
    // In contact the joint follows -2 lambda qd - lambda^2 delta (critically damped), so from an
    // impact at speed v it goes at most v / (lambda e) past the stop (0.02 rad at 20 rad/s).
    let q1 = out.records.column("q1").unwrap();
    let max_q1 = q1.iter().copied().fold(f64::MIN, f64::max);
    let impact = out.records.column("qd1").unwrap();
    let v_max = impact.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let lambda = std::f64::consts::TAU * iivs::sim::closed_loop::EndStop::FREQUENCY_HZ;
    let depth_bound = v_max / (lambda * std::f64::consts::E);
    let depth = max_q1 - std::f64::consts::PI;
    assert!(
        depth > 0.0 && depth < 1.1 * depth_bound,
        "{depth} against {depth_bound}"
    );
    // A start velocity above the URDF's limit is refused.
    let s = scenario(&["robot.qd0=[20,0]"]).unwrap();
    let e = simulate(&s, &RunControl::default())
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("robot.qd0") && e.contains("velocity limit"),
        "{e}"
    );
}

#[test]
fn urdfs_that_must_be_refused_are_refused_and_a_huge_axis_is_a_direction() {
    // 30 000 nested elements: a clear error, not a stack overflow.
    let deep = format!(
        "<robot name=\"r\">{}{}</robot>",
        "<a>".repeat(30_000),
        "</a>".repeat(30_000)
    );
    let e = iivs::Model::from_urdf_str(&deep).unwrap_err().to_string();
    assert!(e.contains("nest"), "{e}");
    // A root element other than <robot>.
    let e = iivs::Model::from_urdf_str(
        "<?xml version=\"1.0\"?><robit name=\"r\"><link name=\"a\"/></robit>",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("<robit>"), "{e}");
    // An axis of 1e308 components is a direction, not a zero vector.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/two_link_planar.urdf");
    let text = std::fs::read_to_string(path).unwrap();
    let huge = text.replacen("<axis xyz=\"0 0 1\"/>", "<axis xyz=\"0 0 1e308\"/>", 1);
    assert_ne!(huge, text);
    let a = iivs::Model::from_urdf_str(&text).unwrap();
    let b = iivs::Model::from_urdf_str(&huge).unwrap();
    assert_eq!(a.joints[0].axis(), b.joints[0].axis());
}

#[test]
fn dynamics_refuses_non_finite_results_and_oversized_requests() {
    let root = env!("CARGO_MANIFEST_DIR");
    let dir = tmp("dynamics");
    let samples: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(format!("{root}/examples/ur5_samples.json")).unwrap(),
    )
    .unwrap();
    let mut big = samples.clone();
    big["v"][0][0] = serde_json::json!(1e300);
    let p = dir.join("big.json");
    std::fs::write(&p, big.to_string()).unwrap();
    let o = iivs()
        .args([
            "dynamics",
            &format!("{root}/robots/ur5.urdf"),
            "--link",
            "tool0",
            "--samples",
        ])
        .arg(&p)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("sample 0") && err.contains("not finite"),
        "{err}"
    );
    assert!(o.stdout.is_empty());
    // 200 000 samples: refused with the count and the limit, before evaluating.
    let n = 200_000;
    let row = samples["q"][0].clone();
    let many = serde_json::json!({
        "joints": samples["joints"],
        "q": vec![row.clone(); n],
        "v": vec![row.clone(); n],
        "a": vec![row; n],
    });
    let p = dir.join("many.json");
    std::fs::write(&p, many.to_string()).unwrap();
    let o = iivs()
        .args([
            "dynamics",
            &format!("{root}/robots/ur5.urdf"),
            "--link",
            "tool0",
            "--samples",
        ])
        .arg(&p)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("200000") && err.contains("100000"), "{err}");
}

#[test]
fn rounded_urdf_rotations_are_planar_and_a_refusal_names_the_key_that_relaxes_it() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("robots/two_link_planar.urdf")).unwrap();
    let dir = tmp("planar");
    let tilted = |tilt: f64| {
        // joint2's axis tilted by `tilt` rad (as a rotation rounded in a real URDF would be).
        let mut t = text.clone();
        let k = t.rfind("<axis xyz=\"0 0 1\"/>").unwrap();
        t.replace_range(
            k..k + "<axis xyz=\"0 0 1\"/>".len(),
            &format!("<axis xyz=\"0 {tilt:e} 1\"/>"),
        );
        let p = dir.join(format!("tilt_{tilt:e}.urdf"));
        std::fs::write(&p, t).unwrap();
        p.display().to_string()
    };
    // 7e-6 rad (what rounding pi/2 to 1.5708 in two joints gives): planar by default.
    let p = tilted(7e-6);
    let s = scenario(&[&format!("robot.urdf=\"{p}\""), "sim.duration=0.2"]).unwrap();
    assert!(simulate(&s, &RunControl::default()).is_ok());
    // 1e-3 rad: refused, naming the key; with the key set, accepted.
    let p = tilted(1e-3);
    let s = scenario(&[&format!("robot.urdf=\"{p}\""), "sim.duration=0.2"]).unwrap();
    let e = simulate(&s, &RunControl::default())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("robot.planar_angle_tolerance"), "{e}");
    let s = scenario(&[
        &format!("robot.urdf=\"{p}\""),
        "sim.duration=0.2",
        "robot.planar_angle_tolerance=2e-3",
        "robot.planar_distance_tolerance=1e-3",
    ])
    .unwrap();
    assert!(simulate(&s, &RunControl::default()).is_ok());
}

#[test]
fn a_start_near_a_singularity_is_run_but_warned_about() {
    let s = scenario(&["robot.q0=[0.19,0.05]", "sim.duration=0.5"]).unwrap();
    let sum = simulate(&s, &RunControl::default()).unwrap().summary;
    assert!(
        sum.warnings
            .iter()
            .any(|w| w.contains("near a singularity")),
        "{:?}",
        sum.warnings
    );
    let ok = simulate(
        &scenario(&["sim.duration=0.5"]).unwrap(),
        &RunControl::default(),
    )
    .unwrap()
    .summary;
    assert!(ok.warnings.is_empty(), "{:?}", ok.warnings);
}

/// A sink that collects the rows, or fails after `fail_after` of them.
struct Collect {
    columns: Vec<String>,
    rows: Vec<Vec<f64>>,
    fail_after: Option<usize>,
}

impl iivs::sim::RowSink for Collect {
    fn begin(&mut self, columns: &[String]) -> std::io::Result<()> {
        self.columns = columns.to_vec();
        Ok(())
    }
    fn row(&mut self, row: &[f64]) -> std::io::Result<()> {
        if self.fail_after == Some(self.rows.len()) {
            return Err(std::io::Error::other("no space left on device"));
        }
        self.rows.push(row.to_vec());
        Ok(())
    }
}

#[test]
fn rows_streamed_to_a_sink_give_the_same_summary_without_being_held() {
    use iivs::sim::{simulate_with, KeepRows, Rows};
    let s = scenario(&["sim.duration=8", "sim.output_rate=500"]).unwrap();
    let whole = simulate(&s, &RunControl::default()).unwrap();
    for keep in [KeepRows::None, KeepRows::AtMost(300)] {
        let mut sink = Collect {
            columns: vec![],
            rows: vec![],
            fail_after: None,
        };
        let rows = Rows {
            keep,
            sink: Some(&mut sink),
        };
        let streamed = simulate_with(&s, &RunControl::default(), rows).unwrap();
        // The sink saw every row, the summary's figures are those of every row.
        assert_eq!(sink.columns, whole.records.columns);
        assert_eq!(sink.rows, whole.records.rows);
        let (a, b) = (&whole.summary, &streamed.summary);
        assert_eq!(a.rows, b.rows);
        assert_eq!(a.rows, 4001);
        for (x, y) in [
            (a.final_ec_norm, b.final_ec_norm),
            (a.peak_ec_norm, b.peak_ec_norm),
            (a.max_ec_norm_last_quarter, b.max_ec_norm_last_quarter),
            (a.rms_ec, b.rms_ec),
            (a.peak_tau, b.peak_tau),
            (a.peak_rho, b.peak_rho),
            (a.t_end, b.t_end),
            (a.tracking_tolerance, b.tracking_tolerance),
        ] {
            assert_eq!(x, y);
        }
        assert_eq!(a.theta_final, b.theta_final);
        assert_eq!(a.boundary_layer_entry, b.boundary_layer_entry);
        // What stayed in memory: nothing, or evenly spaced rows of the whole run.
        let kept = &streamed.records.rows;
        match keep {
            KeepRows::None => assert!(kept.is_empty()),
            _ => {
                assert!(kept.len() <= 300 && kept.len() >= 150, "{}", kept.len());
                let stride = 4001_usize.div_ceil(kept.len());
                for (i, r) in kept.iter().enumerate() {
                    assert_eq!(r, &whole.records.rows[i * stride]);
                }
            }
        }
    }
}

#[test]
fn a_failed_write_ends_the_run_with_its_status_and_memory_is_capped() {
    use iivs::sim::{simulate_with, KeepRows, Rows};
    let s = scenario(&["sim.duration=4"]).unwrap();
    let mut sink = Collect {
        columns: vec![],
        rows: vec![],
        fail_after: Some(100),
    };
    let rows = Rows {
        keep: KeepRows::None,
        sink: Some(&mut sink),
    };
    let sum = simulate_with(&s, &RunControl::default(), rows)
        .unwrap()
        .summary;
    assert_eq!(sum.status, Status::OutputFailed);
    assert_eq!(sum.verdict, Verdict::Failed);
    assert!(
        sum.message.as_deref().unwrap().contains("no space left"),
        "{:?}",
        sum.message
    );
    assert_eq!(sink.rows.len(), 100);
    // The summary's rows and t_end are those the sink took (issue 31, class 9), not the
    // row that failed.
    assert_eq!(sum.rows, 100);
    assert_eq!(sum.t_end, sink.rows[99][0]);
    // Four million rows fit the CLI's stream, not a run that keeps them all in memory.
    let big = scenario(&["sim.output_rate=20000"]).unwrap();
    let e = simulate(&big, &RunControl::default())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("4.000e6") && e.contains("in memory"), "{e}");
}

#[test]
fn the_cli_streams_long_runs_to_disk_and_draws_figures_from_a_thinned_copy() {
    // 160 001 rows: more than the figures' 100 000, all of them in trajectory.csv.
    let out = tmp("stream");
    let o = iivs()
        .args([
            "simulate",
            "--set",
            "sim.duration=16",
            "--set",
            "sim.output_rate=10000",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 160_002);
    assert!(lines[0].starts_with("t,y1,y2,"));
    let t_last: f64 = lines[160_001].split(',').next().unwrap().parse().unwrap();
    assert!((t_last - 16.0).abs() < 1e-9, "{t_last}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["rows"], 160_001);
    assert!(out.join("fig1.png").exists() && out.join("fig2.png").exists());
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .contains("partial")
        })
        .collect();
    assert!(leftovers.is_empty());
}

/// A run's size is checked before it starts against every limit that will apply to it (issue
/// 31, class 9): trajectory.csv's bound (rows times the row width at 25 bytes a number) above
/// 1 GiB needs `sim.allow_large_trajectory = true`; with `--animate`, above `iivs animate`'s
/// 1 GiB read limit it is refused whatever the key, and that limit is named first (it used to simulate to the end, then fail).
/// Nothing is simulated: no trajectory.csv, no summary.
#[test]
fn a_run_too_large_for_its_limits_is_refused_before_it_starts() {
    // 6e6 rows of 30 numbers: up to 4.5 GB.
    let big = ["--set", "sim.output_rate=1e5", "--set", "sim.duration=60"];
    let cases: [(&[&str], &str); 3] = [
        (&[], "set sim.allow_large_trajectory = true"),
        (&["--animate"], "that `iivs animate` (--animate) reads"),
        (
            &["--animate", "--set", "sim.allow_large_trajectory=true"],
            "that `iivs animate` (--animate) reads",
        ),
    ];
    for (i, (extra, why)) in cases.into_iter().enumerate() {
        let out = tmp(&format!("too_large_{i}"));
        let o = iivs()
            .arg("simulate")
            .args(big)
            .args(extra)
            .args(["--no-figures", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(
            err.contains("sim.output_rate") && err.contains("6.000e6 rows") && err.contains(why),
            "{extra:?}: {err}"
        );
        assert!(!out.join("trajectory.csv").exists() && !out.join("summary.json").exists());
    }
}

/// The size bound is an upper bound of what a run writes, and not far above it: a Section V
/// run's trajectory.csv against iivs::sim::preflight::trajectory_bytes.
#[test]
fn the_size_bound_holds_the_trajectory_written() {
    let out = tmp("size_bound");
    let o = iivs()
        .args([
            "simulate",
            "--set",
            "sim.duration=5",
            "--no-figures",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let columns: Vec<String> = text
        .lines()
        .next()
        .unwrap()
        .split(',')
        .map(String::from)
        .collect();
    let s = scenario(&["sim.duration=5"]).unwrap();
    let plan = iivs::sim::Plan::new(&s).unwrap();
    let (rows, bound) = iivs::sim::preflight::trajectory_bytes(&plan.run, &columns);
    assert_eq!(rows as usize, text.lines().count() - 1);
    let size = text.len() as f64;
    assert!(
        size <= bound && bound <= 2.0 * size,
        "{size} written, bound {bound}"
    );
}

/// Ctrl-C is acted on while rho's bounds are derived over a grid (issue 31, class 10: grid 2000,
/// 4e6 samples, about 10 s, ignored until the grid was done): the command stops with the
/// samples done, before any run.
#[test]
fn a_ctrl_c_stops_the_derivation_of_rho_bounds() {
    let out = tmp("ctrl_c_grid");
    let mut child = iivs()
        .args([
            "simulate",
            "--set",
            "robust.rho={form=\"derived\",fraction=0.2,grid=2000}",
            "--no-figures",
            "--out",
        ])
        .arg(&out)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let (status, _) = ctrl_c_after_1_5_s(&mut child);
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    assert_eq!(status.code(), Some(1), "{err}");
    let done: usize = err
        .split("interrupted while deriving the bounds, after ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{err}"));
    assert!(
        done < 4_000_000 && err.contains("of 4000000 samples") && err.contains("robust.rho"),
        "{err}"
    );
    assert!(!out.join("trajectory.csv").exists());
}

/// The flag of `with_cancel` reaches `derive_bounds` on its thread only while the closure runs.
#[test]
fn derive_bounds_stops_on_its_cancel_flag_and_only_inside_with_cancel() {
    use iivs::task::{
        derive_bounds, with_cancel, DerivedBoundsOptions, PlanarTask, PlanarTaskSpec, TaskError,
    };
    let model = iivs::Model::from_urdf_file(common::robot_path("two_link_planar")).unwrap();
    let task = PlanarTask::new(&model, &PlanarTaskSpec::new("ee", ["joint1", "joint2"])).unwrap();
    let options = DerivedBoundsOptions::default();
    let set = AtomicBool::new(true);
    match with_cancel(Some(&set), || derive_bounds(&task, &options)) {
        Err(TaskError::Interrupted {
            samples: 0,
            total: 3721,
        }) => {}
        other => panic!("{other:?}"),
    }
    let clear = AtomicBool::new(false);
    let inside = with_cancel(Some(&clear), || derive_bounds(&task, &options)).unwrap();
    assert_eq!(inside.samples, 3721);
    // After with_cancel, the set flag no longer applies.
    assert_eq!(derive_bounds(&task, &options).unwrap(), inside);
}
