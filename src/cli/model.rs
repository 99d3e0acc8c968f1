//! Finding, reading and compiling a model: a `.gear` file, or a built-in model
//! by name; and running the simulator on it ([`with_sim_model`]): the
//! generated energy-audit code for a built-in model, the interpreted
//! energy-audit model for any other `.gear` file (no toolchain at run time).

use super::CliError;
pub use orrery::catalog::{BUILT_IN, DEFAULT, Model, WithModel, built_in_names, with_sim_model};
use std::fs;
use std::path::Path;

/// How a simulation model is evaluated: `compiled` (generated code) or
/// `interpreted`.
pub fn engine_of(model: &Model) -> &'static str {
    model.engine()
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
    Model::from_source(&origin, &file_name, &source)
        .map_err(|e| CliError::with_detail(e.rendered, e.summary))
}
