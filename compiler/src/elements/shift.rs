//! What every shift element shares — its name and its two ends (a brake's
//! `from` is the housing) — and how its torque is made ([`Actuation`]):
//! a pressure-fed pack ([`super::clutch`]), sprags ([`super::freewheel`]) or
//! fluid ([`super::converter`]). Kinematics, statics and power flow read only
//! the shared part, so they treat every shift element alike; its rigid row
//! is ω_to − ω_from = 0 when it is engaged.
//!
//! The kind's whole life is here, in pipeline order: the resolved data it
//! leaves in the [`crate::topology::Topology`], the keys and parser of its
//! declaration, its checks, its equations and handles, and (where it
//! constrains motion) its rigid rows. [`super`] is the list of kinds.

use crate::ast::{self, ident_name};
use crate::check::{Checker, NameKind};
use crate::topology::*;
use proc_macro2::Span;

// ---------------------------------------------------------------------------
// The resolved element (part of the [`crate::topology::Topology`])

/// A shift element: a link between two members (a clutch) or a member and
/// the housing (a brake), slip ω_slip = ω_from − ω_to, +T on `to`, −T on
/// `from`. For the analyses every shift element is the same thing — a rigid
/// link when the gear engages it, nothing when it does not; how it makes its
/// torque is its [`Actuation`].
#[derive(Clone, Debug)]
pub struct ShiftData {
    /// Name (`FC1`).
    pub name: String,
    /// Slip reference member; `None` is the housing (a brake).
    pub from: Option<MemberId>,
    /// The member the torque acts on positively.
    pub to: MemberId,
    /// What makes its torque: a pressure-fed friction pack or a one-way clutch.
    pub actuation: Actuation,
    /// Doc comments.
    pub docs: Vec<String>,
    /// Where it was declared.
    pub span: Span,
}

/// How a shift element makes its torque.
#[derive(Clone, Debug)]
pub enum Actuation {
    /// A wet friction pack clamped by a hydraulic booster (`clutch`, `brake`):
    /// it has a pressure command, and the shift controller decides when it
    /// carries torque.
    Hydraulic(Hydraulic),
    /// A one-way clutch (`freewheel`): no command, the direction of the
    /// torque it would carry decides.
    Freewheel(Freewheel),
    /// A torque converter (`torque_converter`) from its pump (`from`) to its
    /// turbine (`to`): a fluid coupling in the power path of every gear.
    Converter(Converter),
}

impl ShiftData {
    /// Whether this element is a brake (acts against the housing).
    pub fn is_brake(&self) -> bool {
        self.from.is_none()
    }

    /// The friction pack and booster of a clutch or brake; `None` for a
    /// freewheel.
    pub fn hydraulic(&self) -> Option<&Hydraulic> {
        match &self.actuation {
            Actuation::Hydraulic(h) => Some(h),
            _ => None,
        }
    }

    /// The one-way clutch data of a freewheel; `None` for the others.
    pub fn freewheel(&self) -> Option<&Freewheel> {
        match &self.actuation {
            Actuation::Freewheel(f) => Some(f),
            _ => None,
        }
    }

    /// The tables of a torque converter; `None` for the others.
    pub fn converter(&self) -> Option<&Converter> {
        match &self.actuation {
            Actuation::Converter(c) => Some(c),
            _ => None,
        }
    }
}

// ---------------------------------------------------------------------------
// Checks: names resolved, values validated, defaults filled in

impl Checker<'_> {
    /// The ends of a shift element: `(from, to)`, `from = None` for the
    /// housing. Reports unknown members, both ends on one member and an
    /// element that a fixed member makes pointless.
    pub(crate) fn shift_ends(
        &mut self,
        noun: &str,
        name: &str,
        kind: &ast::ShiftKind,
    ) -> Option<(Option<MemberId>, MemberId)> {
        let ends = match kind {
            ast::ShiftKind::Clutch { from, to } => {
                let (f, t) = (
                    self.resolve(from, NameKind::Member),
                    self.resolve(to, NameKind::Member),
                );
                if ident_name(from) == ident_name(to) {
                    self.error(
                        to.span(),
                        format!(
                            "{noun} `{name}` cannot act: both ends are member `{}`",
                            ident_name(to)
                        ),
                    );
                    None
                } else {
                    f.zip(t).map(|(f, t)| (Some(f), t))
                }
            }
            ast::ShiftKind::Brake { on } => self.resolve(on, NameKind::Member).map(|t| (None, t)),
        };
        match (kind, ends) {
            (ast::ShiftKind::Brake { on }, Some((_, t))) if self.is_fixed(t) => {
                self.error(
                    on.span(),
                    format!(
                        "{noun} `{name}` acts on fixed member `{}`, which the housing already holds",
                        ident_name(on)
                    ),
                );
                None
            }
            (ast::ShiftKind::Clutch { from, .. }, Some((Some(f), t)))
                if self.is_fixed(f) && self.is_fixed(t) =>
            {
                self.error(
                    from.span(),
                    format!("{noun} `{name}` joins two fixed members: it can never slip"),
                );
                None
            }
            (_, ends) => ends,
        }
    }
}

// ---------------------------------------------------------------------------
// Rigid constraint rows (kinematics and statics)

/// The constraint row of an engaged shift element `s`: ω_from − ω_to = 0
/// (ω_from = 0 for a brake). Its torque T enters the member balances as
/// −T·row, i.e. +T on `to` and −T on `from` (as in the paper's system (2)).
pub(crate) fn shift_row(topo: &Topology, s: usize) -> Vec<f64> {
    let mut row = vec![0.0; topo.members.len()];
    if let Some(element) = topo.shift_elements.get(s) {
        if let Some(x) = element.from.and_then(|from| row.get_mut(from)) {
            *x += 1.0;
        }
        if let Some(x) = row.get_mut(element.to) {
            *x -= 1.0;
        }
    }
    row
}
