//! Checker tests: resolution of complete models into a topology (indices,
//! k, defaults, graph), and every semantic error with its message and
//! position.

mod frontend_models;

use frontend_models::{NINE_SPEED, SIMPSON, dof, loc, pos, ratio};
use orrery_compiler::Diagnostic;
use orrery_compiler::ast::MemberRole;
use orrery_compiler::check::{
    DEFAULT_GEARSET_STIFFNESS, DEFAULT_MAX_PRESSURE, DEFAULT_SHAFT_RATIO, DEFAULT_VALVE_LAG, check,
};
use orrery_compiler::elements::Kind;
use orrery_compiler::parse::parse_str;
use orrery_compiler::topology::{Element, Node, Port, Topology};

fn resolve(src: &str) -> Topology {
    let model = parse_str(src).unwrap_or_else(|e| panic!("parse errors:\n{e}"));
    check(&model).unwrap_or_else(|e| panic!("check errors:\n{e}"))
}

fn check_errors(src: &str) -> Vec<Diagnostic> {
    let model = parse_str(src).unwrap_or_else(|e| panic!("parse errors:\n{e}"));
    match check(&model) {
        Ok(_) => panic!("expected check errors, the model resolved"),
        Err(e) => e.errors,
    }
}

/// Asserts exactly one error, with `message`, at the `nth` occurrence of `at`.
#[track_caller]
fn single_error(src: &str, message: &str, at: &str, nth: usize) {
    let errors = check_errors(src);
    let rendered: Vec<String> = errors.iter().map(|d| d.message.clone()).collect();
    assert_eq!(errors.len(), 1, "errors: {rendered:#?}");
    assert_eq!(errors[0].message, message);
    assert_eq!(
        pos(errors[0].span),
        loc(src, at, nth),
        "position of `{message}`"
    );
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs()
}

/// A minimal valid model (one gear, one DOF) the error tests modify.
const BASE: &str = "\
model M;
input member inp { inertia: 0.1 }
output member out { inertia: 0.2 }
member r { inertia: 0.05 }
gearset EG1: simple { sun: inp, carrier: out, ring: r, teeth: 30 / 90 }
friction f { curve: [0 => 0.1, 1 => 0.12], sigma0: 1000 }
brake B1 on r { friction: f, plates: 2, radius: 0.1, piston: 0.01, spring: 100 }
gears { 1: B1 }
";

/// [`BASE`] with `from` replaced by `to` (which must occur).
fn base_with(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "`{from}` is not in BASE");
    BASE.replacen(from, to, 1)
}

/// [`BASE`] plus a driveline: shaft, wheels, vehicle.
fn with_vehicle(extra: &str) -> String {
    format!(
        "{BASE}\
shaft s1 from out to fw {{ stiffness: 1e4, damping: 50 }}
shaft s2 from out to rw {{ stiffness: 1e4, damping: 50 }}
wheel fw {{ inertia: 3, radius: 0.37, rolling: 0.012, tire: {{ b: 10, c: 1.9, d: 1, e: 0.97, v_min: 0.5 }} }}
wheel rw {{ inertia: 3, radius: 0.37, rolling: 0.012, tire: {{ b: 10, c: 1.9, d: 1, e: 0.97, v_min: 0.5 }} }}
vehicle car {{ mass: 1500, wheelbase: 2.7, cg_to_front: 1.2, cg_height: 0.5, drag: 0.4, front: fw, rear: rw }}
{extra}"
    )
}

// ---------------------------------------------------------------------------
// Complete models

