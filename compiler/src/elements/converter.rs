//! Torque converters: the table model T_p = K*(SR)·ω_p², T_t = TR(SR)·T_p
//! over the speed ratio SR = ω_t/ω_p (regularised at standstill), coast
//! (SR > 1) as the same table in the reversed ratio so drive and coast are one
//! expression continuous through SR = 1; the stator reaction goes to the
//! housing and the fluid loss is an output with its own audit channel. For
//! the rigid analyses it is a 1:1 coupling in every gear. A lock-up clutch is
//! an ordinary [`super::clutch`] in parallel.
//!
//! The kind's whole life is here, in pipeline order: the resolved data it
//! leaves in the [`crate::topology::Topology`], the keys and parser of its
//! declaration, its checks, its equations and handles, and (where it
//! constrains motion) its rigid rows. [`super`] is the list of kinds.

use crate::ast::{self, Number, ident_name};
use crate::check::Checker;
use crate::equations::{AuditChannel, Builder, Equations, Section};
use crate::parse::{Key, ModelParser, ValueKind, kw, opt, parse_from_to, parse_name, req};
use crate::symbolic::{Expr, Symbol, Table};
use crate::topology::*;
use proc_macro2::Span;
use syn::parse::ParseStream;

// ---------------------------------------------------------------------------
// The resolved element (part of the [`crate::topology::Topology`])

/// A hydrodynamic torque converter as a table model over the speed ratio
/// SR = ω_turbine/ω_pump: the pump absorbs T_p = K*(SR)·ω_p·|ω_p|, the
/// turbine delivers T_t = TR(SR)·T_p, the stator's reaction T_t − T_p goes
/// to the housing. K* = T_p/ω_p² (rather than the capacity factor
/// K = ω_p/√T_p) stays finite at SR = 1, where it is 0. In coast (SR > 1)
/// the turbine drives the pump as a fluid coupling with the same K* in
/// the reversed ratio, T = K*(1/SR)·ω_t·|ω_t| and torque ratio 1 (the stator
/// freewheels); both branches are 0 at SR = 1, so the torque is continuous
/// across it without a switch. SR is regularised at standstill,
/// SR = ω_t·ω_p/(ω_p² + ε²).
#[derive(Clone, Debug, PartialEq)]
pub struct Converter {
    /// (SR, K*) points, SR from 0 to 1, K*(1) = 0; N·m/(rad/s)².
    pub torque_factor: Vec<(f64, f64)>,
    /// (SR, TR) points, SR from 0 to 1.
    pub torque_ratio: Vec<(f64, f64)>,
    /// ε, rad/s.
    pub speed_band: f64,
}

/// Default speed below which a converter's speed ratio is regularised, rad/s.
pub const DEFAULT_CONVERTER_SPEED_BAND: f64 = 1.0;

// ---------------------------------------------------------------------------
// Syntax: the keys of its body and its parser

pub(crate) const CONVERTER_KEYS: &[Key] = &[
    req("torque_factor", ValueKind::Curve),
    req("torque_ratio", ValueKind::Curve),
    opt("speed_band", ValueKind::Number),
];

impl ModelParser {
    /// `torque_converter NAME from MEMBER to MEMBER { … }`
    pub(crate) fn converter(
        &mut self,
        input: ParseStream,
        docs: Vec<String>,
        start: Span,
    ) -> syn::Result<()> {
        input.parse::<kw::torque_converter>()?;
        let name = parse_name(input)?;
        let (pump, turbine) = parse_from_to(input)?;
        let owner = format!("torque converter `{}`", ast::ident_name(&name));
        let (f, span) = self.body(input, CONVERTER_KEYS, &owner, name.span(), start)?;
        let built = (|| {
            Some(ast::Converter {
                docs,
                name,
                pump,
                turbine,
                torque_factor: f.curve("torque_factor")?,
                torque_ratio: f.curve("torque_ratio")?,
                speed_band: f.number("speed_band"),
                span,
            })
        })();
        self.converters.extend(built);
        Ok(())
    }
}

// ---------------------------------------------------------------------------
// Checks: names resolved, values validated, defaults filled in

