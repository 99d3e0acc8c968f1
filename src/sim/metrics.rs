//! Shift-quality metrics of a finished run (issue 14 item 1).
//!
//! INTERFACE SKELETON: the metrics helper replaces the bodies; the field
//! list of [`ShiftMetrics`] may grow, but `fields()` is what the sweep
//! flattens into its rows, so consumers must only use `fields()`, `from`,
//! `to` and `shift_metrics`.

use super::Results;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Settings of the metrics (the scenario's `[metrics]` table).
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MetricOptions {
    /// Synchronisation: input speed within this of the new gear's, rpm.
    #[serde(default = "default_sync_rpm")]
    pub sync_threshold_rpm: f64,
    /// Friction area of shift elements by name, m² (specific energy and
    /// power are reported for the elements named here).
    #[serde(default)]
    pub friction_area_m2: BTreeMap<String, f64>,
}

fn default_sync_rpm() -> f64 {
    10.0
}

impl Default for MetricOptions {
    fn default() -> Self {
        MetricOptions {
            sync_threshold_rpm: default_sync_rpm(),
            friction_area_m2: BTreeMap::new(),
        }
    }
}

/// The metrics of one shift.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ShiftMetrics {
    /// Gear before the shift.
    pub from: String,
    /// Gear after the shift.
    pub to: String,
}

impl ShiftMetrics {
    /// Every metric as (name with unit suffix, value; `None` where the run
    /// or model has no such quantity), in a fixed order for a given model:
    /// `shift_time_s`, `peak_jerk_m_s3`, `energy_FC2_J`, …
    pub fn fields(&self) -> Vec<(String, Option<f64>)> {
        Vec::new()
    }
}

/// The metrics of every shift of `results`, in time order.
pub fn shift_metrics(results: &Results, options: &MetricOptions) -> Vec<ShiftMetrics> {
    let _ = (results, options);
    Vec::new()
}

/// The names [`ShiftMetrics::fields`] gives for a model with these shift
/// elements (model order): a sweep's columns before any run.
pub fn metric_names(element_names: &[String]) -> Vec<String> {
    let _ = element_names;
    Vec::new()
}
