//! The `transmission!` procedural macro: a thin shim over `orrery-compiler`.
//!
//! ```ignore
//! orrery::transmission! {
//!     /// A two-speed test rig.
//!     pub model TwoSpeed;
//!     input member inp { inertia: 0.1 }
//!     ...
//! }
//! ```
//!
//! expands to a module `two_speed` with the generated model `TwoSpeed`. Every
//! mistake in the declaration is reported at once, each as a compile error
//! pointing at the offending tokens.

use proc_macro::TokenStream;

/// Compiles a gearbox declaration into a generated model module.
///
/// See the orrery README for the language. The generated code refers to the
/// runtime through the `orrery` facade crate (`::orrery::runtime`).
#[proc_macro]
pub fn transmission(input: TokenStream) -> TokenStream {
    let opts = orrery_compiler::CodegenOptions {
        runtime: quote_path(),
        ..Default::default()
    };
    match orrery_compiler::compile_tokens(input.into()) {
        Ok(compiled) => compiled.generate(&opts).into(),
        Err(diagnostics) => diagnostics.to_compile_errors().into(),
    }
}

fn quote_path() -> proc_macro2::TokenStream {
    "::orrery::runtime".parse().expect("a valid path")
}
