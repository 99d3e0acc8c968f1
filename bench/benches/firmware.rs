//! The cost of one firmware control period (1 ms, commands held):
//! `Drive::step` on the regularised model, at a slipping and at a locked
//! state, at the worst period of the take-off (FC1's lock-up, split into
//! substeps), and the previous firmware's period for the ratio: 50 fixed
//! Rodas4 steps of 20 µs of the exact model. Also one 1 ms step of the
//! other two methods, for the choice of method.
//!
//! `cargo bench -p orrery-bench --features bench --bench firmware` (alias `cargo bench-firmware`) (criterion; medians in
//! `BENCHMARKS.md`).
#![allow(missing_docs)]

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use orrery_firmware::{
    Drive, H, Method, N, NineSpeed, fixed_options, take_off_commands, take_off_state,
};
use orrery_runtime::{Integrator, Options};
use std::hint::black_box;

/// The firmware loop run to `t` (whole periods), commands set every period.
fn drive_at(t: f64) -> Drive {
    let mut d = Drive::new(take_off_state()).expect("options");
    while d.time() < t - 0.5 * H {
        d.set_commands(take_off_commands(d.time() + 0.5 * H));
        d.step().expect("the launch runs");
    }
    d.set_commands(take_off_commands(d.time() + 0.5 * H));
    d
}

/// The drive just before the take-off's first period that needs substeps.
fn worst_period() -> Drive {
    let mut d = Drive::new(take_off_state()).expect("options");
    loop {
        d.set_commands(take_off_commands(d.time() + 0.5 * H));
        let before = d.clone();
        if d.step().expect("the launch runs").substeps > 1 {
            return before;
        }
        assert!(d.time() < 3.0, "no period of the take-off needs substeps");
    }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("firmware");
    for (name, t) in [("period_slipping", 0.5), ("period_locked", 2.0)] {
        let d = drive_at(t);
        g.bench_function(name, |b| {
            b.iter_batched_ref(
                || d.clone(),
                |d| black_box(d.step().expect("a step")),
                BatchSize::SmallInput,
            )
        });
    }
    let worst = worst_period();
    g.bench_function("period_worst_lock_up", |b| {
        b.iter_batched_ref(
            || worst.clone(),
            |d| black_box(d.step().expect("a step")),
            BatchSize::SmallInput,
        )
    });
    // The same state, one plain step of each method (no substep logic).
    let d = drive_at(0.5);
    for (name, method) in [
        ("step_1ms_rodas4", Method::Rodas4),
        ("step_1ms_rodas5p", Method::Rodas5P),
        ("step_1ms_ros34pw2", Method::Ros34Pw2),
    ] {
        // The firmware's tolerances (per-state atol scales), which the
        // sparse LU's pivot check weighs the matrix by.
        let mut opts = fixed_options(&orrery_firmware::nine_speed::STATE_NAMES);
        opts.method = method;
        let mut integ = Integrator::<N>::new(opts).expect("options");
        let model = d.model().clone();
        let x0 = *d.state();
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut x = x0;
                black_box(integ.step_fixed(&model, d.time(), &mut x, H).ok());
                x
            })
        });
    }
    // The previous firmware: one period = 50 Rodas4 steps of 20 µs on the
    // exact model, from the same state.
    let exact = orrery::models::nine_speed::NineSpeed::new(take_off_commands(0.5));
    let mut integ = Integrator::<N>::new(Options::fixed(Method::Rodas4, 20e-6)).expect("options");
    let x0 = *d.state();
    g.bench_function("period_old_20us_loop", |b| {
        b.iter(|| {
            let mut x = x0;
            for k in 0..50 {
                black_box(
                    integ
                        .step_fixed(&exact, 0.5 + k as f64 * 20e-6, &mut x, 20e-6)
                        .ok(),
                );
            }
            x
        })
    });
    let _ = NineSpeed::new(take_off_commands(0.0));
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .without_plots()
        .measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
