//! A generator of random, valid planetary transmissions for the property
//! tests of `tests/random_gearbox.rs` (issue 15): 2–5 simple or
//! double-pinion sets sharing members, 3–7 clutches and brakes, a gears
//! table of single-degree-of-freedom combinations, on a test rig or in a
//! vehicle, rendered as `.gear` text.
//!
//! The strategy draws a [`Raw`] description (small integers and flags, so
//! proptest shrinks it towards fewer sets, fewer elements, simple sets,
//! brakes and low indices) and [`build`]s a [`Gearbox`] from it. Topologies
//! are valid by construction: every gear set has three distinct members,
//! every member is on a set or a shift element, no clutch has both ends on
//! one member. The gears table is chosen with the compiler's kinematics
//! (`ratio_table` over every combination of the right size): that only
//! picks which combinations to test; the properties then check each gear's
//! ratio independently (by simulation, by the Willis equations written out
//! in the test, by statics).
#![allow(dead_code)]

use orrery::compiler::analysis::{ratio_table, statics};
use orrery::compiler::compile_str;
use orrery::compiler::topology::Topology;
use proptest::collection::vec;
use proptest::prelude::*;
use std::fmt::Write;

/// Full-load engine torque, N·m, the same at every speed (a flat curve makes
/// the static torque of a gear a fixed multiple of it).
pub const ENGINE_TORQUE: f64 = 60.0;
/// Highest engine speed of the curve, rpm (the torque is flat up to it).
pub const ENGINE_MAX_RPM: f64 = 10_000.0;
/// Gears whose ratio |ω_in/ω_out| lies outside this range are left out of the
/// table: a legitimate gearbox may have them, but a fixed-length simulation
/// from rest would spin one end either barely at all or beyond the engine's
/// curve, which tests the scenario, not the model.
pub const RATIO_RANGE: (f64, f64) = (0.2, 10.0);
/// Gears in which a shift element carries more than this many times the
/// input torque (statics) are left out: with [`ENGINE_TORQUE`] the element
/// would reach its declared capacity (μ 0.10 at rest, 20 bar on a
/// 0.01 m² piston less the 1000 N spring, 4–8 plates of radius 0.08–0.12 m:
/// ≥ 608 N·m ≈ 10 × 60 N·m) and slip, which is physics, not an error; 8
/// leaves at least a fifth of the capacity for the dynamic torques of a run
/// from rest.
pub const MAX_ELEMENT_TORQUE: f64 = 8.0;
/// Gears whose [`constraint_firmness`] is below this are not expected to
/// settle within 2 s, and `tests/random_gearbox.rs` leaves them out of its
/// two simulated checks (ratio, equilibrium torques); they stay in the
/// table for the Jacobian, energy and analytic statics. In such a gear sets
/// nearly repeat each other's constraint, so the small twist rates of their
/// compliances move internal members far off the rigid motion: a soft mode
/// (stiffness ≈ c·firmness²) that the default damping (critical for each
/// set's own mode, not for the coupled one) damps slowly. Shrunk cases with
/// firmness 0.015 and 0.051 swung ±0.5 % around the ratio at 20–30 Hz after
/// 0.5 s and were within 0.02 % and 0.001 % after 2 s; one with firmness
/// 0.031 was still 0.1004 % off after 1.8 s. As the firmness goes to 0 the
/// mode's decay time grows without bound. The shipped and fixture gearboxes
/// (nine-speed, Simpson, Lepelletier, ten-speed) have firmness ≥ 0.082 in
/// every gear.
pub const MIN_FIRMNESS: f64 = 0.06;
/// At most this many gears per gearbox (the simulations dominate the time).
pub const MAX_GEARS: usize = 4;

/// Planetary gear-set kind of the DSL.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SetKind {
    /// Sun, carrier, ring: ω_s + k·ω_r = (1 + k)·ω_c.
    Simple,
    /// Sun, carrier with pinion pairs, ring: ω_s − k·ω_r = (1 − k)·ω_c.
    DoublePinion,
}

