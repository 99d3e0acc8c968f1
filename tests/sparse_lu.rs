//! The generated sparse factorization (`orrery_runtime::sparse`, the plan
//! each generated model carries as `LU_PLAN`) against a dense LU with
//! partial pivoting written here, independently of the runtime: on random
//! states of every shipped model (and the Lepelletier fixture), over the
//! range of step sizes the integrator uses, the solutions agree to 1e-12
//! relative. A static pivot that would give an inaccurate solve is caught
//! by the backward-error check, and the integrator then falls back to the
//! dense LU.

mod common;

use common::{Rng, random_point};
use orrery::compiler::compile_str;
use orrery::models::{nine_speed, nine_speed_audit, simpson, simpson_audit};
use orrery::runtime::sparse::{self, MAX_BACKWARD_ERROR, OwnedLuPlan, PivotRejected};
use orrery::runtime::{InputSignals, Integrator, LuPlan, Method, Model, Options, System};

/// Gaussian elimination with partial pivoting on a copy of the dense
/// row-major `a`; solves a·x = b (deliberately not the runtime's own dense
/// LU).
fn dense_solve(n: usize, a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut a = a.to_vec();
    let mut x = b.to_vec();
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| a[i * n + k].abs().total_cmp(&a[j * n + k].abs()))
            .unwrap();
        if p != k {
            for j in 0..n {
                a.swap(k * n + j, p * n + j);
            }
            x.swap(k, p);
        }
        let d = a[k * n + k];
        assert!(d != 0.0, "reference: singular matrix");
        for i in k + 1..n {
            let l = a[i * n + k] / d;
            if l != 0.0 {
                for j in k..n {
                    a[i * n + j] -= l * a[k * n + j];
                }
                x[i] -= l * x[k];
            }
        }
    }
    for k in (0..n).rev() {
        let mut s = x[k];
        for j in k + 1..n {
            s -= a[k * n + j] * x[j];
        }
        x[k] = s / a[k * n + k];
    }
    x
}

/// The dense reference: [`dense_solve`] and two steps of iterative
/// refinement. Refinement matters here: on these matrices (rows in units
/// ten orders of magnitude apart) partial pivoting's row swaps leave
/// componentwise backward errors up to 1e-4…1 (measured along the
/// full-throttle run), which refinement removes; the static pivots stay
/// below 2e-13 without it.
fn reference_solve(n: usize, a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut x = dense_solve(n, a, b);
    for _ in 0..2 {
        let r: Vec<f64> = (0..n)
            .map(|i| b[i] - (0..n).map(|j| a[i * n + j] * x[j]).sum::<f64>())
            .collect();
        let dx = dense_solve(n, a, &r);
        for i in 0..n {
            x[i] += dx[i];
        }
    }
    x
}

/// The componentwise forward-error scales (|A⁻¹|·(|A|·|x| + |b|))_i: a
/// solution with componentwise backward error ω is within ω times this of
/// the exact one. Where a component is ill-conditioned (an audit
/// quadrature summing powers that cancel, at h = 0.1 s from a random
/// state) "agree to 1e-12" is measured against it rather than against
/// max |x|.
fn condition_scales(n: usize, a: &[f64], b: &[f64], x: &[f64]) -> Vec<f64> {
    let g: Vec<f64> = (0..n)
        .map(|i| b[i].abs() + (0..n).map(|j| (a[i * n + j] * x[j]).abs()).sum::<f64>())
        .collect();
    let mut out = vec![0.0; n];
    for j in 0..n {
        let mut e = vec![0.0; n];
        e[j] = 1.0;
        let col = dense_solve(n, a, &e);
        for i in 0..n {
            out[i] += col[i].abs() * g[j];
        }
    }
    out
}

/// The iteration matrix shift·I − J, dense.
fn iteration_matrix(n: usize, jac: &[f64], shift: f64) -> Vec<f64> {
    let mut m: Vec<f64> = jac.iter().map(|&j| -j).collect();
    for i in 0..n {
        m[i * n + i] += shift;
    }
    m
}

