//! Static efficiency of a gear from the gear sets' basic efficiencies η0.
//!
//! A set with meshing losses passes the power of its sun–ring train, seen
//! from its carrier, with efficiency η0 in the direction the power flows:
//! T_ring/T_sun = e·(n_c/n_a) with e = η0 when the sun drives and 1/η0 when
//! it is driven ([`GearSetData::torque_coefficients`]). The speeds stay the
//! rigid kinematics; the torques follow from the statics with those
//! coefficients. Which way the power flows depends on the torques, so the
//! directions start from the lossless statics and are repeated with the lossy
//! torques until they no longer change (with circulating power a loop's
//! direction can decide the gear; each set's loss is counted where it arises,
//! so the losses of a loop are all in the total).
//!
//! The efficiency is output over input power, T_out·ω_out / (T_in·ω_in) with
//! unit input torque and speed: `output_torque / ratio`. The dynamic model
//! switches the same factor smoothly (`e = η0^tanh(P_rel/P_th)`), so at a
//! steady state far outside the band the two agree (`tests/efficiency.rs`).
//!
//! [`GearSetData::torque_coefficients`]: crate::topology::GearSetData::torque_coefficients

use super::kinematics::sanitize;
use super::statics::{Statics, statics_with_mesh_factors};
use crate::topology::Topology;

/// How a set's sun–ring train passes power in a gear.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFlow {
    /// The set has no losses declared.
    Lossless,
    /// No power passes through the train (the carrier turns with the set
    /// locked, or the set is unloaded).
    Idle,
    /// Power enters at the sun: the ring gets η0 of it.
    SunDrives,
    /// Power enters at the ring: the sun gets η0 of it.
    SunDriven,
}

/// The static efficiency of one gear.
#[derive(Clone, Debug, PartialEq)]
pub struct GearEfficiency {
    /// Output over input power.
    pub efficiency: f64,
    /// ω_in / ω_out.
    pub ratio: f64,
    /// Output torque per unit input torque, with losses.
    pub output_torque: f64,
    /// Per gear set: how its train passes power.
    pub flows: Vec<MeshFlow>,
    /// Per gear set: the power it loses per unit input power (≥ 0).
    pub losses: Vec<f64>,
    /// Per gear set: the power through its train in the carrier's frame per
    /// unit input power (what η0 acts on; exceeds 1 in a circulation loop).
    pub relative_power: Vec<f64>,
    /// The lossy statics the figures come from.
    pub statics: Statics,
}

/// Relative powers below this (per unit input power) count as no flow.
const IDLE: f64 = 1e-12;

/// Passes of the direction fixed point before giving up (each pass can only
/// flip sets whose flow changed sign; real gearboxes settle in one or two).
const MAX_PASSES: usize = 16;

/// The static efficiency of the gear with `engaged` shift elements; `None`
/// when the gear has no unique lossless statics (see
/// [`statics`](super::statics::statics)) or the directions do not settle.
pub fn efficiency(topo: &Topology, engaged: &[usize]) -> Option<GearEfficiency> {
    let engaged = sanitize(topo, engaged);
    let mut factors = vec![1.0; topo.gearsets.len()];
    for _ in 0..MAX_PASSES {
        let st = statics_with_mesh_factors(topo, &engaged, &factors)?;
        let flows = flows(topo, &st);
        let next: Vec<f64> = topo
            .gearsets
            .iter()
            .zip(&flows)
            .map(|(set, flow)| match (set.losses, flow.0) {
                (Some(l), MeshFlow::SunDrives) => l.efficiency,
                (Some(l), MeshFlow::SunDriven) => 1.0 / l.efficiency,
                _ => 1.0,
            })
            .collect();
        if next == factors {
            return Some(summarise(topo, st, flows));
        }
        factors = next;
    }
    None
}

/// Each set's flow and relative power (per unit input power) from statics.
fn flows(topo: &Topology, st: &Statics) -> Vec<(MeshFlow, f64)> {
    topo.gearsets
        .iter()
        .zip(&st.gearset_torques)
        .map(|(set, t)| {
            let [a, b, _] = set.ports;
            // Power entering the set at its sun, in the carrier's frame.
            let p_rel = -t[0] * (st.speeds[a] - st.speeds[b]);
            let flow = if set.losses.is_none() {
                MeshFlow::Lossless
            } else if p_rel > IDLE {
                MeshFlow::SunDrives
            } else if p_rel < -IDLE {
                MeshFlow::SunDriven
            } else {
                MeshFlow::Idle
            };
            (flow, p_rel)
        })
        .collect()
}

fn summarise(topo: &Topology, st: Statics, flows: Vec<(MeshFlow, f64)>) -> GearEfficiency {
    let output = topo.outputs[0];
    let ratio = 1.0 / st.speeds[output];
    let losses = topo
        .gearsets
        .iter()
        .zip(&st.gearset_torques)
        .map(|(set, t)| {
            // What the members put into the rigid set, −ΣT·ω.
            -(0..3).map(|p| t[p] * st.speeds[set.ports[p]]).sum::<f64>()
        })
        .collect();
    GearEfficiency {
        efficiency: st.output_torque / ratio,
        ratio,
        output_torque: st.output_torque,
        flows: flows.iter().map(|f| f.0).collect(),
        relative_power: flows.iter().map(|f| f.1).collect(),
        losses,
        statics: st,
    }
}
