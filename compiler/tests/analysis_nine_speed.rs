//! The analysis stage on the paper's nine-speed gearbox (system (2)), with
//! the topology built by hand from `docs/reference/nine-speed.md` (the
//! parser is developed separately; this keeps the analysis tests independent
//! of it).

use orrery_compiler::analysis::{
    gear_diagnostics, kinematics, power_flow, ratio_table, static_port_powers, statics,
};
use orrery_compiler::ast::{GearSetKind, MemberRole};
use orrery_compiler::topology::{
    Actuation, EngineData, FrictionData, GearData, GearSetData, Hydraulic, MemberData, ShaftData,
    ShiftData, Topology, VehicleData, WheelData,
};
use petgraph::graph::UnGraph;
use proc_macro2::Span;

/// The nine-speed gearbox of docs/reference/nine-speed.md as a resolved [`Topology`].
mod nine_speed {
    use super::*;

    /// Members (name, role, inertia in kg·m², the Estimates section).
    const MEMBERS: [(&str, MemberRole, f64); 8] = [
        ("in", MemberRole::Input, 0.30),
        ("b2", MemberRole::Internal, 0.010),
        ("b1c2", MemberRole::Internal, 0.020),
        ("a1", MemberRole::Internal, 0.004),
        ("c1a3", MemberRole::Internal, 0.015),
        ("b3c4", MemberRole::Internal, 0.025),
        ("a4", MemberRole::Internal, 0.005),
        ("c3b4", MemberRole::Output, 0.035),
    ];

    /// Gear sets (name, sun, carrier, ring, z_sun, z_ring).
    const GEARSETS: [(&str, &str, &str, &str, u32, u32); 4] = [
        ("EG1", "a1", "b1c2", "c1a3", 46, 86),
        ("EG2", "in", "b2", "b1c2", 42, 122),
        ("EG3", "c1a3", "b3c4", "c3b4", 47, 139),
        ("EG4", "a4", "c3b4", "b3c4", 45, 91),
    ];

    /// Shift elements (name, from (None = housing), to).
    const SHIFT: [(&str, Option<&str>, &str); 6] = [
        ("FC1", None, "b2"),
        ("FC2", None, "a1"),
        ("FC3", Some("b2"), "c1a3"),
        ("FC4", None, "b3c4"),
        ("FC5", Some("in"), "b3c4"),
        ("FC6", Some("in"), "a4"),
    ];

    /// The shift matrix.
    pub const GEARS: [(&str, [&str; 3]); 10] = [
        ("R", ["FC2", "FC3", "FC4"]),
        ("1", ["FC1", "FC2", "FC4"]),
        ("2", ["FC1", "FC4", "FC6"]),
        ("3", ["FC1", "FC2", "FC6"]),
        ("4", ["FC1", "FC3", "FC6"]),
        ("5", ["FC2", "FC3", "FC6"]),
        ("6", ["FC3", "FC5", "FC6"]),
        ("7", ["FC2", "FC3", "FC5"]),
        ("8", ["FC1", "FC3", "FC5"]),
        ("9", ["FC1", "FC2", "FC5"]),
    ];

    fn member(name: &str) -> usize {
        MEMBERS
            .iter()
            .position(|m| m.0 == name)
            .expect("known member")
    }

    fn element(name: &str) -> usize {
        SHIFT
            .iter()
            .position(|s| s.0 == name)
            .expect("known element")
    }

    /// Indices of the named shift elements.
    pub fn elements(names: &[&str]) -> Vec<usize> {
        names.iter().map(|n| element(n)).collect()
    }

