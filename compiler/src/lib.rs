//! # orrery-compiler
//!
//! The symbolic model compiler behind orrery. Data flows one way:
//!
//! ```text
//! DSL text / tokens ─parse─▶ ast ─check─▶ topology ─equations─▶ symbolic DAG ─codegen─▶ Rust
//!                                            └─▶ analysis (ratios, DOF, statics, power flow)
//! ```
//!
//! No I/O happens here: callers hand in a `&str` or a `proc_macro2::TokenStream`
//! and get tokens, listings or [`Diagnostics`] back.

pub mod analysis;
pub mod ast;
pub mod check;
pub mod diagnostic;
pub mod parse;
pub mod symbolic;
pub mod topology;

pub use diagnostic::{Diagnostic, Diagnostics};
