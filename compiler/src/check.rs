//! Checker: [`ast::Model`] → [`Topology`].
//!
//! Resolves every name to an index, validates every number, fills in the
//! defaults, builds the member/element graph and finally asks
//! [`crate::analysis::gear_diagnostics`] whether every gear of the shift
//! matrix leaves exactly one degree of freedom. All problems are reported at
//! once, in source order, each at the token that causes it.
//!
//! # Defaults
//!
//! | value | default |
//! |---|---|
//! | gear-set stiffness c | [`DEFAULT_GEARSET_STIFFNESS`] = 5·10⁵ N·m/rad |
//! | gear-set damping d | critical for the set's own mode: d = 2·√(c·J_eff), 1/J_eff = Σᵢ nᵢ²/Jᵢ over its three ports (n = [`GearSetData::discrepancy_coefficients`], Jᵢ the port members' inertias) |
//! | `valve_lag` | [`DEFAULT_VALVE_LAG`] = 0.02 s |
//! | `max_pressure` | [`DEFAULT_MAX_PRESSURE`] = 20·10⁵ Pa |
//! | `sigma1` | critically damped bristle mode: σ1 = 2·√(σ0·J_min/(F_N,max·R_f·n_f)), F_N,max = max_pressure·A_p − F_spr, J_min the smaller inertia of the clutch's two members (the braked member's for a brake) |
//! | shaft `ratio` | [`DEFAULT_SHAFT_RATIO`] = 1 |
//! | freewheel `locks` | `backward`: it blocks backward rotation of `to` relative to `from` (or the housing) |
//! | freewheel `drag` | [`DEFAULT_FREEWHEEL_DRAG`] = 0.5 N·m (at most half the capacity) |
//! | freewheel `stiffness` | [`DEFAULT_FREEWHEEL_STIFFNESS_PER_CAPACITY`] × capacity (the full capacity at 1 mrad of wind-up) |
//! | freewheel `damping` | critical for the sprag mode: d = 2·√(c·J), J the smaller inertia of its members (its member's against the housing) |
//! | freewheel torque band | [`Freewheel::default_band`]: the overrun torque equals the drag to 10⁻⁴ |
//! | converter `speed_band` | [`DEFAULT_CONVERTER_SPEED_BAND`] = 1 rad/s |
//!
//! The engine curve's speeds are converted from rpm to rad/s (× 2π/60) and
//! k = z_ring / z_sun.

use crate::ast::{self, Number, ident_name};
use crate::diagnostic::{Diagnostic, Diagnostics};
use crate::topology::{
    Actuation, Converter, DEFAULT_CONVERTER_SPEED_BAND, DEFAULT_FREEWHEEL_DRAG,
    DEFAULT_FREEWHEEL_STIFFNESS_PER_CAPACITY, Edge, EngineData, Freewheel, FrictionData, GearData,
    GearSetData, Hydraulic, LoadData, MemberData, MemberId, Node, ShaftData, ShiftData, Topology,
    VehicleData, WheelData,
};
use petgraph::graph::UnGraph;
use proc_macro2::Span;
use std::collections::{HashMap, HashSet};
use std::fmt::Display;
use syn::Ident;

/// Default stiffness of a gear set's compliant element, N·m/rad.
pub const DEFAULT_GEARSET_STIFFNESS: f64 = 5e5;
/// Default first-order lag of a shift element's pressure, s.
pub const DEFAULT_VALVE_LAG: f64 = 0.02;
/// Default maximum control pressure of a shift element, Pa (20 bar).
pub const DEFAULT_MAX_PRESSURE: f64 = 20e5;
/// Default final-drive ratio of a shaft.
pub const DEFAULT_SHAFT_RATIO: f64 = 1.0;

/// Checks a parsed model and resolves it into a [`Topology`].
///
/// Reports unknown and duplicate names, members connected to nothing, gear
/// sets using a member twice, clutches with both ends on one member,
/// out-of-range numbers (see the module docs for the defaults filled in),
/// the input/output/engine/vehicle/shift-matrix rules and the driveline
/// wiring (every shaft from a member to a wheel, every wheel driven by one
/// shaft and carried by the vehicle). Errors come back in source order.
///
/// # Follow-on errors
///
/// A mistake in one item does not hide the checks of the others, and does
/// not add errors about what depends on it:
///
/// - The degree-of-freedom errors of [`crate::analysis::gear_diagnostics`]
///   are reported for every gear whose count can still be decided: every
///   gear set resolved (each is a constraint in every gear), no member or
///   gear set name is declared twice (which of the two a name means, and so
///   the member count, would be a guess), every member is connected (an
///   unconnected member is a free degree of freedom in every gear: one error
///   says it better than one per gear), and the gear's own shift elements
///   resolved and have unique names. A gear engaging a clutch with an
///   unknown member is skipped; the other gears are checked.
/// - "Not connected"/"not driven"/"not an axle" errors are left out for an
///   item that an unknown name's "did you mean" suggests: the misspelt
///   reference was meant for it, and its error already names it.
pub fn check(model: &ast::Model) -> Result<Topology, Diagnostics> {
    let mut cx = Checker::new(model);
    cx.namespace();
    cx.model_name();
    let topo = cx.build();
    if let (Some(topo), false) = (&topo, cx.unconnected_member) {
        cx.diags.extend(crate::analysis::gear_diagnostics(topo));
    }
    let mut errors = cx.diags;
    crate::parse::sort_by_position(&mut errors);
    match topo {
        Some(topo) if errors.is_empty() => Ok(topo),
        _ => Err(Diagnostics { errors }),
    }
}

/// The kinds of named items (they share one namespace).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum NameKind {
    Member,
    GearSet,
    Friction,
    Shift,
    Converter,
    Load,
    Shaft,
    Wheel,
    Vehicle,
}

impl NameKind {
    fn noun(self) -> &'static str {
        match self {
            NameKind::Member => "member",
            NameKind::GearSet => "gear set",
            NameKind::Friction => "friction material",
            NameKind::Shift => "shift element",
            NameKind::Converter => "torque converter",
            NameKind::Load => "load",
            NameKind::Shaft => "shaft",
            NameKind::Wheel => "wheel",
            NameKind::Vehicle => "vehicle",
        }
    }

    /// "a member", "a gear set", … (every noun starts with a consonant).
    fn with_article(self) -> String {
        format!("a {}", self.noun())
    }
}

struct Checker<'a> {
    model: &'a ast::Model,
    diags: Vec<Diagnostic>,
    /// Every declared name: its kind and where it was first declared.
    names: HashMap<String, (NameKind, Span)>,
    /// First declaration of each name, per kind, as an index into its list.
    members: HashMap<String, usize>,
    frictions: HashMap<String, usize>,
    shifts: HashMap<String, usize>,
    wheels: HashMap<String, usize>,
    /// Names declared more than once (a reference to one is ambiguous).
    duplicated: HashSet<String>,
    /// Items that an unknown name's "did you mean" suggestion names: the
    /// reference was probably meant for them.
    suggested: HashSet<(NameKind, String)>,
    /// Whether some member is connected to no element (a free degree of
    /// freedom in every gear, so per-gear DOF errors would only repeat it).
    unconnected_member: bool,
}

