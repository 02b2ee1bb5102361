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
use super::scenario::{Scenario, ScenarioError};

pub mod continuous;
pub mod experiment;
pub mod sampled;
mod stiffness;

/// Runs a validated scenario to its end (or to the first fault). Errors are only those that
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
    if s.experiment.is_some() {
        return experiment::run_experiment(s, control, rows);
    }
    let wall = Instant::now();
    let lp = ClosedLoop::new(s)?;
    run_loop(s, lp, control, rows, wall)
}

/// Runs a validated scenario's continuous or sampled driver on a loop the caller put together
/// ([`ClosedLoop::from_parts`]: a plant of their own behind [`super::plant::Plant`], the
/// library's camera sensor with its stages, a controller), with the scenario's start, run
/// settings and logging. The checks that need the URDF plant (its limits at the start, the
/// pre-flight) are skipped for other plants. Not for an `[experiment]` scenario, whose driver
/// integrates the URDF plant itself.
pub fn simulate_loop(
    s: &Scenario,
    lp: ClosedLoop,
    control: &RunControl,
    rows: Rows,
) -> Result<SimOutcome, ScenarioError> {
    if s.experiment.is_some() {
        return Err(super::scenario::invalid(
            "experiment",
            "simulate_loop runs the continuous and sampled drivers; an [experiment] scenario              runs on the URDF plant through simulate",
        ));
    }
    run_loop(s, lp, control, rows, Instant::now())
}

fn run_loop(
    s: &Scenario,
    mut lp: ClosedLoop,
    control: &RunControl,
    rows: Rows,
    wall: Instant,
) -> Result<SimOutcome, ScenarioError> {
    let x = lp.initial_state(s)?;
    lp.preflight(s)?;
    let mut log = RunLog::new(Layout::new(lp.controller.as_ref(), false), s, wall, rows)?;
    let cont = if s.sim.mode.is_sampled() {
        sampled::run(s, &mut lp, x, &mut log, control)?;
        None
    } else {
        continuous::run(s, &mut lp, &x, &mut log, control)
    };
    log.end_rows();
    let mut summary = summarize(s, &lp, &log, 1.0);
    if let Some(c) = cont {
        summary.coordinates = Some(c.coordinates);
        summary.coordinate_switch = c.switch;
    }
    Ok(SimOutcome {
        records: log.records,
        summary,
    })
}
