//! The firmware's fixed 1 ms steps (the regularised model, commands held
//! over each step) through the paper's three scenarios, against the exact
//! model integrated adaptively at rtol 1e-8 with the commands as continuous
//! ramps: every step succeeds, every lock-up happens within 5 ms of the
//! reference's, every member speed stays within 1 % of its range of the
//! reference's, and the energy balance of the fixed-step run closes to
//! 1e-3 of the engine work.

mod common;

use common::worst_speed_deviation;
use common::{Stepper, Trace, energy_balance, initial_state, run, worst_lock_offset};
use orrery::sim::Scenario;

fn check(name: &str) -> (Trace, Trace) {
    let sc = Scenario::built_in(name).expect("built-in scenario");
    let fixed = run(&sc, Stepper::Fixed);
    let reference = run(&sc, Stepper::Reference);
    let x0 = initial_state(&sc);
    let lock = worst_lock_offset(&fixed, &reference);
    let (speed, which) = worst_speed_deviation(&fixed, &reference);
    let (engine, residual) = energy_balance(&fixed, &x0);
    let (ref_engine, ref_residual) = energy_balance(&reference, &x0);
    eprintln!(
        "{name}: {} fixed steps, reference {} steps; {} lock-ups, worst offset {:.1} ms; \
         worst member speed deviation {:.3} % of its range ({which}); energy balance \
         residual {:.2e} of {engine:.0} J (reference {:.2e} of {ref_engine:.0} J)",
        fixed.steps,
        reference.steps,
        reference.locks.len(),
        lock * 1e3,
        speed * 100.0,
        residual / engine,
        ref_residual / ref_engine,
    );
    assert!(!reference.locks.is_empty(), "{name}: nothing locks");
    assert!(lock <= 5e-3, "{name}: lock-ups {:.1} ms apart", lock * 1e3);
    assert!(
        speed <= 0.01,
        "{name}: {which} off by {:.3} % of its range",
        speed * 100.0
    );
    assert!(engine > 1e5, "{name}: engine work {engine} J");
    assert!(
        residual.abs() <= 1e-3 * engine,
        "{name}: energy balance residual {residual} J of {engine} J"
    );
    (fixed, reference)
}

#[test]
fn take_off_at_1_ms() {
    let (fixed, reference) = check("take-off");
    // FC1 locks once, near 1.28 s (the paper's take-off).
    assert_eq!(reference.locks.len(), 1, "{:?}", reference.locks);
    assert_eq!(fixed.locks.len(), 1, "{:?}", fixed.locks);
    assert!((1.0..1.5).contains(&fixed.locks[0].0), "{:?}", fixed.locks);
}

#[test]
fn shift_4_5_at_1_ms() {
    let (fixed, reference) = check("shift-4-5");
    // FC2 (element 1) comes on and locks; FC1 lets go.
    assert!(
        reference.locks.iter().any(|l| l.1 == 1),
        "{:?}",
        reference.locks
    );
    assert!(fixed.locks.iter().any(|l| l.1 == 1), "{:?}", fixed.locks);
    assert!(!fixed.unlocks.is_empty());
}

#[test]
fn full_throttle_at_1_ms() {
    let (fixed, reference) = check("full-throttle");
    let gears = |tr: &Trace| tr.shifts.iter().map(|s| s.1.clone()).collect::<Vec<_>>();
    assert_eq!(gears(&reference), ["2", "3", "4", "5", "6", "7", "8", "9"]);
    assert_eq!(gears(&fixed), gears(&reference));
    let worst = fixed
        .shifts
        .iter()
        .zip(&reference.shifts)
        .map(|(a, b)| (a.0 - b.0).abs())
        .fold(0.0, f64::max);
    eprintln!(
        "full-throttle: upshift starts at most {:.1} ms apart",
        worst * 1e3
    );
    assert!(worst <= 0.0101, "upshifts {worst} s apart");
}
