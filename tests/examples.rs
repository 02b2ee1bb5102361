//! The examples run in CI: each example's logic is a function, compiled here as a module and run
//! with a short duration (cheaper and sturdier than spawning `cargo run --example`).

#[path = "../examples/load_urdf_and_control.rs"]
mod load_urdf_and_control;
#[path = "../examples/six_dof_zebra_zero.rs"]
mod six_dof_zebra_zero;

#[test]
fn load_urdf_and_control_tracks() {
    let (start, end) = load_urdf_and_control::run(2.0).unwrap();
    assert!(
        end.is_finite() && end < 0.5 * start,
        "|e_c| {start} -> {end}"
    );
}

#[test]
fn six_dof_zebra_zero_tracks_in_pixels() {
    let sum = six_dof_zebra_zero::run(2.0, 0.0).unwrap();
    assert_eq!(
        sum.status,
        iivs::sim::Status::Completed,
        "{:?}",
        sum.message
    );
    assert!(
        sum.max_ec_norm_last_quarter < 0.5 * sum.peak_ec_norm,
        "{sum:?}"
    );
}

#[path = "../examples/robot_loop.rs"]
mod robot_loop;

/// The user's loop of examples/robot_loop.rs (1 kHz encoders, 30 Hz frames, the implicit law)
/// tracks its ellipse on every arm it is tried on: last-quarter |e_c| below a tenth of the
/// radius, after 30 s, with gravity in the plane for UR5, the Zebra Zero and Panda.
#[test]
fn robot_loop_tracks_on_four_arms() {
    let root = env!("CARGO_MANIFEST_DIR");
    for (urdf, link, active) in [
        ("two_link_planar.urdf", "ee", ["joint1", "joint2"]),
        ("ur5.urdf", "tool0", ["shoulder_lift_joint", "elbow_joint"]),
        ("zebra_zero.urdf", "tool", ["j2", "j3"]),
        ("panda.urdf", "panda_hand", ["panda_joint2", "panda_joint4"]),
    ] {
        let path = format!("{root}/robots/{urdf}");
        let o = robot_loop::run(&path, link, active, &[], 30.0).unwrap();
        assert_eq!(o.status, "completed", "{urdf}");
        assert!(
            o.max_ec_last_quarter < 0.1 * o.radius && o.final_ec < 0.1 * o.radius,
            "{urdf}: {o:?}"
        );
    }
}

/// An arm whose second joint has a short range (the two-link arm with its elbow limited to
/// +-0.7 rad, nearly straight) sweeps only a thin band: robot_loop finds no start for the
/// full-size ellipse, draws a smaller one (a quarter here), and tracks it as well.
#[test]
fn robot_loop_shrinks_the_ellipse_for_a_short_joint_range() {
    let root = env!("CARGO_MANIFEST_DIR");
    let text = std::fs::read_to_string(format!("{root}/robots/two_link_planar.urdf")).unwrap();
    let full = "lower=\"-3.141592653589793\" upper=\"3.141592653589793\"";
    let at = text.rfind(full).expect("joint2's limits");
    let short = format!(
        "{}lower=\"-0.7\" upper=\"0.7\"{}",
        &text[..at],
        &text[at + full.len()..]
    );
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("robot_loop");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("short_elbow.urdf");
    std::fs::write(&path, short).unwrap();
    let wide = robot_loop::run(
        &format!("{root}/robots/two_link_planar.urdf"),
        "ee",
        ["joint1", "joint2"],
        &[],
        30.0,
    )
    .unwrap();
    let o = robot_loop::run(
        path.to_str().unwrap(),
        "ee",
        ["joint1", "joint2"],
        &[],
        30.0,
    )
    .unwrap();
    assert_eq!(o.status, "completed");
    assert!(o.radius < 0.6 * wide.radius, "{o:?} against {wide:?}");
    assert!(
        o.max_ec_last_quarter < 0.1 * o.radius && o.final_ec < 0.1 * o.radius,
        "{o:?}"
    );
}

/// `robot_loop --active J1 J2 J3` (issue 37): the cascade on the redundant arm
/// (`RedundantCascade` in its sampled form: 1 kHz torques, 30 Hz frames, the implicit law on
/// Lambda-hat, the library's k-joint plant 20 % heavier) tracks its ellipse on the three three-joint arms: last-quarter and final
/// |e_c| below a tenth of the radius after 30 s, every joint inside its limits throughout, the
/// null-space posture error below 1 rad.
#[test]
fn robot_loop_runs_the_redundant_cascade_on_three_joints() {
    let root = env!("CARGO_MANIFEST_DIR");
    for (urdf, link, active) in [
        (
            "ur5.urdf",
            "tool0",
            ["shoulder_lift_joint", "elbow_joint", "wrist_1_joint"],
        ),
        ("zebra_zero.urdf", "tool", ["j2", "j3", "j5"]),
        (
            "panda.urdf",
            "panda_hand_tcp",
            ["panda_joint2", "panda_joint4", "panda_joint6"],
        ),
    ] {
        let path = format!("{root}/robots/{urdf}");
        let (o, m) = robot_loop::run_redundant(&path, link, &active, &[], 30.0).unwrap();
        println!("{urdf}: {o:?} {m:?}");
        assert_eq!((o.status.as_str(), m.joints), ("completed", 3), "{urdf}");
        assert!(
            o.max_ec_last_quarter < 0.1 * o.radius && o.final_ec < 0.1 * o.radius,
            "{urdf}: {o:?}"
        );
        assert!(
            m.min_limit_margin > 0.0,
            "{urdf}: a joint left its limits: {m:?}"
        );
        assert!(m.max_posture_error < 1.0, "{urdf}: posture error {m:?}");
    }
}