    /// The topology, with a shift matrix of the given gears.
    pub fn with_gears(gears: &[(&str, Vec<&str>)]) -> Topology {
        let span = Span::call_site();
        let members: Vec<MemberData> = MEMBERS
            .iter()
            .map(|&(name, role, inertia)| MemberData {
                name: name.to_string(),
                role,
                inertia,
                bearing: None,
                docs: Vec::new(),
                span,
            })
            .collect();
        let gearsets: Vec<GearSetData> = GEARSETS
            .iter()
            .map(|&(name, a, b, c, zs, zr)| GearSetData {
                name: name.to_string(),
                kind: GearSetKind::Simple,
                ports: [member(a), member(b), member(c)],
                teeth: (zs, zr),
                k: f64::from(zr) / f64::from(zs),
                stiffness: 5e5,
                damping: 100.0,
                losses: None,
                docs: Vec::new(),
                span,
            })
            .collect();
        let frictions = vec![FrictionData {
            name: "paper_steel".to_string(),
            curve: vec![
                (0.0, 0.100),
                (0.5, 0.110),
                (2.0, 0.120),
                (10.0, 0.125),
                (50.0, 0.125),
                (200.0, 0.123),
                (500.0, 0.120),
            ],
            sigma0: 5e3,
        }];
        let shift_elements: Vec<ShiftData> = SHIFT
            .iter()
            .map(|&(name, from, to)| ShiftData {
                name: name.to_string(),
                from: from.map(member),
                to: member(to),
                actuation: Actuation::Hydraulic(Hydraulic {
                    friction: 0,
                    plates: 8.0,
                    radius: 0.09,
                    piston: 0.016,
                    spring: 1600.0,
                    valve_lag: 0.02,
                    max_pressure: 20e5,
                    sigma1: 0.5,
                    drag: None,
                    thermal: None,
                }),
                docs: Vec::new(),
                span,
            })
            .collect();
        let rpm = std::f64::consts::PI / 30.0;
        let engine = EngineData {
            member: member("in"),
            curve: [
                (800.0, 350.0),
                (1000.0, 450.0),
                (1500.0, 620.0),
                (2000.0, 700.0),
                (4500.0, 700.0),
                (5000.0, 650.0),
                (5500.0, 600.0),
                (6000.0, 520.0),
                (6500.0, 0.0),
            ]
            .iter()
            .map(|&(n, t)| (n * rpm, t))
            .collect(),
            docs: Vec::new(),
        };
        let wheel = |name: &str| WheelData {
            name: name.to_string(),
            inertia: 3.0,
            radius: 0.37,
            rolling: 0.012,
            tire: [10.0, 1.9, 1.0, 0.97, 0.5],
        };
        let shaft = |name: &str, to: usize| ShaftData {
            name: name.to_string(),
            from: member("c3b4"),
            to,
            stiffness: 1e4,
            damping: 50.0,
            ratio: 3.07,
        };
        let gears = gears
            .iter()
            .map(|(name, els)| GearData {
                name: name.to_string(),
                elements: elements(els),
                span,
            })
            .collect();

        let mut topology = Topology {
            name: "NineSpeed".to_string(),
            docs: Vec::new(),
            input: member("in"),
            outputs: vec![member("c3b4")],
            members,
            gearsets,
            frictions,
            shift_elements,
            engine: Some(engine),
            loads: Vec::new(),
            shafts: vec![shaft("shaft_1", 0), shaft("shaft_2", 1)],
            wheels: vec![wheel("front"), wheel("rear")],
            vehicle: Some(VehicleData {
                name: "vehicle".to_string(),
                mass: 3500.0,
                wheelbase: 3.3,
                cg_to_front: 1.6,
                cg_height: 0.65,
                drag: 0.5 * 1.2 * 0.35 * 2.8,
                front: 0,
                rear: 1,
            }),
            gears,
            graph: UnGraph::new_undirected(),
            member_nodes: Vec::new(),
        };
        topology.connect();
        topology
    }

    /// The topology with the shift matrix of docs/reference/nine-speed.md.
    pub fn topology() -> Topology {
        let gears: Vec<(&str, Vec<&str>)> =
            GEARS.iter().map(|(n, els)| (*n, els.to_vec())).collect();
        with_gears(&gears)
    }

    /// The engaged elements of a gear of the shift matrix.
    pub fn gear(name: &str) -> Vec<usize> {
        let (_, els) = GEARS.iter().find(|g| g.0 == name).expect("known gear");
        elements(els)
    }
}

/// Kinematic ratios of docs/reference/nine-speed.md (i = ω_in / ω_out).
const RATIOS: [(&str, f64); 10] = [
    ("R", -5.9512),
    ("1", 5.5970),
    ("2", 3.0222),
    ("3", 2.0699),
    ("4", 1.5110),
    ("5", 1.2050),
    ("6", 1.0000),
    ("7", 0.8546),
    ("8", 0.7473),
    ("9", 0.6593),
];

