//! Writing a run's results so that nothing is lost: each file goes to a temporary name in the
//! output directory and is renamed when complete, so a truncated file never looks finished.

use std::io::Write;
use std::path::{Path, PathBuf};

use super::log::{RowSink, Summary};
use super::plan::Plan;
use crate::records::Records;

/// An I/O error that names its path.
fn at(path: &Path, e: std::io::Error) -> std::io::Error {
    std::io::Error::new(e.kind(), format!("{}: {e}", path.display()))
}

/// The files a run writes into its directory: its data, its scenario, the figures of either
/// set-up (Figs. 1-2 or 3-5), an adaptive law's estimates and the animation.
pub const RUN_FILES: [&str; 10] = [
    "trajectory.csv",
    "summary.json",
    "scenario.toml",
    "fig1.png",
    "fig2.png",
    "fig3.png",
    "fig4.png",
    "fig5.png",
    "estimates.png",
    "animation.gif",
];

/// The files a sweep (or sweep-merge) writes into its directory.
pub const SWEEP_FILES: [&str; 3] = ["sweep.csv", "sweep.json", "sweep.png"];

/// Whether a file name is one of `files` or the temporary name of one (`.NAME.partial-PID`):
/// nothing else in the directory is the run's to remove.
fn is_output_file(name: &str, files: &[&str]) -> bool {
    let temporary = |f: &&str| {
        name.strip_prefix('.')
            .and_then(|n| n.strip_prefix(*f))
            .is_some_and(|rest| rest.starts_with(".partial-"))
    };
    files.contains(&name) || files.iter().any(temporary)
}

/// Refuses a directory where one of `files` is taken by something that is not a file (a
/// directory, say): the run would fail on it only after its work, when it writes there.
fn check_names(dir: &Path, files: &[&str]) -> std::io::Result<()> {
    for name in files {
        let p = dir.join(name);
        if p.exists() && !p.is_file() {
            let why = format!("not a file, where iivs writes its {name}: move it away");
            return Err(at(&p, std::io::Error::other(why)));
        }
    }
    Ok(())
}

/// Makes `dir` ready for a run before it starts: created if missing, a directory, writable
/// (a probe file is written and removed), none of [`RUN_FILES`] taken by a directory, and
/// cleared of an earlier run's files
/// ([`RUN_FILES`] and their temporary names, so that a directory never mixes two runs; other
/// files are left alone). Returns the names removed. Errors name the path.
pub fn prepare_run_dir(dir: &Path) -> std::io::Result<Vec<String>> {
    prepare_dir(dir, &RUN_FILES)
}

