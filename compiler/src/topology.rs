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
use petgraph::graph::{NodeIndex, UnGraph};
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

/// A node of the member/element graph.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Node {
    /// The housing (ground), ω = 0.
    Housing,
    /// A member.
    Member(MemberId),
    /// A gear set.
    GearSet(usize),
    /// A clutch or brake.
    Shift(usize),
}

/// An edge: which port of an element touches which member.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Edge {
    /// Gear-set port 0 = sun, 1 = carrier, 2 = ring.
    Port(usize),
    /// Shift element's `from` side.
    From,
    /// Shift element's `to` side.
    To,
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
    /// Members, gear sets and shift elements as nodes; ports as edges.
    pub graph: UnGraph<Node, Edge>,
    /// The graph node of each member.
    pub member_nodes: Vec<NodeIndex>,
}

impl Topology {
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
