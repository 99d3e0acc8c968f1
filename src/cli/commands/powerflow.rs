//! `orrery powerflow`: the power flow of one gear — every port's share of the
//! input power, where it splits and merges, and its circulation loops (the
//! paper's Fig. 4) — as text, JSON, DOT and SVG.
//!
//! The flow comes from [`flow_of_gear`]: the statics of the gear
//! (`--source statics`, any model) or the simulated steady state of the
//! gear (`--source steady-state`, any model with an engine:
//! `orrery::sim::steady_state_power_flow` on the generated code of a
//! built-in model or the interpreted model of a `.gear` file). Without
//! `--source`, the default model's flow is simulated (the paper's Fig. 4
//! comes from a simulation), every other model's is static.

use super::{find_gear, to_json};
use crate::cli::CliError;
use crate::cli::args::{FlowSource, PowerflowArgs};
use crate::cli::diagram::{FlowDiagram, dot, svg};
use crate::cli::model::{self, Model, WithModel};
use crate::cli::output;
use orrery::compiler::analysis::{PowerFlow, power_flow, static_port_powers, statics};
use orrery::compiler::topology::{GearData, Topology};
use orrery::report::element_names;
use orrery::sim::{SimError, steady_state_power_flow};
use serde::Serialize;

/// A power flow and where it came from.
struct Flow {
    /// `statics` or `steady-state`.
    source: &'static str,
    /// What the numbers are.
    basis: &'static str,
    /// Ports at or below this fraction of the input power carry no flow.
    threshold: f64,
    /// The analysis.
    flow: PowerFlow,
}

/// The flow of `gear` from the chosen source.
fn flow_of_gear(
    model: &Model,
    gear: &GearData,
    source: Option<FlowSource>,
    threshold: f64,
) -> Result<Flow, CliError> {
    // The paper's Fig. 4 comes from a simulation: that is the default for
    // the paper's model.
    let source = source.unwrap_or(if model.is_default() {
        FlowSource::SteadyState
    } else {
        FlowSource::Statics
    });
    match source {
        FlowSource::Statics => from_statics(&model.compiled.topology, gear, threshold),
        FlowSource::SteadyState => from_steady_state(model, gear),
    }
}

/// The flow of the gear's static equilibrium (unit input torque and speed).
fn from_statics(topo: &Topology, gear: &GearData, threshold: f64) -> Result<Flow, CliError> {
    let st = statics(topo, &gear.elements).ok_or_else(|| {
        CliError::new(format!(
            "gear `{}` ({}) has no static equilibrium: it does not leave exactly one \
             degree of freedom with the input and output turning",
            gear.name,
            element_names(topo, &gear.elements).join(" ")
        ))
    })?;
    Ok(Flow {
        source: "statics",
        basis: "ideal lossless statics: unit input torque at unit input speed (1 W)",
        threshold,
        flow: power_flow(topo, &static_port_powers(topo, &st), threshold),
    })
}

/// Threshold of [`steady_state_power_flow`]'s flow graph.
const STEADY_STATE_THRESHOLD: f64 = 1e-3;

/// [`steady_state_power_flow`] on whichever model implementation.
struct SteadyFlow<'a>(&'a str);

impl WithModel for SteadyFlow<'_> {
    type Output = Result<PowerFlow, SimError>;

    fn run<M: orrery::runtime::Model + Clone + Send>(self, m: &M) -> Self::Output {
        steady_state_power_flow(m, self.0)
    }
}

/// The flow of a simulated steady state of the model.
fn from_steady_state(model: &Model, gear: &GearData) -> Result<Flow, CliError> {
    let flow = model::with_sim_model(model, SteadyFlow(&gear.name))
        .map_err(|e| CliError::caused("steady-state simulation failed", e))?;
    Ok(Flow {
        source: "steady-state",
        basis: "simulated steady state of the gear at full throttle, powers in W",
        threshold: STEADY_STATE_THRESHOLD,
        flow,
    })
}

#[derive(Serialize)]
struct JsonBranch<'a> {
    element: &'a str,
    port: &'a str,
    member: &'a str,
    fraction: f64,
    power_w: f64,
}

