//! The firmware's fixed 1 ms steps (the regularised model, commands held
//! over each period at their mid-period value, `orrery_firmware::fixed_step`)
//! through the paper's three scenarios, against the exact model integrated
//! adaptively at rtol 1e-8 with the commands as continuous ramps: every
//! period succeeds, every lock-up happens within 5 ms of the reference's,
//! every member speed stays within 1 % of its range (taken as at least
//! 1 rad/s: a member the reference holds at rest has a range of µrad/s) of
//! the reference's at the same instant, and the energy balance of the
//! fixed-step run closes to 1e-3 of the engine work.
//!
//! The full-throttle run's fixed-step comparison replays the reference's
//! upshift instants (the controller acts every 10 ms, so a 1 ms difference
//! in when the engine passes the upshift speed would move a whole shift by
//! 10 ms and the comparison would measure the controller's quantisation);
//! a second fixed-step run with its own controller is checked to shift into
//! the same gears within one control period.

mod common;

use common::worst_speed_deviation;
use common::{Stepper, Trace, energy_balance, initial_state, run, worst_lock_offset};
use orrery::sim::Scenario;

fn check(name: &str) -> (Trace, Trace) {
    let sc = Scenario::built_in(name).expect("built-in scenario");
    let reference = run(&sc, Stepper::Reference, None);
    let fixed = run(&sc, Stepper::Fixed, Some(&reference.shifts));
    let x0 = initial_state(&sc);
    let lock = worst_lock_offset(&fixed, &reference);
    let (speed, which) = worst_speed_deviation(&fixed, &reference, false);
    let (aligned, _) = worst_speed_deviation(&fixed, &reference, true);
    let (engine, residual) = energy_balance(&fixed, &x0);
    let (ref_engine, ref_residual) = energy_balance(&reference, &x0);
    eprintln!(
        "{name}: {} periods, {} of them in substeps ({} steps in all), reference {} steps; \
         {} lock-ups, worst offset {:.1} ms; worst member speed deviation {:.3} % of its \
         range ({which}; {:.3} % within ±1 ms); energy balance residual {:.2e} of \
         {engine:.0} J (reference {:.2e} of {ref_engine:.0} J)",
        fixed.t.len(),
        fixed.split_periods,
        fixed.steps,
        reference.steps,
        reference.locks.len(),
        lock * 1e3,
        speed * 100.0,
        aligned * 100.0,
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
    // Substeps are the exception, not the rule.
    assert!(
        fixed.split_periods * 100 <= fixed.t.len(),
        "{name}: {} of {} periods needed substeps",
        fixed.split_periods,
        fixed.t.len()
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
    // FC2 (element 1) comes on and locks.
    assert!(
        reference.locks.iter().any(|l| l.1 == 1),
        "{:?}",
        reference.locks
    );
    assert!(fixed.locks.iter().any(|l| l.1 == 1), "{:?}", fixed.locks);
}

#[test]
fn full_throttle_at_1_ms() {
    let (fixed, reference) = check("full-throttle");
    let gears = |tr: &Trace| tr.shifts.iter().map(|s| s.1.clone()).collect::<Vec<_>>();
    assert_eq!(gears(&reference), ["2", "3", "4", "5", "6", "7", "8", "9"]);
    assert_eq!(gears(&fixed), gears(&reference));
    // With its own controller the fixed-step run shifts into the same gears
    // within one control period of the reference.
    let sc = Scenario::built_in("full-throttle").expect("built-in scenario");
    let own = run(&sc, Stepper::Fixed, None);
    assert_eq!(gears(&own), gears(&reference));
    let worst = own
        .shifts
        .iter()
        .zip(&reference.shifts)
        .map(|(a, b)| (a.0 - b.0).abs())
        .fold(0.0, f64::max);
    eprintln!(
        "full-throttle, own controller: upshift starts at most {:.1} ms from the reference's",
        worst * 1e3
    );
    let period = sc.controller.as_ref().expect("a controller").period;
    assert!(worst <= period + 1e-9, "upshifts {worst} s apart");
}
