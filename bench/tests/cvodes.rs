//! The CVODES baseline's wiring (`benches/support/cvodes.rs`), checked
//! rather than assumed: the Jacobian as SUNDIALS reads it back is the
//! system's, every f and J evaluation CVODES counts went through our
//! callbacks, a stiff linear problem matches its closed form (end state
//! and the interpolated samples), and the 3 s launch at t = 3 s agrees
//! with the benchmarks' reference (orrery Rodas5P at rtol 1e-10) within a
//! tolerance-proportional bound, with the dense LU and with KLU. Needs the
//! system's SUNDIALS 6: `cargo test -p orrery-bench --features cvodes
//! --test cvodes`.
#![allow(clippy::needless_range_loop, missing_docs)]

#[allow(unsafe_code)]
#[path = "../benches/support/cvodes.rs"]
mod cvodes;
#[path = "../benches/support/mod.rs"]
mod support;

use std::rc::Rc;

use cvodes::{Cvodes, CvodesOptions, Linear, integrate};
use orrery::models::nine_speed::{self, N};
use orrery::runtime::{Integrator, Method, Options, System};
use support::*;

/// x1' = −x1 + x2, x2' = −1000·x2: stiff, with an off-diagonal entry that
/// a transposed Jacobian would misplace. x(0) = (1, 1):
/// x2 = e^(−1000 t), x1 = (1 + 1/999)·e^(−t) − e^(−1000 t)/999.
struct Stiff2;

impl System<2> for Stiff2 {
    fn rhs(&self, _t: f64, x: &[f64; 2], dx: &mut [f64; 2]) {
        dx[0] = -x[0] + x[1];
        dx[1] = -1000.0 * x[1];
    }
    fn jacobian(&self, _t: f64, _x: &[f64; 2], jac: &mut [[f64; 2]; 2]) {
        *jac = [[-1.0, 1.0], [0.0, -1000.0]];
    }
}

fn stiff2_exact(t: f64) -> [f64; 2] {
    let b = -1.0 / 999.0;
    [
        (1.0 - b) * (-t).exp() + b * (-1000.0 * t).exp(),
        (-1000.0 * t).exp(),
    ]
}

const STIFF2_PATTERN: [(usize, usize); 3] = [(0, 0), (0, 1), (1, 1)];

fn opts(rtol: f64, atol: f64, linear: Linear, pattern: &[(usize, usize)]) -> CvodesOptions<'_> {
    CvodesOptions {
        rtol,
        atol,
        max_steps: 100_000,
        linear,
        pattern,
    }
}

#[test]
fn cvodes_sees_the_systems_jacobian_in_both_layouts() {
    // The nine-speed at a state with every clutch slipping (all of the
    // pattern's entries in play), and the 2 × 2 problem.
    let mut x = launch_initial_state();
    let mut integ = Integrator::new(Options::new(Method::Rodas4)).expect("valid options");
    integ
        .integrate(&mut launch_model(), 0.0, &mut x, 0.5, &mut ())
        .expect("the launch integrates");
    let mut expected = [[0.0; N]; N];
    launch_model().jacobian(0.5, &x, &mut expected);
    for linear in [Linear::Dense, Linear::Klu] {
        let o = opts(1e-6, 1e-6, linear, &nine_speed::JACOBIAN_PATTERN);
        let mut cv = Cvodes::new(launch_model(), &x, &o).expect("CVODES set up");
        let seen = cv
            .jacobian_as_cvodes_sees_it(linear, 0.5, &x)
            .expect("the callback runs");
        for i in 0..N {
            for j in 0..N {
                assert_eq!(
                    seen[i][j],
                    expected[i][j],
                    "{linear:?} ({}, {})",
                    nine_speed::STATE_NAMES[i],
                    nine_speed::STATE_NAMES[j]
                );
            }
        }
        let o = opts(1e-6, 1e-6, linear, &STIFF2_PATTERN);
        let mut cv = Cvodes::new(Stiff2, &[1.0, 1.0], &o).expect("CVODES set up");
        let seen = cv
            .jacobian_as_cvodes_sees_it(linear, 0.0, &[1.0, 1.0])
            .expect("the callback runs");
        assert_eq!(seen, [[-1.0, 1.0], [0.0, -1000.0]], "{linear:?}");
    }
}

#[test]
fn the_nine_speed_pattern_holds_every_non_zero_of_the_jacobian() {
    // KLU sees only the pattern's entries: at states along the launch (and
    // the slipping state of the micro benchmarks) nothing outside it is
    // non-zero.
    let mut s = [[false; N]; N];
    for &(i, j) in &nine_speed::JACOBIAN_PATTERN {
        s[i][j] = true;
    }
    let mut x = launch_initial_state();
    let mut integ = Integrator::new(Options::new(Method::Rodas4)).expect("valid options");
    let mut jac = [[0.0; N]; N];
    let mut t0 = 0.0;
    for t1 in [0.3, 0.9, 1.2, 1.3, 1.7, LAUNCH_END] {
        integ
            .integrate(&mut launch_model(), t0, &mut x, t1, &mut ())
            .expect("the launch integrates");
        t0 = t1;
        launch_model().jacobian(t1, &x, &mut jac);
        for i in 0..N {
            for j in 0..N {
                assert!(s[i][j] || jac[i][j] == 0.0, "({i}, {j}) at t = {t1}");
            }
        }
    }
}

