//! Rodas4 with `rodas.f`'s controller reproduces the counts of the
//! reference Fortran RODAS exactly, and at least its accuracy.

mod problems;

use orrery_runtime::{Integrator, Method, Options, Stats, System};
use problems::{Baseline, Hires, Pollu, Rober, Vdpol, mescd, rtol_of, scd};

fn run<S: System<N>, const N: usize>(
    mut sys: S,
    y0: [f64; N],
    t_end: f64,
    m: u32,
    atol_factor: f64,
) -> (Stats, [f64; N]) {
    let rtol = rtol_of(m);
    let opts = Options::new(Method::Rodas4)
        .with_tol(rtol, atol_factor * rtol)
        .with_h0(rtol);
    let mut integ = Integrator::new(opts).unwrap();
    let mut y = y0;
    let stats = integ
        .integrate(&mut sys, 0.0, &mut y, t_end, &mut ())
        .unwrap();
    (stats, y)
}

fn check<const N: usize>(
    name: &str,
    b: &Baseline,
    stats: Stats,
    y: &[f64; N],
    reference: &[f64; N],
    atol_factor: f64,
) {
    let s = scd(y, reference);
    let ms = mescd(y, reference, 1.0, atol_factor);
    println!(
        "{name} m={:2}: scd {s:.2} (rodas {:.2}) | NFCN {} ({}) NJAC {} ({}) NSTEP {} ({}) NACCPT {} ({}) NREJCT {} ({})",
        b.m,
        b.scd,
        stats.f_evals,
        b.nfcn,
        stats.jac_evals,
        b.njac,
        stats.steps,
        b.nstep,
        stats.accepted,
        b.naccpt,
        stats.rodas_nrejct(),
        b.nrejct
    );
    assert_eq!(stats.steps, b.nstep, "{name} m={} NSTEP", b.m);
    assert_eq!(stats.accepted, b.naccpt, "{name} m={} NACCPT", b.m);
    assert_eq!(stats.rodas_nrejct(), b.nrejct, "{name} m={} NREJCT", b.m);
    assert_eq!(stats.f_evals, b.nfcn, "{name} m={} NFCN", b.m);
    assert_eq!(stats.jac_evals, b.njac, "{name} m={} NJAC", b.m);
    // rodas.f prints scd to two decimals; reach at least that.
    assert!(s >= b.scd - 0.005, "{name} m={}: scd {s} < {}", b.m, b.scd);
    assert!(
        ms >= b.mescd - 0.005,
        "{name} m={}: mescd {ms} < {}",
        b.m,
        b.mescd
    );
}

#[test]
fn hires_counts_match_rodas() {
    for b in &Hires::BASELINE[..2] {
        let (stats, y) = run(Hires, Hires::Y0, Hires::T_END, b.m, 1.0);
        check("HIRES", b, stats, &y, &Hires::REF, 1.0);
    }
}

#[test]
fn rober_counts_match_rodas() {
    for b in &Rober::BASELINE[..2] {
        let (stats, y) = run(Rober, Rober::Y0, Rober::T_END, b.m, 1e-4);
        check("ROBER", b, stats, &y, &Rober::REF, 1e-4);
    }
}

#[test]
fn vdpol_counts_match_rodas() {
    for b in &Vdpol::BASELINE[..2] {
        let (stats, y) = run(Vdpol, Vdpol::Y0, Vdpol::T_END, b.m, 1.0);
        check("VDPOL", b, stats, &y, &Vdpol::REF, 1.0);
    }
}

#[test]
fn pollu_counts_match_rodas() {
    for b in &Pollu::BASELINE[..2] {
        let (stats, y) = run(Pollu, Pollu::Y0, Pollu::T_END, b.m, 1.0);
        check("POLLU", b, stats, &y, &Pollu::REF, 1.0);
    }
}

/// The finer tolerances of the table (m = 16, 24) match as well.
#[test]
fn counts_match_rodas_at_fine_tolerances() {
    for b in &Hires::BASELINE[2..] {
        let (stats, y) = run(Hires, Hires::Y0, Hires::T_END, b.m, 1.0);
        check("HIRES", b, stats, &y, &Hires::REF, 1.0);
    }
    for b in &Rober::BASELINE[2..] {
        let (stats, y) = run(Rober, Rober::Y0, Rober::T_END, b.m, 1e-4);
        check("ROBER", b, stats, &y, &Rober::REF, 1e-4);
    }
    for b in &Vdpol::BASELINE[2..] {
        let (stats, y) = run(Vdpol, Vdpol::Y0, Vdpol::T_END, b.m, 1.0);
        check("VDPOL", b, stats, &y, &Vdpol::REF, 1.0);
    }
    for b in &Pollu::BASELINE[2..] {
        let (stats, y) = run(Pollu, Pollu::Y0, Pollu::T_END, b.m, 1.0);
        check("POLLU", b, stats, &y, &Pollu::REF, 1.0);
    }
}
