//! The engine: a torque source on the input member, throttle × full-load
//! curve T_full(ω) (the curve given in rpm, converted to rad/s), the throttle
//! the model's first input.
//!
//! The kind's whole life is here, in pipeline order: the resolved data it
//! leaves in the [`crate::topology::Topology`], the keys and parser of its
//! declaration, its checks, its equations and handles, and (where it
//! constrains motion) its rigid rows. [`super`] is the list of kinds.

use crate::ast::{self, ident_name};
use crate::check::{Checker, NameKind};
use crate::equations::{AuditChannel, Builder, Equations, Section};
use crate::parse::{Key, ModelParser, ValueKind, kw, parse_name, req};
use crate::symbolic::{Expr, Symbol, Table};
use crate::topology::*;
use proc_macro2::Span;
use syn::parse::ParseStream;

// ---------------------------------------------------------------------------
// The resolved element (part of the [`crate::topology::Topology`])

/// The engine: full-load torque over speed, scaled by throttle.
#[derive(Clone, Debug)]
pub struct EngineData {
    /// The driven (input) member.
    pub member: MemberId,
    /// (ω in rad/s, T in N·m), strictly increasing ω (converted from rpm).
    pub curve: Vec<(f64, f64)>,
    /// Doc comments.
    pub docs: Vec<String>,
}

// ---------------------------------------------------------------------------
// Syntax: the keys of its body and its parser

pub(crate) const ENGINE_KEYS: &[Key] = &[req("torque", ValueKind::Curve)];

impl ModelParser {
    /// `engine on MEMBER { torque }`
    pub(crate) fn engine(
        &mut self,
        input: ParseStream,
        docs: Vec<String>,
        start: Span,
    ) -> syn::Result<()> {
        let keyword: kw::engine = input.parse()?;
        input.parse::<kw::on>()?;
        let member = parse_name(input)?;
        let (f, span) = self.body(input, ENGINE_KEYS, "the engine", keyword.span, start)?;
        if let Some(torque) = f.curve("torque") {
            self.engines.push(ast::Engine {
                docs,
                member,
                torque,
                span,
            });
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------
// Checks: names resolved, values validated, defaults filled in

impl Checker<'_> {
    /// At most one engine, driving the input member.
    pub(crate) fn check_engine(&mut self, input: Option<MemberId>) -> Option<EngineData> {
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
}

// ---------------------------------------------------------------------------
// Equations: its states, parameters, locals and handles

/// The engine's input and output.
#[derive(Clone, Copy, Debug)]
pub struct EngineHandles {
    /// Input index of the throttle.
    pub throttle: usize,
    /// Local of the engine torque.
    pub torque: usize,
    /// Local of the engine power (filled in with the element powers).
    pub power: usize,
}

/// The throttle input (the first input, if there is an engine).
pub(crate) fn throttle(b: &mut Builder, topo: &Topology) -> Option<usize> {
    topo.engine.as_ref().map(|_| {
        b.input(
            "throttle".into(),
            "1",
            "engine throttle, 0..1 of the full-load torque".into(),
        )
    })
}

/// The engine torque on the input member: throttle × full-load curve.
pub(crate) fn equations(b: &mut Builder, topo: &Topology, throttle_input: Option<usize>) {
    if let (Some(engine), Some(ui)) = (&topo.engine, throttle_input) {
        let xs: Vec<f64> = engine.curve.iter().map(|p| p.0).collect();
        let ys: Vec<f64> = engine.curve.iter().map(|p| p.1).collect();
        let table = b.g.add_table(Table::new("T_full", xs, ys));
        let w = b.omega[engine.member];
        let full = b.g.table(table, w);
        let throttle = b.g.symbol(Symbol::Input(ui));
        let t = b.g.mul(throttle, full);
        let name = format!("T_{}", topo.members[engine.member].name);
        let local = b.local(
            name,
            t,
            "N·m",
            "engine torque: throttle × full-load curve".into(),
            Section::Engine,
        );
        let idx = b.index_of(local);
        b.h.engine = Some(EngineHandles {
            throttle: ui,
            torque: idx,
            power: usize::MAX,
        });
        b.terms[engine.member].push((1.0, idx));
        b.powered.push((idx, engine.member));
    }
}

// ---------------------------------------------------------------------------
// Energy audit

/// The engine's term of the energy audit: the power it delivers (the work
/// every dissipation channel is balanced against).
pub(crate) fn audit_terms(eq: &mut Equations) -> Vec<(AuditChannel, Expr)> {
    let Some(engine) = eq.handles.engine else {
        return Vec::new();
    };
    vec![(
        AuditChannel::Engine,
        eq.graph.symbol(Symbol::Local(engine.power)),
    )]
}
