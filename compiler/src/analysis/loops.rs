//! The mechanism of a gear on the topology graph ([`Topology::graph`]): the
//! subgraph of what is rigid in that gear — the housing, the members, every
//! gear set, fixed member and torque converter, and the gear's engaged shift
//! elements. Power can circulate only around a loop of it (the circulation
//! loops of [`super::power_flow`] are directed cycles of the same graph).
//!
//! The loop count is the cyclomatic number E − V + C. Each element with p
//! ports adds p − 1 to E − V, and its kind says how many rigid rows it has
//! (`Kind::rows`): a gear set three ports and one row, a converter three
//! (pump, turbine, stator) and one, every other element two and one. So
//! E − V = R + G + N_conv − M − 1 for R rows, G gear sets, N_conv converters
//! and M members — the test holds the kinds' two answers, ports and rows,
//! together this way.

use crate::elements::Kind;
use crate::topology::{Element, Node, Topology};
use petgraph::unionfind::UnionFind;
use petgraph::visit::EdgeRef;

/// Whether `element` is part of the rigid mechanism of a gear engaging
/// `engaged`: a gear set, a fixed member's hold, a converter, an engaged
/// clutch, brake or freewheel. Bearings, loads, the engine and the load side
/// are not.
fn in_mechanism(topo: &Topology, element: Element, engaged: &[usize]) -> bool {
    match element.kind {
        Kind::GearSet | Kind::Converter => true,
        Kind::Member => (topo.members.get(element.index))
            .is_some_and(|m| m.role == crate::ast::MemberRole::Fixed),
        Kind::Clutch | Kind::Freewheel => engaged.contains(&element.index),
        Kind::Friction | Kind::Engine | Kind::Load | Kind::Shaft | Kind::Wheel | Kind::Vehicle => {
            false
        }
    }
}

/// The number of independent loops of the mechanism of a gear engaging
/// `engaged` (indices into [`Topology::shift_elements`]).
pub fn mechanism_loops(topo: &Topology, engaged: &[usize]) -> usize {
    mechanism(topo, engaged).loops
}

/// The size of a gear's mechanism graph.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Mechanism {
    /// Nodes: the housing, the members, the mechanism's elements.
    pub nodes: usize,
    /// Edges: their ports.
    pub edges: usize,
    /// Connected components.
    pub components: usize,
    /// Independent loops, E − V + C.
    pub loops: usize,
}

/// The mechanism graph of a gear engaging `engaged`, counted.
pub fn mechanism(topo: &Topology, engaged: &[usize]) -> Mechanism {
    let g = &topo.graph;
    let keep = |n: petgraph::graph::NodeIndex| match g[n] {
        Node::Housing | Node::Member(_) => true,
        Node::Wheel(_) => false,
        Node::Element(e) => in_mechanism(topo, e, engaged),
    };
    let nodes: Vec<_> = g.node_indices().filter(|&n| keep(n)).collect();
    let mut components = UnionFind::new(g.node_count());
    let mut edges = 0usize;
    for e in g.edge_references() {
        if keep(e.source()) && keep(e.target()) {
            edges += 1;
            components.union(e.source().index(), e.target().index());
        }
    }
    let mut roots: Vec<usize> = nodes.iter().map(|n| components.find(n.index())).collect();
    roots.sort_unstable();
    roots.dedup();
    Mechanism {
        nodes: nodes.len(),
        edges,
        components: roots.len(),
        loops: (edges + roots.len()).saturating_sub(nodes.len()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::constraint_rows;

    /// For every gear of every shipped model and fixture and the rig, and with nothing
    /// engaged: the graph's E − V against the kinds' rows.
    #[test]
    fn the_mechanism_agrees_with_the_constraint_rows() {
        for (name, src) in crate::test_models::ALL {
            let (_, topo) = crate::test_models::resolve(name, src);
            let gears = (topo.gears.iter())
                .map(|gear| (gear.name.clone(), gear.elements.clone()))
                .chain([("none".to_string(), Vec::new())]);
            for (gear, engaged) in gears {
                let rows = constraint_rows(&topo, &engaged).len();
                let sets = topo.gearsets.len();
                let converters = topo.converters().count();
                let m = mechanism(&topo, &engaged);
                assert_eq!(
                    m.edges + topo.members.len() + 1,
                    m.nodes + rows + sets + converters,
                    "{name} gear {gear}: {m:?}, {rows} rows"
                );
                assert_eq!(m.loops + m.nodes, m.edges + m.components);
            }
        }
    }

    /// Gears of the nine-speed model counted by hand from
    /// models/nine_speed.gear (FC1, FC2, FC4 are brakes): 5th (FC2 FC3 FC6)
    /// has the housing, 8 members, 4 gear sets and 3 engaged elements, 12
    /// gear-set ports and 6 element ports, one piece: 18 − 16 + 1 = 3 loops.
    /// 6th (FC3 FC5 FC6) engages no brake, so the housing is a piece of its
    /// own: 18 − 16 + 2 = 4 loops. With nothing engaged: 12 − 13 + 2 = 1,
    /// the loop EG3 and EG4 close through the two members they share
    /// (b3c4 and c3b4).
    #[test]
    fn nine_speed_gears_by_hand() {
        let (_, topo) = crate::test_models::resolve("nine_speed", crate::test_models::ALL[0].1);
        let gear = |name: &str| {
            let gear = topo.gears.iter().find(|g| g.name == name).expect("gear");
            let m = mechanism(&topo, &gear.elements);
            (m.nodes, m.edges, m.components, m.loops)
        };
        assert_eq!(gear("5"), (16, 18, 1, 3));
        assert_eq!(gear("6"), (16, 18, 2, 4));
        let m = mechanism(&topo, &[]);
        assert_eq!((m.nodes, m.edges, m.components, m.loops), (13, 12, 2, 1));
    }
}
