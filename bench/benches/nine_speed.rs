//! Benchmarks on the paper's full vehicle model (`models/nine_speed.gear`,
//! N = 29 states): one `rhs`, one `jacobian`, one fixed Rodas4 / Rodas5P
//! step, and a whole 3 s take-off launch at rtol 1e-6; the baselines (the
//! same integrator with a finite-difference Jacobian, diffsol's BDF and
//! SDIRK solvers on the same generated rhs/jacobian), accuracy against a
//! Rodas5P reference at rtol 1e-10, and where a step's time goes; then
//! issue 11's scale table over every generated model (`support/scale.rs`,
//! also alone as `cargo bench-scale`).
//!
//! `cargo bench -p orrery-bench --features bench --bench nine_speed`
//! (`cargo bench-nine`) measures with criterion, then prints the summary
//! tables of `BENCHMARKS.md` from criterion's medians
//! (`target/criterion/*/*/new/estimates.json`); `… --bench nine_speed --
//! --test` runs every benchmark once (no timing, no tables).
#![allow(clippy::needless_range_loop, missing_docs)]

#[path = "support/diffsol_model.rs"]
mod diffsol_model;
#[path = "support/medians.rs"]
mod medians;
#[path = "support/scale.rs"]
mod scale;
mod support;

use medians::{criterion_home, median_ns};
use std::hint::black_box;
use std::rc::Rc;
use std::sync::OnceLock;
use std::time::{Duration, SystemTime};

use criterion::Criterion;
use diffsol::{
    NalgebraLU, NalgebraMat, OdeBuilder, OdeSolverMethod, OdeSolverStopReason, VectorCommon,
};
use orrery::models::nine_speed::{self, N};
use orrery::runtime::sparse as sparse_lu;
use orrery::runtime::{Integrator, Method, Options, SampleEvery, System};

use diffsol_model::DiffsolModel;
use support::{
    CallCounts, Counting, FdJacobian, LAUNCH_END, OPEN_CLUTCH_BRISTLES, SparseLu,
    form_iteration_matrix, iteration_matrix, launch_initial_state, launch_model, lu_factor,
    lu_solve, typical_scales,
};

/// The step size of the single-step benchmarks (s).
const H_STEP: f64 = 1e-4;
/// Time of the "realistic state" of the micro benchmarks: FC1 slipping,
/// vehicle starting to move.
const T_MID: f64 = 0.5;
/// Headline tolerance (rtol = atol, as `scenarios/take-off.toml`).
const RTOL: f64 = 1e-6;
/// Reference tolerance (Rodas5P).
const RTOL_REF: f64 = 1e-10;
/// Interval of the samples the accuracy is measured at (s).
const SAMPLE_DT: f64 = 0.01;
/// Tolerances of the work–precision sweep.
const SWEEP: [f64; 6] = [1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9];

/// Rodas4's γ (the diagonal of the iteration matrix 1/(hγ)·I − J).
const GAMMA_RODAS4: f64 = 0.25;

// ---------------------------------------------------------------- solvers

/// Who integrates the launch.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Solver {
    /// orrery's integrator with the generated Jacobian.
    Orrery(Method),
    /// orrery's integrator with forward differences of the generated rhs.
    OrreryFd(Method),
    /// diffsol's variable-order BDF.
    DiffsolBdf,
    /// diffsol's TR-BDF2 (SDIRK).
    DiffsolTrBdf2,
    /// diffsol's ESDIRK34.
    DiffsolEsdirk34,
}

impl Solver {
    fn name(self) -> String {
        match self {
            Solver::Orrery(m) => format!("orrery {}", m.name()),
            Solver::OrreryFd(m) => format!("orrery {} + FD Jacobian", m.name()),
            Solver::DiffsolBdf => "diffsol BDF".into(),
            Solver::DiffsolTrBdf2 => "diffsol TR-BDF2".into(),
            Solver::DiffsolEsdirk34 => "diffsol ESDIRK34".into(),
        }
    }

    /// A criterion id (a directory name).
    fn id(self) -> String {
        match self {
            Solver::Orrery(m) => format!("orrery_{}", m.name().to_lowercase()),
            Solver::OrreryFd(m) => format!("orrery_{}_fd", m.name().to_lowercase()),
            Solver::DiffsolBdf => "diffsol_bdf".into(),
            Solver::DiffsolTrBdf2 => "diffsol_tr-bdf2".into(),
            Solver::DiffsolEsdirk34 => "diffsol_esdirk34".into(),
        }
    }
}

/// Receives the samples of a run.
type Sink<'a> = &'a mut dyn FnMut(f64, &[f64; N]);

/// Counters of one run, in the solver's own terms plus our call counts.
#[derive(Clone, Copy, Debug, Default)]
struct RunCounts {
    steps: usize,
    rejected: usize,
    rhs: u64,
    jacobian: u64,
    dfdt: u64,
    lu: usize,
    newton: usize,
}