/// Checks the plan of `model` against the dense reference at 60 random
/// points × 5 step sizes; returns how many factorizations the threshold
/// check rejected (and checks that those were few).
fn check_model(name: &str, model: &impl Model, plan: LuPlan<'_>) -> usize {
    let d = model.description();
    let n = d.n();
    assert!(plan.is_consistent(n), "{name}: inconsistent plan");
    let mut rng = Rng::new(0x5EA7_5EED_u64.wrapping_add(n as u64));
    let (mut tried, mut rejected) = (0, 0);
    let mut worst = 0.0f64;
    for _ in 0..60 {
        let (x, u, du) = random_point(&mut rng, &d);
        let mut jac = vec![0.0; n * n];
        model.jacobian(0.3, &x, &u, &du, &mut jac);
        // J's values in the plan's entry order, which the factorization reads.
        let mut values = vec![0.0; plan.entries.len()];
        sparse::gather(&plan, &jac, &mut values);
        // Rodas4's γ = 0.25 and steps from 1 µs to 0.1 s.
        for h in [1e-6, 1e-5, 1e-4, 1e-3, 1e-1] {
            let shift = 1.0 / (0.25 * h);
            let m = iteration_matrix(n, &jac, shift);
            let b: Vec<f64> = (0..n).map(|_| rng.uniform(-1.0, 1.0)).collect();
            let reference = reference_solve(n, &m, &b);
            let mut vals = vec![f64::NAN; plan.slots];
            tried += 1;
            match sparse::factor(&plan, &values, shift, &mut vals) {
                Ok(()) => {
                    let mut xs = b.clone();
                    sparse::solve(&plan, &vals, &mut xs);
                    let omega = sparse::backward_error(&plan, &values, shift, &b, &xs);
                    worst = worst.max(omega);
                    if omega.is_nan() || omega > MAX_BACKWARD_ERROR {
                        // The integrator would fall back here.
                        rejected += 1;
                        continue;
                    }
                    let scale = reference.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                    let cond = condition_scales(n, &m, &b, &reference);
                    for i in 0..n {
                        let err = (xs[i] - reference[i]).abs();
                        assert!(
                            err <= 1e-12 * scale || err <= 1e-12 * cond[i],
                            "{name}, h = {h:e}: x[{i}] = {:e} sparse, {:e} dense (scale {scale:e})",
                            xs[i],
                            reference[i]
                        );
                    }
                }
                Err(PivotRejected(k)) => {
                    assert!(k < n);
                    rejected += 1;
                }
            }
        }
    }
    // The static pivots must carry the factorizations (else the plan is
    // worth nothing); those they carry are accurate (asserted above).
    eprintln!("{name}: {rejected} of {tried} rejected, worst backward error {worst:.1e}");
    assert!(
        rejected * 20 <= tried,
        "{name}: {rejected} of {tried} rejected"
    );
    rejected
}

#[test]
fn generated_plans_agree_with_dense_lu_on_every_shipped_model() {
    let plan = |n: usize, p: &LuPlan<'static>| {
        assert_eq!(p.n, n);
        *p
    };
    let r = [
        check_model(
            "nine_speed",
            &nine_speed::NineSpeed::new(()),
            plan(nine_speed::N, &nine_speed::LU_PLAN),
        ),
        check_model(
            "nine_speed_audit",
            &nine_speed_audit::NineSpeedAudit::new(()),
            plan(nine_speed_audit::N, &nine_speed_audit::LU_PLAN),
        ),
        check_model(
            "simpson",
            &simpson::Simpson::new(()),
            plan(simpson::N, &simpson::LU_PLAN),
        ),
        check_model(
            "simpson_audit",
            &simpson_audit::SimpsonAudit::new(()),
            plan(simpson_audit::N, &simpson_audit::LU_PLAN),
        ),
    ];
    eprintln!("rejected factorizations (of 300 each): {r:?}");
}

