//! Writing a run's results so that nothing is lost: each file goes to a temporary name in the
//! output directory and is renamed when complete, so a truncated file never looks finished.

use std::io::Write;
use std::path::{Path, PathBuf};

use super::closed_loop::ModelFiles;
use super::log::{RowSink, Summary};
use super::Scenario;
use crate::records::Records;

/// An I/O error that names its path.
fn at(path: &Path, e: std::io::Error) -> std::io::Error {
    std::io::Error::new(e.kind(), format!("{}: {e}", path.display()))
}

/// Whether a file name is one a run writes (its data, its scenario, its figures and animation,
/// their temporary names).
fn is_run_file(name: &str) -> bool {
    name == "trajectory.csv"
        || name == "summary.json"
        || name == "scenario.toml"
        || name == "animation.gif"
        || (name.starts_with("fig") && name.ends_with(".png"))
        || (name.starts_with('.') && name.contains(".partial-"))
}

/// Makes `dir` ready for a run before it starts: created if missing, a directory, writable
/// (a probe file is written and removed), and cleared of an earlier run's files (so that a
/// directory never mixes two runs). Returns the names removed. Errors name the path.
pub fn prepare_run_dir(dir: &Path) -> std::io::Result<Vec<String>> {
    std::fs::create_dir_all(dir).map_err(|e| at(dir, e))?;
    let probe = dir.join(format!(".iivs-probe-{}", std::process::id()));
    std::fs::write(&probe, b"").map_err(|e| at(dir, e))?;
    std::fs::remove_file(&probe).map_err(|e| at(&probe, e))?;
    let mut removed = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| at(dir, e))? {
        let entry = entry.map_err(|e| at(dir, e))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if is_run_file(&name) && entry.path().is_file() {
            std::fs::remove_file(entry.path()).map_err(|e| at(&entry.path(), e))?;
            removed.push(name);
        }
    }
    removed.sort();
    Ok(removed)
}

/// Writes `bytes` to `dir/name` atomically (temporary file, flush, rename); errors name the
/// file.
pub fn write_atomic(
    dir: &Path,
    name: &str,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> std::io::Result<PathBuf> {
    std::fs::create_dir_all(dir).map_err(|e| at(dir, e))?;
    let path = dir.join(name);
    let tmp = dir.join(format!(".{name}.partial-{}", std::process::id()));
    let result = (|| {
        let file = std::fs::File::create(&tmp)?;
        let mut w = std::io::BufWriter::new(file);
        write(&mut w)?;
        w.flush()?;
        w.into_inner().map_err(|e| e.into_error())?.sync_all()?;
        std::fs::rename(&tmp, &path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map(|_| path.clone()).map_err(|e| at(&path, e))
}

/// One CSV line of a row (full precision, `{:e}`), without the newline.
fn csv_line(line: &mut String, row: &[f64]) {
    use std::fmt::Write as _;
    line.clear();
    for (i, v) in row.iter().enumerate() {
        if i > 0 {
            line.push(',');
        }
        let _ = write!(line, "{v:e}");
    }
}

/// trajectory.csv: a header, then one row per output sample (full precision).
pub fn write_csv(dir: &Path, records: &Records) -> std::io::Result<PathBuf> {
    write_atomic(dir, "trajectory.csv", |w| {
        writeln!(w, "{}", records.columns.join(","))?;
        let mut line = String::new();
        for row in &records.rows {
            csv_line(&mut line, row);
            writeln!(w, "{line}")?;
        }
        Ok(())
    })
}

/// trajectory.csv written while the run goes (a [`RowSink`]): the rows go to a temporary file
/// in the directory, which [`CsvStream::finish`] renames to `trajectory.csv` whatever the run's
/// status, so a long run holds no rows in memory and an interrupted one keeps those it made.
/// Dropped unfinished (the run could not start), the temporary file is removed.
pub struct CsvStream {
    dir: PathBuf,
    tmp: PathBuf,
    w: Option<std::io::BufWriter<std::fs::File>>,
    line: String,
}

impl CsvStream {
    /// Creates the temporary file in `dir` (which must exist).
    pub fn create(dir: &Path) -> std::io::Result<Self> {
        let tmp = dir.join(format!(".trajectory.csv.partial-{}", std::process::id()));
        let file = std::fs::File::create(&tmp).map_err(|e| at(&tmp, e))?;
        Ok(Self {
            dir: dir.to_path_buf(),
            tmp,
            w: Some(std::io::BufWriter::with_capacity(1 << 16, file)),
            line: String::new(),
        })
    }

    /// Flushes the rows to disk and renames the file to `trajectory.csv`; returns its path.
    pub fn finish(mut self) -> std::io::Result<PathBuf> {
        let path = self.dir.join("trajectory.csv");
        let w = self.w.take().ok_or_else(|| {
            std::io::Error::other("an earlier write failed; the rows are incomplete")
        });
        let result = w.and_then(|mut w| {
            w.flush()?;
            w.into_inner().map_err(|e| e.into_error())?.sync_all()?;
            std::fs::rename(&self.tmp, &path)
        });
        result.map(|_| path.clone()).map_err(|e| at(&path, e))
    }

    /// Writes one line, naming the file in an error.
    fn write_line(&mut self, line: impl FnOnce(&mut String)) -> std::io::Result<()> {
        let Self {
            tmp, w, line: buf, ..
        } = self;
        let w = w
            .as_mut()
            .ok_or_else(|| std::io::Error::other("an earlier write failed"))?;
        line(buf);
        writeln!(w, "{buf}").map_err(|e| at(tmp, e))
    }
}

impl RowSink for CsvStream {
    fn begin(&mut self, columns: &[String]) -> std::io::Result<()> {
        self.write_line(|l| *l = columns.join(","))
    }

    fn row(&mut self, row: &[f64]) -> std::io::Result<()> {
        self.write_line(|l| csv_line(l, row))
    }
}

impl Drop for CsvStream {
    fn drop(&mut self) {
        if self.w.is_some() || self.tmp.exists() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// summary.json.
pub fn write_summary(dir: &Path, summary: &Summary) -> std::io::Result<PathBuf> {
    write_atomic(dir, "summary.json", |w| {
        serde_json::to_writer_pretty(&mut *w, summary).map_err(std::io::Error::other)?;
        writeln!(w)
    })
}

/// scenario.toml: the scenario as it ran (every `--set` applied), with `robot.urdf` and
/// `robot.plant_urdf` replaced by the files actually read (`files`: absolute paths, or the bare
/// name of a built-in URDF), so that the file reads back on its own from the run's directory:
/// `iivs simulate DIR/scenario.toml` repeats the run and `iivs animate DIR` draws it.
pub fn write_scenario(
    dir: &Path,
    scenario: &Scenario,
    files: &ModelFiles,
) -> std::io::Result<PathBuf> {
    let resolved = |origin: &str| {
        origin
            .strip_prefix("built-in:")
            .unwrap_or(origin)
            .to_string()
    };
    let mut s = scenario.clone();
    if !files.urdf.is_empty() {
        s.robot.urdf = resolved(&files.urdf);
    }
    if let Some(p) = &files.plant_urdf {
        s.robot.plant_urdf = Some(resolved(p));
    }
    let text = toml::to_string(&s).map_err(std::io::Error::other)?;
    write_atomic(dir, "scenario.toml", |w| {
        writeln!(
            w,
            "# The scenario of this run as it ran (overrides applied, URDF paths resolved)."
        )?;
        w.write_all(text.as_bytes())
    })
}