impl<'a> Checker<'a> {
    fn new(model: &'a ast::Model) -> Self {
        Checker {
            model,
            diags: Vec::new(),
            names: HashMap::new(),
            members: first_indices(model.members.iter().map(|m| &m.name)),
            frictions: first_indices(model.frictions.iter().map(|f| &f.name)),
            shifts: first_indices(
                (model.shift_elements.iter().map(|s| &s.name))
                    .chain(model.freewheels.iter().map(|w| &w.name)),
            ),
            wheels: first_indices(model.wheels.iter().map(|w| &w.name)),
            duplicated: HashSet::new(),
            suggested: HashSet::new(),
            unconnected_member: false,
        }
    }

    fn error(&mut self, span: Span, message: impl Into<String>) {
        self.diags.push(Diagnostic::new(span, message));
    }

    // -- names ---------------------------------------------------------------

    /// Registers every declared name; reports the second declaration of any
    /// name (in source order).
    fn namespace(&mut self) {
        let m = self.model;
        let mut all: Vec<(&Ident, NameKind)> = Vec::new();
        all.extend(m.members.iter().map(|x| (&x.name, NameKind::Member)));
        all.extend(m.gearsets.iter().map(|x| (&x.name, NameKind::GearSet)));
        all.extend(m.frictions.iter().map(|x| (&x.name, NameKind::Friction)));
        all.extend(m.shift_elements.iter().map(|x| (&x.name, NameKind::Shift)));
        all.extend(m.freewheels.iter().map(|x| (&x.name, NameKind::Shift)));
        all.extend(m.converters.iter().map(|x| (&x.name, NameKind::Converter)));
        all.extend(m.loads.iter().map(|x| (&x.name, NameKind::Load)));
        all.extend(m.shafts.iter().map(|x| (&x.name, NameKind::Shaft)));
        all.extend(m.wheels.iter().map(|x| (&x.name, NameKind::Wheel)));
        all.extend(m.vehicles.iter().map(|x| (&x.name, NameKind::Vehicle)));
        all.sort_by_key(|(ident, _)| {
            let start = ident.span().start();
            (start.line, start.column)
        });
        for (ident, kind) in all {
            let name = ident_name(ident);
            if let Some((first_kind, first_span)) = self.names.get(&name).copied() {
                let line = first_span.start().line;
                let at = if line > 0 {
                    format!(" at line {line}")
                } else {
                    String::new()
                };
                self.error(
                    ident.span(),
                    format!(
                        "duplicate name `{name}` (first declared as {}{at})",
                        first_kind.with_article()
                    ),
                );
                self.duplicated.insert(name);
            } else {
                self.names.insert(name, (kind, ident.span()));
            }
        }
    }

    /// Looks `ident` up among the items of `kind`; reports unknown names and
    /// names of the wrong kind.
    fn resolve(&mut self, ident: &Ident, kind: NameKind) -> Option<usize> {
        let name = ident_name(ident);
        let table = match kind {
            NameKind::Member => &self.members,
            NameKind::Friction => &self.frictions,
            NameKind::Shift => &self.shifts,
            NameKind::Wheel => &self.wheels,
            _ => return None,
        };
        if let Some(&index) = table.get(&name) {
            return Some(index);
        }
        let message = match self.names.get(&name) {
            Some((other, _)) => {
                format!(
                    "`{name}` is {}, not {}",
                    other.with_article(),
                    kind.with_article()
                )
            }
            None => {
                let mut message = format!("unknown {} `{name}`", kind.noun());
                if let Some(s) = did_you_mean(&name, table.keys().map(String::as_str)) {
                    message.push_str(&format!("; did you mean `{s}`?"));
                    self.suggested.insert((kind, s));
                }
                message
            }
        };
        self.error(ident.span(), message);
        None
    }

    // -- numbers -------------------------------------------------------------

    fn positive(&mut self, n: Number, what: impl Display) -> bool {
        let ok = n.value > 0.0;
        if !ok {
            self.error(n.span, format!("{what} must be positive (got {})", n.value));
        }
        ok
    }

    fn non_negative(&mut self, n: Number, what: impl Display) -> bool {
        let ok = n.value >= 0.0;
        if !ok {
            self.error(
                n.span,
                format!("{what} must not be negative (got {})", n.value),
            );
        }
        ok
    }

    fn positive_integer(&mut self, n: Number, what: impl Display) -> bool {
        let v = n.value;
        let ok = v > 0.0 && v.fract() == 0.0 && v <= f64::from(u32::MAX);
        if !ok {
            self.error(
                n.span,
                format!("{what} must be a positive integer (got {v})"),
            );
        }
        ok
    }

    /// Checks that a curve's x values are strictly increasing (error at the
    /// first point that is not).
    fn increasing(&mut self, curve: &[(Number, Number)], what: &str, unit: &str) -> bool {
        let mut ok = true;
        for pair in curve.windows(2) {
            let (prev, next) = (pair[0].0, pair[1].0);
            if next.value <= prev.value {
                self.error(
                    next.span,
                    format!(
                        "{what} must be strictly increasing ({}{unit} after {}{unit})",
                        next.value, prev.value
                    ),
                );
                ok = false;
            }
        }
        ok
    }

    // -- the whole model -------------------------------------------------------

