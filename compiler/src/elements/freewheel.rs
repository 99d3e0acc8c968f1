//! Freewheels (one-way clutches, sprags): a LuGre-type link in torque units,
//! T = c·z + d·ż, ż = ω_lock − c·|ω_lock|·z/g, whose saturation level g is
//! switched smoothly (tanh of c·z over a small torque band) between the
//! capacity when loaded in the locking direction and the drag when
//! overrunning. No command and no events; the statics decide in each gear
//! whether it carries ([`crate::analysis::freewheels`]).
//!
//! The kind's whole life is here, in pipeline order: the resolved data it
//! leaves in the [`crate::topology::Topology`], the keys and parser of its
//! declaration, its checks, its equations and handles, and (where it
//! constrains motion) its rigid rows. [`super`] is the list of kinds.

use crate::ast::{self, ident_name};
use crate::check::Checker;
use crate::equations::{AuditChannel, Builder, Equations, OutputKind, Section, StateKind};
use crate::parse::{Key, ModelParser, ValueKind, kw, opt, parse_from_to, parse_name, req};
use crate::symbolic::{Expr, Symbol};
use crate::topology::*;
use proc_macro2::Span;
use syn::parse::ParseStream;

// ---------------------------------------------------------------------------
// The resolved element (part of the [`crate::topology::Topology`])

/// A one-way clutch as a LuGre-type link without a clamp force: bristle
/// (sprag wind-up) state z, torque T = c·z + d·ż,
/// ż = ω_lock − c·|ω_lock|·z / g(c·z), whose saturation level g is the
/// capacity while the sprags are loaded in the locking direction (c·z > 0)
/// and the overrun drag while they are unloaded — switched smoothly over a
/// torque band, so the element is one smooth ODE in every state: locked it
/// is a stiff spring, overrunning it carries its drag torque. ω_lock is the
/// slip in the locking frame, [`Freewheel::lock`]·(ω_from − ω_to): positive
/// where the element locks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Freewheel {
    /// +1: it blocks backward rotation of `to` relative to `from` (the slip
    /// ω_from − ω_to may not be positive); −1: it blocks forward rotation.
    pub lock: f64,
    /// Capacity T_cap, N·m.
    pub capacity: f64,
    /// Overrun drag T_drag, N·m (> 0).
    pub drag: f64,
    /// Sprag stiffness c, N·m/rad.
    pub stiffness: f64,
    /// Sprag damping d, N·m·s/rad.
    pub damping: f64,
    /// Torque band T_b of the capacity switch, N·m.
    pub band: f64,
}

/// Default overrun drag of a freewheel, N·m.
pub const DEFAULT_FREEWHEEL_DRAG: f64 = 0.5;

/// Default sprag stiffness of a freewheel per N·m of capacity, 1/rad: the
/// full capacity at 1 mrad of wind-up.
pub const DEFAULT_FREEWHEEL_STIFFNESS_PER_CAPACITY: f64 = 1000.0;

impl Freewheel {
    /// The torque band of the capacity switch: the overrunning element's
    /// torque is T_drag + (T_cap − T_drag)·½(1 + tanh(−T_drag/T_b)) ≈
    /// T_drag·(1 + (T_cap/T_drag)·e^(−2·T_drag/T_b)); T_b = T_drag/(½·ln(10⁴·T_cap/T_drag))
    /// keeps the excess below 10⁻⁴·T_drag.
    pub fn default_band(capacity: f64, drag: f64) -> f64 {
        drag / (0.5 * (1e4 * capacity / drag).ln())
    }
}

// ---------------------------------------------------------------------------
// Syntax: the keys of its body and its parser

pub(crate) const FREEWHEEL_KEYS: &[Key] = &[
    req("capacity", ValueKind::Number),
    opt("locks", ValueKind::Name),
    opt("drag", ValueKind::Number),
    opt("stiffness", ValueKind::Number),
    opt("damping", ValueKind::Number),
];