/// Integrates the launch to `LAUNCH_END` with `solver` at rtol = atol =
/// `tol`; `sink` receives samples every `SAMPLE_DT` (from the solver's dense
/// output / interpolation, never extra steps). The state at the end.
fn run<S: System<N> + 'static>(
    solver: Solver,
    sys: S,
    tol: f64,
    mut sink: Option<Sink<'_>>,
) -> Result<([f64; N], RunCounts), String> {
    let mut x = launch_initial_state();
    match solver {
        Solver::Orrery(method) | Solver::OrreryFd(method) => {
            let opts = Options::new(method).with_tol(tol, tol);
            let mut integ = Integrator::new(opts).map_err(|e| e.to_string())?;
            let stats = if matches!(solver, Solver::OrreryFd(_)) {
                let mut fd = FdJacobian::forward(sys);
                orrery_integrate(&mut integ, &mut fd, &mut x, &mut sink)?
            } else {
                let mut sys = sys;
                orrery_integrate(&mut integ, &mut sys, &mut x, &mut sink)?
            };
            Ok((
                x,
                RunCounts {
                    steps: stats.steps,
                    rejected: stats.rejected,
                    lu: stats.lu_decomps,
                    rhs: stats.f_evals as u64,
                    jacobian: stats.jac_evals as u64,
                    ..RunCounts::default()
                },
            ))
        }
        Solver::DiffsolBdf | Solver::DiffsolTrBdf2 | Solver::DiffsolEsdirk34 => {
            let model = DiffsolModel::new(sys, x);
            let mut problem = OdeBuilder::<NalgebraMat<f64>>::new()
                .t0(0.0)
                .rtol(tol)
                .atol([tol])
                .build_from_eqn(model)
                .map_err(|e| e.to_string())?;
            // diffsol's defaults otherwise; the step budget as orrery's
            // (100 000 instead of 5000, which the tight tolerances exceed).
            problem.ode_options.max_number_timesteps = 100_000;
            type Ls = NalgebraLU<f64>;
            let stats = match solver {
                Solver::DiffsolBdf => {
                    let s = problem.bdf::<Ls>().map_err(|e| e.to_string())?;
                    diffsol_integrate(s, &mut x, &mut sink)?
                }
                Solver::DiffsolTrBdf2 => {
                    let s = problem.tr_bdf2::<Ls>().map_err(|e| e.to_string())?;
                    diffsol_integrate(s, &mut x, &mut sink)?
                }
                _ => {
                    let s = problem.esdirk34::<Ls>().map_err(|e| e.to_string())?;
                    diffsol_integrate(s, &mut x, &mut sink)?
                }
            };
            Ok((x, stats))
        }
    }
}

fn orrery_integrate<S: System<N>>(
    integ: &mut Integrator<N>,
    sys: &mut S,
    x: &mut [f64; N],
    sink: &mut Option<Sink<'_>>,
) -> Result<orrery::runtime::Stats, String> {
    let r = match sink {
        Some(f) => {
            let mut obs = SampleEvery::new(SAMPLE_DT, |t: f64, x: &[f64; N]| f(t, x));
            integ.integrate(sys, 0.0, x, LAUNCH_END, &mut obs)
        }
        None => integ.integrate(sys, 0.0, x, LAUNCH_END, &mut ()),
    };
    r.map_err(|e| e.to_string())
}

/// Steps a diffsol solver through the launch, stopping exactly at the
/// corners of the FC1 command (as orrery does) and at the end.
fn diffsol_integrate<'a, Eqn, S>(
    mut solver: S,
    x: &mut [f64; N],
    sink: &mut Option<Sink<'_>>,
) -> Result<RunCounts, String>
where
    Eqn: diffsol::OdeEquations<T = f64, V = diffsol::NalgebraVec<f64>> + 'a,
    S: OdeSolverMethod<'a, Eqn>,
{
    let stops = [1.0, 1.5, LAUNCH_END];
    let mut k = 0usize;
    let mut next_sample = 0.0;
    if let Some(f) = sink.as_mut() {
        f(0.0, x);
        k = 1;
        next_sample = SAMPLE_DT;
    }
    for stop in stops {
        solver.set_stop_time(stop).map_err(|e| e.to_string())?;
        loop {
            let reason = solver.step().map_err(|e| e.to_string())?;
            if let Some(f) = sink.as_mut() {
                let t = solver.state().t;
                while next_sample <= t * (1.0 + 1e-14) && next_sample <= LAUNCH_END + 1e-12 {
                    let y = solver.interpolate(next_sample).map_err(|e| e.to_string())?;
                    let y: [f64; N] = y.inner().as_slice().try_into().expect("N states");
                    f(next_sample, &y);
                    k += 1;
                    next_sample = k as f64 * SAMPLE_DT;
                }
            }
            if matches!(reason, OdeSolverStopReason::TstopReached) {
                break;
            }
        }
    }
    let y = solver.state().y;
    *x = y.inner().as_slice().try_into().expect("N states");
    let st = solver.get_statistics();
    Ok(RunCounts {
        steps: st.number_of_steps,
        rejected: st.number_of_error_test_failures,
        lu: st.number_of_linear_solver_setups,
        newton: st.number_of_nonlinear_solver_iterations,
        ..RunCounts::default()
    })
}

// ---------------------------------------------------------------- fixtures

/// States and reference data computed once, untimed.
struct Fixture {
    /// A realistic state: the launch at `T_MID`.
    x_mid: [f64; N],
    /// The reference samples (every `SAMPLE_DT`, Rodas5P at `RTOL_REF`).
    reference: Vec<[f64; N]>,
}

impl Fixture {
    fn new() -> Self {
        let opts = Options::new(Method::Rodas4).with_tol(RTOL, RTOL);
        let mut integ = Integrator::new(opts).expect("valid options");
        let mut x_mid = launch_initial_state();
        integ
            .integrate(&mut launch_model(), 0.0, &mut x_mid, T_MID, &mut ())
            .expect("the launch integrates to T_MID");
        let mut reference = Vec::new();
        run(
            Solver::Orrery(Method::Rodas5P),
            launch_model(),
            RTOL_REF,
            Some(&mut |_t, x| reference.push(*x)),
        )
        .expect("the reference run succeeds");
        Fixture { x_mid, reference }
    }

