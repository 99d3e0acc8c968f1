//! The equation listing: a readable text of the derived system, pinned by
//! snapshot tests. Its first section is the paper's system (2) term by term.

use crate::equations::{Equations, Section};
use crate::symbolic::Symbol;
use std::fmt::Write;

/// How a symbol is written in the listing.
fn symbol_name(eq: &Equations, s: Symbol) -> String {
    let m = eq.inputs.len();
    match s {
        Symbol::State(i) => eq.states[i].display.clone(),
        Symbol::Param(i) => eq.params[i].name.clone(),
        Symbol::Input(k) if k < m => eq.inputs[k].name.clone(),
        Symbol::Input(k) => format!("d{}/dt", eq.inputs[k - m].name),
        Symbol::Time => "t".into(),
        Symbol::Local(i) => eq.locals[i].name.clone(),
    }
}

/// Renders the listing.
pub fn listing(eq: &Equations) -> String {
    let name = |s: Symbol| symbol_name(eq, s);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "model {}: {} states, {} inputs, {} parameters, {} named outputs",
        eq.name,
        eq.states.len(),
        eq.inputs.len(),
        eq.params.len(),
        eq.locals.len()
    );
    let _ = writeln!(out);
    let _ = writeln!(out, "# Member balances (system (2))");
    for bal in &eq.balances {
        let member = &eq.states[bal.member].display;
        let m = member.trim_start_matches("ω_");
        let mut rhs = String::new();
        for (i, t) in bal.terms.iter().enumerate() {
            let tname = &eq.locals[t.local].name;
            match (i, t.sign > 0.0) {
                (0, true) => rhs.push_str(tname),
                (0, false) => {
                    rhs.push('−');
                    rhs.push_str(tname)
                }
                (_, true) => {
                    rhs.push_str(" + ");
                    rhs.push_str(tname)
                }
                (_, false) => {
                    rhs.push_str(" − ");
                    rhs.push_str(tname)
                }
            }
        }
        if rhs.is_empty() {
            rhs.push('0');
        }
        match bal.fixed {
            Some(reaction) => {
                let r = &eq.locals[reaction].name;
                let _ = writeln!(out, "ω̇_{m} = 0 (fixed: {r} = −({rhs}))");
            }
            None => {
                let _ = writeln!(out, "J_{m} · ω̇_{m} = {rhs}");
            }
        }
    }
    // A section left out of `Section::ALL` would drop its locals from the
    // listing; the listing tests run with this check.
    debug_assert!(eq.locals.iter().all(|l| Section::ALL.contains(&l.section)));
    for section in Section::ALL {
        let title = section.title();
        let locals: Vec<_> = eq.locals.iter().filter(|l| l.section == section).collect();
        let states: Vec<usize> = (0..eq.states.len())
            .filter(|&i| state_section(eq, i) == Some(section))
            .collect();
        if locals.is_empty() && states.is_empty() {
            continue;
        }
        let _ = writeln!(out);
        let _ = writeln!(out, "# {title}");
        for l in locals {
            let _ = writeln!(out, "{} = {}", l.name, eq.graph.display(l.expr, &name));
        }
        for i in states {
            let _ = writeln!(
                out,
                "d{}/dt = {}",
                eq.states[i].display,
                eq.graph.display(eq.derivatives[i], &name)
            );
        }
    }
    out
}

fn state_section(eq: &Equations, i: usize) -> Option<Section> {
    use crate::equations::StateKind::*;
    match eq.states[i].kind {
        MemberSpeed => None,
        GearSetTwist => Some(Section::GearSets),
        FrictionState | Pressure | Temperature => Some(Section::Friction),
        ShaftTwist | WheelSpeed | VehicleSpeed => Some(Section::LoadSide),
        Energy => Some(Section::Audit),
    }
}