#[test]
fn nine_speed_resolves() {
    let t = resolve(NINE_SPEED);
    assert_eq!(t.name, "NineSpeed");
    assert_eq!(t.docs, ["Nine-speed gearbox of the paper, system (2)."]);
    let names: Vec<&str> = t.members.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(
        names,
        ["in", "b2", "b1c2", "a1", "c1a3", "b3c4", "a4", "c3b4"]
    );
    let id = |name: &str| t.member(name).expect("member exists");
    assert_eq!(t.input, id("in"));
    assert_eq!(t.outputs, [id("c3b4")]);
    assert_eq!(t.members[id("c3b4")].role, MemberRole::Output);
    assert_eq!(t.members[id("b2")].inertia, 0.010);

    // Gear sets: ports (sun, carrier, ring), teeth and k of the table.
    let expected = [
        ("EG1", ["a1", "b1c2", "c1a3"], (46, 86), 1.86957),
        ("EG2", ["in", "b2", "b1c2"], (42, 122), 2.90476),
        ("EG3", ["c1a3", "b3c4", "c3b4"], (47, 139), 2.95745),
        ("EG4", ["a4", "c3b4", "b3c4"], (45, 91), 2.02222),
    ];
    assert_eq!(t.gearsets.len(), 4);
    for (set, (name, ports, teeth, k)) in t.gearsets.iter().zip(expected) {
        assert_eq!(set.name, name);
        assert_eq!(set.ports, ports.map(id), "{name}");
        assert_eq!(set.teeth, teeth, "{name}");
        assert!(close(set.k, k, 1e-5), "{name}: k = {}", set.k);
        assert_eq!(set.stiffness, DEFAULT_GEARSET_STIFFNESS, "{name}");
    }

    // Default damping: critical for the set's own mode.
    let eg1 = &t.gearsets[0];
    let n = eg1.discrepancy_coefficients();
    let inv_j: f64 = (0..3)
        .map(|i| n[i] * n[i] / t.members[eg1.ports[i]].inertia)
        .sum();
    let d = 2.0 * (5e5 / inv_j).sqrt();
    assert!(close(eg1.damping, d, 1e-12));
    assert!(eg1.damping > 50.0 && eg1.damping < 200.0, "{}", eg1.damping);
    assert_eq!(t.gearsets[3].damping, 120.0, "declared");

    // Shift elements of the table.
    let ends = |s: &str| {
        let e = &t.shift_elements[t.shift_element(s).expect("element")];
        (e.from, e.to)
    };
    assert_eq!(ends("FC1"), (None, id("b2")));
    assert_eq!(ends("FC2"), (None, id("a1")));
    assert_eq!(ends("FC3"), (Some(id("b2")), id("c1a3")));
    assert_eq!(ends("FC4"), (None, id("b3c4")));
    assert_eq!(ends("FC5"), (Some(id("in")), id("b3c4")));
    assert_eq!(ends("FC6"), (Some(id("in")), id("a4")));
    assert!(t.shift_elements[0].is_brake());
    let fc1 = t.shift_elements[0].hydraulic().expect("a brake");
    assert_eq!(fc1.friction, 0);
    assert_eq!(fc1.valve_lag, DEFAULT_VALVE_LAG);
    assert_eq!(fc1.max_pressure, DEFAULT_MAX_PRESSURE);
    let f_n: f64 = 20e5 * 0.016 - 1500.0;
    let sigma1 = 2.0 * (5000.0 * 0.010 / (f_n * 0.09 * 8.0)).sqrt();
    assert!(
        close(fc1.sigma1, sigma1, 1e-12),
        "brake: J of the braked member"
    );
    let fc3 = t.shift_elements[2].hydraulic().expect("a clutch");
    assert_eq!(fc3.valve_lag, 0.03);
    let f_n = 20e5 * 0.012 - 1200.0;
    let sigma1 = 2.0 * (5000.0 * 0.010_f64.min(0.015) / (f_n * 0.1 * 6.0)).sqrt();
    assert!(
        close(fc3.sigma1, sigma1, 1e-12),
        "clutch: smaller J of its ends"
    );
    let fc4 = t.shift_elements[3].hydraulic().expect("a brake");
    assert_eq!(fc4.max_pressure, 18e5);
    let f_n: f64 = 18e5 * 0.02 - 2000.0;
    let sigma1 = 2.0 * (5000.0 * 0.025 / (f_n * 0.12 * 10.0)).sqrt();
    assert!(
        close(fc4.sigma1, sigma1, 1e-12),
        "uses the declared max_pressure"
    );
    assert_eq!(
        t.shift_elements[4].hydraulic().unwrap().sigma1,
        0.5,
        "declared"
    );

    // Friction, engine (rpm → rad/s), driveline.
    assert_eq!(t.frictions[0].name, "paper_steel");
    assert_eq!(t.frictions[0].curve[3], (10.0, 0.125));
    let engine = t.engine.as_ref().expect("engine");
    assert_eq!(engine.member, id("in"));
    assert!(close(
        engine.curve[0].0,
        800.0 * std::f64::consts::PI / 30.0,
        1e-12
    ));
    assert_eq!(engine.curve[0].1, 350.0);
    assert_eq!(t.shafts.len(), 2);
    assert_eq!((t.shafts[0].from, t.shafts[0].to), (id("c3b4"), 0));
    assert_eq!((t.shafts[1].from, t.shafts[1].to), (id("c3b4"), 1));
    assert_eq!(t.shafts[1].ratio, 3.07);
    assert_eq!(t.wheels[1].name, "rear");
    assert_eq!(t.wheels[0].tire, [10.0, 1.9, 1.0, 0.97, 0.5]);
    let v = t.vehicle.as_ref().expect("vehicle");
    assert_eq!((v.front, v.rear), (0, 1));
    assert_eq!(v.mass, 3500.0);

    // Shift matrix.
    let gear_names: Vec<&str> = t.gears.iter().map(|g| g.name.as_str()).collect();
    assert_eq!(
        gear_names,
        ["R", "1", "2", "3", "4", "5", "6", "7", "8", "9"]
    );
    let fc = |s: &str| t.shift_element(s).expect("element");
    assert_eq!(t.gears[5].elements, [fc("FC2"), fc("FC3"), fc("FC6")]);
}

