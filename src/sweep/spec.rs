//! The sweep file and its runs. SKELETON: the signatures other modules
//! and the Python package rely on; the sweep-core helper implements them.

use super::row::{Column, Row};
use std::path::Path;

/// A sweep that could not be loaded: the file, the key or line, and what
/// was expected.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {message}")]
pub struct SweepError {
    /// The sweep file (or what it names: model, scenario).
    pub file: String,
    /// What is wrong.
    pub message: String,
}

/// A loaded sweep: its runs are numbered 0..len().
pub struct Sweep {}

impl Sweep {
    /// Reads and checks a sweep file (paths in it are relative to its directory).
    pub fn from_file(path: &Path) -> Result<Sweep, SweepError> {
        let _ = path;
        unimplemented!("skeleton")
    }
    /// Parses a sweep from text; `file` names it in errors, `base_dir` resolves relative paths.
    pub fn from_toml(file: &str, text: &str, base_dir: &Path) -> Result<Sweep, SweepError> {
        let _ = (file, text, base_dir);
        unimplemented!("skeleton")
    }
    /// The sweep's name.
    pub fn name(&self) -> &str {
        unimplemented!("skeleton")
    }
    /// Number of runs.
    pub fn len(&self) -> usize {
        unimplemented!("skeleton")
    }
    /// Whether it has no runs.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The columns of every row (`run`, the varied quantities, `status`, `error`, `steps`, metrics).
    pub fn columns(&self) -> &[Column] {
        unimplemented!("skeleton")
    }
    /// Names of the varied quantities, in file order.
    pub fn varied(&self) -> Vec<String> {
        unimplemented!("skeleton")
    }
    /// For a full grid: the number of values of each varied quantity (heat maps).
    pub fn grid_shape(&self) -> Option<Vec<usize>> {
        unimplemented!("skeleton")
    }
    /// A digest of everything that decides the rows (sweep, model and scenario text).
    pub fn fingerprint(&self) -> String {
        unimplemented!("skeleton")
    }
    /// Runs run `index`; never panics: a failed run is a row with status `failed`.
    pub fn run(&self, index: usize) -> Row {
        let _ = index;
        unimplemented!("skeleton")
    }
    /// Runs `indices` on `jobs` threads (all cores if `None`), rows in the order of `indices`.
    pub fn run_many(&self, indices: &[usize], jobs: Option<usize>) -> Vec<Row> {
        let _ = (indices, jobs);
        unimplemented!("skeleton")
    }
}
