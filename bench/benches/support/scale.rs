//! The scale measurements (issue 11, item 4), shared by `benches/scale.rs`
//! (`cargo bench-scale`, this table alone) and `benches/nine_speed.rs`
//! (`cargo bench-nine`, which prints it after its own tables): for every
//! generated model — Simpson, the Lepelletier fixture, the nine-speed and
//! its audit variant, the ten-speed fixture and its audit variant — one
//! `rhs`, one `jacobian`, the factorization of the iteration matrix
//! 1/(hγ)·I − J both ways (the dense pivoted LU, and the sparse LU along the
//! model's generated plan that the integrator runs), one fixed Rodas4 step
//! (h = 1e-4 s) through `orrery::runtime::Integrator`, and the code
//! generation of the model (`orrery_compiler::generate_file`: parse → check
//! → equations → codegen → prettyplease, what a build script runs; not
//! rustc's time on the result). [`report`] prints the table of
//! `BENCHMARKS.md` ("Scale") from criterion's medians and the least-squares
//! exponent of each column against N.
//!
//! The state of the micro benchmarks is the same recipe for every model:
//! from rest, full throttle and the elements of gear `1` commanded to 20 bar,
//! integrated for 0.5 s (Rodas4, rtol = atol = 1e-6).

use std::hint::black_box;
use std::time::{Duration, SystemTime};

use crate::medians::median_ns;
use crate::support;
use criterion::measurement::WallTime;
use criterion::{BenchmarkGroup, Criterion};
use orrery::runtime::model::Description;
use orrery::runtime::sparse;
use orrery::runtime::{Integrator, LuPlan, Method, Options, System};

/// The step size of the single-step benchmark (s).
const H_STEP: f64 = 1e-4;
/// Rodas4's γ (the diagonal of the iteration matrix 1/(hγ)·I − J).
const GAMMA_RODAS4: f64 = 0.25;
/// How long the state of the micro benchmarks is integrated from rest (s).
const T_STATE: f64 = 0.5;

/// One model of the table.
pub struct Row {
    /// Criterion id and table label.
    id: &'static str,
    n: usize,
    nnz: usize,
    /// Structural non-zeros of L + U along the generated plan.
    slots: usize,
    /// Its `.gear` text and whether the audit variant is generated too.
    source: &'static str,
    audit: bool,
}

/// Constant inputs for a model: full throttle, the elements of gear `1`
/// commanded to 20 bar, everything else 0.
fn launch_inputs<const M: usize>(d: &Description<'_, &str>) -> [f64; M] {
    let mut u = [0.0; M];
    if let Some(e) = &d.engine {
        u[e.throttle.index()] = 1.0;
    }
    let gear = d.gear("1").expect("every model here has a gear `1`");
    for e in gear.elements.iter() {
        u[d.shift_elements[e.index()].command.index()] = 20e5;
    }
    u
}

/// The state of the micro benchmarks: from rest, [`T_STATE`] seconds of
/// `sys` (whose inputs are [`launch_inputs`]).
fn realistic_state<S: System<N>, const N: usize>(sys: &mut S) -> [f64; N] {
    let mut x = [0.0; N];
    let mut integ =
        Integrator::new(Options::new(Method::Rodas4).with_tol(1e-6, 1e-6)).expect("valid options");
    integ
        .integrate(sys, 0.0, &mut x, T_STATE, &mut ())
        .unwrap_or_else(|e| panic!("the launch from rest integrates: {e}"));
    x
}

/// The reference factorization: a dense LU with partial pivoting of the
/// iteration matrix `a` (`support::lu_factor`, a copy of the runtime's
/// `linalg::lu_factor`, the integrator's fallback).
fn factor_dense<const N: usize>(a: &mut [[f64; N]; N], piv: &mut [usize; N]) -> bool {
    support::lu_factor(a, piv).is_ok()
}

/// The factorization the integrator runs per step: the sparse LU along the
/// model's generated plan (`LU_PLAN`), from J's values in the plan's entry
/// order (gather, shift 1/(hγ), eliminate). Without the backward-error check of
/// the first solve, which the integrator adds.
fn factor_iteration_matrix(plan: &LuPlan<'_>, jac: &[f64], shift: f64, vals: &mut [f64]) -> bool {
    sparse::factor(plan, jac, shift, vals).is_ok()
}

/// Registers rhs, Jacobian, LU and step of one model.
/// A group of the scale table's short evaluations: 0.3 s warm-up, 1 s of
/// samples (one model per id, so the table's ratios come from one run).
fn quick_group<'c>(
    c: &'c mut Criterion,
    name: &str,
) -> criterion::BenchmarkGroup<'c, criterion::measurement::WallTime> {
    let mut g = c.benchmark_group(name);
    g.warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1));
    g
}

