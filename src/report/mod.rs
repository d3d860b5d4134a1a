//! Figures of a run (plotters): what `hyq-gpu plot` writes.

pub mod plots;
pub mod sidecar;
pub mod view;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Errors of reading what a run wrote.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error(
        "{0} does not exist; pass a run directory (from `hyq-gpu optimize`) or a trajectory CSV (from `hyq-gpu simulate`)"
    )]
    Missing(PathBuf),
    #[error("{path} is not a trajectory CSV: {message}")]
    BadCsv { path: PathBuf, message: String },
    #[error("cannot draw {path}: {message}")]
    Draw { path: PathBuf, message: String },
    #[error(transparent)]
    Run(#[from] crate::run::RunError),
    #[error(transparent)]
    Task(#[from] crate::task::TaskError),
}

/// A CSV file as named numeric columns.
#[derive(Clone, Debug, Default)]
pub struct Table {
    pub names: Vec<String>,
    pub index: HashMap<String, usize>,
    pub rows: Vec<Vec<f64>>,
}

impl Table {
    /// Reads a CSV with a header row (RFC 4180 quoting, names kept exactly) and numeric rows.
    pub fn read(path: &Path) -> Result<Self, ReportError> {
        let bad = |message: String| ReportError::BadCsv {
            path: path.to_path_buf(),
            message,
        };
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(true)
            .flexible(true)
            .from_path(path)
            .map_err(|e| bad(e.to_string()))?;
        let names: Vec<String> = reader
            .headers()
            .map_err(|e| bad(e.to_string()))?
            .iter()
            .map(str::to_string)
            .collect();
        if names.is_empty() || names.iter().all(|n| n.is_empty()) {
            return Err(bad("it is empty".into()));
        }
        // Names as written; a hand-written header with spaces after its commas (`time, base_x`)
        // is also found by the trimmed names where they do not clash with another column.
        let mut index: HashMap<String, usize> = names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.clone(), i))
            .collect();
        for (i, n) in names.iter().enumerate() {
            index.entry(n.trim().to_string()).or_insert(i);
        }
        let mut rows = vec![];
        let mut record = csv::StringRecord::new();
        loop {
            match reader.read_record(&mut record) {
                Ok(true) => {}
                Ok(false) => break,
                Err(e) => return Err(bad(e.to_string())),
            }
            // The reader stands after the record's line (records hold no newline here).
            let line = reader.position().line().saturating_sub(1).max(2);
            if record.iter().all(|v| v.trim().is_empty()) {
                continue;
            }
            let row: Result<Vec<f64>, _> = record.iter().map(|v| v.trim().parse::<f64>()).collect();
            let row = row.map_err(|e| bad(format!("line {line}: {e}")))?;
            if row.len() != names.len() {
                return Err(bad(format!(
                    "line {line} has {} fields, the header {}",
                    row.len(),
                    names.len()
                )));
            }
            rows.push(row);
        }
        if rows.is_empty() {
            return Err(bad("it has no rows".into()));
        }
        Ok(Self { names, index, rows })
    }

    /// A column by name.
    pub fn col(&self, name: &str) -> Option<Vec<f64>> {
        let i = *self.index.get(name)?;
        Some(self.rows.iter().map(|r| r[i]).collect())
    }

    pub fn has(&self, name: &str) -> bool {
        self.index.contains_key(name)
    }
}