#[test]
fn nine_speed_graph() {
    let t = resolve(NINE_SPEED);
    let g = &t.graph;
    // Counted from models/nine_speed.gear by hand: the housing, 8 members
    // and 2 wheels; 4 gear sets, 6 clutches and brakes, the engine, 2
    // shafts and the vehicle.
    assert_eq!(g.node_count(), 1 + 8 + 2 + (4 + 6 + 1 + 2 + 1));
    // 3 ports per gear set, 2 per shift element, the engine's drive and
    // mounts, each shaft's two ends, the vehicle's two wheels.
    assert_eq!(g.edge_count(), 4 * 3 + 6 * 2 + 2 + 2 * 2 + 2);
    for (i, &node) in t.member_nodes.iter().enumerate() {
        assert_eq!(g[node], Node::Member(i));
    }
    let element = |kind, index| Element { kind, index };
    let id = |name: &str| t.member(name).expect("member");
    // EG3's ports, by edge label.
    let eg3 = element(Kind::GearSet, 2);
    assert_eq!(t.element_name(eg3), "EG3");
    let far = |e: Element, port| t.port(e, port).map(|(_, n)| g[n]);
    for (port, member) in [
        (Port::Sun, "c1a3"),
        (Port::Carrier, "b3c4"),
        (Port::Ring, "c3b4"),
    ] {
        assert_eq!(far(eg3, port), Some(Node::Member(id(member))), "{port:?}");
    }
    assert_eq!(g.edges(t.element_node(eg3).expect("EG3 node")).count(), 3);
    // FC1 is a brake: its `from` side is the housing.
    let fc1 = t.shift_element_ref(0).expect("FC1");
    assert_eq!((fc1.kind, t.element_name(fc1)), (Kind::Clutch, "FC1"));
    assert_eq!(far(fc1, Port::From), Some(Node::Housing));
    // The engine drives the input; the shafts end on wheels.
    let engine = element(Kind::Engine, 0);
    assert_eq!(far(engine, Port::Drive), Some(Node::Member(t.input)));
    let shaft = element(Kind::Shaft, 0);
    assert!(matches!(far(shaft, Port::To), Some(Node::Wheel(_))));
    // Every member is a node some element touches.
    for &node in &t.member_nodes {
        assert!(g.neighbors(node).next().is_some(), "{}", t.node_name(node));
    }
}

#[test]
fn nine_speed_gears_have_one_dof_and_the_table_ratios() {
    let t = resolve(NINE_SPEED);
    let table = [
        -5.9512, 5.5970, 3.0222, 2.0699, 1.5110, 1.2050, 1.0000, 0.8546, 0.7473, 0.6593,
    ];
    for (gear, expected) in table.into_iter().enumerate() {
        assert_eq!(dof(&t, gear), 1, "gear {}", t.gears[gear].name);
        let i = ratio(&t, gear);
        assert!(close(i, expected, 2e-4), "gear {}: {i}", t.gears[gear].name);
    }
}

