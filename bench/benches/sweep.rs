//! Sweep throughput: the same batch of runs of the README's 2-D sweep
//! (`sweeps/shift-4-5-ramps.toml`, the 4→5 shift on the generated
//! nine-speed audit model) on one worker thread and on two, in one
//! criterion run, so the scaling is a ratio of two medians measured
//! together. `cargo bench -p orrery-bench --features bench --bench sweep`
//! (`-- --test` runs each once) prints runs per second and the scaling.
#![allow(missing_docs)]

#[path = "support/medians.rs"]
mod medians;

use criterion::Criterion;
use medians::{criterion_home, median_ns};
use orrery::sweep::Sweep;
use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, SystemTime};

/// Runs per measured batch: a multiple of the thread counts, spread over
/// the grid (every ninth run) so both threads get a mix of short and long
/// shifts.
const BATCH: usize = 8;
const GROUP: &str = "sweep";
const THREADS: [usize; 2] = [1, 2];

fn sweep() -> Sweep {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../sweeps/shift-4-5-ramps.toml");
    Sweep::from_file(&path).unwrap_or_else(|e| panic!("the bench's sweep loads: {e}"))
}

fn batch(s: &Sweep) -> Vec<usize> {
    (0..BATCH).map(|k| (k * 9) % s.len()).collect()
}

fn benches(c: &mut Criterion, s: &Sweep) {
    let runs = batch(s);
    let mut g = c.benchmark_group(GROUP);
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    for jobs in THREADS {
        g.bench_function(format!("batch_{BATCH}_threads_{jobs}"), |b| {
            b.iter(|| black_box(s.run_many(&runs, Some(jobs))))
        });
    }
    g.finish();
}

fn report(since: SystemTime) {
    let per: Vec<Option<f64>> = THREADS
        .iter()
        .map(|j| median_ns(GROUP, &format!("batch_{BATCH}_threads_{j}"), since))
        .collect();
    println!("\nsweep throughput (median of {BATCH}-run batches):");
    for (j, ns) in THREADS.iter().zip(&per) {
        match ns {
            Some(ns) => println!(
                "  {j} thread(s): {:8.1} ms per batch, {:6.1} runs/s",
                ns / 1e6,
                BATCH as f64 / (ns * 1e-9)
            ),
            None => println!("  {j} thread(s): not measured in this run"),
        }
    }
    if let (Some(one), Some(two)) = (per[0], per[1]) {
        println!("  scaling 2 threads / 1 thread: {:.2}x", one / two);
    }
}

fn main() {
    let since = SystemTime::now();
    let args: Vec<String> = std::env::args().collect();
    let benchmarking = args.iter().any(|a| a == "--bench") && !args.iter().any(|a| a == "--test");
    let s = sweep();
    // Every run of the batch succeeds (a failed run would be a cheap row).
    for row in s.run_many(&batch(&s), Some(1)) {
        let status = row.values.iter().find_map(|v| match v {
            orrery::sweep::Value::Text(t) if t == "ok" || t == "failed" => Some(t.clone()),
            _ => None,
        });
        assert_eq!(status.as_deref(), Some("ok"), "a bench run failed: {row:?}");
    }
    let mut c = Criterion::default()
        .without_plots()
        .configure_from_args()
        .output_directory(&criterion_home());
    benches(&mut c, &s);
    c.final_summary();
    if benchmarking {
        report(since);
    }
}
