//! Merging the shards of a sweep: every shard 1..N present, finished and of the same sweep,
//! then their rows concatenated in shard order, which is the unsharded sweep's CSV.
//!
//! When shards are missing or unfinished, the error ends with a line
//! `shards to rerun: 3,5-7` (job-array syntax, as for `sbatch --array=`), which
//! `scripts/slurm/merge` turns into the command that reruns just those tasks.

use std::path::{Path, PathBuf};

use super::spec::{Shard, MAX_RUNS, MAX_SHARDS};
use super::SweepManifest;

/// A shard folder's manifest and CSV text.
pub struct ShardFiles {
    pub dir: PathBuf,
    pub manifest: SweepManifest,
    pub csv: String,
}

/// Reads `dir/sweep.json` and `dir/sweep.csv`.
pub fn read_shard(dir: &Path) -> Result<ShardFiles, String> {
    let read = |name: &str| {
        let p = dir.join(name);
        crate::files::read_text_limited(&p, 1 << 30).map_err(|e| format!("{}: {e}", p.display()))
    };
    let manifest: SweepManifest = serde_json::from_str(&read("sweep.json")?)
        .map_err(|e| format!("{}: {e}", dir.join("sweep.json").display()))?;
    Ok(ShardFiles {
        dir: dir.to_path_buf(),
        manifest,
        csv: read("sweep.csv")?,
    })
}

/// Reads every folder of `dirs` and merges them: a folder without a readable manifest or CSV
/// is one more problem named in the error (its shard then counts as missing), not the end of
/// the check.
pub fn merge_dirs(dirs: &[PathBuf]) -> Result<(SweepManifest, String, usize), String> {
    let mut shards = Vec::new();
    let mut problems = Vec::new();
    for d in dirs {
        match read_shard(d) {
            Ok(s) => shards.push(s),
            Err(e) => problems.push(format!("unreadable shard folder: {e}")),
        }
    }
    if shards.is_empty() && !dirs.is_empty() {
        problems.push("no shard folder has a readable sweep.json and sweep.csv".into());
        return Err(problems.join("\n"));
    }
    let n = shards.len();
    check_and_merge(&shards, problems).map(|(m, csv)| (m, csv, n))
}

/// Checks that `shards` are all the shards of one sweep, each complete, and returns the
/// merged manifest and CSV. Errors name the missing, failed, duplicated or foreign shards.
pub fn merge(shards: &[ShardFiles]) -> Result<(SweepManifest, String), String> {
    check_and_merge(shards, Vec::new())
}

/// Shard numbers in job-array syntax: consecutive ones as ranges, `1-3,5`.
pub fn array_ranges(indices: &[usize]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < indices.len() {
        let mut j = i;
        while j + 1 < indices.len() && indices[j + 1] == indices[j] + 1 {
            j += 1;
        }
        out.push(if j > i {
            format!("{}-{}", indices[i], indices[j])
        } else {
            indices[i].to_string()
        });
        i = j + 1;
    }
    out.join(",")
}

/// What is inconsistent in a shard's files, judged by themselves: a shard outside
/// `1 <= I <= N <= MAX_SHARDS`, runs that are not shard I/N's block of the sweep's, more rows
/// than runs, a `complete` flag that disagrees with the rows, or a CSV whose rows are not the
/// manifest's (a hand-edited or truncated file).
fn inconsistency(s: &ShardFiles) -> Option<String> {
    let m = &s.manifest;
    let Shard { index, count } = m.shard;
    let (file, why) = if !(1 <= index && index <= count && count <= MAX_SHARDS) {
        let why = format!("shard {index}/{count} is outside 1 <= I <= N <= {MAX_SHARDS}");
        ("sweep.json", why)
    } else if m.total_runs > MAX_RUNS || m.spec.runs() != m.total_runs {
        let why = format!(
            "total_runs {} is not the {} runs of its spec",
            m.total_runs,
            m.spec.runs()
        );
        ("sweep.json", why)
    } else if m.runs
        != [
            m.shard.runs(m.total_runs).start,
            m.shard.runs(m.total_runs).end,
        ]
    {
        let why = format!(
            "runs {:?} are not shard {index}/{count}'s block of {} runs",
            m.runs, m.total_runs
        );
        ("sweep.json", why)
    } else if m.rows > m.runs[1] - m.runs[0] || m.complete != (m.rows == m.runs[1] - m.runs[0]) {
        let why = format!(
            "rows {} and complete = {} disagree with its {} runs",
            m.rows,
            m.complete,
            m.runs[1] - m.runs[0]
        );
        ("sweep.json", why)
    } else {
        ("sweep.csv", csv_problem(s)?)
    };
    Some(format!("{}: {why}", s.dir.join(file).display()))
}