/// Static shift-element torques per unit input torque of docs/reference/nine-speed.md.
const TORQUES: [(&str, [(&str, f64); 3]); 10] = [
    ("R", [("FC2", 1.012), ("FC3", 3.905), ("FC4", -7.963)]),
    ("1", [("FC1", -3.905), ("FC2", 1.012), ("FC4", 7.489)]),
    ("2", [("FC1", 0.0), ("FC4", 2.022), ("FC6", 1.000)]),
    ("3", [("FC1", 1.444), ("FC2", -0.374), ("FC6", 1.370)]),
    ("4", [("FC1", 0.511), ("FC3", 0.511), ("FC6", 1.000)]),
    ("5", [("FC2", 0.205), ("FC3", 0.791), ("FC6", 0.797)]),
    ("6", [("FC3", 0.0), ("FC5", 0.669), ("FC6", 0.331)]),
    ("7", [("FC2", -0.145), ("FC3", -0.561), ("FC5", 1.144)]),
    ("8", [("FC1", -0.253), ("FC3", -0.253), ("FC5", 1.000)]),
    ("9", [("FC1", -0.460), ("FC2", 0.119), ("FC5", 0.882)]),
];

/// Whether `x` rounds to `expected` at `decimals` decimals.
fn rounds_to(x: f64, expected: f64, decimals: i32) -> bool {
    (x - expected).abs() <= 0.5 * 10f64.powi(-decimals) + 1e-12
}

#[test]
fn ratio_table_reproduces_the_kinematic_ratios() {
    let topo = nine_speed::topology();
    let table = ratio_table(&topo, false);
    assert_eq!(table.len(), RATIOS.len());
    for (row, (name, expected)) in table.iter().zip(RATIOS) {
        assert_eq!(row.name, name);
        assert_eq!(row.dof, 1, "gear {name}");
        let ratio = row.ratio.expect("gear has a ratio");
        assert!(
            rounds_to(ratio, expected, 4),
            "gear {name}: {ratio} vs {expected}"
        );
    }
    let paper = |name: &str| {
        table
            .iter()
            .find(|r| r.name == name)
            .unwrap()
            .ratio
            .unwrap()
    };
    assert!((paper("4") - 1.511).abs() < 5e-4 && (paper("5") - 1.205).abs() < 5e-4);
}

#[test]
fn the_third_element_of_2nd_and_6th_gear_is_idle() {
    let topo = nine_speed::topology();
    for row in ratio_table(&topo, false) {
        let expected: &[&str] = match row.name.as_str() {
            "2" => &["FC1"],
            "6" => &["FC3"],
            _ => &[],
        };
        assert_eq!(row.idle, expected, "gear {}", row.name);
    }
    // Releasing the idle element frees only internal members: 2 dof, but the
    // other two elements still fix the ratio.
    let two = kinematics(&topo, &nine_speed::elements(&["FC4", "FC6"]));
    assert_eq!(two.dof, 2);
    assert!(two.ratio.is_none());
}

#[test]
fn speeds_are_consistent_with_the_ratio() {
    let topo = nine_speed::topology();
    for (name, _) in RATIOS {
        let kin = kinematics(&topo, &nine_speed::gear(name));
        let speeds = kin.speeds.expect("one dof");
        assert!((speeds[topo.input] - 1.0).abs() < 1e-12);
        assert!((speeds[topo.outputs[0]] * kin.ratio.unwrap() - 1.0).abs() < 1e-9);
        for &e in &nine_speed::gear(name) {
            let el = &topo.shift_elements[e];
            let from = el.from.map_or(0.0, |m| speeds[m]);
            assert!(
                (from - speeds[el.to]).abs() < 1e-9,
                "gear {name}: {} slips",
                el.name
            );
        }
        for set in &topo.gearsets {
            let n = set.discrepancy_coefficients();
            let dw: f64 = (0..3).map(|p| n[p] * speeds[set.ports[p]]).sum();
            assert!(dw.abs() < 1e-9, "gear {name}: {} has Δω = {dw}", set.name);
        }
    }
}