#[test]
fn simpson_resolves_with_its_ratios() {
    let t = resolve(SIMPSON);
    assert_eq!(t.input, t.member("inp").expect("inp"));
    assert_eq!(t.outputs, [t.member("carrier_ring").expect("output")]);
    let sun = t.member("sun").expect("sun");
    assert_eq!(t.gearsets[0].ports[0], sun);
    assert_eq!(t.gearsets[1].ports[0], sun, "the sun is shared");
    assert_eq!(t.gearsets[1].ports[2], t.gearsets[0].ports[1]);
    assert!(close(t.gearsets[0].k, 2.4, 1e-12));
    assert_eq!(t.loads.len(), 1);
    assert_eq!(t.loads[0].member, t.outputs[0]);
    assert!(t.vehicle.is_none() && t.wheels.is_empty());
    let k: f64 = 2.4;
    let table = [(2.0 * k + 1.0) / k, (k + 1.0) / k, 1.0, -k];
    for (gear, expected) in table.into_iter().enumerate() {
        assert_eq!(dof(&t, gear), 1, "gear {}", t.gears[gear].name);
        assert!(
            close(ratio(&t, gear), expected, 1e-9),
            "gear {}",
            t.gears[gear].name
        );
    }
}

#[test]
fn base_model_is_valid() {
    let t = resolve(BASE);
    assert_eq!(dof(&t, 0), 1);
    assert_eq!(t.shift_elements[0].from, None);
}

#[test]
fn shaft_ratio_defaults_to_one() {
    let t = resolve(&with_vehicle(""));
    assert_eq!(t.shafts[0].ratio, DEFAULT_SHAFT_RATIO);
    assert_eq!(t.shafts[1].to, 1);
}

#[test]
fn double_pinion_damping_default() {
    let src = base_with(": simple", ": double_pinion");
    let t = resolve(&src);
    let set = &t.gearsets[0];
    assert!(close(set.k, 3.0, 1e-12));
    let n = set.discrepancy_coefficients();
    let inv_j = n[0] * n[0] / 0.1 + n[1] * n[1] / 0.2 + n[2] * n[2] / 0.05;
    assert!(close(set.damping, 2.0 * (5e5 / inv_j).sqrt(), 1e-12));
}

// ---------------------------------------------------------------------------
// Names

#[test]
fn unknown_member() {
    let src = base_with("ring: r,", "ring: b7,");
    let errors = check_errors(&src);
    assert_eq!(errors.len(), 1, "{errors:?}");
    assert_eq!(errors[0].message, "unknown member `b7`");
    assert_eq!(pos(errors[0].span), loc(&src, "b7", 1));
}

#[test]
fn unknown_member_suggests_a_close_name() {
    let src = base_with("brake B1 on r", "brake B1 on rr");
    single_error(&src, "unknown member `rr`; did you mean `r`?", "rr", 1);
}

#[test]
fn name_of_the_wrong_kind() {
    let src = base_with("brake B1 on r", "brake B1 on EG1");
    single_error(&src, "`EG1` is a gear set, not a member", "EG1", 2);
}

#[test]
fn unknown_friction_material() {
    let src = base_with("friction: f,", "friction: paper,");
    single_error(&src, "unknown friction material `paper`", "paper", 1);
}

#[test]
fn unknown_shift_element_in_a_gear() {
    let src = base_with("1: B1", "1: B2");
    single_error(
        &src,
        "unknown shift element `B2`; did you mean `B1`?",
        "B2",
        1,
    );
}

#[test]
fn unknown_wheel() {
    let src = with_vehicle("").replacen("to rw", "to rear", 1);
    let errors = check_errors(&src);
    let messages: Vec<&str> = errors.iter().map(|d| d.message.as_str()).collect();
    assert_eq!(
        messages,
        [
            "unknown wheel `rear`",
            "wheel `rw` is not driven by any shaft"
        ]
    );
    assert_eq!(pos(errors[0].span), loc(&src, "rear", 1));
    assert_eq!(pos(errors[1].span), loc(&src, "rw", 1));
}

#[test]
fn duplicate_name_across_kinds() {
    let src = base_with("brake B1 on r", "brake r on r").replacen("1: B1", "1: r", 1);
    single_error(
        &src,
        "duplicate name `r` (first declared as a member at line 4)",
        "r on",
        1,
    );
}

#[test]
fn duplicate_member() {
    let src = base_with("member r {", "member out { inertia: 1 }\nmember r {");
    single_error(
        &src,
        "duplicate name `out` (first declared as a member at line 3)",
        "out",
        2,
    );
}

