//! Power flows: which way power goes through every port, where it splits and
//! merges, and the loops it circulates in (the paper's Fig. 4).
//!
//! The flow graph is the topology graph ([`Topology::graph`]) oriented by
//! power: its nodes are the topology graph's (housing, members, wheels,
//! elements, same indices) plus the two ends of the gearbox — the source
//! driving the input member (the engine's node when the model has one) and
//! the sink the first output drives. Each port whose power exceeds a
//! threshold (as a fraction of the input power) becomes a directed edge in
//! the direction the power flows: member → element when it flows from the
//! member into the element, element → member otherwise. Circulation loops are
//! the elementary directed cycles of this graph.
//!
//! [`power_flow`] takes any set of port powers — from [`static_port_powers`],
//! or from a simulated state (`orrery::sim::powerflow`). A port is found by
//! its edge ([`PortId`]), never by its name; the names in [`PortPower`] are
//! for reports.

use super::statics::Statics;
use crate::elements::Kind;
use crate::topology::{Element, Node, Port, Topology};
use petgraph::Direction;
use petgraph::graph::{DiGraph, EdgeIndex, NodeIndex};

/// Element and port name of the source's port (the power entering at the
/// input member).
pub const ENGINE: &str = "engine";

/// Element and port name of the sink's port (the power leaving at the first
/// output member).
pub const LOAD: &str = "load";

/// Largest number of loops [`power_flow`] enumerates.
pub const MAX_LOOPS: usize = 10_000;

/// Which port a power goes through.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PortId {
    /// An edge of [`Topology::graph`]: one port of one element.
    Edge(EdgeIndex),
    /// The source: the power entering at the input member.
    Source,
    /// The sink: the power leaving at the first output member.
    Sink,
}

/// The power through one port of one element.
#[derive(Clone, Debug, PartialEq)]
pub struct PortPower {
    /// The port.
    pub id: PortId,
    /// The element's name, for reports: a gear set (`EG2`), a shift element
    /// (`FC3`), [`ENGINE`] or [`LOAD`].
    pub element: String,
    /// The port's name, for reports ([`Port::name`], [`ENGINE`], [`LOAD`]).
    pub port: String,
    /// The member the port sits on.
    pub member: usize,
    /// Power in W (per unit input power for statics), positive when it flows
    /// from the member into the element.
    pub power: f64,
    /// `power` divided by the input power.
    pub fraction: f64,
}

impl PortPower {
    /// The power `power` through `element`'s `port`; `None` if the element
    /// has no such port on a member.
    pub fn at(topo: &Topology, element: Element, port: Port, power: f64) -> Option<PortPower> {
        let (edge, far) = topo.port(element, port)?;
        let Node::Member(member) = topo.graph[far] else {
            return None;
        };
        Some(PortPower {
            id: PortId::Edge(edge),
            element: topo.element_name(element).to_string(),
            port: port.name().to_string(),
            member,
            power,
            fraction: 0.0,
        })
    }

    /// The power through the source (`id` = [`PortId::Source`], on the input
    /// member) or the sink ([`PortId::Sink`], on `member`).
    pub fn boundary(id: PortId, member: usize, power: f64) -> PortPower {
        let name = if id == PortId::Source { ENGINE } else { LOAD };
        PortPower {
            id,
            element: name.to_string(),
            port: name.to_string(),
            member,
            power,
            fraction: 0.0,
        }
    }
}

/// A power flow.
#[derive(Clone, Debug, PartialEq)]
pub struct PowerFlow {
    /// Power the engine delivers (minus the sum of its port powers).
    pub input_power: f64,
    /// Every port given, with `fraction` = power / input power.
    pub branches: Vec<PortPower>,
    /// Nodes with two or more outgoing flows: member names, or for a gear set
    /// its name and the port the power enters at (`EG1 ring`).
    pub splits: Vec<String>,
    /// Nodes with two or more incoming flows: member names, or for a gear set
    /// its name and the port the merged power leaves at (`EG2 carrier`).
    pub merges: Vec<String>,
    /// Circulation loops: the elementary directed cycles, each as its node
    /// names in flow order starting at the lexicographically smallest name.
    pub loops: Vec<Vec<String>>,
}

