//! Static torques of a gear: the member balances of system (2) with J·ω̇ = 0.
//!
//! With every member at steady speed, each balance of system (2) reads
//! 0 = T_in + Σ T_port + Σ ±T_FC − T_load. A gear set exerts
//! T_port = −n_port·λ on its members (λ = torque of its compliant element,
//! n from eq. (1)); an engaged clutch exerts +T on `to` and −T on `from`.
//! Both are −(constraint row)ᵀ × (torque), so with the constraint matrix A of
//! [`kinematics`](mod@super::kinematics) and a unit input torque the balances are
//!
//! ```text
//! Aᵀ·μ + T_load·e_out = e_in,     μ = (λ_1 … λ_sets, T_FC …)
//! ```
//!
//! A fixed member's row is a brake's, applied in every gear; its multiplier,
//! the last entries of μ, is the torque the housing exerts on the member.
//! Idle elements carry no torque and are left out of μ, so a gear with one
//! degree of freedom has exactly one solution (the system is square, or
//! over-determined and consistent).

use super::kinematics::{kinematics, labelled_rows, sanitize};
use super::linalg;
use crate::elements::Kind;
use crate::topology::{Element, Topology};
use nalgebra::{DMatrix, DVector};

/// Static equilibrium of a gear per unit input torque.
#[derive(Clone, Debug, PartialEq)]
pub struct Statics {
    /// (engaged shift element index, torque T per unit input torque) in the
    /// order engaged, then every torque converter (a rigid 1:1 coupling
    /// here); T acts +T on the element's `to` member and −T on its `from`
    /// member. Idle elements are listed with 0.
    pub shift_torques: Vec<(usize, f64)>,
    /// [T_a, T_b, T_c] each gear set exerts on its sun, carrier and ring
    /// members.
    pub gearset_torques: Vec<[f64; 3]>,
    /// The load torque the (first) output must be braked with; equals the
    /// ratio for the lossless model.
    pub output_torque: f64,
    /// Member speeds with ω_in = 1 (from the kinematics).
    pub speeds: Vec<f64>,
    /// (fixed member index, torque the housing exerts on it per unit input
    /// torque), in declaration order.
    pub fixed_torques: Vec<(usize, f64)>,
}

/// Static equilibrium with the shift elements `engaged`, unit input torque on
/// the input member and the load on the first output; `None` unless the gear
/// has one degree of freedom, the input and output turn, and the equilibrium
/// is unique (it is not when gear sets duplicate each other's constraints).
pub fn statics(topo: &Topology, engaged: &[usize]) -> Option<Statics> {
    statics_with_mesh_factors(topo, engaged, &vec![1.0; topo.gearsets.len()])
}

/// [`statics`] with gear set `g`'s torques in the ratio of
/// [`GearSetData::torque_coefficients`](crate::topology::GearSetData::torque_coefficients)`(factors[g])`
/// (1 is lossless; η0 or 1/η0 with meshing losses in a known direction). The
/// kinematics stay rigid: losses change torques, not speeds.
pub fn statics_with_mesh_factors(
    topo: &Topology,
    engaged: &[usize],
    factors: &[f64],
) -> Option<Statics> {
    let engaged = sanitize(topo, engaged);
    let kin = kinematics(topo, &engaged);
    if kin.dof != 1 || kin.ratio.is_none() {
        return None;
    }
    let speeds = kin.speeds?;
    let n = topo.members.len();
    let output = *topo.outputs.first()?;
    let carrying: Vec<usize> = engaged
        .iter()
        .copied()
        .filter(|e| !kin.idle.contains(e))
        .collect();
    let labelled = labelled_rows(topo, &carrying);
    let coefficients: Vec<[f64; 3]> = topo
        .gearsets
        .iter()
        .enumerate()
        .map(|(g, set)| set.torque_coefficients(factors.get(g).copied().unwrap_or(1.0)))
        .collect();
    // The gear sets' rows as torque columns carry the (possibly lossy)
    // torque coefficients instead of the kinematic ones.
    let rows: Vec<Vec<f64>> = (labelled.iter())
        .map(|(element, row)| match element.kind {
            Kind::GearSet => {
                let mut row = vec![0.0; n];
                let set = &topo.gearsets[element.index];
                for (&member, c) in set.ports.iter().zip(coefficients[element.index]) {
                    row[member] += c;
                }
                row
            }
            _ => row.clone(),
        })
        .collect();
    let unknowns = rows.len() + 1;
    let mut a = DMatrix::zeros(n, unknowns);
    for (j, row) in rows.iter().enumerate() {
        for (i, &x) in row.iter().enumerate() {
            a[(i, j)] = x;
        }
    }
    a[(output, unknowns - 1)] = 1.0;
    let b = DVector::from_fn(n, |i, _| if i == topo.input { 1.0 } else { 0.0 });
    let x = linalg::solve_unique(&a, &b)?;

    // Each multiplier belongs to its row's element.
    let multiplier = |element: Element| {
        (labelled.iter())
            .position(|(e, _)| *e == element)
            .map(|j| x[j])
    };
    let gearset_torques = (coefficients.iter().enumerate())
        .map(|(g, n)| {
            let t = multiplier(Element {
                kind: Kind::GearSet,
                index: g,
            });
            n.map(|c| -c * t.unwrap_or(0.0))
        })
        .collect();
    // The engaged elements in the order engaged (idle ones with 0), then
    // the converters, which carry their rigid coupling's torque in every
    // gear.
    let converters = (labelled.iter()).filter(|(e, _)| e.kind == Kind::Converter);
    let shift_torques = (engaged.iter())
        .map(|&e| {
            let t = topo.shift_element_ref(e).and_then(multiplier);
            (e, t.unwrap_or(0.0))
        })
        .chain(converters.map(|(e, _)| (e.index, multiplier(*e).unwrap_or(0.0))))
        .collect();
    let fixed_torques = (labelled.iter())
        .filter(|(e, _)| e.kind == Kind::Member)
        .map(|(e, _)| (e.index, multiplier(*e).unwrap_or(0.0)))
        .collect();
    Some(Statics {
        fixed_torques,
        shift_torques,
        gearset_torques,
        output_torque: x[unknowns - 1],
        speeds,
    })
}
