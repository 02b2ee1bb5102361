//! The continuous closed loop under one of the adaptive (or fixed-step) integrators, in the
//! coordinates that suit it: sliding coordinates for the cascade (s of (28) in place of qd,
//! see [`ClosedLoop::to_sliding`]), joint coordinates otherwise, with a one-way fall-back from
//! the first to the second.
//!
//! Why a fall-back: sliding coordinates put the tolerance on s, which is what the torque of the
//! boundary-layer law (69) is made of. When the torque saturates at the URDF's effort limits, s
//! leaves the layer and the exact solution chatters along the limit; there the torque no longer
//! depends on s and resolving s only costs steps (hundreds of thousands per second). The same
//! holds when rho/epsilon is so large (1e14 for a target far out of reach) that no step above
//! 1e-13 s resolves the layer. Joint coordinates measure the error of qd, which is smooth
//! through both, so the run continues there from the last output sample.

use serde::Serialize;

use super::closed_loop::{ClosedLoop, LoopError, STATE_DIM};
use super::integrate::{rk4_advance, Dopri5, Rosenbrock23, Stats, Tolerances};
use super::rodas::Rodas4;
use super::scenario::SimSection;

/// The state coordinates the integrator works in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Coordinates {
    /// s of (28) in place of the joint velocities (cascade only).
    Sliding,
    /// The loop's own state (q, qd, ...).
    Joint,
}

/// Why and when a run left sliding coordinates.
#[derive(Clone, Debug, Serialize)]
pub struct CoordinateSwitch {
    /// The output sample the run continued from in joint coordinates.
    pub t: f64,
    pub reason: String,
}

enum Method {
    Rodas4(Box<Rodas4<STATE_DIM>>),
    Rosenbrock23(Box<Rosenbrock23<STATE_DIM>>),
    Dopri5(Box<Dopri5<STATE_DIM>>),
    Rk4,
}

/// The continuous integration of one run.
pub struct Continuous {
    name: String,
    tol: Tolerances,
    rk4_step: f64,
    frozen: [bool; STATE_DIM],
    method: Method,
    pub coordinates: Coordinates,
    /// Whether leaving sliding coordinates is allowed ("auto").
    fall_back: bool,
    pub switch: Option<CoordinateSwitch>,
    t: f64,
    z: [f64; STATE_DIM],
    /// Counters of the integrators already discarded, and of RK4.
    done: Stats,
}

impl Continuous {
    /// Starts at `(t, x)` with the scenario's integrator (`sim.integrator`: "rodas4",
    /// "rosenbrock23", "dopri5", "rk4") in its coordinates (`sim.coordinates`: "auto",
    /// "sliding" or "joint"); sliding coordinates apply to the cascade only. `frozen` marks
    /// states that nothing reads and that never change.
    pub fn new(
        lp: &mut ClosedLoop,
        sim: &SimSection,
        frozen: [bool; STATE_DIM],
        t: f64,
        x: &[f64; STATE_DIM],
    ) -> Result<Self, LoopError> {
        let coordinates = sim.coordinates.as_str();
        let tol = Tolerances {
            rtol: sim.rtol,
            atol: sim.atol,
            max_step: sim.max_step,
        };
        let sliding = coordinates != "joint" && lp.uses_sliding_coordinates();
        let mut c = Continuous {
            name: sim.integrator.clone(),
            tol,
            rk4_step: sim.step,
            frozen,
            method: Method::Rk4,
            coordinates: if sliding {
                Coordinates::Sliding
            } else {
                Coordinates::Joint
            },
            fall_back: coordinates == "auto",
            switch: None,
            t,
            z: *x,
            done: Stats {
                min_step: f64::INFINITY,
                ..Stats::default()
            },
        };
        c.restart(lp, t, x)?;
        Ok(c)
    }

    /// A fresh integrator at `(t, x)` in the current coordinates.
    fn restart(
        &mut self,
        lp: &mut ClosedLoop,
        t: f64,
        x: &[f64; STATE_DIM],
    ) -> Result<(), LoopError> {
        self.done.merge(&self.method_stats());
        self.t = t;
        self.z = match self.coordinates {
            Coordinates::Sliding => lp.to_sliding(t, x)?,
            Coordinates::Joint => *x,
        };
        let h0 = 1e-5;
        self.method = match self.name.as_str() {
            "rk4" => Method::Rk4,
            "dopri5" => Method::Dopri5(Box::new(Dopri5::new(self.tol, h0))),
            "rosenbrock23" => Method::Rosenbrock23(Box::new(Rosenbrock23::new(self.tol, h0))),
            _ => {
                let mut r = Rodas4::new(t, self.z, self.tol, h0);
                r.frozen = self.frozen;
                Method::Rodas4(Box::new(r))
            }
        };
        Ok(())
    }

    fn method_stats(&self) -> Stats {
        match &self.method {
            Method::Rodas4(r) => r.stats,
            Method::Rosenbrock23(r) => r.stats,
            Method::Dopri5(d) => d.stats,
            Method::Rk4 => Stats {
                min_step: f64::INFINITY,
                ..Stats::default()
            },
        }
    }

    /// Counters over the whole run.
    pub fn stats(&self) -> Stats {
        let mut s = self.done;
        s.merge(&self.method_stats());
        s
    }

    /// Whether `e`, met in sliding coordinates, is retried in joint coordinates: a step-size
    /// underflow or a saturated command, with `sim.coordinates = "auto"`.
    pub fn falls_back_on(&self, e: &LoopError) -> bool {
        self.fall_back
            && self.coordinates == Coordinates::Sliding
            && matches!(
                e,
                LoopError::StepUnderflow(_) | LoopError::SaturatedInSlidingCoordinates
            )
    }

    /// Leaves sliding coordinates for good, restarting at the output sample `(t, x)`.
    pub fn fall_back(
        &mut self,
        lp: &mut ClosedLoop,
        t: f64,
        x: &[f64; STATE_DIM],
        reason: String,
    ) -> Result<(), LoopError> {
        self.coordinates = Coordinates::Joint;
        self.switch = Some(CoordinateSwitch { t, reason });
        self.restart(lp, t, x)
    }

    /// Integrates to `t_out` and returns the loop's state there (joint coordinates).
    pub fn advance(
        &mut self,
        lp: &mut ClosedLoop,
        t_out: f64,
    ) -> Result<[f64; STATE_DIM], LoopError> {
        let sliding = self.coordinates == Coordinates::Sliding;
        let leave = self.fall_back;
        let mut f = |t: f64, z: &[f64], dz: &mut [f64]| {
            if sliding {
                lp.sliding_derivatives(t, z, dz, leave)
            } else {
                lp.derivatives(t, z, dz)
            }
        };
        match &mut self.method {
            Method::Rodas4(r) => {
                r.advance_to(t_out, &mut self.z, &mut f)?;
                self.t = t_out;
            }
            Method::Rosenbrock23(r) => r.advance(&mut self.t, &mut self.z, t_out, &mut f)?,
            Method::Dopri5(d) => d.advance(&mut self.t, &mut self.z, t_out, &mut f)?,
            Method::Rk4 => rk4_advance(
                &mut self.t,
                &mut self.z,
                t_out,
                self.rk4_step,
                &mut self.done,
                &mut f,
            )?,
        }
        if sliding {
            lp.from_sliding(self.t, &self.z)
        } else {
            Ok(self.z)
        }
    }
}