    /// Checks every item. Returns the topology as far as it resolved, for
    /// the degree-of-freedom analysis: all of it when nothing failed (the
    /// checker's result). After errors it holds only the shift elements that
    /// resolved with unique names and only the gears whose elements all are
    /// among them (indices renumbered); without an input member its `input`
    /// is `members.len()`, an index that the kinematics ignore (they need it
    /// for speeds and ratios, not for degrees of freedom). Such a topology
    /// never leaves [`check`]: errors were recorded. `None` when no gear's
    /// degrees of freedom can be decided: a gear set did not resolve, or a
    /// member or gear set name is declared twice.
    fn build(&mut self) -> Option<Topology> {
        let m = self.model;
        let members = self.check_members();
        let (input, outputs) = self.roles();
        let frictions = self.check_frictions();
        let gearsets: Vec<Option<GearSetData>> = m
            .gearsets
            .iter()
            .map(|g| self.check_gearset(g, &members))
            .collect();
        let mut shifts: Vec<Option<ShiftData>> = m
            .shift_elements
            .iter()
            .map(|s| self.check_shift(s, &members, &frictions))
            .collect();
        shifts.extend(
            m.freewheels
                .iter()
                .map(|w| self.check_freewheel(w, &members)),
        );
        shifts.extend(m.converters.iter().map(|c| self.check_converter(c)));
        let engine = self.check_engine(input);
        let loads: Vec<LoadData> = m.loads.iter().filter_map(|l| self.check_load(l)).collect();
        let wheels = self.check_wheels();
        let shafts = self.check_shafts();
        let vehicle = self.check_vehicles();
        let gears = self.check_gears();
        // Last: it leaves out what the unknown names above suggest.
        self.unused_members();

        let gearsets: Option<Vec<GearSetData>> = gearsets.into_iter().collect();
        let gearsets = gearsets?;
        let mut kinematic_names =
            (m.members.iter().map(|x| &x.name)).chain(m.gearsets.iter().map(|x| &x.name));
        if kinematic_names.any(|name| self.duplicated.contains(&ident_name(name))) {
            return None;
        }
        // Shift elements that resolved with a unique name, renumbered; the
        // gears engaging only those.
        let mut renumbered = vec![None; shifts.len()];
        let mut shift_elements = Vec::new();
        for (i, shift) in shifts.into_iter().enumerate() {
            if let Some(shift) = shift.filter(|s| !self.duplicated.contains(&s.name)) {
                renumbered[i] = Some(shift_elements.len());
                shift_elements.push(shift);
            }
        }
        let gears = gears
            .into_iter()
            .filter_map(|gear| {
                let elements = gear.elements.iter().map(|&e| renumbered[e]);
                Some(GearData {
                    elements: elements.collect::<Option<_>>()?,
                    ..gear
                })
            })
            .collect();
        let input = input.unwrap_or(members.len());

        let mut graph = UnGraph::new_undirected();
        let housing = graph.add_node(Node::Housing);
        let member_nodes: Vec<_> = (0..members.len())
            .map(|i| graph.add_node(Node::Member(i)))
            .collect();
        for (g, set) in gearsets.iter().enumerate() {
            let node = graph.add_node(Node::GearSet(g));
            for (port, &member) in set.ports.iter().enumerate() {
                graph.add_edge(node, member_nodes[member], Edge::Port(port));
            }
        }
        for (s, shift) in shift_elements.iter().enumerate() {
            let node = graph.add_node(Node::Shift(s));
            let from = shift.from.map_or(housing, |m| member_nodes[m]);
            graph.add_edge(node, from, Edge::From);
            graph.add_edge(node, member_nodes[shift.to], Edge::To);
        }

        Some(Topology {
            name: ident_name(&m.name),
            docs: m.docs.clone(),
            members,
            input,
            outputs,
            gearsets,
            frictions,
            shift_elements,
            engine,
            loads,
            shafts,
            wheels,
            vehicle,
            gears,
            graph,
            member_nodes,
        })
    }

    /// Whether member `m` (an index into the declaration's members) is a
    /// `fixed member`.
    fn is_fixed(&self, m: usize) -> bool {
        self.model
            .members
            .get(m)
            .is_some_and(|member| member.role == ast::MemberRole::Fixed)
    }

    fn check_members(&mut self) -> Vec<MemberData> {
        let mut out = Vec::new();
        for member in &self.model.members {
            let name = ident_name(&member.name);
            // A fixed member never turns: as infinite inertia it drops out of
            // the damping and σ1 defaults below (n²/J → 0, min(J, ∞) = J).
            let inertia = match member.inertia {
                Some(j) => {
                    self.positive(j, format_args!("inertia of member `{name}`"));
                    j.value
                }
                None => f64::INFINITY,
            };
            if let Some(d) = member.bearing {
                self.non_negative(d, format_args!("bearing of member `{name}`"));
            }
            out.push(MemberData {
                bearing: member.bearing.map(|d| d.value),
                name,
                role: member.role,
                inertia,
                docs: member.docs.clone(),
                span: member.name.span(),
            });
        }
        out
    }

    /// The model's name must give a Rust identifier for the generated model
    /// type and its module ([`crate::codegen::module_name`]): `model Type;`
    /// would generate `mod type`, which does not compile.
    fn model_name(&mut self) {
        let name = ident_name(&self.model.name);
        let module = crate::codegen::module_name(&name);
        for (what, ident) in [("model type", &name), ("module", &module)] {
            if syn::parse_str::<Ident>(ident).is_err() {
                self.error(
                    self.model.name.span(),
                    format!(
                        "model name `{name}` cannot name the generated {what}: `{ident}` is a Rust keyword"
                    ),
                );
                return;
            }
        }
    }

    /// Exactly one input, at least one output.
    fn roles(&mut self) -> (Option<MemberId>, Vec<MemberId>) {
        let m = self.model;
        let model_name = ident_name(&m.name);
        let mut input: Option<MemberId> = None;
        let mut outputs = Vec::new();
        for (i, member) in m.members.iter().enumerate() {
            match member.role {
                ast::MemberRole::Input => match input {
                    None => input = Some(i),
                    Some(first) => self.error(
                        member.name.span(),
                        format!(
                            "second input member `{}`: a model has exactly one `input member` (the first is `{}`)",
                            ident_name(&member.name),
                            ident_name(&m.members[first].name)
                        ),
                    ),
                },
                ast::MemberRole::Output => outputs.push(i),
                ast::MemberRole::Internal | ast::MemberRole::Fixed => {}
            }
        }
        if input.is_none() {
            self.error(
                m.name.span(),
                format!("model `{model_name}` has no `input member`"),
            );
        }
        if outputs.is_empty() {
            self.error(
                m.name.span(),
                format!("model `{model_name}` has no `output member`"),
            );
        }
        (input, outputs)
    }

    /// Members that no gear set, shift element, engine, load or shaft names
    /// (the error is left out for a member that an unknown member name's
    /// suggestion names; it is still a free degree of freedom).
    fn unused_members(&mut self) {
        let m = self.model;
        let mut used: HashSet<String> = HashSet::new();
        for g in &m.gearsets {
            used.extend([&g.sun, &g.carrier, &g.ring].map(ident_name));
        }
        for s in &m.shift_elements {
            match &s.kind {
                ast::ShiftKind::Clutch { from, to } => used.extend([from, to].map(ident_name)),
                ast::ShiftKind::Brake { on } => {
                    used.insert(ident_name(on));
                }
            }
        }
        used.extend(m.engines.iter().map(|e| ident_name(&e.member)));
        used.extend(m.loads.iter().map(|l| ident_name(&l.member)));
        used.extend(m.shafts.iter().map(|s| ident_name(&s.from)));
        for member in &m.members {
            let name = ident_name(&member.name);
            if !used.contains(&name) {
                self.unconnected_member = true;
                if self.suggested.contains(&(NameKind::Member, name.clone())) {
                    continue;
                }
                self.error(
                    member.name.span(),
                    format!("member `{name}` is not connected to any element"),
                );
            }
        }
    }

    fn check_frictions(&mut self) -> Vec<FrictionData> {
        let mut out = Vec::new();
        for f in &self.model.frictions {
            let name = ident_name(&f.name);
            if f.curve.is_empty() {
                self.error(
                    f.name.span(),
                    format!("friction curve of `{name}` needs at least one point"),
                );
            }
            for &(slip, mu) in &f.curve {
                self.non_negative(slip, format_args!("slip speed in friction `{name}`"));
                self.positive(
                    mu,
                    format_args!("friction coefficient in friction `{name}`"),
                );
            }
            self.increasing(&f.curve, &format!("slip speeds of friction `{name}`"), "");
            self.positive(f.sigma0, format_args!("sigma0 of friction `{name}`"));
            out.push(FrictionData {
                name,
                curve: f.curve.iter().map(|(x, y)| (x.value, y.value)).collect(),
                sigma0: f.sigma0.value,
            });
        }
        out
    }

