//! Checker: [`ast::Model`] → [`Topology`].
//!
//! Resolves every name to an index, validates every number, fills in the
//! defaults (each kind's checks are in its module under
//! [`crate::elements`]), builds the topology graph
//! ([`Topology::connect`]) and finally asks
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
//! | freewheel `drag` | [`DEFAULT_FREEWHEEL_DRAG`](crate::topology::DEFAULT_FREEWHEEL_DRAG) = 0.5 N·m (at most half the capacity) |
//! | freewheel `stiffness` | [`DEFAULT_FREEWHEEL_STIFFNESS_PER_CAPACITY`](crate::topology::DEFAULT_FREEWHEEL_STIFFNESS_PER_CAPACITY) × capacity (the full capacity at 1 mrad of wind-up) |
//! | freewheel `damping` | critical for the sprag mode: d = 2·√(c·J), J the smaller inertia of its members (its member's against the housing) |
//! | freewheel torque band | [`Freewheel::default_band`](crate::topology::Freewheel::default_band): the overrun torque equals the drag to 10⁻⁴ |
//! | converter `speed_band` | [`DEFAULT_CONVERTER_SPEED_BAND`](crate::topology::DEFAULT_CONVERTER_SPEED_BAND) = 1 rad/s |
//!
//! The engine curve's speeds are converted from rpm to rad/s (× 2π/60) and
//! k = z_ring / z_sun.

use crate::ast::{self, Number, ident_name};
use crate::diagnostic::{Diagnostic, Diagnostics};
pub use crate::elements::clutch::{DEFAULT_MAX_PRESSURE, DEFAULT_VALVE_LAG};
pub use crate::elements::gear_set::DEFAULT_GEARSET_STIFFNESS;
pub use crate::elements::shaft::DEFAULT_SHAFT_RATIO;
use crate::topology::{GearData, GearSetData, LoadData, ShiftData, Topology};
use petgraph::graph::UnGraph;
use proc_macro2::Span;
use std::collections::{HashMap, HashSet};
use std::fmt::Display;
use syn::Ident;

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
pub(crate) enum NameKind {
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

pub(crate) struct Checker<'a> {
    pub(crate) model: &'a ast::Model,
    pub(crate) diags: Vec<Diagnostic>,
    /// Every declared name: its kind and where it was first declared.
    pub(crate) names: HashMap<String, (NameKind, Span)>,
    /// First declaration of each name, per kind, as an index into its list.
    pub(crate) members: HashMap<String, usize>,
    pub(crate) frictions: HashMap<String, usize>,
    pub(crate) shifts: HashMap<String, usize>,
    pub(crate) wheels: HashMap<String, usize>,
    /// Names declared more than once (a reference to one is ambiguous).
    pub(crate) duplicated: HashSet<String>,
    /// Items that an unknown name's "did you mean" suggestion names: the
    /// reference was probably meant for them.
    pub(crate) suggested: HashSet<(NameKind, String)>,
    /// Whether some member is connected to no element (a free degree of
    /// freedom in every gear, so per-gear DOF errors would only repeat it).
    pub(crate) unconnected_member: bool,
}

impl<'a> Checker<'a> {
    pub(crate) fn new(model: &'a ast::Model) -> Self {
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

    pub(crate) fn error(&mut self, span: Span, message: impl Into<String>) {
        self.diags.push(Diagnostic::new(span, message));
    }

    // -- names ---------------------------------------------------------------

    /// Registers every declared name; reports the second declaration of any
    /// name (in source order).
    pub(crate) fn namespace(&mut self) {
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
    pub(crate) fn resolve(&mut self, ident: &Ident, kind: NameKind) -> Option<usize> {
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

    pub(crate) fn positive(&mut self, n: Number, what: impl Display) -> bool {
        let ok = n.value > 0.0;
        if !ok {
            self.error(n.span, format!("{what} must be positive (got {})", n.value));
        }
        ok
    }

    pub(crate) fn non_negative(&mut self, n: Number, what: impl Display) -> bool {
        let ok = n.value >= 0.0;
        if !ok {
            self.error(
                n.span,
                format!("{what} must not be negative (got {})", n.value),
            );
        }
        ok
    }

    pub(crate) fn positive_integer(&mut self, n: Number, what: impl Display) -> bool {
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
    pub(crate) fn increasing(
        &mut self,
        curve: &[(Number, Number)],
        what: &str,
        unit: &str,
    ) -> bool {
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
    pub(crate) fn build(&mut self) -> Option<Topology> {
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

        let mut topology = Topology {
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
            graph: UnGraph::new_undirected(),
            member_nodes: Vec::new(),
        };
        topology.connect();
        Some(topology)
    }

    /// The model's name must give a Rust identifier for the generated model
    /// type and its module ([`crate::codegen::module_name`]): `model Type;`
    /// would generate `mod type`, which does not compile.
    pub(crate) fn model_name(&mut self) {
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

    /// Members that no element connects ([`crate::elements::Kind::connects`])
    /// (the error is left out for a member that an unknown member name's
    /// suggestion names; it is still a free degree of freedom).
    pub(crate) fn unused_members(&mut self) {
        let m = self.model;
        let used: HashSet<String> = (crate::elements::ALL.iter())
            .flat_map(|kind| kind.connects(m))
            .map(ident_name)
            .collect();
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

    /// At most one shift matrix; every gear names distinct, known elements.
    /// Gears that do not resolve are left out of the result (their errors
    /// are reported), so the rest can still be analysed.
    pub(crate) fn check_gears(&mut self) -> Vec<GearData> {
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
pub(crate) fn first_indices<'i>(names: impl Iterator<Item = &'i Ident>) -> HashMap<String, usize> {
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
