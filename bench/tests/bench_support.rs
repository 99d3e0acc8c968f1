//! Correctness of what the nine-speed benchmarks measure (no timing here):
//! the launch's inputs and initial state, the finite-difference Jacobian
//! wrapper against the generated Jacobian, and the sparse LU used for the
//! floor estimate against the dense one; with the `bench` feature also the
//! diffsol wrapper. `cargo test -p orrery-bench` (part of `cargo test
//! --workspace`, which builds no diffsol); `cargo test -p orrery-bench
//! --features bench` adds the diffsol checks.
#![allow(clippy::needless_range_loop, missing_docs)]

#[cfg(feature = "bench")]
#[path = "../benches/support/diffsol_model.rs"]
mod diffsol_model;
#[path = "../benches/support/mod.rs"]
mod support;

use std::rc::Rc;

use orrery::models::nine_speed::{self, N, state};
use orrery::runtime::{InputSignals, Integrator, Method, Options, System};
use support::*;

#[test]
fn the_fc1_command_has_the_papers_corners_and_breakpoints() {
    let mut u = [0.0; nine_speed::M];
    let mut du = [0.0; nine_speed::M];
    let mut p = |t: f64| {
        LaunchInputs.eval(t, &mut u, &mut du);
        (
            u[nine_speed::input::p_cmd_FC1],
            du[nine_speed::input::p_cmd_FC1],
        )
    };
    assert_eq!(p(0.0), (1.5e5, 13.5e5));
    assert!((p(0.5).0 - 8.25e5).abs() < 1e-6);
    assert_eq!(p(1.0), (15e5, 10e5));
    assert_eq!(p(2.0), (20e5, 0.0));
    assert_eq!(u[nine_speed::input::throttle], 1.0);
    assert_eq!(u[nine_speed::input::p_cmd_FC2], 20e5);
    assert_eq!(u[nine_speed::input::p_cmd_FC4], 20e5);
    let sys = launch_model();
    assert_eq!(sys.next_breakpoint(0.0), Some(1.0));
    assert_eq!(sys.next_breakpoint(1.0), Some(1.5));
    assert_eq!(sys.next_breakpoint(1.5), None);
}

#[test]
fn the_initial_state_satisfies_the_willis_relations() {
    let x = launch_initial_state();
    let [k1, k2, k3, k4] = K;
    let w = |i: usize| x[i];
    use state::*;
    let willis = [
        w(omega_a1) + k1 * w(omega_c1a3) - (k1 + 1.0) * w(omega_b1c2),
        w(omega_in) + k2 * w(omega_b1c2) - (k2 + 1.0) * w(omega_b2),
        w(omega_c1a3) + k3 * w(omega_c3b4) - (k3 + 1.0) * w(omega_b3c4),
        w(omega_a4) + k4 * w(omega_b3c4) - (k4 + 1.0) * w(omega_c3b4),
    ];
    for r in willis {
        assert!(r.abs() < 1e-12, "{willis:?}");
    }
    assert!((w(omega_b2) - 104.72 / (1.0 + 122.0 / 42.0)).abs() < 1e-12);
    // So the gear sets do not twist at t = 0.
    let mut dx = [0.0; N];
    launch_model().rhs(0.0, &x, &mut dx);
    for i in [theta_EG1, theta_EG2, theta_EG3, theta_EG4] {
        assert!(dx[i].abs() < 1e-12, "{}", dx[i]);
    }
}

#[test]
fn the_open_clutches_bristles_act_on_nothing() {
    // Along the launch (here at 0.5 s and at the end) no equation but its
    // own depends on the bristle state of FC3, FC5 or FC6.
    let sys = launch_model();
    let mut x = launch_initial_state();
    let mut integ = Integrator::new(Options::new(Method::Rodas4)).expect("valid options");
    let mut jac = [[0.0; N]; N];
    for (t0, t1) in [(0.0, 0.5), (0.5, LAUNCH_END)] {
        integ
            .integrate(&mut launch_model(), t0, &mut x, t1, &mut ())
            .expect("the launch integrates");
        sys.jacobian(t1, &x, &mut jac);
        for &j in &OPEN_CLUTCH_BRISTLES {
            for i in 0..N {
                assert!(
                    i == j || jac[i][j] == 0.0,
                    "∂f[{}]/∂{} = {} at t = {t1}",
                    nine_speed::STATE_NAMES[i],
                    nine_speed::STATE_NAMES[j],
                    jac[i][j]
                );
            }
        }
    }
}

