//! What a simulation run produces: samples of every state, input and named
//! output at a fixed interval (dense output, not step points), the events,
//! and the integrator's statistics.

use serde::Serialize;
use std::io::Write;

/// A sampled quantity.
#[derive(Clone, Debug, Serialize)]
pub struct Column {
    /// Name (`t`, `omega_in`, `T_FC1`, `P_a2`, `v_vehicle`, `rpm_in`, …).
    pub name: String,
    /// Unit (SI, or `rpm`, `bar`, `km/h` for the derived display columns).
    pub unit: String,
}

/// Something that happened at a time.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Event {
    /// Time, s.
    pub t: f64,
    /// `lock`, `unlock`, `shift_start`, `shift_end`, `gear`, `0-100 km/h`.
    pub kind: String,
    /// The shift element or gear it concerns, if any.
    pub subject: String,
    /// A sentence for people.
    pub detail: String,
}

/// Integrator statistics of the run.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct RunStats {
    /// Steps attempted.
    pub steps: usize,
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// Right-hand-side evaluations.
    pub f_evals: usize,
    /// Jacobian evaluations.
    pub jac_evals: usize,
    /// LU decompositions.
    pub lu_decomps: usize,
    /// Wall time of the integration, s.
    pub wall_time_s: f64,
}

/// A finished run.
#[derive(Clone, Debug, Serialize)]
pub struct Results {
    /// Scenario name.
    pub scenario: String,
    /// Model name.
    pub model: String,
    /// Columns, `t` first.
    pub columns: Vec<Column>,
    /// Column-major samples: `data[c][k]` is column c at sample k.
    #[serde(skip)]
    pub data: Vec<Vec<f64>>,
    /// Events in time order.
    pub events: Vec<Event>,
    /// Integrator statistics.
    pub stats: RunStats,
}

impl Results {
    /// The samples of the column called `name`.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.columns
            .iter()
            .position(|c| c.name == name)
            .map(|i| self.data[i].as_slice())
    }

    /// Sample times.
    pub fn time(&self) -> &[f64] {
        &self.data[0]
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.data.first().map_or(0, Vec::len)
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Index of the last sample at or before t.
    pub fn index_at(&self, t: f64) -> usize {
        self.time().partition_point(|&ti| ti <= t).saturating_sub(1)
    }

    /// Writes all samples as CSV: a header row `t,omega_in,…`, one row per
    /// sample.
    pub fn write_csv<W: Write>(&self, out: W) -> Result<(), csv::Error> {
        let mut w = csv::Writer::from_writer(out);
        w.write_record(self.columns.iter().map(|c| c.name.as_str()))?;
        let mut row = Vec::with_capacity(self.columns.len());
        for k in 0..self.len() {
            row.clear();
            row.extend(self.data.iter().map(|col| format!("{}", col[k])));
            w.write_record(&row)?;
        }
        w.flush()?;
        Ok(())
    }

    /// Events of one kind.
    pub fn events_of(&self, kind: &str) -> impl Iterator<Item = &Event> {
        self.events.iter().filter(move |e| e.kind == kind)
    }
}
