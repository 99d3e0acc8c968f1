//! Clutch sizing from the statics: the largest torque each shift element
//! carries in any gear of the shift matrix, and the static capacity its
//! declared geometry gives.
//!
//! The capacity of a multi-plate element at pressure p and friction
//! coefficient μ is (p·A_p − F_spr)·μ·R_f·n_f (the booster and friction-torque
//! equations of the paper). A design rule such as "1.3 × the largest static
//! torque at 700 N·m input, at 20 bar and μ = 0.125" is then a check of
//! [`ElementSizing::capacity`] against [`ElementSizing::required`].

use super::statics::statics;
use crate::topology::Topology;

/// Sizing figures of one shift element.
#[derive(Clone, Debug, PartialEq)]
pub struct ElementSizing {
    /// Element name.
    pub name: String,
    /// Largest |static torque| per unit input torque over the shift matrix.
    pub torque_per_input: f64,
    /// The gear where it occurs.
    pub gear: String,
    /// Required capacity: safety × torque_per_input × max input torque, N·m.
    pub required: f64,
    /// Capacity of the declared geometry at the rule's pressure and μ, N·m.
    pub capacity: f64,
    /// Piston area that would meet the requirement exactly with the declared
    /// radius, plates and spring-to-area ratio, m².
    pub piston_for_requirement: f64,
}

/// Sizes every shift element: for an input torque `max_input` (N·m), a
/// pressure `pressure` (Pa), friction coefficient `mu` and safety factor
/// `safety`. Elements that carry no torque in any gear get `required` = 0.
/// Freewheels have no pressure or plates to size and are left out.
pub fn clutch_sizing(
    topo: &Topology,
    max_input: f64,
    pressure: f64,
    mu: f64,
    safety: f64,
) -> Vec<ElementSizing> {
    let mut worst: Vec<(f64, String)> = vec![(0.0, String::new()); topo.shift_elements.len()];
    for gear in &topo.gears {
        if let Some(st) = statics(topo, &gear.elements) {
            for &(e, t) in &st.shift_torques {
                if t.abs() > worst[e].0 {
                    worst[e] = (t.abs(), gear.name.clone());
                }
            }
        }
    }
    topo.shift_elements
        .iter()
        .zip(worst)
        .filter_map(|(se, worst)| se.hydraulic().map(|h| (se, h, worst)))
        .map(|(se, h, (torque, gear))| {
            let required = safety * torque * max_input;
            let capacity = (pressure * h.piston - h.spring).max(0.0) * mu * h.radius * h.plates;
            // Keep the declared spring-to-area ratio (the kiss-point pressure).
            let kiss = h.spring / h.piston;
            let piston_for_requirement = required / ((pressure - kiss) * mu * h.radius * h.plates);
            ElementSizing {
                name: se.name.clone(),
                torque_per_input: torque,
                gear,
                required,
                capacity,
                piston_for_requirement,
            }
        })
        .collect()
}
