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
//!
//! With a frame clock in the sensor (`sensor.frame_rate`), the image point reaching the
//! controller is held between frames and jumps when a frame is delivered: the driver stops at
//! every capture and delivery time the sensor announces ([`crate::sim::sensor::CameraSensor::
//! next_event`]), captures and delivers there ([`ClosedLoop::sample`]), and restarts the
//! integrator at the delivery, so that no step straddles a jump of the controller's input.

use super::super::log::{CoordinateSwitch, Coordinates, RunControl, RunLog};

use super::super::closed_loop::{ClosedLoop, LoopError, LoopState};
use super::super::plan::{Plan, RunSettings};
use super::super::scenario::CoordinatesChoice;
use super::stiffness::{unstable_step, FixedStep, RK4_REAL_STABILITY};
use crate::ode::{Integrator, IntegratorKind, Method, Stats, Tolerances};

/// The capacities the continuous loop is integrated at (the ODE methods are fixed-size): the
/// loop's state ([`ClosedLoop::dim`] numbers) goes into the smallest that holds it, the rest
/// padding declared frozen (RODAS4's Jacobian skips it; its derivatives are zero). 20 is the
/// I&I controllers' 4 + 16 exactly, so their arithmetic is that of a loop of their size; the
/// larger ones hold laws with states of their own (an adaptive law's estimates). The error
/// norms of the adaptive methods are RMS over the capacity, so at a padded capacity the
/// tolerances are looser by sqrt(capacity / dim) than at the loop's own size.
pub const CAPACITIES: [usize; 3] = [20, 40, 84];

/// The continuous integration of one run, at capacity `N` (see [`CAPACITIES`]).
pub struct Continuous<const N: usize> {
    kind: IntegratorKind,
    tol: Tolerances,
    rk4_step: f64,
    frozen: [bool; N],
    method: Method<N>,
    pub coordinates: Coordinates,
    /// Whether leaving sliding coordinates is allowed ("auto").
    fall_back: bool,
    pub switch: Option<CoordinateSwitch>,
    t: f64,
    z: [f64; N],
    /// Counters of the integrators already discarded.
    done: Stats,
}

/// Where a continuous run ended up integrating, for the summary.
pub struct RunCoordinates {
    pub coordinates: Coordinates,
    pub switch: Option<CoordinateSwitch>,
}

impl<const N: usize> Continuous<N> {
    /// Starts at `(t, x)` with the scenario's integrator (`sim.integrator`) in its coordinates
    /// (`sim.coordinates`); sliding coordinates apply to the cascade only. `frozen` marks
    /// states that nothing reads and that never change.
    pub fn new(
        lp: &mut ClosedLoop,
        sim: &RunSettings,
        frozen: [bool; N],
        t: f64,
        x: &[f64; N],
    ) -> Result<Self, LoopError> {
        let tol = Tolerances {
            rtol: sim.rtol,
            atol: sim.atol,
            max_step: sim.max_step,
        };
        // Sliding coordinates invert s of (28) at the state's own image point: with a frame
        // clock the controller's is a held frame, so joint coordinates.
        let sliding = sim.coordinates != CoordinatesChoice::Joint
            && lp.uses_sliding_coordinates()
            && lp.sensor.is_live();
        let mut c = Continuous {
            kind: sim.integrator,
            tol,
            rk4_step: sim.rk4_step,
            frozen,
            method: Method::new(sim.integrator, t, x, tol, 1e-5, sim.rk4_step, frozen),
            coordinates: if sliding {
                Coordinates::Sliding
            } else {
                Coordinates::Joint
            },
            fall_back: sim.coordinates == CoordinatesChoice::Auto,
            switch: None,
            t,
            z: *x,
            done: Stats {
                min_step: f64::INFINITY,
                ..Stats::default()
            },
        };
        c.restart(lp, t, x)?;
        c.done = Stats {
            min_step: f64::INFINITY,
            ..Stats::default()
        };
        Ok(c)
    }

    /// A fresh integrator at `(t, x)` in the current coordinates.
    fn restart(&mut self, lp: &mut ClosedLoop, t: f64, x: &[f64; N]) -> Result<(), LoopError> {
        self.done.merge(&self.method.stats());
        self.t = t;
        match self.coordinates {
            Coordinates::Sliding => lp.to_sliding(t, x, &mut self.z)?,
            Coordinates::Joint => self.z = *x,
        }
        self.method = Method::new(
            self.kind,
            t,
            &self.z,
            self.tol,
            1e-5,
            self.rk4_step,
            self.frozen,
        );
        Ok(())
    }

