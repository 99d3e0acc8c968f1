//! The models a user can name: the built-in models (compiled into the crate
//! by the build script, run as generated code) and any `.gear` text (run
//! through the interpreter, no toolchain needed). The command line, the
//! sweep runner and the Python package all load models here, so a model
//! name means the same thing everywhere.

use crate::compiler::{Compiled, compile_str};
use crate::models::{self as built_in, NINE_SPEED_SOURCE, SIMPSON_SOURCE};

/// The models compiled into the crate: (name, source).
pub const BUILT_IN: [(&str, &str); 2] = [
    ("nine-speed", NINE_SPEED_SOURCE),
    ("simpson", SIMPSON_SOURCE),
];

/// The default model of `simulate` and `powerflow`: the paper's vehicle.
pub const DEFAULT: &str = "nine-speed";

/// A compiled model and where it came from.
pub struct Model {
    /// The file path as given, or `built-in model `name``, for messages.
    pub origin: String,
    /// The checked model with its equations.
    pub compiled: Compiled,
    /// The built-in model it is (by name, or a file with the same text),
    /// whose generated code the simulator runs.
    pub built_in: Option<&'static str>,
}

/// A model that did not compile: the diagnostics rendered with
/// `file:line:col` and carets, and a one-line summary.
#[derive(Clone, Debug)]
pub struct CompileError {
    /// Every diagnostic, rendered against the source.
    pub rendered: String,
    /// `could not compile `file`: N errors`.
    pub summary: String,
}

impl Model {
    /// Whether this is the default built-in model.
    pub fn is_default(&self) -> bool {
        self.built_in == Some(DEFAULT)
    }

    /// `nine-speed` for a built-in model, the declared name otherwise.
    pub fn name(&self) -> String {
        self.built_in
            .map_or_else(|| self.compiled.topology.name.clone(), str::to_string)
    }

    /// How the simulator evaluates it: `compiled` (generated code) or
    /// `interpreted`.
    pub fn engine(&self) -> &'static str {
        if self.built_in.is_some() {
            "compiled"
        } else {
            "interpreted"
        }
    }

    /// A built-in model by name (`None` if there is no such model).
    pub fn built_in(name: &str) -> Option<Model> {
        let (name, source) = BUILT_IN.iter().find(|(n, _)| *n == name)?;
        // The built-in sources compile: the build script compiled them.
        let compiled = compile_str(source).ok()?;
        Some(Model {
            origin: format!("built-in model `{name}`"),
            compiled,
            built_in: Some(name),
        })
    }

    /// Compiles `source`; `origin` names it in messages and `file_name` in
    /// the rendered diagnostics. A text equal to a built-in model's (up to
    /// line endings and trailing space) runs as that model's generated code.
    pub fn from_source(origin: &str, file_name: &str, source: &str) -> Result<Model, CompileError> {
        let built_in = BUILT_IN
            .iter()
            .find(|(_, s)| normalise(s) == normalise(source))
            .map(|(n, _)| *n);
        match compile_str(source) {
            Ok(compiled) => Ok(Model {
                origin: origin.to_string(),
                compiled,
                built_in,
            }),
            Err(diagnostics) => {
                let n = diagnostics.errors.len();
                Err(CompileError {
                    rendered: diagnostics.render(file_name, source),
                    summary: format!(
                        "could not compile `{file_name}`: {n} error{}",
                        if n == 1 { "" } else { "s" }
                    ),
                })
            }
        }
    }
}

/// Something to do with a model that implements `orrery::runtime::Model`.
pub trait WithModel {
    /// What it gives.
    type Output;
    /// Does it. The model can be cloned (a sweep sets parameters on its own
    /// copy per run) and moved to another thread. Not `Sync`: the
    /// interpreter keeps scratch buffers in `RefCell`s. [`Model`] itself is
    /// neither `Send` nor `Sync` (its syntax tree holds `proc_macro2`
    /// spans), so a parallel sweep keeps the source text and compiles it
    /// once per thread (`crate::sweep`).
    fn run<M: crate::runtime::Model + Clone + Send>(self, model: &M) -> Self::Output;
}

/// Runs `job` on the energy-audit variant of `model`: the generated code of
/// a built-in model, the interpreter on the compiled declaration otherwise.
pub fn with_sim_model<W: WithModel>(model: &Model, job: W) -> W::Output {
    match model.built_in {
        Some("nine-speed") => job.run(&built_in::nine_speed_audit::NineSpeedAudit::new(
            [0.0; built_in::nine_speed_audit::M],
        )),
        Some("simpson") => job.run(&built_in::simpson_audit::SimpsonAudit::new(
            [0.0; built_in::simpson_audit::M],
        )),
        _ => job.run(&model.compiled.audited().model()),
    }
}

fn normalise(source: &str) -> String {
    source.replace("\r\n", "\n").trim_end().to_string()
}

/// `` `nine-speed`, `simpson` ``.
pub fn built_in_names() -> String {
    BUILT_IN
        .iter()
        .map(|(n, _)| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}