/// The launch state at t = 0.5 s (FC1 slipping), as the micro benchmarks
/// use.
fn mid_launch_state() -> [f64; N] {
    let mut x = launch_initial_state();
    let mut integ = Integrator::new(Options::new(Method::Rodas4)).expect("valid options");
    integ
        .integrate(&mut launch_model(), 0.0, &mut x, 0.5, &mut ())
        .expect("the launch integrates");
    x
}

/// A state with every clutch clearly slipping and every gear set twisted,
/// away from the kinks of |slip| and max(p·A − F, 0).
fn slipping_state() -> [f64; N] {
    let mut x = mid_launch_state();
    use state::*;
    let speeds = [
        (omega_in, 300.0),
        (omega_b2, 40.0),
        (omega_b1c2, 25.0),
        (omega_a1, -12.0),
        (omega_c1a3, 60.0),
        (omega_b3c4, 15.0),
        (omega_a4, 110.0),
        (omega_c3b4, 30.0),
    ];
    for (i, v) in speeds {
        x[i] = v;
    }
    for (k, i) in [p_FC1, p_FC2, p_FC3, p_FC4, p_FC5, p_FC6]
        .into_iter()
        .enumerate()
    {
        x[i] = 4e5 + 2.5e5 * k as f64;
    }
    for (k, i) in [z_FC1, z_FC2, z_FC3, z_FC4, z_FC5, z_FC6]
        .into_iter()
        .enumerate()
    {
        x[i] = (k as f64 - 2.5) * 1e-5;
    }
    x[theta_EG1] = 1e-3;
    x[theta_EG2] = -2e-3;
    x[theta_EG3] = 3e-3;
    x[theta_EG4] = -1e-3;
    x
}

/// Largest |FD − analytic| relative to the Jacobian's entry scale
/// (|J_ij| + the row's largest |J_ik|·1e-6, so that an entry tiny next to its
/// row does not need digits it cannot have).
fn max_fd_error(fd: &FdJacobian<impl System<N>>, x: &[f64; N]) -> (f64, usize, usize) {
    let sys = launch_model();
    let mut ja = [[0.0; N]; N];
    let mut jf = [[0.0; N]; N];
    sys.jacobian(0.5, x, &mut ja);
    fd.jacobian(0.5, x, &mut jf);
    let mut worst = (0.0, 0, 0);
    for i in 0..N {
        let row = ja[i].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for j in 0..N {
            let e = (jf[i][j] - ja[i][j]).abs() / (ja[i][j].abs() + 1e-6 * row + 1e-300);
            if e > worst.0 {
                worst = (e, i, j);
            }
        }
    }
    worst
}

#[test]
fn the_finite_difference_jacobian_matches_the_generated_one() {
    let x = slipping_state();
    let (e, i, j) = max_fd_error(&FdJacobian::forward(launch_model()), &x);
    assert!(
        e < 1e-4,
        "forward: {e:e} at ({}, {})",
        nine_speed::STATE_NAMES[i],
        nine_speed::STATE_NAMES[j]
    );
    let (e, i, j) = max_fd_error(&FdJacobian::central(launch_model()), &x);
    assert!(
        e < 2e-5,
        "central: {e:e} at ({}, {})",
        nine_speed::STATE_NAMES[i],
        nine_speed::STATE_NAMES[j]
    );
}

#[test]
fn the_wrappers_pass_rhs_dfdt_and_breakpoints_through_and_count_calls() {
    let x = mid_launch_state();
    let sys = launch_model();
    let counts = Rc::new(CallCounts::default());
    let wrapped = FdJacobian::forward(Counting::new(launch_model(), counts.clone()));
    let (mut a, mut b) = ([0.0; N], [0.0; N]);
    sys.rhs(0.7, &x, &mut a);
    wrapped.rhs(0.7, &x, &mut b);
    assert_eq!(a, b);
    sys.dfdt(0.7, &x, &mut a);
    wrapped.dfdt(0.7, &x, &mut b);
    assert_eq!(a, b);
    assert_eq!(wrapped.next_breakpoint(0.7), Some(1.0));
    let mut j = [[0.0; N]; N];
    wrapped.jacobian(0.7, &x, &mut j);
    // One rhs above, N + 1 for the forward differences; no analytic
    // Jacobian; one dfdt.
    assert_eq!(counts.rhs.get(), 1 + N as u64 + 1);
    assert_eq!(counts.jacobian.get(), 0);
    assert_eq!(counts.dfdt.get(), 1);
}