    fn check_gearset(&mut self, g: &ast::GearSet, members: &[MemberData]) -> Option<GearSetData> {
        let name = ident_name(&g.name);
        let roles = [("sun", &g.sun), ("carrier", &g.carrier), ("ring", &g.ring)];
        let mut ports = [None; 3];
        let mut distinct = true;
        for (i, (role, ident)) in roles.iter().enumerate() {
            ports[i] = self.resolve(ident, NameKind::Member);
            let member = ident_name(ident);
            if let Some((first_role, _)) = roles[..i].iter().find(|(_, o)| ident_name(o) == member)
            {
                self.error(
                    ident.span(),
                    format!(
                        "gear set `{name}` uses member `{member}` twice (as {first_role} and as {role})"
                    ),
                );
                distinct = false;
            }
        }
        let sun_ok =
            self.positive_integer(g.teeth_sun, format_args!("sun teeth of gear set `{name}`"));
        let ring_ok = self.positive_integer(
            g.teeth_ring,
            format_args!("ring teeth of gear set `{name}`"),
        );
        let (z_sun, z_ring) = (g.teeth_sun.value, g.teeth_ring.value);
        let teeth_ok = sun_ok && ring_ok && z_ring > z_sun;
        if sun_ok && ring_ok && z_ring <= z_sun {
            self.error(
                g.teeth_ring.span,
                format!(
                    "ring teeth of gear set `{name}` must exceed its sun teeth ({z_ring} ≤ {z_sun})"
                ),
            );
        }
        let stiffness = match g.stiffness {
            Some(c) => {
                self.positive(c, format_args!("stiffness of gear set `{name}`"));
                c.value
            }
            None => DEFAULT_GEARSET_STIFFNESS,
        };
        if let Some(d) = g.damping {
            self.non_negative(d, format_args!("damping of gear set `{name}`"));
        }
        if let Some(eta) = g.efficiency
            && !(eta.value > 0.0 && eta.value <= 1.0)
        {
            self.error(
                eta.span,
                format!(
                    "efficiency of gear set `{name}` must be in (0, 1] (got {})",
                    eta.value
                ),
            );
        }
        if let Some(band) = g.loss_band {
            self.positive(band, format_args!("loss_band of gear set `{name}`"));
            if g.efficiency.is_none() {
                self.error(
                    band.span,
                    format!("gear set `{name}` has a loss_band but no efficiency"),
                );
            }
        }
        let losses = g.efficiency.map(|eta| crate::topology::MeshLosses {
            efficiency: eta.value,
            band: g
                .loss_band
                .map_or(crate::topology::DEFAULT_LOSS_BAND, |b| b.value),
        });
        let [Some(a), Some(b), Some(c)] = ports else {
            return None;
        };
        if !distinct || !teeth_ok {
            return None;
        }
        let mut data = GearSetData {
            name,
            kind: g.kind,
            ports: [a, b, c],
            teeth: (z_sun as u32, z_ring as u32),
            k: z_ring / z_sun,
            stiffness,
            damping: 0.0,
            losses,
            docs: g.docs.clone(),
            span: g.span,
        };
        data.damping = match g.damping {
            Some(d) => d.value,
            None => {
                let n = data.discrepancy_coefficients();
                let inv_j: f64 = (0..3)
                    .map(|i| n[i] * n[i] / members[data.ports[i]].inertia)
                    .sum();
                2.0 * (stiffness / inv_j).sqrt()
            }
        };
        Some(data)
    }

    fn check_shift(
        &mut self,
        s: &ast::ShiftElement,
        members: &[MemberData],
        frictions: &[FrictionData],
    ) -> Option<ShiftData> {
        let name = ident_name(&s.name);
        let noun = match s.kind {
            ast::ShiftKind::Clutch { .. } => "clutch",
            ast::ShiftKind::Brake { .. } => "brake",
        };
        let ends = self.shift_ends(noun, &name, &s.kind);
        let friction = self.resolve(&s.friction, NameKind::Friction);
        let what = |key: &str| format!("{key} of {noun} `{name}`");
        let plates_ok = self.positive_integer(s.plates, what("plates"));
        let radius_ok = self.positive(s.radius, what("radius"));
        let piston_ok = self.positive(s.piston, what("piston area"));
        let spring_ok = self.non_negative(s.spring, what("spring force"));
        let valve_lag = match s.valve_lag {
            Some(v) => {
                self.positive(v, what("valve_lag"));
                v.value
            }
            None => DEFAULT_VALVE_LAG,
        };
        let max_pressure = match s.max_pressure {
            Some(p) => self.positive(p, what("max_pressure")).then_some(p.value),
            None => Some(DEFAULT_MAX_PRESSURE),
        };
        if let Some(sigma1) = s.sigma1 {
            self.non_negative(sigma1, what("sigma1"));
        }
        if let Some(d) = s.drag {
            self.non_negative(d, what("drag"));
        }
        if let Some(f) = s.drag_fade {
            self.positive(f, what("drag_fade"));
            if s.drag.is_none() {
                self.error(
                    f.span,
                    format!("{noun} `{name}` has a drag_fade but no drag"),
                );
            }
        }
        if let Some(c) = s.heat_capacity {
            self.positive(c, what("heat_capacity"));
        }
        if let Some(h) = s.cooling {
            self.non_negative(h, what("cooling"));
        }
        for (key, n) in [
            ("cooling", s.cooling),
            ("oil_temperature", s.oil_temperature),
            ("mu_temperature", s.mu_temperature),
        ] {
            if let (Some(n), None) = (n, s.heat_capacity) {
                self.error(
                    n.span,
                    format!(
                        "{noun} `{name}` has a {key} but no heat_capacity (the thermal model's)"
                    ),
                );
            }
        }
        let drag = s.drag.map(|d| crate::topology::OpenDrag {
            viscous: d.value,
            fade: s.drag_fade.map(|f| f.value),
        });
        let thermal = s.heat_capacity.map(|c| crate::topology::Thermal {
            capacity: c.value,
            cooling: s.cooling.map_or(0.0, |h| h.value),
            oil: s
                .oil_temperature
                .map_or(crate::topology::DEFAULT_OIL_TEMPERATURE, |t| t.value),
            mu_slope: s.mu_temperature.map(|a| a.value),
        });
        // Maximum clamp force; a spring stronger than the piston at full
        // pressure means the element can never engage.
        let clamp = match (max_pressure, piston_ok && spring_ok) {
            (Some(p), true) => {
                let f_max = p * s.piston.value - s.spring.value;
                if f_max <= 0.0 {
                    self.error(
                        s.spring.span,
                        format!(
                            "spring force exceeds the maximum clamp force of {noun} `{name}` ({} N ≥ max_pressure · piston = {} N)",
                            s.spring.value,
                            p * s.piston.value
                        ),
                    );
                    None
                } else {
                    Some(f_max)
                }
            }
            _ => None,
        };
        let (from, to) = ends?;
        let friction = friction?;
        let sigma1 = match s.sigma1 {
            Some(v) => v.value,
            None => {
                let j_min = match from {
                    Some(f) => members[f].inertia.min(members[to].inertia),
                    None => members[to].inertia,
                };
                match clamp {
                    Some(f_n) if plates_ok && radius_ok => {
                        let sigma0 = frictions[friction].sigma0;
                        2.0 * (sigma0 * j_min / (f_n * s.radius.value * s.plates.value)).sqrt()
                    }
                    _ => 0.0,
                }
            }
        };
        Some(ShiftData {
            name,
            from,
            to,
            actuation: Actuation::Hydraulic(Hydraulic {
                friction,
                plates: s.plates.value,
                radius: s.radius.value,
                piston: s.piston.value,
                spring: s.spring.value,
                valve_lag,
                max_pressure: max_pressure.unwrap_or(DEFAULT_MAX_PRESSURE),
                sigma1,
                drag,
                thermal,
            }),
            docs: s.docs.clone(),
            span: s.span,
        })
    }

