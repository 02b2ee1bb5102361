//! Sweeps that lose nothing and merge nothing wrong (issue 31, items 3, 5, 6 and 8): rows
//! streamed to sweep.csv as runs finish, so a sweep killed hard or on a full disk keeps every
//! finished row and `--resume` runs only the rest; shards of other inputs (an edited URDF,
//! another iivs) or whose files disagree with their rows are not merged; untrusted files are
//! refused, not panicked on, before --out is touched; the runs are validated, not the base.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{csv_without_wall as without_wall, iivs};

fn tmp(name: &str) -> PathBuf {
    common::scratch_dir("sweep_reliability", name)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Forty runs of 1.5 s of Section V, one thread: long enough to be killed in the middle.
const SWEEP: [&str; 8] = [
    "sweep",
    "--vary",
    "camera.phi=-0.3:0.3:40",
    "--set",
    "sim.duration=1.5",
    "--threads",
    "1",
    "--no-figure",
];

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Killed with SIGKILL in the middle (as the OOM killer or Slurm would), a sweep leaves every
/// run that finished before in sweep.csv (they were lost with the process: the rows existed
/// only in memory) and a sweep.json saying it did not finish; sweep-merge names the runs
/// missing; `--resume` runs only those (the kept rows are not rerun: their wall times stay)
/// and the result equals the sweep run in one go.
#[cfg(unix)]
#[test]
fn a_sweep_killed_hard_keeps_its_finished_rows_and_resumes_with_the_rest() {
    let dir = tmp("killed");
    let whole = dir.join("whole");
    let o = iivs()
        .args(SWEEP)
        .arg("--out")
        .arg(&whole)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = dir.join("killed");
    let mut child = Command::new(env!("CARGO_BIN_EXE_iivs"))
        .args(SWEEP)
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    let rows = |p: &Path| std::fs::read_to_string(p).map_or(0, |t| t.lines().count().max(1) - 1);
    while rows(&out.join("sweep.csv")) < 3 && started.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let kept = without_wall(&out.join("sweep.csv"));
    let all = without_wall(&whole.join("sweep.csv"));
    assert!(
        kept.len() > 3 && kept.len() < all.len(),
        "{} rows",
        kept.len()
    );
    assert_eq!(
        kept[..],
        all[..kept.len()],
        "the kept rows are the sweep's first ones"
    );
    let m = json(&out.join("sweep.json"));
    assert_eq!(m["complete"], false, "{m}");
    // The merge names what is missing, and writes nothing.
    let o = iivs()
        .args(["sweep-merge", "--no-figure", "--out"])
        .arg(dir.join("merged"))
        .arg(&out)
        .output()
        .unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let n = kept.len() - 1;
    assert!(
        err.contains(&format!(
            "did not finish: {n} of 40 runs, missing runs {n}..39"
        )),
        "{err}"
    );
    assert!(err.contains("shards to rerun: 1\n"), "{err}");
    assert!(!dir.join("merged").join("sweep.csv").exists());
    // --resume: the missing runs only.
    let before = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let o = iivs()
        .args(SWEEP)
        .args(["--resume", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains(&format!("kept {n} finished rows")),
        "{stdout}"
    );
    assert_eq!(without_wall(&out.join("sweep.csv")), all);
    let after = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let kept_lines: Vec<&str> = before.lines().take(n + 1).collect();
    assert_eq!(after.lines().take(n + 1).collect::<Vec<_>>(), kept_lines);
    let m = json(&out.join("sweep.json"));
    assert_eq!(
        (m["complete"].clone(), m["rows"].clone()),
        (true.into(), 40.into())
    );
    // A resume against another sweep's files is refused, naming them.
    let o = iivs()
        .args(SWEEP)
        .args(["--seed", "3", "--resume", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("another sweep's files"),
        "{}",
        stderr(&o)
    );
}

/// A sweep.csv that cannot be written to the end (a full disk; here `ulimit -f`, which fails
/// the same writes with EFBIG): the sweep stops at the first failed write, the file keeps the
/// whole rows before it (no partial line), sweep.json says how many, and the error names the
/// file and the cause. 4 000 computed runs used to be lost this way.
#[cfg(target_os = "linux")]
#[test]
fn a_full_disk_stops_the_sweep_and_keeps_the_rows_written() {
    let out = tmp("file_size_limit");
    let script = format!(
        "ulimit -f 4 && trap '' XFSZ && exec '{}' sweep --vary camera.phi=-0.3:0.3:40 --set sim.duration=0.2 --no-figure --out '{}'",
        env!("CARGO_BIN_EXE_iivs"),
        out.display()
    );
    let o = Command::new("bash").args(["-c", &script]).output().unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("sweep.csv") && err.contains("File too large") && err.contains("--resume"),
        "{err}"
    );
    let text = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    assert!(text.ends_with('\n'), "a partial last line");
    let rows = text.lines().count() - 1;
    assert!(rows > 3 && rows < 40, "{rows} rows");
    let m = json(&out.join("sweep.json"));
    assert_eq!(m["rows"], rows, "{m}");
    assert_eq!(m["complete"], false, "{m}");
    // Without the limit, --resume finishes it.
    let o = iivs()
        .args([
            "sweep",
            "--vary",
            "camera.phi=-0.3:0.3:40",
            "--set",
            "sim.duration=0.2",
        ])
        .args(["--no-figure", "--resume", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(json(&out.join("sweep.json"))["rows"], 40);
}

/// Two shards of one sweep, each in its folder: (dir, [shard 1, shard 2]).
fn two_shards(name: &str, scenario: Option<&Path>) -> (PathBuf, [PathBuf; 2]) {
    let dir = tmp(name);
    let shard = |i: usize| {
        let out = dir.join(format!("s{i}"));
        let mut c = iivs();
        c.arg("sweep");
        if let Some(s) = scenario {
            c.arg(s);
        }
        let o = c
            .args(["--vary", "camera.phi=0:0.3:4", "--set", "sim.duration=0.2"])
            .args(["--no-figure", "--shard", &format!("{i}/2"), "--out"])
            .arg(&out)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        out
    };
    let s = [shard(1), shard(2)];
    (dir, s)
}

fn merge(dir: &Path, shards: &[PathBuf]) -> Output {
    iivs()
        .args(["sweep-merge", "--no-figure", "--out"])
        .arg(dir.join("merged"))
        .args(shards)
        .output()
        .unwrap()
}

/// Shards run against different model files (one link's mass edited between them) or by
/// another iivs version are of different sweeps: the fingerprint covered the scenario text and
/// the overrides only, and they merged without a word.
#[test]
fn shards_of_other_model_files_or_another_iivs_are_not_merged() {
    let dir = tmp("foreign_inputs");
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = dir.join("arm.urdf");
    let original = std::fs::read_to_string(common::robot_path("two_link_planar")).unwrap();
    std::fs::write(&urdf, &original).unwrap();
    let scenario = dir.join("s.toml");
    let text = std::fs::read_to_string(common::repo_path("scenarios/paper_section5.toml"))
        .unwrap_or_else(|_| iivs::sim::DEFAULT_SCENARIO.to_string());
    let text = text
        .lines()
        .map(|l| {
            if l.trim_start().starts_with("urdf =") {
                "urdf = \"arm.urdf\"".to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(&scenario, text).unwrap();
    let out = |i: usize| dir.join(format!("s{i}"));
    let run = |i: usize| {
        let o = iivs()
            .arg("sweep")
            .arg(&scenario)
            .args(["--vary", "camera.phi=0:0.3:4", "--set", "sim.duration=0.2"])
            .args(["--no-figure", "--shard", &format!("{i}/2"), "--out"])
            .arg(out(i))
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    };
    run(1);
    let m1 = json(&out(1).join("sweep.json"));
    let inputs = m1["inputs"].as_array().unwrap();
    assert!(inputs[0].as_str().unwrap().starts_with("iivs "), "{m1}");
    assert!(inputs[1].as_str().unwrap().contains("arm.urdf"), "{m1}");
    // Shard 2 against the URDF with a link 1 % heavier.
    std::fs::write(&urdf, edit_first_mass(&original)).unwrap();
    run(2);
    let o = merge(&dir, &[out(1), out(2)]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("of another sweep") && err.contains("robot.urdf=") && err.contains("arm.urdf"),
        "{err}"
    );
    // The same URDF again: they merge. Then shard 2 as if made by another iivs.
    std::fs::write(&urdf, &original).unwrap();
    run(2);
    assert_eq!(merge(&dir, &[out(1), out(2)]).status.code(), Some(0));
    let path = out(2).join("sweep.json");
    let mut m = json(&path);
    m["inputs"][0] = "iivs 0.0.1".into();
    m["fingerprint"] = "0123456789abcdef".into();
    std::fs::write(&path, m.to_string()).unwrap();
    let err = stderr(&merge(&dir, &[out(1), out(2)]));
    assert!(err.contains("iivs 0.0.1, not iivs "), "{err}");
}

/// The first `<mass value="M"` of a URDF with M one per cent larger.
fn edit_first_mass(urdf: &str) -> String {
    let key = "<mass value=\"";
    let at = urdf.find(key).unwrap() + key.len();
    let end = at + urdf[at..].find('"').unwrap();
    let mass: f64 = urdf[at..end].parse().unwrap();
    format!("{}{}{}", &urdf[..at], mass * 1.01, &urdf[end..])
}

/// A shard whose sweep.json status counts disagree with its rows, or whose rows' varied
/// values are not the spec's for their run, merged as if it were right.
#[test]
fn every_field_of_a_shard_is_checked_against_its_rows() {
    let (dir, s) = two_shards("fields", None);
    assert_eq!(merge(&dir, &s).status.code(), Some(0));
    let (json_path, csv_path) = (s[1].join("sweep.json"), s[1].join("sweep.csv"));
    let (good_json, good_csv) = (
        std::fs::read_to_string(&json_path).unwrap(),
        std::fs::read_to_string(&csv_path).unwrap(),
    );
    let mut m: serde_json::Value = serde_json::from_str(&good_json).unwrap();
    m["statuses"] = serde_json::json!({"completed": 1, "diverged": 1});
    std::fs::write(&json_path, m.to_string()).unwrap();
    let err = stderr(&merge(&dir, &s));
    assert!(
        err.contains("status counts") && err.contains("shards to rerun: 2"),
        "{err}"
    );
    std::fs::write(&json_path, &good_json).unwrap();
    // Run 2's phi is 0.2 (0:0.3:4): 0.25 is not its value.
    let edited: String = good_csv
        .lines()
        .map(|l| match l.strip_prefix("2,") {
            Some(rest) => format!("2,0.25,{}\n", rest.split_once(',').unwrap().1),
            None => format!("{l}\n"),
        })
        .collect();
    assert_ne!(edited, good_csv);
    std::fs::write(&csv_path, edited).unwrap();
    let err = stderr(&merge(&dir, &s));
    assert!(err.contains("run 2's varied values [0.25]"), "{err}");
}

/// Everything read from a shard's sweep.json goes through the command line's checks: "vary":
/// [] made sweep-merge panic (index out of bounds, exit 101) after it had cleared --out.
#[test]
fn an_untrusted_sweep_json_is_refused_before_out_is_touched() {
    let (dir, s) = two_shards("untrusted", None);
    assert_eq!(merge(&dir, &s).status.code(), Some(0));
    let merged_csv = std::fs::read_to_string(dir.join("merged/sweep.csv")).unwrap();
    let path = s[1].join("sweep.json");
    let good: serde_json::Value = json(&path);
    for (edit, says) in [
        (serde_json::json!([]), "at least one --vary"),
        (
            serde_json::json!([{"key": "camera.phi", "range": {"list": []}}]),
            "the list is empty",
        ),
        (
            serde_json::json!([{"key": "camera.phi", "range": {"uniform": {"lo": -1e308, "hi": 1e308}}}]),
            "overflows",
        ),
    ] {
        let mut m = good.clone();
        m["spec"]["vary"] = edit;
        std::fs::write(&path, m.to_string()).unwrap();
        let o = merge(&dir, &s);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{says}: {err}");
        assert!(
            err.contains(says) && err.contains("sweep.json"),
            "{says}: {err}"
        );
        assert_eq!(
            std::fs::read_to_string(dir.join("merged/sweep.csv")).unwrap(),
            merged_csv,
            "--out was touched"
        );
    }
}

/// The runs are validated, not the base: a base that needs a varied key to be valid sweeps;
/// a sweep whose every run is refused exits 1 with the first reason (it exited 0); a range
/// whose width overflows is refused when parsed (it said `invalid type: string "inf.0"`).
#[test]
fn the_runs_are_validated_not_the_base_and_no_valid_run_is_a_failure() {
    let out = tmp("runs_not_base");
    let o = iivs()
        .args(["sweep", "--vary", "sim.mode=[\"sampled\"]"])
        .args([
            "--set",
            "robust.smoothing=\"implicit\"",
            "--set",
            "sim.duration=0.2",
        ])
        .args(["--no-figure", "--out"])
        .arg(out.join("a"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let rows = without_wall(&out.join("a/sweep.csv"));
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[1][2], "completed", "{rows:?}");
    let o = iivs()
        .args([
            "sweep",
            "--vary",
            "servo.lambda_f=[-1, -2]",
            "--no-figure",
            "--out",
        ])
        .arg(out.join("b"))
        .output()
        .unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("no run of the sweep is valid") && err.contains("servo.lambda_f"),
        "{err}"
    );
    assert_eq!(
        without_wall(&out.join("b/sweep.csv")).len(),
        3,
        "the refusals are rows"
    );
    for range in [
        "uniform(-1e308,1e308)",
        "-1e308:1e308:3",
        "loguniform(1e-300,1e300)",
    ] {
        let o = iivs()
            .args(["sweep", "--vary", &format!("camera.h={range}"), "--out"])
            .arg(out.join("c"))
            .output()
            .unwrap();
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(
            err.contains("overflows") && err.contains(range),
            "{range}: {err}"
        );
        assert!(o.stdout.is_empty());
    }
}

/// The sink of `run_sweep` gets every row in run order whatever the threads (the CLI appends
/// each to sweep.csv as it comes); a sink error stops the sweep there; skipped runs (a resume)
/// give no row and still count as done.
#[test]
fn the_sink_gets_rows_in_run_order_and_its_error_stops_the_sweep() {
    use iivs::sweep::{run_sweep, BaseScenario, Shard, SweepOptions, SweepSpec, Vary};
    use std::sync::Mutex;
    let base = BaseScenario::embedded(vec!["sim.duration=0.1".into()]);
    let spec = SweepSpec::new(vec![Vary::parse("camera.phi=-0.3:0.3:9").unwrap()], 1, 1).unwrap();
    let seen = Mutex::new(Vec::new());
    let sink = |r: &iivs::sweep::SweepRow| {
        seen.lock().unwrap().push(r.run);
        Ok(())
    };
    let opts = SweepOptions {
        threads: Some(3),
        sink: Some(&sink),
        ..SweepOptions::default()
    };
    let out = run_sweep(&base, &spec, Shard::whole(), &opts);
    assert!(out.complete && out.sink_error.is_none());
    assert_eq!(*seen.lock().unwrap(), (0..9).collect::<Vec<_>>());
    assert_eq!(
        out.rows.iter().map(|r| r.run).collect::<Vec<_>>(),
        (0..9).collect::<Vec<_>>()
    );
    // The third row cannot be written: the sweep stops, the first two are its rows.
    let failing = |r: &iivs::sweep::SweepRow| {
        if r.run == 2 {
            Err(std::io::Error::other("disk full"))
        } else {
            Ok(())
        }
    };
    let opts = SweepOptions {
        threads: Some(1),
        sink: Some(&failing),
        ..SweepOptions::default()
    };
    let out = run_sweep(&base, &spec, Shard::whole(), &opts);
    assert_eq!(out.sink_error.as_deref(), Some("disk full"));
    assert!(!out.complete);
    assert_eq!(out.rows.iter().map(|r| r.run).collect::<Vec<_>>(), [0, 1]);
    // Even runs skipped: the odd ones only, and complete.
    let skip = |k: usize| k % 2 == 0;
    let opts = SweepOptions {
        threads: Some(2),
        skip: Some(&skip),
        ..SweepOptions::default()
    };
    let out = run_sweep(&base, &spec, Shard::whole(), &opts);
    assert!(out.complete);
    assert_eq!(
        out.rows.iter().map(|r| r.run).collect::<Vec<_>>(),
        [1, 3, 5, 7]
    );
}

/// `scripts/slurm/merge DIR` merges DIR, wherever the sweep lies now (it followed the path the
/// tasks recorded in DIR/sweep.args: a moved or copied sweep was merged from, and into, the old
/// place), and takes more shards than a command line holds (the folders were arguments of one
/// command: "Argument list too long" past about 35 000 shards of short paths). Here 12 000
/// shards under a folder with a 200-character name: 2.7 MB of paths, past Linux's 2 MiB for a
/// command's arguments, at a tenth of the files of 100 000 (`IIVS_TEST_SHARDS=100000` runs
/// that many: 38 s here). The shards are those of a 2-run sweep: three run by iivs (two with a
/// run each, one empty), the other empty ones copies of the empty one with their own index and
/// block.
#[cfg(unix)]
#[test]
fn slurm_merge_follows_its_folder_and_takes_more_shards_than_a_command_line() {
    let n: usize = std::env::var("IIVS_TEST_SHARDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(12_000);
    let dir = tmp("slurm_merge_moved");
    let old = dir.join("old").join("x".repeat(200));
    let sweep = |i: usize| {
        let o = iivs()
            .args([
                "sweep",
                "--vary",
                "camera.phi=[0.1, 0.2]",
                "--set",
                "sim.duration=0.2",
            ])
            .args(["--no-figure", "--shard", &format!("{i}/{n}"), "--out"])
            .arg(old.join(format!("shard_{i}")))
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    };
    for i in [1, n / 2, n] {
        sweep(i);
    }
    let template = json(&old.join("shard_1/sweep.json"));
    let header = std::fs::read_to_string(old.join("shard_1/sweep.csv")).unwrap();
    for i in (2..n).filter(|&i| i != n / 2) {
        let mut m = template.clone();
        m["shard"]["index"] = i.into();
        let at = (2 * i) / n;
        m["runs"] = serde_json::json!([at, at]);
        let d = old.join(format!("shard_{i}"));
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("sweep.json"), m.to_string()).unwrap();
        std::fs::write(d.join("sweep.csv"), &header).unwrap();
    }
    std::fs::write(
        old.join("sweep.args"),
        format!(
            "SUBMIT_DIR={d}\nSWEEP_DIR={o}\nSHARDS={n}\nRECORDED_IIVS={b}\nSWEEP_ARGS=( )\n",
            d = dir.display(),
            o = old.display(),
            b = env!("CARGO_BIN_EXE_iivs")
        ),
    )
    .unwrap();
    let new = dir.join("moved").join("y".repeat(200));
    std::fs::create_dir_all(new.parent().unwrap()).unwrap();
    std::fs::rename(&old, &new).unwrap();
    // The shard folders as arguments would take this much (each path, its NUL and pointer).
    let paths: usize = (1..=n)
        .map(|i| new.join(format!("shard_{i}")).as_os_str().len() + 9)
        .sum();
    assert!(
        paths > 2 << 20,
        "{paths} bytes of paths: fits a command line"
    );
    let o = Command::new(common::repo_path("scripts/slurm/merge"))
        .arg(&new)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("where the sweep is now"),
        "{}",
        stderr(&o)
    );
    let rows = without_wall(&new.join("sweep.csv"));
    assert_eq!(rows.len(), 3, "{rows:?}");
    assert_eq!((rows[1][1].as_str(), rows[2][1].as_str()), ("0.1", "0.2"));
    assert!(!old.exists(), "the merge wrote to the old place");
    std::fs::remove_dir_all(&dir).unwrap();
}
