//! Finding, reading and compiling a model: a `.gear` file, or a built-in model
//! by name.

use super::CliError;
use orrery::compiler::{Compiled, compile_str};
use orrery::models::{NINE_SPEED_SOURCE, SIMPSON_SOURCE};
use std::fs;
use std::path::Path;

/// The models compiled into the binary: (name, source).
pub const BUILT_IN: [(&str, &str); 2] = [
    ("nine-speed", NINE_SPEED_SOURCE),
    ("simpson", SIMPSON_SOURCE),
];

/// The built-in model the simulator runs.
pub const SIMULATED: &str = "nine-speed";

/// A compiled model and where it came from.
pub struct Model {
    /// The file path as given, or `built-in model `name``, for messages.
    pub origin: String,
    /// The source text.
    pub source: String,
    /// The checked model with its equations.
    pub compiled: Compiled,
}

impl Model {
    /// Whether this is the built-in nine-speed model (by name, or a file with
    /// the same text).
    pub fn is_simulated_model(&self) -> bool {
        normalise(&self.source) == normalise(NINE_SPEED_SOURCE)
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
    match compile_str(&source) {
        Ok(compiled) => Ok(Model {
            origin,
            source,
            compiled,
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
