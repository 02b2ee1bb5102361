//! The figures of a run: the paper's Figs. 1-2 (Section V) or Figs. 3-5 (Section VI, pixels).

use std::path::{Path, PathBuf};

use super::Scenario;
use crate::plots::{self, FigureOptions, PlotError};
use crate::records::Records;

/// Draws the scenario's figures into `dir` (created if needed); returns the files written.
/// `theta_star` draws the ideal parameters as reference lines when the camera is known.
pub fn write_figures(
    dir: &Path,
    scenario: &Scenario,
    records: &Records,
    theta_star: Option<Vec<f64>>,
) -> Result<Vec<PathBuf>, PlotError> {
    crate::files::create_dir(dir).map_err(|e| PlotError::Draw {
        path: dir.to_path_buf(),
        message: e.to_string(),
    })?;
    let pixels = scenario.camera.image_unit.as_deref() == Some("px");
    let mut opts = if pixels {
        FigureOptions::experiment()
    } else {
        FigureOptions::simulation()
    };
    opts.theta_star = theta_star;
    if let Some(e) = &scenario.experiment {
        opts.command_unit = if e.cartesian_unit == 1e-3 {
            "mm/s".into()
        } else {
            format!("{} m/s", e.cartesian_unit)
        };
    }
    let mut written = Vec::new();
    let mut draw = |name: &str,
                    f: fn(&Records, &Path, &FigureOptions) -> Result<(), PlotError>|
     -> Result<(), PlotError> {
        let path = dir.join(name);
        f(records, &path, &opts)?;
        written.push(path);
        Ok(())
    };
    if pixels {
        draw("fig3.png", plots::fig3)?;
        draw("fig4.png", plots::fig4)?;
        draw("fig5.png", plots::fig5)?;
    } else {
        draw("fig1.png", plots::fig1)?;
        draw("fig2.png", plots::fig2)?;
    }
    Ok(written)
}