fn micro<S: System<N>, const N: usize>(c: &mut Criterion, id: &str, mut sys: S) {
    let x = realistic_state(&mut sys);
    let t = T_STATE;
    let mut jac = [[0.0; N]; N];
    sys.jacobian(t, &x, &mut jac);
    let a = support::iteration_matrix(&jac, H_STEP, GAMMA_RODAS4);
    {
        let (mut m, mut p) = (a, [0usize; N]);
        assert!(
            factor_dense(&mut m, &mut p),
            "{id}: a regular iteration matrix"
        );
    }
    let plan = sys.lu_plan().expect("generated models carry their LU plan");
    assert!(plan.is_consistent(N), "{id}: a consistent plan");
    // J's values in the plan's entry order, as the integrator hands them
    // to the factorization.
    let mut jac_flat = vec![0.0; plan.entries.len()];
    sparse::gather(&plan, jac.as_flattened(), &mut jac_flat);
    let shift = 1.0 / (H_STEP * GAMMA_RODAS4);
    let mut vals = vec![0.0; plan.slots];
    assert!(
        factor_iteration_matrix(&plan, &jac_flat, shift, &mut vals),
        "{id}: non-zero static pivots"
    );
    let mut g = quick_group(c, "scale_rhs");
    g.bench_function(id, |b| {
        let mut dx = [0.0; N];
        b.iter(|| {
            sys.rhs(black_box(t), black_box(&x), &mut dx);
            black_box(&dx);
        })
    });
    g.finish();
    let mut g = quick_group(c, "scale_jacobian");
    g.bench_function(id, |b| {
        let mut j = [[0.0; N]; N];
        b.iter(|| {
            sys.jacobian(black_box(t), black_box(&x), &mut j);
            black_box(&j);
        })
    });
    g.finish();
    let mut g = quick_group(c, "scale_lu");
    g.bench_function(id, |b| {
        b.iter(|| {
            let mut m = black_box(a);
            let mut p = [0usize; N];
            let ok = factor_dense(&mut m, &mut p);
            black_box((m, p, ok))
        })
    });
    g.finish();
    let mut g = quick_group(c, "scale_lu_sparse");
    g.bench_function(id, |b| {
        b.iter(|| {
            let ok =
                factor_iteration_matrix(&plan, black_box(&jac_flat), black_box(shift), &mut vals);
            black_box(vals.first());
            black_box(ok)
        })
    });
    g.finish();
    let mut g = c.benchmark_group("scale_step");
    g.warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    let mut integ = Integrator::new(Options::new(Method::Rodas4)).expect("valid options");
    bench_step(&mut g, id, &mut integ, &sys, t, x, H_STEP);
    g.finish();
}

/// Registers one fixed step of size h from (t, x) (`Integrator::step_fixed`,
/// the state restored for every iteration): the step benchmark of this table
/// and of `cargo bench-nine`'s `micro` group.
pub fn bench_step<S: System<N>, const N: usize>(
    g: &mut BenchmarkGroup<'_, WallTime>,
    id: &str,
    integ: &mut Integrator<N>,
    sys: &S,
    t: f64,
    x: [f64; N],
    h: f64,
) {
    g.bench_function(id, |b| {
        b.iter(|| {
            let mut xs = black_box(x);
            let err = integ.step_fixed(sys, black_box(t), &mut xs, h);
            black_box((xs, err))
        })
    });
}

/// Registers the code generation of one model (as the root build script
/// calls it).
fn compile(c: &mut Criterion, row: &Row) {
    let opts = orrery::compiler::CodegenOptions {
        runtime: "crate::runtime".parse().expect("a valid path"),
        ..Default::default()
    };
    let mut g = c.benchmark_group("scale_compile");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    g.bench_function(row.id, |b| {
        b.iter(|| {
            let code = orrery::compiler::generate_file(
                black_box(row.source),
                "model.gear",
                &opts,
                row.audit,
            )
            .unwrap_or_else(|e| panic!("{e}"));
            black_box(code.len())
        })
    });
    g.finish();
}