    /// The ends of a shift element: `(from, to)`, `from = None` for the
    /// housing. Reports unknown members, both ends on one member and an
    /// element that a fixed member makes pointless.
    fn shift_ends(
        &mut self,
        noun: &str,
        name: &str,
        kind: &ast::ShiftKind,
    ) -> Option<(Option<MemberId>, MemberId)> {
        let ends = match kind {
            ast::ShiftKind::Clutch { from, to } => {
                let (f, t) = (
                    self.resolve(from, NameKind::Member),
                    self.resolve(to, NameKind::Member),
                );
                if ident_name(from) == ident_name(to) {
                    self.error(
                        to.span(),
                        format!(
                            "{noun} `{name}` cannot act: both ends are member `{}`",
                            ident_name(to)
                        ),
                    );
                    None
                } else {
                    f.zip(t).map(|(f, t)| (Some(f), t))
                }
            }
            ast::ShiftKind::Brake { on } => self.resolve(on, NameKind::Member).map(|t| (None, t)),
        };
        match (kind, ends) {
            (ast::ShiftKind::Brake { on }, Some((_, t))) if self.is_fixed(t) => {
                self.error(
                    on.span(),
                    format!(
                        "{noun} `{name}` acts on fixed member `{}`, which the housing already holds",
                        ident_name(on)
                    ),
                );
                None
            }
            (ast::ShiftKind::Clutch { from, .. }, Some((Some(f), t)))
                if self.is_fixed(f) && self.is_fixed(t) =>
            {
                self.error(
                    from.span(),
                    format!("{noun} `{name}` joins two fixed members: it can never slip"),
                );
                None
            }
            (_, ends) => ends,
        }
    }

    /// A torque converter: pump and turbine two different members, neither
    /// fixed; both tables over SR strictly increasing from 0 to 1; K* > 0
    /// below SR = 1 and 0 at it; TR > 0 with TR·SR ≤ 1 (the converter's
    /// efficiency) at every point.
    fn check_converter(&mut self, c: &ast::Converter) -> Option<ShiftData> {
        let name = ident_name(&c.name);
        let ends = self.shift_ends(
            "torque converter",
            &name,
            &ast::ShiftKind::Clutch {
                from: c.pump.clone(),
                to: c.turbine.clone(),
            },
        );
        let ends = ends.filter(|&(from, to)| {
            let fixed = [from, Some(to)]
                .into_iter()
                .flatten()
                .find(|&m| self.is_fixed(m));
            if let Some(m) = fixed {
                let ident = if Some(m) == from { &c.pump } else { &c.turbine };
                self.error(
                    ident.span(),
                    format!(
                        "torque converter `{name}` ends on fixed member `{}`: pump and turbine must turn",
                        ident_name(ident)
                    ),
                );
            }
            fixed.is_none()
        });
        let mut ok = true;
        for (key, table) in [
            ("torque_factor", &c.torque_factor),
            ("torque_ratio", &c.torque_ratio),
        ] {
            let what = format!("the speed ratios of {key} of torque converter `{name}`");
            ok &= self.increasing(table, &what, "");
            let (first, last) = (table.first(), table.last());
            if let (Some(first), Some(last)) = (first, last) {
                if first.0.value != 0.0 || last.0.value != 1.0 || table.len() < 2 {
                    self.error(
                        last.0.span,
                        format!(
                            "{key} of torque converter `{name}` must run from speed ratio 0 to 1 (got {} to {})",
                            first.0.value, last.0.value
                        ),
                    );
                    ok = false;
                }
            } else {
                ok = false;
            }
        }
        let n = c.torque_factor.len();
        for (i, &(sr, k)) in c.torque_factor.iter().enumerate() {
            if i + 1 == n && sr.value == 1.0 && k.value != 0.0 {
                self.error(
                    k.span,
                    format!(
                        "torque_factor of torque converter `{name}` must be 0 at speed ratio 1 (equal speeds pass no torque), got {}",
                        k.value
                    ),
                );
                ok = false;
            } else if i + 1 < n && k.value <= 0.0 {
                self.error(
                    k.span,
                    format!(
                        "torque_factor of torque converter `{name}` must be positive below speed ratio 1 (got {} at {})",
                        k.value, sr.value
                    ),
                );
                ok = false;
            }
        }
        for &(sr, tr) in &c.torque_ratio {
            if tr.value <= 0.0 || tr.value * sr.value > 1.0 {
                self.error(
                    tr.span,
                    format!(
                        "torque_ratio of torque converter `{name}` must be positive with torque ratio × speed ratio ≤ 1 (the efficiency), got {} at {}",
                        tr.value, sr.value
                    ),
                );
                ok = false;
            }
        }
        let speed_band = match c.speed_band {
            Some(e) => {
                ok &= self.positive(e, format!("speed_band of torque converter `{name}`"));
                e.value
            }
            None => DEFAULT_CONVERTER_SPEED_BAND,
        };
        let (from, to) = ends?;
        let points = |t: &[(Number, Number)]| t.iter().map(|p| (p.0.value, p.1.value)).collect();
        ok.then(|| ShiftData {
            name,
            from,
            to,
            actuation: Actuation::Converter(Converter {
                torque_factor: points(&c.torque_factor),
                torque_ratio: points(&c.torque_ratio),
                speed_band,
            }),
            docs: c.docs.clone(),
            span: c.span,
        })
    }

