//! A velocity-controlled arm as a [`Plant`]: the paper's Section VI robot (the Zebra Zero's
//! HCTL-1100 in its proportional velocity mode) around a URDF plant.
//!
//! The command is a joint-velocity set-point qd_cmd. At every tick of the servo
//! ([`Plant::update`], at the driver's servo period) the loop samples the encoders and holds the
//! torque
//!
//! tau = K_v (qd_cmd - qd) (+ G-hat(q), the nominal model's gravity, with gravity compensation),
//!
//! clipped at the URDF effort limits, until the next tick; between ticks the arm moves by
//! (M(q) + R) qdd = tau - C(q, qd) qd - G(q) ([`Plant::derivatives`]), R the motors' inertia
//! reflected through the gears (diagonal), with the URDF plant's end stops when they are on. The
//! state is the motor side: behind a backlash the camera sees the link side (the sensor's
//! backlash stage).

use std::any::Any;

use nalgebra::{Matrix2, Vector2};

use super::{Plant, UrdfPlant};
use crate::control::{clip, Command};
use crate::sim::loop_error::LoopError;
use crate::task::{PlanarTask, TaskError, TaskWorkspace};

/// The velocity loop's settings (the scenario's `[experiment]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoGains {
    /// K_v (N m s/rad) per active joint.
    pub velocity_gain: [f64; 2],
    /// The diagonal of R (kg m^2).
    pub rotor_inertia: [f64; 2],
    /// Whether the loop adds the nominal model's gravity G-hat(q).
    pub gravity_compensation: bool,
}

/// The URDF plant behind a sampled proportional joint-velocity loop (see the module docs).
pub struct VelocityServo {
    /// The arm: its task, limits and end stops (its dynamics are evaluated here, with R).
    pub plant: UrdfPlant,
    /// The model the loop's gravity compensation uses (the controller's nominal one).
    nominal: PlanarTask,
    gain: Vector2<f64>,
    rotor: Matrix2<f64>,
    gravity_compensation: bool,
    /// The torque held since the last tick (after the effort limits).
    tau: Vector2<f64>,
    ws: TaskWorkspace,
    nominal_ws: TaskWorkspace,
}

impl VelocityServo {
    /// The loop `gains` around `plant`, compensating gravity with `nominal`'s when asked.
    pub fn new(plant: UrdfPlant, nominal: PlanarTask, gains: &ServoGains) -> Self {
        let mut ws = plant.task.workspace();
        ws.per_body_terms = false;
        let mut nominal_ws = nominal.workspace();
        nominal_ws.per_body_terms = false;
        Self {
            plant,
            nominal,
            gain: Vector2::from(gains.velocity_gain),
            rotor: Matrix2::from_diagonal(&Vector2::from(gains.rotor_inertia)),
            gravity_compensation: gains.gravity_compensation,
            tau: Vector2::zeros(),
            ws,
            nominal_ws,
        }
    }

    /// The torque the loop holds (applied since its last tick).
    pub fn torque(&self) -> Vector2<f64> {
        self.tau
    }

    /// qdd at (q, qd) under the held torque: (M + R) qdd = tau - C qd - G, the end stops'
    /// acceleration at a stop.
    fn acceleration(
        &mut self,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
    ) -> Result<Vector2<f64>, TaskError> {
        let (task, ws, tau, rotor) = (&self.plant.task, &mut self.ws, self.tau, self.rotor);
        match self.plant.end_stop.filter(|e| e.at_a_stop(q)) {
            Some(stop) => {
                let st = task.evaluate(ws, q, qd)?;
                let (m, r) = (st.m + rotor, tau - st.c * qd - st.g);
                let Some(free) = m.lu().solve(&r) else {
                    return Err(TaskError::NonFinite("qdd"));
                };
                Ok(stop.acceleration(&m, &r, q, qd, free))
            }
            None => task.forward_dynamics_with_rotor(ws, q, qd, &tau, &rotor),
        }
    }
}

impl Plant for VelocityServo {
    /// [qd; qdd] under the torque held since the last [`Plant::update`] (the set-point enters
    /// there).
    fn derivatives(
        &mut self,
        x: &[f64],
        _command: &Command,
        dx: &mut [f64],
    ) -> Result<bool, LoopError> {
        let (x, dx): (&[f64; 4], &mut [f64; 4]) = (slice4(x), slice4_mut(dx));
        let (q, qd) = (Vector2::new(x[0], x[1]), Vector2::new(x[2], x[3]));
        let qdd = self.acceleration(&q, &qd)?;
        *dx = [qd.x, qd.y, qdd.x, qdd.y];
        Ok(false)
    }

