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
}
