//! The orrery runtime: what a generated transmission model needs at run time.
//!
//! `#![no_std]` and without `alloc`, so the same model and integrator run in a
//! desktop simulation and inside a controller's firmware.
//!
//! * [`System`] — the trait every generated model (and every hand-written test
//!   problem) implements: right-hand side, analytic Jacobian, time derivative.
//! * [`InputSignals`] — time-varying inputs (clutch pressure commands,
//!   throttle) that generated models read; their time derivatives feed the
//!   non-autonomous Rosenbrock term.
//! * [`math`] — the float functions generated code may call (a `libm` shim:
//!   `core` has no `sqrt`, `exp`, …) plus smooth table interpolation.
#![no_std]
#![forbid(unsafe_code)]

pub mod math;
mod system;

pub use system::{InputSignals, System};
