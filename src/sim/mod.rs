//! Simulation of the paper's vehicle model: scenarios, input profiles, the
//! shift controller and results.

pub mod profile;
pub mod scenario;