/// The compiled form of `plan` (straight-line code) against its tape,
/// bit for bit, at 40 random points × 3 step sizes of `model`.
fn check_compiled(name: &str, model: &impl Model, plan: LuPlan<'static>) {
    assert!(plan.compiled.is_some(), "{name}: a generated plan has code");
    let d = model.description();
    let n = d.n();
    let mut rng = Rng::new(0xC0DE_u64.wrapping_add(n as u64));
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for _ in 0..40 {
        let (x, u, du) = random_point(&mut rng, &d);
        let mut dense = vec![0.0; n * n];
        model.jacobian(0.3, &x, &u, &du, &mut dense);
        // The generated values function writes exactly the dense Jacobian's
        // entries at the plan's pattern, and zeros are all the dense form
        // holds elsewhere.
        let mut jac = vec![f64::NAN; plan.entries.len()];
        assert!(model.jacobian_values(0.3, &x, &u, &du, &mut jac));
        let mut gathered = vec![f64::NAN; plan.entries.len()];
        sparse::gather(&plan, &dense, &mut gathered);
        assert_eq!(bits(&jac), bits(&gathered), "{name}: Jacobian values");
        let off_pattern = (0..n * n)
            .filter(|d| {
                plan.entries
                    .binary_search_by_key(&(*d as u32), |e| e.0)
                    .is_err()
            })
            .all(|d| dense[d].to_bits() == 0);
        assert!(off_pattern, "{name}: a non-zero outside the pattern");
        for h in [1e-6, 1e-3, 1e-1] {
            let shift = 1.0 / (0.25 * h);
            let (mut code, mut tape) = (vec![f64::NAN; plan.slots], vec![f64::NAN; plan.slots]);
            let a = sparse::factor(&plan, &jac, shift, &mut code);
            let b = sparse::factor_tape(&plan, &jac, shift, &mut tape);
            assert_eq!(a, b, "{name}: factor outcome");
            if a.is_err() {
                continue;
            }
            assert_eq!(bits(&code), bits(&tape), "{name}, h = {h:e}: factors");
            let rhs: Vec<f64> = (0..n).map(|_| rng.uniform(-1.0, 1.0)).collect();
            let (mut xc, mut xt) = (rhs.clone(), rhs.clone());
            sparse::solve(&plan, &code, &mut xc);
            sparse::solve_tape(&plan, &tape, &mut xt);
            assert_eq!(bits(&xc), bits(&xt), "{name}, h = {h:e}: solve");
            let wc = sparse::backward_error(&plan, &jac, shift, &rhs, &xc);
            let wt = sparse::backward_error_tape(&plan, &jac, shift, &rhs, &xt);
            assert_eq!(
                wc.to_bits(),
                wt.to_bits(),
                "{name}, h = {h:e}: backward error"
            );
        }
    }
    // Short buffers are refused, not indexed: a rejected pivot, the tape's
    // solve.
    let mut short = vec![0.0; plan.slots - 1];
    assert!(sparse::factor(&plan, &vec![0.0; plan.entries.len()], 1.0, &mut short).is_err());
    let mut full = vec![0.0; plan.slots];
    let few = vec![1.0; plan.entries.len() - 1];
    assert!(sparse::factor(&plan, &few, 1.0, &mut full).is_err());
}

#[test]
fn compiled_plans_are_their_tapes_bit_for_bit() {
    check_compiled(
        "nine_speed",
        &nine_speed::NineSpeed::new(()),
        nine_speed::LU_PLAN,
    );
    check_compiled(
        "nine_speed_audit",
        &nine_speed_audit::NineSpeedAudit::new(()),
        nine_speed_audit::LU_PLAN,
    );
    check_compiled("simpson", &simpson::Simpson::new(()), simpson::LU_PLAN);
    check_compiled(
        "simpson_audit",
        &simpson_audit::SimpsonAudit::new(()),
        simpson_audit::LU_PLAN,
    );
}