#[test]
fn unused_member() {
    let src = format!("{BASE}member x {{ inertia: 1 }}\n");
    single_error(&src, "member `x` is not connected to any element", "x", 1);
}

#[test]
fn members_connected_only_by_a_freewheel_or_a_converter_are_connected() {
    // Before the kinds answered `connects` in one exhaustive match, the
    // check listed gear sets, shift elements, engines, loads and shafts by
    // hand and called these members unconnected.
    let src = format!(
        "{BASE}member x {{ inertia: 1 }}\nfreewheel F on x {{ capacity: 100 }}\n\
         member p {{ inertia: 0.1 }}\nmember q {{ inertia: 0.1 }}\n\
         torque_converter TC from p to q {{ torque_factor: [0 => 4e-3, 1 => 0], \
         torque_ratio: [0 => 2, 1 => 1] }}\n"
    );
    let model = parse_str(&src).unwrap_or_else(|e| panic!("parse errors:\n{e}"));
    // The floating converter pair may be reported for other reasons (a free
    // degree of freedom in the gear); never as unconnected.
    if let Err(e) = check(&model) {
        let unconnected: Vec<_> = (e.errors.iter())
            .filter(|d| d.message.contains("not connected"))
            .collect();
        assert!(unconnected.is_empty(), "{unconnected:?}");
    }
}

// ---------------------------------------------------------------------------
// Structure

#[test]
fn gear_set_uses_a_member_twice() {
    let src = base_with("ring: r,", "ring: inp,") + "load l on r { viscous: 1 }\n";
    single_error(
        &src,
        "gear set `EG1` uses member `inp` twice (as sun and as ring)",
        "inp",
        3,
    );
}

#[test]
fn clutch_with_both_ends_on_one_member() {
    let src = base_with("brake B1 on r", "clutch B1 from r to r");
    single_error(
        &src,
        "clutch `B1` cannot act: both ends are member `r`",
        "r {",
        2,
    );
}

#[test]
fn no_input_member() {
    let src = base_with("input member", "member");
    single_error(&src, "model `M` has no `input member`", "M", 1);
}

#[test]
fn two_input_members() {
    let src = base_with("member r", "input member r");
    single_error(
        &src,
        "second input member `r`: a model has exactly one `input member` (the first is `inp`)",
        "r {",
        1,
    );
}

#[test]
fn no_output_member() {
    let src = base_with("output member", "member");
    single_error(&src, "model `M` has no `output member`", "M", 1);
}

#[test]
fn engine_must_drive_the_input() {
    let src = format!("{BASE}engine on out {{ torque: [0 => 100] }}\n");
    single_error(
        &src,
        "the engine must drive the input member `inp`, not `out`",
        "out {",
        2,
    );
}

#[test]
fn at_most_one_engine() {
    let src = format!(
        "{BASE}engine on inp {{ torque: [0 => 100] }}\nengine on inp {{ torque: [0 => 100] }}\n"
    );
    single_error(
        &src,
        "second engine: a model has at most one engine",
        "engine",
        2,
    );
}

#[test]
fn engine_speeds_increase() {
    let src = format!("{BASE}engine on inp {{ torque: [1000 => 100, 3000 => 200, 2000 => 0] }}\n");
    single_error(
        &src,
        "engine speeds must be strictly increasing (2000 rpm after 3000 rpm)",
        "2000",
        1,
    );
}

#[test]
fn at_most_one_vehicle() {
    let src = with_vehicle(
        "vehicle bus { mass: 9000, wheelbase: 5, cg_to_front: 2, cg_height: 1, drag: 1, front: fw, rear: rw }\n",
    );
    single_error(
        &src,
        "second vehicle `bus`: a model has at most one vehicle",
        "bus",
        1,
    );
}

#[test]
fn at_most_one_gears_block() {
    let src = format!("{BASE}gears {{ 2: B1 }}\n");
    single_error(
        &src,
        "second `gears` block: declare the whole shift matrix in one block",
        "gears",
        2,
    );
}

#[test]
fn gear_names_an_element_twice() {
    let src = base_with("1: B1", "1: B1 B1");
    single_error(&src, "gear `1` names `B1` twice", "B1", 3);
}

