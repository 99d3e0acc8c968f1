//! The generated analytic Jacobian of the paper's model equals finite
//! differences of the generated right-hand side, and the generated code
//! equals the interpreter evaluating the same DAG.
// Matrix tests read best with explicit indices.
#![allow(clippy::needless_range_loop)]

mod common;

use common::Rng;
use orrery::compiler::equations::StateKind;
use orrery::models::nine_speed::{self, M, N, NineSpeed};
use orrery::runtime::System;

/// A random but physically plausible state of the nine-speed model and random
/// inputs (throttle, commanded pressures).
fn random_point(rng: &mut Rng, kinds: &[StateKind]) -> ([f64; N], [f64; M]) {
    let mut x = [0.0; N];
    for (xi, kind) in x.iter_mut().zip(kinds) {
        *xi = match kind {
            StateKind::MemberSpeed => rng.uniform(-200.0, 700.0),
            StateKind::GearSetTwist => rng.uniform(-5e-3, 5e-3),
            StateKind::FrictionState => rng.uniform(-4e-5, 4e-5),
            StateKind::Pressure => rng.uniform(0.0, 22e5),
            StateKind::ShaftTwist => rng.uniform(-0.2, 0.2),
            StateKind::WheelSpeed => rng.uniform(0.0, 120.0),
            StateKind::VehicleSpeed => rng.uniform(0.0, 45.0),
            StateKind::Energy => rng.uniform(0.0, 1e5),
            StateKind::Temperature => rng.uniform(0.0, 150.0),
        };
    }
    let mut u = [0.0; M];
    for (k, uk) in u.iter_mut().enumerate() {
        *uk = if k == nine_speed::input::throttle {
            rng.uniform(0.0, 1.0)
        } else {
            rng.uniform(0.0, 20e5)
        };
    }
    (x, u)
}

fn state_kinds() -> Vec<StateKind> {
    let compiled = orrery::compiler::compile_str(orrery::models::NINE_SPEED_SOURCE)
        .expect("the shipped model compiles");
    compiled.equations.states.iter().map(|s| s.kind).collect()
}

/// A typical magnitude of each kind of state: finite-difference steps are
/// taken relative to it, not to the current value (which may be near zero).
fn typical_scale(kind: StateKind) -> f64 {
    match kind {
        StateKind::MemberSpeed => 100.0,
        StateKind::GearSetTwist => 1e-3,
        StateKind::FrictionState => 1e-5,
        StateKind::Pressure => 1e6,
        StateKind::ShaftTwist => 0.1,
        StateKind::WheelSpeed => 50.0,
        StateKind::VehicleSpeed => 20.0,
        StateKind::Energy => 1e4,
        StateKind::Temperature => 10.0,
    }
}

/// Central differences with one Richardson extrapolation step (error O(h⁴)),
/// step 1e-4 of the state's typical scale.
fn fd_jacobian(model: &NineSpeed<[f64; M]>, x: &[f64; N], kinds: &[StateKind]) -> [[f64; N]; N] {
    let mut jac = [[0.0; N]; N];
    let f = |x: &[f64; N]| {
        let mut dx = [0.0; N];
        model.rhs(0.0, x, &mut dx);
        dx
    };
    for j in 0..N {
        let h = 1e-4 * typical_scale(kinds[j]);
        let central = |h: f64| {
            let (mut xp, mut xm) = (*x, *x);
            xp[j] += h;
            xm[j] -= h;
            let (fp, fm) = (f(&xp), f(&xm));
            let mut d = [0.0; N];
            for i in 0..N {
                d[i] = (fp[i] - fm[i]) / (2.0 * h);
            }
            d
        };
        let (d1, d2) = (central(h), central(h / 2.0));
        for i in 0..N {
            jac[i][j] = (4.0 * d2[i] - d1[i]) / 3.0;
        }
    }
    jac
}

/// Entries are compared relative to the largest entry of their row: an entry
/// counts when |J_ij| ≥ 1e-6·‖J_i‖∞ (the floor) and must then agree to a
/// relative 1e-6; smaller entries must agree to 1e-6·‖J_i‖∞ absolutely.
#[test]
fn analytic_jacobian_matches_finite_differences_at_random_states() {
    let kinds = state_kinds();
    let mut rng = Rng::new(0x0BB1_E5EE_D5EE_D001);
    let mut worst = 0.0f64;
    let mut compared = 0usize;
    for sample in 0..120 {
        let (x, u) = random_point(&mut rng, &kinds);
        let model = NineSpeed::new(u);
        let mut jac = [[0.0; N]; N];
        model.jacobian(0.0, &x, &mut jac);
        let fd = fd_jacobian(&model, &x, &kinds);
        for i in 0..N {
            let row_max = (0..N).map(|j| jac[i][j].abs()).fold(0.0, f64::max);
            let floor = 1e-6 * row_max;
            for j in 0..N {
                let (a, d) = (jac[i][j], fd[i][j]);
                if a.abs() >= floor && floor > 0.0 {
                    let rel = (a - d).abs() / a.abs();
                    // A sample straddling a kink (|slip| at 0, clamp force at 0)
                    // is not a smooth point; none are expected at random states.
                    assert!(
                        rel <= 1e-6,
                        "sample {sample}: J[{i}][{j}] ({} / {}) analytic {a:e}, finite differences {d:e}, relative error {rel:e}",
                        nine_speed::STATE_NAMES[i],
                        nine_speed::STATE_NAMES[j]
                    );
                    worst = worst.max(rel);
                    compared += 1;
                } else {
                    assert!(
                        (a - d).abs() <= floor.max(1e-12),
                        "sample {sample}: small entry J[{i}][{j}] analytic {a:e}, finite differences {d:e}"
                    );
                }
            }
        }
    }
    assert!(compared > 120 * N, "only {compared} entries compared");
    eprintln!("worst relative error over {compared} entries: {worst:e}");
}

