//! Gear sets: a three-element differential mechanism with a compliant
//! element, the paper's eq. (1) — the discrepancy Δω = n·ω, θ̇ = Δω,
//! T_comp = c·θ + d·Δω and the port torques T_port = −n_port·T_comp — with
//! optional meshing losses (the ring-to-sun torque ratio times η0^tanh(P/P_th),
//! power measured in the carrier's frame). Its rigid row n·ω = 0 is what the
//! kinematics and statics read.
//!
//! The kind's whole life is here, in pipeline order: the resolved data it
//! leaves in the [`crate::topology::Topology`], the keys and parser of its
//! declaration, its checks, its equations and handles, and (where it
//! constrains motion) its rigid rows. [`super`] is the list of kinds.

use crate::ast::{self, GearSetKind, ident_name};
use crate::check::{Checker, NameKind};
use crate::equations::{AuditChannel, Builder, Equations, Section, StateKind};
use crate::parse::{Key, ModelParser, ValueKind, kw, opt, parse_name, req};
use crate::symbolic::{Expr, Symbol};
use crate::topology::*;
use proc_macro2::Span;
use syn::ext::IdentExt;
use syn::parse::ParseStream;
use syn::{Ident, Token};

// ---------------------------------------------------------------------------
// The resolved element (part of the [`crate::topology::Topology`])

/// A gear set as a three-element differential mechanism with a compliant
/// element (eq. (1)).
#[derive(Clone, Debug)]
pub struct GearSetData {
    /// Name (`EG1`).
    pub name: String,
    /// Simple or double-pinion.
    pub kind: GearSetKind,
    /// The members carrying sun (a), carrier (b) and ring (c), in that order.
    pub ports: [MemberId; 3],
    /// Sun and ring tooth counts.
    pub teeth: (u32, u32),
    /// k = z_ring / z_sun.
    pub k: f64,
    /// Stiffness of the compliant element, N·m/rad.
    pub stiffness: f64,
    /// Damping of the compliant element, N·m·s/rad.
    pub damping: f64,
    /// Meshing losses, when the declaration gives an efficiency.
    pub losses: Option<MeshLosses>,
    /// Doc comments.
    pub docs: Vec<String>,
    /// Where it was declared.
    pub span: Span,
}

impl GearSetData {
    /// Coefficients n of the speed discrepancy Δω = n · (ω_a, ω_b, ω_c),
    /// normalised so that the compliant element's coefficient is −1.
    ///
    /// Simple set (eq. (1), carrier compliant): Δω = (ω_a + k·ω_c)/(k+1) − ω_b.
    /// Double-pinion set (ring compliant): Δω = (ω_a + (k−1)·ω_b)/k − ω_c,
    /// from the Willis relation (ω_a − ω_b)/(ω_c − ω_b) = +k.
    ///
    /// The set's torques on its members are T_port = −n_port · T_comp, with
    /// T_comp = c·∫Δω dt + d·Δω; for the simple set this is the paper's
    /// T_a = −T_b/(k+1), T_c = −T_b·k/(k+1). The set's net power
    /// ΣT·ω = −T_comp·Δω is what its spring stores and its damper dissipates.
    pub fn discrepancy_coefficients(&self) -> [f64; 3] {
        let k = self.k;
        match self.kind {
            GearSetKind::Simple => [1.0 / (k + 1.0), -1.0, k / (k + 1.0)],
            GearSetKind::DoublePinion => [1.0 / k, (k - 1.0) / k, -1.0],
        }
    }

    /// Torque coefficients n′ with meshing factor `e` in the sun–ring train:
    /// the set's torques are T_port = −n′_port · T_comp, with T_ring/T_sun
    /// = e · (n_ring/n_sun) (e = 1 lossless, η0 when the sun drives in the
    /// carrier's frame, 1/η0 when it is driven) and T_a + T_b + T_c = 0 (the
    /// set is massless and not held). With e = 1 these are
    /// [`Self::discrepancy_coefficients`].
    ///
    /// Simple (carrier compliant): [1/(1 + e·k), −1, e·k/(1 + e·k)].
    /// Double-pinion (ring compliant): [1/(e·k), 1 − 1/(e·k), −1].
    pub fn torque_coefficients(&self, e: f64) -> [f64; 3] {
        if e == 1.0 {
            return self.discrepancy_coefficients();
        }
        let k = self.k;
        match self.kind {
            GearSetKind::Simple => [1.0 / (1.0 + e * k), -1.0, e * k / (1.0 + e * k)],
            GearSetKind::DoublePinion => [1.0 / (e * k), 1.0 - 1.0 / (e * k), -1.0],
        }
    }

