//! Members: the rotating bodies (shafts, drums, carriers) whose speeds are
//! the first states of system (2), J·ω̇ = ΣT. A `fixed member` is bolted to
//! the housing: ground in every gear (a constraint row), its speed the
//! constant 0 in the equations, the housing's torque on it an output. The
//! optional `bearing` key is a viscous drag −d·ω to the housing.
//!
//! The kind's whole life is here, in pipeline order: the resolved data it
//! leaves in the [`crate::topology::Topology`], the keys and parser of its
//! declaration, its checks, its equations and handles, and (where it
//! constrains motion) its rigid rows. [`super`] is the list of kinds.

use super::load::viscous;
use crate::ast::{self, MemberRole, ident_name};
use crate::check::Checker;
use crate::equations::{Builder, StateKind};
use crate::parse::{Key, ModelParser, ValueKind, kw, opt, parse_name, req};
use crate::topology::*;
use proc_macro2::Span;
use syn::Token;
use syn::parse::ParseStream;

// ---------------------------------------------------------------------------
// The resolved element (part of the [`crate::topology::Topology`])

/// A rotating member: one speed state and one balance J·ω̇ = ΣT.
#[derive(Clone, Debug)]
pub struct MemberData {
    /// Name without raw prefix (`in`, `b2`, …).
    pub name: String,
    /// Input, output or internal.
    pub role: MemberRole,
    /// Inertia J, kg·m².
    pub inertia: f64,
    /// Viscous bearing drag d to the housing (−d·ω on the member),
    /// N·m·s/rad, if declared.
    pub bearing: Option<f64>,
    /// Doc comments.
    pub docs: Vec<String>,
    /// Where it was declared.
    pub span: Span,
}

// ---------------------------------------------------------------------------
// Syntax: the keys of its body and its parser

pub(crate) const MEMBER_KEYS: &[Key] = &[
    req("inertia", ValueKind::Number),
    opt("bearing", ValueKind::Number),
];

pub(crate) const FIXED_MEMBER_KEYS: &[Key] = &[];

impl ModelParser {
    /// `[input|output] member NAME { inertia }` or `fixed member NAME;`
    pub(crate) fn member(
        &mut self,
        input: ParseStream,
        docs: Vec<String>,
        start: Span,
    ) -> syn::Result<()> {
        let role = if input.peek(kw::input) {
            input.parse::<kw::input>()?;
            ast::MemberRole::Input
        } else if input.peek(kw::output) {
            input.parse::<kw::output>()?;
            ast::MemberRole::Output
        } else if input.peek(kw::fixed) {
            input.parse::<kw::fixed>()?;
            ast::MemberRole::Fixed
        } else {
            ast::MemberRole::Internal
        };
        input.parse::<kw::member>()?;
        let name = parse_name(input)?;
        if role == ast::MemberRole::Fixed {
            let owner = format!("fixed member `{}`", ast::ident_name(&name));
            // A held member has no keys; a body is read only to name what in
            // it is not allowed (`inertia` of a member that never turns).
            if input.peek(syn::token::Brace) {
                self.body(input, FIXED_MEMBER_KEYS, &owner, name.span(), start)?;
            } else {
                input.parse::<Token![;]>()?;
            }
            self.members.push(ast::Member {
                docs,
                name,
                role,
                inertia: None,
                bearing: None,
            });
            return Ok(());
        }
        let owner = format!("member `{}`", ast::ident_name(&name));
        let (f, _) = self.body(input, MEMBER_KEYS, &owner, name.span(), start)?;
        if let Some(inertia) = f.number("inertia") {
            self.members.push(ast::Member {
                docs,
                name,
                role,
                inertia: Some(inertia),
                bearing: f.number("bearing"),
            });
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------
// Checks: names resolved, values validated, defaults filled in

impl Checker<'_> {
    /// Whether member `m` (an index into the declaration's members) is a
    /// `fixed member`.
    pub(crate) fn is_fixed(&self, m: usize) -> bool {
        self.model
            .members
            .get(m)
            .is_some_and(|member| member.role == ast::MemberRole::Fixed)
    }

    pub(crate) fn check_members(&mut self) -> Vec<MemberData> {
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

    /// Exactly one input, at least one output.
    pub(crate) fn roles(&mut self) -> (Option<MemberId>, Vec<MemberId>) {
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
}

// ---------------------------------------------------------------------------
// Equations: its states, parameters, locals and handles

/// A member's speed state and inertia parameter.
#[derive(Clone, Copy, Debug)]
pub struct MemberHandles {
    /// State index of ω.
    pub speed: usize,
    /// Parameter index of J.
    pub inertia: usize,
    /// For a fixed member, the local index of the housing's torque on it.
    pub fixed: Option<usize>,
}

/// Member speeds (the first states, in system (2) order) and inertias.
///
/// A fixed member keeps its state and parameter so that every table indexed
/// by member (states, `Description::members`, the analyses) stays aligned, but
/// the equations read its speed as the constant 0: its state's derivative is 0
/// and nothing depends on it, so it is ground whatever its initial value, and
/// its inertia (a placeholder of 1 kg·m²) enters no equation.
pub(crate) fn equations(b: &mut Builder, topo: &Topology) {
    for m in &topo.members {
        let fixed = m.role == MemberRole::Fixed;
        let (speed, w) = b.state(
            format!("omega_{}", m.name),
            format!("ω_{}", m.name),
            StateKind::MemberSpeed,
            "rad/s",
            if fixed {
                format!("angular speed of fixed member `{}` (always 0)", m.name)
            } else {
                format!("angular speed of member `{}`", m.name)
            },
        );
        b.omega.push(if fixed { b.g.constant(0.0) } else { w });
        let j = if fixed {
            b.param(
                format!("J_{}", m.name),
                1.0,
                "kg·m²",
                format!(
                    "inertia of fixed member `{}`: enters no equation (the member does not turn)",
                    m.name
                ),
            )
        } else {
            b.param(
                format!("J_{}", m.name),
                m.inertia,
                "kg·m²",
                format!("inertia of member `{}`", m.name),
            )
        };
        b.inertia.push(j);
        let inertia = b.param_index(j);
        b.h.members.push(MemberHandles {
            speed,
            inertia,
            fixed: None,
        });
    }

    b.terms = vec![Vec::new(); topo.members.len()];
}

/// The bearing drag −d·ω of the members that declare it (a load the member
/// owns; optional, so models without it are untouched).
pub(crate) fn bearings(b: &mut Builder, topo: &Topology) {
    for (mi, m) in topo.members.iter().enumerate() {
        let Some(drag) = m.bearing else { continue };
        let h = viscous(
            b,
            mi,
            &format!("bearing_{}", m.name),
            drag,
            format!("bearing drag of member `{}`", m.name),
            format!("torque taken by the bearings of member `{}`", m.name),
        );
        b.h.bearings.push(h);
    }
}

// ---------------------------------------------------------------------------
// Rigid constraint rows (kinematics and statics)

/// The members held to the housing (`fixed member`), in declaration order.
pub fn fixed_members(topo: &Topology) -> Vec<usize> {
    (0..topo.members.len())
        .filter(|&m| topo.members[m].role == MemberRole::Fixed)
        .collect()
}

/// The constraint row of fixed member `m`: −ω_m = 0, the row of a brake that
/// is applied in every gear. Its multiplier in the statics is the torque the
/// housing exerts on the member.
pub(crate) fn fixed_row(topo: &Topology, m: usize) -> Vec<f64> {
    let mut row = vec![0.0; topo.members.len()];
    if let Some(x) = row.get_mut(m) {
        *x = -1.0;
    }
    row
}
