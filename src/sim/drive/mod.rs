//! The drivers: each runs one kind of loop over the same parts (plant, camera sensor,
//! controller object, built by [`super::build`]) into the same [`RunLog`].
//! - [`continuous`]: plant and controller integrated together in continuous time;
//! - [`sampled`]: the controller's discrete update at a period, the plant integrated between
//!   ticks with the command held;
//! - [`experiment`]: the Section VI set-up (camera latency, velocity loop, backlash).

use std::time::Instant;

use super::closed_loop::ClosedLoop;
use super::columns::Layout;
use super::log::{summarize, Rows, RunControl, RunLog, SimOutcome};
use super::plan::{Driver, Plan};
use super::redundant::RedundantPlan;
use super::scenario::{invalid, RhoSection, Scenario, ScenarioError};
use crate::control::VisualState;
use redundant::RedundantOutcome;

pub mod continuous;
pub mod experiment;
pub mod redundant;
mod redundant_sampled;
pub mod sampled;
mod stiffness;
pub(crate) use stiffness::{check_implicit_law, remedy};

/// Validates a scenario into its [`Plan`] and runs it to its end (or to the first fault): a
/// scenario edited after it was parsed is validated again here. Errors are only those that
/// prevent starting (bad URDF, joint pair not planar-projectable, an explicit sampled law
/// unstable at its period, ...); faults during the run end it with a status and keep the
/// records. Every row is kept in memory (at most [`super::log::MAX_ROWS_IN_MEMORY`]).
pub fn simulate(s: &Scenario, control: &RunControl) -> Result<SimOutcome, ScenarioError> {
    simulate_with(s, control, Rows::in_memory())
}

/// [`simulate`], with the rows going where `rows` says: streamed to a [`super::RowSink`] as
/// they are made and kept in memory all, thinned or not at all. The summary's figures are over
/// every row whatever is kept.
pub fn simulate_with(
    s: &Scenario,
    control: &RunControl,
    rows: Rows,
) -> Result<SimOutcome, ScenarioError> {
    let wall = Instant::now();
    // A Ctrl-C during the validation (rho's bounds over a grid of millions of points) stops it.
    // Only that derivation takes long enough to need the watcher thread: a sweep's hundreds of
    // short builds start none (each started and joined one).
    let plan = if matches!(s.robust.rho, RhoSection::Derived { .. }) {
        crate::task::with_cancel(control.cancel, || Plan::new(s))?
    } else {
        Plan::new(s)?
    };
    run_plan(&plan, control, rows, wall)
}

/// Runs a plan ([`Plan::new`]) on a fresh loop, its rows going where `rows` says: what
/// [`simulate_with`] does after validating (a plan runs any number of times, the same way).
pub fn simulate_plan(
    plan: &Plan,
    control: &RunControl,
    rows: Rows,
) -> Result<SimOutcome, ScenarioError> {
    run_plan(plan, control, rows, Instant::now())
}

fn run_plan(
    plan: &Plan,
    control: &RunControl,
    rows: Rows,
    wall: Instant,
) -> Result<SimOutcome, ScenarioError> {
    if plan.run.driver == Driver::Experiment {
        return experiment::run_experiment(plan, control, rows, wall);
    }
    let lp = plan.closed_loop()?;
    run_loop(plan, lp, control, rows, wall)
}

/// Runs a plan's continuous or sampled driver on a loop the caller put together
/// ([`ClosedLoop::from_parts`]: a plant of their own behind [`super::plant::Plant`], the
/// library's camera sensor with its stages ([`Plan::sensor`]), a controller), with the plan's
/// start, run settings and logging. The checks that need the URDF plant at the start (its
/// limits, its inertia) are skipped for other plants, and the plan's pre-flight warnings (made
/// on its URDF plant) are not added. Not for an `[experiment]` plan, whose driver integrates
/// the URDF plant itself.
pub fn simulate_loop(
    plan: &Plan,
    lp: ClosedLoop,
    control: &RunControl,
    rows: Rows,
) -> Result<SimOutcome, ScenarioError> {
    if plan.run.driver == Driver::Experiment {
        return Err(super::scenario::invalid(
            "experiment",
            "simulate_loop runs the continuous and sampled drivers; an [experiment] scenario \
             runs on the URDF plant through simulate",
        ));
    }
    run_loop(plan, lp, control, rows, Instant::now())
}

fn run_loop(
    plan: &Plan,
    mut lp: ClosedLoop,
    control: &RunControl,
    rows: Rows,
    wall: Instant,
) -> Result<SimOutcome, ScenarioError> {
    let x = lp.initial_state(plan)?;
    lp.preflight(plan);
    let mut log = RunLog::new(Layout::new(lp.controller.as_ref(), false), plan, wall, rows)?;
    let cont = if plan.run.driver == Driver::Sampled {
        sampled::run(plan, &mut lp, x, &mut log, control)?;
        None
    } else {
        continuous::run(plan, &mut lp, &x, &mut log, control)
    };
    log.end_rows();
    let mut summary = summarize(plan, &lp, &log);
    if let Some(c) = cont {
        summary.coordinates = Some(c.coordinates);
        summary.coordinate_switch = c.switch;
    }
    Ok(SimOutcome {
        records: log.records,
        summary,
    })
}

/// Runs a k-joint plan to its end (or its first fault), its rows going where `rows` says.
/// Errors are only those that prevent starting.
pub fn simulate_redundant(
    plan: &RedundantPlan,
    control: &RunControl,
    rows: Rows,
) -> Result<RedundantOutcome, ScenarioError> {
    let wall = Instant::now();
    // The state's size: x_offset (2 k, or k for the kinematic law) + 16.
    if plan.sampled {
        return match redundant::x_offset(plan) + VisualState::DIM {
            22 => redundant_sampled::run::<22>(plan, control, rows, wall),
            24 => redundant_sampled::run::<24>(plan, control, rows, wall),
            26 => redundant_sampled::run::<26>(plan, control, rows, wall),
            28 => redundant_sampled::run::<28>(plan, control, rows, wall),
            _ => Err(invalid(
                "robot.active_joints",
                format!("{} joints: the k-joint driver runs 3 to 6", plan.k()),
            )),
        };
    }
    match redundant::x_offset(plan) + VisualState::DIM {
        19 => redundant::run::<19>(plan, control, rows, wall),
        20 => redundant::run::<20>(plan, control, rows, wall),
        21 => redundant::run::<21>(plan, control, rows, wall),
        22 => redundant::run::<22>(plan, control, rows, wall),
        24 => redundant::run::<24>(plan, control, rows, wall),
        26 => redundant::run::<26>(plan, control, rows, wall),
        28 => redundant::run::<28>(plan, control, rows, wall),
        _ => Err(invalid(
            "robot.active_joints",
            format!("{} joints: the k-joint driver runs 3 to 6", plan.k()),
        )),
    }
}
