//! Medians of whole `Integrator<N>` integrations (HIRES, ROBER, VDPOL,
//! POLLU; all three methods; rtol = 1e-8, atol = rtol, ROBER 1e-4·rtol,
//! h0 = rtol): a small, quick table for before/after comparisons of the
//! integrator core. Uses only the const-generic API, so the same file
//! builds against older revisions; run each revision's binary alternately
//! and compare medians (the machine's load drifts).
//!
//! Run with `cargo bench -p orrery-runtime --bench integrator`. For
//! noise-free instruction counts under load: `ORRERY_BENCH_RUNS=20
//! ORRERY_BENCH_ONLY=VDPOL perf stat -e instructions:u <binary>`.

#[path = "../tests/problems/mod.rs"]
mod problems;

use std::hint::black_box;
use std::time::{Duration, Instant};

use orrery_runtime::{Integrator, Method, Options, System};
use problems::{Hires, Pollu, Rober, Vdpol};

fn row<S: System<N>, const N: usize>(
    name: &str,
    make: impl Fn() -> S,
    y0: [f64; N],
    t_end: f64,
    af: f64,
) {
    for method in [Method::Rodas4, Method::Rodas5P, Method::Ros34Pw2] {
        let rtol = 1e-8;
        let opts = Options::new(method).with_tol(rtol, af * rtol).with_h0(rtol);
        let mut integ = Integrator::new(opts).expect("options");
        let mut times = Vec::new();
        let start = Instant::now();
        // ORRERY_BENCH_RUNS=k: exactly k runs (for instruction counts).
        let fixed: Option<usize> = std::env::var("ORRERY_BENCH_RUNS")
            .ok()
            .and_then(|s| s.parse().ok());
        while match fixed {
            Some(k) => times.len() < k,
            None => {
                times.len() < 7
                    || (times.len() < 301 && start.elapsed() < Duration::from_millis(700))
            }
        } {
            let mut sys = make();
            let mut x = y0;
            let t = Instant::now();
            integ
                .integrate(&mut sys, 0.0, black_box(&mut x), t_end, &mut ())
                .expect("integration");
            times.push(t.elapsed());
            black_box(x);
        }
        times.sort();
        let med = times[times.len() / 2];
        println!(
            "| {name} | {} | {} | {:.1} |",
            method.name(),
            integ.stats().steps,
            med.as_secs_f64() * 1e6
        );
    }
}

fn main() {
    let only = std::env::var("ORRERY_BENCH_ONLY").unwrap_or_default();
    println!("| problem | method | steps | median µs |");
    println!("|---|---|---:|---:|");
    if only.is_empty() || only == "HIRES" {
        row("HIRES", || Hires, Hires::Y0, Hires::T_END, 1.0);
    }
    if only.is_empty() || only == "ROBER" {
        row("ROBER", || Rober, Rober::Y0, Rober::T_END, 1e-4);
    }
    if only.is_empty() || only == "VDPOL" {
        row("VDPOL", || Vdpol, Vdpol::Y0, Vdpol::T_END, 1.0);
    }
    if only.is_empty() || only == "POLLU" {
        row("POLLU", || Pollu, Pollu::Y0, Pollu::T_END, 1.0);
    }
}
