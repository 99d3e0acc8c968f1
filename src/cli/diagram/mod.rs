//! Pictures of a power flow: the flow graph laid out for people, as
//! Graphviz DOT ([`dot`]) and as a hand-laid SVG in the spirit of the paper's
//! Fig. 4 ([`svg`]).
//!
//! [`FlowDiagram`] lays out the flow graph of
//! [`power_flow`](orrery::compiler::analysis::power_flow) from its branches,
//! each found through its port's edge in the topology graph:
//! one node per member, gear set and shift element, plus the engine and the
//! load; one edge per port whose |fraction| exceeds the threshold, in the
//! direction the power flows (member → element when the port power is
//! positive); an edge is a loop edge when it joins two consecutive nodes of a
//! circulation loop.

pub mod dot;
pub mod svg;

use orrery::compiler::analysis::PowerFlow;
use orrery::compiler::analysis::powerflow::PortId;
use orrery::compiler::elements::Kind as ElementKind;
use orrery::compiler::topology::{Element, Node as TopologyNode, Topology};
use std::collections::HashSet;

/// What a node stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A member (a rotating body of system (2)).
    Member,
    /// A planetary gear set.
    GearSet,
    /// A clutch or brake.
    Shift,
    /// The engine (power source).
    Engine,
    /// The load (power sink), or any other element.
    Load,
}

/// A node of the diagram.
#[derive(Clone, Debug)]
pub struct Node {
    /// Name as in the model (`in`, `EG2`, `FC3`, `engine`, `load`).
    pub name: String,
    /// What it is.
    pub kind: Kind,
    /// `Some(port)` if power splits here (`""` for a member, the entry port
    /// of a gear set).
    pub split: Option<String>,
    /// `Some(port)` if power merges here.
    pub merge: Option<String>,
}

/// A directed edge in the direction of the power flow.
#[derive(Clone, Debug)]
pub struct Edge {
    /// Node index the power comes from.
    pub from: usize,
    /// Node index it goes to.
    pub to: usize,
    /// The port (`sun`, `to`, `engine`, …).
    pub port: String,
    /// Port power / input power (signed, as in the analysis).
    pub fraction: f64,
    /// Whether the edge belongs to a circulation loop.
    pub in_loop: bool,
    /// A port that carries no power (|fraction| ≤ threshold), e.g. a brake
    /// holding a member at rest: drawn without direction, from the member.
    pub idle: bool,
}

/// The flow graph, ready to draw.
#[derive(Clone, Debug)]
pub struct FlowDiagram {
    /// Title (model, gear, source).
    pub title: String,
    /// Members first (declaration order), then gear sets, shift elements and
    /// the others.
    pub nodes: Vec<Node>,
    /// Edges carrying power.
    pub edges: Vec<Edge>,
    /// Number of circulation loops.
    pub loops: usize,
}

impl FlowDiagram {
    /// The diagram of `flow` on `topo`: ports with |fraction| ≤ `threshold`
    /// (or not finite) carry no edge.
    /// Idle edges are drawn for gear-set ports and for the `engaged` shift
    /// elements (indices into `topo.shift_elements`) only: a released
    /// clutch carries nothing and is left out. Each branch finds its
    /// element through its port's edge in the topology graph, never by name.
    pub fn new(
        topo: &Topology,
        flow: &PowerFlow,
        engaged: &[usize],
        threshold: f64,
        title: String,
    ) -> FlowDiagram {
        let mut nodes: Vec<Node> = Vec::new();
        let node = |name: &str, kind| Node {
            name: name.to_string(),
            kind,
            split: None,
            merge: None,
        };
        nodes.extend(topo.members.iter().map(|m| node(&m.name, Kind::Member)));
        let members = nodes.len();
        // Members first, then gear sets and shift elements (topology
        // order), then the ends of the gearbox as the branches name them.
        let element = |index, kind| Element { kind, index };
        let mut elements: Vec<Option<Element>> = vec![None; members];
        for g in 0..topo.gearsets.len() {
            let e = element(g, ElementKind::GearSet);
            nodes.push(node(topo.element_name(e), Kind::GearSet));
            elements.push(Some(e));
        }
        for s in 0..topo.shift_elements.len() {
            if let Some(e) = topo.shift_element_ref(s) {
                nodes.push(node(topo.element_name(e), Kind::Shift));
                elements.push(Some(e));
            }
        }
        let mut ends: Vec<(PortId, usize)> = Vec::new();
        let mut edges = Vec::new();
        for b in &flow.branches {
            if b.member >= members || !b.fraction.is_finite() {
                continue;
            }
            let at = match b.id {
                PortId::Edge(edge) => {
                    let Some((a, _)) = topo.graph.edge_endpoints(edge) else {
                        continue;
                    };
                    let TopologyNode::Element(e) = topo.graph[a] else {
                        continue;
                    };
                    let Some(i) = elements.iter().position(|x| *x == Some(e)) else {
                        continue;
                    };
                    let released = matches!(
                        e.kind,
                        ElementKind::Clutch | ElementKind::Freewheel | ElementKind::Converter
                    ) && !engaged.contains(&e.index);
                    if b.fraction.abs() <= threshold && released {
                        continue;
                    }
                    i
                }
                end => match ends.iter().find(|(id, _)| *id == end) {
                    Some(&(_, i)) => i,
                    None => {
                        let kind = if end == PortId::Source {
                            Kind::Engine
                        } else {
                            Kind::Load
                        };
                        nodes.push(node(&b.element, kind));
                        ends.push((end, nodes.len() - 1));
                        nodes.len() - 1
                    }
                },
            };
            let idle = b.fraction.abs() <= threshold;
            let (from, to) = if b.power > 0.0 || idle {
                (b.member, at)
            } else {
                (at, b.member)
            };
            edges.push(Edge {
                from,
                to,
                port: b.port.clone(),
                fraction: if idle { 0.0 } else { b.fraction },
                in_loop: false,
                idle,
            });
        }
        // Loops and junctions are reported by node name; names are unique
        // in a model (the checker refuses a duplicate).
        let loop_pairs: HashSet<(&str, &str)> = flow
            .loops
            .iter()
            .flat_map(|cycle| {
                cycle
                    .iter()
                    .zip(cycle.iter().cycle().skip(1))
                    .map(|(a, b)| (a.as_str(), b.as_str()))
            })
            .collect();
        for e in &mut edges {
            e.in_loop = !e.idle
                && loop_pairs.contains(&(nodes[e.from].name.as_str(), nodes[e.to].name.as_str()));
        }
        mark(&mut nodes, &flow.splits, |n, p| n.split = Some(p));
        mark(&mut nodes, &flow.merges, |n, p| n.merge = Some(p));
        FlowDiagram {
            title,
            nodes,
            edges,
            loops: flow.loops.len(),
        }
    }
}

/// Marks the nodes named by junction strings (`in`, `EG1 ring`).
fn mark(nodes: &mut [Node], junctions: &[String], set: impl Fn(&mut Node, String)) {
    for j in junctions {
        let (name, port) = match j.split_once(' ') {
            Some((n, p)) => (n, p.to_string()),
            None => (j.as_str(), String::new()),
        };
        if let Some(n) = nodes.iter_mut().find(|n| n.name == name) {
            set(n, port);
        }
    }
}

/// A fraction as printed on edges: two decimals, `−` for negatives.
pub fn fraction_label(f: f64) -> String {
    let s = format!("{:.2}", f.abs());
    if f < 0.0 && s != "0.00" {
        format!("−{s}")
    } else {
        s
    }
}
