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
//! and get tokens, listings or [`Diagnostics`] back. The `transmission!` macro
//! (crate `orrery-macros`) and the root build script are thin shims over
//! [`expand_tokens`], [`compile_str`] and [`generate_file`].
//!
//! The DSL is documented in the repository README ("The gearbox language").

pub mod analysis;
pub mod ast;
pub mod check;
pub mod codegen;
pub mod describe;
pub mod diagnostic;
pub mod elements;
pub mod equations;
pub mod interpret;
pub mod listing;
pub mod parse;
pub mod placeholder;
pub mod regularise;
pub mod symbolic;
#[cfg(test)]
mod test_models;
pub mod topology;

pub use codegen::CodegenOptions;
pub use diagnostic::{Diagnostic, Diagnostics};

/// A checked model with its derived equations.
pub struct Compiled {
    /// The declaration's source text: the `.gear` text as given, or for
    /// macro input the tokens' `to_string()` (which [`compile_str`] parses
    /// to the same model). Generated and interpreted models carry it in
    /// their description, for analyses that start from the declaration.
    pub source: String,
    /// Doc comments of the declaration.
    pub docs: Vec<String>,
    /// The resolved topology.
    pub topology: topology::Topology,
    /// The derived ODE system.
    pub equations: equations::Equations,
    /// Inlined and differentiated equations.
    pub expanded: equations::Expanded,
}

impl Compiled {
    /// The equation listing (system (2) first).
    pub fn listing(&self) -> String {
        listing::listing(&self.equations)
    }

    /// The generated Rust module as tokens.
    pub fn generate(&self, opts: &CodegenOptions) -> proc_macro2::TokenStream {
        codegen::generate(self, opts)
    }

    /// The same model with the energy-audit quadratures of
    /// [`equations::derive_audited`] (a second model, `<Name>Audit`).
    pub fn audited(&self) -> Compiled {
        let mut equations = equations::derive_audited(&self.topology);
        let expanded = equations.expand();
        Compiled {
            source: self.source.clone(),
            docs: self.docs.clone(),
            topology: self.topology.clone(),
            equations,
            expanded,
        }
    }

    /// The model's description (what the generated `DESCRIPTION` holds).
    pub fn description(&self) -> describe::OwnedDescription {
        describe::describe(self)
    }

    /// The model, interpreted: an [`orrery_runtime::Model`] evaluating the
    /// same DAG as the generated code, built at run time.
    pub fn model(&self) -> interpret::InterpretedModel {
        interpret::InterpretedModel::new(self)
    }
}

fn compile_model(model: ast::Model, source: String) -> Result<Compiled, Diagnostics> {
    let topology = check::check(&model)?;
    let mut equations = equations::derive(&topology);
    let expanded = equations.expand();
    Ok(Compiled {
        source,
        docs: model.docs,
        topology,
        equations,
        expanded,
    })
}

/// Parses, checks and derives a model from `.gear` source text.
pub fn compile_str(source: &str) -> Result<Compiled, Diagnostics> {
    compile_model(parse::parse_str(source)?, source.to_string())
}

/// Parses, checks and derives a model from macro input tokens.
pub fn compile_tokens(tokens: proc_macro2::TokenStream) -> Result<Compiled, Diagnostics> {
    let source = tokens.to_string();
    compile_model(parse::parse_tokens(tokens)?, source)
}

/// The whole expansion of `transmission! { … }`: the generated module, or,
/// when the declaration has errors, the errors inside a placeholder module
/// of the same name ([`placeholder`]), so that code using the module adds
/// no errors of its own after the real ones.
pub fn expand_tokens(
    tokens: proc_macro2::TokenStream,
    opts: &CodegenOptions,
) -> proc_macro2::TokenStream {
    let source = tokens.to_string();
    let (name, parsed) = parse::parse_tokens_named(tokens);
    match parsed.and_then(|model| compile_model(model, source)) {
        Ok(compiled) => compiled.generate(opts),
        Err(diagnostics) => placeholder::expansion(name.as_ref(), &diagnostics, opts),
    }
}

/// Compiles `.gear` source into a formatted Rust file (for build scripts):
/// `Err` holds the rendered diagnostics (`file:line:col: error: …` with a
/// caret under each span). With `audit`, the file also holds the
/// energy-audit variant of the model (see [`Compiled::audited`]).
pub fn generate_file(
    source: &str,
    file_name: &str,
    opts: &CodegenOptions,
    audit: bool,
) -> Result<String, String> {
    let compiled = compile_str(source).map_err(|d| d.render(file_name, source))?;
    let mut tokens = compiled.generate(opts);
    if audit {
        tokens.extend(compiled.audited().generate(opts));
    }
    codegen::format_file(&tokens, file_name)
        .map_err(|e| format!("{file_name}: internal error: generated code does not parse: {e}"))
}
