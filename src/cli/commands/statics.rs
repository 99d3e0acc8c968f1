//! `orrery statics`: the static torque of every engaged shift element, every
//! gear-set element and the output per unit input torque, in every gear of the
//! shift matrix (system (2) with J·ω̇ = 0, lossless).

use super::{fmt_ratio, to_json};
use crate::cli::CliError;
use crate::cli::args::StaticsArgs;
use crate::cli::{model, output};
use orrery::compiler::ast::MemberRole;
use orrery::compiler::topology::Topology;
use orrery::report::{GearStatics, StaticsTable, require_shift_matrix};

/// Runs the command.
pub fn run(args: &StaticsArgs) -> Result<(), CliError> {
    let model = model::load(&args.model)?;
    let topo = &model.compiled.topology;
    require_shift_matrix(&model.origin, topo).map_err(CliError::new)?;
    let table = StaticsTable::of(topo);
    if args.json {
        return output::stdout(&to_json(&table)?);
    }
    output::stdout(&render(topo, &table.gears))
}

/// Three decimals, without `-0.000`.
fn num(v: f64) -> String {
    let s = format!("{v:.3}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// Right-aligned cells under a header, two spaces apart.
fn table(header: &[String], rows: &[Vec<String>]) -> String {
    let widths: Vec<usize> = (0..header.len())
        .map(|i| {
            rows.iter()
                .filter_map(|r| r.get(i))
                .chain(std::iter::once(&header[i]))
                .map(|s| s.chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut out = String::new();
    for row in std::iter::once(header).chain(rows.iter().map(Vec::as_slice)) {
        let cells: Vec<String> = row
            .iter()
            .zip(&widths)
            .enumerate()
            .map(|(i, (s, &w))| {
                let fill = " ".repeat(w.saturating_sub(s.chars().count()));
                if i == 0 {
                    format!("{s}{fill}")
                } else {
                    format!("{fill}{s}")
                }
            })
            .collect();
        out.push_str(cells.join("  ").trim_end());
        out.push('\n');
    }
    out
}

/// Two tables: shift elements and output, then gear-set elements.
fn render(topo: &Topology, gears: &[GearStatics]) -> String {
    let mut out = format!(
        "Static torques of `{}` per unit input torque (lossless; shift-element torque T acts \
         +T on its `to` member, gear-set torques act on their members)\n\n",
        topo.name
    );
    let mut header = vec!["gear".to_string(), "ratio".to_string()];
    header.extend(topo.shift_elements.iter().map(|s| s.name.clone()));
    let fixed: Vec<&str> = topo
        .members
        .iter()
        .filter(|m| m.role == MemberRole::Fixed)
        .map(|m| m.name.as_str())
        .collect();
    header.extend(fixed.iter().map(|m| format!("fixed {m}")));
    header.push("output".into());
    let rows: Vec<Vec<String>> = gears
        .iter()
        .map(|g| {
            let mut row = vec![g.name.clone(), fmt_ratio(g.ratio)];
            for s in &topo.shift_elements {
                let cell = if g.idle.contains(&s.name) {
                    "0 (idle)".to_string()
                } else {
                    g.elements
                        .0
                        .iter()
                        .find(|(n, _)| *n == s.name)
                        .map_or_else(String::new, |(_, t)| num(*t))
                };
                row.push(cell);
            }
            for m in &fixed {
                let t = g.fixed.0.iter().find(|(n, _)| n == m);
                row.push(t.map_or_else(String::new, |(_, t)| num(*t)));
            }
            row.push(g.output.map_or_else(|| "—".into(), num));
            row
        })
        .collect();
    out.push_str(&table(&header, &rows));
    if !fixed.is_empty() {
        out.push_str("(`fixed m`: the torque the housing exerts on fixed member m)\n");
    }

    if !topo.gearsets.is_empty() {
        out.push_str("\nGear-set element torques (T_a sun, T_b carrier, T_c ring)\n\n");
        let mut header = vec!["gear".to_string()];
        for n in 1..=topo.gearsets.len() {
            header.extend([format!("T_a{n}"), format!("T_b{n}"), format!("T_c{n}")]);
        }
        let rows: Vec<Vec<String>> = gears
            .iter()
            .map(|g| {
                let mut row = vec![g.name.clone()];
                for set in &topo.gearsets {
                    match g.gearsets.0.iter().find(|(n, _)| *n == set.name) {
                        Some((_, t)) => row.extend([num(t.sun), num(t.carrier), num(t.ring)]),
                        None => row.extend(["—".to_string(), "—".into(), "—".into()]),
                    }
                }
                row
            })
            .collect();
        out.push_str(&table(&header, &rows));
        let names: Vec<String> = topo
            .gearsets
            .iter()
            .enumerate()
            .map(|(i, s)| format!("{} = set {}", s.name, i + 1))
            .collect();
        out.push_str(&format!("({})\n", names.join(", ")));
    }
    for g in gears {
        if let Some(note) = &g.note {
            out.push_str(&format!("gear {}: {note}\n", g.name));
        }
    }
    out.push_str(&super::freewheel_lines(
        gears.iter().map(|g| (&g.name, &g.freewheels)),
    ));
    out
}