#[test]
fn the_run_time_planner_gives_the_generated_plan() {
    // The simulator and the FMU plan interpreted models at run time; the
    // generated static must be the same plan, or compiled and interpreted
    // runs would round differently.
    let d = nine_speed::DESCRIPTION;
    let owned = OwnedLuPlan::build(d.n(), d.jacobian_pattern);
    assert_eq!(owned.as_plan(), nine_speed::LU_PLAN);
    let d = simpson_audit::DESCRIPTION;
    let owned = OwnedLuPlan::build(d.n(), d.jacobian_pattern);
    assert_eq!(owned.as_plan(), simpson_audit::LU_PLAN);
}

#[test]
fn an_interpreted_model_factors_like_the_dense_lu() {
    let source = include_str!("fixtures/lepelletier.gear");
    let model = compile_str(source).expect("the fixture compiles").model();
    let d = model.description();
    let plan = OwnedLuPlan::build(d.n(), d.jacobian_pattern);
    check_model("lepelletier (interpreted)", &model, plan.as_plan());
}

#[test]
fn quadratures_are_eliminated_first_and_touch_nothing() {
    // The audit states' columns are empty: they are pivoted first, and no
    // update of the elimination writes into the dynamic block from them.
    let d = nine_speed_audit::DESCRIPTION;
    let plan = nine_speed_audit::LU_PLAN;
    let audits: Vec<u32> = d.audit.iter().map(|a| a.state.index() as u32).collect();
    assert!(!audits.is_empty());
    // Wherever the planner puts them, their columns below the pivot are
    // empty: no multiplier, no update of any other row.
    for &q in &audits {
        let s = plan.order.iter().position(|&k| k == q).unwrap();
        assert_eq!(
            plan.lower_start[s],
            plan.lower_start[s + 1],
            "audit state {q} (step {s}) has a column below its pivot"
        );
    }
}

/// A 2-state system whose iteration matrix has a vanishing static pivot
/// for large steps: x0' = x1, x1' = −x0 − 1e-9·x1 (J = [[0, 1], [−1, −1e-9]],
/// M = [[s, −1], [1, s + 1e-9]]): for s = 1/(hγ) ≪ 1 the first diagonal
/// pivot is tiny against the entry below it (M itself is well conditioned:
/// the dense LU swaps the rows).
struct Oscillator {
    plan: OwnedLuPlan,
}

impl Oscillator {
    fn new() -> Self {
        Oscillator {
            plan: OwnedLuPlan::build(2, &[(0, 1), (1, 0), (1, 1)]),
        }
    }
}

impl System<2> for Oscillator {
    fn rhs(&self, _t: f64, x: &[f64; 2], dx: &mut [f64; 2]) {
        *dx = [x[1], -x[0] - 1e-9 * x[1]];
    }
    fn jacobian(&self, _t: f64, _x: &[f64; 2], jac: &mut [[f64; 2]; 2]) {
        *jac = [[0.0, 1.0], [-1.0, -1e-9]];
    }
    fn lu_plan(&self) -> Option<LuPlan<'_>> {
        Some(self.plan.as_plan())
    }
}

/// The same system without a plan (dense LU only).
struct DenseOscillator;

impl System<2> for DenseOscillator {
    fn rhs(&self, _t: f64, x: &[f64; 2], dx: &mut [f64; 2]) {
        *dx = [x[1], -x[0] - 1e-9 * x[1]];
    }
    fn jacobian(&self, _t: f64, _x: &[f64; 2], jac: &mut [[f64; 2]; 2]) {
        *jac = [[0.0, 1.0], [-1.0, -1e-9]];
    }
}

