//! The figures of a run (placeholder until the plotting module lands: writes none).

use std::path::{Path, PathBuf};

use super::{Records, Scenario};

/// Draws the scenario's figures into `dir`; returns the files written.
pub fn write_figures(
    _dir: &Path,
    _scenario: &Scenario,
    _records: &Records,
) -> std::io::Result<Vec<PathBuf>> {
    Ok(Vec::new())
}