    /// The servo's tick: tau = K_v (qd_cmd - qd) (+ G-hat(q)) at the encoders, clipped at the
    /// effort limits and held; returns whether it was clipped. A torque command is applied as
    /// it is (clipped), without the velocity loop.
    fn update(&mut self, x: &[f64], command: &Command) -> Result<bool, LoopError> {
        let (q, qd) = (Vector2::new(x[0], x[1]), Vector2::new(x[2], x[3]));
        let tau = match command {
            Command::JointVelocity(v) => {
                let mut tau = self.gain.component_mul(&(v - qd));
                if self.gravity_compensation {
                    tau += self.nominal.gravity(&mut self.nominal_ws, &q)?;
                }
                tau
            }
            Command::Torque(t) => *t,
        };
        let (tau, saturated) = clip(&tau, &self.plant.effort);
        self.tau = tau;
        Ok(saturated)
    }

    fn applied(&self, command: &Command, qd: &Vector2<f64>) -> (Command, bool) {
        self.plant.applied(command, qd)
    }

    fn end_effector(
        &mut self,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
    ) -> Result<(Vector2<f64>, Vector2<f64>), LoopError> {
        self.plant.end_effector(q, qd)
    }

    fn end_effector_position(&mut self, q: &Vector2<f64>) -> Result<Vector2<f64>, LoopError> {
        self.plant.end_effector_position(q)
    }

    fn position_violation(&self, q: &Vector2<f64>) -> Option<LoopError> {
        self.plant.position_violation(q)
    }

    fn effort_limits(&self) -> Vector2<f64> {
        self.plant.effort
    }

    fn max_rk4_step(&self) -> Option<f64> {
        Plant::max_rk4_step(&self.plant)
    }

    fn urdf(&self) -> Option<&UrdfPlant> {
        Some(&self.plant)
    }

    fn urdf_mut(&mut self) -> Option<&mut UrdfPlant> {
        Some(&mut self.plant)
    }

    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// The state's four numbers [q; qd] (one bounds check for the four reads).
fn slice4(x: &[f64]) -> &[f64; 4] {
    x[..4].try_into().expect("a state of four numbers")
}

/// [`slice4`] for the derivative.
fn slice4_mut(x: &mut [f64]) -> &mut [f64; 4] {
    (&mut x[..4]).try_into().expect("a state of four numbers")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::task::PlanarTaskSpec;
    use crate::Model;

    fn task(scale: f64) -> PlanarTask {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/two_link_planar.urdf");
        let model = Model::from_urdf_file(path).unwrap();
        let model = model.with_scaled_links(|_| scale).unwrap();
        PlanarTask::new(&model, &PlanarTaskSpec::new("ee", ["joint1", "joint2"])).unwrap()
    }

    /// The tick holds K_v (qd_cmd - qd) + G-hat(q) (the nominal model's gravity) clipped at the
    /// effort limits; between ticks (M + R) qdd = tau - C qd - G on the plant's model, whatever
    /// the state passed to the tick.
    #[test]
    fn the_servo_holds_its_torque_and_the_rotor_adds_to_the_inertia() {
        let gains = ServoGains {
            velocity_gain: [6.0, 3.0],
            rotor_inertia: [0.07, 0.05],
            gravity_compensation: true,
        };
        let (plant, nominal) = (task(1.1), task(1.0));
        let mut servo =
            VelocityServo::new(UrdfPlant::new(plant.clone(), true), nominal.clone(), &gains);
        let x = [0.3, -0.7, 0.4, -0.2];
        let (q, v) = (Vector2::new(0.3, -0.7), Vector2::new(1.0, 2.0));
        let saturated = servo.update(&x, &Command::JointVelocity(v)).unwrap();
        let g_hat = nominal.gravity(&mut nominal.workspace(), &q).unwrap();
        let expected = Vector2::new(6.0 * 0.6, 3.0 * 2.2) + g_hat;
        assert!(!saturated && (servo.torque() - expected).norm() < 1e-12);
        let mut dx = [0.0; 4];
        servo
            .derivatives(
                &[0.1, 0.2, -0.5, 0.9],
                &Command::JointVelocity(Vector2::zeros()),
                &mut dx,
            )
            .unwrap();
        let (q1, qd1) = (Vector2::new(0.1, 0.2), Vector2::new(-0.5, 0.9));
        let mut ws = plant.workspace();
        let st = plant.evaluate(&mut ws, &q1, &qd1).unwrap();
        let qdd = Vector2::new(dx[2], dx[3]);
        let rotor = Matrix2::from_diagonal(&Vector2::new(0.07, 0.05));
        let residual = (st.m + rotor) * qdd - (expected - st.c * qd1 - st.g);
        assert!(residual.norm() < 1e-10 * expected.norm(), "{residual}");
        assert_eq!([dx[0], dx[1]], [-0.5, 0.9]);
        // A command beyond the effort limits (100 N m) is clipped and says so.
        let big = Command::JointVelocity(Vector2::new(1e3, 0.0));
        assert!(servo.update(&x, &big).unwrap());
        assert_eq!(servo.torque().x, 100.0);
    }
}
