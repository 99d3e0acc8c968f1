//! One row per run of a sweep: the typed columns every store (Parquet,
//! CSV, pandas) shares. Column 0 is always `run` (the run's index in the
//! sweep), so a row can be found again after a restart.

use serde::Serialize;

/// The type of a column.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Kind {
    /// A 64-bit integer (`run`, step counts), never null.
    Int,
    /// A double, null where the run has no such value (a failed run, a
    /// metric the model lacks).
    Float,
    /// UTF-8 text (`status`, `error`), never null (empty instead).
    Text,
}

/// A named, typed column.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Column {
    /// Column name (`run`, `on_ramp_s`, `s1_shift_time_s`, …).
    pub name: String,
    /// Its type.
    pub kind: Kind,
}

/// A value of a row, of its column's [`Kind`].
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Value {
    /// An [`Kind::Int`] value.
    Int(i64),
    /// A [`Kind::Float`] value (`None` is null).
    Float(Option<f64>),
    /// A [`Kind::Text`] value.
    Text(String),
}

/// A run's values, in column order.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Row {
    /// One value per column of the sweep.
    pub values: Vec<Value>,
}

impl Row {
    /// The run index (column 0).
    pub fn run(&self) -> Option<usize> {
        match self.values.first() {
            Some(Value::Int(i)) => usize::try_from(*i).ok(),
            _ => None,
        }
    }
}
