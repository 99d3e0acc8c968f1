//! A whole integration allocates nothing: a counting global allocator sees
//! zero allocations across adaptive and fixed-step integrations with
//! breakpoints, dense-output samples and control callbacks, and across
//! single steps.
//!
//! The counting allocator is `stats_alloc::StatsAlloc` wrapping the system
//! allocator. Writing the wrapper here would need `unsafe impl GlobalAlloc`,
//! and the workspace sets `unsafe_code = "forbid"`, which an
//! `#![allow(unsafe_code)]` in this file cannot relax (E0453); the crate
//! keeps the unsafe code out of the workspace.
//!
//! The file is its own `main` (`harness = false` in Cargo.toml): under
//! libtest the harness's main thread runs beside the test thread and, on a
//! loaded machine, was seen allocating inside the measured region (4
//! allocations, 900 bytes, in 1 of ~5 runs while other builds ran). With
//! no harness the process has one thread, so every counted allocation is
//! the integrator's.

mod problems;

use std::alloc::System as SystemAlloc;

use orrery_runtime::{Integrator, Method, Observer, Options, System};
use problems::{Pollu, Vdpol};
use stats_alloc::{INSTRUMENTED_SYSTEM, Region, StatsAlloc};

#[global_allocator]
static GLOBAL: &StatsAlloc<SystemAlloc> = &INSTRUMENTED_SYSTEM;

/// Van der Pol with a breakpoint every 0.25 and a parameter the controller
/// changes.
struct Driven {
    gain: f64,
}

impl System<2> for Driven {
    fn rhs(&self, t: f64, x: &[f64; 2], dx: &mut [f64; 2]) {
        Vdpol.rhs(t, x, dx);
        dx[0] *= self.gain;
    }
    fn jacobian(&self, t: f64, x: &[f64; 2], j: &mut [[f64; 2]; 2]) {
        Vdpol.jacobian(t, x, j);
        j[0][0] *= self.gain;
        j[0][1] *= self.gain;
    }
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        Some(((t * 4.0).floor() + 1.0) / 4.0)
    }
}

/// Samples every 0.01 into a fixed array, control every 0.1.
struct Obs {
    samples: [f64; 256],
    n: usize,
    controls: usize,
}

impl Observer<Driven, 2> for Obs {
    fn sample_time(&self, t0: f64, k: usize) -> Option<f64> {
        Some(t0 + k as f64 * 0.01)
    }
    fn on_sample(&mut self, _t: f64, x: &[f64; 2]) {
        if self.n < self.samples.len() {
            self.samples[self.n] = x[0];
            self.n += 1;
        }
    }
    fn control_period(&self) -> Option<f64> {
        Some(0.1)
    }
    fn on_control(&mut self, _t: f64, x: &[f64; 2], sys: &mut Driven) {
        self.controls += 1;
        sys.gain = if x[0] > 1.8 { 1.0 } else { 0.999 };
    }
}

fn main() {
    integrations_do_not_allocate();
    println!("test integrations_do_not_allocate ... ok");
}

fn integrations_do_not_allocate() {
    // Everything is created before the measurement (nothing of it needs the
    // heap either, but printing and test harness set-up might).
    let mut obs = Obs {
        samples: [0.0; 256],
        n: 0,
        controls: 0,
    };
    let mut sys = Driven { gain: 1.0 };
    let methods = [Method::Rodas4, Method::Rodas5P, Method::Ros34Pw2];
    let mut results = [0.0; 9];

    let region = Region::new(GLOBAL);
    for (k, &method) in methods.iter().enumerate() {
        let mut integ = Integrator::new(Options::new(method).with_tol(1e-7, 1e-7)).unwrap();
        let mut x = Vdpol::Y0;
        obs.n = 0;
        integ
            .integrate(&mut sys, 0.0, &mut x, 2.0, &mut obs)
            .unwrap();
        results[3 * k] = x[0];

        let mut fixed = Integrator::new(Options::fixed(method, 1e-3)).unwrap();
        let mut y = Pollu::Y0;
        fixed
            .integrate(&mut Pollu, 0.0, &mut y, 1.0, &mut ())
            .unwrap();
        results[3 * k + 1] = y[0];

        let mut z = Pollu::Y0;
        for i in 0..100 {
            fixed
                .step_fixed(&Pollu, i as f64 * 1e-3, &mut z, 1e-3)
                .unwrap();
        }
        results[3 * k + 2] = z[0];
    }
    let change = region.change();

    // The counter works: a boxed value is one allocation.
    let control = Region::new(GLOBAL);
    let boxed = std::hint::black_box(Box::new(results[0]));
    assert_eq!(control.change().allocations, 1);
    drop(boxed);

    assert_eq!(change.allocations, 0, "{change:?}");
    assert_eq!(change.reallocations, 0, "{change:?}");
    assert_eq!(obs.n, 201);
    assert!(obs.controls >= 60);
    assert!(results.iter().all(|r| r.is_finite()));
}