#[derive(Serialize)]
struct JsonFlow<'a> {
    model: &'a str,
    gear: &'a str,
    engaged: Vec<String>,
    source: &'a str,
    basis: &'a str,
    input_power_w: f64,
    threshold: f64,
    branches: Vec<JsonBranch<'a>>,
    splits: &'a [String],
    merges: &'a [String],
    loops: &'a [Vec<String>],
}

fn member_name(topo: &Topology, m: usize) -> &str {
    topo.members.get(m).map_or("?", |m| m.name.as_str())
}

/// Runs the command.
pub fn run(args: &PowerflowArgs) -> Result<(), CliError> {
    let model = model::load(&args.model())?;
    let topo = &model.compiled.topology;
    let gear = find_gear(topo, &args.gear)?;
    let flow = flow_of_gear(&model, gear, args.source, args.threshold)?;
    let threshold = flow.threshold;
    let pf = &flow.flow;
    let title = format!(
        "{}: power flow in gear {} ({}), source: {}",
        topo.name,
        gear.name,
        element_names(topo, &gear.elements).join(" "),
        flow.source
    );

    let mut files = Vec::new();
    if args.svg.is_some() || args.dot.is_some() {
        let diagram = FlowDiagram::new(topo, pf, &gear.elements, threshold, title.clone());
        if let Some(path) = &args.svg {
            files.push((path.clone(), svg::render(&diagram).into_bytes()));
        }
        if let Some(path) = &args.dot {
            files.push((path.clone(), dot::render(&diagram).into_bytes()));
        }
    }
    output::write_all_or_nothing(&files)?;

    if args.json {
        let json = JsonFlow {
            model: &topo.name,
            gear: &gear.name,
            engaged: element_names(topo, &gear.elements),
            source: flow.source,
            basis: flow.basis,
            input_power_w: pf.input_power,
            threshold,
            branches: pf
                .branches
                .iter()
                .map(|b| JsonBranch {
                    element: &b.element,
                    port: &b.port,
                    member: member_name(topo, b.member),
                    fraction: b.fraction,
                    power_w: b.power,
                })
                .collect(),
            splits: &pf.splits,
            merges: &pf.merges,
            loops: &pf.loops,
        };
        return output::stdout(&to_json(&json)?);
    }
    let mut out = format!("{title}\n{}\n\n", flow.basis);
    out.push_str(&format!("input power: {:.4} W\n\n", pf.input_power));
    let rows: Vec<[String; 5]> = pf
        .branches
        .iter()
        .map(|b| {
            let member = member_name(topo, b.member);
            let direction = if !b.fraction.is_finite() || b.fraction.abs() <= threshold {
                "no flow".to_string()
            } else if b.power > 0.0 {
                format!("{member} → {}", b.element)
            } else {
                format!("{} → {member}", b.element)
            };
            [
                b.element.clone(),
                b.port.clone(),
                member.to_string(),
                format!("{:.3}", b.fraction),
                direction,
            ]
        })
        .collect();
    let header = ["element", "port", "member", "fraction", "flow"].map(String::from);
    let widths: Vec<usize> = (0..4)
        .map(|i| {
            rows.iter()
                .chain(std::iter::once(&header))
                .map(|r| r[i].chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    for r in std::iter::once(&header).chain(&rows) {
        let line = format!(
            "{:<w0$}  {:<w1$}  {:<w2$}  {:>w3$}  {}",
            r[0],
            r[1],
            r[2],
            r[3],
            r[4],
            w0 = widths[0],
            w1 = widths[1],
            w2 = widths[2],
            w3 = widths[3]
        );
        out.push_str(line.trim_end());
        out.push('\n');
    }
    let list = |v: &[String]| {
        if v.is_empty() {
            "none".to_string()
        } else {
            v.join(", ")
        }
    };
    out.push_str(&format!("\nsplits: {}\n", list(&pf.splits)));
    out.push_str(&format!("merges: {}\n", list(&pf.merges)));
    out.push_str(&format!("circulation loops: {}\n", pf.loops.len()));
    for (i, l) in pf.loops.iter().enumerate() {
        let mut cycle = l.clone();
        if let Some(first) = l.first() {
            cycle.push(first.clone());
        }
        out.push_str(&format!("  {}. {}\n", i + 1, cycle.join(" → ")));
    }
    for (path, _) in &files {
        out.push_str(&format!("wrote {}\n", path.display()));
    }
    output::stdout(&out)
}
