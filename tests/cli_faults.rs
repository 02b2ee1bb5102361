//! The binary on bad input and faults: errors on stderr with a non-zero exit code and nothing on
//! stdout; a closed stdout is a quiet exit; a faulted or interrupted run keeps its results.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

mod common;

fn iivs() -> Command {
    let mut c = common::iivs();
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn tmp(name: &str) -> PathBuf {
    common::scratch_dir("cli_faults", name)
}

fn failed_cleanly(o: &Output, must_contain: &[&str]) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "exit code 0; stderr: {err}");
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        o.stdout.is_empty(),
        "stdout: {}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.starts_with("iivs: error: "), "{err}");
    for m in must_contain {
        assert!(err.contains(m), "'{err}' does not mention '{m}'");
    }
}

fn dynamics(dir: &Path, samples: &str) -> Output {
    let p = dir.join("samples.json");
    std::fs::write(&p, samples).unwrap();
    iivs()
        .args(["dynamics", "robots/two_link_planar.urdf", "--samples"])
        .arg(&p)
        .output()
        .unwrap()
}

#[test]
fn dynamics_rejects_bad_samples_with_nothing_on_stdout() {
    let d = tmp("dynamics");
    let ok = dynamics(
        &d,
        r#"{"joints": ["joint1", "joint2"], "q": [[0.1, 0.2]], "v": [[0, 0]], "a": [[0, 0]]}"#,
    );
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    // Wrong lengths.
    let o = dynamics(
        &d,
        r#"{"joints": ["joint1", "joint2"], "q": [[0.1]], "v": [[0, 0]], "a": [[0, 0]]}"#,
    );
    failed_cleanly(&o, &["samples.json"]);
    let o = dynamics(
        &d,
        r#"{"joints": ["joint1", "joint2"], "q": [[0.1, 0.2]], "v": [], "a": [[0, 0]]}"#,
    );
    failed_cleanly(&o, &["samples.json"]);
    // Unknown joint names.
    let o = dynamics(
        &d,
        r#"{"joints": ["joint1", "elbow"], "q": [[0.1, 0.2]], "v": [[0, 0]], "a": [[0, 0]]}"#,
    );
    failed_cleanly(&o, &["elbow"]);
    // Non-numbers.
    let o = dynamics(
        &d,
        r#"{"joints": ["joint1", "joint2"], "q": [["a", 0.2]], "v": [[0, 0]], "a": [[0, 0]]}"#,
    );
    failed_cleanly(&o, &["samples.json", "invalid type"]);
    let o = dynamics(&d, "not json");
    failed_cleanly(&o, &["not a samples file"]);
    // A missing URDF.
    let o = iivs()
        .args(["dynamics", "robots/nope.urdf", "--samples", "x.json"])
        .output()
        .unwrap();
    failed_cleanly(&o, &["robots/nope.urdf"]);
}

#[test]
fn inspect_on_a_bad_urdf_names_the_file_and_the_element() {
    let d = tmp("inspect");
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/two_link_planar.urdf"),
    )
    .unwrap()
    .replace("<mass value=\"5.0\"/>", "");
    let p = d.join("broken.urdf");
    std::fs::write(&p, text).unwrap();
    let o = iivs().arg("inspect").arg(&p).output().unwrap();
    failed_cleanly(&o, &["broken.urdf", "link 'link2'", "mass"]);
}

