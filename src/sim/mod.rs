//! Simulation of any model: scenarios, input profiles, the shift controller
//! derived from the gears table, results and power flows.

pub mod inputs;
mod layout;
pub mod metrics;
pub mod plan;
pub mod powerflow;
pub mod profile;
pub mod results;
pub mod run;
pub mod scenario;

pub use powerflow::steady_state_power_flow;
pub use results::{
    Column, ConverterColumns, CsvRows, ElementColumns, Event, FreewheelColumns, GearSetColumns,
    Layout, Results, RunStats,
};
pub use run::{
    EnergyAudit, SampleSink, SimError, energy_audit, model_topology, simulate, simulate_streaming,
};
pub use scenario::Scenario;
