//! # orrery
//!
//! Symbolic model compiler and simulator for multispeed planetary
//! transmissions. Declare a gearbox once (the `transmission!` macro, or a
//! `.gear` file under `models/`), get monomorphic Rust for its equations of
//! motion with the analytic Jacobian, and integrate it with the `no_std`
//! Rosenbrock runtime.
//!
//! * [`transmission!`] — compile a declaration inline;
//! * [`models`] — the models of `models/*.gear`, compiled by the build script;
//! * [`runtime`] — the integrators and the `System` trait;
//! * [`compiler`] — the compiler as a library (analysis, listings, interpreter);
//! * [`report`] — the ratio table and statics as the front ends show them.

pub use orrery_compiler as compiler;
pub use orrery_macros::transmission;
pub use orrery_runtime as runtime;

pub mod catalog;
pub mod report;
pub mod sim;
pub mod sweep;

#[cfg(feature = "cli")]
pub mod plot;

/// The models declared in `models/*.gear`, compiled at build time.
pub mod models {
    include!(concat!(env!("OUT_DIR"), "/models.rs"));
}
