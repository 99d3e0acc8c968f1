//! Analysis of a resolved [`Topology`](crate::topology::Topology): what the
//! shift matrix does before anything is simulated.
//!
//! - [`kinematics`](mod@kinematics): the rigid form of eq. (1) (Δω = 0 in every gear set) and
//!   the engaged clutches as constraints on the member speeds of system (2):
//!   degrees of freedom, speeds, ratios, idle elements, and the checker's
//!   degree-of-freedom errors ([`gear_diagnostics`]);
//! - [`statics`](mod@statics): system (2) at steady speed (J·ω̇ = 0), the torque of every
//!   gear-set element and shift element per unit input torque;
//! - [`efficiency`](mod@efficiency): every gear's efficiency from the gear sets' basic
//!   efficiencies η0 in the directions the statics' power takes;
//! - [`freewheels`](mod@freewheels): whether each one-way clutch carries torque, overruns
//!   or would lock in a gear, in drive and in coast;
//! - [`loops`](mod@loops): the independent loops of a gear's mechanism on the topology
//!   graph, held against the kinematics' rank;
//! - [`sizing`](mod@sizing): clutch capacities against the largest static torques;
//! - [`powerflow`](mod@powerflow): port powers, and the power-flow graph with its splits,
//!   merges and circulation loops (the paper's Fig. 4).
//!
//! Sign conventions (those of the member balances of the paper's system (2)):
//! a clutch `from X to Y` exerts +T on Y and
//! −T on X, a gear set exerts T_port = −n_port·λ on its members, a port power
//! is positive when it flows from the member into the element.

pub mod efficiency;
pub mod freewheels;
pub mod kinematics;
mod linalg;
pub mod loops;
pub mod powerflow;
pub mod sizing;
pub mod statics;

pub use efficiency::{GearEfficiency, MeshFlow, efficiency};
pub use freewheels::{FreewheelMode, freewheel_modes};
pub use kinematics::{
    GearKinematics, GearRatio, MAX_COMBINATIONS, constraint_rows, fixed_members, gear_diagnostics,
    kinematics, ratio_table,
};
pub use loops::{Mechanism, mechanism, mechanism_loops};
pub use powerflow::{PortPower, PowerFlow, power_flow, static_port_powers};
pub use sizing::{ElementSizing, clutch_sizing};
pub use statics::{Statics, statics, statics_with_mesh_factors};

#[cfg(test)]
mod tests {
    //! One gear set, sun input, carrier output, ring braked: the textbook
    //! ratio 1 + k (simple set) or 1 − k (double-pinion set).

    use super::*;
    use crate::ast::{GearSetKind, MemberRole};
    use crate::topology::{
        Actuation, GearData, GearSetData, Hydraulic, MemberData, ShiftData, Topology,
    };
    use petgraph::graph::UnGraph;
    use proc_macro2::Span;

    const K: f64 = 86.0 / 46.0;

    /// Members sun (input), carrier (output), ring; one brake on the ring.
    fn single_set(kind: GearSetKind) -> Topology {
        let span = Span::call_site();
        let mut topo = single_set_unconnected(kind, span);
        topo.connect();
        topo
    }

    fn single_set_unconnected(kind: GearSetKind, span: Span) -> Topology {
        let member = |name: &str, role| MemberData {
            name: name.to_string(),
            role,
            inertia: 0.01,
            bearing: None,
            docs: Vec::new(),
            span,
        };
        Topology {
            name: "Single".to_string(),
            docs: Vec::new(),
            members: vec![
                member("sun", MemberRole::Input),
                member("carrier", MemberRole::Output),
                member("ring", MemberRole::Internal),
            ],
            input: 0,
            outputs: vec![1],
            gearsets: vec![GearSetData {
                name: "EG".to_string(),
                kind,
                ports: [0, 1, 2],
                teeth: (46, 86),
                k: K,
                stiffness: 5e5,
                damping: 100.0,
                losses: None,
                docs: Vec::new(),
                span,
            }],
            frictions: Vec::new(),
            shift_elements: vec![ShiftData {
                name: "B".to_string(),
                from: None,
                to: 2,
                actuation: Actuation::Hydraulic(Hydraulic {
                    friction: 0,
                    plates: 4.0,
                    radius: 0.08,
                    piston: 0.01,
                    spring: 1000.0,
                    valve_lag: 0.02,
                    max_pressure: 20e5,
                    sigma1: 0.5,
                    drag: None,
                    thermal: None,
                }),
                docs: Vec::new(),
                span,
            }],
            engine: None,
            loads: Vec::new(),
            shafts: Vec::new(),
            wheels: Vec::new(),
            vehicle: None,
            gears: vec![GearData {
                name: "low".to_string(),
                elements: vec![0],
                span,
            }],
            graph: UnGraph::new_undirected(),
            member_nodes: Vec::new(),
        }
    }

