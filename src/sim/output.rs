//! Writing a run's results so that nothing is lost: each file goes to a temporary name in the
//! output directory and is renamed when complete, so a truncated file never looks finished.

use std::io::Write;
use std::path::{Path, PathBuf};

use super::log::Summary;
use crate::records::Records;

/// Writes `bytes` to `dir/name` atomically (temporary file, flush, rename).
pub fn write_atomic(
    dir: &Path,
    name: &str,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> std::io::Result<PathBuf> {
    std::fs::create_dir_all(dir)?;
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
    result.map(|_| path)
}

/// trajectory.csv: a header, then one row per output sample (full precision).
pub fn write_csv(dir: &Path, records: &Records) -> std::io::Result<PathBuf> {
    write_atomic(dir, "trajectory.csv", |w| {
        writeln!(w, "{}", records.columns.join(","))?;
        let mut line = String::new();
        for row in &records.rows {
            line.clear();
            for (i, v) in row.iter().enumerate() {
                if i > 0 {
                    line.push(',');
                }
                line.push_str(&format!("{v:e}"));
            }
            writeln!(w, "{line}")?;
        }
        Ok(())
    })
}

/// summary.json.
pub fn write_summary(dir: &Path, summary: &Summary) -> std::io::Result<PathBuf> {
    write_atomic(dir, "summary.json", |w| {
        serde_json::to_writer_pretty(&mut *w, summary).map_err(std::io::Error::other)?;
        writeln!(w)
    })
}