/// [`prepare_run_dir`] for the output files `files` (a sweep's [`SWEEP_FILES`], say).
pub fn prepare_dir(dir: &Path, files: &[&str]) -> std::io::Result<Vec<String>> {
    crate::files::create_dir(dir).map_err(|e| at(dir, e))?;
    check_names(dir, files)?;
    let probe = dir.join(format!(".iivs-probe-{}", std::process::id()));
    std::fs::write(&probe, b"").map_err(|e| at(dir, e))?;
    std::fs::remove_file(&probe).map_err(|e| at(&probe, e))?;
    let mut removed = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| at(dir, e))? {
        let entry = entry.map_err(|e| at(dir, e))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if is_output_file(&name, files) && entry.path().is_file() {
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
    crate::files::create_dir(dir).map_err(|e| at(dir, e))?;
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

/// One CSV line of a row (shortest round-trip decimal of each number, by ryu: a tenth of the
/// cost of `{:e}` formatting, which otherwise dominates a sampled run's wall time), without the
/// newline.
fn csv_line(line: &mut String, row: &[f64]) {
    let mut buf = ryu::Buffer::new();
    line.clear();
    for (i, v) in row.iter().enumerate() {
        if i > 0 {
            line.push(',');
        }
        line.push_str(buf.format(*v));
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

/// Rows per batch handed to the writer thread (a channel operation per batch, not per row).
const BATCH_ROWS: usize = 256;
/// Batches queued between the run and the writer thread: the memory a stream holds is
/// bounded whatever the run's length (the queued batches, the one being filled, the one being
/// written and the spares coming back: at most 2 x 4 + 3 batches, under 1 MB for Section V's 31
/// columns), and a run that outpaces the disk waits for it.
const BATCHES_QUEUED: usize = 4;

/// What the run hands the writer thread.
enum Chunk {
    Header(String),
    /// Rows of `width` numbers each, back to back.
    Rows {
        data: Vec<f64>,
        width: usize,
    },
}

/// The run's end of a writer thread.
struct Writer<W> {
    chunks: std::sync::mpsc::SyncSender<Chunk>,
    /// Emptied batch buffers coming back for reuse (no allocation per batch).
    spare: std::sync::mpsc::Receiver<Vec<f64>>,
    thread: std::thread::JoinHandle<std::io::Result<W>>,
}

/// CSV lines formatted and written by a thread of their own, in the order they were given,
/// through a bounded queue of batches. The first write error stops the thread; the next call
/// returns it (naming `path` and the time, the first number, of the row that failed).
struct BackgroundCsv<W> {
    /// None once the writer has stopped (an error, or [`BackgroundCsv::end`]).
    writer: Option<Writer<W>>,
    /// The output after [`BackgroundCsv::end`], every line written and flushed.
    written: Option<W>,
    batch: Vec<f64>,
    width: usize,
    /// The first error the writer stopped on (its kind and text), repeated by every later call.
    failure: Option<(std::io::ErrorKind, String)>,
}

impl<W: Write + Send + 'static> BackgroundCsv<W> {
    fn start(out: W, path: &Path) -> std::io::Result<Self> {
        let (chunks, queued) = std::sync::mpsc::sync_channel(BATCHES_QUEUED);
        let (give_back, spare) = std::sync::mpsc::sync_channel(BATCHES_QUEUED + 1);
        let named = path.to_path_buf();
        let thread = std::thread::Builder::new()
            .name("iivs-csv".into())
            .spawn(move || write_chunks(out, &named, queued, give_back))
            .map_err(|e| at(path, e))?;
        Ok(Self {
            writer: Some(Writer {
                chunks,
                spare,
                thread,
            }),
            written: None,
            batch: Vec::new(),
            width: 0,
            failure: None,
        })
    }

    fn header(&mut self, columns: &[String]) -> std::io::Result<()> {
        self.width = columns.len();
        self.send(Chunk::Header(columns.join(",")))
    }

    fn row(&mut self, row: &[f64]) -> std::io::Result<()> {
        if self.writer.is_none() {
            return Err(if self.written.is_some() {
                std::io::Error::other("a row after the end")
            } else {
                self.earlier()
            });
        }
        if row.len() != self.width {
            // Rows of another width go in a batch of their own.
            self.send_batch()?;
            self.width = row.len();
        }
        self.batch.extend_from_slice(row);
        if self.batch.len() >= BATCH_ROWS * self.width.max(1) {
            self.send_batch()?;
        }
        Ok(())
    }

    /// Hands over the last rows and waits until the thread has written and flushed them.
    fn end(&mut self) -> std::io::Result<()> {
        if self.written.is_none() {
            self.send_batch()?;
            self.written = Some(self.stop()?);
        }
        Ok(())
    }

    /// The output, every line written ([`BackgroundCsv::end`] first).
    fn into_inner(mut self) -> std::io::Result<W> {
        self.end()?;
        let earlier = self.earlier();
        self.written.take().ok_or(earlier)
    }

    /// The error of a call after the writer stopped: the first error again, with its cause
    /// (a later call must not report "failed" without saying why).
    fn earlier(&self) -> std::io::Error {
        match &self.failure {
            Some((kind, text)) => {
                std::io::Error::new(*kind, format!("an earlier write failed: {text}"))
            }
            None => std::io::Error::other("an earlier write failed"),
        }
    }

    /// Hands a chunk to the thread; if it has stopped, returns its error.
    fn send(&mut self, chunk: Chunk) -> std::io::Result<()> {
        let Some(w) = self.writer.as_ref() else {
            return Err(self.earlier());
        };
        if w.chunks.send(chunk).is_ok() {
            return Ok(());
        }
        self.stop()
            .and_then(|_| Err(std::io::Error::other("the CSV writer stopped early")))
    }

    /// Hands over the rows gathered so far (none: nothing to do).
    fn send_batch(&mut self) -> std::io::Result<()> {
        if self.batch.is_empty() {
            return Ok(());
        }
        let spare = self.writer.as_ref().and_then(|w| w.spare.try_recv().ok());
        let mut next = spare.unwrap_or_else(|| Vec::with_capacity(BATCH_ROWS * self.width.max(1)));
        next.clear();
        let data = std::mem::replace(&mut self.batch, next);
        let width = self.width;
        self.send(Chunk::Rows { data, width })
    }

    /// Closes the queue and waits for the thread: the output, or the thread's error.
    fn stop(&mut self) -> std::io::Result<W> {
        let Some(w) = self.writer.take() else {
            return Err(self.earlier());
        };
        drop(w.chunks);
        let result = w
            .thread
            .join()
            .unwrap_or_else(|_| Err(std::io::Error::other("the CSV writer thread panicked")));
        if let Err(e) = &result {
            self.failure.get_or_insert((e.kind(), e.to_string()));
        }
        result
    }
}

impl<W> Drop for BackgroundCsv<W> {
    fn drop(&mut self) {
        if let Some(w) = self.writer.take() {
            drop(w.chunks);
            let _ = w.thread.join();
        }
    }
}

/// The writer thread: formats and writes the chunks in the order they come until the queue
/// closes, then flushes. The first error ends it.
fn write_chunks<W: Write>(
    mut out: W,
    path: &Path,
    queued: std::sync::mpsc::Receiver<Chunk>,
    give_back: std::sync::mpsc::SyncSender<Vec<f64>>,
) -> std::io::Result<W> {
    let mut line = String::new();
    for chunk in queued {
        match chunk {
            Chunk::Header(h) => writeln!(out, "{h}").map_err(|e| at(path, e))?,
            Chunk::Rows { data, width } => {
                for row in data.chunks(width.max(1)) {
                    csv_line(&mut line, row);
                    writeln!(out, "{line}").map_err(|e| {
                        let t = row.first().copied().unwrap_or(f64::NAN);
                        let e = std::io::Error::new(e.kind(), format!("the row at t = {t}: {e}"));
                        at(path, e)
                    })?;
                }
                // A full return queue only means the run has buffers enough.
                let _ = give_back.try_send(data);
            }
        }
    }
    out.flush().map_err(|e| at(path, e))?;
    Ok(out)
}

/// trajectory.csv written while the run goes (a [`RowSink`]): the rows go to a temporary file
/// in the directory, which [`CsvStream::finish`] renames to `trajectory.csv` whatever the run's
/// status, so a long run holds no rows in memory and an interrupted one keeps those it made.
/// The numbers are formatted and written by a thread of the stream's own, so the run's loop
/// only copies them (formatting a Section V row costs about as much as a controller tick);
/// a write error is reported by the next [`RowSink::row`] or by [`RowSink::end`]. Dropped
/// unfinished (the run could not start), the temporary file is removed.
pub struct CsvStream {
    dir: PathBuf,
    tmp: PathBuf,
    rows: Option<BackgroundCsv<std::io::BufWriter<std::fs::File>>>,
    /// A later step's limit on the file ([`CsvStream::with_byte_limit`]).
    limit: Option<super::preflight::ByteLimit>,
}

impl CsvStream {
    /// Creates the temporary file in `dir` (which must exist) and starts the writer thread.
    pub fn create(dir: &Path) -> std::io::Result<Self> {
        let tmp = dir.join(format!(".trajectory.csv.partial-{}", std::process::id()));
        let file = std::fs::File::create(&tmp).map_err(|e| at(&tmp, e))?;
        let rows = BackgroundCsv::start(std::io::BufWriter::with_capacity(1 << 16, file), &tmp);
        Ok(Self {
            dir: dir.to_path_buf(),
            rows: Some(rows?),
            tmp,
            limit: None,
        })
    }

    /// A limit a later step applies to trajectory.csv (`iivs animate`'s read limit for
    /// `simulate --animate`): a run whose size bound exceeds it is refused before it starts.
    pub fn with_byte_limit(mut self, limit: super::preflight::ByteLimit) -> Self {
        self.limit = Some(limit);
        self
    }

    /// Writes out every row, flushes them to disk and renames the file to `trajectory.csv`;
    /// returns its path. If a write failed (a full disk), the rows that reached the file are
    /// kept: the file is cut after its last complete line and renamed all the same, and the
    /// error (naming `trajectory.csv` and the cause) says up to which time the rows go.
    pub fn finish(mut self) -> std::io::Result<PathBuf> {
        let path = self.dir.join("trajectory.csv");
        let rows = self.rows.take();
        let result = (|| {
            let rows = rows.ok_or_else(|| std::io::Error::other("the stream was finished"))?;
            let w = rows.into_inner()?;
            w.into_inner().map_err(|e| e.into_error())?.sync_all()?;
            std::fs::rename(&self.tmp, &path)
        })();
        result.map(|_| path.clone()).map_err(|e| {
            let kept = match keep_complete_lines(&self.tmp, &path) {
                Ok(Some(t)) => {
                    format!("; trajectory.csv keeps the rows written before it, up to t = {t}")
                }
                Ok(None) => "; trajectory.csv keeps no row".to_string(),
                Err(k) => format!("; the rows written before it are lost too ({k})"),
            };
            at(&path, std::io::Error::new(e.kind(), format!("{e}{kept}")))
        })
    }

    fn background(
        &mut self,
    ) -> std::io::Result<&mut BackgroundCsv<std::io::BufWriter<std::fs::File>>> {
        self.rows
            .as_mut()
            .ok_or_else(|| std::io::Error::other("the stream was finished"))
    }
}

/// After a failed write: cuts the temporary file `tmp` after its last complete line (a row
/// never ends half written) and renames it to `path`. Returns the first field (the time) of
/// the last row kept, or None when no row is (an empty file is removed).
fn keep_complete_lines(tmp: &Path, path: &Path) -> std::io::Result<Option<String>> {
    let t = cut_rows(tmp, u64::MAX)?;
    if std::fs::metadata(tmp)?.len() == 0 {
        std::fs::remove_file(tmp)?;
        return Ok(None);
    }
    std::fs::rename(tmp, path)?;
    Ok(t)
}

/// Cuts the CSV file at `path` to at most `max_len` bytes, after a complete line; returns the
/// first field (the time) of the last row kept, or None when only the header (or nothing) is
/// left. Used to keep the rows of a failed write, and to make room on a full disk for the
/// summary that says where they stop.
pub fn cut_rows(path: &Path, max_len: u64) -> std::io::Result<Option<String>> {
    use std::io::{Read, Seek, SeekFrom};
    let mut file = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .open(path)?;
    let len = file.metadata()?.len().min(max_len);
    // A row is at most a few kB: the last complete lines lie in the last 1 MiB.
    let from = len.saturating_sub(1 << 20);
    file.seek(SeekFrom::Start(from))?;
    let mut tail = Vec::new();
    (&mut file).take(len - from).read_to_end(&mut tail)?;
    let Some(end) = tail.iter().rposition(|&b| b == b'\n') else {
        file.set_len(0)?;
        return Ok(None);
    };
    file.set_len(from + end as u64 + 1)?;
    file.sync_all()?;
    let body = &tail[..end];
    let last = &body[body.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1)..];
    let is_header = from == 0 && last.len() == body.len();
    let t = String::from_utf8_lossy(last.split(|&b| b == b',').next().unwrap_or(&[])).into_owned();
    Ok((!is_header).then_some(t))
}

impl RowSink for CsvStream {
    fn begin(&mut self, columns: &[String]) -> std::io::Result<()> {
        self.background()?.header(columns)
    }

    fn row(&mut self, row: &[f64]) -> std::io::Result<()> {
        self.background()?.row(row)
    }

    fn end(&mut self) -> std::io::Result<()> {
        self.background()?.end()
    }

    fn byte_limit(&self) -> Option<super::preflight::ByteLimit> {
        self.limit
    }
}

/// The rows of the CSV file at `path` (its lines after the header) and the first field (the
/// time) of the last one; (0, None) for a missing file or one with only its header. Reads the
/// whole file: for a run's summary after a failed write, which must describe the rows on disk.
pub fn rows_on_disk(path: &Path) -> std::io::Result<(usize, Option<f64>)> {
    use std::io::BufRead;
    let file = match std::fs::File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok((0, None)),
        Err(e) => return Err(e),
    };
    let mut reader = std::io::BufReader::with_capacity(1 << 20, file);
    let (mut lines, mut last) = (0usize, Vec::new());
    let mut line = Vec::new();
    while reader.read_until(b'\n', &mut line)? > 0 {
        if line.ends_with(b"\n") {
            lines += 1;
            std::mem::swap(&mut last, &mut line);
        }
        line.clear();
    }
    if lines <= 1 {
        return Ok((0, None));
    }
    let t = String::from_utf8_lossy(last.split(|&b| b == b',').next().unwrap_or(&[]))
        .trim()
        .parse()
        .ok();
    Ok((lines - 1, t))
}

impl Drop for CsvStream {
    fn drop(&mut self) {
        // The thread stops first (dropping it joins it), then the file goes.
        self.rows = None;
        if self.tmp.exists() {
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

/// scenario.toml: the scenario of `plan` as it ran (every `--set` applied), with `robot.urdf`
/// and `robot.plant_urdf` replaced by the files actually read (absolute paths, or the bare name
/// of a built-in URDF), so that the file reads back on its own from the run's directory:
/// `iivs simulate DIR/scenario.toml` repeats the run and `iivs animate DIR` draws it. The text
/// is the plan's ([`super::plan::OutputSettings::scenario_toml`]).
pub fn write_scenario(dir: &Path, plan: &Plan) -> std::io::Result<PathBuf> {
    let text = &plan.output.scenario_toml;
    write_atomic(dir, "scenario.toml", |w| {
        writeln!(
            w,
            "# The scenario of this run as it ran (overrides applied, URDF paths resolved)."
        )?;
        w.write_all(text.as_bytes())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lines `csv_line` makes for `rows`, one after the other on this thread.
    fn sequential(header: &str, rows: &[Vec<f64>]) -> String {
        let mut text = format!("{header}\n");
        let mut line = String::new();
        for r in rows {
            csv_line(&mut line, r);
            text.push_str(&line);
            text.push('\n');
        }
        text
    }

    #[test]
    fn background_rows_keep_their_order_across_batches_and_widths() {
        // Enough rows for several batches, then rows of another width (and back).
        let mut rows: Vec<Vec<f64>> = (0..3 * BATCH_ROWS + 17)
            .map(|i| (0..5).map(|j| i as f64 * 0.1 + j as f64 / 3.0).collect())
            .collect();
        rows.extend((0..5).map(|i| vec![1e300 * i as f64, -0.0, f64::NAN]));
        rows.push(vec![7.0; 5]);
        let columns: Vec<String> = ["t", "a", "b", "c", "d"].map(String::from).to_vec();
        let mut w = BackgroundCsv::start(Vec::new(), Path::new("mem")).unwrap();
        w.header(&columns).unwrap();
        for r in &rows {
            w.row(r).unwrap();
        }
        let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
        assert_eq!(text, sequential("t,a,b,c,d", &rows));
    }

    /// Takes `room` bytes, then fails as a full disk does.
    struct FullAfter {
        room: usize,
    }

    impl Write for FullAfter {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            if self.room == 0 {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::StorageFull,
                    "no space left on device",
                ));
            }
            let n = buf.len().min(self.room);
            self.room -= n;
            Ok(n)
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_failed_write_is_reported_with_the_file_and_the_row_and_stays_failed() {
        let mut w = BackgroundCsv::start(FullAfter { room: 50_000 }, Path::new("x.csv")).unwrap();
        w.header(&["t".to_string(), "v".to_string()]).unwrap();
        // 50 kB hold about 2500 rows "t,v": the error must surface while rows are given.
        let mut failed = None;
        for i in 0..100_000 {
            let t = i as f64 * 1e-3;
            if let Err(e) = w.row(&[t, 1.0 / 3.0]) {
                failed = Some((i, e));
                break;
            }
        }
        let (i, e) = failed.expect("the error reached the run");
        let text = e.to_string();
        assert_eq!(e.kind(), std::io::ErrorKind::StorageFull, "{text}");
        assert!(
            text.contains("x.csv") && text.contains("no space left"),
            "{text}"
        );
        // The row named is one that was handed over before the error surfaced.
        let t: f64 = text
            .split("the row at t = ")
            .nth(1)
            .unwrap()
            .split(':')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert!(
            t <= i as f64 * 1e-3 && t > 1.0,
            "{text} (surfaced at row {i})"
        );
        assert!(w.row(&[0.0, 0.0]).is_err());
        assert!(w.end().is_err());
        assert!(w.into_inner().is_err());
    }

    #[test]
    fn a_write_failing_in_the_last_rows_is_reported_by_end() {
        // Room for the header and a few rows, fewer than one batch.
        let mut w = BackgroundCsv::start(FullAfter { room: 40 }, Path::new("y.csv")).unwrap();
        w.header(&["t".to_string()]).unwrap();
        for i in 0..20 {
            w.row(&[i as f64]).unwrap();
        }
        let e = w.end().unwrap_err().to_string();
        assert!(e.contains("y.csv") && e.contains("no space left"), "{e}");
    }

    #[test]
    fn a_stream_renames_its_file_when_finished_and_removes_it_when_dropped() {
        let dir = std::env::temp_dir().join(format!("iivs-csvstream-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let columns = ["t".to_string(), "x".to_string()];
        let mut s = CsvStream::create(&dir).unwrap();
        s.begin(&columns).unwrap();
        let rows: Vec<Vec<f64>> = (0..1000).map(|i| vec![i as f64, 0.5 * i as f64]).collect();
        for r in &rows {
            s.row(r).unwrap();
        }
        s.end().unwrap();
        let path = s.finish().unwrap();
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            sequential("t,x", &rows)
        );
        let partial = |d: &Path| {
            std::fs::read_dir(d).unwrap().any(|e| {
                e.unwrap()
                    .file_name()
                    .to_string_lossy()
                    .contains(".partial-")
            })
        };
        assert!(!partial(&dir));
        let mut s = CsvStream::create(&dir).unwrap();
        s.begin(&columns).unwrap();
        s.row(&[1.0, 2.0]).unwrap();
        assert!(partial(&dir));
        drop(s);
        assert!(!partial(&dir));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
