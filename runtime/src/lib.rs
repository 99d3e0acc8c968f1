//! The orrery runtime: what a generated transmission model needs at run time.
//!
//! `#![no_std]` and, by default, without `alloc`, so the same model and
//! integrator run in a desktop simulation and inside a controller's
//! firmware. The optional feature `alloc` adds `DynIntegrator` (below),
//! the only part that needs a heap.
//!
//! * [`System`] — the trait every generated model (and every hand-written test
//!   problem) implements: right-hand side, analytic Jacobian, time derivative.
//! * [`InputSignals`] — time-varying inputs (clutch pressure commands,
//!   throttle) that generated models read; their time derivatives feed the
//!   non-autonomous Rosenbrock term.
//! * [`Integrator`] — Rosenbrock integrators ([`Method::Rodas4`],
//!   [`Method::Rodas5P`], [`Method::Ros34Pw2`]; coefficients in [`tableau`])
//!   with the step-size control of Hairer's `rodas.f` ([`Controller::Hairer`])
//!   or a PI controller, dense output, breakpoints, control callbacks and a
//!   fixed-step mode. All work space lives in the integrator: no heap.
//! * [`DynSystem`], [`DynObserver`] — the same interfaces over slices, for
//!   systems whose dimension is known only at run time (a model interpreted
//!   from a `.gear` file); always available, no allocator needed.
//! * `DynIntegrator` with `DynOptions` (feature `alloc`) — the integrator
//!   for a [`DynSystem`]: the same algorithm, options and bit-for-bit the
//!   same results as [`Integrator`], with its work space in `Vec`s sized to
//!   [`DynSystem::dim`] when an integration starts. Wrong lengths (state,
//!   per-component tolerances) are [`Error::DimensionMismatch`].
//!
//!   Both integrators are thin front ends of one Rosenbrock core written
//!   over slices ([`rosenbrock`]), so the step-size control, dense output,
//!   stops and error handling exist once and cannot drift apart; the
//!   const-generic front end keeps compile-time loop bounds and array
//!   storage (the core is generic over both), so it costs about what the
//!   array-only integrator did (`benches/integrator.rs`).
//! * [`math`] — the float functions generated code may call (a `libm` shim:
//!   `core` has no `sqrt`, `exp`, …) plus smooth table interpolation.
//!
//! # Integrating
//!
//! ```
//! use orrery_runtime::{Integrator, Method, Options, SampleEvery, System};
//!
//! /// y' = -50 (y - cos t), a mildly stiff scalar problem.
//! struct Relax;
//! impl System<1> for Relax {
//!     fn rhs(&self, t: f64, x: &[f64; 1], dx: &mut [f64; 1]) {
//!         dx[0] = -50.0 * (x[0] - orrery_runtime::math::cos(t));
//!     }
//!     fn jacobian(&self, _t: f64, _x: &[f64; 1], jac: &mut [[f64; 1]; 1]) {
//!         jac[0][0] = -50.0;
//!     }
//!     fn dfdt(&self, t: f64, _x: &[f64; 1], ft: &mut [f64; 1]) {
//!         ft[0] = -50.0 * orrery_runtime::math::sin(t);
//!     }
//! }
//!
//! let opts = Options::new(Method::Rodas4).with_tol(1e-8, 1e-8);
//! let mut integ = Integrator::new(opts)?;
//! let mut x = [0.0];
//! let mut last = 0.0;
//! // Samples every 0.1 from the dense output (no extra steps).
//! let mut samples = SampleEvery::new(0.1, |_t: f64, x: &[f64; 1]| last = x[0]);
//! let stats = integ.integrate(&mut Relax, 0.0, &mut x, 2.0, &mut samples)?;
//! assert!(stats.accepted > 0 && stats.f_evals > 0);
//! assert!((x[0] - last).abs() < 1e-12);
//! # Ok::<(), orrery_runtime::Error>(())
//! ```
//!
//! Observers ([`Observer`]) request samples (every dt: [`SampleEvery`], at
//! given times: [`SampleAt`]), control callbacks with `&mut` access to the
//! system at a fixed period ([`ControlEvery`]) and extra stops ([`Tstops`]);
//! implement the trait directly to combine them. Steps end exactly on
//! every [`System::next_breakpoint`], stop and control time.
//!
//! For hardware-in-the-loop use, [`Options::fixed`] integrates with uniform
//! steps without error control, and [`Integrator::step_fixed`] does a single
//! step. Failures are [`Error`]s (with t and the state index), never panics;
//! the counters are returned as [`Stats`].
//!
//! # Compatibility with `rodas.f`
//!
//! With [`Method::Rodas4`], [`Controller::Hairer`] and the default options,
//! an integration between two stops takes exactly the steps of Hairer's
//! `rodas.f` (version of 28 Oct 1996, `IWORK(2) = 1`): on the test set's
//! HIRES, ROBER, VDPOL and POLLU the counts NSTEP, NACCPT, NREJCT
//! ([`Stats::rodas_nrejct`]), NFCN and NJAC agree exactly (see
//! `tests/rodas_counts.rs` and `BENCHMARKS.md`). Deliberate differences, none
//! of which changes a step of a regular integration: the floor and step-count
//! checks are also made after a rejection; a non-finite stage value rejects
//! the step (h/5) instead of being propagated; the singular-matrix counter
//! restarts after every accepted step; stops (breakpoints, tstops, control
//! times) restart the controller as a new call of `rodas.f` would.
#![no_std]
#![forbid(unsafe_code)]
// The unit tests of `math` (whose code is shared with the compiler's
// engineers and stays as it is) use a plain range comparison.
#![cfg_attr(test, allow(clippy::manual_range_contains))]

#[cfg(feature = "alloc")]
extern crate alloc;

#[cfg(feature = "alloc")]
mod dynamic;
mod error;
mod integrator;
mod linalg;
pub mod math;
pub mod model;
mod observer;
mod options;
pub mod rosenbrock;
pub mod sparse;
mod system;
pub mod tableau;

#[cfg(feature = "alloc")]
pub use dynamic::{DynIntegrator, DynOptions, DynTolerance};
pub use error::{Error, Quantity};
pub use integrator::{Integrator, Stats};
pub use model::Model;
pub use observer::{ControlEvery, DynObserver, Observer, SampleAt, SampleEvery, Tstops};
pub use options::{Controller, MIN_TOLERANCE, Method, Options, Tolerance};
pub use sparse::LuPlan;
pub use system::{DynSystem, InputSignals, System};
