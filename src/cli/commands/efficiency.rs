//! `orrery efficiency`: every gear's efficiency from the gear sets' basic
//! efficiencies η0 and the directions of the statics' power flow
//! ([`orrery::compiler::analysis::efficiency`]).

use super::{find_gear, fmt_ratio, to_json};
use crate::cli::CliError;
use crate::cli::args::EfficiencyArgs;
use crate::cli::{model, output};
use orrery::report::{EfficiencyTable, GearEfficiencyRow, require_shift_matrix};

/// Runs the command.
pub fn run(args: &EfficiencyArgs) -> Result<(), CliError> {
    let model = model::load(&args.model)?;
    let topo = &model.compiled.topology;
    require_shift_matrix(&model.origin, topo).map_err(CliError::new)?;
    let table = match &args.gear {
        Some(name) => EfficiencyTable::of(topo, [find_gear(topo, name)?]),
        None => EfficiencyTable::of(topo, &topo.gears),
    };
    if args.json {
        return output::stdout(&to_json(&table)?);
    }
    output::stdout(&render(&topo.name, &table.gears))
}

fn fixed(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "—".to_string(), |v| format!("{v:.digits$}"))
}

/// The gears, then every lossy set's part in each.
fn render(model: &str, gears: &[GearEfficiencyRow]) -> String {
    let mut out = format!(
        "Static efficiency of `{model}` (each gear set's basic efficiency η0 in the direction \
         of its power flow in the carrier's frame; powers per unit input power)\n\n"
    );
    out.push_str(&format!(
        "{:<6}{:>10}{:>12}{:>10}\n",
        "gear", "ratio", "efficiency", "output"
    ));
    for g in gears {
        out.push_str(&format!(
            "{:<6}{:>10}{:>12}{:>10}\n",
            g.name,
            fmt_ratio(g.ratio),
            fixed(g.efficiency, 5),
            fixed(g.output, 4)
        ));
    }
    let lossy = gears
        .iter()
        .any(|g| g.sets.0.iter().any(|(_, s)| s.eta0.is_some()));
    if lossy {
        out.push_str("\nGear-set losses (through: power in the carrier's frame)\n\n");
        out.push_str(&format!(
            "{:<6}{:<10}{:>8}  {:<11}{:>10}{:>10}\n",
            "gear", "set", "η0", "flow", "through", "loss"
        ));
        for g in gears {
            for (name, s) in &g.sets.0 {
                let Some(eta) = s.eta0 else { continue };
                // Rounding of a set that passes no power prints as 0, not −0.
                let loss = if s.loss.abs() < 1e-12 { 0.0 } else { s.loss };
                out.push_str(&format!(
                    "{:<6}{:<10}{:>8.4}  {:<11}{:>10.4}{:>10.5}\n",
                    g.name, name, eta, s.flow, s.through, loss
                ));
            }
        }
    }
    for g in gears {
        if let Some(note) = &g.note {
            out.push_str(&format!("gear {}: {note}\n", g.name));
        }
    }
    out
}