#[test]
fn jacobian_writes_only_its_sparsity_pattern() {
    let kinds = state_kinds();
    let mut rng = Rng::new(7);
    let (x, u) = random_point(&mut rng, &kinds);
    let model = NineSpeed::new(u);
    let mut jac = [[f64::NAN; N]; N];
    model.jacobian(0.0, &x, &mut jac);
    let pattern: std::collections::HashSet<(usize, usize)> =
        nine_speed::JACOBIAN_PATTERN.iter().copied().collect();
    for i in 0..N {
        for j in 0..N {
            if !pattern.contains(&(i, j)) {
                assert_eq!(jac[i][j], 0.0, "J[{i}][{j}] is outside the pattern");
            }
        }
    }
    let nnz = nine_speed::JACOBIAN_PATTERN.len();
    assert!(
        nnz < N * N / 3,
        "the Jacobian should be sparse: {nnz} of {}",
        N * N
    );
}

#[test]
fn generated_code_equals_the_interpreter() {
    let compiled = orrery::compiler::compile_str(orrery::models::NINE_SPEED_SOURCE).unwrap();
    let interp = compiled.model();
    let kinds: Vec<StateKind> = compiled.equations.states.iter().map(|s| s.kind).collect();
    let mut rng = Rng::new(42);
    for _ in 0..200 {
        let (x, u) = random_point(&mut rng, &kinds);
        let du: Vec<f64> = (0..M).map(|_| rng.uniform(-1e6, 1e6)).collect();
        let model = NineSpeed::new(u);
        let mut dx = [0.0; N];
        model.rhs(0.0, &x, &mut dx);
        let mut reference = [0.0; N];
        orrery::runtime::Model::rhs(&interp, 0.0, &x, &u, &[0.0; M], &mut reference);
        for i in 0..N {
            let scale = reference[i].abs().max(1e-300);
            assert!(
                (dx[i] - reference[i]).abs() <= 1e-12 * scale.max(1e-9),
                "rhs[{i}] ({}): generated {:e}, interpreter {:e}",
                nine_speed::STATE_NAMES[i],
                dx[i],
                reference[i]
            );
        }
        let mut jac = [[0.0; N]; N];
        model.jacobian(0.0, &x, &mut jac);
        let mut jref = vec![0.0; N * N];
        orrery::runtime::Model::jacobian(&interp, 0.0, &x, &u, &[0.0; M], &mut jref);
        for i in 0..N {
            for j in 0..N {
                let scale = jref[i * N + j].abs();
                assert!(
                    (jac[i][j] - jref[i * N + j]).abs() <= 1e-12 * scale.max(1e-9),
                    "J[{i}][{j}]: generated {:e}, interpreter {:e}",
                    jac[i][j],
                    jref[i * N + j]
                );
            }
        }
        // ∂f/∂t through input rates: generated code with rates vs interpreter.
        struct Ramp([f64; M], Vec<f64>);
        impl orrery::runtime::InputSignals<M> for Ramp {
            fn eval(&self, _t: f64, u: &mut [f64; M], du: &mut [f64; M]) {
                *u = self.0;
                du.copy_from_slice(&self.1);
            }
        }
        let ramp = NineSpeed::new(Ramp(u, du.clone()));
        let mut ft = [0.0; N];
        ramp.dfdt(0.0, &x, &mut ft);
        let mut ftref = [0.0; N];
        orrery::runtime::Model::dfdt(&interp, 0.0, &x, &u, &du, &mut ftref);
        for i in 0..N {
            assert!(
                (ft[i] - ftref[i]).abs() <= 1e-12 * ftref[i].abs().max(1e-9),
                "dfdt[{i}]: generated {:e}, interpreter {:e}",
                ft[i],
                ftref[i]
            );
        }
    }
}

/// ∂f/∂t of the generated model equals the finite difference of f along a
/// linear input ramp u(t) = u0 + t·du.
#[test]
fn dfdt_matches_finite_differences_along_an_input_ramp() {
    let kinds = state_kinds();
    let mut rng = Rng::new(99);
    struct Ramp([f64; M], [f64; M]);
    impl orrery::runtime::InputSignals<M> for Ramp {
        fn eval(&self, t: f64, u: &mut [f64; M], du: &mut [f64; M]) {
            for k in 0..M {
                u[k] = self.0[k] + t * self.1[k];
            }
            *du = self.1;
        }
    }
    for _ in 0..50 {
        let (x, u) = random_point(&mut rng, &kinds);
        let mut rate = [0.0; M];
        for r in rate.iter_mut() {
            *r = rng.uniform(-1e5, 1e5);
        }
        rate[nine_speed::input::throttle] = rng.uniform(-1.0, 1.0);
        let model = NineSpeed::new(Ramp(u, rate));
        let mut ft = [0.0; N];
        model.dfdt(0.0, &x, &mut ft);
        let h = 1e-4;
        let (mut fp, mut fm) = ([0.0; N], [0.0; N]);
        model.rhs(h, &x, &mut fp);
        model.rhs(-h, &x, &mut fm);
        for i in 0..N {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            assert!(
                (fd - ft[i]).abs() <= 1e-5 * ft[i].abs().max(1e-3),
                "dfdt[{i}] ({}): analytic {:e}, finite difference {fd:e}",
                nine_speed::STATE_NAMES[i],
                ft[i]
            );
        }
    }
}
