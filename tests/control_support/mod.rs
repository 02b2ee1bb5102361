//! Shared helpers of the control tests: a fixed-step RK4 and closed loops of the I&I servo with
//! ideal plants.
#![allow(dead_code)]

use iivs::control::{
    DesiredTrajectory, IiServo, IiState, PaperReference, ReferenceSignal, ServoInput,
    ServoInputRates,
};
use nalgebra::{Matrix2, SVector, Vector2};

/// One classical fourth-order Runge-Kutta step.
pub fn rk4<const N: usize>(
    f: &impl Fn(f64, &SVector<f64, N>) -> SVector<f64, N>,
    t: f64,
    x: &SVector<f64, N>,
    h: f64,
) -> SVector<f64, N> {
    let k1 = f(t, x);
    let k2 = f(t + 0.5 * h, &(x + k1 * (0.5 * h)));
    let k3 = f(t + 0.5 * h, &(x + k2 * (0.5 * h)));
    let k4 = f(t + h, &(x + k3 * h));
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
}

/// Closed loop state: [y_c (2); y*_c (2); controller (10)].
pub type X = SVector<f64, 14>;

/// Which ideal plant closes the loop.
#[derive(Clone, Copy)]
pub enum Plant {
    /// dy_c/dt = K_p v (2).
    Velocity,
    /// dy_c/dt = -lambda y_c + lambda y_c0 + K_p v_r ((34) with s = 0, seen through (1)).
    Cascade { lambda: f64, yc0: Vector2<f64> },
}

pub struct Loop<R> {
    pub servo: IiServo,
    pub traj: DesiredTrajectory<R>,
    pub kp: Matrix2<f64>,
    pub plant: Plant,
}

pub struct Split {
    pub y_c: Vector2<f64>,
    pub ystar_c: Vector2<f64>,
    pub ctrl: IiState,
}

pub fn split(x: &X) -> Split {
    Split {
        y_c: x.fixed_rows::<2>(0).into_owned(),
        ystar_c: x.fixed_rows::<2>(2).into_owned(),
        ctrl: IiState::from_vector(&x.fixed_rows::<10>(4).into_owned()),
    }
}

pub fn join(y_c: &Vector2<f64>, ystar_c: &Vector2<f64>, ctrl: &IiState) -> X {
    let mut x = X::zeros();
    x.fixed_rows_mut::<2>(0).copy_from(y_c);
    x.fixed_rows_mut::<2>(2).copy_from(ystar_c);
    x.fixed_rows_mut::<10>(4).copy_from(&ctrl.to_vector());
    x
}

impl<R: ReferenceSignal> Loop<R> {
    pub fn measurement(&self, t: f64, x: &X) -> ServoInput {
        let p = split(x);
        ServoInput {
            y_c: p.y_c,
            ystar_c: p.ystar_c,
            ystar_c_dot: self.traj.derivative(t, &p.ystar_c),
        }
    }

    /// dy_c/dt of the plant for control u (v or v_r).
    pub fn plant_rate(&self, y_c: &Vector2<f64>, u: &Vector2<f64>) -> Vector2<f64> {
        match self.plant {
            Plant::Velocity => self.kp * u,
            Plant::Cascade { lambda, yc0 } => (yc0 - y_c) * lambda + self.kp * u,
        }
    }

    pub fn rates(&self, t: f64, x: &X) -> ServoInputRates {
        let p = split(x);
        let m = self.measurement(t, x);
        let u = self.servo.output(&p.ctrl, &m);
        ServoInputRates {
            y_c_dot: self.plant_rate(&p.y_c, &u),
            ystar_c_ddot: self.traj.eval(t, &p.ystar_c).y_ddot,
        }
    }

    pub fn f(&self, t: f64, x: &X) -> X {
        let p = split(x);
        let m = self.measurement(t, x);
        let u = self.servo.output(&p.ctrl, &m);
        let d = self.servo.derivatives(&p.ctrl, &m);
        join(&self.plant_rate(&p.y_c, &u), &m.ystar_c_dot, &d)
    }

    pub fn step(&self, t: f64, x: &X, h: f64) -> X {
        rk4(&|t, x: &X| self.f(t, x), t, x, h)
    }
}

/// The paper's Section V desired trajectory (66)-(68).
pub fn paper_traj() -> DesiredTrajectory<PaperReference> {
    DesiredTrajectory::new(PaperReference::paper_section_v())
}
