//! The `transmission!` macro compiles a declaration inline into the same kind
//! of model the build script makes from `.gear` files.

use orrery::runtime::System;

orrery::transmission! {
    /// A single planetary stage on a test rig: sun driven, ring braked,
    /// carrier output (ratio 1 + k).
    pub model Stage;

    input member sun { inertia: 0.02 }
    member ring { inertia: 0.05 }
    output member carrier { inertia: 0.1 }

    gearset P1: simple { sun: sun, carrier: carrier, ring: ring, teeth: 30 / 90 }
    friction wet { curve: [0 => 0.10, 2 => 0.12, 20 => 0.125], sigma0: 3000 }
    brake B on ring { friction: wet, plates: 4, radius: 0.1, piston: 0.01, spring: 1000 }
    engine on sun { torque: [0 => 100, 6000 => 100] }
    load drag on carrier { viscous: 0.8 }

    gears { 1: B }
}

#[test]
fn the_macro_generates_a_model_with_named_states_and_outputs() {
    assert_eq!(stage::STATE_NAMES[stage::state::omega_sun], "omega_sun");
    assert_eq!(stage::INPUT_NAMES, ["throttle", "p_cmd_B"]);
    assert!(stage::OUTPUT_NAMES.contains(&"T_B"));
    assert!(stage::LISTING.contains("J_carrier · ω̇_carrier = T_b1 − T_drag"));
    let p = stage::Params::default();
    assert_eq!(p.k_P1, 3.0);
    assert_eq!(p.J_carrier, 0.1);
}

#[test]
fn locked_stage_balances_at_the_kinematic_ratio() {
    // Rigid kinematics with the ring held: ω_sun = (1 + k)·ω_carrier. In a
    // state that satisfies them, with the compliance pre-loaded to carry the
    // load torque, the gear-set torques balance the members.
    let model = stage::Stage::new([0.0, 20e5]);
    let mut x = [0.0; stage::N];
    let w_out = 10.0;
    x[stage::state::omega_carrier] = w_out;
    x[stage::state::omega_sun] = 4.0 * w_out;
    x[stage::state::p_B] = 20e5;
    let mut dx = [0.0; stage::N];
    model.rhs(0.0, &x, &mut dx);
    // Kinematically consistent speeds: no twist rate of the compliant carrier.
    assert!(
        dx[stage::state::theta_P1].abs() < 1e-12,
        "{}",
        dx[stage::state::theta_P1]
    );
    // Pressure at its command: no pressure rate.
    assert_eq!(dx[stage::state::p_B], 0.0);
}

/// The macro's model implements `orrery_runtime::Model` too: its
/// description carries the declaration (as the tokens' text, which compiles
/// to the same model) and its trait functions are the generated ones.
#[test]
fn the_macro_model_implements_the_model_trait() {
    use orrery::runtime::Model;
    let model = stage::Stage::new([0.0, 20e5]);
    let d = Model::description(&model);
    assert_eq!(d.name, "Stage");
    let names: Vec<&str> = d.states.iter().map(|v| v.name).collect();
    assert_eq!(names, stage::STATE_NAMES);
    let brake = d.shift_element("B").expect("brake B is described");
    let b = &d.shift_elements[brake.index()];
    assert!(b.is_brake());
    assert_eq!(d.members[b.to.index()].name, "ring");
    assert_eq!(d.inputs[b.command.index()].name, "p_cmd_B");
    // The source text is the macro input; it compiles to the same model.
    let recompiled = orrery::compiler::compile_str(d.source).expect("the source text compiles");
    assert_eq!(recompiled.listing(), stage::LISTING);
    // Through the trait with explicit inputs, as through System with them
    // as signals.
    let mut x = [0.0; stage::N];
    x[stage::state::omega_sun] = 40.0;
    x[stage::state::omega_carrier] = 9.0;
    x[stage::state::p_B] = 20e5;
    let (mut a, mut b) = ([0.0; stage::N], [0.0; stage::N]);
    Model::rhs(&model, 0.0, &x, &[0.0, 20e5], &[0.0; stage::M], &mut a);
    System::rhs(&model, 0.0, &x, &mut b);
    assert_eq!(a, b);
    assert!(a[stage::state::omega_sun] != 0.0);
}
