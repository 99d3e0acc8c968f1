//! Integration errors.

use core::fmt;

/// Which quantity was found not finite (NaN or ±∞).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// The state x (initial value, or the state after a step).
    State,
    /// The right-hand side f(t, x), at the start of a step or in a stage
    /// (after the step size was reduced down to the floor).
    Derivative,
    /// The Jacobian ∂f/∂x (the index is the row, i.e. the equation).
    Jacobian,
    /// The time derivative ∂f/∂t.
    TimeDerivative,
}

impl fmt::Display for Quantity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Quantity::State => "state x",
            Quantity::Derivative => "derivative f(t, x)",
            Quantity::Jacobian => "Jacobian row df/dx",
            Quantity::TimeDerivative => "time derivative df/dt",
        })
    }
}

/// Why an integration stopped. Every variant carries the time t at which
/// it happened and, where one applies, the index of the offending state
/// component.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Error {
    /// The step size fell below the floor: below `Options::hmin`, or so small
    /// that t + h/10 = t in rounding (rodas.f's test 0.1·|h| ≤ |t|·uround).
    StepSizeTooSmall {
        /// Time of the step start.
        t: f64,
        /// The step size that was too small.
        h: f64,
    },
    /// A value was NaN or infinite: the initial state, f or its derivatives
    /// at an accepted state, or (after repeated step-size reductions down
    /// to the floor) a stage derivative or the new state.
    NonFinite {
        /// Time of the step start.
        t: f64,
        /// Component (state index, or Jacobian row).
        index: usize,
        /// Which quantity.
        quantity: Quantity,
    },
    /// The iteration matrix 1/(hγ)·I − J stayed singular (an exact zero
    /// pivot) after halving the step size `Options::max_singular − 1` times.
    Singular {
        /// Time of the step start.
        t: f64,
        /// The last step size tried.
        h: f64,
        /// The column of the zero pivot (a state index).
        index: usize,
    },
    /// More than `Options::max_steps` steps (accepted plus rejected).
    TooManySteps {
        /// Time reached.
        t: f64,
        /// The limit.
        max_steps: usize,
    },
    /// A tolerance is invalid: both must be finite, atol > 0, rtol ≥ 0.
    InvalidTolerance {
        /// Component (0 for a scalar tolerance).
        index: usize,
        /// The relative tolerance given.
        rtol: f64,
        /// The absolute tolerance given.
        atol: f64,
    },
    /// A slice has the wrong length for the system's dimension (run-time
    /// dimension front end: the state, per-component tolerances, or a
    /// system whose [`DynSystem::dim`](crate::DynSystem::dim) changed in a
    /// control callback).
    DimensionMismatch {
        /// What has the wrong length, e.g. `"x"` or `"DynOptions::rtol"`.
        name: &'static str,
        /// The length needed (the system's dimension).
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// Another argument or option is invalid.
    InvalidArgument {
        /// Its name, e.g. `"t_end"` or `"Options::hmax"`.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What it must satisfy.
        requirement: &'static str,
    },
}

impl Error {
    /// The time at which the error occurred, where one applies.
    pub fn time(&self) -> Option<f64> {
        match *self {
            Error::StepSizeTooSmall { t, .. }
            | Error::NonFinite { t, .. }
            | Error::Singular { t, .. }
            | Error::TooManySteps { t, .. } => Some(t),
            Error::InvalidTolerance { .. }
            | Error::DimensionMismatch { .. }
            | Error::InvalidArgument { .. } => None,
        }
    }

    /// The offending state index, where one applies.
    pub fn index(&self) -> Option<usize> {
        match *self {
            Error::NonFinite { index, .. }
            | Error::Singular { index, .. }
            | Error::InvalidTolerance { index, .. } => Some(index),
            _ => None,
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Error::StepSizeTooSmall { t, h } => {
                write!(f, "step size too small at t = {t:e}: h = {h:e}")
            }
            Error::NonFinite { t, index, quantity } => {
                write!(f, "non-finite {quantity} in component {index} at t = {t:e}")
            }
            Error::Singular { t, h, index } => write!(
                f,
                "singular iteration matrix at t = {t:e} (h = {h:e}, zero pivot in column {index})"
            ),
            Error::TooManySteps { t, max_steps } => {
                write!(
                    f,
                    "more than {max_steps} steps needed, stopped at t = {t:e}"
                )
            }
            Error::InvalidTolerance { index, rtol, atol } => write!(
                f,
                "invalid tolerance for component {index}: rtol = {rtol:e}, atol = {atol:e} \
                 (need finite rtol >= 0 and atol > 0)"
            ),
            Error::DimensionMismatch {
                name,
                expected,
                found,
            } => write!(
                f,
                "{name} has length {found}, but the system's dimension is {expected}"
            ),
            Error::InvalidArgument {
                name,
                value,
                requirement,
            } => write!(f, "invalid argument {name} = {value:e}: {requirement}"),
        }
    }
}

impl core::error::Error for Error {}
