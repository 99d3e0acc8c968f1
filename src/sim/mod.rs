//! Simulation of the paper's vehicle model: scenarios, input profiles, the
//! shift controller and results.

pub mod inputs;
pub mod powerflow;
pub mod profile;
pub mod results;
pub mod run;

pub use powerflow::steady_state_power_flow;
pub use results::{Column, ElementColumns, Event, GearSetColumns, Layout, Results, RunStats};
pub use run::{SimError, simulate};
pub use scenario::Scenario;
pub mod scenario;
