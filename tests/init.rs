//! `iivs init` (issue 33): for every robot in robots/ and three URDFs the repository does not
//! ship (tests/data/heldout, from example-robot-data, meshes stripped), `iivs init` with only
//! the URDF, the link and two active joints writes a scenario that `iivs simulate` runs to the
//! verdict "tracked"; the scenario keeps its promises (start and locks within the limits,
//! gravity within the effort limits, the curve anchored at the start); a camera sweep over an
//! `init`-made scenario completes every run.

use std::path::{Path, PathBuf};

use iivs::sim::Scenario;

mod common;

fn heldout(name: &str) -> PathBuf {
    common::repo_path(&format!("tests/data/heldout/{name}.urdf"))
}

/// `iivs init URDF --link LINK --active A B --out DIR/scenario.toml`; the scenario's path.
fn init(dir: &Path, urdf: &Path, link: &str, active: [&str; 2]) -> PathBuf {
    let out = dir.join("scenario.toml");
    let o = common::iivs()
        .arg("init")
        .arg(urdf)
        .args(["--link", link, "--active", active[0], active[1], "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "init {}: {err}", urdf.display());
    assert!(err.contains("init: start q0 = "), "{err}");
    out
}

/// The scenario's promises, checked against the URDF's limits read by the library.
fn check_promises(scenario: &Path) {
    let s = Scenario::from_file(scenario, &[]).unwrap();
    let urdf = scenario.parent().unwrap().join(&s.robot.urdf);
    let model = iivs::Model::from_urdf_file(&urdf).unwrap();
    // Every non-active joint is listed, within its limits.
    for j in &model.joints {
        if s.robot.active_joints.contains(&j.name) {
            continue;
        }
        let q = s.robot.locked[&j.name];
        assert!(
            j.limits.lower <= q && q <= j.limits.upper,
            "{}: {q}",
            j.name
        );
    }
    let q0 = s.robot.q0.unwrap();
    for (i, name) in s.robot.active_joints.iter().enumerate() {
        let lim = model.joints[model.joint_id(name).unwrap()].limits;
        assert!(lim.lower < q0[i] && q0[i] < lim.upper, "{name}: {}", q0[i]);
    }
    let text = std::fs::read_to_string(scenario).unwrap();
    for key in [
        "anchor = \"start\"",
        "smoothing = \"implicit\"",
        "form = \"per_body\"",
        "mode = \"sampled\"",
    ] {
        assert!(text.contains(key), "{key} missing from\n{text}");
    }
}

/// `iivs simulate SCENARIO --no-figures --out DIR/run`; its summary.
fn simulate(dir: &Path, scenario: &Path) -> serde_json::Value {
    let run = dir.join("run");
    let o = common::iivs()
        .args(["simulate", "--no-figures", "--out"])
        .arg(&run)
        .arg(scenario)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap()
}

fn tracks(name: &str, urdf: &Path, link: &str, active: [&str; 2]) {
    let dir = common::scratch_dir("init", name);
    let scenario = init(&dir, urdf, link, active);
    check_promises(&scenario);
    let s = simulate(&dir, &scenario);
    assert_eq!(s["status"], "completed", "{name}: {s}");
    assert_eq!(s["verdict"], "tracked", "{name}: {s}");
}

#[test]
fn init_tracks_the_two_link_arm() {
    tracks(
        "two_link",
        &common::robot_path("two_link_planar"),
        "ee",
        ["joint1", "joint2"],
    );
}

#[test]
fn init_tracks_ur5() {
    let urdf = common::robot_path("ur5");
    tracks(
        "ur5",
        &urdf,
        "tool0",
        ["shoulder_lift_joint", "elbow_joint"],
    );
}

#[test]
fn init_tracks_the_zebra_zero() {
    tracks(
        "zebra",
        &common::robot_path("zebra_zero"),
        "tool",
        ["j2", "j3"],
    );
}

#[test]
fn init_tracks_panda() {
    let urdf = common::robot_path("panda");
    tracks(
        "panda",
        &urdf,
        "panda_hand",
        ["panda_joint2", "panda_joint4"],
    );
}

/// `iivs init` refused, with `reason` on stderr and no file written.
fn refused(name: &str, urdf: &Path, link: &str, active: [&str; 2], reason: &str) {
    let dir = common::scratch_dir("init", name);
    let o = common::iivs()
        .arg("init")
        .arg(urdf)
        .args(["--link", link, "--active", active[0], active[1], "--out"])
        .arg(dir.join("x.toml"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.starts_with("iivs: error: ") && err.contains(reason),
        "{err}"
    );
    assert!(!dir.join("x.toml").exists());
}

/// The double pendulum's last link has its origin on joint2's axis (joint2 never moves it: J
/// of the origin is singular everywhere), so `init` controls a marker point instead, link2's
/// centre of mass in its frame (`robot.marker`), says why in the scenario, and the run tracks.
/// The task built by hand from the same key agrees: y is the marker's world position.
#[test]
fn init_tracks_the_double_pendulum_through_a_marker_off_the_last_axis() {
    let urdf = common::robot_path("double_pendulum");
    tracks("pendulum", &urdf, "link2", ["joint1", "joint2"]);
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("init/pendulum");
    let text = std::fs::read_to_string(dir.join("scenario.toml")).unwrap();
    assert!(
        text.contains("robot.marker = [") && text.contains("lies on joint2's axis"),
        "{text}"
    );
    let s = Scenario::from_file(&dir.join("scenario.toml"), &[]).unwrap();
    let marker = s.robot.marker.expect("a marker");
    let model = iivs::Model::from_urdf_file(&urdf).unwrap();
    // link2's inertial origin of the URDF (link frame = joint2's frame, no rotation).
    let com = [-0.0050107, 1.9371e-10, 0.10088];
    for k in 0..3 {
        assert!((marker[k] - com[k]).abs() < 1e-12, "{marker:?}");
    }
    let spec = iivs::task::PlanarTaskSpec::new("link2", ["joint1", "joint2"]).with_marker(marker);
    let task = iivs::task::PlanarTask::new(&model, &spec).unwrap();
    assert_eq!(task.marker(), marker);
}

/// The robot of robots/ that has no planar pair (`iivs inspect` lists none) is refused with
/// the reason: the mixed-joints test arm's axes span no plane (no two of its revolute axes
/// are parallel).
#[test]
fn init_refuses_the_robot_without_a_planar_pair_and_says_why() {
    let mixed = common::robot_path("mixed_joints");
    refused(
        "mixed",
        &mixed,
        "tool",
        ["tilt", "spin"],
        "not planar-projectable",
    );
}

#[test]
fn init_tracks_the_held_out_kinova_with_its_wrist_locked_inside_its_limits() {
    let urdf = heldout("kinova");
    let active = ["j2s6s200_joint_2", "j2s6s200_joint_3"];
    tracks("kinova", &urdf, "j2s6s200_end_effector", active);
}

#[test]
fn init_tracks_the_held_out_baxter_left_arm() {
    tracks(
        "baxter",
        &heldout("baxter"),
        "left_hand_link",
        ["left_s1", "left_e1"],
    );
}

#[test]
fn init_tracks_the_held_out_xarm7() {
    tracks("xarm7", &heldout("xarm7"), "link7", ["joint2", "joint4"]);
}

#[test]
fn init_refuses_an_arm_with_no_start_and_says_why() {
    // The active joints must move the link: joint2 does not move link1 of the two-link arm.
    let two_link = common::robot_path("two_link_planar");
    let why = "does not move the end link";
    refused("not_moved", &two_link, "link1", ["joint1", "joint2"], why);
    // UR5 with efforts too small for its own weight: no start holds it.
    let dir = common::scratch_dir("init", "weak");
    let text = std::fs::read_to_string(common::robot_path("ur5")).unwrap();
    let weak = dir.join("weak_ur5.urdf");
    std::fs::write(&weak, text.replace("effort=\"150.0\"", "effort=\"0.1\"")).unwrap();
    let why = "exceeds half an effort limit";
    refused(
        "weak_run",
        &weak,
        "tool0",
        ["shoulder_lift_joint", "elbow_joint"],
        why,
    );
}

#[test]
fn a_camera_sweep_on_an_init_scenario_completes_every_run() {
    use iivs::sweep::{run_sweep, BaseScenario, Shard, SweepOptions, SweepSpec, Vary};
    let dir = common::scratch_dir("init", "sweep");
    let urdf = common::robot_path("ur5");
    let scenario = init(&dir, &urdf, "tool0", ["shoulder_lift_joint", "elbow_joint"]);
    let base = BaseScenario::from_file(&scenario, vec!["sim.duration=4".into()]).unwrap();
    let vary = ["camera.phi=-0.6:0.6:7", "camera.h=[0.5,1,2]"].map(|v| Vary::parse(v).unwrap());
    let spec = SweepSpec::new(vary.to_vec(), 1, 0).unwrap();
    let out = run_sweep(&base, &spec, Shard::whole(), &SweepOptions::default());
    assert_eq!(out.rows.len(), 21);
    for r in &out.rows {
        assert_eq!(r.status, "completed", "{:?}: {}", r.values, r.message);
    }
}

/// `iivs init` with three or more active joints (issue 37): a k-joint scenario (the redundant
/// cascade, its posture law, the continuous mode) whose start lies inside every joint's limits,
/// and which `iivs simulate` runs to the end, tracked, every joint inside its limits; and so
/// does the same scenario sampled (1 kHz, 30 Hz frames, the implicit law on Lambda-hat).
fn k_joint_tracks(name: &str, urdf: &Path, link: &str, active: &[&str]) {
    k_joint_tracks_sampled_with(name, urdf, link, active, &[])
}

/// [`k_joint_tracks`] with `extra` settings for the sampled run.
fn k_joint_tracks_sampled_with(
    name: &str,
    urdf: &Path,
    link: &str,
    active: &[&str],
    extra: &[&str],
) {
    let dir = common::scratch_dir("init", name);
    let scenario = dir.join("scenario.toml");
    let o = common::iivs()
        .arg("init")
        .arg(urdf)
        .args(["--link", link, "--active"])
        .args(active)
        .arg("--out")
        .arg(&scenario)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "init {name}: {err}");
    let r = iivs::sim::scenario::RedundantScenario::from_file(&scenario, &[]).unwrap();
    assert_eq!(r.active_joints, active);
    let model = iivs::Model::from_urdf_file(urdf).unwrap();
    let q0 = r.q0.clone().expect("init writes robot.q0");
    for (name, q) in active.iter().zip(&q0) {
        let lim = model.joints[model.joint_id(name).unwrap()].limits;
        assert!(lim.lower < *q && *q < lim.upper, "{name}: {q}");
    }
    let text = std::fs::read_to_string(&scenario).unwrap();
    for key in ["anchor = \"start\"", "form = \"per_body\"", "[posture]"] {
        assert!(text.contains(key), "{key} missing from\n{text}");
    }
    let s = simulate(&dir, &scenario);
    assert_eq!(s["status"], "completed", "{name}: {s}");
    assert_eq!(s["verdict"], "tracked", "{name}: {s}");
    assert!(s["min_limit_margin"].as_f64().unwrap() > 0.0, "{name}: {s}");
    // The same scenario as a robot runs it: sampled at 1 kHz, 30 Hz frames, the implicit law.
    let sampled = [
        "sim.mode=\"sampled\"",
        "robust.smoothing=\"implicit\"",
        "robust.implicit_alpha=0.9375",
        "sim.camera_period=0.033",
    ];
    let run = dir.join("run_sampled");
    let mut cmd = common::iivs();
    cmd.args(["simulate", "--no-figures", "--out"])
        .arg(&run)
        .arg(&scenario);
    for set in sampled.iter().chain(extra) {
        cmd.args(["--set", set]);
    }
    let o = cmd.output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!out.contains("warning: posture.damping"), "{out}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    println!("{name} sampled: {}", s["max_ec_norm_last_quarter"]);
    assert_eq!(s["status"], "completed", "{name} sampled: {s}");
    assert_eq!(s["verdict"], "tracked", "{name} sampled: {s}");
    assert!(
        s["min_limit_margin"].as_f64().unwrap() > 0.0,
        "{name} sampled: {s}"
    );
}

#[test]
fn init_tracks_ur5_and_panda_with_three_joints() {
    let ur5 = ["shoulder_lift_joint", "elbow_joint", "wrist_1_joint"];
    k_joint_tracks("ur5_three", &common::robot_path("ur5"), "tool0", &ur5);
    let panda = ["panda_joint2", "panda_joint4", "panda_joint6"];
    k_joint_tracks(
        "panda_three",
        &common::robot_path("panda"),
        "panda_hand_tcp",
        &panda,
    );
}

#[test]
fn init_tracks_the_held_out_xarm7_with_three_and_four_joints() {
    let xarm = heldout("xarm7");
    k_joint_tracks(
        "xarm7_three",
        &xarm,
        "link7",
        &["joint2", "joint4", "joint6"],
    );
    // Four joints: joint7's light wrist makes the sampled posture damping of init's 2 N m s/rad
    // overshoot at 1 ms (T k_d / lambda_min of the null-space inertia 14.3): the run is warned
    // and leaves joint7's limits; with the damping the warning names it tracks.
    let four = ["joint1", "joint3", "joint5", "joint7"];
    k_joint_tracks_sampled_with(
        "xarm7_four",
        &xarm,
        "link7",
        &four,
        &["posture.damping=0.1"],
    );
    let o = rerun_sampled("xarm7_four", "xarm7_four_undamped", &[]);
    // The report (stdout) carries the warning, the error (stderr) how the run ended.
    let out = String::from_utf8_lossy(&o.stdout);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        out.contains("warning: posture.damping") && out.contains(") = 14.3"),
        "{out}"
    );
    assert!(
        err.contains("joint7") && err.contains("outside its limits"),
        "{err}"
    );
}

/// The scenario `iivs init` wrote for `name` (in [`k_joint_tracks_sampled_with`]) run again
/// into the scratch folder `out`, sampled with the implicit law and the `extra` settings.
fn rerun_sampled(name: &str, out: &str, extra: &[&str]) -> std::process::Output {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("init")
        .join(name);
    let mut cmd = common::iivs();
    cmd.args(["simulate", "--no-figures", "--out"])
        .arg(common::scratch_dir("init", out))
        .arg(dir.join("scenario.toml"))
        .args([
            "--set",
            "sim.mode=\"sampled\"",
            "--set",
            "robust.smoothing=\"implicit\"",
        ]);
    for set in extra {
        cmd.args(["--set", set]);
    }
    cmd.output().unwrap()
}

/// The Zebra Zero's j2 + j3 + j5 (its light wrist j5): sampled at 1 kHz with 30 Hz frames
/// taken at face value between frames, the held frame drives j5 out of its limits at 0.1 s;
/// with `servo.latency_compensation` (the held frame carried by the joints' motion,
/// K-hat_p (y(q(t)) - y(q(stamp)))) the same run tracks.
#[test]
fn init_zebra_zero_three_joints_tracks_30_hz_frames_with_latency_compensation() {
    let zebra = common::robot_path("zebra_zero");
    let active = ["j2", "j3", "j5"];
    k_joint_tracks_sampled_with(
        "zebra_three",
        &zebra,
        "tool",
        &active,
        &["servo.latency_compensation=true"],
    );
    let extra = ["robust.implicit_alpha=0.9375", "sim.camera_period=0.033"];
    let o = rerun_sampled("zebra_three", "zebra_three_face_value", &extra);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("'j5'") && err.contains("outside its limits"),
        "{err}"
    );
}

