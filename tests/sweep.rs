//! Sweeps (issue 14): deterministic whatever the thread count, shards that concatenate to the
//! whole, failed runs kept as rows, and the CLI's merge that names what is missing.

use std::path::{Path, PathBuf};

mod common;
use common::{csv_without_wall as without_wall, iivs};

use iivs::sweep::{csv, run_sweep, BaseScenario, Shard, SweepOptions, SweepRow, SweepSpec, Vary};

fn spec(samples: usize) -> SweepSpec {
    SweepSpec::new(
        vec![
            Vary::parse("camera.phi=[-1.5, 0.0, 0.6]").unwrap(),
            Vary::parse("camera.h=uniform(0.2, 2.0)").unwrap(),
            Vary::parse("robot.plant_mass_scale=uniform(0.5, 2)").unwrap(),
        ],
        samples,
        42,
    )
    .unwrap()
}

fn base() -> BaseScenario {
    BaseScenario::embedded(vec!["sim.duration=2".into(), "sim.output_rate=10".into()])
}

/// The rows without their wall times (the only column that may differ between runs).
fn timeless(rows: &[SweepRow]) -> Vec<SweepRow> {
    rows.iter()
        .map(|r| SweepRow {
            wall_seconds: 0.0,
            ..r.clone()
        })
        .collect()
}

fn csv_text(spec: &SweepSpec, rows: &[SweepRow]) -> String {
    csv::to_string(spec, &timeless(rows))
}

#[test]
fn the_same_seed_gives_the_same_csv_with_one_and_two_threads_and_shards_concatenate() {
    let spec = spec(3);
    let run = |threads, shard| {
        let opts = SweepOptions {
            threads: Some(threads),
            ..SweepOptions::default()
        };
        run_sweep(&base(), &spec, shard, &opts)
    };
    let one = run(1, Shard::whole());
    let two = run(2, Shard::whole());
    assert_eq!(one.rows.len(), 9);
    assert!(one.complete && two.complete);
    assert_eq!(csv_text(&spec, &one.rows), csv_text(&spec, &two.rows));
    // Three shards, concatenated in order, are the whole sweep.
    let mut joined = Vec::new();
    for index in 1..=3 {
        joined.extend(run(2, Shard { index, count: 3 }).rows);
    }
    assert_eq!(csv_text(&spec, &joined), csv_text(&spec, &one.rows));
    // A refused run (condition (15) fails at phi = -1.5 for small h) is a row with its reason.
    let refused: Vec<&SweepRow> = one.rows.iter().filter(|r| r.status == "refused").collect();
    assert!(!refused.is_empty());
    assert!(refused.iter().all(|r| r.message.contains("condition (15)")));
    assert!(refused.iter().all(|r| r.condition15 == Some(false)));
    let completed = one.rows.iter().filter(|r| r.status == "completed").count();
    assert!(completed >= 3, "{:?}", one.rows);
    // The draws are what the seed says: another seed moves them.
    let other = SweepSpec {
        seed: 43,
        ..spec.clone()
    };
    assert_ne!(other.values(4), spec.values(4));
}

fn tmp(name: &str) -> PathBuf {
    common::scratch_dir("sweep", name)
}

