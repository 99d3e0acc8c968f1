//! Friction materials: the static/kinetic friction curve μ(|ω_slip|) and
//! the bristle stiffness σ0 of the LuGre model, shared by the clutches and
//! brakes that name them. Not a mechanical element: no ports, no equations
//! of its own.
//!
//! The kind's whole life is here, in pipeline order: the resolved data it
//! leaves in the [`crate::topology::Topology`], the keys and parser of its
//! declaration, its checks, its equations and handles, and (where it
//! constrains motion) its rigid rows. [`super`] is the list of kinds.

use crate::ast::{self, ident_name};
use crate::check::Checker;
use crate::parse::{Key, ModelParser, ValueKind, kw, parse_name, req};
use proc_macro2::Span;
use syn::parse::ParseStream;

// ---------------------------------------------------------------------------
// The resolved element (part of the [`crate::topology::Topology`])

/// A friction material: steady friction curve and LuGre stiffness.
#[derive(Clone, Debug)]
pub struct FrictionData {
    /// Name.
    pub name: String,
    /// (|ω_slip| rad/s, μ_fs) points, strictly increasing slip.
    pub curve: Vec<(f64, f64)>,
    /// σ0, 1/rad.
    pub sigma0: f64,
}

// ---------------------------------------------------------------------------
// Syntax: the keys of its body and its parser

const FRICTION_KEYS: &[Key] = &[
    req("curve", ValueKind::Curve),
    req("sigma0", ValueKind::Number),
];

impl ModelParser {
    /// `friction NAME { curve, sigma0 }`
    pub(crate) fn friction(
        &mut self,
        input: ParseStream,
        docs: Vec<String>,
        start: Span,
    ) -> syn::Result<()> {
        input.parse::<kw::friction>()?;
        let name = parse_name(input)?;
        let owner = format!("friction `{}`", ast::ident_name(&name));
        let (f, span) = self.body(input, FRICTION_KEYS, &owner, name.span(), start)?;
        let built = (|| {
            Some(ast::FrictionMaterial {
                docs,
                name,
                curve: f.curve("curve")?,
                sigma0: f.number("sigma0")?,
                span,
            })
        })();
        self.frictions.extend(built);
        Ok(())
    }
}

// ---------------------------------------------------------------------------
// Checks: names resolved, values validated, defaults filled in

impl Checker<'_> {
    pub(crate) fn check_frictions(&mut self) -> Vec<FrictionData> {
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
}