#[test]
fn a_near_singular_static_pivot_is_caught_and_the_dense_lu_takes_over() {
    let sys = Oscillator::new();
    let plan = sys.plan.as_plan();
    // J's values at the pattern (0, 1), (1, 0), (1, 1).
    let jac = [1.0, -1.0, -1e-9];
    let solve = |shift: f64| {
        let mut vals = [0.0; 4];
        sparse::factor(&plan, &jac, shift, &mut vals).expect("non-zero pivots");
        let b = [1.0, 1.0];
        let mut x = b;
        sparse::solve(&plan, &vals, &mut x);
        sparse::backward_error(&plan, &jac, shift, &b, &x)
    };
    // Small steps: the shift dominates, the solve is backward stable.
    assert!(solve(1e4) < 1e-15);
    // Huge steps: the first static pivot s = 1/(hγ) is tiny against the 1
    // below it, the multiplier 1/s swamps the second row, and the solution
    // is far from exact; the check sees it.
    assert!(solve(1e-12) > MAX_BACKWARD_ERROR, "{:e}", solve(1e-12));

    // Through the integrator: fixed steps of 1e12 s are counted as
    // fallbacks and give the dense LU's result bit for bit.
    let opts = Options::default();
    let mut with_plan = Integrator::<2>::new(opts).unwrap();
    let mut dense = Integrator::<2>::new(opts).unwrap();
    let (mut xa, mut xb) = ([1.0, 1.0], [1.0, 1.0]);
    for k in 0..3 {
        let t = k as f64 * 1e12;
        with_plan.step_fixed(&sys, t, &mut xa, 1e12).unwrap();
        dense
            .step_fixed(&DenseOscillator, t, &mut xb, 1e12)
            .unwrap();
    }
    assert_eq!(with_plan.stats().sparse_fallbacks, 3);
    assert_eq!(dense.stats().sparse_fallbacks, 0);
    assert_eq!(xa.map(f64::to_bits), xb.map(f64::to_bits));
    // At a small step the plan is used (no fallback) and agrees with the
    // dense LU to rounding.
    let (mut xa, mut xb) = ([1.0, 0.0], [1.0, 0.0]);
    with_plan.step_fixed(&sys, 0.0, &mut xa, 1e-3).unwrap();
    dense
        .step_fixed(&DenseOscillator, 0.0, &mut xb, 1e-3)
        .unwrap();
    assert_eq!(with_plan.stats().sparse_fallbacks, 3);
    for i in 0..2 {
        assert!((xa[i] - xb[i]).abs() <= 1e-14, "{xa:?} vs {xb:?}");
    }
}

#[test]
fn fallbacks_are_rare_on_a_real_run() {
    // The full-throttle run (100 s, nine gears, the audit model): the
    // static pivots carry all but a few factorizations.
    use orrery::sim::{Scenario, simulate};
    let scenario = Scenario::built_in("full-throttle").expect("built-in scenario");
    let model = nine_speed_audit::NineSpeedAudit::new(());
    let results = simulate(&model, &scenario, &mut |_| {}).expect("the run succeeds");
    let s = results.stats;
    eprintln!(
        "full throttle: {} of {} LU decompositions fell back",
        s.sparse_fallbacks, s.lu_decomps
    );
    assert!(s.lu_decomps > 1000);
    assert!(s.sparse_fallbacks * 50 <= s.lu_decomps, "{s:?}");
}