impl Checker<'_> {
    /// A torque converter: pump and turbine two different members, neither
    /// fixed; both tables over SR strictly increasing from 0 to 1; K* > 0
    /// below SR = 1 and 0 at it; TR > 0 with TR·SR ≤ 1 (the converter's
    /// efficiency) at every point.
    pub(crate) fn check_converter(&mut self, c: &ast::Converter) -> Option<ShiftData> {
        let name = ident_name(&c.name);
        let ends = self.shift_ends(
            "torque converter",
            &name,
            &ast::ShiftKind::Clutch {
                from: c.pump.clone(),
                to: c.turbine.clone(),
            },
        );
        let ends = ends.filter(|&(from, to)| {
            let fixed = [from, Some(to)]
                .into_iter()
                .flatten()
                .find(|&m| self.is_fixed(m));
            if let Some(m) = fixed {
                let ident = if Some(m) == from { &c.pump } else { &c.turbine };
                self.error(
                    ident.span(),
                    format!(
                        "torque converter `{name}` ends on fixed member `{}`: pump and turbine must turn",
                        ident_name(ident)
                    ),
                );
            }
            fixed.is_none()
        });
        let mut ok = true;
        for (key, table) in [
            ("torque_factor", &c.torque_factor),
            ("torque_ratio", &c.torque_ratio),
        ] {
            let what = format!("the speed ratios of {key} of torque converter `{name}`");
            ok &= self.increasing(table, &what, "");
            let (first, last) = (table.first(), table.last());
            if let (Some(first), Some(last)) = (first, last) {
                if first.0.value != 0.0 || last.0.value != 1.0 || table.len() < 2 {
                    self.error(
                        last.0.span,
                        format!(
                            "{key} of torque converter `{name}` must run from speed ratio 0 to 1 (got {} to {})",
                            first.0.value, last.0.value
                        ),
                    );
                    ok = false;
                }
            } else {
                ok = false;
            }
        }
        let n = c.torque_factor.len();
        for (i, &(sr, k)) in c.torque_factor.iter().enumerate() {
            if i + 1 == n && sr.value == 1.0 && k.value != 0.0 {
                self.error(
                    k.span,
                    format!(
                        "torque_factor of torque converter `{name}` must be 0 at speed ratio 1 (equal speeds pass no torque), got {}",
                        k.value
                    ),
                );
                ok = false;
            } else if i + 1 < n && k.value <= 0.0 {
                self.error(
                    k.span,
                    format!(
                        "torque_factor of torque converter `{name}` must be positive below speed ratio 1 (got {} at {})",
                        k.value, sr.value
                    ),
                );
                ok = false;
            }
        }
        for &(sr, tr) in &c.torque_ratio {
            if tr.value <= 0.0 || tr.value * sr.value > 1.0 {
                self.error(
                    tr.span,
                    format!(
                        "torque_ratio of torque converter `{name}` must be positive with torque ratio × speed ratio ≤ 1 (the efficiency), got {} at {}",
                        tr.value, sr.value
                    ),
                );
                ok = false;
            }
        }
        let speed_band = match c.speed_band {
            Some(e) => {
                ok &= self.positive(e, format!("speed_band of torque converter `{name}`"));
                e.value
            }
            None => DEFAULT_CONVERTER_SPEED_BAND,
        };
        let (from, to) = ends?;
        let points = |t: &[(Number, Number)]| t.iter().map(|p| (p.0.value, p.1.value)).collect();
        ok.then(|| ShiftData {
            name,
            from,
            to,
            actuation: Actuation::Converter(Converter {
                torque_factor: points(&c.torque_factor),
                torque_ratio: points(&c.torque_ratio),
                speed_band,
            }),
            docs: c.docs.clone(),
            span: c.span,
        })
    }
}

// ---------------------------------------------------------------------------
// Equations: its states, parameters, locals and handles

/// A torque converter's outputs.
#[derive(Clone, Copy, Debug)]
pub struct ConverterHandles {
    /// Local of the speed ratio SR.
    pub speed_ratio: usize,
    /// Local of the torque the pump absorbs.
    pub pump_torque: usize,
    /// Local of the torque the turbine delivers.
    pub turbine_torque: usize,
    /// Local of the stator's reaction (what the housing supplies).
    pub stator_torque: usize,
    /// Local of the power lost in the fluid.
    pub loss: usize,
}