/// Port powers of a static equilibrium: P = −T_port·ω_member for every gear-set
/// port and engaged shift-element port (a brake's port on the housing does no
/// work), the source driving the input (P = −T_in·ω_in = −1) and the output
/// driving the sink (P = T_load·ω_out). With unit input torque and speed the
/// input power is 1, so `fraction` = `power`.
pub fn static_port_powers(topo: &Topology, st: &Statics) -> Vec<PortPower> {
    let speed = |m: usize| st.speeds.get(m).copied().unwrap_or(0.0);
    let input_power = speed(topo.input);
    let mut out = vec![PortPower::boundary(
        PortId::Source,
        topo.input,
        -speed(topo.input),
    )];
    for (g, (set, torques)) in topo.gearsets.iter().zip(&st.gearset_torques).enumerate() {
        let element = Element {
            kind: Kind::GearSet,
            index: g,
        };
        for (p, port) in Port::GEAR_SET.into_iter().enumerate() {
            let power = -torques[p] * speed(set.ports[p]);
            out.extend(PortPower::at(topo, element, port, power));
        }
    }
    for &(e, t) in &st.shift_torques {
        let (Some(element), Some(shift)) = (topo.shift_element_ref(e), topo.shift_elements.get(e))
        else {
            continue;
        };
        let (from, to) = match element.kind {
            Kind::Converter => (Port::Pump, Port::Turbine),
            _ => (Port::From, Port::To),
        };
        if let Some(m) = shift.from {
            out.extend(PortPower::at(topo, element, from, t * speed(m)));
        }
        out.extend(PortPower::at(topo, element, to, -t * speed(shift.to)));
    }
    if let Some(&output) = topo.outputs.first() {
        out.push(PortPower::boundary(
            PortId::Sink,
            output,
            st.output_torque * speed(output),
        ));
    }
    for p in &mut out {
        p.fraction = if input_power.abs() > 0.0 {
            p.power / input_power
        } else {
            0.0
        };
    }
    out
}

/// A flow-graph node: the topology graph's node, or an end of the gearbox.
#[derive(Clone, Debug)]
struct FlowNode {
    name: String,
    /// A gear set: its junctions are qualified by a port.
    gear_set: bool,
}

/// The flow graph: the topology graph's nodes (same indices), then the
/// source (unless the engine's node stands for it) and the sink; one edge
/// per port above the threshold, carrying the port's name.
fn flow_graph(topo: &Topology, ports: &[PortPower], threshold: f64) -> DiGraph<FlowNode, String> {
    let mut graph = DiGraph::new();
    for n in topo.graph.node_indices() {
        graph.add_node(FlowNode {
            name: topo.node_name(n).to_string(),
            gear_set: matches!(
                topo.graph[n],
                Node::Element(Element {
                    kind: Kind::GearSet,
                    ..
                })
            ),
        });
    }
    let mut end = |name: &str| {
        graph.add_node(FlowNode {
            name: name.to_string(),
            gear_set: false,
        })
    };
    let engine = topo.element_node(Element {
        kind: Kind::Engine,
        index: 0,
    });
    let source = engine.unwrap_or_else(|| end(ENGINE));
    let sink = end(LOAD);
    for p in ports {
        let Some(&member) = topo.member_nodes.get(p.member) else {
            continue;
        };
        if p.fraction.abs() <= threshold || !p.fraction.is_finite() {
            continue;
        }
        let element = match p.id {
            PortId::Edge(e) => match topo.graph.edge_endpoints(e) {
                Some((a, b)) if a == member => b,
                Some((a, _)) => a,
                None => continue,
            },
            PortId::Source => source,
            PortId::Sink => sink,
        };
        if p.power > 0.0 {
            graph.add_edge(member, element, p.port.clone());
        } else {
            graph.add_edge(element, member, p.port.clone());
        }
    }
    graph
}