    /// Which port (0 = sun, 1 = carrier, 2 = ring) carries the compliance.
    pub fn compliant_port(&self) -> usize {
        match self.kind {
            GearSetKind::Simple => 1,
            GearSetKind::DoublePinion => 2,
        }
    }
}

/// A gear set's meshing losses: the basic efficiency η0 of its sun–ring train
/// with the carrier held, applied in the direction of the power that flows
/// through the train in the carrier's frame (η0 when the sun drives, 1/η0 when
/// it is driven), switched smoothly over a relative-power band P_th so the
/// Jacobian stays continuous — the paper's remedy for a lossless model
/// (meshing losses by an efficiency parameter), without events.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshLosses {
    /// Basic efficiency η0 ∈ (0, 1].
    pub efficiency: f64,
    /// Relative-power band P_th, W.
    pub band: f64,
}

/// Default relative-power band of the meshing-loss switch, W: small against
/// the kilowatts a loaded set passes, large enough that the switch is a
/// smooth function at the integrator's step sizes.
pub const DEFAULT_LOSS_BAND: f64 = 10.0;

// ---------------------------------------------------------------------------
// Syntax: the keys of its body and its parser

pub(crate) const GEARSET_KEYS: &[Key] = &[
    req("sun", ValueKind::Name),
    req("carrier", ValueKind::Name),
    req("ring", ValueKind::Name),
    req("teeth", ValueKind::Teeth),
    opt("stiffness", ValueKind::Number),
    opt("damping", ValueKind::Number),
    opt("efficiency", ValueKind::Number),
    opt("loss_band", ValueKind::Number),
];

impl ModelParser {
    /// `gearset NAME: simple|double_pinion { sun, carrier, ring, teeth, [stiffness], [damping] }`
    pub(crate) fn gearset(
        &mut self,
        input: ParseStream,
        docs: Vec<String>,
        start: Span,
    ) -> syn::Result<()> {
        input.parse::<kw::gearset>()?;
        let name = parse_name(input)?;
        input.parse::<Token![:]>()?;
        let kind_ident = Ident::parse_any(input)?;
        let kind = match kind_ident.to_string().as_str() {
            "simple" => Some(ast::GearSetKind::Simple),
            "double_pinion" => Some(ast::GearSetKind::DoublePinion),
            other => {
                self.push(
                    kind_ident.span(),
                    format!(
                        "unknown gear-set kind `{other}` (expected `simple` or `double_pinion`)"
                    ),
                );
                None
            }
        };
        let owner = format!("gear set `{}`", ast::ident_name(&name));
        let (f, span) = self.body(input, GEARSET_KEYS, &owner, name.span(), start)?;
        let built = (|| {
            let (teeth_sun, teeth_ring) = f.teeth("teeth")?;
            Some(ast::GearSet {
                docs,
                name,
                kind: kind?,
                sun: f.name("sun")?,
                carrier: f.name("carrier")?,
                ring: f.name("ring")?,
                teeth_sun,
                teeth_ring,
                stiffness: f.number("stiffness"),
                damping: f.number("damping"),
                efficiency: f.number("efficiency"),
                loss_band: f.number("loss_band"),
                span,
            })
        })();
        self.gearsets.extend(built);
        Ok(())
    }
}

// ---------------------------------------------------------------------------
// Checks: names resolved, values validated, defaults filled in

/// Default stiffness of a gear set's compliant element, N·m/rad.
pub const DEFAULT_GEARSET_STIFFNESS: f64 = 5e5;

impl Checker<'_> {
    pub(crate) fn check_gearset(
        &mut self,
        g: &ast::GearSet,
        members: &[MemberData],
    ) -> Option<GearSetData> {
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
}

// ---------------------------------------------------------------------------
// Equations: its states, parameters, locals and handles

/// A gear set's state, parameters and outputs.
#[derive(Clone, Copy, Debug)]
pub struct GearSetHandles {
    /// State index of the twist θ.
    pub twist: usize,
    /// Parameter indices of k, c and d.
    pub ratio: usize,
    /// Stiffness parameter.
    pub stiffness: usize,
    /// Damping parameter.
    pub damping: usize,
    /// Local of Δω.
    pub discrepancy: usize,
    /// Locals of the sun, carrier and ring torques.
    pub torques: [usize; 3],
    /// Locals of the sun, carrier and ring powers.
    pub powers: [usize; 3],
    /// Local of the meshing loss power, for a set with losses.
    pub mesh_loss: Option<usize>,
    /// Parameters η0 and P_th, for a set with losses.
    pub losses: Option<(usize, usize)>,
}