    /// A one-way clutch: capacity > 0, 0 < drag < capacity, locking
    /// direction `backward` or `forward`; default stiffness and a critically
    /// damped sprag mode against the lighter of its members.
    fn check_freewheel(&mut self, w: &ast::Freewheel, members: &[MemberData]) -> Option<ShiftData> {
        let name = ident_name(&w.name);
        let ends = self.shift_ends("freewheel", &name, &w.kind);
        let what = |key: &str| format!("{key} of freewheel `{name}`");
        let lock = match &w.locks {
            None => Some(1.0),
            Some(d) if ident_name(d) == "backward" => Some(1.0),
            Some(d) if ident_name(d) == "forward" => Some(-1.0),
            Some(d) => {
                self.error(
                    d.span(),
                    format!(
                        "locks of freewheel `{name}` must be `backward` or `forward` (the rotation of `to` it blocks), found `{}`",
                        ident_name(d)
                    ),
                );
                None
            }
        };
        let capacity_ok = self.positive(w.capacity, what("capacity"));
        let drag = match w.drag {
            Some(d) => {
                let ok = self.positive(d, what("drag"));
                if ok && capacity_ok && d.value >= w.capacity.value {
                    self.error(
                        d.span,
                        format!(
                            "drag of freewheel `{name}` must be below its capacity ({} N·m ≥ {} N·m)",
                            d.value, w.capacity.value
                        ),
                    );
                }
                d.value
            }
            None => DEFAULT_FREEWHEEL_DRAG.min(0.5 * w.capacity.value),
        };
        let stiffness = match w.stiffness {
            Some(c) => {
                self.positive(c, what("stiffness"));
                c.value
            }
            None => DEFAULT_FREEWHEEL_STIFFNESS_PER_CAPACITY * w.capacity.value,
        };
        if let Some(d) = w.damping {
            self.non_negative(d, what("damping"));
        }
        let (from, to) = ends?;
        let lock = lock?;
        let damping = match w.damping {
            Some(d) => d.value,
            None => {
                // A fixed member's inertia is infinite here, so the lighter
                // side is the one that turns.
                let j = from.map_or(members[to].inertia, |f| {
                    members[f].inertia.min(members[to].inertia)
                });
                2.0 * (stiffness.max(0.0) * j).sqrt()
            }
        };
        Some(ShiftData {
            name,
            from,
            to,
            actuation: Actuation::Freewheel(Freewheel {
                lock,
                capacity: w.capacity.value,
                drag,
                stiffness,
                damping,
                band: Freewheel::default_band(w.capacity.value, drag),
            }),
            docs: w.docs.clone(),
            span: w.span,
        })
    }

    /// At most one engine, driving the input member.
    fn check_engine(&mut self, input: Option<MemberId>) -> Option<EngineData> {
        let m = self.model;
        let mut result = None;
        for (i, e) in m.engines.iter().enumerate() {
            if i > 0 {
                self.error(e.span, "second engine: a model has at most one engine");
            }
            let member = self.resolve(&e.member, NameKind::Member);
            if let (Some(member), Some(input)) = (member, input)
                && member != input
            {
                self.error(
                    e.member.span(),
                    format!(
                        "the engine must drive the input member `{}`, not `{}`",
                        ident_name(&m.members[input].name),
                        ident_name(&e.member)
                    ),
                );
            }
            if e.torque.is_empty() {
                self.error(e.span, "engine torque curve needs at least one point");
            }
            self.increasing(&e.torque, "engine speeds", " rpm");
            if i == 0 {
                result = member.map(|member| EngineData {
                    member,
                    curve: e
                        .torque
                        .iter()
                        .map(|(rpm, t)| (rpm.value * std::f64::consts::PI / 30.0, t.value))
                        .collect(),
                    docs: e.docs.clone(),
                });
            }
        }
        result
    }

    fn check_load(&mut self, l: &ast::Load) -> Option<LoadData> {
        let name = ident_name(&l.name);
        let member = self.resolve(&l.member, NameKind::Member);
        if member.is_some_and(|m| self.is_fixed(m)) {
            self.error(
                l.member.span(),
                format!(
                    "load `{name}` acts on fixed member `{}`, which never turns",
                    ident_name(&l.member)
                ),
            );
        }
        self.non_negative(
            l.viscous,
            format_args!("viscous coefficient of load `{name}`"),
        );
        Some(LoadData {
            name,
            member: member?,
            viscous: l.viscous.value,
        })
    }

    fn check_wheels(&mut self) -> Vec<WheelData> {
        let mut out = Vec::new();
        for w in &self.model.wheels {
            let name = ident_name(&w.name);
            let what = |key: &str| format!("{key} of wheel `{name}`");
            self.positive(w.inertia, what("inertia"));
            self.positive(w.radius, what("radius"));
            self.non_negative(w.rolling, what("rolling resistance"));
            let t = &w.tire;
            self.positive(t.b, what("tire coefficient b"));
            self.positive(t.c, what("tire coefficient c"));
            self.positive(t.d, what("tire coefficient d"));
            self.positive(t.v_min, what("tire v_min"));
            out.push(WheelData {
                name,
                inertia: w.inertia.value,
                radius: w.radius.value,
                rolling: w.rolling.value,
                tire: [t.b.value, t.c.value, t.d.value, t.e.value, t.v_min.value],
            });
        }
        out
    }

    /// Shafts go from a member to a wheel; every wheel is driven by exactly one.
    fn check_shafts(&mut self) -> Vec<ShaftData> {
        let m = self.model;
        let mut out = Vec::new();
        let mut driven_by: HashMap<usize, String> = HashMap::new();
        for s in &m.shafts {
            let name = ident_name(&s.name);
            let from = self.resolve(&s.from, NameKind::Member);
            if from.is_some_and(|m| self.is_fixed(m)) {
                self.error(
                    s.from.span(),
                    format!(
                        "shaft `{name}` starts at fixed member `{}`, which never turns",
                        ident_name(&s.from)
                    ),
                );
            }
            let to = self.resolve(&s.to, NameKind::Wheel);
            if let Some(wheel) = to {
                if let Some(first) = driven_by.get(&wheel) {
                    let message = format!(
                        "wheel `{}` is already driven by shaft `{first}`; each wheel is driven by exactly one shaft",
                        ident_name(&s.to)
                    );
                    self.error(s.to.span(), message);
                } else {
                    driven_by.insert(wheel, name.clone());
                }
            }
            self.positive(s.stiffness, format_args!("stiffness of shaft `{name}`"));
            self.non_negative(s.damping, format_args!("damping of shaft `{name}`"));
            let ratio = match s.ratio {
                Some(r) => {
                    self.positive(r, format_args!("ratio of shaft `{name}`"));
                    r.value
                }
                None => DEFAULT_SHAFT_RATIO,
            };
            if let (Some(from), Some(to)) = (from, to) {
                out.push(ShaftData {
                    name,
                    from,
                    to,
                    stiffness: s.stiffness.value,
                    damping: s.damping.value,
                    ratio,
                });
            }
        }
        for (i, w) in m.wheels.iter().enumerate() {
            let wheel = ident_name(&w.name);
            if self.wheels.get(&wheel) == Some(&i)
                && !driven_by.contains_key(&i)
                && !self.suggested.contains(&(NameKind::Wheel, wheel))
            {
                self.error(
                    w.name.span(),
                    format!("wheel `{}` is not driven by any shaft", ident_name(&w.name)),
                );
            }
        }
        out
    }