#[test]
fn the_audit_model_needs_no_more_steps_than_the_base_model_at_tight_tolerance() {
    // Issue 11: with the dense pivoted LU the eight work quadratures took
    // early pivots and the audit model needed 80–90× the base model's steps
    // at rtol 1e-12 (1 s in 4th gear: 73 736 against 900). With the plan
    // the quadratures are eliminated without touching the dynamic block.
    use orrery::sim::{Scenario, simulate};
    let text = r#"
name = "fourth-gear-tight"
description = "1 s at full throttle in 4th, rtol = atol = 1e-12"
duration = 1.0
sample_interval = 0.01
throttle = [[0.0, 1.0]]

[solver]
method = "rodas4"
rtol = 1e-12
atol = 1e-12

[initial]
engaged = ["FC1", "FC3", "FC6"]
engaged_pressure_bar = 20.0
vehicle_kmh = 50.0

[pressure]
FC1 = [[0.0, 20.0]]
FC3 = [[0.0, 20.0]]
FC6 = [[0.0, 20.0]]
"#;
    let scenario = Scenario::from_toml("fourth-gear-tight.toml", text).expect("valid scenario");
    let base = simulate(&nine_speed::NineSpeed::new(()), &scenario, &mut |_| {}).expect("base run");
    let audit = simulate(
        &nine_speed_audit::NineSpeedAudit::new(()),
        &scenario,
        &mut |_| {},
    )
    .expect("audit run");
    let (b, a) = (base.stats, audit.stats);
    eprintln!(
        "rtol 1e-12, 1 s in 4th: base {} steps ({} rejected), audit {} ({} rejected)",
        b.steps, b.rejected, a.steps, a.rejected
    );
    assert!(b.steps > 100, "{b:?}");
    assert!(a.steps * 2 <= b.steps * 3, "audit {a:?} against base {b:?}");
}

/// Inputs u(t) = u0 + du·t: constant rates, so that ∂f/∂t is not zero.
#[derive(Clone, Copy)]
struct Ramp<const M: usize> {
    u0: [f64; M],
    du: [f64; M],
}

impl<const M: usize> Ramp<M> {
    fn new(u: &[f64], du: &[f64]) -> Self {
        Ramp {
            u0: u.try_into().expect("M inputs"),
            du: du.try_into().expect("M rates"),
        }
    }
}

impl<const M: usize> InputSignals<M> for Ramp<M> {
    fn eval(&self, t: f64, u: &mut [f64; M], du: &mut [f64; M]) {
        for k in 0..M {
            u[k] = self.u0[k] + self.du[k] * t;
            du[k] = self.du[k];
        }
    }
}

/// A system seen through its separate functions only (rhs, the Jacobian's
/// values, ∂f/∂t): the fused evaluation hidden.
struct Separate<'a, S>(&'a S);

impl<S: System<N>, const N: usize> System<N> for Separate<'_, S> {
    fn rhs(&self, t: f64, x: &[f64; N], dx: &mut [f64; N]) {
        self.0.rhs(t, x, dx)
    }
    fn jacobian(&self, t: f64, x: &[f64; N], jac: &mut [[f64; N]; N]) {
        self.0.jacobian(t, x, jac)
    }
    fn jacobian_values(&self, t: f64, x: &[f64; N], values: &mut [f64]) -> bool {
        self.0.jacobian_values(t, x, values)
    }
    fn dfdt(&self, t: f64, x: &[f64; N], ft: &mut [f64; N]) {
        self.0.dfdt(t, x, ft)
    }
    fn lu_plan(&self) -> Option<LuPlan<'_>> {
        self.0.lu_plan()
    }
}

/// The same with the dense Jacobian only (the integrator gathers the
/// values from it), as a hand-written system with a plan has it.
struct DenseOnly<'a, S>(&'a S);

impl<S: System<N>, const N: usize> System<N> for DenseOnly<'_, S> {
    fn rhs(&self, t: f64, x: &[f64; N], dx: &mut [f64; N]) {
        self.0.rhs(t, x, dx)
    }
    fn jacobian(&self, t: f64, x: &[f64; N], jac: &mut [[f64; N]; N]) {
        self.0.jacobian(t, x, jac)
    }
    fn dfdt(&self, t: f64, x: &[f64; N], ft: &mut [f64; N]) {
        self.0.dfdt(t, x, ft)
    }
    fn lu_plan(&self) -> Option<LuPlan<'_>> {
        self.0.lu_plan()
    }
}