    /// The largest error over all samples and the states that act on the
    /// launch, each relative to max(|reference|, typical magnitude of the
    /// state); where it occurs (state, time); and the largest error at the
    /// end state alone.
    fn error(&self, samples: &[[f64; N]]) -> Error {
        let scale = typical_scales();
        let states: Vec<usize> = (0..N)
            .filter(|i| !OPEN_CLUTCH_BRISTLES.contains(i))
            .collect();
        let err = |a: &[f64; N], r: &[f64; N]| {
            states
                .iter()
                .map(|&i| ((a[i] - r[i]).abs() / r[i].abs().max(scale[i]), i))
                .fold((0.0, 0), |m, e| if e.0 > m.0 { e } else { m })
        };
        if samples.len() != self.reference.len() {
            return Error {
                max: f64::NAN,
                state: 0,
                t: f64::NAN,
                end: f64::NAN,
            };
        }
        let (mut max, mut state, mut t) = (0.0, 0, 0.0);
        for (k, (a, r)) in samples.iter().zip(&self.reference).enumerate() {
            let (e, i) = err(a, r);
            if e > max {
                (max, state, t) = (e, i, k as f64 * SAMPLE_DT);
            }
        }
        let n = samples.len();
        let end = err(&samples[n - 1], &self.reference[n - 1]).0;
        Error { max, state, t, end }
    }
}

/// The accuracy of one run against the reference.
#[derive(Clone, Copy, Debug)]
struct Error {
    /// Largest scaled error over the samples.
    max: f64,
    /// The state and time where it occurs.
    state: usize,
    t: f64,
    /// Largest scaled error at the end.
    end: f64,
}

impl Error {
    fn at(&self) -> String {
        format!("{} @ {:.2} s", nine_speed::STATE_NAMES[self.state], self.t)
    }
}

// ---------------------------------------------------------------- benches

fn micro(c: &mut Criterion, fx: &Fixture) {
    let sys = launch_model();
    let fd = FdJacobian::forward(launch_model());
    let fdc = FdJacobian::central(launch_model());
    let x = fx.x_mid;
    let t = T_MID;
    let mut jac = [[0.0; N]; N];
    sys.jacobian(t, &x, &mut jac);
    let a = iteration_matrix(&jac, H_STEP, GAMMA_RODAS4);
    let sparse = SparseLu::new(&nine_speed::JACOBIAN_PATTERN, true);
    let a_perm = sparse.permute(&a);
    let mut lu = a;
    let mut piv = [0usize; N];
    lu_factor(&mut lu, &mut piv).expect("a regular iteration matrix");

    let mut g = c.benchmark_group("micro");
    g.warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    g.bench_function("rhs", |b| {
        let mut dx = [0.0; N];
        b.iter(|| {
            sys.rhs(black_box(t), black_box(&x), &mut dx);
            black_box(&dx);
        })
    });
    g.bench_function("jacobian", |b| {
        let mut j = [[0.0; N]; N];
        b.iter(|| {
            sys.jacobian(black_box(t), black_box(&x), &mut j);
            black_box(&j);
        })
    });
    // What the integrator calls with the sparse plan: the structural
    // non-zeros only, in the plan's order (no N×N buffer to zero).
    g.bench_function("jacobian_values", |b| {
        let mut v = [0.0; nine_speed::JACOBIAN_NNZ];
        b.iter(|| {
            sys.jacobian_values(black_box(t), black_box(&x), &mut v);
            black_box(&v);
        })
    });
    g.bench_function("jacobian_fd_forward", |b| {
        let mut j = [[0.0; N]; N];
        b.iter(|| {
            fd.jacobian(black_box(t), black_box(&x), &mut j);
            black_box(&j);
        })
    });
    g.bench_function("jacobian_fd_central", |b| {
        let mut j = [[0.0; N]; N];
        b.iter(|| {
            fdc.jacobian(black_box(t), black_box(&x), &mut j);
            black_box(&j);
        })
    });
    g.bench_function("dfdt", |b| {
        let mut ft = [0.0; N];
        b.iter(|| {
            sys.dfdt(black_box(t), black_box(&x), &mut ft);
            black_box(&ft);
        })
    });
    g.bench_function("iteration_matrix", |b| {
        let mut m = [[0.0; N]; N];
        b.iter(|| {
            form_iteration_matrix(black_box(&jac), black_box(H_STEP), GAMMA_RODAS4, &mut m);
            black_box(&m);
        })
    });
    g.bench_function("lu_dense", |b| {
        b.iter(|| {
            let mut m = black_box(a);
            let mut p = [0usize; N];
            let r = lu_factor(&mut m, &mut p);
            black_box((m, p, r))
        })
    });
    g.bench_function("lu_sparse_tape", |b| {
        b.iter(|| {
            let mut m = black_box(a_perm);
            let r = sparse.factor(&mut m);
            black_box((m, r))
        })
    });
    // The product's factorization: the generated plan (`LU_PLAN`), from J's
    // values (gather, shift, eliminate), as the integrator calls it.
    let plan = nine_speed::LU_PLAN;
    let shift = 1.0 / (H_STEP * GAMMA_RODAS4);
    let mut jac_flat = vec![0.0; plan.entries.len()];
    sparse_lu::gather(&plan, jac.as_flattened(), &mut jac_flat);
    g.bench_function("lu_sparse", |b| {
        let mut vals = vec![0.0; plan.slots];
        b.iter(|| {
            let r = sparse_lu::factor(&plan, black_box(&jac_flat), black_box(shift), &mut vals);
            let _ = black_box((&vals, r));
        })
    });
    let mut vals = vec![0.0; plan.slots];
    sparse_lu::factor(&plan, &jac_flat, shift, &mut vals).expect("non-zero pivots");
    g.bench_function("lu_solve_sparse", |b| {
        let mut rhs = [0.0; N];
        sys.rhs(t, &x, &mut rhs);
        b.iter(|| {
            let mut v = black_box(rhs);
            sparse_lu::solve(&plan, black_box(&vals), &mut v);
            black_box(&v);
        })
    });
    g.bench_function("backward_error_check", |b| {
        let mut rhs = [0.0; N];
        sys.rhs(t, &x, &mut rhs);
        let mut v = rhs;
        sparse_lu::solve(&plan, &vals, &mut v);
        b.iter(|| {
            black_box(sparse_lu::backward_error(
                &plan,
                black_box(&jac_flat),
                shift,
                black_box(&rhs),
                black_box(&v),
            ))
        })
    });
    g.bench_function("lu_solve", |b| {
        let mut rhs = [0.0; N];
        sys.rhs(t, &x, &mut rhs);
        b.iter(|| {
            let mut v = black_box(rhs);
            lu_solve(black_box(&lu), &piv, &mut v);
            black_box(&v);
        })
    });
    let mut lu_sp = a_perm;
    sparse
        .factor(&mut lu_sp)
        .expect("static pivots suffice here");
    g.bench_function("lu_solve_sparse_tape", |b| {
        let mut rhs = [0.0; N];
        sys.rhs(t, &x, &mut rhs);
        b.iter(|| {
            let mut v = black_box(rhs);
            sparse.solve(black_box(&lu_sp), &mut v);
            black_box(&v);
        })
    });
    for (id, method) in [
        ("step_rodas4", Method::Rodas4),
        ("step_rodas5p", Method::Rodas5P),
    ] {
        let mut integ =
            Integrator::new(Options::new(method).with_tol(RTOL, RTOL)).expect("valid options");
        scale::bench_step(&mut g, id, &mut integ, &sys, t, x, H_STEP);
    }
    g.finish();
}

