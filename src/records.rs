//! Recorded time series: the table the simulator fills and the CSV writer and figures read.

/// A table of time series: one column per signal, one row per output sample.
///
/// Rows are expected to have `columns.len()` entries; a short row reads as NaN in the columns it
/// lacks, so a ragged table never panics.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Records {
    /// Signal names, e.g. `t`, `ec1`, `tau2`, `theta3`.
    pub columns: Vec<String>,
    /// Samples: `rows[k][j]` is signal `columns[j]` at output sample `k`.
    pub rows: Vec<Vec<f64>>,
}

impl Records {
    /// An empty table with the given column names.
    pub fn new<S: Into<String>>(columns: impl IntoIterator<Item = S>) -> Self {
        Self {
            columns: columns.into_iter().map(Into::into).collect(),
            rows: Vec::new(),
        }
    }

    /// Appends one sample.
    pub fn push(&mut self, row: Vec<f64>) {
        self.rows.push(row);
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Position of a column, by exact name.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    /// True when a column of that name exists.
    pub fn has(&self, name: &str) -> bool {
        self.index_of(name).is_some()
    }

    /// The whole column, one value per row (NaN where a row is too short); `None` if no column
    /// has that name.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.index_of(name)?;
        Some(
            self.rows
                .iter()
                .map(|r| r.get(j).copied().unwrap_or(f64::NAN))
                .collect(),
        )
    }

    /// Reads a table in the form `trajectory.csv` is written in: a header of names, then one
    /// row of numbers a line (Rust's float syntax, `NaN` and `inf` included). A row of another
    /// length or a value that is not a number is an error naming its line (1-based).
    pub fn from_csv(text: &str) -> Result<Self, String> {
        Self::from_csv_reader(text.as_bytes())
    }

    /// [`Records::from_csv`] a line at a time from `reader`, so that only the table is held,
    /// never the file's text as well. A read error or a line that is not UTF-8 is an error
    /// naming its line.
    pub fn from_csv_reader(reader: impl std::io::BufRead) -> Result<Self, String> {
        Self::from_csv_reader_keeping(reader, |_| true)
    }