#[test]
fn the_sparse_lu_solves_like_the_dense_one() {
    let x = mid_launch_state();
    let mut jac = [[0.0; N]; N];
    launch_model().jacobian(0.5, &x, &mut jac);
    let a = iteration_matrix(&jac, 1e-4, 0.25);
    let b: [f64; N] = std::array::from_fn(|i| 1.0 + i as f64);
    let mut xd = b;
    let mut lu = a;
    let mut piv = [0; N];
    lu_factor(&mut lu, &mut piv).expect("regular");
    lu_solve(&lu, &piv, &mut xd);
    for min_degree in [false, true] {
        let sp = SparseLu::new(&nine_speed::JACOBIAN_PATTERN, min_degree);
        let mut m = sp.permute(&a);
        sp.factor(&mut m).expect("static pivots suffice");
        let mut xs = b;
        sp.solve(&m, &mut xs);
        let scale = xd.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for i in 0..N {
            assert!(
                (xs[i] - xd[i]).abs() <= 1e-12 * scale,
                "min_degree = {min_degree}, {i}: {} vs {}",
                xs[i],
                xd[i]
            );
        }
        // The residual of the dense solution is small.
        for i in 0..N {
            let r: f64 = (0..N).map(|j| a[i][j] * xd[j]).sum::<f64>() - b[i];
            assert!(r.abs() < 1e-8 * b[i].abs().max(1.0), "{i}: {r}");
        }
        assert!(sp.multiply_adds() < dense_lu_multiply_adds());
        assert!(sp.nnz_lu >= nine_speed::JACOBIAN_PATTERN.len());
    }
}

/// The diffsol problem hands diffsol the generated functions unchanged: its
/// initial state, its rhs and its dense Jacobian are the system's.
#[cfg(feature = "bench")]
mod diffsol_wrapper {
    use super::*;
    use crate::diffsol_model::DiffsolModel;
    use diffsol::{
        ConstantOp, NalgebraContext, NalgebraMat, NalgebraVec, NonLinearOp, NonLinearOpJacobian,
        OdeEquations, Vector, VectorCommon,
    };
    use diffsol::{Matrix, MatrixCommon};

    fn vector(x: &[f64; N]) -> NalgebraVec<f64> {
        NalgebraVec::from_slice(x, NalgebraContext::default())
    }

    #[test]
    fn the_diffsol_problem_evaluates_the_generated_functions() {
        let x0 = launch_initial_state();
        let x = slipping_state();
        let problem = DiffsolModel::new(launch_model(), x0);
        let sys = launch_model();

        let mut y = vector(&[f64::NAN; N]);
        problem.init().call_inplace(0.0, &mut y);
        assert_eq!(y.inner().as_slice(), &x0[..]);

        let mut expected = [0.0; N];
        sys.rhs(0.7, &x, &mut expected);
        problem.rhs().call_inplace(&vector(&x), 0.7, &mut y);
        assert_eq!(y.inner().as_slice(), &expected[..]);

        let mut jac = [[0.0; N]; N];
        sys.jacobian(0.7, &x, &mut jac);
        let mut m = NalgebraMat::<f64>::zeros(N, N, NalgebraContext::default());
        problem.rhs().jacobian_inplace(&vector(&x), 0.7, &mut m);
        assert_eq!((m.nrows(), m.ncols()), (N, N));
        for i in 0..N {
            for j in 0..N {
                assert_eq!(m.inner()[(i, j)], jac[i][j], "({i}, {j})");
            }
        }
        // J·v with v = e_j + 2·e_k picks columns j and k.
        let (j, k) = (nine_speed::state::omega_b2, nine_speed::state::p_FC1);
        let mut v = [0.0; N];
        v[j] = 1.0;
        v[k] = 2.0;
        problem
            .rhs()
            .jac_mul_inplace(&vector(&x), 0.7, &vector(&v), &mut y);
        for i in 0..N {
            let e = jac[i][j] + 2.0 * jac[i][k];
            assert!((y.inner()[i] - e).abs() <= 1e-12 * e.abs(), "row {i}");
        }
    }
}