#[test]
fn sharded_cli_runs_merge_to_the_unsharded_sweep_and_merge_names_what_is_missing() {
    let dir = tmp("cli");
    let args = |out: &Path, shard: Option<&str>| {
        let mut c = iivs();
        c.args([
            "sweep",
            "--vary",
            "camera.phi=-0.4:0.4:3",
            "--vary",
            "camera.h=uniform(0.5,2)",
            "--samples",
            "2",
            "--seed",
            "5",
            "--set",
            "sim.duration=1",
            "--no-figure",
            "--out",
        ]);
        c.arg(out);
        if let Some(s) = shard {
            c.args(["--shard", s]);
        }
        let o = c.output().unwrap();
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
    };
    args(&dir.join("whole"), None);
    for i in 1..=4 {
        args(&dir.join(format!("s{i}")), Some(&format!("{i}/4")));
    }
    let merge = |shards: &[&str]| {
        let mut c = iivs();
        c.args(["sweep-merge", "--no-figure", "--out"])
            .arg(dir.join("merged"));
        for s in shards {
            c.arg(dir.join(s));
        }
        c.output().unwrap()
    };
    let o = merge(&["s3", "s1", "s4", "s2"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let whole = without_wall(&dir.join("whole/sweep.csv"));
    assert_eq!(whole.len(), 7);
    assert_eq!(without_wall(&dir.join("merged/sweep.csv")), whole);
    // Merging into one of the shards is refused, and leaves that shard as it was.
    let s1 = std::fs::read_to_string(dir.join("s1/sweep.json")).unwrap();
    let mut c = iivs();
    c.args(["sweep-merge", "--no-figure", "--out"])
        .arg(dir.join("s1/../s1"));
    for s in ["s1", "s2", "s3", "s4"] {
        c.arg(dir.join(s));
    }
    let o = c.output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("is the shard folder") && err.contains("s1"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("s1/sweep.json")).unwrap(),
        s1
    );
    // A missing shard and an unfinished one are named.
    let o = merge(&["s1", "s2", "s4"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert!(err.contains("missing shards: 3 (of 4)"), "{err}");
    assert!(err.contains("shards to rerun: 3\n"), "{err}");
    // A folder without a manifest (a task that failed before writing) is named, not fatal.
    std::fs::create_dir_all(dir.join("s3_failed")).unwrap();
    let o = merge(&["s1", "s2", "s3_failed", "s4"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert!(err.contains("s3_failed"), "{err}");
    assert!(err.contains("shards to rerun: 3\n"), "{err}");
    // Shard 2 as an interrupted task leaves it: its first row only, and complete = false.
    let manifest = dir.join("s2/sweep.json");
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&manifest).unwrap()).unwrap();
    assert_eq!(m["rows"], 2);
    m["rows"] = 1.into();
    m["complete"] = false.into();
    std::fs::write(&manifest, m.to_string()).unwrap();
    let csv = std::fs::read_to_string(dir.join("s2/sweep.csv")).unwrap();
    let first_row: Vec<&str> = csv.lines().take(2).collect();
    std::fs::write(dir.join("s2/sweep.csv"), first_row.join("\n") + "\n").unwrap();
    let o = merge(&["s1", "s2", "s3", "s4"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("shard 2") && err.contains("did not finish: 1 of 2 runs"),
        "{err}"
    );
    assert!(err.contains("shards to rerun: 2\n"), "{err}");
}

#[test]
fn bad_sweep_specifications_are_refused_before_running() {
    for (args, want) in [
        (vec!["--vary", "camera.phi=1:0"], "lo:hi:n"),
        (vec!["--vary", "camera.phii=0:1:3"], "camera"),
        (
            vec!["--vary", "camera.phi=0:1:3", "--shard", "5/4"],
            "--shard",
        ),
        (
            vec!["--vary", "camera.phi=0:1:3", "--threads", "0"],
            "--threads",
        ),
        (
            vec!["--vary", "camera.phi=0:1:3", "--samples", "0"],
            "error: --samples must be at least 1",
        ),
        (
            vec!["--vary", "camera.phi=0:1:4000", "--samples", "4000"],
            "error: the --vary grid points times --samples make more than",
        ),
    ] {
        let o = iivs().arg("sweep").args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}");
        assert!(err.contains(want), "{args:?}: {err}");
        // A message about the whole sweep has no stray "--vary :" prefix.
        assert!(!err.contains("--vary :"), "{args:?}: {err}");
    }
}

/// More threads than runs: only as many threads as runs are started, and the summary says so.
#[test]
fn a_sweep_starts_no_more_threads_than_runs() {
    let out = tmp("threads");
    let o = iivs()
        .args(["sweep", "--vary", "camera.phi=0:1:3", "--threads", "1000"])
        .args(["--set", "sim.duration=0.2", "--no-figure", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(text.contains("on 3 threads"), "{text}");
}

/// The PNG's width and height, from its IHDR chunk.
fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(&b[1..4], b"PNG", "{} is not a PNG", path.display());
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20))
}

#[test]
fn a_sweep_draws_its_figure_for_a_grid_and_for_random_draws() {
    let dir = tmp("figure");
    for (name, extra) in [
        ("heat", vec!["--vary", "camera.h=[0.5,1.0]"]),
        (
            "scatter",
            vec!["--vary", "camera.h=uniform(0.5,1)", "--samples", "2"],
        ),
    ] {
        let out = dir.join(name);
        let o = iivs()
            .args([
                "sweep",
                "--vary",
                "camera.phi=-0.2:0.2:2",
                "--set",
                "sim.duration=1",
            ])
            .args(&extra)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert_eq!(png_size(&out.join("sweep.png")), (1000, 760), "{name}");
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap())
                .unwrap();
        assert_eq!(m["rows"], 4);
        assert_eq!(m["complete"], true);
    }
}

/// More shards than runs (a job array rounded up): the empty shards succeed, say so, and merge
/// with the others into the whole sweep.
#[test]
fn empty_shards_say_so_and_still_merge() {
    let dir = tmp("empty_shards");
    let shard = |i: usize| {
        let out = dir.join(format!("s{i}"));
        let o = iivs()
            .args(["sweep", "--vary", "camera.phi=0:0.2:2", "--no-figure"])
            .args(["--set", "sim.duration=0.2", "--shard", &format!("{i}/3")])
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let texts: Vec<String> = (1..=3).map(shard).collect();
    let empty = texts
        .iter()
        .filter(|t| t.contains("no runs fall in this shard"))
        .count();
    assert_eq!(empty, 1, "{texts:?}");
    // No summary has a blank counts line.
    assert!(texts.iter().all(|t| !t.contains("\n  \n")), "{texts:?}");
    let o = iivs()
        .args(["sweep-merge", "--no-figure", "--out"])
        .arg(dir.join("merged"))
        .args((1..=3).map(|i| dir.join(format!("s{i}"))))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(without_wall(&dir.join("merged/sweep.csv")).len(), 3);
}

/// A shard whose sweep.json or sweep.csv was edited or cut is named, counts as missing (its
/// number goes into "shards to rerun"), and never aborts the merge: a shard count of 1e18 used
/// to be allocated as a table of 1e18 entries (an out-of-memory abort).
#[test]
fn tampered_shards_are_named_and_rerun_not_merged() {
    let dir = tmp("tampered_shards");
    for i in 1..=2 {
        let o = iivs()
            .args(["sweep", "--vary", "camera.phi=0:0.3:4", "--no-figure"])
            .args(["--set", "sim.duration=0.2", "--shard", &format!("{i}/2")])
            .arg("--out")
            .arg(dir.join(format!("s{i}")))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let json = dir.join("s2/sweep.json");
    let csv = dir.join("s2/sweep.csv");
    let (good_json, good_csv) = (
        std::fs::read_to_string(&json).unwrap(),
        std::fs::read_to_string(&csv).unwrap(),
    );
    let merge = || {
        let o = iivs()
            .args(["sweep-merge", "--no-figure", "--out"])
            .arg(dir.join("merged"))
            .args([dir.join("s1"), dir.join("s2")])
            .output()
            .unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    assert_eq!(merge().0, Some(0), "{}", merge().1);
    let edit = |key: &str, value: serde_json::Value| {
        let mut m: serde_json::Value = serde_json::from_str(&good_json).unwrap();
        let (outer, inner) = key
            .split_once('.')
            .map_or((key, None), |(a, b)| (a, Some(b)));
        match inner {
            Some(k) => m[outer][k] = value,
            None => m[outer] = value,
        }
        std::fs::write(&json, serde_json::to_string(&m).unwrap()).unwrap();
    };
    type Tamper<'a> = Box<dyn Fn() + 'a>;
    let cases: Vec<(Tamper, &str)> = vec![
        (
            Box::new(|| edit("shard.count", 1_000_000_000_000_000_000u64.into())),
            "outside 1 <= I <= N",
        ),
        (
            Box::new(|| edit("shard.index", 0.into())),
            "outside 1 <= I <= N",
        ),
        (
            Box::new(|| edit("runs", serde_json::json!([3, 1]))),
            "are not shard 2/2's block",
        ),
        (
            Box::new(|| edit("total_runs", 9.into())),
            "is not the 4 runs of its spec",
        ),
        (
            Box::new(|| edit("rows", 1.into())),
            "disagree with its 2 runs",
        ),
        (
            Box::new(|| {
                let cut: Vec<&str> = good_csv.lines().take(2).collect();
                std::fs::write(&csv, cut.join("\n") + "\n").unwrap();
            }),
            "sweep.csv: holds 1 rows, sweep.json says 2",
        ),
        (
            Box::new(|| std::fs::write(&csv, good_csv.replacen("\n2,", "\n0,", 1)).unwrap()),
            "sweep.csv: holds run 0, outside the shard's runs 2..4",
        ),
    ];
    for (tamper, says) in cases {
        std::fs::write(&json, &good_json).unwrap();
        std::fs::write(&csv, &good_csv).unwrap();
        tamper();
        let (code, err) = merge();
        assert_eq!(code, Some(1), "{says}: {err}");
        assert!(err.contains(says) && err.contains("s2"), "{says}: {err}");
        assert!(err.contains("shards to rerun: 2\n"), "{says}: {err}");
    }
}

/// A sweep's folder is checked before any run, as simulate's is: a directory where sweep.csv,
/// sweep.json or sweep.png goes was found only after every run, when the results could not be
/// written ("Is a directory"), and an earlier sweep's sweep.png stayed beside a new sweep's
/// CSV drawn without a figure. Refused first, naming the path; an earlier sweep's files are
/// removed (and listed), others left alone. The same for sweep-merge's --out.
#[test]
fn a_sweep_folder_is_checked_and_cleared_before_the_runs() {
    let dir = tmp("folder_checked");
    let sweep = |out: &Path, more: &[&str]| {
        iivs()
            .args([
                "sweep",
                "--vary",
                "camera.phi=[0.1,0.2]",
                "--set",
                "sim.duration=1",
            ])
            .args(more)
            .arg("--out")
            .arg(out)
            .output()
            .unwrap()
    };
    for name in ["sweep.csv", "sweep.json", "sweep.png"] {
        let out = dir.join(format!("taken_{name}"));
        std::fs::create_dir_all(out.join(name)).unwrap();
        let o = sweep(&out, &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(
            err.contains(&out.join(name).display().to_string()) && err.contains("not a file"),
            "{name}: {err}"
        );
        assert!(o.stdout.is_empty(), "{name}: it swept first");
    }
    // An earlier sweep's figure does not stay beside a sweep that draws none.
    let out = dir.join("again");
    assert_eq!(sweep(&out, &[]).status.code(), Some(0));
    assert!(out.join("sweep.png").exists());
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let o = sweep(&out, &["--no-figure"]);
    assert_eq!(o.status.code(), Some(0));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("removed an earlier sweep's"), "{stdout}");
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["notes.txt", "sweep.csv", "sweep.json"]);
    // sweep-merge's --out: checked before merging, named.
    let merged = dir.join("merged");
    std::fs::create_dir_all(merged.join("sweep.json")).unwrap();
    let o = iivs()
        .args(["sweep-merge", "--out"])
        .arg(&merged)
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains(&merged.join("sweep.json").display().to_string())
            && err.contains("not a file"),
        "{err}"
    );
}

/// A shard whose sweep.csv does not hold exactly the runs its sweep.json says (a row lost or
/// doubled by an edit or a copy, or the CSV of another run of that shard beside this JSON):
/// the merge believed sweep.json alone and wrote a merged sweep.json saying "complete", 5 of 5
/// runs, beside a CSV with 4. Refused, naming the shard, its CSV and the rerun line.
#[test]
fn a_shard_whose_csv_does_not_hold_its_runs_is_not_merged() {
    let dir = tmp("csv_checked");
    let shard = |i: usize| {
        let out = dir.join(format!("s{i}"));
        let o = iivs()
            .args([
                "sweep",
                "--vary",
                "camera.phi=0:1:6",
                "--set",
                "sim.duration=0.5",
                "--no-figure",
                "--shard",
                &format!("{i}/3"),
                "--out",
            ])
            .arg(&out)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(0));
        out
    };
    let dirs: Vec<PathBuf> = (1..=3).map(shard).collect();
    let merge = || {
        iivs()
            .args(["sweep-merge", "--no-figure", "--out"])
            .arg(dir.join("merged"))
            .args(&dirs)
            .output()
            .unwrap()
    };
    assert_eq!(merge().status.code(), Some(0));
    let csv = dirs[1].join("sweep.csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 3, "header and two runs");
    for bad in [
        format!("{}\n{}\n", lines[0], lines[1]),
        format!("{}\n{}\n{}\n{}\n", lines[0], lines[1], lines[2], lines[2]),
        format!("{}\n{}\n{}\n", lines[0], lines[2], lines[1]),
    ] {
        std::fs::write(&csv, &bad).unwrap();
        let o = merge();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{bad}: {err}");
        assert!(
            err.contains(&csv.display().to_string()) && err.contains("shards to rerun: 2"),
            "{err}"
        );
    }
}

/// Each row records where its run took dy_c/dt from (issue 32: the two-link sweeps of
/// docs/robustness.md ran on the perfect sensor without a word in their files), as the run's
/// summary.json does: "auto" resolved by the mode (continuous here: the sensor), a varied
/// source per run, and the column read back from sweep.csv.
#[test]
fn each_row_records_its_image_velocity_source() {
    let spec = SweepSpec::new(
        vec![Vary::parse(r#"servo.image_velocity=["auto", "model", "frames", "sensor"]"#).unwrap()],
        1,
        1,
    )
    .unwrap();
    let base = BaseScenario::embedded(vec!["sim.duration=0.05".into()]);
    let out = run_sweep(&base, &spec, Shard::whole(), &SweepOptions::default());
    let sources: Vec<&str> = out.rows.iter().map(|r| r.image_velocity.as_str()).collect();
    assert_eq!(
        sources,
        ["sensor", "model", "frames", "sensor"],
        "{:?}",
        out.rows
    );
    assert!(
        out.rows.iter().all(|r| r.status == "completed"),
        "{:?}",
        out.rows
    );
    let back = csv::parse_rows(&csv::to_string(&spec, &out.rows), 1).unwrap();
    let read: Vec<&str> = back.iter().map(|r| r.image_velocity.as_str()).collect();
    assert_eq!(read, sources);
    assert!(csv::header(&spec).ends_with(",image_velocity,message"));
}

/// A sweep of a three-joint scenario (issue 37): each row is the k-joint run's summary (the
/// same run made alone gives the same figures, bit for bit), with condition (15) and the
/// certificate of (59)-(62) checked; varying `robot.active_joints` between
/// three and two joints runs each on its path, and the two-joint run of a file with a
/// `[posture]` table is a refused row naming the key; the sweep is the same on one thread and
/// on two.
#[test]
fn a_k_joint_sweep_rows_are_its_runs_summaries() {
    use iivs::sim::scenario::RedundantScenario;
    use iivs::sim::{simulate_redundant, RedundantPlan, Rows, RunControl};
    let path = common::repo_path("scenarios/ur5_three_joint.toml");
    let base = BaseScenario::from_file(&path, vec!["sim.duration=3".into()]).unwrap();
    let spec = SweepSpec::new(
        vec![
            Vary::parse("camera.phi=[0.2, -0.4]").unwrap(),
            Vary::parse(
                r#"robot.active_joints=[["shoulder_lift_joint", "elbow_joint", "wrist_1_joint"], ["shoulder_lift_joint", "elbow_joint"]]"#,
            )
            .unwrap(),
        ],
        1,
        7,
    )
    .unwrap();
    let run = |threads| {
        let opts = SweepOptions {
            threads: Some(threads),
            ..SweepOptions::default()
        };
        run_sweep(&base, &spec, Shard::whole(), &opts)
    };
    let (one, two) = (run(1), run(2));
    assert!(one.complete && two.complete);
    assert_eq!(csv_text(&spec, &one.rows), csv_text(&spec, &two.rows));
    assert_eq!(one.rows.len(), 4);
    for row in &one.rows {
        let three = row.values[1].contains("wrist_1_joint");
        if !three {
            assert_eq!(row.status, "refused", "{row:?}");
            assert!(row.message.starts_with("posture: "), "{}", row.message);
            continue;
        }
        assert_eq!(row.status, "completed", "{row:?}");
        assert_eq!((row.condition15, row.certificate), (Some(true), Some(true)));
        assert_eq!(row.image_velocity, "model");
        let sets = [
            "sim.duration=3".to_string(),
            format!("camera.phi={}", row.values[0]),
        ];
        let r = RedundantScenario::from_file(&path, &sets).unwrap();
        let plan = RedundantPlan::new(&r).unwrap();
        let alone = simulate_redundant(&plan, &RunControl::default(), Rows::in_memory())
            .unwrap()
            .summary;
        assert_eq!(row.max_ec_last_quarter, alone.max_ec_norm_last_quarter);
        assert_eq!(row.final_ec, alone.final_ec_norm);
        assert_eq!(row.rms_ec, alone.rms_ec);
        assert_eq!(row.peak_tau, alone.peak_tau.unwrap());
        assert_eq!(row.theta_error, alone.theta_error);
        assert_eq!(
            (row.steps, row.evaluations),
            (alone.steps, alone.evaluations)
        );
        assert_eq!(row.verdict, alone.verdict.to_string());
    }
}
