//! The column table (issue 30 item 4): docs/columns.md is `iivs scenario --columns`'s output;
//! the header of every kind of run keeps every column it had before the table, in order (other
//! tools read trajectory.csv) with, for an adaptive inner law, a column per base-parameter estimate; the
//! rows hold what the columns say; and the plant's true base parameters that the estimates
//! are compared with reproduce the plant's torques through the regressor (Y_base pi_base =
//! tau by RNEA on the plant, at random states).

mod common;

use iivs::algorithms::{joint_torque_regressor, rnea, Regressor};
use iivs::control::adaptive_law::TaskRegressor;
use iivs::multibody::Data;
use iivs::sim::columns::{self, Layout};
use iivs::sim::{simulate, RunControl, Scenario, Status};

/// trajectory.csv's header as the parallel lists of log.rs wrote it before the table (commit
/// 4046366), with `n` theta columns.
fn header_before_the_table(n: usize, experiment: bool) -> Vec<String> {
    let mut c: Vec<String> = "t y1 y2 yc1 yc2 ycd1 ycd2 ec1 ec2 s1 s2 rho"
        .split(' ')
        .map(String::from)
        .collect();
    c.extend((1..=n).map(|i| format!("theta{i}")));
    let after = "tau1 tau2 q1 q2 qd1 qd2 F1 F2 v1 v2 det_j saturated ecm1 ecm2";
    c.extend(after.split(' ').map(String::from));
    if experiment {
        c.extend(
            "qdcmd1 qdcmd2 qm1 qm2 ycm1 ycm2"
                .split(' ')
                .map(String::from),
        );
    }
    c
}

/// `header` holds every column of `before` in the same order (a column added to the table
/// may sit anywhere; none of the old ones is renamed, dropped or reordered).
fn keeps_in_order(header: &[String], before: &[String], what: &str) {
    let mut rest = header.iter();
    for name in before {
        assert!(
            rest.any(|c| c == name),
            "{what}: {name} missing or out of order in {header:?}"
        );
    }
}

fn zebra(sets: &[&str]) -> Scenario {
    let path = common::repo_path("scenarios/zebra_zero_cascade.toml");
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scenario::from_file(&path, &sets).unwrap()
}

fn adaptive(duration: &str) -> Scenario {
    zebra(&[
        duration,
        "robust.law=\"adaptive\"",
        "robust.adaptive.gamma=0.1",
    ])
}

