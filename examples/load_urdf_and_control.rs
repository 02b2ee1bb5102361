//! Load a URDF, build its planar task and the cascade controller object ((41)-(46), (26), the
//! implicit sliding-mode law at 1 kHz, rho of (32) from derived bounds), and run it against a
//! plant 20 % heavier than the model, seen by a camera the controller knows nothing about:
//! `cargo run --example load_urdf_and_control [SECONDS]`.
use iivs::control::*;
use iivs::task::*;
use iivs::vision::Camera;
use iivs::Model;
use nalgebra::{Vector2, Vector4};

/// Runs `duration` s and returns the true image error |e_c| at the start and at the end.
pub fn run(duration: f64) -> Result<(f64, f64), Box<dyn std::error::Error>> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/zebra_zero.urdf");
    let model = Model::from_urdf_file(path)?;
    let spec = PlanarTaskSpec::new("marker", ["j2", "j3"]);
    let task = PlanarTask::new(&model, &spec)?;
    // The controller: nominal model, gains, a desired ellipse in the image. No camera.
    let bounds = derive_bounds(&task, &DerivedBoundsOptions::default())?;
    let period = 1e-3;
    let options = CascadeOptions {
        servo: IiOptions {
            theta_hat0: Vector4::new(-1.0, 0.8, -0.4, -2.0),
            ..IiOptions::paper_section_v()
        },
        law: RobustLaw::new(Vector2::new(5.0, 5.0), 1e-2, Smoothing::Implicit)?,
        rho: Rho::derived(&bounds, NominalLaw::Model, 0.25, 0.1),
        nominal: NominalLaw::Model,
        period: Some(period),
        ..CascadeOptions::paper_section_v()
    };
    let ellipse = Ellipse::new(Vector2::new(0.60, 0.13), Vector2::new(0.05, 0.03), 0.5, 0.0)?;
    let desired = DesiredTrajectory::new(ellipse).boxed();
    let q0 = task.inverse_kinematics(&Vector2::new(0.428, 0.533), &Vector2::new(0.5, -1.2))?;
    let mut ctrl = CascadeController::from_task(task, desired, options)?;
    // The world the controller cannot see: a heavier plant and an uncalibrated camera.
    let plant = PlanarTask::new(&model.clone().with_scaled_links(|_| 1.2)?, &spec)?;
    let mut pws = plant.workspace();
    let camera = Camera::from_rotation_and_discrepancy(0.5, 0.5)?;
    let (mut q, mut qd, mut t) = (q0, Vector2::zeros(), 0.0);
    let image = |pws: &mut TaskWorkspace, q: &Vector2<f64>| -> Result<_, TaskError> {
        Ok(camera.project(&plant.position(pws, q)?))
    };
    ctrl.reset(&Measurement::joints(0.0, q, qd).with_frame(image(&mut pws, &q)?, 0.0))?;
    let (mut e0, mut e_c, mut next_frame) = (None, 0.0, 0.0);
    while t < duration {
        // Encoders every tick, a camera frame at 30 Hz.
        let mut m = Measurement::joints(t, q, qd);
        if t >= next_frame {
            m = m.with_frame(image(&mut pws, &q)?, t);
            next_frame += 1.0 / 30.0;
        }
        let tau = ctrl.update(&m)?.value();
        e_c = (image(&mut pws, &q)? - ctrl.diagnostics().ystar_c).norm();
        e0.get_or_insert(e_c);
        // The plant over one period with the torque held (semi-implicit Euler substeps).
        for _ in 0..10 {
            qd += plant.forward_dynamics(&mut pws, &q, &qd, &tau)? * (period / 10.0);
            q += qd * (period / 10.0);
        }
        t += period;
    }
    Ok((e0.unwrap_or(e_c), e_c))
}

#[allow(dead_code)]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let duration = std::env::args().nth(1).map_or(Ok(2.0), |a| a.parse())?;
    let (start, end) = run(duration)?;
    println!("|e_c|: {start:.3e} at t = 0, {end:.3e} at t = {duration} s");
    Ok(())
}
