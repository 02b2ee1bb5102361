//! The closed-loop simulator, in the order the data goes through it:
//! [`scenario`] (the file: parse, defaults, `--set`) -> [`plan`] (validated once and resolved
//! by [`build`]: models, camera, sensor stages, the controller kind's factory from [`kinds`],
//! run and output settings; nothing after it reads the scenario) -> [`drive`] (the
//! continuous, sampled and Section VI loops) -> [`log`] (records, status, summary) ->
//! [`output`], [`figures`] and [`animate`] (a run's folder drawn as an animated GIF).
//! [`closed_loop`] holds the parts (plant, camera sensor, controller); the ODE methods are
//! [`crate::ode`], below the simulator. Neither knows the scenario.

// Checks are written `!(x > tol)` on purpose: a NaN fails them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod anchor;
#[cfg(feature = "animation")]
pub mod animate;
pub mod build;
pub mod chatter;
pub mod check;
pub mod closed_loop;
pub mod columns;
pub mod drive;
#[cfg(feature = "figures")]
pub mod figures;
pub mod init;
mod init_common;
mod init_redundant;
pub mod kinds;
pub mod plan;
pub mod plant;
pub mod redundant;
mod redundant_preflight;
mod resolve;
pub mod sensor;
/// The ODE methods, now [`crate::ode`] (below the simulator, used by control as well); this
/// path is kept for callers of `iivs::sim::integrate`.
pub use crate::ode as integrate;
pub mod output;
pub mod preflight;

pub mod log;
mod loop_error;
pub mod scenario;
pub mod seconds;
pub mod tally;

pub use crate::records::Records;
pub use closed_loop::ClosedLoop;
pub use drive::redundant::{RedundantOutcome, RedundantSummary};
pub use drive::simulate_redundant;
pub use drive::{simulate, simulate_loop, simulate_plan, simulate_with};
pub use log::{
    CoordinateSwitch, Coordinates, KeepRows, RowSink, Rows, RunControl, SimOutcome, Status,
    Summary, Verdict, WatchdogEvent,
};
pub use plan::Plan;
pub use redundant::RedundantPlan;
pub use scenario::{Scenario, ScenarioError, DEFAULT_SCENARIO};
