//! The element kinds: one module per kind, and this file, the one list of
//! them.
//!
//! A kind's module owns its whole life through the pipeline: the resolved
//! data it leaves in the [`crate::topology::Topology`], the keys and parser of
//! its declaration, its checks and defaults, its equations (states,
//! parameters, locals and the handles that find them again) and, where it
//! constrains motion, its rigid rows. What the pipeline asks of every kind is
//! asked here, through an exhaustive `match` on [`Kind`], so a kind added to
//! the enum without an answer to one of those questions does not compile:
//!
//! | question | here | used by |
//! |---|---|---|
//! | which keywords declare it | `Kind::keywords`, `Kind::starts` | the parser's dispatch and its "expected one of" list |
//! | how its declaration parses | `Kind::parse` | [`crate::parse`] |
//! | which members it connects | `Kind::connects` | the "not connected to any element" check |
//! | what each element touches, port by port | `Kind::ports` | the topology graph ([`Topology::connect`]) and the power flow walking it |
//! | its rigid constraint rows | `Kind::rows`, [`ROW_ORDER`] | [`crate::analysis::kinematics::constraint_rows`]: the DOF check, ratios, statics, initial speeds |
//! | what it dissipates | `Kind::audit_terms` | [`crate::equations::derive_audited`] |
//! | when its equations are built | [`EQUATION_ORDER`], `Kind::inputs`, `Kind::equations` | [`crate::equations::derive`] |
//!
//! The order of [`EQUATION_ORDER`] is the order of the states, inputs,
//! parameters and locals of every generated model (members' speeds first, as
//! in system (2)); changing it changes every snapshot.

pub mod clutch;
pub mod converter;
pub mod engine;
pub mod freewheel;
pub mod friction;
pub mod gear_set;
pub mod load;
pub mod member;
pub mod shaft;
pub mod shift;
pub mod vehicle;
pub mod wheel;

use crate::ast;
use crate::equations::{AuditChannel, Builder, Equations};
use crate::parse::{ModelParser, kw};
use crate::symbolic::Expr;
use crate::topology::{Actuation, Element, End, Port, Topology};
use proc_macro2::Span;
use syn::Ident;
use syn::parse::ParseStream;

/// Every kind of item a model declares, besides its header, constants and
/// shift matrix.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Kind {
    /// `input`, `output`, `member`, `fixed member`.
    Member,
    /// `gearset`.
    GearSet,
    /// `friction` (a material; no ports).
    Friction,
    /// `clutch` and `brake`: the hydraulic shift elements.
    Clutch,
    /// `freewheel`.
    Freewheel,
    /// `torque_converter`.
    Converter,
    /// `engine`.
    Engine,
    /// `load`.
    Load,
    /// `shaft`.
    Shaft,
    /// `wheel`.
    Wheel,
    /// `vehicle`.
    Vehicle,
}

/// The kinds in declaration-keyword order (the order of the parser's
/// "expected one of" list).
pub const ALL: [Kind; 11] = [
    Kind::Member,
    Kind::GearSet,
    Kind::Friction,
    Kind::Clutch,
    Kind::Freewheel,
    Kind::Converter,
    Kind::Engine,
    Kind::Load,
    Kind::Shaft,
    Kind::Wheel,
    Kind::Vehicle,
];

/// The order the kinds' inputs and equations are built in: the members'
/// speeds first (system (2)), the engine (whose throttle is input 0), the
/// gear sets (eq. (1)), the shift elements (the clutches' pressure commands
/// are the inputs after the throttle), the loads, then the load side —
/// wheels before the shafts that drive them, the vehicle last because its
/// load transfer sets the wheels' tire forces.
pub const EQUATION_ORDER: [Kind; 11] = [
    Kind::Member,
    Kind::Engine,
    Kind::GearSet,
    Kind::Friction,
    Kind::Clutch,
    Kind::Freewheel,
    Kind::Converter,
    Kind::Load,
    Kind::Wheel,
    Kind::Shaft,
    Kind::Vehicle,
];