#[test]
fn a_stiff_linear_problem_matches_its_closed_form() {
    for linear in [Linear::Dense, Linear::Klu] {
        let mut samples = Vec::new();
        let mut sink = |t: f64, x: &[f64; 2]| samples.push((t, *x));
        let (x, st) = integrate(
            Stiff2,
            &[1.0, 1.0],
            &[0.5, 1.0],
            &opts(1e-10, 1e-12, linear, &STIFF2_PATTERN),
            Some((&mut sink, 0.1)),
        )
        .expect("CVODES integrates");
        let e = stiff2_exact(1.0);
        assert!(
            (x[0] - e[0]).abs() < 1e-8 * e[0],
            "{linear:?}: {x:?} vs {e:?}"
        );
        assert!(x[1].abs() < 1e-10, "{linear:?}: {x:?}");
        // Samples at 0, 0.1, …, 1.0 from the interpolant (no extra steps).
        assert_eq!(samples.len(), 11, "{linear:?}");
        for (k, (t, xs)) in samples.iter().enumerate() {
            assert!((t - k as f64 * 0.1).abs() < 1e-12);
            let e = stiff2_exact(*t);
            assert!(
                (xs[0] - e[0]).abs() < 1e-7 * e[0] && (xs[1] - e[1]).abs() < 1e-9,
                "{linear:?} t = {t}: {xs:?} vs {e:?}"
            );
        }
        // The analytic Jacobian, not difference quotients, and a real run.
        assert!(
            st.steps > 10 && st.jac > 0 && st.lin_setups >= st.jac,
            "{st:?}"
        );
        assert_eq!(st.lin_rhs, 0, "{st:?}");
    }
}

/// The benchmarks' error measure at one state: the largest
/// |x − x_ref| / max(|x_ref|, typical magnitude) over the states that act
/// on the launch.
fn scaled_error(x: &[f64; N], r: &[f64; N]) -> f64 {
    let scale = typical_scales();
    (0..N)
        .filter(|i| !OPEN_CLUTCH_BRISTLES.contains(i))
        .map(|i| (x[i] - r[i]).abs() / r[i].abs().max(scale[i]))
        .fold(0.0, f64::max)
}

#[test]
fn cvodes_reaches_the_reference_launch_end_state() {
    let mut reference = launch_initial_state();
    let mut integ =
        Integrator::new(Options::new(Method::Rodas5P).with_tol(1e-10, 1e-10)).expect("valid");
    integ
        .integrate(
            &mut launch_model(),
            0.0,
            &mut reference,
            LAUNCH_END,
            &mut (),
        )
        .expect("the reference integrates");
    let stops = [FC1_CORNERS[1].0, FC1_CORNERS[2].0, LAUNCH_END];
    let mut ends = Vec::new();
    for tol in [1e-6, 1e-8] {
        for linear in [Linear::Dense, Linear::Klu] {
            let counts = Rc::new(CallCounts::default());
            let sys = Counting::new(launch_model(), counts.clone());
            let (x, st) = integrate(
                sys,
                &launch_initial_state(),
                &stops,
                &opts(tol, tol, linear, &nine_speed::JACOBIAN_PATTERN),
                None,
            )
            .expect("CVODES integrates the launch");
            // A global error of a tolerance-controlled run: within 10³·rtol
            // of the reference (diffsol's BDF: 350–700·rtol, BENCHMARKS.md).
            let e = scaled_error(&x, &reference);
            assert!(e < 1e3 * tol, "{linear:?} rtol {tol:e}: error {e:e}");
            // Every f and J evaluation CVODES counts went through our
            // callbacks, and no difference-quotient Jacobian was formed.
            assert_eq!(st.rhs, counts.rhs.get(), "{st:?}");
            assert_eq!(st.jac, counts.jacobian.get(), "{st:?}");
            assert_eq!(st.lin_rhs, 0, "{st:?}");
            assert!(st.steps > 100 && st.newton_iters >= st.steps, "{st:?}");
            ends.push((tol, linear, x, st));
        }
    }
    // Dense LU and KLU: the same method on the same equations, differing
    // in the rounding of the linear algebra only.
    for w in ends.chunks(2) {
        let e = scaled_error(&w[0].2, &w[1].2);
        assert!(e < 1e2 * w[0].0, "rtol {:e}: dense vs KLU {e:e}", w[0].0);
    }
}