#[test]
fn duplicate_gear() {
    let src = base_with("1: B1", "1: B1, 1: B1");
    single_error(&src, "duplicate gear `1`", "1: B1", 2);
}

#[test]
fn shaft_from_a_wheel() {
    let src = with_vehicle("").replacen("from out to fw", "from rw to fw", 1);
    let errors = check_errors(&src);
    assert_eq!(errors[0].message, "`rw` is a wheel, not a member");
    assert_eq!(pos(errors[0].span), loc(&src, "rw", 1));
}

#[test]
fn shaft_to_a_member() {
    let src = with_vehicle("shaft s3 from out to r { stiffness: 1, damping: 1 }\n");
    single_error(&src, "`r` is a member, not a wheel", "r {", 3);
}

#[test]
fn wheel_driven_by_two_shafts() {
    let src = with_vehicle("shaft s3 from out to fw { stiffness: 1, damping: 1 }\n");
    single_error(
        &src,
        "wheel `fw` is already driven by shaft `s1`; each wheel is driven by exactly one shaft",
        "fw {",
        3,
    );
}

#[test]
fn wheel_not_driven() {
    let src = with_vehicle("").replacen("to rw", "to fw", 1);
    let errors = check_errors(&src);
    let messages: Vec<&str> = errors.iter().map(|d| d.message.as_str()).collect();
    assert_eq!(
        messages,
        [
            "wheel `fw` is already driven by shaft `s1`; each wheel is driven by exactly one shaft",
            "wheel `rw` is not driven by any shaft",
        ]
    );
    assert_eq!(pos(errors[1].span), loc(&src, "rw", 1));
}

#[test]
fn wheels_need_a_vehicle() {
    let full = with_vehicle("");
    let cut = full.find("vehicle car").expect("vehicle");
    let src = &full[..cut];
    let errors = check_errors(src);
    let messages: Vec<&str> = errors.iter().map(|d| d.message.as_str()).collect();
    assert_eq!(
        messages,
        [
            "wheel `fw` needs a `vehicle` (none is declared)",
            "wheel `rw` needs a `vehicle` (none is declared)",
        ]
    );
    assert_eq!(pos(errors[0].span), loc(src, "fw {", 2));
}

#[test]
fn wheel_not_carried_by_the_vehicle() {
    let src = with_vehicle(
        "shaft s3 from out to spare { stiffness: 1, damping: 1 }\n\
         wheel spare { inertia: 1, radius: 0.3, rolling: 0, tire: { b: 1, c: 1, d: 1, e: 0, v_min: 1 } }\n",
    );
    single_error(
        &src,
        "wheel `spare` is not an axle of vehicle `car` (its `front` or `rear`)",
        "spare {",
        2,
    );
}

#[test]
fn vehicle_with_one_wheel_for_both_axles() {
    let src = with_vehicle("").replacen("rear: rw", "rear: fw", 1);
    let errors = check_errors(&src);
    let messages: Vec<&str> = errors.iter().map(|d| d.message.as_str()).collect();
    assert_eq!(
        messages,
        [
            "wheel `rw` is not an axle of vehicle `car` (its `front` or `rear`)",
            "vehicle `car` uses wheel `fw` for both axles",
        ]
    );
}

// ---------------------------------------------------------------------------
// Numbers

#[test]
fn nonpositive_inertia() {
    let src = base_with("inertia: 0.05", "inertia: -0.05");
    single_error(
        &src,
        "inertia of member `r` must be positive (got -0.05)",
        "-0.05",
        1,
    );
}

#[test]
fn nonpositive_teeth() {
    let src = base_with("30 / 90", "0 / 90");
    single_error(
        &src,
        "sun teeth of gear set `EG1` must be a positive integer (got 0)",
        "0 / 90",
        1,
    );
}

#[test]
fn fractional_teeth() {
    let src = base_with("30 / 90", "30 / 90.5");
    single_error(
        &src,
        "ring teeth of gear set `EG1` must be a positive integer (got 90.5)",
        "90.5",
        1,
    );
}

#[test]
fn ring_teeth_exceed_sun_teeth() {
    let src = base_with("30 / 90", "30 / 30");
    single_error(
        &src,
        "ring teeth of gear set `EG1` must exceed its sun teeth (30 ≤ 30)",
        "30 }",
        1,
    );
}