    /// [`Records::from_csv_reader`] keeping only the columns whose names `keep` accepts (in the
    /// file's order): a reader that needs a few signals of a long run holds only those. Every
    /// row is still checked whole (its length, every value a number).
    pub fn from_csv_reader_keeping(
        mut reader: impl std::io::BufRead,
        keep: impl Fn(&str) -> bool,
    ) -> Result<Self, String> {
        let mut r: Option<(Records, Vec<bool>, usize)> = None;
        let mut line = String::new();
        for number in 1.. {
            line.clear();
            match reader.read_line(&mut line) {
                Ok(0) => break,
                Ok(_) => {}
                Err(e) => return Err(format!("line {number}: {e}")),
            }
            if line.trim().is_empty() {
                continue;
            }
            let Some((table, kept, width)) = r.as_mut() else {
                let names: Vec<&str> = line.split(',').map(str::trim).collect();
                let kept: Vec<bool> = names.iter().map(|n| keep(n)).collect();
                let chosen = names.iter().zip(&kept).filter(|(_, k)| **k);
                let table = Records::new(chosen.map(|(n, _)| *n));
                r = Some((table, kept, names.len()));
                continue;
            };
            let mut row = Vec::with_capacity(table.columns.len());
            let mut values = 0;
            for (v, k) in line
                .split(',')
                .zip(kept.iter().chain(std::iter::repeat(&false)))
            {
                let x = v.trim().parse::<f64>();
                let x = x.map_err(|e| format!("line {number}: {e}"))?;
                if *k {
                    row.push(x);
                }
                values += 1;
            }
            if values != *width {
                return Err(format!(
                    "line {number}: {values} values for {width} columns"
                ));
            }
            table.rows.push(row);
        }
        r.map(|(table, _, _)| table)
            .ok_or_else(|| "empty file: no header line".into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn column_lookup_and_ragged_rows() {
        let mut r = Records::new(["t", "x"]);
        r.push(vec![0.0, 1.0]);
        r.push(vec![1.0]);
        assert_eq!(r.len(), 2);
        assert_eq!(r.column("t"), Some(vec![0.0, 1.0]));
        let x = r.column("x").unwrap();
        assert_eq!(x[0], 1.0);
        assert!(x[1].is_nan());
        assert!(r.column("y").is_none());
        assert!(r.has("x") && !r.has("y"));
    }

    #[test]
    fn csv_reads_back_and_names_bad_lines() {
        let r = Records::from_csv("t,x\n0e0,1.5e-3\n1e0,NaN\n").unwrap();
        assert_eq!(r.columns, vec!["t", "x"]);
        assert_eq!(r.len(), 2);
        assert_eq!(r.rows[0], vec![0.0, 1.5e-3]);
        assert!(r.rows[1][1].is_nan());
        assert!(Records::from_csv("").unwrap_err().contains("header"));
        assert!(Records::from_csv("t,x\n0,1\n2\n")
            .unwrap_err()
            .starts_with("line 3"));
        assert!(Records::from_csv("t,x\n0,abc\n")
            .unwrap_err()
            .starts_with("line 2"));
    }

    /// A reader that yields `text` in pieces of `chunk` bytes, then ends or fails.
    struct Pieces<'a> {
        text: &'a [u8],
        chunk: usize,
        fail: bool,
    }

    impl std::io::Read for Pieces<'_> {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            if self.text.is_empty() && self.fail {
                return Err(std::io::Error::other("disk gone"));
            }
            let n = self.chunk.min(buf.len()).min(self.text.len());
            buf[..n].copy_from_slice(&self.text[..n]);
            self.text = &self.text[n..];
            Ok(n)
        }
    }

    #[test]
    fn the_reader_gives_the_texts_table_and_names_the_line_it_failed_on() {
        let text = "t, x\r\n\n0,1.5\r\n1,-2e-3\n\n2,inf\n";
        let whole = Records::from_csv(text).unwrap();
        assert_eq!(whole.columns, vec!["t", "x"]);
        assert_eq!(
            whole.rows,
            vec![vec![0.0, 1.5], vec![1.0, -2e-3], vec![2.0, f64::INFINITY]]
        );
        for chunk in [1, 3, 64] {
            let pieces = |fail| {
                let text = text.as_bytes();
                std::io::BufReader::with_capacity(4, Pieces { text, chunk, fail })
            };
            assert_eq!(Records::from_csv_reader(pieces(false)).unwrap(), whole);
            // Every line is read before the reader fails, on the line after the last.
            let e = Records::from_csv_reader(pieces(true)).unwrap_err();
            assert_eq!(e, "line 7: disk gone", "chunk {chunk}");
        }
        let bad = b"t,x\n0,1\n\xff,2\n";
        assert!(Records::from_csv_reader(&bad[..])
            .unwrap_err()
            .starts_with("line 3:"));
    }

    #[test]
    fn a_kept_subset_is_the_whole_tables_columns_and_rows_are_still_checked_whole() {
        let text = "t,x,y,z\n0,1,2,3\n1,4,5,6\n";
        let whole = Records::from_csv(text).unwrap();
        let keep = |n: &str| n == "t" || n == "z";
        let some = Records::from_csv_reader_keeping(text.as_bytes(), keep).unwrap();
        assert_eq!(some.columns, vec!["t", "z"]);
        assert_eq!(some.column("z"), whole.column("z"));
        assert_eq!(some.column("t"), whole.column("t"));
        // A bad value in a column not kept, and a short or long row, are still errors.
        let read = |t: &str| Records::from_csv_reader_keeping(t.as_bytes(), keep).unwrap_err();
        assert!(read("t,x,y,z\n0,abc,2,3\n").starts_with("line 2"));
        assert_eq!(read("t,x,y,z\n0,1,2\n"), "line 2: 3 values for 4 columns");
        assert_eq!(
            read("t,x,y,z\n0,1,2,3,4\n"),
            "line 2: 5 values for 4 columns"
        );
        assert!(read("").contains("header"));
    }
}
