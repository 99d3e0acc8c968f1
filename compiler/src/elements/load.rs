//! Viscous loads −d·ω on a member (a test rig's brake, a pump), and the
//! viscous-torque builder that a member's bearing drag shares.
//!
//! The kind's whole life is here, in pipeline order: the resolved data it
//! leaves in the [`crate::topology::Topology`], the keys and parser of its
//! declaration, its checks, its equations and handles, and (where it
//! constrains motion) its rigid rows. [`super`] is the list of kinds.

use crate::ast::{self, ident_name};
use crate::check::{Checker, NameKind};
use crate::equations::{AuditChannel, Builder, Equations, Section};
use crate::parse::{Key, ModelParser, ValueKind, kw, parse_name, req};
use crate::symbolic::{Expr, Symbol};
use crate::topology::*;
use proc_macro2::Span;
use syn::parse::ParseStream;

// ---------------------------------------------------------------------------
// The resolved element (part of the [`crate::topology::Topology`])

/// A viscous load −d·ω on a member.
#[derive(Clone, Debug)]
pub struct LoadData {
    /// Name.
    pub name: String,
    /// The braked member.
    pub member: MemberId,
    /// d, N·m·s/rad.
    pub viscous: f64,
}

// ---------------------------------------------------------------------------
// Syntax: the keys of its body and its parser

pub(crate) const LOAD_KEYS: &[Key] = &[req("viscous", ValueKind::Number)];

impl ModelParser {
    /// `load NAME on MEMBER { viscous }`
    pub(crate) fn load(
        &mut self,
        input: ParseStream,
        docs: Vec<String>,
        start: Span,
    ) -> syn::Result<()> {
        input.parse::<kw::load>()?;
        let name = parse_name(input)?;
        input.parse::<kw::on>()?;
        let member = parse_name(input)?;
        let owner = format!("load `{}`", ast::ident_name(&name));
        let (f, span) = self.body(input, LOAD_KEYS, &owner, name.span(), start)?;
        if let Some(viscous) = f.number("viscous") {
            self.loads.push(ast::Load {
                docs,
                name,
                member,
                viscous,
                span,
            });
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------
// Checks: names resolved, values validated, defaults filled in

impl Checker<'_> {
    pub(crate) fn check_load(&mut self, l: &ast::Load) -> Option<LoadData> {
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
}

// ---------------------------------------------------------------------------
// Equations: its states, parameters, locals and handles

/// A viscous load's parameter and output.
#[derive(Clone, Copy, Debug)]
pub struct LoadHandles {
    /// Parameter index of d.
    pub viscous: usize,
    /// Local of the torque it takes.
    pub torque: usize,
    /// Local of the power it takes (filled in with the element powers).
    pub power: usize,
}

/// Viscous loads −d·ω.
pub(crate) fn equations(b: &mut Builder, topo: &Topology) {
    for load in &topo.loads {
        let h = viscous(
            b,
            load.member,
            &load.name,
            load.viscous,
            format!("viscous coefficient of load `{}`", load.name),
            format!("torque taken by load `{}`", load.name),
        );
        b.h.loads.push(h);
    }
}

/// A viscous torque −d·ω on `member`: parameter `d_<name>`, local
/// `T_<name>`, its power filled in with the element powers.
pub(crate) fn viscous(
    b: &mut Builder,
    member: MemberId,
    name: &str,
    value: f64,
    param_doc: String,
    torque_doc: String,
) -> LoadHandles {
    let d = b.param(format!("d_{name}"), value, "N·m·s/rad", param_doc);
    let t = b.g.mul(d, b.omega[member]);
    let t = b.local(format!("T_{name}"), t, "N·m", torque_doc, Section::LoadSide);
    let li = b.index_of(t);
    b.terms[member].push((-1.0, li));
    b.powered.push((li, member));
    LoadHandles {
        viscous: b.param_index(d),
        torque: li,
        power: usize::MAX,
    }
}

// ---------------------------------------------------------------------------
// Energy audit

/// The loads' terms of the energy audit, and the members' bearing drag (a
/// viscous load the member owns, built with the loads): the power T·ω each
/// takes.
pub(crate) fn audit_terms(eq: &mut Equations) -> Vec<(AuditChannel, Expr)> {
    let powers: Vec<usize> = (eq.handles.loads.iter().chain(&eq.handles.bearings))
        .map(|h| h.power)
        .collect();
    (powers.into_iter())
        .map(|p| (AuditChannel::Loads, eq.graph.symbol(Symbol::Local(p))))
        .collect()
}
