//! The figures of a run: the paper's Figs. 1-2 (Section V) or Figs. 3-5 (Section VI, pixels),
//! and, for a controller with estimates of the plant (an adaptive inner law's pi-hat),
//! `estimates.png`: each estimate against the plant's true value. A run of three or more
//! joints ([`write_redundant_figures`]) draws Fig. 1 with every joint's torque (the kinematic
//! law: the image errors and its command v), Fig. 2, and `joints.png`: each joint's angle
//! within its limits, the posture error and the Jacobian's smallest singular value.

use std::path::{Path, PathBuf};

use super::columns::{paper_columns, JOINT_Q, JOINT_TAU, POSTURE_ERROR, SIGMA_MIN_J, T, THETA};
use super::log::Estimate;
use super::plan::OutputSettings;
use super::redundant::{RedundantLaw, RedundantPlan};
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

/// Draws a k-joint run's figures into `dir` (created if needed): `fig1.png` (the image errors
/// and every joint's torque; for the kinematic law, the image errors and the command v of
/// (24)), `fig2.png` (the image plane and theta-hat against theta^*) and `joints.png`; returns
/// the files written.
pub fn write_redundant_figures(
    dir: &Path,
    plan: &RedundantPlan,
    records: &Records,
) -> Result<Vec<PathBuf>, PlotError> {
    crate::files::create_dir(dir).map_err(|e| PlotError::Draw {
        path: dir.to_path_buf(),
        message: e.to_string(),
    })?;
    let k = plan.k();
    let names = plan.nominal.active_joints();
    let mut cols = paper_columns(plan.n_params);
    cols.torque = (1..=k)
        .map(|i| joint_series(&JOINT_TAU, i, names))
        .collect();
    let mut opts = FigureOptions::simulation();
    opts.theta_star = Some(plan.theta_star.clone());
    let (fig1, fig2, joints) = (
        dir.join("fig1.png"),
        dir.join("fig2.png"),
        dir.join("joints.png"),
    );
    if let RedundantLaw::Kinematic { .. } = plan.law {
        let title = "Fig. 1 (kinematic law): image errors and the command v of (24)";
        let o = FigureOptions {
            title: Some(title.into()),
            command_unit: "m/s".into(),
            ..opts.clone()
        };
        plots::fig3(records, &cols, &fig1, &o)?;
    } else {
        plots::fig1(records, &cols, &fig1, &opts)?;
    }
    plots::fig2(records, &cols, &fig2, &opts)?;
    let unit = |i: usize| match plan.nominal.model().joints[i - 1].kind.is_rotational() {
        true => "rad",
        false => "m",
    };
    let q: Vec<Series> = (1..=k)
        .map(|i| {
            let s = joint_series(&JOINT_Q, i, names);
            Series::new(s.name, format!("{} ({})", s.label, unit(i)))
        })
        .collect();
    let extra = [
        Series::new(POSTURE_ERROR.name, "|q − q_rest| (rad)"),
        Series::new(SIGMA_MIN_J.name, "σ_min(J) (m/rad)"),
    ];
    let o = FigureOptions {
        height: (250 * (k + extra.len()).div_ceil(2) as u32 + 100).min(4000),
        ..FigureOptions::simulation()
    };
    let t = Series::new(T.name, T.label);
    plots::joints(records, &t, &q, &plan.limits, &extra, &joints, &o)?;
    Ok(vec![fig1, fig2, joints])
}

/// Column `i` of a per-joint family, its legend naming the joint.
fn joint_series(family: &super::columns::Family, i: usize, names: &[String]) -> Series {
    let joint = names.get(i - 1).map_or("", String::as_str);
    Series::new(family.name(i), format!("{} {joint}", family.label(i)))
}
