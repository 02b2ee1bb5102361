//! Every committed result is reproduced by a fresh run: the summaries under docs/ (made by
//! scripts/regenerate_docs.sh) and a sample of the rows of the robustness sweeps under
//! docs/robustness/ (scripts/robustness.sh). Numbers agree to 1e-9 relative, strings and
//! counts exactly; only the wall time is skipped. A change that moves a committed figure
//! fails here: explain it and regenerate the docs with the scripts.
//!
//! At 1e-9 the test allows a change of the order of operations: since the controllers' discrete
//! update takes its RK4 steps with `iivs::ode::rk4_step` (the sum x + h/6 (k1 + 2 k2 + 2 k3 +
//! k4) where it added the four terms one by one), the sampled and Section VI summaries differ
//! from the committed ones by up to 3e-11 relative (zebra_section6's final |e_c|); the
//! continuous ones and the sweeps' rows (all continuous) are equal to the bit.

mod common;

use std::path::Path;

use iivs::sim::{simulate, simulate_with, KeepRows, Rows, RunControl, Scenario};
use serde_json::Value;

/// The runs of scripts/regenerate_docs.sh: docs folder, scenario file, `--set`s.
const DOCS_RUNS: [(&str, Option<&str>, &[&str]); 7] = [
    ("section5", None, &[]),
    (
        "section5_estimated",
        None,
        &["servo.image_velocity=\"model\""],
    ),
    (
        "section5_sampled_1ms",
        None,
        &[
            "sim.mode=\"sampled\"",
            "robust.smoothing=\"implicit\"",
            "sim.control_period=1e-3",
        ],
    ),
    (
        "zebra_cascade",
        Some("scenarios/zebra_zero_cascade.toml"),
        &["sim.duration=60"],
    ),
    (
        "ur5_planar",
        Some("scenarios/ur5_planar.toml"),
        &["sim.duration=60"],
    ),
    (
        "zebra_section6",
        Some("scenarios/zebra_zero_section6.toml"),
        &["sim.duration=60"],
    ),
    (
        "zebra_section6_backlash",
        Some("scenarios/zebra_zero_section6.toml"),
        &["sim.duration=60", "experiment.backlash=[0.03,0.03]"],
    ),
];

fn sets(s: &[&str]) -> Vec<String> {
    s.iter().map(|x| x.to_string()).collect()
}

#[test]
fn every_committed_summary_is_reproduced() {
    let mut report = Vec::new();
    for (folder, file, set) in DOCS_RUNS {
        let s = Scenario::load(file.map(Path::new), &sets(set)).expect("scenario");
        let out = simulate(&s, &RunControl::default()).expect("run");
        let ours = serde_json::to_value(&out.summary).unwrap();
        let text =
            std::fs::read_to_string(common::repo_path(&format!("docs/{folder}/summary.json")))
                .unwrap();
        let committed: Value = serde_json::from_str(&text).unwrap();
        common::summary_differences(folder, &ours, &committed, &["wall_seconds"], &mut report);
    }
    assert!(report.is_empty(), "{}", report.join("\n"));
}

/// The summary figures a sweep row holds: (CSV column, summary field).
const SWEEP_FIGURES: [(&str, &str); 9] = [
    ("status", "status"),
    ("verdict", "verdict"),
    ("max_ec_last_quarter", "max_ec_norm_last_quarter"),
    ("rms_ec", "rms_ec"),
    ("final_ec", "final_ec_norm"),
    ("peak_tau", "peak_tau"),
    ("theta_error", "theta_error"),
    ("saturated_fraction", "saturated_fraction"),
    ("steps", "steps"),
];

/// Every `STRIDE`-th run of each committed sweep (and its last) is rerun alone from its
/// varied keys and compared with its row (all 413 runs take minutes in a debug build).
const STRIDE: usize = 6;

fn check_sweep(name: &str, report: &mut Vec<String>) {
    let dir = common::repo_path(&format!("docs/robustness/{name}"));
    let manifest: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("sweep.json")).unwrap()).unwrap();
    let base = match manifest["scenario"].as_str().unwrap() {
        "embedded" => None,
        file => Some(file.to_string()),
    };
    let base_sets: Vec<String> = manifest["sets"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    let n_varied = manifest["spec"]["vary"].as_array().unwrap().len();
    let mut csv = csv_rows(&std::fs::read_to_string(dir.join("sweep.csv")).unwrap());
    let header = csv.remove(0);
    let last = csv.len() - 1;
    for (i, row) in csv.iter().enumerate() {
        if i % STRIDE != 0 && i != last {
            continue;
        }
        let mut set = base_sets.clone();
        for k in 1..=n_varied {
            set.push(format!("{}={}", header[k], row[k]));
        }
        let s = match Scenario::load(base.as_deref().map(Path::new), &set) {
            Ok(s) => s,
            Err(e) => {
                if row[header.len() - 1] != e.to_string() || row[1 + n_varied] != "refused" {
                    report.push(format!("{name} run {i}: refused ({e}), committed {row:?}"));
                }
                continue;
            }
        };
        let rows = Rows {
            keep: KeepRows::None,
            sink: None,
        };
        let cell = |column: &str| &row[header.iter().position(|h| h == column).unwrap()];
        let summary = match simulate_with(&s, &RunControl::default(), rows) {
            Ok(out) => serde_json::to_value(out.summary).unwrap(),
            Err(e) => {
                if cell("status") != "refused" || *cell("message") != e.to_string() {
                    report.push(format!("{name} run {i}: refused ({e}), committed {row:?}"));
                }
                continue;
            }
        };
        for (column, field) in SWEEP_FIGURES {
            let cell = cell(column);
            let ours = &summary[field];
            let agree = match (ours.as_f64(), cell.parse::<f64>()) {
                (Some(x), Ok(y)) => common::numbers_agree(x, y),
                _ => ours.as_str() == Some(cell.as_str()),
            };
            if !agree {
                report.push(format!(
                    "{name} run {i} {column}: {ours} vs committed {cell}"
                ));
            }
        }
    }
}

/// The cells of a CSV (quoted cells with doubled quotes, as the sweep writes them).
fn csv_rows(text: &str) -> Vec<Vec<String>> {
    text.lines()
        .map(|line| {
            let (mut cells, mut cell, mut quoted) = (Vec::new(), String::new(), false);
            let mut chars = line.chars().peekable();
            while let Some(c) = chars.next() {
                match (c, quoted) {
                    ('"', true) if chars.peek() == Some(&'"') => {
                        cell.push('"');
                        chars.next();
                    }
                    ('"', _) => quoted = !quoted,
                    (',', false) => cells.push(std::mem::take(&mut cell)),
                    _ => cell.push(c),
                }
            }
            cells.push(cell);
            cells
        })
        .collect()
}

#[test]
fn the_committed_sweeps_rows_are_reproduced() {
    let mut report = Vec::new();
    for name in [
        "adaptation",
        "approach",
        "camera/zebra_cascade_friction",
        "camera/zebra_cascade_latencylimit",
        "camera_calibrated",
        "camera_cascade",
        "camera_fixed",
        "camera_ibvs",
        "camera_kinematic_pd",
        "mass",
        "speed_two_link",
        "speed_zebra_zero",
    ] {
        check_sweep(name, &mut report);
    }
    assert!(report.is_empty(), "{}", report.join("\n"));
}