/// The building blocks of the generated rhs and Jacobian, to explain their
/// times: the `libm` functions they call through `orrery_runtime::math`
/// (and `std`'s for comparison), the table interpolation, one division.
fn primitives(c: &mut Criterion, fx: &Fixture) {
    use orrery::runtime::math;
    // The friction curve of `models/nine_speed.gear`, 7 knots.
    let xs = [0.0, 0.5, 2.0, 10.0, 50.0, 200.0, 500.0];
    let ys = [0.100, 0.110, 0.120, 0.125, 0.125, 0.123, 0.120];
    let mut ms = [0.0; 7];
    math::pchip_slopes(&xs, &ys, &mut ms);
    // Arguments from the realistic state: 8 values, so that each iteration
    // does 8 independent calls (throughput, as in the straight-line rhs).
    let x = fx.x_mid;
    let args: [f64; 8] = core::array::from_fn(|k| 0.01 + (x[k] * 0.01).abs().min(3.0));
    let slips: [f64; 8] = core::array::from_fn(|k| x[k].abs());
    let mut g = c.benchmark_group("primitives");
    g.warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1));
    macro_rules! eight {
        ($id:expr, $v:ident, $e:expr) => {
            g.bench_function($id, |b| {
                b.iter(|| {
                    let a = black_box(args);
                    let _ = slips;
                    black_box(a.map(|$v| $e))
                })
            });
        };
    }
    eight!("libm_atan_x8", v, math::atan(v));
    eight!("libm_sin_x8", v, math::sin(v));
    eight!("libm_tanh_x8", v, math::tanh(v));
    eight!("std_atan_x8", v, v.atan());
    eight!("std_sin_x8", v, v.sin());
    eight!("std_tanh_x8", v, v.tanh());
    eight!("div_x8", v, 1.5 / v);
    g.bench_function("pchip_x8", |b| {
        b.iter(|| black_box(black_box(slips).map(|v| math::pchip(&xs, &ys, &ms, v))))
    });
    g.bench_function("pchip_d1_x8", |b| {
        b.iter(|| black_box(black_box(slips).map(|v| math::pchip_d1(&xs, &ys, &ms, v))))
    });
    g.bench_function("zero_jacobian", |b| {
        let mut j = [[1.0; N]; N];
        b.iter(|| {
            *black_box(&mut j) = [[0.0; N]; N];
            black_box(&j);
        })
    });
    g.finish();
}

fn launches(c: &mut Criterion) {
    let mut g = c.benchmark_group("launch");
    g.warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
        .sample_size(10);
    for solver in launch_solvers() {
        g.bench_function(solver.id(), |b| {
            b.iter(|| black_box(run(solver, launch_model(), RTOL, None).expect("the launch runs")))
        });
    }
    g.finish();
    let mut g = c.benchmark_group("sweep");
    g.warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1))
        .sample_size(10);
    // Tolerance by tolerance, every solver in turn: the runs a ratio compares
    // are measured minutes closer together than solver by solver, so a
    // change of a shared machine's load skews fewer of them.
    for tol in SWEEP {
        for solver in sweep_solvers() {
            if tol == RTOL {
                continue; // measured in the "launch" group
            }
            g.bench_function(sweep_id(solver, tol), |b| {
                b.iter(|| {
                    black_box(run(solver, launch_model(), tol, None).expect("the launch runs"))
                })
            });
        }
    }
    g.finish();
}

/// The take-off scenario through `orrery::sim::simulate` on the generated
/// audit model and on the interpreted audit model of the same declaration
/// (issue 9: the interpreter may cost at most 3× the compiled model).
fn simulators(c: &mut Criterion) {
    use orrery::models::nine_speed_audit::{self, NineSpeedAudit};
    use orrery::sim::{Scenario, simulate};
    let scenario = Scenario::built_in("take-off").expect("built-in scenario");
    let compiled = NineSpeedAudit::new([0.0; nine_speed_audit::M]);
    let interpreted = orrery::compiler::compile_str(orrery::models::NINE_SPEED_SOURCE)
        .expect("the built-in declaration compiles")
        .audited()
        .model();
    let mut g = c.benchmark_group("simulate");
    g.warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(5))
        .sample_size(10);
    g.bench_function("take_off_compiled", |b| {
        b.iter(|| black_box(simulate(&compiled, &scenario, &mut |_| {}).expect("runs")))
    });
    g.bench_function("take_off_interpreted", |b| {
        b.iter(|| black_box(simulate(&interpreted, &scenario, &mut |_| {}).expect("runs")))
    });
    g.finish();
}

