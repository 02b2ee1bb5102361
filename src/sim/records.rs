//! Recorded time series: one column per signal, one row per output sample.

/// A table of time series: `columns` names each entry of every row.
#[derive(Clone, Debug, Default)]
pub struct Records {
    pub columns: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl Records {
    pub fn new(columns: Vec<String>) -> Self {
        Self {
            columns,
            rows: Vec::new(),
        }
    }

    pub fn index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    /// One column by name.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.index(name)?;
        Some(self.rows.iter().map(|r| r[i]).collect())
    }

    pub fn len(&self) -> usize {
        self.rows.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }
}
