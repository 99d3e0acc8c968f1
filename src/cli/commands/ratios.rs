//! `orrery ratios`: the ratio table of the shift matrix (or of every
//! combination of shift elements that leaves one degree of freedom).

use super::{fmt_ratio, to_json};
use crate::cli::CliError;
use crate::cli::args::RatiosArgs;
use crate::cli::{model, output};
use orrery::report::{RatioRow, RatioTable};

/// Runs the command.
pub fn run(args: &RatiosArgs) -> Result<(), CliError> {
    let model = model::load(&args.model)?;
    let topo = &model.compiled.topology;
    if !args.all_combinations && topo.gears.is_empty() {
        return Err(CliError::new(format!(
            "{}: model `{}` has no shift matrix (`gears {{ … }}`); try --all-combinations",
            model.origin, topo.name
        )));
    }
    let table = RatioTable::of(topo, args.all_combinations);
    if args.json {
        return output::stdout(&to_json(&table)?);
    }
    output::stdout(&render_table(&table.gears, args.all_combinations))
}

/// `FC1 carries no torque`, `FC1, FC3 carry no torque`.
fn idle_note(idle: &[String]) -> String {
    match idle {
        [] => String::new(),
        [one] => format!("{one} carries no torque"),
        many => format!("{} carry no torque", many.join(", ")),
    }
}

/// The table as aligned text.
fn render_table(table: &[RatioRow], all: bool) -> String {
    let header = ["gear", "elements", "ratio", "dof", "idle"];
    let rows: Vec<[String; 5]> = table
        .iter()
        .map(|g| {
            [
                g.name.clone(),
                g.elements.join(" "),
                fmt_ratio(g.ratio),
                g.dof.to_string(),
                idle_note(&g.idle),
            ]
        })
        .collect();
    let width = |i: usize| {
        rows.iter()
            .map(|r| r[i].chars().count())
            .chain(std::iter::once(header[i].len()))
            .max()
            .unwrap_or(0)
    };
    let widths: Vec<usize> = (0..4).map(width).collect();
    let mut out = String::new();
    let line = |cells: [&str; 5], out: &mut String| {
        let pad = |s: &str, w: usize, right: bool| {
            let fill = " ".repeat(w.saturating_sub(s.chars().count()));
            if right {
                format!("{fill}{s}")
            } else {
                format!("{s}{fill}")
            }
        };
        let text = format!(
            "{}  {}  {}  {}  {}",
            pad(cells[0], widths[0], false),
            pad(cells[1], widths[1], false),
            pad(cells[2], widths[2], true),
            pad(cells[3], widths[3], true),
            cells[4]
        );
        out.push_str(text.trim_end());
        out.push('\n');
    };
    line(header, &mut out);
    for r in &rows {
        line(
            [
                r[0].as_str(),
                r[1].as_str(),
                r[2].as_str(),
                r[3].as_str(),
                r[4].as_str(),
            ],
            &mut out,
        );
    }
    out.push_str(&super::freewheel_lines(
        table.iter().map(|g| (&g.name, &g.freewheels)),
    ));
    if all {
        out.push_str(&format!(
            "{} combinations leave one degree of freedom\n",
            table.len()
        ));
    }
    out
}
