//! Fixed-step convergence orders on a non-autonomous nonlinear problem with
//! a known exact solution (so the ∂f/∂t terms matter), and the order of the
//! dense output at interior points.

mod problems;

use orrery_runtime::{Integrator, Method, Options, SampleAt};
use problems::Manufactured;

const T_END: f64 = 2.0;

fn max_err(x: &[f64; 2], t: f64) -> f64 {
    let ex = Manufactured::exact(t);
    (x[0] - ex[0]).abs().max((x[1] - ex[1]).abs())
}

/// Global error at T_END with n fixed steps.
fn global_error(method: Method, n: usize, drop_dfdt: bool) -> f64 {
    let mut integ = Integrator::new(Options::fixed(method, T_END / n as f64)).unwrap();
    let mut sys = Manufactured { drop_dfdt };
    let mut x = Manufactured::exact(0.0);
    let stats = integ
        .integrate(&mut sys, 0.0, &mut x, T_END, &mut ())
        .unwrap();
    assert_eq!(stats.accepted, n);
    assert_eq!(stats.rejected, 0);
    max_err(&x, T_END)
}

/// The observed order log2(e(n)/e(2n)).
fn order(method: Method, n: usize, drop_dfdt: bool) -> f64 {
    let (e1, e2) = (
        global_error(method, n, drop_dfdt),
        global_error(method, 2 * n, drop_dfdt),
    );
    let p = (e1 / e2).log2();
    println!("{method:?} (dfdt dropped: {drop_dfdt}) n={n}: {e1:.3e} -> {e2:.3e}, order {p:.3}");
    p
}

// The step counts are chosen in the asymptotic range and with errors far
// above rounding (Rodas5P at n = 128 has an error of 1.6e-12).

#[test]
fn rodas4_has_order_4() {
    let p = order(Method::Rodas4, 64, false);
    assert!((p - 4.0).abs() <= 0.2, "order {p}");
}

#[test]
fn rodas5p_has_order_5() {
    let p = order(Method::Rodas5P, 64, false);
    assert!((p - 5.0).abs() <= 0.2, "order {p}");
}

#[test]
fn ros34pw2_has_order_3() {
    let p = order(Method::Ros34Pw2, 128, false);
    assert!((p - 3.0).abs() <= 0.2, "order {p}");
}

/// Without the h·γᵢ·∂f/∂t terms Rodas4 and Rodas5P lose their order on this
/// problem (to about 1 and 2): the terms are implemented and matter.
/// ROS34PW2 is a W-method, order 3 with any matrix in place of the exact
/// Jacobian of the time-augmented system, so it keeps its order either way.
#[test]
fn dropping_dfdt_destroys_the_order_of_rodas_but_not_of_the_w_method() {
    assert!(order(Method::Rodas4, 64, true) < 1.5);
    assert!(order(Method::Rodas5P, 64, true) < 2.5);
    let p = order(Method::Ros34Pw2, 128, true);
    assert!((p - 3.0).abs() <= 0.2, "order {p}");
}

/// Max error of dense-output samples at θ = 0.3, 0.5, 0.8 of every one of
/// n fixed steps.
fn dense_error(method: Method, n: usize) -> f64 {
    let h = T_END / n as f64;
    let mut times = Vec::new();
    for k in 0..n {
        for th in [0.3, 0.5, 0.8] {
            times.push((k as f64 + th) * h);
        }
    }
    let mut integ = Integrator::new(Options::fixed(method, h)).unwrap();
    let mut x = Manufactured::exact(0.0);
    let mut emax: f64 = 0.0;
    let mut count = 0;
    let mut sink = SampleAt::new(&times, |t: f64, y: &[f64; 2]| {
        emax = emax.max(max_err(y, t));
        count += 1;
    });
    let stats = integ
        .integrate(
            &mut Manufactured { drop_dfdt: false },
            0.0,
            &mut x,
            T_END,
            &mut sink,
        )
        .unwrap();
    assert_eq!(count, times.len());
    assert_eq!(stats.accepted, n, "sampling adds no steps");
    emax
}

/// The error of the dense output at interior points converges with order
/// min(p, q + 1) (p the method's order, q the order of its continuous
/// extension: the interpolant's local error is O(h^(q+1))): 4 for Rodas4
/// (q = 3), 5 for Rodas5P (q = 4), 3 for ROS34PW2 (Hermite, q = 3).
#[test]
fn dense_output_error_has_the_expected_order() {
    for (method, expected) in [
        (Method::Rodas4, 4.0),
        (Method::Rodas5P, 5.0),
        (Method::Ros34Pw2, 3.0),
    ] {
        let (e1, e2) = (dense_error(method, 128), dense_error(method, 256));
        let p = (e1 / e2).log2();
        println!("{method:?} dense output: {e1:.3e} -> {e2:.3e}, order {p:.3}");
        assert!((p - expected).abs() <= 0.2, "{method:?}: dense order {p}");
    }
}