/// The short index the paper uses for a gear set's port torques: `EG2` → `2`
/// (so its torques are `T_a2`, `T_b2`, `T_c2`); other names are kept whole
/// (`T_a_front`).
pub fn gearset_suffix(name: &str) -> String {
    let digits: String = name
        .chars()
        .rev()
        .take_while(|c| c.is_ascii_digit())
        .collect();
    let prefix_len = name.len() - digits.len();
    if !digits.is_empty()
        && prefix_len > 0
        && name[..prefix_len].chars().all(|c| c.is_ascii_alphabetic())
    {
        digits.chars().rev().collect()
    } else {
        format!("_{name}")
    }
}

/// Eq. (1) for every gear set: discrepancy, compliant torque, port torques.
pub(crate) fn equations(b: &mut Builder, topo: &Topology) {
    for set in &topo.gearsets {
        let sfx = gearset_suffix(&set.name);
        let (theta_i, theta) = b.state(
            format!("theta_{}", set.name),
            format!("θ_{}", set.name),
            StateKind::GearSetTwist,
            "rad",
            format!("twist ∫Δω dt of the compliant element of `{}`", set.name),
        );
        let k = b.param(
            format!("k_{}", set.name),
            set.k,
            "1",
            format!("ring/sun tooth ratio of `{}`", set.name),
        );
        let c = b.param(
            format!("c_{}", set.name),
            set.stiffness,
            "N·m/rad",
            format!("stiffness of the compliant element of `{}`", set.name),
        );
        let d = b.param(
            format!("d_{}", set.name),
            set.damping,
            "N·m·s/rad",
            format!("damping of the compliant element of `{}`", set.name),
        );
        let one = b.c(1.0);
        let [wa, wb, wc] = set.ports.map(|m| b.omega[m]);
        // Symbolic discrepancy coefficients (see GearSetData::discrepancy_coefficients).
        let (n, comp) = match set.kind {
            crate::ast::GearSetKind::Simple => {
                let kp1 = b.g.add(k, one);
                let na = b.g.div(one, kp1);
                let nc = b.g.div(k, kp1);
                let nb = b.c(-1.0);
                ([na, nb, nc], 1usize)
            }
            crate::ast::GearSetKind::DoublePinion => {
                let na = b.g.div(one, k);
                let km1 = b.g.sub(k, one);
                let nb = b.g.div(km1, k);
                let nc = b.c(-1.0);
                ([na, nb, nc], 2usize)
            }
        };
        let ta = b.g.mul(n[0], wa);
        let tb = b.g.mul(n[1], wb);
        let tc = b.g.mul(n[2], wc);
        let dw = b.g.sum(&[ta, tb, tc]);
        let dw = b.local(
            format!("dw_{}", set.name),
            dw,
            "rad/s",
            format!("speed discrepancy Δω of `{}`, eq. (1)", set.name),
            Section::GearSets,
        );
        b.derivatives[theta_i] = Some(dw);
        let ct = b.g.mul(c, theta);
        let dd = b.g.mul(d, dw);
        let tcomp = b.g.add(ct, dd);
        let discrepancy = b.index_of(dw);
        let letters = ["a", "b", "c"];
        let comp_name = format!("T_{}{}", letters[comp], sfx);
        let tcomp = b.local(
            comp_name,
            tcomp,
            "N·m",
            format!("torque of the compliant element of `{}`", set.name),
            Section::GearSets,
        );
        // Torque coefficients: the discrepancy's, or with meshing losses the
        // lossy ones of GearSetData::torque_coefficients with a smooth factor
        // e = η0^tanh(P_rel/P_th) (P_rel: the power entering the set at its
        // sun in the carrier's frame, from the lossless sun torque
        // −n_a·T_comp; positive when the sun drives).
        let (coefficients, mesh) = match set.losses {
            None => (n, None),
            Some(losses) => {
                let eta = b.param(
                    format!("eta0_{}", set.name),
                    losses.efficiency,
                    "1",
                    format!(
                        "basic (stationary-carrier) meshing efficiency of `{}`",
                        set.name
                    ),
                );
                let band = b.param(
                    format!("P_th_{}", set.name),
                    losses.band,
                    "W",
                    format!(
                        "relative-power band of the meshing-loss switch of `{}`",
                        set.name
                    ),
                );
                let rel_speed = b.g.sub(wa, wb);
                let p = b.g.product(&[n[0], tcomp, rel_speed]);
                let p_rel = b.local(
                    format!("P_rel_{}", set.name),
                    p,
                    "W",
                    format!(
                        "power entering `{}` at its sun in the carrier's frame (lossless)",
                        set.name
                    ),
                    Section::GearSets,
                );
                let x = b.g.div(p_rel, band);
                let s = b.g.tanh(x);
                let ln_eta = b.g.ln(eta);
                let exponent = b.g.mul(s, ln_eta);
                let e = b.g.exp(exponent);
                let e = b.local(
                    format!("e_mesh_{}", set.name),
                    e,
                    "1",
                    format!(
                        "meshing factor of `{}`: η0 when its sun drives, 1/η0 when driven",
                        set.name
                    ),
                    Section::GearSets,
                );
                let ek = b.g.mul(e, k);
                let lossy = match set.kind {
                    crate::ast::GearSetKind::Simple => {
                        let den = b.g.add(one, ek);
                        let na = b.g.div(one, den);
                        let nc = b.g.div(ek, den);
                        [na, n[1], nc]
                    }
                    crate::ast::GearSetKind::DoublePinion => {
                        let na = b.g.div(one, ek);
                        let nb = b.g.sub(one, na);
                        [na, nb, n[2]]
                    }
                };
                let params = (b.param_index(eta), b.param_index(band));
                (lossy, Some(params))
            }
        };
        let mut torques = [0; 3];
        for port in 0..3 {
            let idx = if port == comp {
                b.index_of(tcomp)
            } else {
                let neg = b.g.neg(coefficients[port]);
                let t = b.g.mul(neg, tcomp);
                let what = ["sun", "carrier", "ring"][port];
                let l = b.local(
                    format!("T_{}{}", letters[port], sfx),
                    t,
                    "N·m",
                    format!("torque of `{}` on its {what} member", set.name),
                    Section::GearSets,
                );
                b.index_of(l)
            };
            torques[port] = idx;
            b.terms[set.ports[port]].push((1.0, idx));
            b.powered.push((idx, set.ports[port]));
        }
        // The loss: what the members put into the set, −ΣT·ω, less what its
        // spring stores and its damper takes, T_comp·Δω (the lossless set's
        // net power is exactly −T_comp·Δω).
        let mesh_loss = mesh.map(|_| {
            let omegas = [wa, wb, wc];
            let mut flows = Vec::with_capacity(4);
            for port in 0..3 {
                let t = b.g.symbol(Symbol::Local(torques[port]));
                flows.push(b.g.mul(t, omegas[port]));
            }
            flows.push(b.g.mul(tcomp, dw));
            let delivered = b.g.sum(&flows);
            let loss = b.g.neg(delivered);
            let l = b.local(
                format!("P_mesh_{}", set.name),
                loss,
                "W",
                format!("meshing loss power of `{}`", set.name),
                Section::GearSets,
            );
            b.index_of(l)
        });
        b.h.gear_sets.push(GearSetHandles {
            mesh_loss,
            losses: mesh,
            twist: theta_i,
            ratio: b.param_index(k),
            stiffness: b.param_index(c),
            damping: b.param_index(d),
            discrepancy,
            torques,
            // Filled in with the element powers.
            powers: [usize::MAX; 3],
        });
    }
}

