//! The resolved model: names replaced by indices, defaults filled in, and the
//! member/element graph on `petgraph`.
//!
//! This is what every later stage reads — kinematics and statics
//! ([`crate::analysis`]), equation assembly ([`crate::equations`]) and code
//! generation. It is built by [`crate::check`] from a parsed [`crate::ast::Model`]
//! only when the declaration has no errors, so every index in here is valid.

pub use crate::elements::clutch::{DEFAULT_OIL_TEMPERATURE, Hydraulic, OpenDrag, Thermal};
pub use crate::elements::converter::{Converter, DEFAULT_CONVERTER_SPEED_BAND};
pub use crate::elements::engine::EngineData;
pub use crate::elements::freewheel::{
    DEFAULT_FREEWHEEL_DRAG, DEFAULT_FREEWHEEL_STIFFNESS_PER_CAPACITY, Freewheel,
};
pub use crate::elements::friction::FrictionData;
pub use crate::elements::gear_set::{DEFAULT_LOSS_BAND, GearSetData, MeshLosses};
pub use crate::elements::load::LoadData;
pub use crate::elements::member::MemberData;
pub use crate::elements::shaft::ShaftData;
pub use crate::elements::shift::{Actuation, ShiftData};
pub use crate::elements::vehicle::VehicleData;
pub use crate::elements::wheel::WheelData;
use crate::elements::{ALL, Kind};
use petgraph::graph::{EdgeIndex, NodeIndex, UnGraph};
use petgraph::visit::EdgeRef;
use proc_macro2::Span;

/// Index into [`Topology::members`].
pub type MemberId = usize;

/// A gear of the shift matrix.
#[derive(Clone, Debug)]
pub struct GearData {
    /// Gear name (`R`, `1`, …).
    pub name: String,
    /// Indices into [`Topology::shift_elements`].
    pub elements: Vec<usize>,
    /// Where it was declared.
    pub span: Span,
}

/// An element of the model: its kind and its index among that kind's items
/// of the [`Topology`] — into [`Topology::shift_elements`] for clutches,
/// brakes, freewheels and converters, the member's own index for a member
/// element (a fixed member's hold, a bearing's drag), 0 for the engine and
/// the vehicle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Element {
    /// Its kind.
    pub kind: Kind,
    /// Its index among the kind's items.
    pub index: usize,
}

/// A node of the topology graph: the housing, a body (member or wheel), or
/// an element.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Node {
    /// The housing (ground), ω = 0.
    Housing,
    /// A member.
    Member(MemberId),
    /// A wheel (index into [`Topology::wheels`]): the far end of a shaft.
    Wheel(usize),
    /// An element, joined to what it touches by one edge per port.
    Element(Element),
}

/// What an element touches at one of its ports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum End {
    /// The housing.
    Housing,
    /// A member.
    Member(MemberId),
    /// A wheel.
    Wheel(usize),
}

/// An edge of the topology graph: the element's port at that edge.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Port {
    /// A gear set's sun (eq. (1)'s a).
    Sun,
    /// A gear set's carrier (b).
    Carrier,
    /// A gear set's ring (c).
    Ring,
    /// A clutch's, freewheel's or shaft's first side (a brake's is the
    /// housing).
    From,
    /// The second side.
    To,
    /// A torque converter's pump.
    Pump,
    /// A torque converter's turbine.
    Turbine,
    /// A torque converter's stator, on the housing.
    Stator,
    /// The engine's crankshaft, on the input member.
    Drive,
    /// A load's or bearing's side on the member it drags, or a fixed
    /// member's hold.
    Member,
    /// Where an element reacts on the housing (engine mounts, a load's or
    /// bearing's drag, a fixed member's bolts).
    Housing,
    /// The vehicle's front wheel.
    Front,
    /// The vehicle's rear wheel.
    Rear,
}

impl Port {
    /// The gear-set ports in the order of [`GearSetData::ports`].
    pub const GEAR_SET: [Port; 3] = [Port::Sun, Port::Carrier, Port::Ring];

    /// The port's name as reports print it.
    pub fn name(self) -> &'static str {
        match self {
            Port::Sun => "sun",
            Port::Carrier => "carrier",
            Port::Ring => "ring",
            Port::From => "from",
            Port::To => "to",
            Port::Pump => "pump",
            Port::Turbine => "turbine",
            Port::Stator => "stator",
            Port::Drive => "drive",
            Port::Member => "member",
            Port::Housing => "housing",
            Port::Front => "front",
            Port::Rear => "rear",
        }
    }
}

/// The whole resolved model.
#[derive(Clone, Debug)]
pub struct Topology {
    /// Model name.
    pub name: String,
    /// Doc comments of the model.
    pub docs: Vec<String>,
    /// Members in declaration order.
    pub members: Vec<MemberData>,
    /// The input member.
    pub input: MemberId,
    /// The output members.
    pub outputs: Vec<MemberId>,
    /// Gear sets.
    pub gearsets: Vec<GearSetData>,
    /// Friction materials.
    pub frictions: Vec<FrictionData>,
    /// Clutches and brakes, then freewheels, then torque converters (the
    /// hydraulic elements come first, so their indices are those of the
    /// pressure inputs; converters are in every gear and last, so a gear's
    /// elements index the others).
    pub shift_elements: Vec<ShiftData>,
    /// The engine, if any.
    pub engine: Option<EngineData>,
    /// Viscous loads.
    pub loads: Vec<LoadData>,
    /// Shafts.
    pub shafts: Vec<ShaftData>,
    /// Wheels.
    pub wheels: Vec<WheelData>,
    /// The vehicle, if any.
    pub vehicle: Option<VehicleData>,
    /// The shift matrix (empty if none was declared).
    pub gears: Vec<GearData>,
    /// The topology graph ([`Topology::connect`]): the housing, members and
    /// wheels, and every element, joined by one edge per port.
    pub graph: UnGraph<Node, Port>,
    /// The graph node of each member.
    pub member_nodes: Vec<NodeIndex>,
}

