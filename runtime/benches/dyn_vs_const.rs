//! `DynIntegrator` (run-time dimension) against `Integrator<N>` (the same
//! core with the dimension a compile-time constant) on HIRES, ROBER, VDPOL
//! and POLLU, all three methods, rtol = atol = 1e-7 (ROBER atol 1e-11),
//! h0 = rtol. The two take the same steps (tests/dynamic.rs), so the ratio
//! is the price of run-time loop bounds and slice lengths, plus the
//! adapter's copy of each Jacobian into the flat slice.
//!
//! Run with `cargo bench -p orrery-runtime --features alloc --bench
//! dyn_vs_const`; prints a Markdown table of medians. The two variants
//! alternate run by run so that machine load drifts hit both alike.

#[path = "../tests/problems/mod.rs"]
mod problems;

use std::hint::black_box;
use std::time::{Duration, Instant};

use orrery_runtime::{DynIntegrator, DynOptions, DynSystem, Integrator, Method, Options, System};
use problems::{Hires, Pollu, Rober, Vdpol};

/// A `System<N>` as a `DynSystem`.
struct AsDyn<S, const N: usize>(S);

impl<S: System<N>, const N: usize> DynSystem for AsDyn<S, N> {
    fn dim(&self) -> usize {
        N
    }
    fn rhs(&self, t: f64, x: &[f64], dx: &mut [f64]) {
        self.0.rhs(t, x.try_into().unwrap(), dx.try_into().unwrap());
    }
    fn jacobian(&self, t: f64, x: &[f64], jac: &mut [f64]) {
        let mut j = [[0.0; N]; N];
        self.0.jacobian(t, x.try_into().unwrap(), &mut j);
        jac.copy_from_slice(j.as_flattened());
    }
    fn dfdt(&self, t: f64, x: &[f64], ft: &mut [f64]) {
        self.0
            .dfdt(t, x.try_into().unwrap(), ft.try_into().unwrap());
    }
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.0.next_breakpoint(t)
    }
}

fn median(v: &mut [Duration]) -> Duration {
    v.sort();
    v[v.len() / 2]
}

fn row<S: System<N> + Copy, const N: usize>(name: &str, sys: S, y0: [f64; N], t_end: f64, af: f64) {
    for method in [Method::Rodas4, Method::Rodas5P, Method::Ros34Pw2] {
        let (rtol, atol) = (1e-7, af * 1e-7);
        let mut ci =
            Integrator::new(Options::new(method).with_tol(rtol, atol).with_h0(rtol)).unwrap();
        let mut di =
            DynIntegrator::new(DynOptions::new(method).with_tol(rtol, atol).with_h0(rtol)).unwrap();
        let (mut tc, mut td) = (Vec::new(), Vec::new());
        let start = Instant::now();
        let mut steps = 0;
        while tc.len() < 7 || (tc.len() < 201 && start.elapsed() < Duration::from_millis(1200)) {
            let mut s = sys;
            let mut x = y0;
            let t = Instant::now();
            let st = ci
                .integrate(&mut s, 0.0, black_box(&mut x), t_end, &mut ())
                .unwrap();
            tc.push(t.elapsed());
            black_box(x);
            steps = st.steps;
            let mut s = AsDyn::<_, N>(sys);
            let mut x = y0.to_vec();
            let t = Instant::now();
            let sd = di
                .integrate(&mut s, 0.0, black_box(&mut x), t_end, &mut ())
                .unwrap();
            td.push(t.elapsed());
            black_box(x);
            assert_eq!(sd.steps, steps);
        }
        let (mc, md) = (median(&mut tc), median(&mut td));
        println!(
            "| {name} | {} | {steps} | {:.1} | {:.1} | {:.2} |",
            method.name(),
            mc.as_secs_f64() * 1e6,
            md.as_secs_f64() * 1e6,
            md.as_secs_f64() / mc.as_secs_f64()
        );
    }
}

fn main() {
    println!("| problem | method | steps | Integrator<N> µs | DynIntegrator µs | dyn/const |");
    println!("|---|---|---:|---:|---:|---:|");
    row("HIRES", Hires, Hires::Y0, Hires::T_END, 1.0);
    row("ROBER", Rober, Rober::Y0, Rober::T_END, 1e-4);
    row("VDPOL", Vdpol, Vdpol::Y0, Vdpol::T_END, 1.0);
    row("POLLU", Pollu, Pollu::Y0, Pollu::T_END, 1.0);
}