/// The fused rhs + Jacobian + ∂f/∂t of `make`'s model against its three
/// separate functions, bit for bit, at random points; and one Rodas4 step
/// from each point with the fused evaluation, with the separate functions
/// and with the dense Jacobian alone: the same step, bit for bit, and the
/// same counts.
fn check_fused<S: System<N> + Model, const N: usize>(
    name: &str,
    make: impl Fn(&[f64], &[f64]) -> S,
) {
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let mut rng = Rng::new(0xF05E_u64.wrapping_add(N as u64));
    let probe = make(&[], &[]);
    let d = probe.description();
    let nnz = System::lu_plan(&probe)
        .expect("a generated plan")
        .entries
        .len();
    let mut steps_ok = 0;
    for _ in 0..30 {
        let (x, u, du) = random_point(&mut rng, &d);
        let t = 0.3;
        let model = make(&u, &du);
        let (mut dx, mut values, mut ft) =
            (vec![f64::NAN; N], vec![f64::NAN; nnz], vec![f64::NAN; N]);
        assert!(Model::rhs_jacobian_dfdt(
            &model,
            t,
            &x,
            &u,
            &du,
            &mut dx,
            &mut values,
            &mut ft
        ));
        let (mut dx1, mut values1, mut ft1) =
            (vec![f64::NAN; N], vec![f64::NAN; nnz], vec![f64::NAN; N]);
        Model::rhs(&model, t, &x, &u, &du, &mut dx1);
        assert!(Model::jacobian_values(&model, t, &x, &u, &du, &mut values1));
        Model::dfdt(&model, t, &x, &u, &du, &mut ft1);
        assert_eq!(bits(&dx), bits(&dx1), "{name}: f");
        assert_eq!(bits(&values), bits(&values1), "{name}: J");
        assert_eq!(bits(&ft), bits(&ft1), "{name}: ∂f/∂t");

        // Through the integrator (the System side, inputs from the ramp).
        let x: [f64; N] = x.try_into().expect("N states");
        let opts = Options::new(Method::Rodas4).with_tol(1e-6, 1e-6);
        // One closure type for the three step variants; a type alias cannot
        // name the function's const generic N.
        #[allow(clippy::type_complexity)]
        let run = |sys: &dyn Fn(
            &mut Integrator<N>,
            &mut [f64; N],
        ) -> Result<f64, orrery::runtime::Error>| {
            let mut integ = Integrator::<N>::new(opts).expect("valid options");
            let mut xs = x;
            let r = sys(&mut integ, &mut xs)
                .map(f64::to_bits)
                .map_err(|e| format!("{e:?}"));
            (r, xs.map(f64::to_bits), integ.stats())
        };
        let fused = run(&|i, xs| i.step_fixed(&model, t, xs, 1e-4));
        let separate = run(&|i, xs| i.step_fixed(&Separate(&model), t, xs, 1e-4));
        let dense = run(&|i, xs| i.step_fixed(&DenseOnly(&model), t, xs, 1e-4));
        assert_eq!(fused, separate, "{name}: fused against separate");
        assert_eq!(fused, dense, "{name}: fused against dense");
        steps_ok += fused.0.is_ok() as usize;
    }
    // The steps are real ones (not all the same early error).
    assert!(
        steps_ok >= 10,
        "{name}: only {steps_ok} of 30 steps succeeded"
    );
}

#[test]
fn the_fused_evaluation_is_the_separate_functions_bit_for_bit() {
    check_fused("nine_speed", |u, du| {
        nine_speed::NineSpeed::new(if u.is_empty() {
            Ramp::new(&[0.0; nine_speed::M], &[0.0; nine_speed::M])
        } else {
            Ramp::new(u, du)
        })
    });
    check_fused("nine_speed_audit", |u, du| {
        nine_speed_audit::NineSpeedAudit::new(if u.is_empty() {
            Ramp::new(&[0.0; nine_speed_audit::M], &[0.0; nine_speed_audit::M])
        } else {
            Ramp::new(u, du)
        })
    });
    check_fused("simpson", |u, du| {
        simpson::Simpson::new(if u.is_empty() {
            Ramp::new(&[0.0; simpson::M], &[0.0; simpson::M])
        } else {
            Ramp::new(u, du)
        })
    });
}
