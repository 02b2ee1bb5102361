//! The closed-loop simulator: scenarios, the assembled loop, integrators, runs and their files.

// Checks are written `!(x > tol)` on purpose: a NaN fails them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod check;
pub mod closed_loop;
pub mod continuous;
pub mod experiment;
pub mod figures;
// Index loops there read like the methods' formulas.
#[allow(clippy::needless_range_loop)]
pub mod integrate;
pub mod output;

pub mod run;
pub mod scenario;

pub use crate::records::Records;
pub use closed_loop::ClosedLoop;
pub use run::{simulate, RunControl, SimOutcome, Status, Summary};
pub use scenario::{Scenario, ScenarioError, DEFAULT_SCENARIO};