// ---------------------------------------------------------------------------
// Rigid constraint rows (kinematics and statics)

/// The rigid constraint row n of gear set `g` over all members (eq. (1) with
/// Δω = 0).
pub(crate) fn gearset_row(topo: &Topology, g: usize) -> Vec<f64> {
    let mut row = vec![0.0; topo.members.len()];
    if let Some(set) = topo.gearsets.get(g) {
        for (&member, coefficient) in set.ports.iter().zip(set.discrepancy_coefficients()) {
            if let Some(x) = row.get_mut(member) {
                *x += coefficient;
            }
        }
    }
    row
}

// ---------------------------------------------------------------------------
// Energy audit

/// The gear sets' terms of the energy audit: the damper of the compliant
/// element, d·Δω² (eq. (1)), and, where declared, the meshing loss.
pub(crate) fn audit_terms(eq: &mut Equations) -> Vec<(AuditChannel, Expr)> {
    let sets = eq.handles.gear_sets.clone();
    let mut out = Vec::new();
    for set in &sets {
        let d = eq.graph.symbol(Symbol::Param(set.damping));
        let w = eq.graph.symbol(Symbol::Local(set.discrepancy));
        let w2 = eq.graph.powi(w, 2);
        out.push((AuditChannel::GearDampers, eq.graph.mul(d, w2)));
    }
    for set in &sets {
        if let Some(loss) = set.mesh_loss {
            out.push((
                AuditChannel::MeshLosses,
                eq.graph.symbol(Symbol::Local(loss)),
            ));
        }
    }
    out
}
