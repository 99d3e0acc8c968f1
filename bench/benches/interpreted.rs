//! The interpreted model (`Compiled::model`, a flat tape per function)
//! against the generated one, on the nine-speed audit model
//! (`NineSpeedAudit`, N = 37): one rhs, one Jacobian, one ∂f/∂t, and the
//! whole 3 s take-off launch at rtol = atol = 1e-6 with Rodas4 — the
//! figure that matters, since a step is one rhs + Jacobian + ∂f/∂t, five
//! more rhs and a dense LU with its substitutions.
//!
//! Both models run through the same adapter (`Through`: the `Model` trait's
//! slice methods behind `System<N>`), and the generated model also directly
//! through its own `System` implementation. `cargo bench -p orrery-bench
//! --features bench --bench interpreted` (`cargo bench-interpreted`) prints
//! the ratios from criterion's medians; `-- --test` runs each benchmark
//! once.
#![allow(missing_docs)]

#[path = "support/medians.rs"]
mod medians;
mod support;

use medians::{criterion_home, median_ns};
use std::hint::black_box;
use std::time::SystemTime;

use criterion::Criterion;
use orrery::models::nine_speed_audit::{M, N, NineSpeedAudit};
use orrery::runtime::sparse::OwnedLuPlan;
use orrery::runtime::{InputSignals, Integrator, Method, Options, System};
use support::{LAUNCH_END, LaunchInputs, launch_initial_state};

/// A [`Model`] with input signals, as a [`System`].
struct Through<Mo> {
    model: Mo,
    inputs: LaunchInputs,
    /// The sparse LU plan of the model's Jacobian pattern (as the
    /// simulator builds it for any model).
    plan: OwnedLuPlan,
}

// `Model` is not imported: generated models implement both traits, whose
// method names would then be ambiguous on them.
impl<Mo: orrery::runtime::Model> Through<Mo> {
    fn new(model: Mo) -> Self {
        let plan = {
            let d = model.description();
            OwnedLuPlan::build(d.n(), d.jacobian_pattern)
        };
        Through {
            model,
            inputs: LaunchInputs,
            plan,
        }
    }

    fn signals(&self, t: f64) -> ([f64; M], [f64; M]) {
        let (mut u, mut du) = ([0.0; M], [0.0; M]);
        self.inputs.eval(t, &mut u, &mut du);
        (u, du)
    }
}

impl<Mo: orrery::runtime::Model> System<N> for Through<Mo> {
    fn rhs(&self, t: f64, x: &[f64; N], dx: &mut [f64; N]) {
        let (u, du) = self.signals(t);
        self.model.rhs(t, x, &u, &du, dx);
    }
    fn jacobian(&self, t: f64, x: &[f64; N], jac: &mut [[f64; N]; N]) {
        let (u, du) = self.signals(t);
        self.model.jacobian(t, x, &u, &du, jac.as_flattened_mut());
    }
    fn dfdt(&self, t: f64, x: &[f64; N], ft: &mut [f64; N]) {
        let (u, du) = self.signals(t);
        self.model.dfdt(t, x, &u, &du, ft);
    }
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.inputs.next_breakpoint(t)
    }
    fn lu_plan(&self) -> Option<orrery::runtime::LuPlan<'_>> {
        Some(self.plan.as_plan())
    }
}

/// The launch's initial state with the eight audit quadratures at 0.
fn initial_state() -> [f64; N] {
    let base = launch_initial_state();
    let mut x = [0.0; N];
    x[..base.len()].copy_from_slice(&base);
    x
}

fn launch<S: System<N>>(sys: &mut S) -> [f64; N] {
    let opts = Options::new(Method::Rodas4).with_tol(1e-6, 1e-6);
    let mut integ = Integrator::new(opts).expect("valid options");
    let mut x = initial_state();
    integ
        .integrate(sys, 0.0, &mut x, LAUNCH_END, &mut ())
        .expect("the launch integrates");
    x
}

/// The state of the micro benchmarks: the launch at t = 0.5 s (FC1 slipping).
fn micro_state() -> [f64; N] {
    let opts = Options::new(Method::Rodas4).with_tol(1e-6, 1e-6);
    let mut integ = Integrator::new(opts).expect("valid options");
    let mut x = initial_state();
    let mut sys = NineSpeedAudit::new(LaunchInputs);
    integ
        .integrate(&mut sys, 0.0, &mut x, 0.5, &mut ())
        .expect("integrates");
    x
}

