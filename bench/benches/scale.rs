//! How the cost of a model grows with its number of states N (issue 11):
//! for every generated model — Simpson, the Lepelletier fixture, the
//! nine-speed and its audit variant, the ten-speed fixture and its audit
//! variant — one `rhs`, one `jacobian`, the factorization of the iteration
//! matrix 1/(hγ)·I − J both ways (the dense pivoted LU, and the sparse LU
//! along the model's generated plan that the integrator runs), one fixed
//! Rodas4 step (h = 1e-4 s) through `orrery::runtime::Integrator`, and the
//! code generation of the model
//! (`orrery_compiler::generate_file`: parse → check → equations → codegen →
//! prettyplease, what a build script runs; not rustc's time on the result).
//!
//! `cargo bench -p orrery-bench --features bench --bench scale` (`cargo
//! bench-scale`) measures with criterion, then prints the table of
//! `BENCHMARKS.md` ("Scale") from criterion's medians and the least-squares
//! exponent of each column against N; `-- --test` runs each benchmark once.
//!
//! The state of the micro benchmarks is the same recipe for every model:
//! from rest, full throttle and the elements of gear `1` commanded to 20 bar,
//! integrated for 0.5 s (Rodas4, rtol = atol = 1e-6).
#![allow(clippy::needless_range_loop, missing_docs)]

#[path = "support/medians.rs"]
mod medians;
#[path = "support/scale.rs"]
mod scale;
mod support;

use std::time::SystemTime;

use criterion::Criterion;
use medians::criterion_home;

fn main() {
    let since = SystemTime::now();
    let args: Vec<String> = std::env::args().collect();
    let benchmarking = args.iter().any(|a| a == "--bench") && !args.iter().any(|a| a == "--test");
    let mut c = Criterion::default()
        .without_plots()
        .configure_from_args()
        .output_directory(&criterion_home());
    let rows = scale::rows(&mut c);
    c.final_summary();
    if benchmarking {
        scale::report(&rows, since);
    }
}