/// One gear set: member indices of its sun, carrier and ring; tooth counts.
#[derive(Clone, Debug)]
pub struct GearSet {
    pub kind: SetKind,
    /// [sun, carrier, ring], indices into the members.
    pub ports: [usize; 3],
    pub sun_teeth: u32,
    pub ring_teeth: u32,
}

impl GearSet {
    /// k = z_ring / z_sun.
    pub fn k(&self) -> f64 {
        f64::from(self.ring_teeth) / f64::from(self.sun_teeth)
    }
}

/// A clutch (`from` a member) or brake (`from` the housing) onto `to`.
#[derive(Clone, Debug)]
pub struct Element {
    pub from: Option<usize>,
    pub to: usize,
    pub plates: u32,
    pub radius: f64,
}

/// What the output drives.
#[derive(Clone, Debug, PartialEq)]
pub enum Load {
    /// A viscous rig load on the output member, N·m·s/rad.
    Rig { viscous: f64 },
    /// Two compliant prop shafts to the axles of a vehicle of this mass, kg.
    Vehicle { mass: f64 },
}

/// A gear of the table: engaged elements and the kinematic ratio the
/// generator found for it.
#[derive(Clone, Debug)]
pub struct Gear {
    pub name: String,
    pub elements: Vec<usize>,
    pub ratio: f64,
    /// [`constraint_firmness`] of the gear.
    pub firmness: f64,
}

/// A generated gearbox. Member 0 is the input `inp`, member 1 the output
/// `out`, the others `m2`, `m3`, ….
#[derive(Clone, Debug)]
pub struct Gearbox {
    pub inertias: Vec<f64>,
    pub sets: Vec<GearSet>,
    pub elements: Vec<Element>,
    pub load: Load,
    pub gears: Vec<Gear>,
    /// Seed of the random states the Jacobian property evaluates at.
    pub state_seed: u64,
}

/// Member name.
pub fn member_name(m: usize) -> String {
    match m {
        0 => "inp".into(),
        1 => "out".into(),
        _ => format!("m{m}"),
    }
}

impl Gearbox {
    /// Shift element name: `C3` for a clutch, `B3` for a brake (numbered in
    /// declaration order, so every name is unique).
    pub fn element_name(&self, e: usize) -> String {
        let kind = if self.elements[e].from.is_some() {
            'C'
        } else {
            'B'
        };
        format!("{kind}{}", e + 1)
    }

    /// The same gearbox on a rig with viscous load `d`.
    pub fn with_rig_load(&self, d: f64) -> Gearbox {
        Gearbox {
            load: Load::Rig { viscous: d },
            ..self.clone()
        }
    }

    /// The `.gear` text with the gears table.
    pub fn render(&self) -> String {
        self.render_text(true)
    }