    /// At most one vehicle; it carries every wheel, and wheels need it.
    fn check_vehicles(&mut self) -> Option<VehicleData> {
        let m = self.model;
        let mut result = None;
        for (i, v) in m.vehicles.iter().enumerate() {
            let name = ident_name(&v.name);
            if i > 0 {
                self.error(
                    v.name.span(),
                    format!("second vehicle `{name}`: a model has at most one vehicle"),
                );
            }
            let what = |key: &str| format!("{key} of vehicle `{name}`");
            self.positive(v.mass, what("mass"));
            let wheelbase_ok = self.positive(v.wheelbase, what("wheelbase"));
            let (a, l) = (v.cg_to_front.value, v.wheelbase.value);
            if wheelbase_ok && !(a > 0.0 && a < l) {
                self.error(
                    v.cg_to_front.span,
                    format!("cg_to_front of vehicle `{name}` must lie strictly between 0 and the wheelbase {l} (got {a})"),
                );
            }
            self.non_negative(v.cg_height, what("cg_height"));
            self.non_negative(v.drag, what("drag"));
            let front = self.resolve(&v.front, NameKind::Wheel);
            let rear = self.resolve(&v.rear, NameKind::Wheel);
            if let (Some(f), Some(r)) = (front, rear)
                && f == r
            {
                self.error(
                    v.rear.span(),
                    format!(
                        "vehicle `{name}` uses wheel `{}` for both axles",
                        ident_name(&v.rear)
                    ),
                );
            }
            if i == 0 {
                result = front.zip(rear).map(|(front, rear)| VehicleData {
                    name,
                    mass: v.mass.value,
                    wheelbase: v.wheelbase.value,
                    cg_to_front: v.cg_to_front.value,
                    cg_height: v.cg_height.value,
                    drag: v.drag.value,
                    front,
                    rear,
                });
            }
        }
        // Wheels the vehicle does not carry.
        let carried: HashSet<String> = m
            .vehicles
            .first()
            .map(|v| [&v.front, &v.rear].map(ident_name).into_iter().collect())
            .unwrap_or_default();
        for w in &m.wheels {
            let wheel = ident_name(&w.name);
            match m.vehicles.first() {
                None => self.error(
                    w.name.span(),
                    format!("wheel `{wheel}` needs a `vehicle` (none is declared)"),
                ),
                Some(v)
                    if !carried.contains(&wheel)
                        && !self.suggested.contains(&(NameKind::Wheel, wheel.clone())) =>
                {
                    let message = format!(
                        "wheel `{wheel}` is not an axle of vehicle `{}` (its `front` or `rear`)",
                        ident_name(&v.name)
                    );
                    self.error(w.name.span(), message);
                }
                Some(_) => {}
            }
        }
        result
    }

    /// At most one shift matrix; every gear names distinct, known elements.
    /// Gears that do not resolve are left out of the result (their errors
    /// are reported), so the rest can still be analysed.
    fn check_gears(&mut self) -> Vec<GearData> {
        let m = self.model;
        let mut result = Vec::new();
        for (block, matrix) in m.gears.iter().enumerate() {
            if block > 0 {
                self.error(
                    matrix.span,
                    "second `gears` block: declare the whole shift matrix in one block",
                );
            }
            let mut gear_names: HashSet<&str> = HashSet::new();
            for gear in &matrix.gears {
                if !gear_names.insert(&gear.name) {
                    self.error(gear.span, format!("duplicate gear `{}`", gear.name));
                }
                let mut elements = Vec::new();
                let mut ok = true;
                for (i, element) in gear.elements.iter().enumerate() {
                    let element_name = ident_name(element);
                    if gear.elements[..i]
                        .iter()
                        .any(|e| ident_name(e) == element_name)
                    {
                        self.error(
                            element.span(),
                            format!("gear `{}` names `{element_name}` twice", gear.name),
                        );
                        ok = false;
                        continue;
                    }
                    match self.resolve(element, NameKind::Shift) {
                        Some(index) => elements.push(index),
                        None => ok = false,
                    }
                }
                if ok && block == 0 {
                    result.push(GearData {
                        name: gear.name.clone(),
                        elements,
                        span: gear.span,
                    });
                }
            }
        }
        result
    }
}

/// First index of every name in declaration order.
fn first_indices<'i>(names: impl Iterator<Item = &'i Ident>) -> HashMap<String, usize> {
    let mut map = HashMap::new();
    for (i, ident) in names.enumerate() {
        map.entry(ident_name(ident)).or_insert(i);
    }
    map
}

/// The candidate closest to `name` if it is close enough to be a likely typo
/// (edit distance at most a third of the length, at least 1; case is ignored
/// when comparing).
pub(crate) fn did_you_mean<'c>(
    name: &str,
    candidates: impl IntoIterator<Item = &'c str>,
) -> Option<String> {
    let limit = (name.chars().count() / 3).max(1);
    let lower = name.to_lowercase();
    candidates
        .into_iter()
        .filter(|c| *c != name)
        .map(|c| (edit_distance(&lower, &c.to_lowercase()), c))
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, c)| (*d, c.to_string()))
        .map(|(_, c)| c.to_owned())
}

