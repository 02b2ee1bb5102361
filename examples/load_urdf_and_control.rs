//! Load a URDF, build its planar task, instantiate the cascade controller ((41)-(46), (26), (69),
//! rho of (32) from derived bounds) and step it by hand against a plant 20 % heavier than the
//! model: `cargo run --example load_urdf_and_control [SECONDS]`.
use iivs::control::*;
use iivs::task::*;
use iivs::vision::Camera;
use iivs::Model;
use nalgebra::{Vector2, Vector4};

/// Runs `duration` s and returns the image error |e_c| at the start and at the end.
pub fn run(duration: f64) -> Result<(f64, f64), Box<dyn std::error::Error>> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/zebra_zero.urdf");
    let model = Model::from_urdf_file(path)?;
    let spec = PlanarTaskSpec::new("marker", ["j2", "j3"]);
    let task = PlanarTask::new(&model, &spec)?;
    let plant = PlanarTask::new(&model.clone().with_scaled_links(|_| 1.2), &spec)?;
    let (mut ws, mut pws) = (task.workspace(), plant.workspace());
    let camera = Camera::from_rotation_and_discrepancy(0.5, 0.5)?;
    let servo = IiServo::new(IiOptions {
        theta_hat0: Vector4::new(-1.0, 0.8, -0.4, -2.0),
        ..IiOptions::paper_section_v()
    })?;
    let refm = ReferenceModel::new(1.0)?;
    let law = RobustLaw::new(Vector2::new(5.0, 5.0), 1e-2, Smoothing::BoundaryLayer)?;
    let bounds = derive_bounds(&task, &DerivedBoundsOptions::default())?;
    let rho = Rho::derived(&bounds, NominalLaw::Model, 0.25, 0.1);
    let ellipse = Ellipse::new(Vector2::new(0.60, 0.13), Vector2::new(0.05, 0.03), 0.5, 0.0)?;
    let desired = DesiredTrajectory::new(ellipse);
    let mut q = task.inverse_kinematics(&Vector2::new(0.428, 0.533), &Vector2::new(0.5, -1.2))?;
    let (mut qd, mut ystar) = (Vector2::zeros(), desired.initial_state(0.0));
    let y0 = task.position(&mut ws, &q)?;
    let mut ii = servo.initial_state(&camera.project(&y0), &ystar);
    let mut y_m = y0;
    let (dt, mut t, mut e0, mut e_c) = (2e-4, 0.0, None, Vector2::zeros());
    while t < duration {
        let st = task.evaluate(&mut ws, &q, &qd)?;
        let d = desired.eval(t, &ystar);
        let (y_c, ystar_c, ystar_c_dot) = (camera.project(&st.y), d.y, d.y_dot);
        let m = Measurement {
            y_c,
            ystar_c,
            ystar_c_dot,
        };
        e_c = m.y_c - m.ystar_c;
        e0.get_or_insert(e_c.norm());
        let (y_c_dot, ystar_c_ddot) = (camera.project_velocity(&st.yd), d.y_ddot);
        let v_r_dot = servo.output_rate(
            &ii,
            &m,
            &MeasurementRates {
                y_c_dot,
                ystar_c_ddot,
            },
        );
        let v_r = servo.output(&ii, &m);
        let sl = refm.sliding(&st.y, &st.yd, &y_m, &v_r, &v_r_dot);
        let (state, yd_r, ydd_r) = (st, sl.yr_dot, sl.yr_ddot);
        let r = rho.evaluate(&RhoInputs { state, yd_r, ydd_r });
        let f_hat = st.h * sl.yr_ddot + st.d * sl.yr_dot + st.w;
        let tau = st.force_to_torque(&law.force(&f_hat, &sl.s, r));
        // Semi-implicit Euler: the plant, then the controller's own states.
        let dii = servo.derivatives(&ii, &m);
        qd += plant.forward_dynamics(&mut pws, &q, &qd, &tau)? * dt;
        q += qd * dt;
        ystar += desired.derivative(t, &ystar) * dt;
        ii = IiState::from_vector(&(ii.to_vector() + dii.to_vector() * dt));
        y_m += refm.derivative(&y_m, &v_r) * dt;
        t += dt;
    }
    Ok((e0.unwrap_or(0.0), e_c.norm()))
}

#[allow(dead_code)]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let duration = std::env::args().nth(1).map_or(Ok(2.0), |a| a.parse())?;
    let (start, end) = run(duration)?;
    println!("|e_c|: {start:.3e} at t = 0, {end:.3e} at t = {duration} s");
    Ok(())
}