    /// The `.gear` text; without `gears` the table is left out (the
    /// generator compiles that to find the single-DOF combinations).
    pub fn render_text(&self, gears: bool) -> String {
        let mut s = String::new();
        let w = &mut s;
        let _ = writeln!(w, "/// A random gearbox of tests/random_gearbox.rs.");
        let _ = writeln!(w, "pub model Random;\n");
        for (m, j) in self.inertias.iter().enumerate() {
            let role = match m {
                0 => "input ",
                1 => "output ",
                _ => "",
            };
            let _ = writeln!(w, "{role}member {} {{ inertia: {j} }}", member_name(m));
        }
        for (i, set) in self.sets.iter().enumerate() {
            let kind = match set.kind {
                SetKind::Simple => "simple",
                SetKind::DoublePinion => "double_pinion",
            };
            let [a, b, c] = set.ports.map(member_name);
            let _ = writeln!(
                w,
                "gearset G{}: {kind} {{ sun: {a}, carrier: {b}, ring: {c}, teeth: {} / {} }}",
                i + 1,
                set.sun_teeth,
                set.ring_teeth
            );
        }
        let _ = writeln!(
            w,
            "friction wet {{ curve: [0 => 0.10, 2 => 0.12, 20 => 0.125, 200 => 0.12], sigma0: 3000 }}"
        );
        for (e, el) in self.elements.iter().enumerate() {
            let name = self.element_name(e);
            let ends = match el.from {
                Some(f) => format!(
                    "clutch {name} from {} to {}",
                    member_name(f),
                    member_name(el.to)
                ),
                None => format!("brake {name} on {}", member_name(el.to)),
            };
            let _ = writeln!(
                w,
                "{ends} {{ friction: wet, plates: {}, radius: {}, piston: 0.01, spring: 1000 }}",
                el.plates, el.radius
            );
        }
        let _ = writeln!(
            w,
            "engine on inp {{ torque: [0 => {ENGINE_TORQUE}, {ENGINE_MAX_RPM} => {ENGINE_TORQUE}] }}"
        );
        match &self.load {
            Load::Rig { viscous } => {
                let _ = writeln!(w, "load rig on out {{ viscous: {viscous} }}");
            }
            Load::Vehicle { mass } => {
                for (shaft, wheel) in [("shaft_1", "front"), ("shaft_2", "rear")] {
                    let _ = writeln!(
                        w,
                        "shaft {shaft} from out to {wheel} {{ stiffness: 1e4, damping: 50, ratio: 3.07 }}"
                    );
                }
                for wheel in ["front", "rear"] {
                    let _ = writeln!(
                        w,
                        "wheel {wheel} {{ inertia: 3.0, radius: 0.37, rolling: 0.012, tire: {{ b: 14, c: 1.65, d: 1.0, e: 0, v_min: 0.5 }} }}"
                    );
                }
                let _ = writeln!(
                    w,
                    "vehicle vehicle {{ mass: {mass}, wheelbase: 3.3, cg_to_front: 1.6, cg_height: 0.65, drag: 0.5 * 1.2 * 0.35 * 2.8, front: front, rear: rear }}"
                );
            }
        }
        if gears && !self.gears.is_empty() {
            let _ = writeln!(w, "gears {{");
            for g in &self.gears {
                let names: Vec<String> = g.elements.iter().map(|&e| self.element_name(e)).collect();
                let _ = writeln!(w, "    {}: {},", g.name, names.join(" "));
            }
            let _ = writeln!(w, "}}");
        }
        s
    }
}

/// Raw draw of one gear set.
#[derive(Clone, Debug)]
pub struct RawSet {
    double: bool,
    sun_teeth: u32,
    /// k in tenths.
    k_tenths: u32,
    ports: [u32; 3],
}

/// Raw draw of one shift element.
#[derive(Clone, Debug)]
pub struct RawElement {
    clutch: bool,
    from: u32,
    to: u32,
    plates: u32,
    radius_mm: u32,
}

/// Raw draw of a gearbox (what proptest shrinks).
#[derive(Clone, Debug)]
pub struct Raw {
    /// Elements engaged per gear (members = sets + 1 + this).
    engaged: usize,
    sets: Vec<RawSet>,
    elements: Vec<RawElement>,
    /// Inertias in g·m² (one per possible member).
    inertias: Vec<u32>,
    vehicle: bool,
    /// Viscous load (0.1 N·m·s/rad units) or vehicle mass (100 kg units).
    load: u32,
    state_seed: u64,
}

fn raw_set() -> impl Strategy<Value = RawSet> {
    (
        any::<bool>(),
        20u32..=48,
        15u32..=35,
        [0u32..64, 0u32..64, 0u32..64],
    )
        .prop_map(|(double, sun_teeth, k_tenths, ports)| RawSet {
            double,
            sun_teeth,
            k_tenths,
            ports,
        })
}

fn raw_element() -> impl Strategy<Value = RawElement> {
    (any::<bool>(), 0u32..64, 0u32..64, 4u32..=8, 80u32..=120).prop_map(
        |(clutch, from, to, plates, radius_mm)| RawElement {
            clutch,
            from,
            to,
            plates,
            radius_mm,
        },
    )
}

