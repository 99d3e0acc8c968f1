//! Finding, reading and compiling a model: a `.gear` file, or a built-in model
//! by name; and running the simulator on it ([`with_sim_model`]): the
//! generated energy-audit code for a built-in model, the interpreted
//! energy-audit model for any other `.gear` file (no toolchain at run time).

use super::CliError;
use orrery::compiler::{Compiled, compile_str};
use orrery::models::{self as built_in, NINE_SPEED_SOURCE, SIMPSON_SOURCE};
use std::fs;
use std::path::Path;

/// The models compiled into the binary: (name, source).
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
}

/// Something to do with a model that implements `orrery::runtime::Model`.
pub trait WithModel {
    /// What it gives.
    type Output;
    /// Does it.
    fn run<M: orrery::runtime::Model>(self, model: &M) -> Self::Output;
}

/// How a simulation model is evaluated: `compiled` (generated code) or
/// `interpreted`.
pub fn engine_of(model: &Model) -> &'static str {
    if model.built_in.is_some() {
        "compiled"
    } else {
        "interpreted"
    }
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

/// Whether `spec` should be taken as a path rather than a name: it exists, or
/// it has a directory separator or an extension.
pub fn looks_like_path(spec: &Path) -> bool {
    spec.exists() || spec.components().count() > 1 || spec.extension().is_some()
}

/// Reads a text file with messages that name the file: missing, a directory,
/// unreadable, not UTF-8 (with the line of the first bad byte).
pub fn read_text(path: &Path) -> Result<String, CliError> {
    let shown = path.display();
    if path.is_dir() {
        return Err(CliError::new(format!(
            "cannot read `{shown}`: it is a directory, not a file"
        )));
    }
    let bytes = fs::read(path).map_err(|e| CliError::new(format!("cannot read `{shown}`: {e}")))?;
    String::from_utf8(bytes).map_err(|e| {
        let valid = e.utf8_error().valid_up_to();
        let before = &e.as_bytes()[..valid];
        let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
        let col = before.iter().rev().take_while(|&&b| b != b'\n').count() + 1;
        CliError::new(format!(
            "cannot read `{shown}`: not UTF-8 text (invalid byte at line {line}, column {col})"
        ))
    })
}

/// Loads a model: an existing file (or anything that looks like a path) is
/// read and compiled; otherwise `spec` must name a built-in model. Compile
/// errors are all rendered with `file:line:col` and a caret.
pub fn load(spec: &Path) -> Result<Model, CliError> {
    let (origin, source, file_name) = if looks_like_path(spec) {
        let source = read_text(spec)?;
        let shown = spec.display().to_string();
        (shown.clone(), source, shown)
    } else {
        let name = spec.to_string_lossy();
        let Some((name, source)) = BUILT_IN.iter().find(|(n, _)| *n == name) else {
            return Err(CliError::new(format!(
                "unknown model `{name}`: expected a path to a .gear file or a built-in model: {}",
                built_in_names()
            )));
        };
        (
            format!("built-in model `{name}`"),
            source.to_string(),
            format!("<built-in {name}>"),
        )
    };
    let built_in = BUILT_IN
        .iter()
        .find(|(_, s)| normalise(s) == normalise(&source))
        .map(|(n, _)| *n);
    match compile_str(&source) {
        Ok(compiled) => Ok(Model {
            origin,
            compiled,
            built_in,
        }),
        Err(diagnostics) => {
            let n = diagnostics.errors.len();
            Err(CliError::with_detail(
                diagnostics.render(&file_name, &source),
                format!(
                    "could not compile `{file_name}`: {n} error{}",
                    if n == 1 { "" } else { "s" }
                ),
            ))
        }
    }
}