#[test]
fn docs_columns_md_is_the_commands_output() {
    let ours = columns::reference();
    let committed =
        std::fs::read_to_string(common::repo_path("docs/columns.md")).unwrap_or_default();
    assert!(
        committed == ours,
        "docs/columns.md is not `iivs scenario --columns`'s output: regenerate it with \
         `cargo run -- scenario --columns > docs/columns.md`"
    );
    let out = common::iivs()
        .args(["scenario", "--columns"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    assert_eq!(String::from_utf8(out.stdout).unwrap(), ours);
    // Every fixed column has its row, with its unit.
    for c in columns::BEFORE_THETA
        .iter()
        .chain(&columns::AFTER_THETA)
        .chain(&columns::EXPERIMENT)
    {
        let row = format!("| `{}` | {} | {} |", c.name, c.unit, c.description);
        assert!(ours.contains(&row), "{row}");
    }
}

#[test]
fn every_kind_of_run_keeps_the_header_it_had_and_the_adaptive_law_adds_its_estimates() {
    let section5 = Scenario::load(None, &["sim.duration=0.2".into()]).unwrap();
    let section6 = Scenario::from_file(
        &common::repo_path("scenarios/zebra_zero_section6.toml"),
        &["sim.duration=0.5".into()],
    )
    .unwrap();
    let sampled = zebra(&[
        "sim.duration=0.2",
        "sim.mode=\"sampled\"",
        "robust.smoothing=\"implicit\"",
    ]);
    for (what, s, n, experiment) in [
        ("section 5", section5, 4, false),
        ("section 6", section6, 4, true),
        ("zebra cascade sampled", sampled, 4, false),
    ] {
        let out = simulate(&s, &RunControl::default()).unwrap();
        keeps_in_order(
            &out.records.columns,
            &header_before_the_table(n, experiment),
            what,
        );
        assert!(out.summary.estimates.is_empty(), "{what}");
    }
    let s = adaptive("sim.duration=0.2");
    let out = simulate(&s, &RunControl::default()).unwrap();
    let lp = iivs::sim::Plan::new(&s).unwrap().closed_loop().unwrap();
    let names = TaskRegressor::new(lp.nominal_task()).unwrap().names();
    keeps_in_order(
        &out.records.columns,
        &header_before_the_table(4, false),
        "adaptive",
    );
    // The estimates come last, one per base parameter, named after it.
    let estimates: Vec<String> = names
        .iter()
        .map(|n| n.replacen("pi_", "pi_hat_", 1))
        .collect();
    assert!(
        out.records.columns.ends_with(&estimates),
        "{:?}",
        out.records.columns
    );
    assert_eq!(out.summary.estimates.len(), names.len());
}

/// The rows hold what the table says: e_c = y_c - y*_c exactly (as the loop computes it), the
/// true image error's norm is the summary's, and an adaptive run's estimate columns start at
/// the nominal URDF's base parameters, move, and end at the summary's final values.
#[test]
fn rows_hold_what_the_columns_say() {
    let s = adaptive("sim.duration=2");
    let out = simulate(&s, &RunControl::default()).unwrap();
    assert_eq!(out.summary.status, Status::Completed);
    let r = &out.records;
    let col = |c: &columns::Column| c.of(r).unwrap();
    let (yc1, ycd1, ec1) = (col(&columns::YC1), col(&columns::YCD1), col(&columns::EC1));
    for k in 0..r.len() {
        assert_eq!(ec1[k], yc1[k] - ycd1[k], "row {k}");
    }
    let ec2 = col(&columns::EC2);
    let last = r.len() - 1;
    assert_eq!(ec1[last].hypot(ec2[last]), out.summary.final_ec_norm);
    let lp = iivs::sim::Plan::new(&s).unwrap().closed_loop().unwrap();
    let nominal = TaskRegressor::new(lp.nominal_task()).unwrap().nominal();
    for (i, e) in out.summary.estimates.iter().enumerate() {
        let v = r.column(&e.column).unwrap();
        assert_eq!(v[0], nominal[i], "{}: starts at the URDF's", e.column);
        assert_eq!(v[last], e.final_value, "{}", e.column);
        assert!(v.iter().all(|x| x.is_finite()), "{}", e.column);
        assert!(e.plant.is_some_and(f64::is_finite), "{e:?}");
    }
    let moved = out
        .summary
        .estimates
        .iter()
        .any(|e| (e.final_value - r.column(&e.column).unwrap()[0]).abs() > 0.0);
    assert!(moved, "the estimates never moved");
}

/// The values the estimates are compared with (summary.json's `estimates[].plant`, the
/// figure's lines) are the plant's base parameters: with them, the nominal model's base
/// regressor gives the plant's own torques (RNEA on the plant's model, 20 % heavier than the
/// URDF) at random states, to 1e-9 relative; the URDF's base parameters do not.
#[test]
fn the_plants_true_base_parameters_give_its_torques_through_the_base_regressor() {
    let s = adaptive("sim.duration=0.05");
    let out = simulate(&s, &RunControl::default()).unwrap();
    let truth: Vec<f64> = out
        .summary
        .estimates
        .iter()
        .map(|e| e.plant.unwrap())
        .collect();
    let lp = iivs::sim::Plan::new(&s).unwrap().closed_loop().unwrap();
    let nominal = lp.nominal_task().model().clone();
    let plant = lp.plant.urdf().unwrap().task.model().clone();
    let base = TaskRegressor::new(lp.nominal_task())
        .unwrap()
        .base()
        .clone();
    let nominal_base = TaskRegressor::new(lp.nominal_task()).unwrap().nominal();
    let (mut dn, mut dp, mut reg) = (
        Data::new(&nominal),
        Data::new(&plant),
        Regressor::new(&nominal),
    );
    let mut rng = common::Lcg(7);
    let nv = nominal.nv();
    let mut worst_nominal = 0.0f64;
    for _ in 0..25 {
        let (q, v, a) = (
            rng.vec(nv, -2.0, 2.0),
            rng.vec(nv, -2.0, 2.0),
            rng.vec(nv, -2.0, 2.0),
        );
        let y = joint_torque_regressor(&nominal, &mut dn, &mut reg, &q, &v, &a)
            .unwrap()
            .clone();
        let yb = base.columns(&y);
        let tau = rnea(&plant, &mut dp, &q, &v, &a).unwrap().clone();
        let scale = 1.0 + tau.amax();
        for j in 0..nv {
            let ours: f64 = (0..truth.len()).map(|c| yb[(j, c)] * truth[c]).sum();
            assert!(
                (ours - tau[j]).abs() <= 1e-9 * scale,
                "joint {j}: Y_base pi_base = {ours}, the plant's tau = {}",
                tau[j]
            );
            let urdf: f64 = (0..truth.len()).map(|c| yb[(j, c)] * nominal_base[c]).sum();
            worst_nominal = worst_nominal.max((urdf - tau[j]).abs() / scale);
        }
    }
    // The check can fail: the URDF's parameters miss the plant's torques by far more.
    assert!(worst_nominal > 1e-3, "{worst_nominal:e}");
}

/// A layout without controller signals keeps the header before the table, and the
/// experiment's columns come only with the experiment.
#[test]
fn a_fixed_layout_keeps_the_header_before_the_table() {
    for (n, e) in [(4, false), (6, false), (4, true)] {
        let names = Layout::fixed(n, e).names().to_vec();
        keeps_in_order(&names, &header_before_the_table(n, e), "fixed");
        let has_experiment = columns::EXPERIMENT
            .iter()
            .any(|c| names.iter().any(|x| x == c.name));
        assert_eq!(has_experiment, e);
    }
}

/// `iivs simulate` draws `estimates.png` for an adaptive run (and says so), and a later run of
/// another law into the same folder removes it with the earlier run's other files.
#[test]
fn the_cli_draws_the_estimates_figure_and_a_later_run_removes_it() {
    let dir = common::scratch_dir("columns", "estimates_figure");
    let zebra = common::repo_path("scenarios/zebra_zero_cascade.toml");
    let run = |sets: &[&str]| {
        let mut cmd = common::iivs();
        cmd.arg("simulate").arg(&zebra).arg("--out").arg(&dir);
        for s in ["sim.duration=0.5"].iter().chain(sets) {
            cmd.args(["--set", s]);
        }
        let out = cmd.output().unwrap();
        assert!(out.status.success(), "{out:?}");
        String::from_utf8(out.stdout).unwrap()
    };
    let said = run(&["robust.law=\"adaptive\""]);
    let png = dir.join("estimates.png");
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    assert!(said.contains("estimates.png"), "{said}");
    let said = run(&[]);
    assert!(!png.exists(), "{said}");
    assert!(dir.join("fig1.png").exists());
}