fn raw() -> impl Strategy<Value = Raw> {
    (
        1usize..=3,
        vec(raw_set(), 2..=5),
        vec(raw_element(), 3..=7),
        vec(5u32..=50, 9),
        prop::bool::weighted(0.25),
        0u32..20,
        any::<u64>(),
    )
        .prop_map(
            |(engaged, sets, elements, inertias, vehicle, load, state_seed)| Raw {
                engaged,
                sets,
                elements,
                inertias,
                vehicle,
                load,
                state_seed,
            },
        )
}

/// A generated case: the gearbox, or why the generator's own construction
/// did not compile (which the properties report as a failure with the text:
/// the construction is meant to be valid).
#[derive(Clone, Debug)]
pub enum Case {
    Valid(Gearbox),
    /// Text and rendered diagnostics.
    Invalid(String, String),
}

impl Case {
    /// The gearbox's `.gear` text.
    pub fn text(&self) -> String {
        match self {
            Case::Valid(g) => g.render(),
            Case::Invalid(text, _) => text.clone(),
        }
    }
}

/// The strategy: valid gearboxes with at least one gear in the table.
/// Draws without a usable gear (no single-DOF combination in range) are
/// rejected and drawn again.
pub fn strategy() -> impl Strategy<Value = Case> {
    raw().prop_filter_map("no usable single-DOF gear", build)
}

/// Builds the gearbox of a raw draw; `None` if it has no usable gear.
pub fn build(raw: Raw) -> Option<Case> {
    let g = raw.sets.len();
    let n = g + 1 + raw.engaged;
    let mut on_set = vec![false; n];
    let mut sets = Vec::with_capacity(g);
    for rs in &raw.sets {
        let mut ports = [usize::MAX; 3];
        for slot in 0..3 {
            let free: Vec<usize> = (0..n).filter(|m| !ports.contains(m)).collect();
            let r = rs.ports[slot] as usize;
            // Residue 0 puts an unused member on the set (what shrinking
            // tends to), so members get covered; otherwise any free one,
            // which is how members come to be shared between sets.
            let unused = free.iter().copied().find(|&m| !on_set[m]);
            let m = match unused {
                Some(u) if r.is_multiple_of(3) => u,
                _ => free[(r / 3) % free.len()],
            };
            ports[slot] = m;
            on_set[m] = true;
        }
        let sun_teeth = rs.sun_teeth;
        let ring_teeth = (f64::from(sun_teeth) * f64::from(rs.k_tenths) / 10.0).round() as u32;
        sets.push(GearSet {
            kind: if rs.double {
                SetKind::DoublePinion
            } else {
                SetKind::Simple
            },
            ports,
            sun_teeth,
            ring_teeth,
        });
    }
    // Members on no set (the input of a Simpson box, say) are attached by
    // clutches, the first elements in order.
    let uncovered: Vec<usize> = (0..n).filter(|&m| !on_set[m]).collect();
    if uncovered.len() > raw.elements.len() {
        return None;
    }
    let mut elements = Vec::with_capacity(raw.elements.len());
    for (i, re) in raw.elements.iter().enumerate() {
        let (clutch, to) = match uncovered.get(i) {
            Some(&u) => (true, u),
            None => (re.clutch, re.to as usize % n),
        };
        let from = clutch.then(|| {
            let f = re.from as usize % n;
            if f == to { (to + 1) % n } else { f }
        });
        elements.push(Element {
            from,
            to,
            plates: re.plates,
            radius: f64::from(re.radius_mm) / 1000.0,
        });
    }
    let inertias: Vec<f64> = (0..n)
        .map(|m| {
            // In g·m², integers, so that the text shows short decimals.
            let j = raw.inertias[m];
            let grams = match m {
                // The input carries the engine's inertia, a rig output its
                // flywheel.
                0 => 50 + 2 * j,
                1 if !raw.vehicle => 50 + 10 * j,
                _ => j,
            };
            f64::from(grams) / 1000.0
        })
        .collect();
    let load = if raw.vehicle {
        Load::Vehicle {
            mass: 1000.0 + 100.0 * f64::from(raw.load),
        }
    } else {
        Load::Rig {
            viscous: f64::from(1 + raw.load) / 10.0,
        }
    };
    let mut gearbox = Gearbox {
        inertias,
        sets,
        elements,
        load,
        gears: Vec::new(),
        state_seed: raw.state_seed,
    };
    let text = gearbox.render_text(false);
    let compiled = match compile_str(&text) {
        Ok(c) => c,
        Err(d) => {
            let rendered = d.render("random.gear", &text);
            return Some(Case::Invalid(text, rendered));
        }
    };
    let topo = &compiled.topology;
    let mut candidates: Vec<(Vec<usize>, f64, f64)> = Vec::new();
    for row in ratio_table(topo, true) {
        let Some(ratio) = row.ratio.filter(|r| r.is_finite()) else {
            continue;
        };
        if !(RATIO_RANGE.0..=RATIO_RANGE.1).contains(&ratio.abs()) {
            continue;
        }
        let elements: Vec<usize> = row
            .elements
            .iter()
            .filter_map(|name| topo.shift_elements.iter().position(|s| s.name == *name))
            .collect();
        // A gear whose static equilibrium is not unique (gear sets that
        // repeat each other's constraint share the torque by their
        // stiffness) has no statics to compare with; it is left out.
        let Some(st) = statics(topo, &elements) else {
            continue;
        };
        if st
            .shift_torques
            .iter()
            .any(|t| t.1.abs() > MAX_ELEMENT_TORQUE)
        {
            continue;
        }
        let firmness = constraint_firmness(topo, &elements);
        candidates.push((elements, ratio, firmness));
    }
    if candidates.is_empty() {
        return None;
    }
    // At most MAX_GEARS, spread over the range of ratios.
    candidates.sort_by(|a, b| b.1.total_cmp(&a.1));
    let picked: Vec<(Vec<usize>, f64, f64)> = if candidates.len() <= MAX_GEARS {
        candidates
    } else {
        (0..MAX_GEARS)
            .map(|i| candidates[i * (candidates.len() - 1) / (MAX_GEARS - 1)].clone())
            .collect()
    };
    let (mut forward, mut reverse) = (0, 0);
    gearbox.gears = picked
        .into_iter()
        .map(|(elements, ratio, firmness)| {
            let name = if ratio > 0.0 {
                forward += 1;
                forward.to_string()
            } else {
                reverse += 1;
                if reverse == 1 {
                    "R".to_string()
                } else {
                    format!("R{reverse}")
                }
            };
            Gear {
                name,
                elements,
                ratio,
                firmness,
            }
        })
        .collect();
    Some(Case::Valid(gearbox))
}