/// Torque converters ([`crate::topology::Converter`]):
///
/// SR = ω_t·ω_p/(ω_p² + ε²), SR′ = ω_p·ω_t/(ω_t² + ε²) (the reversed ratio),
/// T_d = K*(min(SR, 1))·ω_p·|ω_p| (drive: the pump drives),
/// T_c = K*(min(SR′, 1))·ω_t·|ω_t| (coast: the turbine drives),
/// T_pump = T_d − T_c, T_turbine = TR(min(SR, 1))·T_d − T_c,
/// −T_pump on the pump, +T_turbine on the turbine, and the stator reaction
/// T_turbine − T_pump on the housing. K*(1) = 0, so T_c = 0 while SR < 1
/// and T_d = 0 while SR > 1: one expression for drive and coast, continuous
/// at SR = 1 and without a singularity at standstill.
pub(crate) fn equations(b: &mut Builder, topo: &Topology) {
    for se in &topo.shift_elements {
        let (Some(tc), Some(pump)) = (se.converter(), se.from) else {
            continue;
        };
        let table = |b: &mut Builder, key: &str, points: &[(f64, f64)]| {
            let xs: Vec<f64> = points.iter().map(|q| q.0).collect();
            let ys: Vec<f64> = points.iter().map(|q| q.1).collect();
            b.g.add_table(Table::new(format!("{key}_{}", se.name), xs, ys))
        };
        let factor = table(b, "K", &tc.torque_factor);
        let ratio = table(b, "TR", &tc.torque_ratio);
        let eps = b.param(
            format!("w_band_{}", se.name),
            tc.speed_band,
            "rad/s",
            format!(
                "speed below which the speed ratio of `{}` is regularised",
                se.name
            ),
        );
        let (wp, wt) = (b.omega[pump], b.omega[se.to]);
        let e2 = b.g.powi(eps, 2);
        let cross = b.g.mul(wt, wp);
        let wp2 = b.g.powi(wp, 2);
        let den = b.g.add(wp2, e2);
        let sr = b.g.div(cross, den);
        let sr = b.local(
            format!("SR_{}", se.name),
            sr,
            "1",
            format!("speed ratio turbine/pump of `{}`", se.name),
            Section::Friction,
        );
        let wt2 = b.g.powi(wt, 2);
        let den = b.g.add(wt2, e2);
        let sr_coast = b.g.div(cross, den);
        let one = b.c(1.0);
        let sd = b.g.min(sr, one);
        let sc = b.g.min(sr_coast, one);
        let kd = b.g.table(factor, sd);
        let kc = b.g.table(factor, sc);
        let awp = b.g.abs(wp);
        let awt = b.g.abs(wt);
        let td = b.g.product(&[kd, wp, awp]);
        let tcst = b.g.product(&[kc, wt, awt]);
        let tp = b.g.sub(td, tcst);
        let tp = b.local(
            format!("T_pump_{}", se.name),
            tp,
            "N·m",
            format!("torque the pump of `{}` absorbs", se.name),
            Section::Friction,
        );
        let tr = b.g.table(ratio, sd);
        let trd = b.g.mul(tr, td);
        let tt = b.g.sub(trd, tcst);
        let tt = b.local(
            format!("T_turbine_{}", se.name),
            tt,
            "N·m",
            format!("torque the turbine of `{}` delivers", se.name),
            Section::Friction,
        );
        let ts = b.g.sub(tt, tp);
        let ts = b.local(
            format!("T_stator_{}", se.name),
            ts,
            "N·m",
            format!("stator reaction of `{}` on the housing", se.name),
            Section::Friction,
        );
        let (pi, ti) = (b.index_of(tp), b.index_of(tt));
        b.h.converters.push(ConverterHandles {
            speed_ratio: b.index_of(sr),
            pump_torque: pi,
            turbine_torque: ti,
            stator_torque: b.index_of(ts),
            // Filled in with the element powers.
            loss: usize::MAX,
        });
        b.terms[pump].push((-1.0, pi));
        b.terms[se.to].push((1.0, ti));
    }
}

// ---------------------------------------------------------------------------
// Energy audit

/// The converters' terms of the energy audit: the power lost in the fluid,
/// in a channel of its own.
pub(crate) fn audit_terms(eq: &mut Equations) -> Vec<(AuditChannel, Expr)> {
    let losses: Vec<usize> = eq.handles.converters.iter().map(|h| h.loss).collect();
    (losses.into_iter())
        .map(|p| (AuditChannel::Converter, eq.graph.symbol(Symbol::Local(p))))
        .collect()
}
