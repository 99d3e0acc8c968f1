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
//! pointing at the offending tokens; the errors come inside a placeholder
//! module `two_speed`, so that the code using the module reports nothing
//! more (see `orrery_compiler::placeholder` for why that works and when
//! there is no placeholder).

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
    orrery_compiler::expand_tokens(input.into(), &opts).into()
}

fn quote_path() -> proc_macro2::TokenStream {
    "::orrery::runtime".parse().expect("a valid path")
}
