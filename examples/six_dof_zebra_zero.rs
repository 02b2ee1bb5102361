//! The Section VI experiment set up from code instead of TOML: the six-dof Zebra Zero (J2 and J3
//! active, the others locked), velocity-controlled, the kinematic I&I law every 35 ms, a
//! proportional joint-velocity loop every 0.52 ms, a pinhole camera 1 m in front at 30 frames/s
//! with one frame of latency. `cargo run --release --example six_dof_zebra_zero [SECONDS]
//! [BACKLASH_RAD]` (default 3 s, no backlash); scenarios/zebra_zero_section6.toml is the same.
use iivs::sim::scenario::{Anchor, GammaField, ReferenceSection, ServoForm};
use iivs::sim::scenario::{ExperimentSection, PinholeSection};
use iivs::sim::{simulate, RunControl, Scenario, Summary};

/// The Section VI set-up for `duration` s with a backlash of `backlash` rad in J2 and J3.
pub fn setup(duration: f64, backlash: f64) -> Scenario {
    // Start from the built-in scenario and replace the robot, camera, law and timing.
    let mut s = Scenario::default_scenario();
    s.name = "six_dof_zebra_zero".into();
    s.robot.urdf = "zebra_zero.urdf".into(); // built into iivs
    s.robot.link = "marker".into(); // the white disc on the wrist
    s.robot.active_joints = ["j2".into(), "j3".into()];
    s.robot.q0 = None;
    s.robot.start_point = Some([0.428, 0.533]);
    s.robot.ik_seed = Some([0.5, -1.2]);
    s.robot.plant_mass_scale = 1.1;
    s.robot.torque_limits = true;
    // As scenarios/zebra_zero_section6.toml: the curve takes j3 past its estimated limit.
    s.robot.position_limits = iivs::sim::scenario::PositionLimits::Ignore;
    s.camera.phi = None;
    s.camera.h = None;
    s.camera.image_unit = Some("px".into());
    s.camera.pinhole = Some(PinholeSection {
        focal_length: 6e-3,
        pixel_pitch: [1e-5, 1e-5],
        distance: 1.0,
        rotation: 0.2,
        principal_point: [320.0, 240.0],
        axis_point: [0.35, 0.50],
        resolution: [640.0, 480.0],
    });
    s.reference = ReferenceSection::Ellipse {
        centre: Some([320.0, 240.0]),
        radii: [60.0, 45.0],
        omega: 0.5,
        phase: 0.0,
        rate: 1.0,
        anchor: Anchor::Image,
        allow_unreachable: false,
    };
    s.servo.form = ServoForm::Kinematic;
    s.servo.gamma = GammaField::Diagonal([2000.0, 2000.0]); // Gamma^-1 = diag(5e-4, 5e-4)
    s.servo.lambda_f = 20.0;
    s.servo.theta0 = [-1.0, 0.0, 0.0, -1.0]; // mm/px
    s.experiment = Some(ExperimentSection {
        visual_period: 35e-3,
        controller_substeps: 5,
        servo_period: 0.52e-3,
        plant_substeps: 1,
        velocity_gain: [60.0, 15.0],
        rotor_inertia: [0.07, 0.05],
        gravity_compensation: true,
        backlash: [backlash, backlash],
        frame_rate: 30.0,
        latency_frames: 1,
        quantization: 1.0,
        noise_std: 0.0,
        seed: 1,
        cartesian_unit: 1e-3,
    });
    s.sim.duration = duration;
    s.sim.divergence_limit = Some(300.0);
    s
}

/// Runs the set-up and returns its summary.
pub fn run(duration: f64, backlash: f64) -> Result<Summary, Box<dyn std::error::Error>> {
    let s = setup(duration, backlash);
    s.validate()?;
    Ok(simulate(&s, &RunControl::default())?.summary)
}

#[allow(dead_code)]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let duration = args.next().map_or(Ok(3.0), |a| a.parse())?;
    let backlash = args.next().map_or(Ok(0.0), |a| a.parse())?;
    let sum = run(duration, backlash)?;
    println!(
        "{:?} after {:.2} s: |e_c| peak {:.2} px, max over the last quarter {:.2} px, RMS {:.2} px",
        sum.status, sum.t_end, sum.peak_ec_norm, sum.max_ec_norm_last_quarter, sum.rms_ec
    );
    println!(
        "theta-hat {:?} (theta* {:?}, mm/px)",
        sum.theta_final, sum.theta_star
    );
    Ok(())
}