fn interpreted() -> Through<orrery::compiler::interpret::InterpretedModel> {
    let compiled = orrery::compiler::compile_str(orrery::models::NINE_SPEED_SOURCE)
        .expect("the shipped model compiles");
    Through::new(compiled.audited().model())
}

fn benches(c: &mut Criterion) {
    let generated = NineSpeedAudit::new(LaunchInputs);
    let through = Through::new(NineSpeedAudit::new(LaunchInputs));
    let interp = interpreted();
    let x = micro_state();
    let t = 0.5;

    let mut g = c.benchmark_group("interp_rhs");
    let mut dx = [0.0; N];
    g.bench_function("generated", |b| {
        b.iter(|| generated.rhs(t, black_box(&x), &mut dx))
    });
    g.bench_function("generated_via_model", |b| {
        b.iter(|| through.rhs(t, black_box(&x), &mut dx))
    });
    g.bench_function("interpreted", |b| {
        b.iter(|| interp.rhs(t, black_box(&x), &mut dx))
    });
    g.finish();

    let mut g = c.benchmark_group("interp_jacobian");
    let mut jac = [[0.0; N]; N];
    g.bench_function("generated", |b| {
        b.iter(|| generated.jacobian(t, black_box(&x), &mut jac))
    });
    g.bench_function("generated_via_model", |b| {
        b.iter(|| through.jacobian(t, black_box(&x), &mut jac))
    });
    g.bench_function("interpreted", |b| {
        b.iter(|| interp.jacobian(t, black_box(&x), &mut jac))
    });
    g.finish();

    let mut g = c.benchmark_group("interp_dfdt");
    let mut ft = [0.0; N];
    g.bench_function("generated", |b| {
        b.iter(|| generated.dfdt(t, black_box(&x), &mut ft))
    });
    g.bench_function("interpreted", |b| {
        b.iter(|| interp.dfdt(t, black_box(&x), &mut ft))
    });
    g.finish();

    let mut g = c.benchmark_group("interp_launch");
    g.sample_size(10);
    g.bench_function("generated", |b| {
        b.iter(|| launch(&mut NineSpeedAudit::new(LaunchInputs)))
    });
    g.bench_function("generated_via_model", |b| {
        b.iter(|| launch(&mut Through::new(NineSpeedAudit::new(LaunchInputs))))
    });
    let mut sys = interpreted();
    g.bench_function("interpreted", |b| b.iter(|| launch(&mut sys)));
    g.finish();
}

fn report(since: SystemTime) {
    println!("\ninterpreted / generated on NineSpeedAudit (N = {N}), criterion medians:");
    for group in [
        "interp_rhs",
        "interp_jacobian",
        "interp_dfdt",
        "interp_launch",
    ] {
        let gen_ = median_ns(group, "generated", since);
        let via = median_ns(group, "generated_via_model", since);
        let int = median_ns(group, "interpreted", since);
        if let (Some(g), Some(i)) = (gen_, int) {
            let via = via.map_or(String::from("–"), |v| format!("{v:.0} ns"));
            println!(
                "{group:16} generated {g:>12.0} ns  via Model {via:>12}  interpreted {i:>12.0} ns  ratio {:.2}",
                i / g
            );
        }
    }
}

fn main() {
    let since = SystemTime::now();
    let args: Vec<String> = std::env::args().collect();
    let benchmarking = args.iter().any(|a| a == "--bench") && !args.iter().any(|a| a == "--test");
    // The interpreted launch ends where the generated one does.
    let (a, b) = (
        launch(&mut NineSpeedAudit::new(LaunchInputs)),
        launch(&mut interpreted()),
    );
    for i in 0..N {
        assert!(
            (a[i] - b[i]).abs() <= 1e-9 * a[i].abs().max(1.0),
            "state {i}: generated {:e}, interpreted {:e}",
            a[i],
            b[i]
        );
    }
    let mut c = Criterion::default()
        .without_plots()
        .configure_from_args()
        .output_directory(&criterion_home());
    benches(&mut c);
    c.final_summary();
    if benchmarking {
        report(since);
    }
}