#[test]
fn nonpositive_gear_set_stiffness_and_negative_damping() {
    let src = base_with(
        "teeth: 30 / 90",
        "teeth: 30 / 90, stiffness: 0, damping: -1",
    );
    let errors = check_errors(&src);
    let got: Vec<(&str, (usize, usize))> = errors
        .iter()
        .map(|d| (d.message.as_str(), pos(d.span)))
        .collect();
    assert_eq!(
        got,
        [
            (
                "stiffness of gear set `EG1` must be positive (got 0)",
                loc(&src, "0, damping", 1)
            ),
            (
                "damping of gear set `EG1` must not be negative (got -1)",
                loc(&src, "-1", 1)
            ),
        ]
    );
}

#[test]
fn nonpositive_radius() {
    let src = base_with("radius: 0.1", "radius: 0");
    single_error(
        &src,
        "radius of brake `B1` must be positive (got 0)",
        "0, piston",
        1,
    );
}

#[test]
fn plates_must_be_a_positive_integer() {
    let src = base_with("plates: 2", "plates: 2.5");
    single_error(
        &src,
        "plates of brake `B1` must be a positive integer (got 2.5)",
        "2.5",
        1,
    );
}

#[test]
fn nonpositive_piston_area() {
    let src = base_with("piston: 0.01", "piston: -0.01");
    single_error(
        &src,
        "piston area of brake `B1` must be positive (got -0.01)",
        "-0.01",
        1,
    );
}

#[test]
fn negative_spring_force() {
    let src = base_with("spring: 100", "spring: -100");
    single_error(
        &src,
        "spring force of brake `B1` must not be negative (got -100)",
        "-100",
        1,
    );
}

#[test]
fn nonpositive_valve_lag_and_max_pressure() {
    let src = base_with("spring: 100", "spring: 100, valve_lag: 0, max_pressure: -1");
    let errors = check_errors(&src);
    let got: Vec<&str> = errors.iter().map(|d| d.message.as_str()).collect();
    assert_eq!(
        got,
        [
            "valve_lag of brake `B1` must be positive (got 0)",
            "max_pressure of brake `B1` must be positive (got -1)",
        ]
    );
    assert_eq!(pos(errors[1].span), loc(&src, "-1", 1));
}

#[test]
fn spring_stronger_than_the_piston() {
    // 20 bar · 0.01 m² = 20 kN.
    let src = base_with("spring: 100", "spring: 25000");
    single_error(
        &src,
        "spring force exceeds the maximum clamp force of brake `B1` (25000 N ≥ max_pressure · piston = 20000 N)",
        "25000",
        1,
    );
}

#[test]
fn nonpositive_sigma0() {
    let src = base_with("sigma0: 1000", "sigma0: 0");
    single_error(
        &src,
        "sigma0 of friction `f` must be positive (got 0)",
        "0 }",
        1,
    );
}

#[test]
fn friction_curve_must_increase() {
    let src = base_with("[0 => 0.1, 1 => 0.12]", "[0 => 0.1, 1 => 0.12, 1 => 0.13]");
    single_error(
        &src,
        "slip speeds of friction `f` must be strictly increasing (1 after 1)",
        "1 => 0.13",
        1,
    );
}

#[test]
fn friction_coefficients_are_positive() {
    let src = base_with("1 => 0.12", "1 => 0");
    single_error(
        &src,
        "friction coefficient in friction `f` must be positive (got 0)",
        "0]",
        1,
    );
}

#[test]
fn friction_curve_is_not_empty() {
    let src = base_with("[0 => 0.1, 1 => 0.12]", "[]");
    single_error(
        &src,
        "friction curve of `f` needs at least one point",
        "f {",
        1,
    );
}

#[test]
fn negative_viscous_load() {
    let src = format!("{BASE}load l on out {{ viscous: -2 }}\n");
    single_error(
        &src,
        "viscous coefficient of load `l` must not be negative (got -2)",
        "-2",
        1,
    );
}