impl ModelParser {
    /// `freewheel NAME on MEMBER { … }` or `freewheel NAME from MEMBER to MEMBER { … }`
    pub(crate) fn freewheel(
        &mut self,
        input: ParseStream,
        docs: Vec<String>,
        start: Span,
    ) -> syn::Result<()> {
        input.parse::<kw::freewheel>()?;
        let name = parse_name(input)?;
        let kind = if input.peek(kw::on) {
            input.parse::<kw::on>()?;
            ast::ShiftKind::Brake {
                on: parse_name(input)?,
            }
        } else {
            let (from, to) = parse_from_to(input)?;
            ast::ShiftKind::Clutch { from, to }
        };
        let owner = format!("freewheel `{}`", ast::ident_name(&name));
        let (f, span) = self.body(input, FREEWHEEL_KEYS, &owner, name.span(), start)?;
        let built = (|| {
            Some(ast::Freewheel {
                docs,
                name,
                kind,
                locks: f.name("locks"),
                capacity: f.number("capacity")?,
                drag: f.number("drag"),
                stiffness: f.number("stiffness"),
                damping: f.number("damping"),
                span,
            })
        })();
        self.freewheels.extend(built);
        Ok(())
    }
}

// ---------------------------------------------------------------------------
// Checks: names resolved, values validated, defaults filled in

impl Checker<'_> {
    /// A one-way clutch: capacity > 0, 0 < drag < capacity, locking
    /// direction `backward` or `forward`; default stiffness and a critically
    /// damped sprag mode against the lighter of its members.
    pub(crate) fn check_freewheel(
        &mut self,
        w: &ast::Freewheel,
        members: &[MemberData],
    ) -> Option<ShiftData> {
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
}

// ---------------------------------------------------------------------------
// Equations: its states, parameters, locals and handles

/// A freewheel's state, outputs and capacity.
#[derive(Clone, Copy, Debug)]
pub struct FreewheelHandles {
    /// State index of the sprag wind-up z.
    pub windup: usize,
    /// Local of the slip in the locking direction.
    pub slip: usize,
    /// Local of the torque limit g.
    pub limit: usize,
    /// Local of the torque (in the locking frame).
    pub torque: usize,
    /// Local of the power it absorbs, T·ω_lock.
    pub power: usize,
    /// Stiffness parameter.
    pub stiffness: usize,
    /// Capacity parameter.
    pub capacity: usize,
}

