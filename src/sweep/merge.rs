//! Merging the shards of a sweep: every shard 1..N present, finished and of the same sweep,
//! then their rows in run order, which is the unsharded sweep's CSV.
//!
//! Nothing in a shard's files is believed that its rows do not bear out: its `sweep.json`
//! (through the same checks as the command line's spec) must describe its `sweep.csv` field by
//! field (the rows, the status counts, `complete`), and each row's varied values must be
//! `spec.values(run)`. A shard that did not finish (stopped, or killed hard: its `sweep.json`
//! is the one written when it started) is judged by its CSV alone, whose last line may be cut:
//! the error names the runs it lacks.
//!
//! When shards are missing or unfinished, the error ends with a line
//! `shards to rerun: 3,5-7` (job-array syntax, as for `sbatch --array=`), which
//! `scripts/slurm/merge` turns into the command that reruns just those tasks.

use std::path::{Path, PathBuf};

use std::collections::BTreeMap;

use super::spec::{Shard, MAX_RUNS, MAX_SHARDS};
use super::{SweepManifest, SweepRow};

/// A shard folder's manifest and CSV text.
pub struct ShardFiles {
    pub dir: PathBuf,
    pub manifest: SweepManifest,
    pub csv: String,
}

/// A shard whose files agree: its manifest and the rows of its CSV (in run order).
struct Checked<'a> {
    files: &'a ShardFiles,
    rows: Vec<SweepRow>,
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
pub fn merge_dirs(dirs: &[PathBuf]) -> Result<(SweepManifest, Vec<SweepRow>, usize), String> {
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
    check_and_merge(&shards, problems).map(|(m, rows)| (m, rows, n))
}

