//! Compliant shafts from a member to a wheel through a final drive: twist φ,
//! φ̇ = ω_from − u0·ω_wheel, T = c·φ + d·φ̇, u0·T driving the wheel.
//!
//! The kind's whole life is here, in pipeline order: the resolved data it
//! leaves in the [`crate::topology::Topology`], the keys and parser of its
//! declaration, its checks, its equations and handles, and (where it
//! constrains motion) its rigid rows. [`super`] is the list of kinds.

use crate::ast::{self, ident_name};
use crate::check::{Checker, NameKind};
use crate::equations::{AuditChannel, Builder, Equations, Section, StateKind};
use crate::parse::{Key, ModelParser, ValueKind, kw, opt, parse_from_to, parse_name, req};
use crate::symbolic::{Expr, Symbol};
use crate::topology::*;
use proc_macro2::Span;
use std::collections::HashMap;
use syn::parse::ParseStream;

// ---------------------------------------------------------------------------
// The resolved element (part of the [`crate::topology::Topology`])

/// A compliant shaft with final drive from a member to a wheel.
#[derive(Clone, Debug)]
pub struct ShaftData {
    /// Name (`shaft_1`).
    pub name: String,
    /// Driving member.
    pub from: MemberId,
    /// Index into [`Topology::wheels`].
    pub to: usize,
    /// c_s, N·m/rad.
    pub stiffness: f64,
    /// d_s, N·m·s/rad.
    pub damping: f64,
    /// Final-drive ratio u0.
    pub ratio: f64,
}

// ---------------------------------------------------------------------------
// Syntax: the keys of its body and its parser

pub(crate) const SHAFT_KEYS: &[Key] = &[
    req("stiffness", ValueKind::Number),
    req("damping", ValueKind::Number),
    opt("ratio", ValueKind::Number),
];

impl ModelParser {
    /// `shaft NAME from MEMBER to WHEEL { stiffness, damping, [ratio] }`
    pub(crate) fn shaft(
        &mut self,
        input: ParseStream,
        docs: Vec<String>,
        start: Span,
    ) -> syn::Result<()> {
        input.parse::<kw::shaft>()?;
        let name = parse_name(input)?;
        let (from, to) = parse_from_to(input)?;
        let owner = format!("shaft `{}`", ast::ident_name(&name));
        let (f, span) = self.body(input, SHAFT_KEYS, &owner, name.span(), start)?;
        let built = (|| {
            Some(ast::Shaft {
                docs,
                name,
                from,
                to,
                stiffness: f.number("stiffness")?,
                damping: f.number("damping")?,
                ratio: f.number("ratio"),
                span,
            })
        })();
        self.shafts.extend(built);
        Ok(())
    }
}

// ---------------------------------------------------------------------------
// Checks: names resolved, values validated, defaults filled in

/// Default final-drive ratio of a shaft.
pub const DEFAULT_SHAFT_RATIO: f64 = 1.0;

impl Checker<'_> {
    /// Shafts go from a member to a wheel; every wheel is driven by exactly one.
    pub(crate) fn check_shafts(&mut self) -> Vec<ShaftData> {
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
}

// ---------------------------------------------------------------------------
// Equations: its states, parameters, locals and handles

/// A shaft's state, parameters and torque.
#[derive(Clone, Copy, Debug)]
pub struct ShaftHandles {
    /// State index of the twist φ.
    pub twist: usize,
    /// Stiffness parameter.
    pub stiffness: usize,
    /// Final-drive ratio parameter.
    pub ratio: usize,
    /// Local of the shaft torque.
    pub torque: usize,
    /// Damping parameter.
    pub damping: usize,
    /// Local of the twist rate φ̇.
    pub twist_rate: usize,
}

/// Compliant shafts with their final drives, eq. (3): the torque each puts
/// on its wheel (as (u0, T_shaft) per wheel).
pub(crate) fn equations(
    b: &mut Builder,
    topo: &Topology,
    wheels: &[(usize, Expr)],
) -> Vec<Vec<(Expr, Expr)>> {
    let mut wheel_drive: Vec<Vec<(Expr, Expr)>> = vec![Vec::new(); topo.wheels.len()];
    for shaft in &topo.shafts {
        let (phi_i, phi) = b.state(
            format!("phi_{}", shaft.name),
            format!("φ_{}", shaft.name),
            StateKind::ShaftTwist,
            "rad",
            format!("twist of shaft `{}`", shaft.name),
        );
        let c = b.param(
            format!("c_{}", shaft.name),
            shaft.stiffness,
            "N·m/rad",
            format!("stiffness of shaft `{}`", shaft.name),
        );
        let d = b.param(
            format!("d_{}", shaft.name),
            shaft.damping,
            "N·m·s/rad",
            format!("damping of shaft `{}`", shaft.name),
        );
        let u0 = b.param(
            format!("u0_{}", shaft.name),
            shaft.ratio,
            "1",
            format!("final-drive ratio behind shaft `{}`", shaft.name),
        );
        let uw = b.g.mul(u0, wheels[shaft.to].1);
        let dphi = b.g.sub(b.omega[shaft.from], uw);
        let dphi = b.local(
            format!("dphi_{}", shaft.name),
            dphi,
            "rad/s",
            format!("twist rate of shaft `{}`", shaft.name),
            Section::LoadSide,
        );
        b.derivatives[phi_i] = Some(dphi);
        let cp = b.g.mul(c, phi);
        let dd = b.g.mul(d, dphi);
        let t = b.g.add(cp, dd);
        let t = b.local(
            format!("T_{}", shaft.name),
            t,
            "N·m",
            format!("torque in shaft `{}`", shaft.name),
            Section::LoadSide,
        );
        let li = b.index_of(t);
        b.h.shafts.push(ShaftHandles {
            twist: phi_i,
            stiffness: b.param_index(c),
            ratio: b.param_index(u0),
            torque: li,
            damping: b.param_index(d),
            twist_rate: b.index_of(dphi),
        });
        b.terms[shaft.from].push((-1.0, li));
        b.powered.push((li, shaft.from));
        wheel_drive[shaft.to].push((u0, t));
    }
    wheel_drive
}

// ---------------------------------------------------------------------------
// Energy audit

/// The shafts' terms of the energy audit: the damper, d·φ̇².
pub(crate) fn audit_terms(eq: &mut Equations) -> Vec<(AuditChannel, Expr)> {
    let shafts = eq.handles.shafts.clone();
    let mut out = Vec::new();
    for shaft in &shafts {
        let d = eq.graph.symbol(Symbol::Param(shaft.damping));
        let w = eq.graph.symbol(Symbol::Local(shaft.twist_rate));
        let w2 = eq.graph.powi(w, 2);
        out.push((AuditChannel::ShaftDampers, eq.graph.mul(d, w2)));
    }
    out
}