    /// Counters over the whole run.
    pub fn stats(&self) -> Stats {
        let mut s = self.done;
        s.merge(&self.method.stats());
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
        x: &[f64; N],
        reason: String,
    ) -> Result<(), LoopError> {
        self.coordinates = Coordinates::Joint;
        self.switch = Some(CoordinateSwitch { t, reason });
        self.restart(lp, t, x)
    }

    /// Integrates to `t_out` and returns the loop's state there (joint coordinates).
    /// Every evaluation checks `guard` (Ctrl-C and the evaluation budget), so no output
    /// interval can hold a run longer than one evaluation after it is cancelled.
    pub fn advance(
        &mut self,
        lp: &mut ClosedLoop,
        t_out: f64,
        guard: &mut Guard,
    ) -> Result<[f64; N], LoopError> {
        let sliding = self.coordinates == Coordinates::Sliding;
        let leave = self.fall_back;
        let mut f = |t: f64, z: &[f64], dz: &mut [f64]| {
            guard.check(t)?;
            let r = if sliding {
                lp.sliding_derivatives(t, z, dz, leave)
            } else {
                lp.derivatives(t, z, dz)
            };
            r.map_err(|e| e.at(t))
        };
        self.method.advance_to(t_out, &mut self.z, &mut f)?;
        self.t = t_out;
        if sliding {
            let mut x = [0.0; N];
            lp.from_sliding(self.t, &self.z, &mut x)?;
            Ok(x)
        } else {
            Ok(self.z)
        }
    }
}

/// Integrates to `t_out` through the sensor's frame events before it (and at it): at each, the
/// frames due are captured and those due delivered; a delivery restarts the integrator there.
fn advance_through_frames<const N: usize>(
    c: &mut Continuous<N>,
    lp: &mut ClosedLoop,
    t_out: f64,
    guard: &mut Guard,
    log: &mut RunLog,
) -> Result<[f64; N], LoopError> {
    let tiny = 1e-12 * t_out.abs().max(1.0);
    while let Some(te) = lp.sensor.next_event(c.t).filter(|&te| te < t_out - tiny) {
        let xe = c.advance(lp, te, guard)?;
        frame_event(c, lp, te, &xe, log)?;
    }
    let x = c.advance(lp, t_out, guard)?;
    if lp
        .sensor
        .next_event(t_out)
        .is_some_and(|te| te <= t_out + tiny)
    {
        frame_event(c, lp, t_out, &x, log)?;
    }
    Ok(x)
}

/// A frame event at (t, x): capture and deliver; a delivered frame restarts the integration.
fn frame_event<const N: usize>(
    c: &mut Continuous<N>,
    lp: &mut ClosedLoop,
    t: f64,
    x: &[f64; N],
    log: &mut RunLog,
) -> Result<(), LoopError> {
    let (m, lost) = lp.sample(t, x)?;
    log.dropped += lost;
    if m.frame.is_some() {
        c.restart(lp, t, x)?;
    }
    Ok(())
}

/// What bounds a continuous run's time: the cancellation flag and a budget of closed-loop
/// evaluations (`sim.max_evaluations`), both checked at every evaluation.
pub struct Guard<'a> {
    cancel: Option<&'a std::sync::atomic::AtomicBool>,
    evaluations: u64,
    budget: u64,
}

impl<'a> Guard<'a> {
    pub fn new(control: &RunControl<'a>, budget: u64) -> Self {
        Self {
            cancel: control.cancel,
            evaluations: 0,
            budget,
        }
    }

    fn check(&mut self, t: f64) -> Result<(), LoopError> {
        self.evaluations += 1;
        if self
            .cancel
            .is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed))
        {
            return Err(LoopError::Interrupted { t });
        }
        if self.evaluations > self.budget {
            return Err(LoopError::Stalled {
                t,
                evaluations: self.budget,
            });
        }
        Ok(())
    }
}

/// The continuous driver: plant and controller integrated together (the cascade in sliding
/// coordinates, see continuous.rs), rows at `sim.output_rate`; the loop's state `x0` is
/// integrated at the smallest of the [`CAPACITIES`] that holds it.
pub(super) fn run(
    plan: &Plan,
    lp: &mut ClosedLoop,
    x0: &[f64],
    log: &mut RunLog,
    control: &RunControl,
) -> Option<RunCoordinates> {
    let frozen = lp.frozen_states();
    match x0.len() {
        n if n <= CAPACITIES[0] => run_at::<20>(plan, lp, x0, &frozen, log, control),
        n if n <= CAPACITIES[1] => run_at::<40>(plan, lp, x0, &frozen, log, control),
        n if n <= CAPACITIES[2] => run_at::<84>(plan, lp, x0, &frozen, log, control),
        n => {
            let e = LoopError::TooManyStates {
                n,
                max: CAPACITIES[2],
            };
            log.fail(&e, 0.0);
            None
        }
    }
}

