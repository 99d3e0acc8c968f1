//! Generated models reach the kinematic ratio of the analysis when simulated
//! to steady state: a simple set and a double-pinion set (its own Willis
//! relation), each sun-driven with the ring braked and the carrier loaded,
//! plus the Simpson three-speed in every gear.

use orrery::compiler::analysis::kinematics;
use orrery::runtime::{Integrator, Method, Options};

orrery::transmission! {
    /// Sun driven, ring braked, carrier out: i = 1 + k.
    pub model SimpleStage;
    input member sun { inertia: 0.02 }
    member ring { inertia: 0.05 }
    output member carrier { inertia: 0.1 }
    gearset P: simple { sun: sun, carrier: carrier, ring: ring, teeth: 30 / 90 }
    friction wet { curve: [0 => 0.10, 2 => 0.12, 20 => 0.125], sigma0: 3000 }
    brake B on ring { friction: wet, plates: 4, radius: 0.1, piston: 0.01, spring: 1000 }
    engine on sun { torque: [0 => 100, 6000 => 100] }
    load drag on carrier { viscous: 2.0 }
    gears { 1: B }
}

orrery::transmission! {
    /// Double-pinion set, sun driven, ring braked, carrier out: i = 1 − k.
    pub model DoublePinionStage;
    input member sun { inertia: 0.02 }
    member ring { inertia: 0.05 }
    output member carrier { inertia: 0.1 }
    gearset P: double_pinion { sun: sun, carrier: carrier, ring: ring, teeth: 30 / 90 }
    friction wet { curve: [0 => 0.10, 2 => 0.12, 20 => 0.125], sigma0: 3000 }
    brake B on ring { friction: wet, plates: 4, radius: 0.1, piston: 0.01, spring: 1000 }
    engine on sun { torque: [0 => 100, 6000 => 100] }
    load drag on carrier { viscous: 2.0 }
    gears { 1: B }
}

/// Integrates from rest for `t_end` seconds with the inputs held.
fn settle<S: orrery::runtime::System<N>, const N: usize>(mut sys: S, t_end: f64) -> [f64; N] {
    let mut x = [0.0; N];
    let opts = Options::new(Method::Rodas4)
        .with_tol(1e-8, 1e-10)
        .with_h0(1e-6);
    let mut integrator = Integrator::new(opts).unwrap();
    integrator
        .integrate(&mut sys, 0.0, &mut x, t_end, &mut ())
        .unwrap_or_else(|e| panic!("{e}"));
    x
}

#[test]
fn simple_set_reaches_one_plus_k() {
    let x = settle(simple_stage::SimpleStage::new([1.0, 20e5]), 2.0);
    let ratio = x[simple_stage::state::omega_sun] / x[simple_stage::state::omega_carrier];
    assert!((ratio - 4.0).abs() < 1e-4, "ratio {ratio}");
    // At steady state the load takes the engine torque × ratio: 100·4/2 rad/s.
    let w_out = x[simple_stage::state::omega_carrier];
    assert!((w_out - 200.0).abs() < 0.5, "carrier speed {w_out} rad/s");
}

#[test]
fn double_pinion_set_reaches_one_minus_k() {
    let sys = double_pinion_stage::DoublePinionStage::new([1.0, 20e5]);
    let x = settle(sys, 2.0);
    let ratio =
        x[double_pinion_stage::state::omega_sun] / x[double_pinion_stage::state::omega_carrier];
    assert!((ratio - (1.0 - 3.0)).abs() < 1e-4, "ratio {ratio}");
}

#[test]
fn simpson_reaches_the_analysis_ratio_in_every_gear() {
    use orrery::models::simpson::{self, Simpson};
    let compiled = orrery::compiler::compile_str(orrery::models::SIMPSON_SOURCE).unwrap();
    let topo = &compiled.topology;
    for gear in &topo.gears {
        let expected = kinematics(topo, &gear.elements).ratio.unwrap();
        let mut u = [0.0; simpson::M];
        u[simpson::input::throttle] = 0.5;
        for &e in &gear.elements {
            u[1 + e] = 20e5;
        }
        let x = settle(Simpson::new(u), 3.0);
        let ratio = x[simpson::state::omega_inp] / x[simpson::state::omega_out];
        assert!(
            (ratio / expected - 1.0).abs() < 1e-4,
            "gear {}: simulated {ratio}, kinematic {expected}",
            gear.name
        );
    }
}