#[test]
fn vehicle_numbers() {
    let src = with_vehicle("")
        .replacen("mass: 1500", "mass: 0", 1)
        .replacen("cg_to_front: 1.2", "cg_to_front: 2.7", 1)
        .replacen("drag: 0.4", "drag: -0.4", 1);
    let errors = check_errors(&src);
    let got: Vec<(&str, (usize, usize))> = errors
        .iter()
        .map(|d| (d.message.as_str(), pos(d.span)))
        .collect();
    assert_eq!(
        got,
        [
            (
                "mass of vehicle `car` must be positive (got 0)",
                loc(&src, "0, wheelbase", 1)
            ),
            (
                "cg_to_front of vehicle `car` must lie strictly between 0 and the wheelbase 2.7 (got 2.7)",
                loc(&src, "2.7, cg_height", 1)
            ),
            (
                "drag of vehicle `car` must not be negative (got -0.4)",
                loc(&src, "-0.4", 1)
            ),
        ]
    );
}

#[test]
fn nonpositive_wheelbase() {
    let src = with_vehicle("").replacen("wheelbase: 2.7", "wheelbase: 0", 1);
    single_error(
        &src,
        "wheelbase of vehicle `car` must be positive (got 0)",
        "0, cg_to_front",
        1,
    );
}

#[test]
fn wheel_numbers() {
    let src = with_vehicle("").replacen(
        "inertia: 3, radius: 0.37, rolling: 0.012",
        "inertia: 0, radius: -0.37, rolling: -0.012",
        1,
    );
    let errors = check_errors(&src);
    let got: Vec<&str> = errors.iter().map(|d| d.message.as_str()).collect();
    assert_eq!(
        got,
        [
            "inertia of wheel `fw` must be positive (got 0)",
            "radius of wheel `fw` must be positive (got -0.37)",
            "rolling resistance of wheel `fw` must not be negative (got -0.012)",
        ]
    );
    assert_eq!(pos(errors[1].span), loc(&src, "-0.37", 1));
}

#[test]
fn shaft_numbers() {
    let src = with_vehicle("").replacen(
        "stiffness: 1e4, damping: 50 }",
        "stiffness: 0, damping: -50, ratio: 0 }",
        1,
    );
    let errors = check_errors(&src);
    let got: Vec<&str> = errors.iter().map(|d| d.message.as_str()).collect();
    assert_eq!(
        got,
        [
            "stiffness of shaft `s1` must be positive (got 0)",
            "damping of shaft `s1` must not be negative (got -50)",
            "ratio of shaft `s1` must be positive (got 0)",
        ]
    );
}

// ---------------------------------------------------------------------------
// Everything at once

#[test]
fn several_mistakes_are_all_reported_in_source_order() {
    let src = "\
model M;
input member inp { inertia: 0.1 }
output member out { inertia: -0.2 }
member r { inertia: 0.05 }
member lonely { inertia: 1 }
gearset EG1: simple { sun: inp, carrier: out, ring: rr, teeth: 30 / 90 }
gearset EG2: simple { sun: inp, carrier: out, ring: inp, teeth: 90 / 30 }
friction f { curve: [0 => 0.1], sigma0: 1000 }
brake B1 on r { friction: f, plates: 2, radius: 0.1, piston: 0.01, spring: 100 }
clutch C1 from r to r { friction: f, plates: 2, radius: 0.1, piston: 0.01, spring: 100 }
member B1 { inertia: 1 }
gears { 1: B1 C2 }
";
    let errors = check_errors(src);
    let got: Vec<(&str, (usize, usize))> = errors
        .iter()
        .map(|d| (d.message.as_str(), pos(d.span)))
        .collect();
    let expected = [
        (
            "inertia of member `out` must be positive (got -0.2)",
            loc(src, "-0.2", 1),
        ),
        (
            "member `lonely` is not connected to any element",
            loc(src, "lonely", 1),
        ),
        ("unknown member `rr`; did you mean `r`?", loc(src, "rr", 1)),
        (
            "gear set `EG2` uses member `inp` twice (as sun and as ring)",
            loc(src, "inp, teeth", 1),
        ),
        (
            "ring teeth of gear set `EG2` must exceed its sun teeth (30 ≤ 90)",
            loc(src, "30 }", 1),
        ),
        (
            "clutch `C1` cannot act: both ends are member `r`",
            loc(src, "r {", 3),
        ),
        (
            "duplicate name `B1` (first declared as a shift element at line 9)",
            loc(src, "B1 {", 1),
        ),
        (
            "member `B1` is not connected to any element",
            loc(src, "B1 {", 1),
        ),
        (
            "unknown shift element `C2`; did you mean `C1`?",
            loc(src, "C2", 1),
        ),
    ];
    assert_eq!(got, expected);
}