/// Splits or merges: nodes with at least two edges in direction `many`; a gear
/// set is qualified by the port of its single edge in the other direction.
fn junctions(graph: &DiGraph<FlowNode, String>, many: Direction) -> Vec<String> {
    let one = many.opposite();
    graph
        .node_indices()
        .filter(|&v| graph.edges_directed(v, many).count() >= 2)
        .map(|v| {
            let node = &graph[v];
            let mut other = graph.edges_directed(v, one);
            match (node.gear_set, other.next(), other.next()) {
                (true, Some(edge), None) => {
                    format!("{} {}", node.name, edge.weight())
                }
                _ => node.name.clone(),
            }
        })
        .collect()
}

/// Elementary directed cycles by depth-first search: each cycle is found once,
/// from its lowest-index node, extending paths only through higher-index nodes
/// not yet on the path. At most `limit` cycles are returned.
fn elementary_cycles(graph: &DiGraph<FlowNode, String>, limit: usize) -> Vec<Vec<usize>> {
    let n = graph.node_count();
    let successors: Vec<Vec<usize>> = (0..n)
        .map(|v| {
            let mut s: Vec<usize> = graph
                .neighbors_directed(NodeIndex::new(v), Direction::Outgoing)
                .map(|w| w.index())
                .collect();
            s.sort_unstable();
            s.dedup();
            s
        })
        .collect();
    struct Search<'a> {
        successors: &'a [Vec<usize>],
        start: usize,
        path: Vec<usize>,
        on_path: Vec<bool>,
        cycles: Vec<Vec<usize>>,
        limit: usize,
    }
    fn visit(s: &mut Search<'_>, v: usize) {
        for i in 0..s.successors[v].len() {
            if s.cycles.len() >= s.limit {
                return;
            }
            let w = s.successors[v][i];
            if w == s.start {
                s.cycles.push(s.path.clone());
            } else if w > s.start && !s.on_path[w] {
                s.on_path[w] = true;
                s.path.push(w);
                visit(s, w);
                s.path.pop();
                s.on_path[w] = false;
            }
        }
    }
    let mut search = Search {
        successors: &successors,
        start: 0,
        path: Vec::new(),
        on_path: vec![false; n],
        cycles: Vec::new(),
        limit,
    };
    for start in 0..n {
        search.start = start;
        search.path = vec![start];
        search.on_path[start] = true;
        visit(&mut search, start);
        search.on_path[start] = false;
    }
    search.cycles
}

/// A cycle's names rotated to start at the lexicographically smallest.
fn canonical(names: Vec<String>) -> Vec<String> {
    let Some(first) = names
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.cmp(b.1))
        .map(|(i, _)| i)
    else {
        return names;
    };
    let mut names = names;
    names.rotate_left(first);
    names
}

/// Power-flow analysis of a set of port powers: fractions of the input power,
/// the flow graph (ports with |fraction| > `threshold`), its splits, merges
/// and circulation loops (deduplicated, sorted).
///
/// The input power is minus the sum of the powers through the source
/// ([`PortId::Source`]); without one, every fraction is 0 and the graph has
/// no edges.
/// Ports on unknown members are listed in `branches` but left out of the
/// graph.
pub fn power_flow(topo: &Topology, ports: &[PortPower], threshold: f64) -> PowerFlow {
    let input_power: f64 = -ports
        .iter()
        .filter(|p| p.id == PortId::Source)
        .map(|p| p.power)
        .sum::<f64>();
    let branches: Vec<PortPower> = ports
        .iter()
        .map(|p| PortPower {
            fraction: if input_power.abs() > f64::MIN_POSITIVE {
                p.power / input_power
            } else {
                0.0
            },
            ..p.clone()
        })
        .collect();
    let graph = flow_graph(topo, &branches, threshold);
    let mut loops: Vec<Vec<String>> = elementary_cycles(&graph, MAX_LOOPS)
        .into_iter()
        .map(|cycle| {
            canonical(
                cycle
                    .into_iter()
                    .map(|v| graph[NodeIndex::new(v)].name.clone())
                    .collect(),
            )
        })
        .collect();
    loops.sort();
    loops.dedup();
    PowerFlow {
        input_power,
        splits: junctions(&graph, Direction::Outgoing),
        merges: junctions(&graph, Direction::Incoming),
        branches,
        loops,
    }
}