    #[test]
    fn simple_set_with_ring_braked_reduces_by_one_plus_k() {
        let topo = single_set(GearSetKind::Simple);
        let kin = kinematics(&topo, &[0]);
        assert_eq!(kin.dof, 1);
        assert!(kin.idle.is_empty());
        assert!((kin.ratio.unwrap() - (1.0 + K)).abs() < 1e-12);
        assert_eq!(kinematics(&topo, &[]).dof, 2);
        assert!(gear_diagnostics(&topo).is_empty());

        let table = ratio_table(&topo, true);
        assert_eq!(table.len(), 1);
        assert_eq!(table[0].name, "B");

        // Sun balance 1 − λ/(k+1) = 0, carrier λ = T_load, ring −kλ/(k+1) + T_B = 0.
        let st = statics(&topo, &[0]).unwrap();
        assert!((st.output_torque - (1.0 + K)).abs() < 1e-12);
        let [t_a, t_b, t_c] = st.gearset_torques[0];
        assert!((t_a + 1.0).abs() < 1e-12 && (t_b - (1.0 + K)).abs() < 1e-12);
        assert!((t_c + K).abs() < 1e-12);
        assert_eq!(st.shift_torques.len(), 1);
        assert!((st.shift_torques[0].1 - K).abs() < 1e-12);

        // Single flow: engine → sun → EG → carrier → load; the braked ring
        // does no work.
        let flow = power_flow(&topo, &static_port_powers(&topo, &st), 1e-6);
        assert!((flow.input_power - 1.0).abs() < 1e-12);
        assert!(flow.splits.is_empty() && flow.merges.is_empty() && flow.loops.is_empty());
    }

    #[test]
    fn double_pinion_set_with_ring_braked_reduces_by_one_minus_k() {
        let topo = single_set(GearSetKind::DoublePinion);
        let kin = kinematics(&topo, &[0]);
        assert_eq!(kin.dof, 1);
        assert!((kin.ratio.unwrap() - (1.0 - K)).abs() < 1e-12);
        let st = statics(&topo, &[0]).unwrap();
        assert!((st.output_torque - (1.0 - K)).abs() < 1e-12);
    }

    #[test]
    fn degenerate_topologies_do_not_panic() {
        let mut topo = single_set(GearSetKind::Simple);
        // Both ends on the same member: an element that cannot act.
        topo.shift_elements[0].from = Some(2);
        assert_eq!(kinematics(&topo, &[0]).dof, 2);
        assert_eq!(gear_diagnostics(&topo).len(), 1);
        assert!(statics(&topo, &[0]).is_none());
        // No outputs: speeds but no ratio, no statics.
        let mut topo = single_set(GearSetKind::Simple);
        topo.outputs.clear();
        let kin = kinematics(&topo, &[0]);
        assert!(kin.speeds.is_some() && kin.ratio.is_none());
        assert!(statics(&topo, &[0]).is_none());
        assert!(ratio_table(&topo, true).len() <= 1);
        // Nothing at all.
        topo.members.clear();
        topo.gearsets.clear();
        assert_eq!(kinematics(&topo, &[0]).dof, 0);
        assert!(statics(&topo, &[0]).is_none());
        assert!(ratio_table(&topo, true).is_empty());
        let flow = power_flow(&topo, &[], 0.01);
        assert_eq!(flow.input_power, 0.0);
        // Non-finite gear data.
        let mut topo = single_set(GearSetKind::Simple);
        topo.gearsets[0].k = f64::NAN;
        let _ = kinematics(&topo, &[0]);
        let _ = statics(&topo, &[0]);
        let _ = ratio_table(&topo, true);
    }
}
