//! Figures of a run (plotters): what `hyq-gpu plot` writes.

pub mod plots;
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
    pub fn read(path: &Path) -> Result<Self, ReportError> {
        let bad = |message: String| ReportError::BadCsv {
            path: path.to_path_buf(),
            message,
        };
        let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
        let mut lines = text.lines();
        let header = lines.next().ok_or_else(|| bad("it is empty".into()))?;
        let names: Vec<String> = header.split(',').map(|s| s.trim().to_string()).collect();
        let index = names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.clone(), i))
            .collect();
        let mut rows = vec![];
        for (k, line) in lines.enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let row: Result<Vec<f64>, _> =
                line.split(',').map(|v| v.trim().parse::<f64>()).collect();
            let row = row.map_err(|e| bad(format!("line {}: {e}", k + 2)))?;
            if row.len() != names.len() {
                return Err(bad(format!(
                    "line {} has {} fields, the header {}",
                    k + 2,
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
