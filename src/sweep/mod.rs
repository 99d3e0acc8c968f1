//! Calibration sweeps (issue 14): one model and base scenario, varied
//! quantities as grids, lists or Latin-hypercube samples, one row of
//! parameters, shift-quality metrics and status per run.
//!
//! SKELETON: filled in by the sweep helpers.

pub mod drive;
pub mod row;
pub mod spec;
pub mod store;

pub use row::{Column, Kind, Row, Value};
pub use spec::{Sweep, SweepError};