/// Every model of the table, measured.
pub fn rows(c: &mut Criterion) -> Vec<Row> {
    use orrery::models::{nine_speed, nine_speed_audit, simpson};
    use orrery_bench::models::{lepelletier, ten_speed, ten_speed_audit};
    macro_rules! model {
        ($id:literal, $module:ident, $ty:ident, $source:expr, $audit:expr) => {{
            let u = launch_inputs::<{ $module::M }>(&$module::DESCRIPTION);
            micro::<_, { $module::N }>(c, $id, $module::$ty::new(u));
            Row {
                id: $id,
                n: $module::N,
                nnz: $module::JACOBIAN_NNZ,
                slots: $module::LU_PLAN.slots,
                source: $source,
                audit: $audit,
            }
        }};
    }
    let rows = vec![
        model!(
            "simpson",
            simpson,
            Simpson,
            orrery::models::SIMPSON_SOURCE,
            false
        ),
        model!(
            "lepelletier",
            lepelletier,
            Lepelletier,
            orrery_bench::models::LEPELLETIER_SOURCE,
            false
        ),
        model!(
            "nine_speed",
            nine_speed,
            NineSpeed,
            orrery::models::NINE_SPEED_SOURCE,
            false
        ),
        model!(
            "nine_speed_audit",
            nine_speed_audit,
            NineSpeedAudit,
            orrery::models::NINE_SPEED_SOURCE,
            true
        ),
        model!(
            "ten_speed",
            ten_speed,
            TenSpeed,
            orrery_bench::models::TEN_SPEED_SOURCE,
            false
        ),
        model!(
            "ten_speed_audit",
            ten_speed_audit,
            TenSpeedAudit,
            orrery_bench::models::TEN_SPEED_SOURCE,
            true
        ),
    ];
    for row in &rows {
        compile(c, row);
    }
    rows
}

/// Least-squares slope of log(y) over log(N): cost ∝ N^slope.
fn exponent(points: &[(usize, f64)]) -> Option<f64> {
    if points.len() < 2 {
        return None;
    }
    let n = points.len() as f64;
    let (mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0);
    for &(x, y) in points {
        let (lx, ly) = ((x as f64).ln(), y.ln());
        sx += lx;
        sy += ly;
        sxx += lx * lx;
        sxy += lx * ly;
    }
    Some((n * sxy - sx * sy) / (n * sxx - sx * sx))
}

pub fn report(rows: &[Row], since: SystemTime) {
    let cell = |v: Option<f64>, scale: f64, digits: usize| {
        v.map_or("–".to_string(), |v| format!("{:.*}", digits, v / scale))
    };
    println!("\n### Scale: cost against the number of states (criterion medians)\n");
    println!(
        "| model | N | Jacobian non-zeros | L+U slots | rhs (ns) | jacobian (ns) | dense LU (ns) | sparse LU (ns) | Rodas4 step (µs) | code generation (ms) |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    // (criterion group, column label, divisor of ns, digits)
    let groups = [
        ("scale_rhs", "rhs", 1.0, 0),
        ("scale_jacobian", "jacobian", 1.0, 0),
        ("scale_lu", "dense LU", 1.0, 0),
        ("scale_lu_sparse", "sparse LU", 1.0, 0),
        ("scale_step", "step", 1e3, 2),
        ("scale_compile", "code generation", 1e6, 1),
    ];
    let mut columns: Vec<Vec<(usize, f64)>> = vec![Vec::new(); groups.len()];
    for row in rows {
        let cells: Vec<String> = groups
            .iter()
            .zip(&mut columns)
            .map(|(&(group, _, scale, digits), col)| {
                let v = median_ns(group, row.id, since);
                if let Some(v) = v {
                    col.push((row.n, v));
                }
                cell(v, scale, digits)
            })
            .collect();
        let label = if row.audit {
            format!("{} ¹", row.id)
        } else {
            row.id.to_string()
        };
        println!(
            "| {label} | {} | {} | {} | {} |",
            row.n,
            row.nnz,
            row.slots,
            cells.join(" | ")
        );
    }
    println!(
        "\n¹ Audit variant; its code generation is `generate_file(…, audit = true)` as the build \
         script calls it, which generates the model and its audit variant."
    );
    let fmt = |e: Option<f64>| e.map_or("–".to_string(), |e| format!("{e:.2}"));
    let nnz: Vec<(usize, f64)> = rows.iter().map(|r| (r.n, r.nnz as f64)).collect();
    let slots: Vec<(usize, f64)> = rows.iter().map(|r| (r.n, r.slots as f64)).collect();
    let mut parts = vec![
        format!("Jacobian non-zeros {}", fmt(exponent(&nnz))),
        format!("L+U slots {}", fmt(exponent(&slots))),
    ];
    for ((_, label, _, _), col) in groups.iter().zip(&columns) {
        parts.push(format!("{label} {}", fmt(exponent(col))));
    }
    println!(
        "\nLeast-squares exponents over the models (cost ∝ N^e): {}.",
        parts.join(", ")
    );
}