/// The interpreted/compiled ratio of [`simulators`] from this run.
fn report_simulators(since: SystemTime) {
    let compiled = median_ns("simulate", "take_off_compiled", since);
    let interpreted = median_ns("simulate", "take_off_interpreted", since);
    println!(
        "simulate take-off: compiled {}, interpreted {}, interpreted/compiled {} (target ≤ 3)",
        fmt_ns(compiled),
        fmt_ns(interpreted),
        ratio(interpreted, compiled)
    );
}

fn launch_solvers() -> [Solver; 6] {
    [
        Solver::Orrery(Method::Rodas4),
        Solver::Orrery(Method::Rodas5P),
        Solver::OrreryFd(Method::Rodas4),
        Solver::DiffsolBdf,
        Solver::DiffsolTrBdf2,
        Solver::DiffsolEsdirk34,
    ]
}

fn sweep_solvers() -> [Solver; 5] {
    [
        Solver::Orrery(Method::Rodas4),
        Solver::Orrery(Method::Rodas5P),
        Solver::DiffsolBdf,
        Solver::DiffsolTrBdf2,
        Solver::DiffsolEsdirk34,
    ]
}

fn sweep_id(solver: Solver, tol: f64) -> String {
    format!("{}_{:e}", solver.id(), tol)
}

// ---------------------------------------------------------------- report

fn fmt_ns(ns: Option<f64>) -> String {
    match ns {
        None => "–".into(),
        Some(v) if v < 1e4 => format!("{v:.0} ns"),
        Some(v) if v < 1e6 => format!("{:.2} µs", v / 1e3),
        Some(v) => format!("{:.2} ms", v / 1e6),
    }
}

fn ratio(a: Option<f64>, b: Option<f64>) -> String {
    match (a, b) {
        (Some(a), Some(b)) => format!("{:.2}", a / b),
        _ => "–".into(),
    }
}

fn scd(e: f64) -> f64 {
    if e > 0.0 { -e.log10() } else { f64::INFINITY }
}

/// Accuracy and counters of one configuration (an untimed run with samples
/// and call counts).
struct Accuracy {
    err: Error,
    counts: RunCounts,
    /// All calls of the generated rhs (finite differences included).
    rhs_calls: u64,
}

fn accuracy(fx: &Fixture, solver: Solver, tol: f64) -> Result<Accuracy, String> {
    let calls = Rc::new(CallCounts::default());
    let sys = Counting::new(launch_model(), calls.clone());
    let mut samples = Vec::new();
    let (_, mut counts) = run(solver, sys, tol, Some(&mut |_t, x| samples.push(*x)))?;
    if counts.rhs == 0 {
        // diffsol: our counts are the solver's.
        counts.rhs = calls.rhs.get();
        counts.jacobian = calls.jacobian.get();
    }
    counts.dfdt = calls.dfdt.get();
    Ok(Accuracy {
        err: fx.error(&samples),
        counts,
        rhs_calls: calls.rhs.get(),
    })
}

/// One row of the launch comparison.
struct Row {
    solver: Solver,
    tol: f64,
    time: Option<f64>,
    acc: Result<Accuracy, String>,
}

fn launch_time(solver: Solver, tol: f64, since: SystemTime) -> Option<f64> {
    if tol == RTOL {
        median_ns("launch", &solver.id(), since)
    } else {
        median_ns("sweep", &sweep_id(solver, tol), since)
    }
}

/// The generated source of `models/nine_speed.gear`, as the root crate's
/// build script writes it (same options; generated again here, since that
/// output lies in the root crate's `OUT_DIR`).
fn generated_nine_speed() -> &'static str {
    static SRC: OnceLock<String> = OnceLock::new();
    SRC.get_or_init(|| {
        let opts = orrery::compiler::CodegenOptions {
            runtime: "crate::runtime".parse().expect("a valid path"),
            ..Default::default()
        };
        orrery::compiler::generate_file(
            orrery::models::NINE_SPEED_SOURCE,
            "models/nine_speed.gear",
            &opts,
            true,
        )
        .unwrap_or_else(|e| panic!("{e}"))
    })
}

/// The number of calls of `math::<name>(` (or of divisions, `name` = "/")
/// in the body of the generated `NineSpeed`'s `fn <func>_at(`, the one body
/// its `System` and `Model` impls both call: `rhs_at`, and for the
/// Jacobian `jacobian_values_at` (what the integrator evaluates; `jacobian_at`
/// only scatters those values into a dense matrix).
fn calls_in_generated(func: &str, name: &str) -> usize {
    let src = generated_nine_speed();
    let func = if func == "jacobian" {
        "jacobian_values"
    } else {
        func
    };
    // The base model's module comes first in the file, its audit variant after.
    let Some(a) = src.find(&format!("fn {func}_at(")) else {
        return 0;
    };
    let body = &src[a..];
    let end = body.find("\n    }\n").unwrap_or(body.len());
    let body = &body[..end];
    if name == "/" {
        body.matches(" / ").count()
    } else {
        body.matches(&format!("math::{name}(")).count()
    }
}

