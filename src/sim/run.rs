//! Running a scenario on the paper's model (being written).

use super::results::Results;
use super::scenario::Scenario;

/// A simulation that could not finish.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The scenario does not fit the model (unknown element, gear, …).
    #[error("scenario `{scenario}`: {message}")]
    Scenario {
        /// Scenario name.
        scenario: String,
        /// What does not fit.
        message: String,
    },
    /// The integrator failed (step size underflow, non-finite state, …),
    /// with t and the state named.
    #[error("scenario `{scenario}`: integration failed: {message}")]
    Integration {
        /// Scenario name.
        scenario: String,
        /// The runtime's error, with the state's name.
        message: String,
    },
}

/// Runs a scenario on the built-in nine-speed model. `progress` is called
/// with the simulated time now and then (for a progress bar).
pub fn simulate(scenario: &Scenario, progress: &mut dyn FnMut(f64)) -> Result<Results, SimError> {
    let _ = progress;
    Err(SimError::Scenario {
        scenario: scenario.name.clone(),
        message: "not implemented yet".into(),
    })
}