/// The order the kinds' rigid rows are stacked in
/// ([`crate::analysis::kinematics::constraint_rows`]): the gear sets, the
/// gear's engaged elements, the fixed members, the converters (appended last
/// so the simulator can drop them for a slipping start).
pub const ROW_ORDER: [Kind; 11] = [
    Kind::GearSet,
    Kind::Clutch,
    Kind::Freewheel,
    Kind::Member,
    Kind::Converter,
    Kind::Friction,
    Kind::Engine,
    Kind::Load,
    Kind::Shaft,
    Kind::Wheel,
    Kind::Vehicle,
];

/// What one kind's equations hand to a later kind's while the system is
/// built (indices and expressions, never names).
#[derive(Default)]
pub(crate) struct Links {
    /// Input index of the throttle, if there is an engine.
    pub(crate) throttle: Option<usize>,
    /// Input index of each clutch's or brake's pressure command.
    pub(crate) pressures: Vec<usize>,
    /// Each wheel's speed state (index and expression).
    pub(crate) wheels: Vec<(usize, Expr)>,
    /// Per wheel, the (final-drive ratio, shaft torque) pairs driving it.
    pub(crate) wheel_drive: Vec<Vec<(Expr, Expr)>>,
}

impl Kind {
    /// The keywords that begin a declaration of this kind (`fixed member`
    /// is listed as `member`, the word that follows `fixed`).
    pub fn keywords(self) -> &'static [&'static str] {
        match self {
            Kind::Member => &["input", "output", "member"],
            Kind::GearSet => &["gearset"],
            Kind::Friction => &["friction"],
            Kind::Clutch => &["brake", "clutch"],
            Kind::Freewheel => &["freewheel"],
            Kind::Converter => &["torque_converter"],
            Kind::Engine => &["engine"],
            Kind::Load => &["load"],
            Kind::Shaft => &["shaft"],
            Kind::Wheel => &["wheel"],
            Kind::Vehicle => &["vehicle"],
        }
    }

    /// Whether the next tokens begin a declaration of this kind.
    pub(crate) fn starts(self, input: ParseStream) -> bool {
        match self {
            Kind::Member => {
                input.peek(kw::input)
                    || input.peek(kw::output)
                    || input.peek(kw::member)
                    || (input.peek(kw::fixed) && input.peek2(kw::member))
            }
            Kind::GearSet => input.peek(kw::gearset),
            Kind::Friction => input.peek(kw::friction),
            Kind::Clutch => input.peek(kw::brake) || input.peek(kw::clutch),
            Kind::Freewheel => input.peek(kw::freewheel),
            Kind::Converter => input.peek(kw::torque_converter),
            Kind::Engine => input.peek(kw::engine),
            Kind::Load => input.peek(kw::load),
            Kind::Shaft => input.peek(kw::shaft),
            Kind::Wheel => input.peek(kw::wheel),
            Kind::Vehicle => input.peek(kw::vehicle),
        }
    }

    /// The kind whose declaration the next tokens begin, if any.
    pub(crate) fn peek(input: ParseStream) -> Option<Kind> {
        ALL.into_iter().find(|kind| kind.starts(input))
    }

    /// Parses one declaration of this kind into the parser's lists.
    pub(crate) fn parse(
        self,
        p: &mut ModelParser,
        input: ParseStream,
        docs: Vec<String>,
        start: Span,
    ) -> syn::Result<()> {
        match self {
            Kind::Member => p.member(input, docs, start),
            Kind::GearSet => p.gearset(input, docs, start),
            Kind::Friction => p.friction(input, docs, start),
            Kind::Clutch => p.shift_element(input, docs, start),
            Kind::Freewheel => p.freewheel(input, docs, start),
            Kind::Converter => p.converter(input, docs, start),
            Kind::Engine => p.engine(input, docs, start),
            Kind::Load => p.load(input, docs, start),
            Kind::Shaft => p.shaft(input, docs, start),
            Kind::Wheel => p.wheel(input, docs, start),
            Kind::Vehicle => p.vehicle(input, docs, start),
        }
    }

    /// The member names this kind's declarations connect to an element (a
    /// member named by none of them is an error: a free degree of freedom
    /// in every gear). A member's own keys (its bearing drag) connect
    /// nothing; a shaft's and a vehicle's wheels are not members.
    pub(crate) fn connects(self, model: &ast::Model) -> Vec<&Ident> {
        fn ends(kind: &ast::ShiftKind) -> Vec<&Ident> {
            match kind {
                ast::ShiftKind::Clutch { from, to } => vec![from, to],
                ast::ShiftKind::Brake { on } => vec![on],
            }
        }
        match self {
            Kind::Member | Kind::Friction | Kind::Wheel | Kind::Vehicle => Vec::new(),
            Kind::GearSet => (model.gearsets.iter())
                .flat_map(|g| [&g.sun, &g.carrier, &g.ring])
                .collect(),
            Kind::Clutch => (model.shift_elements.iter())
                .flat_map(|s| ends(&s.kind))
                .collect(),
            Kind::Freewheel => (model.freewheels.iter())
                .flat_map(|w| ends(&w.kind))
                .collect(),
            Kind::Converter => (model.converters.iter())
                .flat_map(|c| [&c.pump, &c.turbine])
                .collect(),
            Kind::Engine => model.engines.iter().map(|e| &e.member).collect(),
            Kind::Load => model.loads.iter().map(|l| &l.member).collect(),
            Kind::Shaft => model.shafts.iter().map(|s| &s.from).collect(),
        }
    }

    /// This kind's elements in `topo` and, per element, its ports and what
    /// each touches: the edges of [`Topology::graph`] ([`Topology::connect`]).
    /// Members and wheels are bodies, the graph's other nodes; a member
    /// element is a fixed member's hold or a bearing's drag, both between
    /// the member and the housing.
    pub(crate) fn ports(self, topo: &Topology) -> Vec<(usize, Vec<(Port, End)>)> {
        let shifts = |of: fn(&Actuation) -> bool| {
            (topo.shift_elements.iter().enumerate())
                .filter(|(_, s)| of(&s.actuation))
                .map(|(i, s)| {
                    let from = s.from.map_or(End::Housing, End::Member);
                    let ends = match s.actuation {
                        Actuation::Converter(_) => vec![
                            (Port::Pump, from),
                            (Port::Turbine, End::Member(s.to)),
                            (Port::Stator, End::Housing),
                        ],
                        Actuation::Hydraulic(_) | Actuation::Freewheel(_) => {
                            vec![(Port::From, from), (Port::To, End::Member(s.to))]
                        }
                    };
                    (i, ends)
                })
                .collect()
        };
        let grounded = |m: usize| {
            vec![
                (Port::Member, End::Member(m)),
                (Port::Housing, End::Housing),
            ]
        };
        match self {
            Kind::Member => (topo.members.iter().enumerate())
                .filter(|(_, m)| m.role == ast::MemberRole::Fixed || m.bearing.is_some())
                .map(|(i, _)| (i, grounded(i)))
                .collect(),
            Kind::GearSet => (topo.gearsets.iter().enumerate())
                .map(|(i, g)| {
                    (
                        i,
                        Port::GEAR_SET
                            .into_iter()
                            .zip(g.ports.map(End::Member))
                            .collect(),
                    )
                })
                .collect(),
            // A material, named by clutches: it touches nothing.
            Kind::Friction => Vec::new(),
            Kind::Clutch => shifts(|a| matches!(a, Actuation::Hydraulic(_))),
            Kind::Freewheel => shifts(|a| matches!(a, Actuation::Freewheel(_))),
            Kind::Converter => shifts(|a| matches!(a, Actuation::Converter(_))),
            Kind::Engine => (topo.engine.iter())
                .map(|e| {
                    (
                        0,
                        vec![
                            (Port::Drive, End::Member(e.member)),
                            (Port::Housing, End::Housing),
                        ],
                    )
                })
                .collect(),
            Kind::Load => (topo.loads.iter().enumerate())
                .map(|(i, l)| (i, grounded(l.member)))
                .collect(),
            Kind::Shaft => (topo.shafts.iter().enumerate())
                .map(|(i, s)| {
                    (
                        i,
                        vec![
                            (Port::From, End::Member(s.from)),
                            (Port::To, End::Wheel(s.to)),
                        ],
                    )
                })
                .collect(),
            // A body, like a member: a node of its own, not an element.
            Kind::Wheel => Vec::new(),
            Kind::Vehicle => (topo.vehicle.iter())
                .map(|v| {
                    (
                        0,
                        vec![
                            (Port::Front, End::Wheel(v.front)),
                            (Port::Rear, End::Wheel(v.rear)),
                        ],
                    )
                })
                .collect(),
        }
    }

    /// This kind's rigid constraint rows over the member speeds (the rigid
    /// form of its equations, for the kinematics and the statics), each
    /// labelled with its element, for a gear that engages the shift elements
    /// `engaged` (indices into [`Topology::shift_elements`]). Asked in
    /// [`ROW_ORDER`]; a row's place is its statics multiplier's column.
    pub(crate) fn rows(self, topo: &Topology, engaged: &[usize]) -> Vec<(Element, Vec<f64>)> {
        let element = |index| Element { kind: self, index };
        match self {
            // Δω = n·ω = 0 (eq. (1) with a rigid carrier), in every gear.
            Kind::GearSet => (0..topo.gearsets.len())
                .map(|g| (element(g), gear_set::gearset_row(topo, g)))
                .collect(),
            // The engaged clutches, brakes and freewheels stick: one list in
            // the gear's order (the order its elements' torques are
            // reported in), answered here for both kinds.
            Kind::Clutch => (engaged.iter())
                .filter_map(|&s| topo.shift_element_ref(s))
                .filter(|e| matches!(e.kind, Kind::Clutch | Kind::Freewheel))
                .map(|e| (e, shift::shift_row(topo, e.index)))
                .collect(),
            Kind::Freewheel => Vec::new(),
            // A fixed member is ground in every gear.
            Kind::Member => (member::fixed_members(topo).into_iter())
                .map(|m| (element(m), member::fixed_row(topo, m)))
                .collect(),
            // A converter couples pump and turbine 1:1 in every gear for the
            // rigid analyses (its steady state as SR → 1, or locked up).
            Kind::Converter => (topo.converters())
                .map(|c| (element(c), shift::shift_row(topo, c)))
                .collect(),
            // Compliant or outside the gearbox: no rigid row.
            Kind::Friction
            | Kind::Engine
            | Kind::Load
            | Kind::Shaft
            | Kind::Wheel
            | Kind::Vehicle => Vec::new(),
        }
    }

    /// This kind's terms of the energy audit
    /// ([`crate::equations::derive_audited`]): per channel, the power its
    /// elements dissipate (the engine's: the power it delivers), found
    /// through the handles. A kind that dissipates and answers nothing here
    /// leaves the audit's balance open, which the energy-balance tests
    /// (`tests/any_model.rs`, `tests/random_gearbox.rs` and each element's
    /// own test file) measure.
    pub(crate) fn audit_terms(self, eq: &mut Equations) -> Vec<(AuditChannel, Expr)> {
        match self {
            Kind::Engine => engine::audit_terms(eq),
            Kind::GearSet => gear_set::audit_terms(eq),
            Kind::Clutch => clutch::audit_terms(eq),
            Kind::Freewheel => freewheel::audit_terms(eq),
            Kind::Converter => converter::audit_terms(eq),
            // With the loads: a bearing is a viscous load the member owns.
            Kind::Load => load::audit_terms(eq),
            Kind::Shaft => shaft::audit_terms(eq),
            // The tires' and rolling losses need the body's speed: with it.
            Kind::Vehicle => vehicle::audit_terms(eq),
            // Bodies and a material: they store energy or dissipate none.
            Kind::Member | Kind::Friction | Kind::Wheel => Vec::new(),
        }
    }

    /// Declares this kind's inputs (called for every kind, in
    /// [`EQUATION_ORDER`], before any equation is built).
    pub(crate) fn inputs(self, b: &mut Builder, topo: &Topology, links: &mut Links) {
        match self {
            Kind::Engine => links.throttle = engine::throttle(b, topo),
            Kind::Clutch => links.pressures = clutch::pressure_commands(b, topo),
            Kind::Member
            | Kind::GearSet
            | Kind::Friction
            | Kind::Freewheel
            | Kind::Converter
            | Kind::Load
            | Kind::Shaft
            | Kind::Wheel
            | Kind::Vehicle => {}
        }
    }

    /// Builds this kind's states, parameters, locals and torque terms
    /// (called for every kind, in [`EQUATION_ORDER`]).
    pub(crate) fn equations(self, b: &mut Builder, topo: &Topology, links: &mut Links) {
        match self {
            Kind::Member => member::equations(b, topo),
            Kind::Engine => engine::equations(b, topo, links.throttle),
            Kind::GearSet => gear_set::equations(b, topo),
            // A material: its curve and σ0 enter the clutches' equations.
            Kind::Friction => {}
            Kind::Clutch => clutch::equations(b, topo, &links.pressures),
            Kind::Freewheel => freewheel::equations(b, topo),
            Kind::Converter => converter::equations(b, topo),
            Kind::Load => {
                load::equations(b, topo);
                // Bearing drag is a viscous load the member owns; it is
                // built with the loads and shares their audit channel.
                member::bearings(b, topo);
            }
            Kind::Wheel => links.wheels = wheel::speeds(b, topo),
            Kind::Shaft => links.wheel_drive = shaft::equations(b, topo, &links.wheels),
            Kind::Vehicle => vehicle::equations(b, topo, &links.wheels, &links.wheel_drive),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::topology::Node;

    #[test]
    fn every_kind_is_listed_once_and_built_once() {
        for order in [ALL, EQUATION_ORDER, ROW_ORDER] {
            let mut sorted: Vec<String> = order.iter().map(|k| format!("{k:?}")).collect();
            sorted.sort();
            sorted.dedup();
            assert_eq!(sorted.len(), ALL.len(), "{order:?}");
        }
        // Every kind answers the questions the pipeline asks (the matches
        // are exhaustive; this checks the answers are not empty).
        for kind in ALL {
            assert!(!kind.keywords().is_empty(), "{kind:?}");
        }
    }

    /// The declaration's connections ([`Kind::connects`], what the
    /// "not connected" check reads before anything resolves) and the
    /// resolved graph's ([`Kind::ports`]) are two answers to one question:
    /// they name the same members.
    #[test]
    fn the_graph_connects_the_members_the_declaration_does() {
        for (name, src) in crate::test_models::ALL {
            let (model, topo) = crate::test_models::resolve(name, src);
            let mut declared: Vec<String> = (ALL.iter())
                .flat_map(|kind| kind.connects(&model))
                .map(ast::ident_name)
                .collect();
            declared.sort();
            declared.dedup();
            let g = &topo.graph;
            let mut connected: Vec<String> = (g.edge_indices())
                .filter_map(|e| match g.edge_endpoints(e).map(|(a, b)| (g[a], g[b])) {
                    Some((Node::Element(el), Node::Member(m))) if el.kind != Kind::Member => {
                        Some(topo.members[m].name.clone())
                    }
                    _ => None,
                })
                .collect();
            connected.sort();
            connected.dedup();
            assert_eq!(declared, connected, "{name}");
            assert_eq!(
                connected.len(),
                topo.members.len(),
                "{name}: every member connected"
            );
        }
    }
}
