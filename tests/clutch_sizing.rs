//! The clutch geometry of models/nine_speed.gear follows docs/reference/nine-speed.md's
//! sizing rule, checked with the project's statics analysis: at 20 bar and
//! μ = 0.125 each element's static capacity is 1.3 × the largest torque it
//! carries in any gear with 700 N·m at the input.

use orrery::compiler::analysis::clutch_sizing;
use orrery::compiler::compile_str;

#[test]
fn every_element_holds_1_3_times_its_largest_static_torque() {
    let compiled = compile_str(orrery::models::NINE_SPEED_SOURCE).unwrap();
    let sizing = clutch_sizing(&compiled.topology, 700.0, 20e5, 0.125, 1.3);
    assert_eq!(sizing.len(), 6);
    for s in &sizing {
        eprintln!(
            "{}: {:.3} × T_in in gear {}, required {:.1} N·m, capacity {:.1} N·m, piston for the rule {:.6} m²",
            s.name, s.torque_per_input, s.gear, s.required, s.capacity, s.piston_for_requirement
        );
        assert!(s.required > 0.0, "{} carries no torque in any gear", s.name);
        // Sized to the rule: not short of it, and not more than 0.5 % over.
        assert!(
            s.capacity >= s.required * 0.9999 && s.capacity <= s.required * 1.005,
            "{}: capacity {:.1} N·m for a requirement of {:.1} N·m",
            s.name,
            s.capacity,
            s.required
        );
    }
    // The largest torques are the reference table's (docs/reference/nine-speed.md): FC4 in
    // reverse 7.963, FC1 and FC3 3.905, FC6 1.370 in 3rd, FC5 1.144 in 7th,
    // FC2 1.012.
    let get = |n: &str| sizing.iter().find(|s| s.name == n).unwrap();
    for (name, torque, gear) in [
        ("FC1", 3.905, "1"),
        ("FC2", 1.012, "R"),
        ("FC3", 3.905, "R"),
        ("FC4", 7.963, "R"),
        ("FC5", 1.144, "7"),
        ("FC6", 1.370, "3"),
    ] {
        let s = get(name);
        assert!(
            (s.torque_per_input - torque).abs() < 1e-3,
            "{name}: {}",
            s.torque_per_input
        );
        assert_eq!(s.gear, gear, "{name}");
    }
}
