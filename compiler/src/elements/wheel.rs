//! Wheels: a speed state each, driven by the shafts, with a magic-formula
//! tire and rolling resistance (their forces need the vehicle's normal loads,
//! so [`super::vehicle`] builds them and the wheel balances).
//!
//! The kind's whole life is here, in pipeline order: the resolved data it
//! leaves in the [`crate::topology::Topology`], the keys and parser of its
//! declaration, its checks, its equations and handles, and (where it
//! constrains motion) its rigid rows. [`super`] is the list of kinds.

use crate::ast::{self, ident_name};
use crate::check::Checker;
use crate::equations::{Builder, StateKind};
use crate::parse::{Key, ModelParser, ValueKind, kw, parse_name, req};
use crate::symbolic::Expr;
use crate::topology::*;
use proc_macro2::Span;
use syn::parse::ParseStream;

// ---------------------------------------------------------------------------
// The resolved element (part of the [`crate::topology::Topology`])

/// The wheels of one axle.
#[derive(Clone, Debug)]
pub struct WheelData {
    /// Name.
    pub name: String,
    /// J_w, kg·m².
    pub inertia: f64,
    /// r, m.
    pub radius: f64,
    /// f_roll.
    pub rolling: f64,
    /// Magic-formula B, C, D, E and the slip regularisation speed v_min.
    pub tire: [f64; 5],
}

// ---------------------------------------------------------------------------
// Syntax: the keys of its body and its parser

pub(crate) const TIRE_KEYS: &[Key] = &[
    req("b", ValueKind::Number),
    req("c", ValueKind::Number),
    req("d", ValueKind::Number),
    req("e", ValueKind::Number),
    req("v_min", ValueKind::Number),
];

pub(crate) const WHEEL_KEYS: &[Key] = &[
    req("inertia", ValueKind::Number),
    req("radius", ValueKind::Number),
    req("rolling", ValueKind::Number),
    req("tire", ValueKind::Table(TIRE_KEYS)),
];

impl ModelParser {
    /// `wheel NAME { inertia, radius, rolling, tire: { b, c, d, e, v_min } }`
    pub(crate) fn wheel(
        &mut self,
        input: ParseStream,
        docs: Vec<String>,
        start: Span,
    ) -> syn::Result<()> {
        input.parse::<kw::wheel>()?;
        let name = parse_name(input)?;
        let owner = format!("wheel `{}`", ast::ident_name(&name));
        let (f, span) = self.body(input, WHEEL_KEYS, &owner, name.span(), start)?;
        let built = (|| {
            let t = f.table("tire")?;
            let tire = ast::TireCurve {
                b: t.number("b")?,
                c: t.number("c")?,
                d: t.number("d")?,
                e: t.number("e")?,
                v_min: t.number("v_min")?,
            };
            Some(ast::Wheel {
                docs,
                name,
                inertia: f.number("inertia")?,
                radius: f.number("radius")?,
                rolling: f.number("rolling")?,
                tire,
                span,
            })
        })();
        self.wheels.extend(built);
        Ok(())
    }
}

// ---------------------------------------------------------------------------
// Checks: names resolved, values validated, defaults filled in

impl Checker<'_> {
    pub(crate) fn check_wheels(&mut self) -> Vec<WheelData> {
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
}

// ---------------------------------------------------------------------------
// Equations: its states, parameters, locals and handles

/// A wheel's state and parameters.
#[derive(Clone, Copy, Debug)]
pub struct WheelHandles {
    /// State index of ω_w.
    pub speed: usize,
    /// Inertia parameter.
    pub inertia: usize,
    /// Rolling-radius parameter.
    pub radius: usize,
    /// Locals of the tire force and the rolling resistance (filled in once
    /// the normal loads are known).
    pub forces: (usize, usize),
}

/// The wheels' speed states (before the shafts, which drive them).
pub(crate) fn speeds(b: &mut Builder, topo: &Topology) -> Vec<(usize, Expr)> {
    let mut speeds = Vec::new();
    for wheel in &topo.wheels {
        let (wi, w) = b.state(
            format!("omega_{}", wheel.name),
            format!("ω_{}", wheel.name),
            StateKind::WheelSpeed,
            "rad/s",
            format!("angular speed of wheel `{}`", wheel.name),
        );
        speeds.push((wi, w));
    }
    speeds
}
