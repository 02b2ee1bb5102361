//! The figures of a run: the paper's Figs. 1-2 (Section V) or Figs. 3-5 (Section VI, pixels),
//! and, for a controller with estimates of the plant (an adaptive inner law's pi-hat),
//! `estimates.png`: each estimate against the plant's true value.

use std::path::{Path, PathBuf};

use super::columns::{paper_columns, T, THETA};
use super::log::Estimate;
use super::plan::OutputSettings;
use crate::plots::{self, FigureOptions, PaperColumns, PlotError, Series};
use crate::records::Records;

/// A paper figure.
type Figure = fn(&Records, &PaperColumns, &Path, &FigureOptions) -> Result<(), PlotError>;

/// Draws the figures of a run (its plan's output settings) into `dir` (created if needed);
/// returns the files written. `theta_star` draws the ideal parameters as reference lines when
/// the camera is known; `estimates` (the summary's) adds `estimates.png` when there are any.
pub fn write_figures(
    dir: &Path,
    output: &OutputSettings,
    records: &Records,
    theta_star: Option<Vec<f64>>,
    estimates: &[Estimate],
) -> Result<Vec<PathBuf>, PlotError> {
    crate::files::create_dir(dir).map_err(|e| PlotError::Draw {
        path: dir.to_path_buf(),
        message: e.to_string(),
    })?;
    let pixels = output.pixels;
    let mut opts = if pixels {
        FigureOptions::experiment()
    } else {
        FigureOptions::simulation()
    };
    opts.theta_star = theta_star;
    if let Some(unit) = output.cartesian_unit {
        opts.command_unit = if unit == 1e-3 {
            "mm/s".into()
        } else {
            format!("{unit} m/s")
        };
    }
    let n_params = (1..).take_while(|&i| records.has(&THETA.name(i))).count();
    let cols = paper_columns(n_params);
    let mut written = Vec::new();
    let mut draw = |name: &str, f: Figure| -> Result<(), PlotError> {
        let path = dir.join(name);
        f(records, &cols, &path, &opts)?;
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
    if !estimates.is_empty() {
        written.push(estimates_figure(dir, records, estimates)?);
    }
    Ok(written)
}

/// `estimates.png`: each estimate's column against the plant's true value.
fn estimates_figure(
    dir: &Path,
    records: &Records,
    estimates: &[Estimate],
) -> Result<PathBuf, PlotError> {
    let series: Vec<Series> = estimates
        .iter()
        .map(|e| Series::new(e.column.clone(), e.column.clone()))
        .collect();
    let truth: Vec<f64> = estimates
        .iter()
        .map(|e| e.plant.unwrap_or(f64::NAN))
        .collect();
    let opts = FigureOptions {
        height: (250 * estimates.len().div_ceil(2).max(1) as u32 + 100).min(4000),
        title: Some("Estimates pi-hat against the plant's base parameters (thin lines)".into()),
        ..FigureOptions::simulation()
    };
    let path = dir.join("estimates.png");
    let t = Series::new(T.name, T.label);
    plots::estimates(records, &t, &series, &truth, &path, &opts)?;
    Ok(path)
}