/// How firmly the gear sets and the engaged elements `engaged` hold every
/// member to the gear's rigid motion: the smallest non-zero singular value
/// of the constraint matrix whose rows are each set's speed discrepancy
/// Δω = n·ω (the twist rate its compliance reacts to,
/// `GearSetData::discrepancy_coefficients`) and each engaged element's slip
/// ω_from − ω_to. Its inverse bounds how far from the rigid motion a member
/// can turn per rad/s of twist rate.
pub fn constraint_firmness(topo: &Topology, engaged: &[usize]) -> f64 {
    let n = topo.members.len();
    let mut rows: Vec<Vec<f64>> = Vec::new();
    for set in &topo.gearsets {
        let mut row = vec![0.0; n];
        for (&m, c) in set.ports.iter().zip(set.discrepancy_coefficients()) {
            row[m] += c;
        }
        rows.push(row);
    }
    for &e in engaged {
        let el = &topo.shift_elements[e];
        let mut row = vec![0.0; n];
        if let Some(f) = el.from {
            row[f] += 1.0;
        }
        row[el.to] -= 1.0;
        rows.push(row);
    }
    let a = nalgebra::DMatrix::from_fn(rows.len(), n, |i, j| rows[i][j]);
    let mut sv: Vec<f64> = a.singular_values().iter().copied().collect();
    sv.sort_by(|x, y| y.total_cmp(x));
    // One degree of freedom: rank n − 1, the (n − 1)-th largest is the
    // smallest that must not vanish.
    sv.get(n.saturating_sub(2)).copied().unwrap_or(0.0)
}