/// The states of a samples file are the ones computed at, to the last bit: serde_json's default
/// float parser was off by one unit in the last place for about one number in ten (here
/// -1.8996425044239098 read as ...096). A prismatic joint along x puts the link at x = q
/// exactly, so the reported position is the q that was used.
#[test]
fn dynamics_reads_every_state_exactly() {
    let d = tmp("exact");
    let urdf = d.join("slider.urdf");
    std::fs::write(
        &urdf,
        r#"<robot name="slider"><link name="base"/><link name="carriage">
        <inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
        <joint name="x" type="prismatic"><parent link="base"/><child link="carriage"/>
        <axis xyz="1 0 0"/><limit lower="-10" upper="10" effort="1" velocity="1"/></joint></robot>"#,
    )
    .unwrap();
    let given = [
        "-1.8996425044239098",
        "-0.9923823638120373",
        "0.1",
        "2.718281828459045",
    ];
    let q = given.map(|x| format!("[{x}]")).join(", ");
    let zeros = vec!["[0]"; given.len()].join(", ");
    let samples = d.join("samples.json");
    std::fs::write(
        &samples,
        format!(r#"{{"joints": ["x"], "q": [{q}], "v": [{zeros}], "a": [{zeros}]}}"#),
    )
    .unwrap();
    let o = iivs()
        .arg("dynamics")
        .arg(&urdf)
        .arg("--samples")
        .arg(&samples)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8(o.stdout).unwrap();
    // The first number after each "position": [ , read by the standard library's exact parser.
    let reported: Vec<f64> = text
        .split("\"position\": [")
        .skip(1)
        .map(|rest| {
            let first = rest.split(',').next().unwrap();
            first.trim().parse().unwrap()
        })
        .collect();
    let exact: Vec<f64> = given.iter().map(|x| x.parse().unwrap()).collect();
    assert_eq!(reported, exact);
}

#[test]
fn a_closed_stdout_is_a_quiet_exit() {
    // Enough output (several pipe buffers) that the writer must meet the closed pipe.
    let d = tmp("pipe");
    let n = 400;
    let rows = vec!["[0.1, 0.2]"; n].join(",");
    let p = d.join("many.json");
    std::fs::write(
        &p,
        format!(
            r#"{{"joints": ["joint1", "joint2"], "q": [{rows}], "v": [{rows}], "a": [{rows}]}}"#
        ),
    )
    .unwrap();
    for args in [
        vec![
            "dynamics",
            "robots/two_link_planar.urdf",
            "--samples",
            p.to_str().unwrap(),
        ],
        vec!["inspect", "robots/panda.urdf"],
    ] {
        let mut child = iivs()
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let mut err = String::new();
        child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut err)
            .unwrap();
        let status = child.wait().unwrap();
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(status.code(), Some(0), "{args:?}: {err}");
    }
}

#[test]
fn bad_scenario_arguments_fail_before_simulating() {
    let d = tmp("scenario");
    for (set, needle) in [
        ("servo.lambda_f=0", "servo.lambda_f"),
        ("robust.epsilon=-1", "robust.epsilon"),
        ("sim.duration=-1", "sim.duration"),
        ("servo.gama=1", "gama"),
        ("servo.lambda_f", "KEY=VALUE"),
        // Three joints (issue 37) run on the k-joint path, which wants a start per joint.
        (
            r#"robot.active_joints=["joint1", "joint2", "joint3"]"#,
            "robot.q0: 2 values for the 3 robot.active_joints",
        ),
        (
            r#"robot.active_joints=["joint1"]"#,
            "a planar task takes two",
        ),
    ] {
        let o = iivs()
            .args(["simulate", "--no-figures", "--set", set, "--out"])
            .arg(&d)
            .output()
            .unwrap();
        failed_cleanly(&o, &[needle]);
        assert!(
            !d.join("trajectory.csv").exists(),
            "{set}: nothing simulated"
        );
    }
}