#[test]
fn all_combinations_of_three_elements() {
    let topo = nine_speed::topology();
    let all = ratio_table(&topo, true);
    // Every one of the C(6, 3) = 20 three-element combinations leaves one
    // degree of freedom; six of them hold the input (no ratio).
    assert_eq!(all.len(), 20);
    assert!(all.iter().all(|r| r.dof == 1 && r.elements.len() == 3));
    assert_eq!(all.iter().filter(|r| r.ratio.is_none()).count(), 6);
    let ratios: Vec<f64> = all.iter().filter_map(|r| r.ratio).collect();
    assert!(ratios.windows(2).all(|w| w[0] <= w[1]), "sorted by ratio");
    assert!(all.iter().skip(ratios.len()).all(|r| r.ratio.is_none()));
    for row in ratio_table(&topo, false) {
        let found = all
            .iter()
            .find(|r| r.elements == row.elements)
            .expect("shift-matrix gear among the combinations");
        assert_eq!(found.name, row.elements.join(" "));
        assert_eq!(found.ratio, row.ratio);
    }
}

#[test]
fn static_torques_reproduce_the_table() {
    let topo = nine_speed::topology();
    for (name, expected) in TORQUES {
        let st = statics(&topo, &nine_speed::gear(name)).expect("one dof");
        assert_eq!(st.shift_torques.len(), 3);
        for ((e, t), (el, t_expected)) in st.shift_torques.iter().zip(expected) {
            assert_eq!(topo.shift_elements[*e].name, el);
            assert!(
                rounds_to(*t, t_expected, 3),
                "gear {name} {el}: {t} vs {t_expected}"
            );
        }
        let ratio = RATIOS.iter().find(|r| r.0 == name).unwrap().1;
        assert!(
            rounds_to(st.output_torque, ratio, 4),
            "gear {name}: torque ratio"
        );
    }
}

#[test]
fn every_member_is_in_static_equilibrium() {
    let topo = nine_speed::topology();
    for (name, _) in RATIOS {
        let st = statics(&topo, &nine_speed::gear(name)).unwrap();
        let mut sum = vec![0.0; topo.members.len()];
        sum[topo.input] += 1.0;
        sum[topo.outputs[0]] -= st.output_torque;
        for (set, t) in topo.gearsets.iter().zip(&st.gearset_torques) {
            for p in 0..3 {
                sum[set.ports[p]] += t[p];
            }
            // The paper's T_a = −T_b/(k+1), T_c = −T_b·k/(k+1).
            assert!((t[0] + t[1] / (set.k + 1.0)).abs() < 1e-9);
            assert!((t[2] + t[1] * set.k / (set.k + 1.0)).abs() < 1e-9);
        }
        for &(e, t) in &st.shift_torques {
            let el = &topo.shift_elements[e];
            sum[el.to] += t;
            if let Some(from) = el.from {
                sum[from] -= t;
            }
        }
        assert!(sum.iter().all(|s| s.abs() < 1e-9), "gear {name}: {sum:?}");
    }
}

#[test]
fn energy_balance_in_every_gear() {
    let topo = nine_speed::topology();
    for (name, _) in RATIOS {
        let st = statics(&topo, &nine_speed::gear(name)).unwrap();
        let ports = static_port_powers(&topo, &st);
        for m in 0..topo.members.len() {
            let p: f64 = ports
                .iter()
                .filter(|p| p.member == m)
                .map(|p| p.power)
                .sum();
            assert!(p.abs() < 1e-9, "gear {name}: member {m} gains {p}");
        }
        let mut elements: Vec<&str> = ports.iter().map(|p| p.element.as_str()).collect();
        elements.dedup();
        for el in elements
            .iter()
            .filter(|e| !matches!(**e, "engine" | "load"))
        {
            let p: f64 = ports
                .iter()
                .filter(|p| p.element == *el)
                .map(|p| p.power)
                .sum();
            assert!(p.abs() < 1e-9, "gear {name}: {el} dissipates {p}");
        }
        let input: f64 = -ports
            .iter()
            .filter(|p| p.port == "engine")
            .map(|p| p.power)
            .sum::<f64>();
        let output: f64 = ports
            .iter()
            .filter(|p| p.port == "load")
            .map(|p| p.power)
            .sum();
        assert!(
            (input - 1.0).abs() < 1e-12 && (output - input).abs() < 1e-9,
            "gear {name}"
        );
        let flow = power_flow(&topo, &ports, 0.01);
        assert!((flow.input_power - 1.0).abs() < 1e-12);
    }
}