#[test]
fn init_refuses_k_joint_arms_that_cannot_run_and_says_why() {
    // Efforts too small for the arm's weight: no start holds it.
    let dir = common::scratch_dir("init", "weak_three");
    let text = std::fs::read_to_string(common::robot_path("ur5")).unwrap();
    let weak = dir.join("weak_ur5.urdf");
    std::fs::write(&weak, text.replace("effort=\"150.0\"", "effort=\"0.1\"")).unwrap();
    let run = |urdf: &Path, active: &[&str]| {
        common::iivs()
            .arg("init")
            .arg(urdf)
            .args(["--link", "tool0", "--active"])
            .args(active)
            .output()
            .unwrap()
    };
    let three = ["shoulder_lift_joint", "elbow_joint", "wrist_1_joint"];
    let o = run(&weak, &three);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("exceeds half an effort limit"),
        "{err}"
    );
    // Axes not parallel: refused by the task, naming the pair.
    let ur5 = common::robot_path("ur5");
    let o = run(
        &ur5,
        &["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("shoulder_pan_joint"),
        "{err}"
    );
    // Seven joints: more than a scenario runs (clap refuses more than six values).
    let seven = ["a", "b", "c", "d", "e", "f", "g"];
    assert!(!run(&ur5, &seven).status.success());
}