/// A scenario with three active joints (issue 37): `simulate` and `check` run it on the k-joint
/// path (docs/redundant.md, "In a scenario"), so a two-joint file given a third joint is refused
/// there for its two-joint start, before the output directory is made; the two-joint
/// `Scenario::parse` (what Python's `from_scenario` and the C API read) refuses any k-joint
/// scenario naming what runs it.
#[test]
fn three_active_joints_are_refused_naming_what_runs_them() {
    let d = tmp("three_joints").join("out");
    let set = r#"robot.active_joints=["shoulder_lift_joint", "elbow_joint", "wrist_1_joint"]"#;
    let o = iivs()
        .args([
            "simulate",
            "scenarios/ur5_planar.toml",
            "--no-figures",
            "--set",
            set,
            "--out",
        ])
        .arg(&d)
        .output()
        .unwrap();
    failed_cleanly(&o, &["robot.q0: 2 values for the 3 robot.active_joints"]);
    assert!(!d.exists(), "the output directory was created");
    let names = [
        "robot.active_joints: 3 joints",
        "\"wrist_1_joint\"",
        "`iivs simulate`, `sweep`, `check` and Python's iivs.simulate run three to six joints",
        "iivs::control::RedundantCascade",
        "iivs::task::RedundantTask",
        "--example robot_loop",
        "--active J1 J2 J3",
        "iivs.PlanarTask(model, link, [j1, j2, j3])",
    ];
    let o = iivs()
        .args(["check", "scenarios/ur5_planar.toml", "--set", set])
        .output()
        .unwrap();
    failed_cleanly(&o, &["robot.q0: 2 values for the 3 robot.active_joints"]);
    let text = std::fs::read_to_string("scenarios/ur5_three_joint.toml").unwrap();
    let e = iivs::sim::Scenario::parse(&text, "ur5_three_joint", &[])
        .unwrap_err()
        .to_string();
    for w in names {
        assert!(e.contains(w), "'{e}' does not mention '{w}'");
    }
    let o = iivs()
        .args(["check", "scenarios/ur5_three_joint.toml"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("3 joints [shoulder_lift_joint, elbow_joint, wrist_1_joint]: start q0 = [-1.0000, 1.5000, -0.5000]")
            && out.contains("condition (15) K_p Gamma^T + Gamma K_p^T > 0: holds")
            && out.contains("certificate (59)-(62): alpha = "),
        "{out}"
    );
    // The same file with the two joints runs `check` too.
    let o = iivs()
        .args(["check", "scenarios/ur5_planar.toml"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

fn csv_rows(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("trajectory.csv"))
        .unwrap()
        .lines()
        .count()
        - 1
}

#[test]
fn a_singular_run_exits_1_and_keeps_csv_and_summary() {
    let d = tmp("singular");
    let o = iivs()
        .args(["simulate", "--no-figures", "--out"])
        .arg(&d)
        // A reference outside the arm's reach.
        .args(["--set", "reference.c=0.5"])
        .args(["--set", "reference.allow_unreachable=true"])
        .args(["--set", "sim.duration=20"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("the run ended singular") && err.contains("partial results"),
        "{err}"
    );
    let s = summary(&d);
    assert_eq!(s["status"], "singular");
    let at = &s["singular"];
    assert!(at["t"].as_f64().unwrap() > 0.0);
    assert_eq!(at["q"].as_array().unwrap().len(), 2);
    assert!(at["value"].as_f64().unwrap() < 1e-3);
    assert_eq!(s["rows"].as_u64().unwrap() as usize, csv_rows(&d));
}

#[test]
#[cfg(unix)]
fn ctrl_c_stops_a_long_run_and_keeps_partial_results() {
    a_signal_stops_a_long_run_and_keeps_partial_results("INT", "interrupt");
}

/// Slurm's time limit sends SIGTERM: the run ends as on Ctrl-C, not with only a hidden
/// partial file.
#[test]
#[cfg(unix)]
fn sigterm_stops_a_long_run_as_ctrl_c_does() {
    a_signal_stops_a_long_run_and_keeps_partial_results("TERM", "sigterm");
}

#[cfg(unix)]
fn a_signal_stops_a_long_run_and_keeps_partial_results(signal: &str, dir: &str) {
    let d = tmp(dir);
    let mut child = iivs()
        .args([
            "simulate",
            "--no-figures",
            "--set",
            "sim.duration=5000",
            "--out",
        ])
        .arg(&d)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let kill = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(1), "{err}");
    let s = summary(&d);
    assert_eq!(s["status"], "interrupted", "{err}");
    let rows = s["rows"].as_u64().unwrap() as usize;
    assert!(rows > 1, "partial results kept");
    assert_eq!(rows, csv_rows(&d));
    assert!(s["t_end"].as_f64().unwrap() < 5000.0);
    let leftovers: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("partial"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

/// A reader that closes the pipe at once (`iivs check | true`): every command exits quietly,
/// as `inspect` does, instead of panicking on "failed printing to stdout".
#[test]
fn a_closed_pipe_ends_every_command_quietly() {
    let root = env!("CARGO_MANIFEST_DIR");
    let ur5 = format!("{root}/robots/ur5.urdf");
    let scenario = format!("{root}/scenarios/ur5_planar.toml");
    for args in [
        vec!["check"],
        vec!["bounds", scenario.as_str(), "--grid", "5"],
        vec!["bench", ur5.as_str(), "--iters", "200", "--reps", "2"],
        vec!["inspect", ur5.as_str()],
    ] {
        let mut child = iivs()
            .args(&args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(out.status.code(), Some(0), "{args:?}: {err}");
    }
}

/// A stderr that cannot be written (`2>&1 | head -1` once the reader is gone, or a full
/// device, here /dev/full) loses the messages but not the exit code, nor what goes to stdout:
/// `eprintln!` panicked there (exit code 101, and `bench` lost its report).
#[test]
#[cfg(target_os = "linux")]
fn an_unwritable_stderr_loses_only_the_messages() {
    let full = || {
        std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap()
    };
    let root = env!("CARGO_MANIFEST_DIR");
    let two_link = format!("{root}/robots/two_link_planar.urdf");
    let refused = iivs()
        .args(["simulate", "--set", "sim.duration=-1"])
        .stderr(full())
        .output()
        .unwrap();
    assert_eq!(refused.status.code(), Some(1));
    assert!(refused.stdout.is_empty());
    let bench = iivs()
        .args(["bench", two_link.as_str(), "--iters", "2", "--reps", "1"])
        .stderr(full())
        .output()
        .unwrap();
    assert_eq!(bench.status.code(), Some(0));
    let report = String::from_utf8_lossy(&bench.stdout);
    assert!(report.contains("rnea"), "{report}");
}

/// Flags that make no sense are refused, not silently reinterpreted.
#[test]
fn nonsensical_flags_are_refused_with_their_reason() {
    let root = env!("CARGO_MANIFEST_DIR");
    let ur5 = format!("{root}/robots/ur5.urdf");
    let scenario = format!("{root}/scenarios/ur5_planar.toml");
    for (args, says) in [
        (vec!["check", "--phi", "1", "0"], "--phi"),
        (vec!["check", "--phi", "0", "1", "--grid", "1"], "--grid"),
        (vec!["bench", ur5.as_str(), "--iters", "0"], "--iters"),
        (
            vec!["bounds", scenario.as_str(), "--link", "tool0"],
            "URDF only",
        ),
    ] {
        let o = iivs().args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
    }
    // Negative numbers are read as numbers for --h as for --phi.
    let o = iivs()
        .args(["check", "--phi", "-0.2", "0.2", "--h", "0.5", "1.5"])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // A scalar Gamma is Gamma = g I.
    let o = iivs()
        .args(["check", "--set", "servo.gamma=0.01", "--json"])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("0.01"),
        "{out} {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The command's output, or a panic (the child killed) if it runs longer than `secs`.
fn output_within(mut c: Command, secs: u64) -> Output {
    let mut child = c
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        if started.elapsed().as_secs() >= secs {
            child.kill().unwrap();
            child.wait().unwrap();
            panic!("{c:?} still running after {secs} s");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// Sizes that would run for hours or exhaust memory are refused at once, naming the flag, the
/// limit and what was asked for.
#[test]
fn sizes_beyond_their_caps_are_refused_up_front() {
    let root = env!("CARGO_MANIFEST_DIR");
    let ur5 = format!("{root}/robots/ur5.urdf");
    let huge = "18446744073709551615";
    let bounds = [
        "bounds",
        ur5.as_str(),
        "--link",
        "tool0",
        "--active",
        "shoulder_lift_joint",
        "elbow_joint",
    ];
    for (args, says) in [
        (
            [&bounds[..], &["--grid", "100000"]].concat(),
            ["--grid 100000", "1.000e10", "4e6"],
        ),
        (
            vec!["check", "--phi", "0", "1", "--grid", "100000"],
            ["--grid 100000", "1.000e10", "4e6"],
        ),
        (
            vec!["bench", ur5.as_str(), "--iters", huge],
            ["--iters", huge, "1000000"],
        ),
        (
            vec!["bench", ur5.as_str(), "--reps", "5000"],
            ["--reps", "5000", "1000"],
        ),
        (
            vec!["sweep", "--vary", "camera.phi=0:1:3", "--threads", "100000"],
            ["--threads", "100000", "1024"],
        ),
    ] {
        let mut c = iivs();
        c.args(&args);
        failed_cleanly(&output_within(c, 10), &says);
    }
}

#[test]
fn a_missing_file_says_its_cause_once() {
    let o = iivs()
        .args(["simulate", "/nonexistent/x.toml"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(err.matches("No such file").count(), 1, "{err}");
}

/// `iivs inspect` gives world axes at the zero pose and the joint pairs that form a planar task.
#[test]
fn inspect_lists_world_axes_and_planar_pairs() {
    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/zebra_zero.urdf");
    let o = iivs().args(["inspect", urdf]).output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0));
    assert!(out.contains("world axes at the zero pose"), "{out}");
    // j3's axis is -y in the world (the URDF's own frame says so too, at q = 0).
    let j3 = out
        .lines()
        .find(|l| l.contains(" j3 ") && l.contains("(+0.000, -1.000"))
        .is_some();
    assert!(j3, "{out}");
    assert!(out.contains("j2 + j3: plane normal"), "{out}");
    assert!(!out.contains("j1 + j2:"), "{out}");
    // The three joints about parallel axes, as one redundant set (issue 37).
    assert!(
        out.contains("  j2 + j3 + j5 (3 joints), plane normal (+0.000, -1.000, +0.000)"),
        "{out}"
    );
}

/// `--out` naming a file (or a path under one) says which path is a file, for every command
/// that takes `--out`.
#[test]
fn an_out_that_is_a_file_is_named_as_a_file() {
    let d = tmp("out_file");
    let file = d.join("taken");
    std::fs::write(&file, "").unwrap();
    let shard = d.join("shard");
    let sweep = ["sweep", "--vary", "camera.phi=0.4:0.6:2"];
    let o = iivs()
        .args(sweep)
        .args(["--set", "sim.duration=0.1", "--no-figure", "--out"])
        .arg(&shard)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (f, under) = (file.to_str().unwrap(), file.join("sub"));
    let under = under.to_str().unwrap();
    let merge = ["sweep-merge", shard.to_str().unwrap(), "--out"];
    for (args, says) in [
        (vec!["simulate", "--no-figures", "--out", f], f.to_string()),
        ([&sweep[..], &["--out", f]].concat(), f.to_string()),
        ([&merge[..], &[f]].concat(), f.to_string()),
        (
            vec!["simulate", "--no-figures", "--out", under],
            format!("{under}: {f}"),
        ),
    ] {
        let o = iivs().args(&args).output().unwrap();
        failed_cleanly(&o, &[&says, "is a file, not a directory"]);
    }
}

/// Every integer key takes a float literal with a whole value (1e8, 2.0), and refuses one with
/// a fraction, a negative one or one beyond the integer's range, naming the key.
#[test]
fn integer_keys_take_whole_floats_and_refuse_the_rest() {
    let six = "scenarios/zebra_zero_section6.toml";
    let ur5 = "scenarios/ur5_planar.toml";
    for (scenario, set) in [
        (six, "sim.max_evaluations=1e8"),
        (six, "experiment.latency_frames=2.0"),
        (six, "experiment.controller_substeps=5.0"),
        (six, "experiment.plant_substeps=1e0"),
        (six, "experiment.seed=7.0"),
        (six, "faults.seed=3e3"),
        (ur5, "robust.rho.grid=41.0"),
    ] {
        let o = iivs()
            .args(["check", scenario, "--set", set])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(0), "{set}: {err}");
    }
    for (set, says) in [
        ("sim.max_evaluations=1.5", "1.5 is not a whole number"),
        ("sim.max_evaluations=1e30", "1e30 is more than the largest"),
        ("sim.max_evaluations=-2.0", "negative"),
        ("experiment.latency_frames=0.5", "0.5 is not a whole number"),
    ] {
        let o = iivs().args(["check", six, "--set", set]).output().unwrap();
        let key = set.split('=').next().unwrap();
        failed_cleanly(&o, &[says, key]);
    }
}

/// The status words of the messages are summary.json's (`joint_limit`, not `JointLimit`).
#[test]
fn messages_name_the_status_as_summary_json_does() {
    let d = tmp("status_words");
    let o = iivs()
        .args([
            "simulate",
            "scenarios/zebra_zero_section6.toml",
            "--no-figures",
        ])
        // The earlier, larger curve, which the elbow cannot follow inside its limits.
        .args(["--set", "camera.pinhole.axis_point=[0.35,0.50]"])
        .args(["--set", "reference.radii=[60,45]"])
        .args(["--set", "robot.start_point=[0.428,0.533]"])
        .args(["--set", "robot.position_limits=\"stop\"", "--out"])
        .arg(&d)
        .output()
        .unwrap();
    let (out, err) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert_eq!(summary(&d)["status"], "joint_limit");
    assert!(out.contains(": joint_limit at t = "), "{out}");
    assert!(err.contains("the run ended joint_limit: "), "{err}");
    assert!(!out.contains("JointLimit") && !err.contains("JointLimit"));
}

/// The numbers in `out` that read as a negative zero ("-0.000", "-0").
fn negative_zeros(out: &str) -> Vec<String> {
    out.split(|c: char| c.is_whitespace() || "(),[]".contains(c))
        .filter(|w| {
            w.parse::<f64>()
                .is_ok_and(|x| x == 0.0 && w.starts_with('-'))
        })
        .map(String::from)
        .collect()
}

/// Round-off (a base mass of -1e-9, axes off by 1e-17) and -0.0 print as 0, never "-0.000".
#[test]
fn inspect_prints_no_negative_zero() {
    let d = tmp("negative_zero");
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/two_link_planar.urdf"),
    )
    .unwrap()
    .replace(
        "<link name=\"world\"/>",
        "<link name=\"world\"><inertial><mass value=\"-1e-9\"/>\
         <inertia ixx=\"0\" ixy=\"0\" ixz=\"0\" iyy=\"0\" iyz=\"0\" izz=\"0\"/></inertial></link>",
    );
    let p = d.join("base_round_off.urdf");
    std::fs::write(&p, text).unwrap();
    let o = iivs().arg("inspect").arg(&p).output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0));
    assert!(out.contains("(fixed to the base: 0.0000 kg)"), "{out}");
    for urdf in ["robots/panda.urdf", "robots/mixed_joints.urdf"] {
        let o = iivs().args(["inspect", urdf]).output().unwrap();
        let out = String::from_utf8_lossy(&o.stdout);
        assert_eq!(negative_zeros(&out), Vec::<String>::new(), "{urdf}: {out}");
    }
}

/// A camera number so large (or small) that K_p^-1 or the image errors would overflow is refused
/// at validation naming its key; "singular" is kept for a K_p that is singular for its scale.
#[test]
fn camera_values_past_their_range_are_refused_by_key_not_called_singular() {
    let d = tmp("camera_scale");
    let kp_scenario = d.join("kp.toml");
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper_section5.toml"),
    )
    .unwrap()
    .replace(
        "phi = 0.5\nh = 0.5\n",
        "kp = [[1e120, 0.0], [0.0, 1e120]]\n",
    )
    .replace("../robots/", "robots/");
    std::fs::write(&kp_scenario, text).unwrap();
    let kp = kp_scenario.to_str().unwrap();
    for (args, key) in [
        (vec!["check", "--set", "camera.h=1e300"], "camera.h: "),
        (
            vec!["check", "--set", "camera.yc0=[1e200, 0]"],
            "camera.yc0: ",
        ),
        (vec!["check", kp], "camera.kp: "),
    ] {
        let o = iivs().args(&args).output().unwrap();
        failed_cleanly(&o, &[key, "1e100", "overflow"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("singular"), "{args:?}: {err}");
    }
    let o = iivs()
        .args(["check", "--set", "camera.h=0"])
        .output()
        .unwrap();
    failed_cleanly(&o, &["singular", "det = 0"]);
}

/// An unknown `--link` (or `robot.link`) is the URDF's matter: the message names the URDF and
/// lists its links, and never blames the samples file.
#[test]
fn an_unknown_link_is_named_with_the_urdfs_links() {
    let d = tmp("unknown_link");
    let samples = d.join("samples.json");
    std::fs::write(
        &samples,
        r#"{"joints": ["joint1", "joint2"], "q": [[0.1, 0.2]], "v": [[0, 0]], "a": [[0, 0]]}"#,
    )
    .unwrap();
    let two = "robots/two_link_planar.urdf";
    let ur5 = "robots/ur5.urdf";
    let s = samples.to_str().unwrap();
    for (args, urdf, links) in [
        (
            vec!["dynamics", two, "--link", "hand", "--samples", s],
            two,
            "links: world, base_link, link1, link2, ee",
        ),
        (vec!["bench", two, "--link", "hand"], two, "link2, ee"),
        (
            vec![
                "bounds",
                ur5,
                "--link",
                "hand",
                "--active",
                "shoulder_lift_joint",
                "elbow_joint",
            ],
            ur5,
            "tool0",
        ),
    ] {
        let o = iivs().args(&args).output().unwrap();
        failed_cleanly(&o, &["--link hand", "no link named 'hand'", urdf, links]);
        assert!(!String::from_utf8_lossy(&o.stderr).contains("samples.json"));
    }
    let o = iivs()
        .args([
            "simulate",
            "--set",
            "robot.link=hand",
            "--no-figures",
            "--out",
        ])
        .arg(&d)
        .output()
        .unwrap();
    failed_cleanly(&o, &["robot.link", "no link named 'hand'", "link2, ee"]);
}

/// `bounds --lock` takes a URDF joint and an angle within its position limits, as a scenario's
/// `robot.locked` does; a refusal names the joint, the value and the limits.
#[test]
fn bounds_refuses_a_lock_outside_the_joints_limits() {
    let task = [
        "bounds",
        "robots/ur5.urdf",
        "--link",
        "tool0",
        "--active",
        "shoulder_lift_joint",
        "elbow_joint",
        "--grid",
        "5",
        "--lock",
    ];
    let lock = |l: &str| iivs().args(task).arg(l).output().unwrap();
    let o = lock("wrist_1_joint=100");
    failed_cleanly(
        &o,
        &["wrist_1_joint", "100", "[-6.28318530718, 6.28318530718]"],
    );
    failed_cleanly(
        &lock("wrist_9=1"),
        &["no joint named 'wrist_9'", "wrist_1_joint"],
    );
    failed_cleanly(&lock("wrist_1_joint=nan"), &["not a finite number"]);
    let o = lock("wrist_1_joint=6.2");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A camera latency of sim.duration or more (no frame would ever reach the controller) is
/// refused before running, with the numbers; one frame short of it runs.
#[test]
fn a_latency_no_frame_outlives_is_refused_with_its_numbers() {
    let six = "scenarios/zebra_zero_section6.toml";
    let check = |sets: &[&str]| {
        let mut c = iivs();
        c.args(["check", six]);
        for s in sets {
            c.args(["--set", s]);
        }
        c.output().unwrap()
    };
    // 30 frames/s: 60 frames are 2 s.
    let o = check(&["sim.duration=2", "experiment.latency_frames=60"]);
    failed_cleanly(
        &o,
        &[
            "experiment.latency_frames: 60",
            "30 frames/s",
            "by 2 s",
            "sim.duration = 2 s",
        ],
    );
    let o = check(&["experiment.frame_rate=0.01"]);
    failed_cleanly(&o, &["experiment.latency_frames", "by 100 s", "40 s"]);
    let o = check(&["sim.duration=2", "experiment.latency_frames=59"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// A sampled camera period of sim.duration or more (only the frame at t = 0 would arrive) is
/// refused before running, with the numbers; a period just under it runs.
#[test]
fn a_sampled_camera_period_past_the_duration_is_refused() {
    let check = |period: &str| {
        iivs()
            .args(["check", "--set", "sim.mode=\"sampled\""])
            .args(["--set", "robust.smoothing=\"implicit\""])
            .args(["--set", "sim.duration=2", "--set"])
            .arg(format!("sim.camera_period={period}"))
            .output()
            .unwrap()
    };
    for p in ["2", "5"] {
        failed_cleanly(
            &check(p),
            &[
                "sim.camera_period",
                &format!("{p} s is not less than sim.duration = 2 s"),
                "only the frame at t = 0",
            ],
        );
    }
    let o = check("1");
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// `iivs inspect` on a chain of 60 parallel joints (1770 planar pairs) lists the first 24 and
/// counts the rest, instead of building 1770 tasks and printing them all.
#[test]
fn inspect_lists_a_bounded_number_of_planar_pairs() {
    let n = 60;
    let link = |i: usize| {
        format!(
            "<link name=\"l{i}\"><inertial><mass value=\"1\"/><origin xyz=\"0.05 0 0\"/>\
             <inertia ixx=\"0.01\" iyy=\"0.01\" izz=\"0.01\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/>\
             </inertial></link>"
        )
    };
    let joint = |i: usize| {
        format!(
            "<joint name=\"j{i}\" type=\"revolute\"><parent link=\"l{i}\"/>\
             <child link=\"l{}\"/><origin xyz=\"0.1 0 0\"/><axis xyz=\"0 0 1\"/>\
             <limit lower=\"-3\" upper=\"3\" effort=\"10\" velocity=\"2\"/></joint>",
            i + 1
        )
    };
    let body: String = (0..=n).map(link).chain((0..n).map(joint)).collect();
    let d = tmp("inspect_chain");
    let p = d.join("chain.urdf");
    std::fs::write(&p, format!("<robot name=\"chain\">{body}</robot>")).unwrap();
    let o = iivs().arg("inspect").arg(&p).output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{out}");
    let listed = out.lines().filter(|l| l.contains(": plane normal")).count();
    assert_eq!(listed, 24, "{out}");
    assert!(
        out.contains("j0 + j1: plane normal (+0.000, +0.000, +1.000)"),
        "{out}"
    );
    let more = n * (n - 1) / 2 - 24;
    assert!(out.contains(&format!("... and {more} more pairs")), "{out}");
    // The 60 parallel joints as one set, named and not built.
    assert!(out.contains("(60 joints), not checked further"), "{out}");
}