fn report(fx: &Fixture, since: SystemTime) {
    let m = |id: &str| median_ns("micro", id, since);
    let p = |id: &str| median_ns("primitives", id, since).map(|v| v / 8.0);
    println!("\n## Summary (criterion medians of this run)\n");

    println!(
        "### One evaluation, one step (state: the launch at t = {T_MID} s; h = {H_STEP:e} s)\n"
    );
    println!("| what | median | target | measured / target |");
    println!("|---|---|---|---|");
    let rows: [(&str, &str, Option<f64>); 14] = [
        ("rhs", "rhs (generated)", Some(150.0)),
        (
            "jacobian",
            "jacobian (generated, analytic, dense N × N)",
            Some(500.0),
        ),
        (
            "jacobian_values",
            "jacobian_values (the 120 non-zeros only: what the integrator calls)",
            None,
        ),
        (
            "jacobian_fd_forward",
            "jacobian by forward differences (N + 1 rhs)",
            None,
        ),
        (
            "jacobian_fd_central",
            "jacobian by central differences (2N rhs)",
            None,
        ),
        ("dfdt", "dfdt (generated)", None),
        ("iteration_matrix", "form 1/(hγ)·I − J", None),
        (
            "lu_dense",
            "dense LU with partial pivoting (copy of the runtime's)",
            None,
        ),
        (
            "lu_solve",
            "dense forward + back substitution (copy of the runtime's)",
            None,
        ),
        (
            "lu_sparse_tape",
            "sparse LU, static pivots, min. degree (interpreted tape)",
            None,
        ),
        (
            "lu_solve_sparse_tape",
            "sparse substitution (interpreted tape)",
            None,
        ),
        ("step_rodas4", "one Rodas4 step (`step_fixed`)", None),
        ("step_rodas5p", "one Rodas5P step (`step_fixed`)", None),
        ("", "", None),
    ];
    for (id, what, target) in rows {
        if id.is_empty() {
            continue;
        }
        let v = m(id);
        let (tgt, r) = match target {
            Some(tg) => (format!("≤ {tg:.0} ns"), ratio(v, Some(tg))),
            None => (String::new(), String::new()),
        };
        println!("| {what} | {} | {tgt} | {r} |", fmt_ns(v));
    }
    let j = m("jacobian");
    println!(
        "\nFinite-difference / analytic Jacobian time: forward {} (target ≥ 5), central {}.",
        ratio(m("jacobian_fd_forward"), j),
        ratio(m("jacobian_fd_central"), j)
    );
    if let Some(step) = m("step_rodas4") {
        println!(
            "A fixed Rodas4 step of the firmware's 20 µs (`orrery_firmware::H`) costs the same \
             as this one: the firmware loop runs {:.2}× faster than real time.",
            20e3 / step
        );
    }

    // What the rhs and the Jacobian are made of.
    println!("\n### What the generated functions are made of\n");
    println!(
        "Calls in the generated source × the cost of one call (medians of 8 independent calls \
         / 8, arguments from the same state); \"std\" is `f64::atan` etc. for comparison.\n"
    );
    println!("| primitive | libm (runtime::math) | std | calls in rhs | calls in jacobian |");
    println!("|---|---|---|---|---|");
    let prims: [(&str, &str, Option<&str>); 7] = [
        ("pchip", "pchip_x8", None),
        ("pchip_d1", "pchip_d1_x8", None),
        ("atan", "libm_atan_x8", Some("std_atan_x8")),
        ("sin", "libm_sin_x8", Some("std_sin_x8")),
        ("cos", "libm_sin_x8", Some("std_sin_x8")),
        ("tanh", "libm_tanh_x8", Some("std_tanh_x8")),
        ("/", "div_x8", None),
    ];
    let (mut est_rhs, mut est_jac) = (0.0, 0.0);
    for (name, id, std_id) in prims {
        let per = p(id);
        let (cr, cj) = (
            calls_in_generated("rhs", name),
            calls_in_generated("jacobian", name),
        );
        if let Some(per) = per {
            est_rhs += per * cr as f64;
            est_jac += per * cj as f64;
        }
        let label = if name == "/" {
            "division"
        } else if name == "cos" {
            "cos (≈ sin)"
        } else {
            name
        };
        println!(
            "| {label} | {} | {} | {cr} | {cj} |",
            fmt_ns(per),
            std_id.map_or("".into(), |s| fmt_ns(p(s)))
        );
    }
    let zero = median_ns("primitives", "zero_jacobian", since);
    println!(
        "| zeroing the 29 × 29 Jacobian (dense `jacobian` only) | {} | | | 0 |",
        fmt_ns(zero)
    );
    println!(
        "\nCalls counted in `rhs_at` and `jacobian_values_at` of the generated source. Sum of \
         these costs: rhs {} (measured {}), jacobian_values {} (measured {}); the rest is the \
         arithmetic between them, which overlaps with the calls.",
        fmt_ns(Some(est_rhs)),
        fmt_ns(m("rhs")),
        fmt_ns(Some(est_jac)),
        fmt_ns(m("jacobian_values"))
    );

    // Whole launches.
    println!("\n### The 3 s take-off at rtol = atol = {RTOL:e}\n");
    println!(
        "Error: the largest over the {} samples (every {SAMPLE_DT} s, from each solver's dense \
         output / interpolation) and the states of |x − x_ref| / max(|x_ref|, typical \
         magnitude of the state), x_ref = orrery Rodas5P at rtol = atol = {RTOL_REF:e}; scd = \
         −log10(error). All 29 states count except the bristle states z of the open clutches \
         FC3, FC5 and FC6 (no pressure, so no clamp force: their z acts on nothing). \"end\": \
         the same at t = 3 s only.\n",
        fx.reference.len()
    );
    println!(
        "| solver | wall time | × real time | error (scd) | largest at | end error (scd) | steps | \
         rejected | f evals | J evals | LU | Newton its | rhs calls |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut rows = Vec::new();
    for solver in launch_solvers() {
        rows.push(Row {
            solver,
            tol: RTOL,
            time: launch_time(solver, RTOL, since),
            acc: accuracy(fx, solver, RTOL),
        });
    }
    for r in &rows {
        match &r.acc {
            Ok(a) => println!(
                "| {} | {} | {} | {:.1e} ({:.2}) | {} | {:.1e} ({:.2}) | {} | {} | {} | {} | {} | {} | {} |",
                r.solver.name(),
                fmt_ns(r.time),
                r.time
                    .map_or("–".into(), |t| format!("{:.0}", LAUNCH_END * 1e9 / t)),
                a.err.max,
                scd(a.err.max),
                a.err.at(),
                a.err.end,
                scd(a.err.end),
                a.counts.steps,
                a.counts.rejected,
                a.counts.rhs,
                a.counts.jacobian,
                a.counts.lu,
                if a.counts.newton > 0 {
                    a.counts.newton.to_string()
                } else {
                    "–".into()
                },
                a.rhs_calls,
            ),
            Err(e) => println!("| {} | {} | failed: {e} |", r.solver.name(), fmt_ns(r.time)),
        }
    }
    let t = |s: Solver| rows.iter().find(|r| r.solver == s).and_then(|r| r.time);
    let r4 = t(Solver::Orrery(Method::Rodas4));
    println!(
        "\nWall-time ratios at rtol {RTOL:e}: FD-Jacobian / analytic (Rodas4) {}; orrery Rodas4 / \
         diffsol BDF {}, / TR-BDF2 {}, / ESDIRK34 {} (equal tolerance, not equal accuracy: see \
         below).",
        ratio(t(Solver::OrreryFd(Method::Rodas4)), r4),
        ratio(r4, t(Solver::DiffsolBdf)),
        ratio(r4, t(Solver::DiffsolTrBdf2)),
        ratio(r4, t(Solver::DiffsolEsdirk34)),
    );

    // Work–precision sweep.
    println!("\n### Work–precision (rtol = atol swept)\n");
    println!(
        "| solver | rtol | wall time | error (scd) | largest at | steps | f evals | J evals | LU |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    let mut sweep = Vec::new();
    for solver in sweep_solvers() {
        for tol in SWEEP {
            let acc = accuracy(fx, solver, tol);
            let time = launch_time(solver, tol, since);
            match &acc {
                Ok(a) => println!(
                    "| {} | {tol:e} | {} | {:.1e} ({:.2}) | {} | {} | {} | {} | {} |",
                    solver.name(),
                    fmt_ns(time),
                    a.err.max,
                    scd(a.err.max),
                    a.err.at(),
                    a.counts.steps,
                    a.counts.rhs,
                    a.counts.jacobian,
                    a.counts.lu
                ),
                Err(e) => println!(
                    "| {} | {tol:e} | {} | failed: {e} | | | | | |",
                    solver.name(),
                    fmt_ns(time)
                ),
            }
            sweep.push(Row {
                solver,
                tol,
                time,
                acc,
            });
        }
    }
    equal_accuracy(&sweep);

    breakdown(fx, since);
}

/// orrery against each diffsol method at equal or better accuracy: for
/// each accuracy reached by one side, the cheapest configuration of the
/// other side that is at least as accurate.
fn equal_accuracy(sweep: &[Row]) {
    let ok = |r: &&Row| r.acc.is_ok() && r.time.is_some();
    let err = |r: &Row| r.acc.as_ref().map_or(f64::INFINITY, |a| a.err.max);
    let cheapest = |solver: Solver, max_err: f64| {
        sweep
            .iter()
            .filter(ok)
            .filter(|r| r.solver == solver && err(r) <= max_err)
            .min_by(|a, b| a.time.partial_cmp(&b.time).expect("times"))
    };
    println!("\n### orrery against diffsol at equal or better accuracy\n");
    println!(
        "For each diffsol configuration: the cheapest orrery configuration (Rodas4 or Rodas5P, \
         any swept rtol) whose error is at most diffsol's, and the ratio of wall times (target \
         ≤ 0.5).\n"
    );
    println!(
        "| diffsol | its error (scd) | its time | cheapest orrery as accurate | orrery error (scd) | orrery time | orrery / diffsol |"
    );
    println!("|---|---|---|---|---|---|---|");
    for d in sweep
        .iter()
        .filter(ok)
        .filter(|r| !matches!(r.solver, Solver::Orrery(_)))
    {
        let best = [Method::Rodas4, Method::Rodas5P]
            .into_iter()
            .filter_map(|m| cheapest(Solver::Orrery(m), err(d)))
            .min_by(|a, b| a.time.partial_cmp(&b.time).expect("times"));
        match best {
            Some(o) => println!(
                "| {} rtol {:e} | {:.1e} ({:.2}) | {} | {} rtol {:e} | {:.1e} ({:.2}) | {} | {} |",
                d.solver.name(),
                d.tol,
                err(d),
                scd(err(d)),
                fmt_ns(d.time),
                o.solver.name(),
                o.tol,
                err(o),
                scd(err(o)),
                fmt_ns(o.time),
                ratio(o.time, d.time)
            ),
            None => println!(
                "| {} rtol {:e} | {:.1e} ({:.2}) | {} | none in the sweep | | | |",
                d.solver.name(),
                d.tol,
                err(d),
                scd(err(d)),
                fmt_ns(d.time)
            ),
        }
    }
}

/// Where the time goes: a fixed step split into its calls (counts × the
/// micro-benchmark medians), and the adaptive launch split the same way
/// with the call counts of a counting wrapper and the integrator's stats;
/// the remainder is the integrator's own vector work, error norm and
/// control. Then the physical floor of the linear algebra.
fn breakdown(fx: &Fixture, since: SystemTime) {
    let m = |id: &str| median_ns("micro", id, since);
    const STAGES: f64 = 6.0; // Rodas4: 6 stages = 6 solves, 5 rhs per attempt
    let (Some(rhs), Some(jac), Some(dfdt), Some(_), Some(lu), Some(sol)) = (
        m("rhs"),
        // The integrator's Jacobian: the values at the plan's pattern.
        m("jacobian_values").or(m("jacobian")),
        m("dfdt"),
        m("iteration_matrix"),
        m("lu_dense"),
        m("lu_solve"),
    ) else {
        return;
    };
    let (lu_sp, sol_sp) = (m("lu_sparse_tape"), m("lu_solve_sparse_tape"));
    // What the integrator runs now: the generated plan's factorization and
    // substitutions, and the backward-error check of the first solve.
    let (Some(lu_gen), Some(sol_gen), Some(check)) = (
        m("lu_sparse"),
        m("lu_solve_sparse"),
        m("backward_error_check"),
    ) else {
        return;
    };
    println!(
        "\nThe generated sparse LU: factorization {} (dense {}: {:.1}× faster), one substitution \
         pair {} (dense {}: {:.1}×), the backward-error check of the first solve {}.",
        fmt_ns(Some(lu_gen)),
        fmt_ns(Some(lu)),
        lu / lu_gen,
        fmt_ns(Some(sol_gen)),
        fmt_ns(Some(sol)),
        sol / sol_gen,
        fmt_ns(Some(check)),
    );
    // One "factorization" call of the integrator: the sparse LU (which
    // gathers J and adds the shift itself) plus the check.
    let (lu_step, sol_step) = (lu_gen + check, sol_gen);
    let table = |title: &str, total: f64, c: [f64; 6]| {
        println!("\n{title}\n");
        println!("| part | calls | per call | total | share |");
        println!("|---|---|---|---|---|");
        let parts = [
            ("rhs", c[0], rhs),
            ("jacobian", c[1], jac),
            ("dfdt", c[2], dfdt),
            ("form 1/(hγ)·I − J (inside the sparse LU)", c[3], 0.0),
            ("sparse LU + backward-error check", c[4], lu_step),
            ("sparse substitutions", c[5], sol_step),
        ];
        let mut sum = 0.0;
        for (name, calls, per) in parts {
            let tot = calls * per;
            sum += tot;
            println!(
                "| {name} | {calls:.0} | {} | {} | {:.0} % |",
                fmt_ns(Some(per)),
                fmt_ns(Some(tot)),
                100.0 * tot / total
            );
        }
        let rest = total - sum;
        println!(
            "| rest: stage vectors, error norm, control, driver | | | {} | {:.0} % |",
            fmt_ns(Some(rest)),
            100.0 * rest / total
        );
        println!(
            "| **total (measured)** | | | **{}** | 100 % |",
            fmt_ns(Some(total))
        );
    };
    println!("\n### Where the time goes\n");
    if let Some(step) = m("step_rodas4") {
        table(
            "One Rodas4 step (`step_fixed`, h = 1e-4 at the mid-launch state):",
            step,
            [STAGES, 1.0, 1.0, 1.0, 1.0, STAGES],
        );
    }
    let solver = Solver::Orrery(Method::Rodas4);
    if let (Some(total), Ok(a)) = (launch_time(solver, RTOL, since), accuracy(fx, solver, RTOL)) {
        let c = a.counts;
        table(
            &format!(
                "The adaptive Rodas4 launch at rtol {RTOL:e} ({} steps, {} rejected; a rejected \
                 step reuses the Jacobian):",
                c.steps, c.rejected
            ),
            total,
            [
                c.rhs as f64,
                c.jacobian as f64,
                c.dfdt as f64,
                c.lu as f64,
                c.lu as f64,
                c.lu as f64 * STAGES,
            ],
        );
        println!(
            "\nPer accepted step: {:.2} µs.",
            total / 1e3 / (c.steps - c.rejected) as f64
        );
    }

    // The physical floor.
    let natural = SparseLu::new(&nine_speed::JACOBIAN_PATTERN, false);
    let md = SparseLu::new(&nine_speed::JACOBIAN_PATTERN, true);
    let with_diag = {
        let mut s = [[false; N]; N];
        for &(i, j) in &nine_speed::JACOBIAN_PATTERN {
            s[i][j] = true;
        }
        (0..N).filter(|&i| !s[i][i]).count() + nine_speed::JACOBIAN_PATTERN.len()
    };
    println!(
        "\n### The floor\n\nN = {N}; the Jacobian has {} structural non-zeros ({:.1} % of N²), \
         the iteration matrix {with_diag} with the diagonal. A dense LU costs up to {} \
         multiply-adds (the runtime's skips a zero multiplier, but updates the whole rest of a \
         row for every non-zero one), a dense substitution {} (N²). Without pivoting, in the \
         state order the sparse LU needs {} multiply-adds (nnz(L+U) = {}); in a minimum-degree \
         order {} multiply-adds with nnz(L+U) = {} (a fill-in of {}), so a substitution costs {} \
         multiply-adds. Measured, interpreting that tape: LU {} vs dense {}, substitution {} vs \
         dense {}. The generated plan (Markowitz order, `LU_PLAN`): {} slots, {} updates; its \
         LU {} and substitution pair {}.",
        nine_speed::JACOBIAN_PATTERN.len(),
        100.0 * nine_speed::JACOBIAN_PATTERN.len() as f64 / (N * N) as f64,
        support::dense_lu_multiply_adds(),
        N * N,
        natural.multiply_adds(),
        natural.nnz_lu,
        md.multiply_adds(),
        md.nnz_lu,
        md.nnz_lu - with_diag,
        md.nnz_lu - N,
        fmt_ns(lu_sp),
        fmt_ns(Some(lu)),
        fmt_ns(sol_sp),
        fmt_ns(Some(sol)),
        nine_speed::LU_PLAN.slots,
        nine_speed::LU_PLAN.updates.len(),
        fmt_ns(Some(lu_gen)),
        fmt_ns(Some(sol_gen)),
    );
}

fn main() {
    let since = SystemTime::now();
    let args: Vec<String> = std::env::args().collect();
    let benchmarking = args.iter().any(|a| a == "--bench") && !args.iter().any(|a| a == "--test");
    let fx = Fixture::new();
    // No plots: they cost time, and criterion's plotters backend needs system fonts.
    let mut c = Criterion::default()
        .without_plots()
        .configure_from_args()
        .output_directory(&criterion_home());
    micro(&mut c, &fx);
    primitives(&mut c, &fx);
    launches(&mut c);
    simulators(&mut c);
    // Issue 11's scale table (rhs, Jacobian, LU, step and code generation
    // against N over every generated model), the same as `cargo bench-scale`.
    let scale_rows = scale::rows(&mut c);
    c.final_summary();
    if benchmarking {
        report(&fx, since);
        report_simulators(since);
        scale::report(&scale_rows, since);
    }
}