/// Checks that `shards` are all the shards of one sweep, each complete, and returns the
/// merged manifest and rows (in run order). Errors name the missing, failed, duplicated or
/// foreign shards.
pub fn merge(shards: &[ShardFiles]) -> Result<(SweepManifest, Vec<SweepRow>), String> {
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
/// than runs, or a CSV whose rows are not the manifest's ([`csv_problem`]). The shard's rows
/// when it is consistent.
fn inconsistency(s: &ShardFiles) -> Result<Vec<SweepRow>, String> {
    let m = &s.manifest;
    let Shard { index, count } = m.shard;
    let at = |file: &str, why: String| format!("{}: {why}", s.dir.join(file).display());
    if !(1 <= index && index <= count && count <= MAX_SHARDS) {
        let why = format!("shard {index}/{count} is outside 1 <= I <= N <= {MAX_SHARDS}");
        return Err(at("sweep.json", why));
    }
    if m.total_runs > MAX_RUNS || m.spec.runs() != m.total_runs {
        let why = format!(
            "total_runs {} is not the {} runs of its spec",
            m.total_runs,
            m.spec.runs()
        );
        return Err(at("sweep.json", why));
    }
    let block = m.shard.runs(m.total_runs);
    if m.runs != [block.start, block.end] {
        let why = format!(
            "runs {:?} are not shard {index}/{count}'s block of {} runs",
            m.runs, m.total_runs
        );
        return Err(at("sweep.json", why));
    }
    if m.complete && m.rows != block.len() {
        let why = format!(
            "rows {} and complete = {} disagree with its {} runs",
            m.rows,
            m.complete,
            block.len()
        );
        return Err(at("sweep.json", why));
    }
    csv_problem(s).map_err(|(file, why)| at(file, why))
}

/// Why a shard's sweep.csv is not the one its sweep.json describes, naming the file at fault:
/// no header or another one, a row that is not a run of its block, a run twice, varied values
/// that are not `spec.values(run)`; for a finished shard also a cut last line, rows out of
/// order, and a row count or status counts other than sweep.json's. A shard that did not
/// finish is judged by its CSV alone (its sweep.json may be the one written at its start). Its
/// rows, in run order, if there is nothing wrong.
fn csv_problem(s: &ShardFiles) -> Result<Vec<SweepRow>, (&'static str, String)> {
    let m = &s.manifest;
    let csv = |why: String| ("sweep.csv", why);
    let (mut rows, whole) = super::csv::finished_rows(&s.csv, &m.spec).map_err(|e| match e {
        e if e.starts_with("it has no header") && s.csv.is_empty() => csv("it is empty".into()),
        e => csv(e),
    })?;
    if m.complete && whole != s.csv.len() {
        return Err(csv(
            "its last line is cut (no newline), in a shard that says it finished".into(),
        ));
    }
    let block = m.runs[0]..m.runs[1];
    if let Some(r) = rows.iter().find(|r| !block.contains(&r.run)) {
        let why = format!(
            "holds run {}, outside the shard's runs {}..{}",
            r.run, block.start, block.end
        );
        return Err(csv(why));
    }
    if let Some(r) = rows.iter().find(|r| r.values != m.spec.values(r.run)) {
        let why = format!(
            "run {}'s varied values [{}] are not the spec's [{}]",
            r.run,
            r.values.join(", "),
            m.spec.values(r.run).join(", ")
        );
        return Err(csv(why));
    }
    if m.complete {
        finished_agrees(m, &rows).map_err(csv)?;
    }
    rows.sort_by_key(|r| r.run);
    if let Some(w) = rows.windows(2).find(|w| w[0].run == w[1].run) {
        return Err(csv(format!("holds run {} twice", w[0].run)));
    }
    Ok(rows)
}

/// A finished shard's rows against its sweep.json: as many, in increasing order, and the same
/// count of each status.
fn finished_agrees(m: &SweepManifest, rows: &[SweepRow]) -> Result<(), String> {
    if rows.len() != m.rows {
        return Err(format!(
            "holds {} rows, sweep.json says {}",
            rows.len(),
            m.rows
        ));
    }
    if let Some(w) = rows.windows(2).find(|w| w[0].run >= w[1].run) {
        return Err(format!(
            "holds run {} before run {}: not each run once, in increasing order",
            w[0].run, w[1].run
        ));
    }
    let counted = status_counts(rows);
    if counted != m.statuses {
        return Err(format!(
            "its status counts {} are not sweep.json's {}",
            counts_text(&counted),
            counts_text(&m.statuses)
        ));
    }
    Ok(())
}

/// How many rows have each status.
pub fn status_counts(rows: &[SweepRow]) -> BTreeMap<String, usize> {
    let mut out = BTreeMap::new();
    for r in rows {
        *out.entry(r.status.clone()).or_insert(0) += 1;
    }
    out
}

fn counts_text(c: &BTreeMap<String, usize>) -> String {
    let parts: Vec<String> = c.iter().map(|(k, v)| format!("{k} {v}")).collect();
    format!("({})", parts.join(", "))
}

/// Why shard `s` is not of the sweep of `first`: what differs (the spec, the shard count, or
/// the fingerprint, with the first input line that differs: the iivs version or a model
/// file), or None.
fn foreign(s: &ShardFiles, first: &ShardFiles) -> Option<String> {
    let (m, m0) = (&s.manifest, &first.manifest);
    let what = if m.spec != m0.spec {
        "its spec (the --vary keys, --samples or --seed) differs".to_string()
    } else if m.shard.count != m0.shard.count {
        format!(
            "its shard count {} differs from {}",
            m.shard.count, m0.shard.count
        )
    } else if m.fingerprint != m0.fingerprint {
        let line = m.inputs.iter().zip(&m0.inputs).find(|(a, b)| a != b);
        match line {
            Some((a, b)) => format!("its inputs differ: {a}, not {b}"),
            None if m.scenario != m0.scenario || m.sets != m0.sets => {
                "its scenario or --set overrides differ".into()
            }
            None => "its fingerprint (scenario text, overrides, model files, iivs version) differs"
                .into(),
        }
    } else {
        return None;
    };
    Some(format!(
        "{} is shard {}/{} of another sweep than {}: {what}",
        s.dir.display(),
        m.shard.index,
        m.shard.count,
        first.dir.display()
    ))
}

/// The runs of `block` that `rows` (in run order) lack, as `a..b` ranges (at most 5 shown).
fn missing_runs(block: std::ops::Range<usize>, rows: &[SweepRow]) -> String {
    let mut gaps = Vec::new();
    let mut next = block.start;
    for r in rows.iter().map(|r| r.run).chain(std::iter::once(block.end)) {
        if r > next {
            gaps.push(if r == next + 1 {
                next.to_string()
            } else {
                format!("{next}..{}", r - 1)
            });
        }
        next = r + 1;
    }
    let more = gaps.len().saturating_sub(5);
    gaps.truncate(5);
    let tail = if more > 0 {
        format!(" and {more} more ranges")
    } else {
        String::new()
    };
    format!("{}{tail}", gaps.join(", "))
}

fn check_and_merge(
    shards: &[ShardFiles],
    mut problems: Vec<String>,
) -> Result<(SweepManifest, Vec<SweepRow>), String> {
    if shards.is_empty() {
        return Err("no shard folders given".into());
    }
    // A shard whose files contradict themselves counts as missing (rerun it).
    let mut valid = Vec::new();
    for s in shards {
        match inconsistency(s) {
            Err(why) => problems.push(why),
            Ok(rows) => valid.push(Checked { files: s, rows }),
        }
    }
    let Some(first) = valid.first().map(|c| c.files) else {
        problems.push("no shard folder has a consistent sweep.json and sweep.csv".into());
        return Err(problems.join("\n"));
    };
    let n = first.manifest.shard.count;
    let mut by_index: Vec<Option<&Checked>> = vec![None; n];
    for c in &valid {
        let m = &c.files.manifest;
        if let Some(why) = foreign(c.files, first) {
            problems.push(why);
            continue;
        }
        match &mut by_index[m.shard.index - 1] {
            Some(other) => problems.push(format!(
                "shard {} appears twice: {} and {}",
                m.shard.index,
                other.files.dir.display(),
                c.files.dir.display()
            )),
            slot => *slot = Some(c),
        }
    }
    let missing: Vec<usize> = (1..=n).filter(|i| by_index[i - 1].is_none()).collect();
    if !missing.is_empty() {
        problems.push(format!(
            "missing shards: {} (of {n})",
            array_ranges(&missing)
        ));
    }
    let mut rerun = missing;
    for c in by_index.iter().flatten() {
        let m = &c.files.manifest;
        let block = m.shard.runs(m.total_runs);
        if c.rows.len() != block.len() {
            rerun.push(m.shard.index);
            problems.push(format!(
                "shard {} ({}) did not finish: {} of {} runs, missing runs {}; rerun it (iivs sweep --resume runs only those)",
                m.shard.index,
                c.files.dir.display(),
                c.rows.len(),
                block.len(),
                missing_runs(block, &c.rows)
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
    let ordered: Vec<&Checked> = by_index.into_iter().flatten().collect();
    Ok(concatenate(&first.manifest, &ordered))
}

/// The shards' rows in run order (shard order), and the manifest of the whole sweep: `m0`'s,
/// with the rows, the status counts (of the rows) and the wall time summed.
fn concatenate(m0: &SweepManifest, ordered: &[&Checked]) -> (SweepManifest, Vec<SweepRow>) {
    let mut merged = m0.clone();
    let rows: Vec<SweepRow> = ordered
        .iter()
        .flat_map(|c| c.rows.iter().cloned())
        .collect();
    merged.wall_seconds = ordered.iter().map(|c| c.files.manifest.wall_seconds).sum();
    merged.statuses = status_counts(&rows);
    merged.rows = rows.len();
    merged.shard = Shard::whole();
    merged.runs = [0, m0.total_runs];
    merged.complete = merged.rows == m0.total_runs;
    merged.runs_per_second = merged.rows as f64 / merged.wall_seconds.max(1e-9);
    (merged, rows)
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
