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
