//! Power flows: which way power goes through every port, where it splits and
//! merges, and the loops it circulates in (the paper's Fig. 4).
//!
//! The flow graph has a node per member, gear set and shift element, plus the
//! engine (source) and the load (sink). Each port whose power exceeds a
//! threshold (as a fraction of the input power) becomes a directed edge in
//! the direction the power flows: member → element when it flows from the
//! member into the element, element → member otherwise. Circulation loops are
//! the elementary directed cycles of this graph.
//!
//! [`power_flow`] takes any set of port powers — from [`static_port_powers`]
//! now, from a simulated steady state later.

use super::statics::Statics;
use crate::topology::Topology;
use petgraph::Direction;
use petgraph::graph::{DiGraph, NodeIndex};
use std::collections::HashMap;

/// Port names of a gear set, by port index.
const GEARSET_PORTS: [&str; 3] = ["sun", "carrier", "ring"];

/// Element and port name of the engine's port.
pub const ENGINE: &str = "engine";

/// Element and port name of the static load's port.
pub const LOAD: &str = "load";

/// Largest number of loops [`power_flow`] enumerates.
pub const MAX_LOOPS: usize = 10_000;

/// The power through one port of one element.
#[derive(Clone, Debug, PartialEq)]
pub struct PortPower {
    /// The element: a gear set (`EG2`), a shift element (`FC3`), `engine`, or
    /// the load (`load`, or a shaft's name).
    pub element: String,
    /// The port: `sun`, `carrier`, `ring` for a gear set, `from`, `to` for a
    /// shift element, `engine`, `load`.
    pub port: String,
    /// The member the port sits on.
    pub member: usize,
    /// Power in W (per unit input power for statics), positive when it flows
    /// from the member into the element.
    pub power: f64,
    /// `power` divided by the input power.
    pub fraction: f64,
}

/// A power-flow analysis.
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
/// port and engaged shift-element port (brakes have no port on the housing),
/// the engine driving the input (P = −T_in·ω_in = −1) and the output driving
/// the load (P = T_load·ω_out). With unit input torque and speed the input
/// power is 1, so `fraction` = `power`.
pub fn static_port_powers(topo: &Topology, st: &Statics) -> Vec<PortPower> {
    let speed = |m: usize| st.speeds.get(m).copied().unwrap_or(0.0);
    let input_power = speed(topo.input);
    let port = |element: &str, port: &str, member: usize, power: f64| PortPower {
        element: element.to_string(),
        port: port.to_string(),
        member,
        power,
        fraction: if input_power.abs() > 0.0 {
            power / input_power
        } else {
            0.0
        },
    };
    let mut out = vec![port(ENGINE, ENGINE, topo.input, -speed(topo.input))];
    for (set, torques) in topo.gearsets.iter().zip(&st.gearset_torques) {
        for p in 0..3 {
            let member = set.ports[p];
            out.push(port(
                &set.name,
                GEARSET_PORTS[p],
                member,
                -torques[p] * speed(member),
            ));
        }
    }
    for &(e, t) in &st.shift_torques {
        let Some(element) = topo.shift_elements.get(e) else {
            continue;
        };
        if let Some(from) = element.from {
            out.push(port(&element.name, "from", from, t * speed(from)));
        }
        out.push(port(
            &element.name,
            "to",
            element.to,
            -t * speed(element.to),
        ));
    }
    if let Some(&output) = topo.outputs.first() {
        out.push(port(LOAD, LOAD, output, st.output_torque * speed(output)));
    }
    out
}

/// What a flow-graph node stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum NodeKind {
    Member,
    GearSet,
    Other,
}

/// A flow-graph node.
#[derive(Clone, Debug)]
struct FlowNode {
    name: String,
    kind: NodeKind,
}

/// The flow graph: nodes for every member, gear set and shift element (in
/// that order), then the other elements named by the ports; edges carry the
/// port name.
fn flow_graph(topo: &Topology, ports: &[PortPower], threshold: f64) -> DiGraph<FlowNode, String> {
    let mut graph = DiGraph::new();
    let mut by_name: HashMap<String, NodeIndex> = HashMap::new();
    let members: Vec<NodeIndex> = topo
        .members
        .iter()
        .map(|m| {
            graph.add_node(FlowNode {
                name: m.name.clone(),
                kind: NodeKind::Member,
            })
        })
        .collect();
    let elements = topo
        .gearsets
        .iter()
        .map(|g| (g.name.clone(), NodeKind::GearSet))
        .chain(
            topo.shift_elements
                .iter()
                .map(|s| (s.name.clone(), NodeKind::Other)),
        );
    for (name, kind) in elements {
        let node = graph.add_node(FlowNode {
            name: name.clone(),
            kind,
        });
        by_name.entry(name).or_insert(node);
    }
    for p in ports {
        let Some(&member) = members.get(p.member) else {
            continue;
        };
        if p.fraction.abs() <= threshold || !p.fraction.is_finite() {
            continue;
        }
        let element = *by_name.entry(p.element.clone()).or_insert_with(|| {
            graph.add_node(FlowNode {
                name: p.element.clone(),
                kind: NodeKind::Other,
            })
        });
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
            match (node.kind, other.next(), other.next()) {
                (NodeKind::GearSet, Some(edge), None) => {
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
/// The input power is minus the sum of the powers of the ports named
/// [`ENGINE`]; without one, every fraction is 0 and the graph has no edges.
/// Ports on unknown members are listed in `branches` but left out of the
/// graph.
pub fn power_flow(topo: &Topology, ports: &[PortPower], threshold: f64) -> PowerFlow {
    let input_power: f64 = -ports
        .iter()
        .filter(|p| p.port == ENGINE)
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
