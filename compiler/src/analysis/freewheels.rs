//! What each freewheel does in a gear, from the rigid analyses.
//!
//! A freewheel named in a gear is a rigid link for the kinematics and the
//! statics, like an engaged clutch; it really is one only while the torque
//! the statics give it points in its locking direction. Since the statics are
//! linear in the input torque, that torque reverses when the load drives the
//! input (coasting): a freewheel that carries torque in drive overruns in
//! coast — the gear has no engine braking — and one that would carry torque
//! against its locking direction in drive holds the gear in coast only.
//!
//! A freewheel a gear does not name turns with the gear's kinematics: its
//! slip in the locking frame ω_lock (per unit input speed) says whether it
//! overruns (ω_lock < 0, as it must) or would be driven into its locking
//! direction and lock (ω_lock > 0: the gear fights the freewheel).

use super::kinematics::kinematics;
use super::statics::statics;
use crate::topology::Topology;

/// Slips and torques below this (per unit input) count as zero.
const TOLERANCE: f64 = 1e-9;

/// What a freewheel does in one gear.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FreewheelMode {
    /// Named in the gear and loaded in its locking direction in drive, with
    /// this torque per unit input torque; it overruns in coast.
    Carries(f64),
    /// Named in the gear but loaded against its locking direction in drive
    /// (torque per unit input torque, < 0): it overruns in drive and holds
    /// the gear only in coast.
    OverrunsInDrive(f64),
    /// Named in the gear but idle: it carries no torque.
    Idle,
    /// Not named: it overruns, with this slip in its locking frame per unit
    /// input speed (< 0).
    Overruns(f64),
    /// Not named, but the gear turns it in its locking direction (slip per
    /// unit input speed, > 0): it would lock.
    WouldLock(f64),
    /// Not named and not turning relative to its other side.
    Still,
    /// The gear has no unique motion (or equilibrium) to decide by.
    Undecided,
}

impl FreewheelMode {
    /// One phrase for tables: `carries 1.429 (coast: overruns)`, ….
    pub fn describe(self) -> String {
        match self {
            FreewheelMode::Carries(t) => format!("carries {t:.3} (coast: overruns)"),
            FreewheelMode::OverrunsInDrive(t) => {
                format!("overruns in drive ({t:.3}), holds in coast only")
            }
            FreewheelMode::Idle => "idle".to_string(),
            FreewheelMode::Overruns(w) => format!("overruns (slip {w:.3})"),
            FreewheelMode::WouldLock(w) => format!("would lock (slip {w:.3})"),
            FreewheelMode::Still => "still".to_string(),
            FreewheelMode::Undecided => "undecided".to_string(),
        }
    }
}

/// Every freewheel of the model (index into [`Topology::shift_elements`])
/// with its mode in the gear that engages `engaged`.
pub fn freewheel_modes(topo: &Topology, engaged: &[usize]) -> Vec<(usize, FreewheelMode)> {
    let freewheels: Vec<(usize, f64)> = topo
        .shift_elements
        .iter()
        .enumerate()
        .filter_map(|(i, se)| se.freewheel().map(|f| (i, f.lock)))
        .collect();
    if freewheels.is_empty() {
        return Vec::new();
    }
    let kin = kinematics(topo, engaged);
    let st = statics(topo, engaged);
    freewheels
        .into_iter()
        .map(|(i, lock)| {
            let mode = if engaged.contains(&i) {
                match &st {
                    _ if kin.idle.contains(&i) => FreewheelMode::Idle,
                    Some(st) => {
                        let t = st
                            .shift_torques
                            .iter()
                            .find(|(e, _)| *e == i)
                            .map_or(0.0, |(_, t)| lock * t);
                        by_sign(t, FreewheelMode::Carries, FreewheelMode::OverrunsInDrive)
                            .unwrap_or(FreewheelMode::Idle)
                    }
                    None => FreewheelMode::Undecided,
                }
            } else {
                match &kin.speeds {
                    Some(w) => {
                        let se = &topo.shift_elements[i];
                        let from = se.from.map_or(0.0, |f| w[f]);
                        let slip = lock * (from - w[se.to]);
                        by_sign(slip, FreewheelMode::WouldLock, FreewheelMode::Overruns)
                            .unwrap_or(FreewheelMode::Still)
                    }
                    None => FreewheelMode::Undecided,
                }
            };
            (i, mode)
        })
        .collect()
}

/// `positive(v)` above the tolerance, `negative(v)` below minus it, `None`
/// in between (zero).
fn by_sign(
    v: f64,
    positive: fn(f64) -> FreewheelMode,
    negative: fn(f64) -> FreewheelMode,
) -> Option<FreewheelMode> {
    if v > TOLERANCE {
        Some(positive(v))
    } else if v < -TOLERANCE {
        Some(negative(v))
    } else {
        None
    }
}