/// Levenshtein distance over chars.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let next = (prev + usize::from(ca != cb))
                .min(row[j] + 1)
                .min(row[j + 1] + 1);
            prev = row[j + 1];
            row[j + 1] = next;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    //! Follow-on errors: what one mistake leaves checked, and what it keeps
    //! quiet (see [`check`]).

    use super::*;

    /// A Simpson-type pair of sets (as `tests/ui/gear_dof.rs`) with three
    /// shift elements; `forward low` and `forward direct` leave one degree
    /// of freedom, `forward` alone two, `direct` alone two.
    const SIMPSON: &str = "
        model Simpson;
        input member inp { inertia: 0.1 }
        member ring1 { inertia: 0.02 }
        member sun { inertia: 0.01 }
        output member carrier_ring { inertia: 0.05 }
        member carrier2 { inertia: 0.03 }
        gearset PG1: simple { sun: sun, carrier: carrier_ring, ring: ring1, teeth: 30 / 72 }
        gearset PG2: simple { sun: sun, carrier: carrier2, ring: carrier_ring, teeth: 30 / 72 }
        friction f { curve: [0 => 0.12], sigma0: 2000 }
        clutch forward from inp to ring1 { friction: f, plates: 4, radius: 0.08, piston: 0.008, spring: 800 }
        brake low on carrier2 { friction: f, plates: 6, radius: 0.1, piston: 0.01, spring: 1000 }
        clutch direct from inp to sun { friction: f, plates: 4, radius: 0.08, piston: 0.008, spring: 800 }
    ";

    /// The messages of checking [`SIMPSON`] with `edits` applied and `gears`
    /// appended, in source order.
    fn errors(edits: &[(&str, &str)], gears: &str) -> Vec<String> {
        let mut source = format!("{SIMPSON}\n{gears}\n");
        for (from, to) in edits {
            assert!(source.contains(from), "`{from}` is not in the model");
            source = source.replacen(from, to, 1);
        }
        let model = crate::parse::parse_str(&source).expect("the test model parses");
        match check(&model) {
            Ok(_) => Vec::new(),
            Err(d) => d.errors.into_iter().map(|e| e.message).collect(),
        }
    }

    const TWO_DOF: &str = "gear `2` leaves 2 degrees of freedom (expected 1) with forward engaged";

    /// The gears the tests below expect to be skipped are wrong too: had
    /// they been checked, these errors would show.
    #[test]
    fn the_test_model_is_valid_and_its_single_element_gears_are_mistakes() {
        assert!(errors(&[], "gears { 1: forward low, 3: forward direct }").is_empty());
        assert_eq!(
            errors(
                &[],
                "gears { 1: forward low, 2: forward, 3: low, 4: direct }"
            ),
            [
                TWO_DOF,
                "gear `3` leaves 2 degrees of freedom (expected 1) with low engaged",
                "gear `4` leaves 2 degrees of freedom (expected 1) with direct engaged",
            ]
        );
    }

    #[test]
    fn an_unknown_member_in_a_clutch_hides_only_the_gears_engaging_it() {
        let got = errors(
            &[("to sun {", "to sunn {")],
            "gears { 1: forward low, 2: forward, 3: forward direct }",
        );
        assert_eq!(got, ["unknown member `sunn`; did you mean `sun`?", TWO_DOF]);
        // `direct` alone leaves two degrees of freedom with `sun`, but with
        // the member unknown the count is not decided: no error for it.
        let got = errors(
            &[("to sun {", "to sunn {")],
            "gears { 1: forward low, 2: direct }",
        );
        assert_eq!(got, ["unknown member `sunn`; did you mean `sun`?"]);
    }

    #[test]
    fn a_clutch_with_both_ends_on_one_member_hides_only_its_gears() {
        let got = errors(
            &[("from inp to sun", "from sun to sun")],
            "gears { 1: forward low, 2: forward, 3: forward direct, 4: direct }",
        );
        assert_eq!(
            got,
            [
                "clutch `direct` cannot act: both ends are member `sun`",
                TWO_DOF
            ]
        );
    }

    #[test]
    fn an_unknown_friction_hides_only_the_gears_engaging_its_element() {
        let got = errors(
            &[(
                "brake low on carrier2 { friction: f",
                "brake low on carrier2 { friction: cork",
            )],
            "gears { 1: forward low, 2: forward, 3: low }",
        );
        assert_eq!(got, ["unknown friction material `cork`", TWO_DOF]);
    }

    #[test]
    fn an_unknown_element_in_one_gear_leaves_the_others_checked() {
        let got = errors(&[], "gears { 1: forward lo, 2: forward }");
        assert_eq!(
            got,
            ["unknown shift element `lo`; did you mean `low`?", TWO_DOF]
        );
    }

    #[test]
    fn a_duplicate_element_name_hides_the_gears_naming_it() {
        let got = errors(
            &[("clutch direct from", "clutch low from")],
            "gears { 1: forward low, 2: forward, 3: low }",
        );
        assert_eq!(
            got,
            [
                "duplicate name `low` (first declared as a shift element at line 12)",
                TWO_DOF
            ]
        );
    }

    #[test]
    fn an_unresolved_gear_set_or_duplicate_member_hides_every_gear() {
        // Every gear set is a constraint in every gear.
        let got = errors(&[("ring: ring1", "ring: ring2")], "gears { 2: forward }");
        assert_eq!(got, ["unknown member `ring2`; did you mean `ring1`?"]);
        let got = errors(
            &[("teeth: 30 / 72", "teeth: 0 / 72")],
            "gears { 2: forward }",
        );
        assert_eq!(
            got,
            ["sun teeth of gear set `PG1` must be a positive integer (got 0)"]
        );
        // Two members named `sun`: which one each reference means, and so
        // the member count, would be a guess.
        let got = errors(
            &[("member carrier2 {", "member sun {")],
            "gears { 2: forward }",
        );
        assert_eq!(
            got[0],
            "duplicate name `sun` (first declared as a member at line 5)"
        );
        assert!(
            !got.iter().any(|e| e.contains("degrees of freedom")),
            "{got:?}"
        );
    }

    #[test]
    fn a_model_name_that_gives_a_keyword_module_is_an_error() {
        let got = errors(
            &[("model Simpson;", "model Type;")],
            "gears { 1: forward low }",
        );
        assert_eq!(
            got,
            ["model name `Type` cannot name the generated module: `type` is a Rust keyword"]
        );
        let got = errors(
            &[("model Simpson;", "model r#match;")],
            "gears { 1: forward low }",
        );
        assert_eq!(
            got,
            ["model name `match` cannot name the generated model type: `match` is a Rust keyword"]
        );
    }

    #[test]
    fn a_missing_input_member_does_not_hide_the_gears() {
        let got = errors(
            &[("input member inp", "member inp")],
            "gears { 2: forward }",
        );
        assert_eq!(got, ["model `Simpson` has no `input member`", TWO_DOF]);
    }

    #[test]
    fn a_misspelt_reference_does_not_also_call_its_target_unconnected() {
        // `sun` is named by both gear sets and the clutch; misspelt in all of
        // them it is connected to nothing, and the suggestion says so.
        let got = errors(
            &[
                (
                    "sun: sun, carrier: carrier_ring",
                    "sun: sunn, carrier: carrier_ring",
                ),
                (
                    "sun: sun, carrier: carrier2",
                    "sun: sunn, carrier: carrier2",
                ),
                ("to sun {", "to sunn {"),
            ],
            "gears { 1: forward low }",
        );
        let unknown = "unknown member `sunn`; did you mean `sun`?";
        assert_eq!(got, [unknown, unknown, unknown]);
        // Without a suggestion the unconnected member is still reported (the
        // unknown name may or may not have been meant for it).
        let got = errors(
            &[
                (
                    "sun: sun, carrier: carrier_ring",
                    "sun: x9, carrier: carrier_ring",
                ),
                ("sun: sun, carrier: carrier2", "sun: x9, carrier: carrier2"),
                ("to sun {", "to x9 {"),
            ],
            "gears { 1: forward low }",
        );
        assert_eq!(
            got,
            [
                "member `sun` is not connected to any element",
                "unknown member `x9`",
                "unknown member `x9`",
                "unknown member `x9`"
            ]
        );
    }

    #[test]
    fn a_misspelt_wheel_is_not_also_undriven_or_off_the_axles() {
        let driveline = "
            shaft s1 from carrier_ring to front { stiffness: 1e4, damping: 50 }
            shaft s2 from carrier_ring to rear { stiffness: 1e4, damping: 50 }
            wheel front { inertia: 3, radius: 0.37, rolling: 0.012, tire: { b: 10, c: 1.9, d: 1, e: 0.97, v_min: 0.5 } }
            wheel rear { inertia: 3, radius: 0.37, rolling: 0.012, tire: { b: 10, c: 1.9, d: 1, e: 0.97, v_min: 0.5 } }
            vehicle car { mass: 1500, wheelbase: 2.7, cg_to_front: 1.2, cg_height: 0.5, drag: 0.4, front: front, rear: rear }
            gears { 1: forward low }
        ";
        assert!(errors(&[], driveline).is_empty());
        let misspelt = |from: &str, to: &str| {
            let gears = driveline.replacen(from, to, 1);
            assert_ne!(gears, driveline);
            errors(&[], &gears)
        };
        assert_eq!(
            misspelt("to rear", "to reer"),
            ["unknown wheel `reer`; did you mean `rear`?"]
        );
        assert_eq!(
            misspelt("front: front", "front: frnt"),
            ["unknown wheel `frnt`; did you mean `front`?"]
        );
    }
}