/// The row at output sample `(t, x)`.
fn record_row(lp: &mut ClosedLoop, log: &mut RunLog, t: f64, x: &[f64]) {
    match lp.signals(t, x) {
        Ok(mut sig) => {
            // A row counts a saturation at its sample or in the integration since the last row,
            // where a saturation may also have made the run leave sliding coordinates.
            sig.saturated |= lp.take_saturated_since();
            log.saturated += sig.saturated as usize;
            let limit = lp.plant.position_violation(&sig.q);
            let row = log.row(t, &sig, None, lp.controller.as_ref());
            log.push_checked(row, t, &sig, limit);
        }
        Err(e) => log.fail(&e, t),
    }
}

/// `x` and `frozen` in an array of capacity `N`, the padding frozen.
fn padded<const N: usize>(x: &[f64], frozen: &[bool]) -> ([f64; N], [bool; N]) {
    let (mut xa, mut fa) = ([0.0; N], [true; N]);
    xa[..x.len()].copy_from_slice(x);
    fa[..frozen.len()].copy_from_slice(frozen);
    (xa, fa)
}

/// [`run`] at capacity `N`.
fn run_at<const N: usize>(
    plan: &Plan,
    lp: &mut ClosedLoop,
    x0: &[f64],
    frozen: &[bool],
    log: &mut RunLog,
    control: &RunControl,
) -> Option<RunCoordinates> {
    let ((mut x, frozen), run) = (padded::<N>(x0, frozen), &plan.run);
    let dt_out = 1.0 / run.output_rate;
    let n_out = (run.duration * run.output_rate).round() as usize;
    let mut t = 0.0;
    record_row(lp, log, 0.0, &x);
    let rk4 = FixedStep {
        key: "sim.step",
        value: run.rk4_step,
        limit: RK4_REAL_STABILITY,
        what: "integrated by RK4",
        nominal: false,
    };
    let fixed_step = run.integrator == IntegratorKind::Rk4;
    // After each recorded sample (whose signals left the controller's rho at that state).
    let check_step = |lp: &mut ClosedLoop, log: &mut RunLog, t: f64, x: &[f64]| {
        if fixed_step && log.running() {
            let q = LoopState::from_slice(x).q;
            if let Some(why) = unstable_step(&plan.law, lp, &q, &rk4) {
                log.fail(&LoopError::UnstableStep(why), t);
            }
        }
    };
    check_step(lp, log, 0.0, &x);
    if !lp.sensor.is_live() {
        // The frame at t = 0 (the controller was reset with the live view).
        if let Err(e) = lp.sample(0.0, &x) {
            log.fail(&e, 0.0);
        }
    }
    let mut cont = None;
    if log.running() {
        match Continuous::new(lp, run, frozen, 0.0, &x) {
            Ok(c) => cont = Some(c),
            Err(e) => log.fail(&e, 0.0),
        }
    }
    let c = cont.as_mut()?;
    let mut guard = Guard::new(control, run.max_evaluations);
    for k in 1..=n_out {
        if !log.running() {
            break;
        }
        let t_out = k as f64 * dt_out;
        let mut r = advance_through_frames(c, lp, t_out, &mut guard, log);
        if let Err(e) = &r {
            if c.falls_back_on(e) {
                // Continue from the last output sample in joint coordinates (frames captured
                // since are kept: they were taken along the failed attempt).
                let reason = e.to_string();
                r = c
                    .fall_back(lp, t, &x, reason)
                    .and_then(|()| advance_through_frames(c, lp, t_out, &mut guard, log));
            }
        }
        match r {
            Ok(xn) => {
                x = xn;
                t = t_out;
                record_row(lp, log, t, &x);
                check_step(lp, log, t, &x);
            }
            Err(e) => log.fail(&e, t),
        }
        log.poll(control, t, run.duration);
    }
    log.stats = c.stats();
    log.t_end = t;
    cont.map(|c| RunCoordinates {
        coordinates: c.coordinates,
        switch: c.switch,
    })
}