#[test]
fn fifth_gear_power_flow_of_fig_4() {
    let topo = nine_speed::topology();
    let st = statics(&topo, &nine_speed::gear("5")).unwrap();
    let flow = power_flow(&topo, &static_port_powers(&topo, &st), 0.01);
    let fraction = |element: &str, port: &str| {
        flow.branches
            .iter()
            .find(|b| b.element == element && b.port == port)
            .unwrap_or_else(|| panic!("no branch {element} {port}"))
            .fraction
    };
    for (element, port, expected) in [
        ("EG2", "sun", 0.20),
        ("EG4", "sun", 0.80),
        ("EG4", "carrier", -2.00),
        ("EG3", "ring", 1.00),
        ("EG3", "carrier", -1.20),
        ("EG4", "ring", 1.20),
        ("EG3", "sun", 0.20),
        ("EG1", "sun", 0.0),
    ] {
        let f = fraction(element, port);
        assert!(
            (f - expected).abs() < 0.01,
            "{port} {element}: {f} vs {expected}"
        );
    }
    assert_eq!(flow.splits, ["in", "c1a3", "c3b4"]);
    assert_eq!(flow.merges, ["EG2 carrier", "EG3 carrier", "EG4 carrier"]);
    assert_eq!(
        flow.loops,
        [
            vec!["EG1", "b1c2", "EG2", "b2", "FC3", "c1a3"],
            vec!["EG3", "b3c4", "EG4", "c3b4"],
        ]
    );
}

#[test]
fn the_shift_matrix_has_no_dof_errors() {
    assert!(gear_diagnostics(&nine_speed::topology()).is_empty());
}

#[test]
fn a_gear_with_two_elements_leaves_two_degrees_of_freedom() {
    let topo =
        nine_speed::with_gears(&[("1", vec!["FC1", "FC2", "FC4"]), ("2", vec!["FC1", "FC4"])]);
    let errors = gear_diagnostics(&topo);
    assert_eq!(errors.len(), 1);
    assert_eq!(
        errors[0].message,
        "gear `2` leaves 2 degrees of freedom (expected 1) with FC1 FC4 engaged"
    );
    let row = &ratio_table(&topo, false)[1];
    assert_eq!((row.dof, row.ratio), (2, None));
    assert!(statics(&topo, &topo.gears[1].elements).is_none());
}

#[test]
fn a_gear_that_over_constrains_locks_the_transmission() {
    let topo = nine_speed::with_gears(&[("X", vec!["FC1", "FC2", "FC4", "FC6"])]);
    let errors = gear_diagnostics(&topo);
    assert_eq!(errors.len(), 1);
    assert_eq!(
        errors[0].message,
        "gear `X` locks the transmission: 0 degrees of freedom (expected 1) with FC1 FC2 FC4 FC6 engaged"
    );
    assert!(statics(&topo, &topo.gears[0].elements).is_none());
    assert_eq!(kinematics(&topo, &topo.gears[0].elements).speeds, None);
}

#[test]
fn a_duplicated_element_is_idle_and_its_twin_carries_the_torque() {
    // A second brake on b2 repeats FC1's constraint: 1st gear with both keeps
    // one degree of freedom, the first of the two is idle, the other carries
    // FC1's torque of the table.
    let mut topo = nine_speed::topology();
    let mut twin = topo.shift_elements[0].clone();
    twin.name = "FC7".to_string();
    topo.shift_elements.push(twin);
    let mut engaged = nine_speed::gear("1");
    engaged.push(6);
    let kin = kinematics(&topo, &engaged);
    assert_eq!(kin.dof, 1);
    assert_eq!(kin.idle, [0]);
    let st = statics(&topo, &engaged).expect("unique once the idle element is dropped");
    let torque = |e: usize| st.shift_torques.iter().find(|t| t.0 == e).unwrap().1;
    assert_eq!(torque(0), 0.0);
    assert!(rounds_to(torque(6), -3.905, 3));
    assert!(rounds_to(st.output_torque, 5.5970, 4));
}

#[test]
fn bad_engaged_indices_do_not_panic() {
    let topo = nine_speed::topology();
    let mut engaged = nine_speed::gear("4");
    engaged.extend([99, engaged[0]]);
    let kin = kinematics(&topo, &engaged);
    assert_eq!(kin.dof, 1);
    assert!(rounds_to(kin.ratio.unwrap(), 1.5110, 4));
    assert_eq!(statics(&topo, &engaged).unwrap().shift_torques.len(), 3);
    assert_eq!(kinematics(&topo, &[]).dof, 4);
}