/// Why a shard's sweep.csv is not the one its sweep.json describes: empty, another header,
/// another row count, or rows that are not runs of its block in increasing order (a sweep
/// writes them so; a row lost, doubled or moved by an edit or a copy, or the CSV of another run
/// of the shard). For a finished shard that means exactly its runs `runs[0]..runs[1]`. None if
/// it is.
fn csv_problem(s: &ShardFiles) -> Option<String> {
    let m = &s.manifest;
    let header = super::csv::header(&m.spec);
    match super::csv::records(&s.csv).first() {
        None => return Some("it is empty".into()),
        Some(h) if super::csv::records(&header).first() != Some(h) => {
            return Some("its header is not this sweep's".into())
        }
        Some(_) => {}
    }
    let rows = match super::csv::parse_rows(&s.csv, m.spec.vary.len()) {
        Err(e) => return Some(e),
        Ok(rows) => rows,
    };
    if rows.len() != m.rows {
        return Some(format!(
            "holds {} rows, sweep.json says {}",
            rows.len(),
            m.rows
        ));
    }
    if let Some(r) = rows
        .iter()
        .find(|r| !(m.runs[0]..m.runs[1]).contains(&r.run))
    {
        return Some(format!(
            "holds run {}, outside the shard's runs {}..{}",
            r.run, m.runs[0], m.runs[1]
        ));
    }
    let out_of_order = rows.windows(2).find(|w| w[0].run >= w[1].run)?;
    Some(format!(
        "holds run {} before run {}: not each run once, in increasing order",
        out_of_order[0].run, out_of_order[1].run
    ))
}

fn check_and_merge(
    shards: &[ShardFiles],
    mut problems: Vec<String>,
) -> Result<(SweepManifest, String), String> {
    if shards.is_empty() {
        return Err("no shard folders given".into());
    }
    // A shard whose files contradict themselves counts as missing (rerun it).
    let mut valid = Vec::new();
    for s in shards {
        match inconsistency(s) {
            Some(why) => problems.push(why),
            None => valid.push(s),
        }
    }
    let Some(&first) = valid.first() else {
        problems.push("no shard folder has a consistent sweep.json and sweep.csv".into());
        return Err(problems.join("\n"));
    };
    let m0 = &first.manifest;
    let n = m0.shard.count;
    let mut by_index: Vec<Option<&ShardFiles>> = vec![None; n];
    let mut rerun = Vec::new();
    for &s in &valid {
        let m = &s.manifest;
        if m.spec != m0.spec
            || m.fingerprint != m0.fingerprint
            || m.shard.count != n
            || !(1..=n).contains(&m.shard.index)
        {
            problems.push(format!(
                "{} is shard {}/{} of another sweep (spec, scenario or shard count differ from {})",
                s.dir.display(),
                m.shard.index,
                m.shard.count,
                first.dir.display()
            ));
            continue;
        }
        match &mut by_index[m.shard.index - 1] {
            Some(other) => problems.push(format!(
                "shard {} appears twice: {} and {}",
                m.shard.index,
                other.dir.display(),
                s.dir.display()
            )),
            slot => *slot = Some(s),
        }
    }
    let missing: Vec<usize> = (1..=n).filter(|i| by_index[i - 1].is_none()).collect();
    if !missing.is_empty() {
        problems.push(format!(
            "missing shards: {} (of {n})",
            array_ranges(&missing)
        ));
    }
    rerun.extend(&missing);
    for s in by_index.iter().flatten() {
        let m = &s.manifest;
        if !m.complete {
            rerun.push(m.shard.index);
            problems.push(format!(
                "shard {} ({}) did not finish: {} of {} runs; rerun it",
                m.shard.index,
                s.dir.display(),
                m.rows,
                m.runs[1] - m.runs[0]
            ));
        }
    }
    if !problems.is_empty() {
        rerun.sort_unstable();
        if !rerun.is_empty() {
            problems.push(format!("shards to rerun: {}", array_ranges(&rerun)));
        }
        return Err(problems.join("\n"));
    }
    let ordered: Vec<&ShardFiles> = by_index.into_iter().flatten().collect();
    Ok(concatenate(m0, &ordered))
}

/// The shards' rows under one header, in shard order, and the manifest of the whole sweep:
/// `m0`'s, with the rows, wall time and status counts summed.
fn concatenate(m0: &SweepManifest, ordered: &[&ShardFiles]) -> (SweepManifest, String) {
    let mut csv = String::new();
    let mut merged = m0.clone();
    merged.statuses.clear();
    merged.rows = 0;
    merged.wall_seconds = 0.0;
    for (i, s) in ordered.iter().enumerate() {
        let mut lines = s.csv.lines();
        let header = lines.next().unwrap_or_default();
        if i == 0 {
            csv.push_str(header);
            csv.push('\n');
        }
        for l in lines {
            csv.push_str(l);
            csv.push('\n');
        }
        merged.rows += s.manifest.rows;
        merged.wall_seconds += s.manifest.wall_seconds;
        for (k, v) in &s.manifest.statuses {
            *merged.statuses.entry(k.clone()).or_insert(0) += v;
        }
    }
    merged.shard = Shard::whole();
    merged.runs = [0, m0.total_runs];
    merged.complete = merged.rows == m0.total_runs;
    merged.runs_per_second = merged.rows as f64 / merged.wall_seconds.max(1e-9);
    (merged, csv)
}

#[cfg(test)]
mod tests {
    use super::array_ranges;

    #[test]
    fn shard_lists_use_job_array_ranges() {
        assert_eq!(array_ranges(&[]), "");
        assert_eq!(array_ranges(&[3]), "3");
        assert_eq!(array_ranges(&[1, 2, 3, 5, 7, 8]), "1-3,5,7-8");
    }
}
