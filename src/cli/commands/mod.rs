//! One module per subcommand; [`run`] dispatches.

mod check;
mod efficiency;
mod equations;
pub mod fmu;
mod powerflow;
mod ratios;
mod simulate;
mod statics;
mod sweep;

use super::CliError;
use super::args::Command;
use orrery::compiler::topology::{GearData, Topology};
use serde::Serialize;

/// Runs one subcommand.
pub fn run(command: Command) -> Result<(), CliError> {
    match command {
        Command::Equations(a) => equations::run(&a),
        Command::Ratios(a) => ratios::run(&a),
        Command::Statics(a) => statics::run(&a),
        Command::Efficiency(a) => efficiency::run(&a),
        Command::Check(a) => check::run(&a),
        Command::Simulate(a) => simulate::run(&a),
        Command::Powerflow(a) => powerflow::run(&a),
        Command::Fmu(a) => fmu::run(&a),
        Command::Sweep(a) => sweep::run(&a),
    }
}

/// The gear of the shift matrix called `name`, or an error listing them.
pub fn find_gear<'t>(topo: &'t Topology, name: &str) -> Result<&'t GearData, CliError> {
    topo.gears.iter().find(|g| g.name == name).ok_or_else(|| {
        if topo.gears.is_empty() {
            CliError::new(format!(
                "unknown gear `{name}`: model `{}` has no shift matrix (`gears {{ … }}`)",
                topo.name
            ))
        } else {
            CliError::new(format!(
                "unknown gear `{name}`: the shift matrix of `{}` has {}",
                topo.name,
                topo.gears
                    .iter()
                    .map(|g| format!("`{}`", g.name))
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        }
    })
}

/// Pretty JSON with a final newline.
pub fn to_json<T: Serialize>(value: &T) -> Result<String, CliError> {
    serde_json::to_string_pretty(value)
        .map(|s| s + "\n")
        .map_err(|e| CliError::new(format!("internal error: cannot encode JSON: {e}")))
}

/// A ratio for tables: 4 decimals, or `—` when there is none.
pub fn fmt_ratio(ratio: Option<f64>) -> String {
    match ratio {
        Some(r) if r.is_finite() => format!("{r:.4}"),
        _ => "—".into(),
    }
}

/// The freewheel section of the ratio and statics tables: one line per gear,
/// `gear 1: F1 carries 1.429 (coast: overruns)`; empty for a model without
/// freewheels.
pub fn freewheel_lines<'a>(
    gears: impl Iterator<Item = (&'a String, &'a Vec<orrery::report::FreewheelNote>)>,
) -> String {
    let mut out = String::new();
    for (gear, notes) in gears {
        if notes.is_empty() {
            continue;
        }
        if out.is_empty() {
            out.push_str("\nFreewheels (torque per unit input torque; slip in the locking frame per unit input speed)\n");
        }
        let parts: Vec<String> = notes
            .iter()
            .map(|n| format!("{} {}", n.name, n.text))
            .collect();
        out.push_str(&format!("gear {gear}: {}\n", parts.join("; ")));
    }
    out
}
