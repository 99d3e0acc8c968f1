//! Work–precision table: scd against f evaluations and wall time for HIRES,
//! ROBER, VDPOL and POLLU with Rodas4, Rodas5P and ROS34PW2 at
//! rtol = 10^−(4 + m/4), m = 0, 4, …, 24 (atol = rtol, ROBER atol =
//! 1e-4·rtol, h0 = rtol, Hairer's controller), with the counts of the
//! reference Fortran `rodas.f` beside Rodas4's.
//!
//! Run with `cargo bench -p orrery-runtime --bench work_precision`; prints a
//! Markdown table. Wall times are medians of repeated runs.

#[path = "../tests/problems/mod.rs"]
mod problems;

use std::hint::black_box;
use std::time::{Duration, Instant};

use orrery_runtime::{Integrator, Method, Options, Stats, System};
use problems::{Baseline, Hires, Pollu, Rober, Vdpol, mescd, rtol_of, scd};

const METHODS: [Method; 3] = [Method::Rodas4, Method::Rodas5P, Method::Ros34Pw2];

fn solve<S: System<N>, const N: usize>(
    sys: &mut S,
    y0: [f64; N],
    t_end: f64,
    method: Method,
    rtol: f64,
    atol: f64,
) -> (Stats, [f64; N]) {
    let opts = Options::new(method)
        .with_tol(rtol, atol)
        .with_h0(rtol)
        .with_max_steps(50_000_000);
    let mut integ = Integrator::new(opts).expect("options");
    let mut y = y0;
    let stats = integ
        .integrate(sys, 0.0, &mut y, t_end, &mut ())
        .expect("integration");
    (stats, y)
}

/// Median wall time: at least 5 runs, more (up to 101) while under 0.3 s.
fn median_time(mut f: impl FnMut()) -> Duration {
    let mut times = Vec::new();
    let start = Instant::now();
    while times.len() < 5 || (times.len() < 101 && start.elapsed() < Duration::from_millis(300)) {
        let t = Instant::now();
        f();
        times.push(t.elapsed());
    }
    times.sort();
    times[times.len() / 2]
}

#[allow(clippy::too_many_arguments)]
fn problem<S: System<N>, const N: usize>(
    name: &str,
    mut make: impl FnMut() -> S,
    y0: [f64; N],
    t_end: f64,
    reference: &[f64; N],
    atol_factor: f64,
    baseline: &[Baseline],
) {
    for m in (0..=24).step_by(4) {
        let rtol = rtol_of(m);
        let atol = atol_factor * rtol;
        for method in METHODS {
            let mut sys = make();
            let (stats, y) = solve(&mut sys, y0, t_end, method, rtol, atol);
            let time = median_time(|| {
                let mut sys = make();
                black_box(solve(&mut sys, black_box(y0), t_end, method, rtol, atol));
            });
            let rodas = match (method, baseline.iter().find(|b| b.m == m)) {
                (Method::Rodas4, Some(b)) => {
                    format!("{:.2} / {} / {} / {}", b.scd, b.nfcn, b.nstep, b.nrejct)
                }
                _ => String::new(),
            };
            println!(
                "| {name} | {m} | {rtol:.0e} | {} | {:.2} | {:.2} | {} | {} | {} | {} | {:.3} | {rodas} |",
                method.name(),
                scd(&y, reference),
                mescd(&y, reference, rtol, atol),
                stats.f_evals,
                stats.jac_evals,
                stats.steps,
                stats.rodas_nrejct(),
                time.as_secs_f64() * 1e3,
            );
        }
    }
}

fn main() {
    // `cargo bench` passes `--bench`; nothing to parse.
    let start = Instant::now();
    println!(
        "| problem | m | rtol | method | scd | mescd | f evals | J evals | steps | rejected (NREJCT) | time [ms] | rodas.f scd / NFCN / NSTEP / NREJCT |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    problem(
        "HIRES",
        || Hires,
        Hires::Y0,
        Hires::T_END,
        &Hires::REF,
        1.0,
        &Hires::BASELINE,
    );
    problem(
        "ROBER",
        || Rober,
        Rober::Y0,
        Rober::T_END,
        &Rober::REF,
        1e-4,
        &Rober::BASELINE,
    );
    problem(
        "VDPOL",
        || Vdpol,
        Vdpol::Y0,
        Vdpol::T_END,
        &Vdpol::REF,
        1.0,
        &Vdpol::BASELINE,
    );
    problem(
        "POLLU",
        || Pollu,
        Pollu::Y0,
        Pollu::T_END,
        &Pollu::REF,
        1.0,
        &Pollu::BASELINE,
    );
    eprintln!("total bench time {:.1} s", start.elapsed().as_secs_f64());
}