impl Topology {
    /// Builds [`Self::graph`] from every kind's ports
    /// (`Kind::ports`, asked of every kind in [`ALL`] order): node 0 is
    /// the housing, then the members and the wheels, then one node per
    /// element with an edge per port. A port whose end is out of range (a
    /// topology that resolved only in part, after errors) is left out.
    pub fn connect(&mut self) {
        let mut graph = UnGraph::new_undirected();
        let housing = graph.add_node(Node::Housing);
        let members: Vec<NodeIndex> = (0..self.members.len())
            .map(|m| graph.add_node(Node::Member(m)))
            .collect();
        let wheels: Vec<NodeIndex> = (0..self.wheels.len())
            .map(|w| graph.add_node(Node::Wheel(w)))
            .collect();
        for kind in ALL {
            for (index, ports) in kind.ports(self) {
                let node = graph.add_node(Node::Element(Element { kind, index }));
                for (port, end) in ports {
                    let other = match end {
                        End::Housing => Some(housing),
                        End::Member(m) => members.get(m).copied(),
                        End::Wheel(w) => wheels.get(w).copied(),
                    };
                    if let Some(other) = other {
                        graph.add_edge(node, other, port);
                    }
                }
            }
        }
        self.graph = graph;
        self.member_nodes = members;
    }

    /// The name of `element` as the model declares it (`engine` for the
    /// engine, which has none).
    pub fn element_name(&self, element: Element) -> &str {
        let i = element.index;
        let name = match element.kind {
            Kind::Member => self.members.get(i).map(|m| m.name.as_str()),
            Kind::GearSet => self.gearsets.get(i).map(|g| g.name.as_str()),
            Kind::Friction => self.frictions.get(i).map(|f| f.name.as_str()),
            Kind::Clutch | Kind::Freewheel | Kind::Converter => {
                self.shift_elements.get(i).map(|s| s.name.as_str())
            }
            Kind::Engine => Some("engine"),
            Kind::Load => self.loads.get(i).map(|l| l.name.as_str()),
            Kind::Shaft => self.shafts.get(i).map(|s| s.name.as_str()),
            Kind::Wheel => self.wheels.get(i).map(|w| w.name.as_str()),
            Kind::Vehicle => self.vehicle.as_ref().map(|v| v.name.as_str()),
        };
        name.unwrap_or("?")
    }

    /// The name of a graph node: `housing`, a member's, a wheel's or an
    /// element's.
    pub fn node_name(&self, node: NodeIndex) -> &str {
        match self.graph.node_weight(node) {
            Some(Node::Housing) => "housing",
            Some(Node::Member(m)) => self.members.get(*m).map_or("?", |m| m.name.as_str()),
            Some(Node::Wheel(w)) => self.wheels.get(*w).map_or("?", |w| w.name.as_str()),
            Some(Node::Element(e)) => self.element_name(*e),
            None => "?",
        }
    }

    /// The element a shift element is: a clutch or brake, a freewheel or a
    /// torque converter.
    pub fn shift_element_ref(&self, i: usize) -> Option<Element> {
        let kind = match self.shift_elements.get(i)?.actuation {
            Actuation::Hydraulic(_) => Kind::Clutch,
            Actuation::Freewheel(_) => Kind::Freewheel,
            Actuation::Converter(_) => Kind::Converter,
        };
        Some(Element { kind, index: i })
    }

    /// The graph node of `element`, if it has ports.
    pub fn element_node(&self, element: Element) -> Option<NodeIndex> {
        (self.graph.node_indices()).find(|&n| self.graph[n] == Node::Element(element))
    }

    /// The edge of `element`'s `port`, and the node at its far end.
    pub fn port(&self, element: Element, port: Port) -> Option<(EdgeIndex, NodeIndex)> {
        let node = self.element_node(element)?;
        (self.graph.edges(node))
            .find(|e| *e.weight() == port)
            .map(|e| {
                (
                    e.id(),
                    if e.source() == node {
                        e.target()
                    } else {
                        e.source()
                    },
                )
            })
    }

    /// Index of the member called `name`.
    pub fn member(&self, name: &str) -> Option<MemberId> {
        self.members.iter().position(|m| m.name == name)
    }

    /// The torque converters (indices into [`Self::shift_elements`]): in the
    /// power path of every gear.
    pub fn converters(&self) -> impl Iterator<Item = usize> + '_ {
        (self.shift_elements.iter().enumerate())
            .filter(|(_, s)| s.converter().is_some())
            .map(|(i, _)| i)
    }

    /// Index of the shift element called `name`.
    pub fn shift_element(&self, name: &str) -> Option<usize> {
        self.shift_elements.iter().position(|s| s.name == name)
    }
}
