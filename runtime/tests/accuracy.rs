//! All three methods, with both controllers, reach the reference solutions
//! of the four stiff problems within the tolerance.
//!
//! Criterion (for every problem, method and m = 0, 4, …, 24 with
//! rtol = 10^−(4 + m/4), atol = rtol, ROBER atol = 1e-4·rtol, h0 = rtol):
//!
//! * mescd ≥ −log10(rtol) − 1.5: the mixed error of the end state is within
//!   1.5 digits of the local tolerance (the global error of a
//!   local-error-controlled integration may exceed the tolerance; the worst
//!   case is HIRES at rtol = 1e-4, where Rodas5P loses 1.2 digits and
//!   Rodas4 — and rodas.f — 0.4);
//! * where `rodas.f` has a baseline (m = 0, 8, 16, 24): scd ≥ scd(rodas.f) −
//!   1.5 (the worst case is POLLU at m = 8, where Rodas5P is 1.23 below).

mod problems;

use orrery_runtime::{Controller, Integrator, Method, Options, System};
use problems::{Baseline, Hires, Pollu, Rober, Vdpol, mescd, rtol_of, scd};

#[allow(clippy::too_many_arguments)]
fn check<S: System<N>, const N: usize>(
    name: &str,
    mut sys: S,
    y0: [f64; N],
    t_end: f64,
    reference: &[f64; N],
    atol_factor: f64,
    baseline: &[Baseline],
    method: Method,
    controller: Controller,
) {
    for m in (0..=24).step_by(4) {
        let rtol = rtol_of(m);
        let atol = atol_factor * rtol;
        let opts = Options::new(method)
            .with_controller(controller)
            .with_tol(rtol, atol)
            .with_h0(rtol)
            .with_max_steps(1_000_000);
        let mut integ = Integrator::new(opts).unwrap();
        let mut y = y0;
        let stats = integ
            .integrate(&mut sys, 0.0, &mut y, t_end, &mut ())
            .unwrap();
        let (s, ms) = (scd(&y, reference), mescd(&y, reference, rtol, atol));
        println!(
            "{name} {method:?} {controller:?} m={m}: scd {s:.2} mescd {ms:.2} steps {} f {}",
            stats.steps, stats.f_evals
        );
        let digits = -rtol.log10();
        assert!(
            ms >= digits - 1.5,
            "{name} {method:?} {controller:?} m={m}: mescd {ms:.2}"
        );
        if let Some(b) = baseline.iter().find(|b| b.m == m) {
            assert!(
                s >= b.scd - 1.5,
                "{name} {method:?} {controller:?} m={m}: scd {s:.2} vs rodas.f {}",
                b.scd
            );
        }
    }
}

fn all_problems(method: Method, controller: Controller) {
    check(
        "HIRES",
        Hires,
        Hires::Y0,
        Hires::T_END,
        &Hires::REF,
        1.0,
        &Hires::BASELINE,
        method,
        controller,
    );
    check(
        "ROBER",
        Rober,
        Rober::Y0,
        Rober::T_END,
        &Rober::REF,
        1e-4,
        &Rober::BASELINE,
        method,
        controller,
    );
    check(
        "VDPOL",
        Vdpol,
        Vdpol::Y0,
        Vdpol::T_END,
        &Vdpol::REF,
        1.0,
        &Vdpol::BASELINE,
        method,
        controller,
    );
    check(
        "POLLU",
        Pollu,
        Pollu::Y0,
        Pollu::T_END,
        &Pollu::REF,
        1.0,
        &Pollu::BASELINE,
        method,
        controller,
    );
}

#[test]
fn rodas4_reaches_the_references() {
    all_problems(Method::Rodas4, Controller::Hairer);
}

#[test]
fn rodas5p_reaches_the_references() {
    all_problems(Method::Rodas5P, Controller::Hairer);
}

#[test]
fn ros34pw2_reaches_the_references() {
    all_problems(Method::Ros34Pw2, Controller::Hairer);
}

#[test]
fn pi_controller_reaches_the_references() {
    for method in [Method::Rodas4, Method::Rodas5P, Method::Ros34Pw2] {
        all_problems(method, Controller::Pi);
    }
}