/// One-way clutches ([`crate::topology::Freewheel`]): a LuGre-type link in
/// torque units whose saturation level is the capacity while the sprags are
/// loaded in the locking direction and the overrun drag while they are not.
///
/// ω_lock = s·(ω_from − ω_to) (s = ±1, the locking direction),
/// g = T_drag + (T_cap − T_drag)·½·(1 + tanh(c·z/T_b)),
/// ż = ω_lock − c·|ω_lock|·z/g, T = c·z + d·ż, +s·T on `to`, −s·T on `from`.
///
/// Locked (ω_lock ≈ 0, −T_drag < T < T_cap) it is the spring–damper c, d;
/// slipping in the locking direction it carries T_cap (the sprags' limit);
/// overrunning (ω_lock < 0) z settles at −g/c and it carries −T_drag. There
/// is no switch in the structure: the same ODE in every state, smooth for
/// the Jacobian except where ω_lock = 0 (|·|, as in the clutches' LuGre
/// model, where the term it multiplies vanishes).
pub(crate) fn equations(b: &mut Builder, topo: &Topology) {
    for se in &topo.shift_elements {
        let Some(fw) = se.freewheel() else {
            continue;
        };
        let (z_i, z) = b.state(
            format!("z_{}", se.name),
            format!("z_{}", se.name),
            StateKind::FrictionState,
            "rad",
            format!("sprag wind-up of freewheel `{}`", se.name),
        );
        let c = b.param(
            format!("c_{}", se.name),
            fw.stiffness,
            "N·m/rad",
            format!("sprag stiffness of freewheel `{}`", se.name),
        );
        let d = b.param(
            format!("d_{}", se.name),
            fw.damping,
            "N·m·s/rad",
            format!("sprag damping of freewheel `{}`", se.name),
        );
        let cap = b.param(
            format!("T_cap_{}", se.name),
            fw.capacity,
            "N·m",
            format!("capacity of freewheel `{}`", se.name),
        );
        let od = b.param(
            format!("T_od_{}", se.name),
            fw.drag,
            "N·m",
            format!("overrun drag of freewheel `{}`", se.name),
        );
        let band = b.param(
            format!("T_band_{}", se.name),
            fw.band,
            "N·m",
            format!(
                "torque band of the capacity switch of freewheel `{}`",
                se.name
            ),
        );
        let w_to = b.omega[se.to];
        let rel = match se.from {
            Some(from) => b.g.sub(b.omega[from], w_to),
            None => b.g.neg(w_to),
        };
        let slip = if fw.lock > 0.0 { rel } else { b.g.neg(rel) };
        let slip = b.local(
            format!("slip_{}", se.name),
            slip,
            "rad/s",
            format!("slip of freewheel `{}` in its locking direction", se.name),
            Section::Friction,
        );
        let spring = b.g.mul(c, z);
        let x = b.g.div(spring, band);
        let th = b.g.tanh(x);
        let one = b.c(1.0);
        let half = b.c(0.5);
        let on = b.g.add(one, th);
        let on = b.g.mul(half, on);
        let span = b.g.sub(cap, od);
        let extra = b.g.mul(span, on);
        let limit = b.g.add(od, extra);
        let limit = b.local(
            format!("T_lim_{}", se.name),
            limit,
            "N·m",
            format!(
                "torque limit of freewheel `{}`: capacity when loaded, drag when overrunning",
                se.name
            ),
            Section::Friction,
        );
        let aslip = b.g.abs(slip);
        let rate = b.g.mul(c, aslip);
        let rate = b.g.div(rate, limit);
        let rz = b.g.mul(rate, z);
        let dz = b.g.sub(slip, rz);
        let dz = b.local(
            format!("dz_{}", se.name),
            dz,
            "rad/s",
            format!("sprag wind-up rate of freewheel `{}`", se.name),
            Section::Friction,
        );
        let dz_i = b.index_of(dz);
        b.locals[dz_i].kind = OutputKind::Other;
        b.derivatives[z_i] = Some(dz);
        let damper = b.g.mul(d, dz);
        let t = b.g.add(spring, damper);
        let t = b.local(
            format!("T_{}", se.name),
            t,
            "N·m",
            format!(
                "torque of freewheel `{}` (positive: carried in its locking direction)",
                se.name
            ),
            Section::Friction,
        );
        let ti = b.index_of(t);
        b.h.freewheels.push(FreewheelHandles {
            windup: z_i,
            slip: b.index_of(slip),
            limit: b.index_of(limit),
            torque: ti,
            // Filled in with the element powers.
            power: usize::MAX,
            stiffness: b.param_index(c),
            capacity: b.param_index(cap),
        });
        b.terms[se.to].push((fw.lock, ti));
        if let Some(from) = se.from {
            b.terms[from].push((-fw.lock, ti));
        }
    }
}

// ---------------------------------------------------------------------------
// Energy audit

/// The freewheels' terms of the energy audit: the power each dissipates,
/// in the clutches' channel.
pub(crate) fn audit_terms(eq: &mut Equations) -> Vec<(AuditChannel, Expr)> {
    let powers: Vec<usize> = eq.handles.freewheels.iter().map(|h| h.power).collect();
    (powers.into_iter())
        .map(|p| (AuditChannel::Clutches, eq.graph.symbol(Symbol::Local(p))))
        .collect()
}
