//! `orrery check`: compile, then a one-line summary (errors: all of them,
//! rendered with `file:line:col` and carets, on stderr).

use crate::cli::CliError;
use crate::cli::args::CheckArgs;
use crate::cli::model;
use crate::cli::output;

/// Runs the command.
pub fn run(args: &CheckArgs) -> Result<(), CliError> {
    let model = model::load(&args.model)?;
    let eq = &model.compiled.equations;
    let topo = &model.compiled.topology;
    let plural = |n: usize, word: &str| format!("{n} {word}{}", if n == 1 { "" } else { "s" });
    output::stdout(&format!(
        "{}: ok: model {}: {}, {}, {}, {} ({}, {}, {})\n",
        model.origin,
        topo.name,
        plural(eq.states.len(), "state"),
        plural(eq.inputs.len(), "input"),
        plural(eq.params.len(), "parameter"),
        plural(topo.gears.len(), "gear"),
        plural(topo.members.len(), "member"),
        plural(topo.gearsets.len(), "gear set"),
        plural(topo.shift_elements.len(), "shift element"),
    ))
}
