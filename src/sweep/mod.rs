//! Calibration sweeps: one model and base scenario, varied
//! quantities as grids, lists or Latin-hypercube samples, one row of
//! parameters, shift-quality metrics and status per run.
//!
//! # The sweep file
//!
//! ```toml
//! name = "shift-4-5-ramps"
//! description = "…"                # optional
//! model = "nine-speed"             # built-in name, or a .gear path relative to this file
//! scenario = "shift-4-5"           # built-in name, or a .toml path relative to this file
//!
//! [sampling]
//! kind = "grid"                    # grid | list | latin-hypercube (then: samples = 200, seed = 7)
//!
//! [metrics]                        # optional
//! shifts = 1                       # shifts 1..=shifts become metric columns (default 1)
//!
//! [[vary]]
//! name = "on_ramp_s"               # the column of its value x
//! from = 0.1                       # grid: values = [...], or from/to/steps (both ends included)
//! to = 0.5                         # list: values = [...] (run i takes value i)
//! steps = 10                       # latin-hypercube: min = …, max = …
//! set = [                          # what x sets: value = offset + scale · x
//!     { scenario = "pressure.FC2[3][0]", offset = 1.0 },
//!     { scenario = "pressure.FC2[4][0]", offset = 1.5 },
//! ]
//!
//! [[vary]]
//! name = "J_engine"
//! values = [0.25, 0.30, 0.35]
//! param = "J_in"                   # shorthand for set = [{ param = "J_in" }] (also `scenario = …`,
//!                                  # with `offset`/`scale` beside it)
//! ```
//!
//! A `scenario` path addresses the base scenario's TOML value tree (tables
//! by key, arrays by `[i]`, `"quoted keys"`) before it is deserialised into
//! a [`Scenario`](crate::sim::Scenario), so every number a scenario file
//! holds can be varied; the path must exist in the base scenario and hold a
//! number. A `param` is a model parameter by name
//! (`description().param(name)`); every run's value is checked against
//! the parameter's bound when the sweep is loaded.
//!
//! # Runs and rows
//!
//! Run numbering: a grid is row-major (the last `[[vary]]` fastest; see
//! [`Sweep::grid_shape`]); a list runs its values in order; a Latin
//! hypercube has `samples` runs, one per stratum of each quantity's range
//! (ChaCha8 with the seed: the same points everywhere). Each run clones the
//! model, sets its parameters, simulates the run's scenario and becomes one
//! [`Row`] with the columns `run`, one per varied quantity, `status` (`ok`
//! or `failed`), `error` (the message of a failed run), `steps` (accepted +
//! rejected), then the metrics `s{k}_{name}` of shifts `1..=shifts`
//! ([`crate::sim::metrics`]; null where a run failed or has fewer shifts).
//! Rows hold no wall-clock times, so the same run gives the same row
//! bit for bit from the CLI, Python or another machine.

mod apply;
pub mod drive;
pub mod row;
mod sample;
pub mod spec;
pub mod store;

pub use apply::{Path as ScenarioPath, Segment};
pub use row::{Column, Kind, Row, Value};
pub use sample::{grid, latin_hypercube, linspace, list};
pub use spec::{Sweep, SweepError};
