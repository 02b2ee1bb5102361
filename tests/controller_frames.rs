//! The controller trusts neither a frame's stamp nor its declared period (issue 31, item 7):
//! a frame stamped after the reading that carries it froze the `frames` image-velocity
//! estimate at zero for the rest of the run, silently; a cascade whose implicit law is declared
//! with period = 1 ms but called every 10 ms diverged, blaming "a gain beyond the range of
//! f64". Both are refused, naming the numbers.

use iivs::control::*;
use iivs::task::{PlanarTask, PlanarTaskSpec};
use nalgebra::Vector2;

fn two_link() -> (iivs::Model, PlanarTaskSpec) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/two_link_planar.urdf");
    (
        iivs::Model::from_urdf_file(path).unwrap(),
        PlanarTaskSpec::new("ee", ["joint1", "joint2"]),
    )
}

fn cascade(smoothing: Smoothing, image_velocity: ImageVelocity) -> CascadeController {
    let (model, spec) = two_link();
    let desired = DesiredTrajectory::new(PaperReference::paper_section_v()).boxed();
    let options = CascadeOptions {
        period: Some(1e-3),
        law: RobustLaw::new(Vector2::new(2.0, 2.0), 1e-2, smoothing).unwrap(),
        image_velocity,
        ..CascadeOptions::paper_section_v()
    };
    CascadeController::new(&model, &spec, desired, options).unwrap()
}

/// The arm at rest at (0.19, 1.67) seen through the identity camera, frame stamped `stamp`.
fn reading(t: f64, stamp: f64, shift: f64) -> Measurement {
    let (model, spec) = two_link();
    let task = PlanarTask::new(&model, &spec).unwrap();
    let q = Vector2::new(0.19, 1.67);
    let y = task.position(&mut task.workspace(), &q).unwrap();
    Measurement::joints(t, q, Vector2::zeros()).with_frame(y + Vector2::new(shift, 0.0), stamp)
}

#[test]
fn a_frame_from_the_future_is_refused_and_the_frames_estimate_goes_on() {
    let mut c = cascade(
        Smoothing::BoundaryLayer,
        ImageVelocity::Frames { cutoff: 50.0 },
    );
    c.reset(&reading(0.0, 0.0, 0.0)).unwrap();
    c.update(&reading(0.01, 0.01, 0.0)).unwrap();
    match c.update(&reading(0.02, 0.5, 0.0)) {
        Err(e @ ControllerError::FrameFromFuture { .. }) => {
            let text = e.to_string();
            assert!(
                text.contains("t = 0.5") && text.contains("t = 0.02"),
                "{text}"
            );
        }
        other => panic!("{other:?}"),
    }
    // The estimate still follows the frames: the image moving at 0.1 /s shows in y_c_dot.
    for k in 3..60 {
        let t = k as f64 * 0.01;
        c.update(&reading(t, t, 0.1 * t)).unwrap();
    }
    let v = c.diagnostics().y_c_dot;
    assert!((v.x - 0.1).abs() < 0.01 && v.y.abs() < 1e-9, "{v:?}");
    // A stamp equal to the reading's time up to rounding is taken.
    c.update(&reading(0.6, 0.6 + 1e-12, 0.06)).unwrap();
}

#[test]
fn an_implicit_law_called_at_another_period_is_refused_naming_both() {
    let mut c = cascade(Smoothing::Implicit, ImageVelocity::Model);
    c.reset(&reading(0.0, 0.0, 0.0)).unwrap();
    c.update(&reading(0.0, 0.0, 0.0)).unwrap(); // a gap of 0 recomputes
    c.update(&reading(1e-3, 1e-3, 0.0)).unwrap();
    c.update(&reading(3e-3, 3e-3, 0.0)).unwrap(); // one tick missed: 2 periods
    match c.update(&reading(13e-3, 13e-3, 0.0)) {
        Err(e @ ControllerError::PeriodMismatch { .. }) => {
            let text = e.to_string();
            assert!(
                text.contains("t = 0.013") && text.contains("period = 0.001"),
                "{text}"
            );
        }
        other => panic!("{other:?}"),
    }
    // Other smoothings do not use the period: the same gap is taken.
    let mut c = cascade(Smoothing::BoundaryLayer, ImageVelocity::Model);
    c.reset(&reading(0.0, 0.0, 0.0)).unwrap();
    c.update(&reading(10e-3, 10e-3, 0.0)).unwrap();
}
