//! The driver: Jacobians of the test problems, dense-output samples without
//! extra steps, breakpoints and tstops, control callbacks, fixed-step mode
//! and the single-step API.

mod problems;

use orrery_runtime::{
    ControlEvery, Integrator, Method, Observer, Options, SampleAt, SampleEvery, Stats, System,
    Tstops,
};
use problems::{Hires, Manufactured, Pollu, Rober, Vdpol};

const METHODS: [Method; 3] = [Method::Rodas4, Method::Rodas5P, Method::Ros34Pw2];

/// Analytic Jacobian against central differences at x.
fn check_jacobian<S: System<N>, const N: usize>(name: &str, sys: &S, t: f64, x: [f64; N]) {
    let mut jac = [[f64::NAN; N]; N];
    sys.jacobian(t, &x, &mut jac);
    let (mut fp, mut fm) = ([0.0; N], [0.0; N]);
    for j in 0..N {
        let d = 1e-7 * (1.0 + x[j].abs());
        let (mut xp, mut xm) = (x, x);
        xp[j] += d;
        xm[j] -= d;
        sys.rhs(t, &xp, &mut fp);
        sys.rhs(t, &xm, &mut fm);
        for i in 0..N {
            let fd = (fp[i] - fm[i]) / (2.0 * d);
            let scale = 1.0 + jac[i][j].abs() + fd.abs();
            assert!(
                (fd - jac[i][j]).abs() <= 1e-5 * scale,
                "{name}: J[{i}][{j}] = {} but finite differences give {fd}",
                jac[i][j]
            );
        }
    }
}

/// A state with every component non-zero and of the problem's scale.
fn perturbed<const N: usize>(y: [f64; N], scale: f64) -> [f64; N] {
    let mut x = y;
    for (i, v) in x.iter_mut().enumerate() {
        *v += scale * (0.3 + 0.07 * i as f64);
    }
    x
}

#[test]
fn analytic_jacobians_match_finite_differences() {
    // At the initial values (plus a perturbation, so that no product term
    // vanishes) and at the reference solutions, where every component is
    // non-zero and of its natural scale.
    check_jacobian("HIRES", &Hires, 0.0, perturbed(Hires::Y0, 0.1));
    check_jacobian("HIRES", &Hires, 0.0, Hires::REF);
    check_jacobian("ROBER", &Rober, 0.0, perturbed(Rober::Y0, 0.01));
    check_jacobian("ROBER", &Rober, 0.0, Rober::REF);
    check_jacobian("VDPOL", &Vdpol, 0.0, [1.5, -0.7]);
    check_jacobian("VDPOL", &Vdpol, 0.0, Vdpol::REF);
    // (Perturbing POLLU's zeros makes r19 = 4.4e11·y16 swamp the
    // differences; its initial value has enough non-zeros.)
    check_jacobian("POLLU", &Pollu, 0.0, Pollu::Y0);
    check_jacobian("POLLU", &Pollu, 0.0, Pollu::REF);
    check_jacobian(
        "Manufactured",
        &Manufactured { drop_dfdt: false },
        0.7,
        [1.2, -0.4],
    );
    // ∂f/∂t of the manufactured problem against differences in t.
    let sys = Manufactured { drop_dfdt: false };
    let (x, t, d) = ([1.1, 0.3], 0.8, 1e-6);
    let (mut ft, mut fp, mut fm) = ([0.0; 2], [0.0; 2], [0.0; 2]);
    sys.dfdt(t, &x, &mut ft);
    sys.rhs(t + d, &x, &mut fp);
    sys.rhs(t - d, &x, &mut fm);
    for i in 0..2 {
        assert!((ft[i] - (fp[i] - fm[i]) / (2.0 * d)).abs() < 1e-6);
    }
}

fn opts(method: Method, rtol: f64) -> Options<8> {
    Options::new(method).with_tol(rtol, rtol).with_h0(rtol)
}

/// HIRES at interior times from a high-accuracy run that ends a step at
/// every one of them (so the reference values are not interpolated).
fn hires_reference(times: &[f64]) -> Vec<[f64; 8]> {
    let mut integ = Integrator::new(
        Options::new(Method::Rodas5P)
            .with_tol(1e-13, 1e-13)
            .with_h0(1e-13)
            .with_max_steps(1_000_000),
    )
    .unwrap();
    /// Tstops at the sample times; records the state at each.
    struct AtStops<'a> {
        times: &'a [f64],
        out: Vec<[f64; 8]>,
    }
    impl<S> Observer<S, 8> for AtStops<'_> {
        fn next_stop(&self, t: f64) -> Option<f64> {
            self.times.iter().copied().find(|&s| s > t)
        }
        fn on_step(&mut self, t: f64, x: &[f64; 8]) {
            if self.times.contains(&t) {
                self.out.push(*x);
            }
        }
    }
    let mut obs = AtStops {
        times,
        out: Vec::new(),
    };
    let mut y = Hires::Y0;
    integ
        .integrate(&mut Hires, 0.0, &mut y, Hires::T_END, &mut obs)
        .unwrap();
    assert_eq!(obs.out.len(), times.len());
    obs.out
}

#[test]
fn dense_output_samples_match_the_reference_without_extra_steps() {
    let times: Vec<f64> = (1..=32).map(|k| k as f64 * 10.0).collect();
    let reference = hires_reference(&times);
    for method in METHODS {
        for rtol in [1e-6, 1e-9] {
            // Without samples.
            let mut integ = Integrator::new(opts(method, rtol)).unwrap();
            let mut y = Hires::Y0;
            let plain = integ
                .integrate(&mut Hires, 0.0, &mut y, Hires::T_END, &mut ())
                .unwrap();
            // With samples.
            let mut got = Vec::new();
            let mut sink = SampleAt::new(&times, |t: f64, x: &[f64; 8]| got.push((t, *x)));
            let mut y2 = Hires::Y0;
            let sampled = integ
                .integrate(&mut Hires, 0.0, &mut y2, Hires::T_END, &mut sink)
                .unwrap();
            assert_eq!(y, y2, "{method:?}: sampling changed the solution");
            assert_eq!(
                sampled.steps, plain.steps,
                "{method:?}: sampling added steps"
            );
            assert_eq!(sampled.jac_evals, plain.jac_evals);
            // Hermite dense output (ROS34PW2) evaluates f at the end of a
            // sampled step; the next step reuses it, except after the last one.
            assert!(
                sampled.f_evals <= plain.f_evals + 1,
                "{method:?}: {sampled:?} vs {plain:?}"
            );
            assert_eq!(got.len(), times.len());
            // Error relative to the tolerance, component-wise, in the
            // measure of the controller.
            let mut worst: f64 = 0.0;
            for ((t, x), (ts, r)) in got.iter().zip(times.iter().zip(&reference)) {
                assert_eq!(t, ts);
                for i in 0..8 {
                    worst = worst.max((x[i] - r[i]).abs() / (rtol + rtol * r[i].abs()));
                }
            }
            println!("{method:?} rtol {rtol:e}: worst sample error {worst:.2} x tolerance");
            // Rodas4 and Rodas5P (their own continuous extensions) stay
            // within 5× the tolerance; ROS34PW2's Hermite cubic over its
            // long steps within 100× (measured: 52× at 1e-6, 12× at 1e-9).
            let bound = if method == Method::Ros34Pw2 {
                100.0
            } else {
                5.0
            };
            assert!(worst < bound, "{method:?} rtol {rtol:e}: {worst}");
        }
    }
}

#[test]
fn samples_every_dt_include_both_ends() {
    let mut ts = Vec::new();
    let mut integ = Integrator::new(Options::new(Method::Rodas4).with_tol(1e-6, 1e-6)).unwrap();
    let mut y = Vdpol::Y0;
    let mut sink = SampleEvery::new(0.1, |t: f64, _x: &[f64; 2]| ts.push(t));
    integ
        .integrate(&mut Vdpol, 0.0, &mut y, 2.0, &mut sink)
        .unwrap();
    assert_eq!(ts.len(), 21, "{ts:?}");
    assert_eq!(ts[0], 0.0);
    assert!((ts[20] - 2.0).abs() < 1e-12);
    assert!(ts.windows(2).all(|w| w[1] > w[0]));
}

/// x' = −x + u(t) with a ramp input u = min(max(0, t − 1), 1.5): kinks at
/// t = 1 and t = 2.5 (the breakpoints). (Inputs with kinks, not jumps: a
/// stage at the end of a step that lands on a jump would see the value
/// after it.)
struct Ramp;

impl Ramp {
    fn u(t: f64) -> f64 {
        (t - 1.0).clamp(0.0, 1.5)
    }
}

impl System<1> for Ramp {
    fn rhs(&self, t: f64, x: &[f64; 1], dx: &mut [f64; 1]) {
        dx[0] = -x[0] + Self::u(t);
    }
    fn jacobian(&self, _t: f64, _x: &[f64; 1], j: &mut [[f64; 1]; 1]) {
        j[0][0] = -1.0;
    }
    fn dfdt(&self, t: f64, _x: &[f64; 1], ft: &mut [f64; 1]) {
        ft[0] = if (1.0..2.5).contains(&t) { 1.0 } else { 0.0 };
    }
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        [1.0, 2.5].into_iter().find(|&b| b > t)
    }
}

/// Records the end of every step.
#[derive(Default)]
struct StepLog {
    ends: Vec<f64>,
    stops: &'static [f64],
}

impl<S> Observer<S, 1> for StepLog {
    fn on_step(&mut self, t: f64, _x: &[f64; 1]) {
        self.ends.push(t);
    }
    fn next_stop(&self, t: f64) -> Option<f64> {
        self.stops.iter().copied().find(|&s| s > t)
    }
}

fn ramp_exact(t: f64) -> f64 {
    // x(0) = 0: zero until 1, then x = (t − 1) − 1 + e^−(t−1); after 2.5
    // relaxation to 1.5.
    let x = |s: f64| {
        if s <= 1.0 {
            0.0
        } else {
            (s - 1.0) - 1.0 + (-(s - 1.0)).exp()
        }
    };
    if t <= 2.5 {
        x(t)
    } else {
        1.5 + (x(2.5) - 1.5) * (-(t - 2.5)).exp()
    }
}

#[test]
fn steps_end_exactly_on_breakpoints_and_tstops() {
    for method in METHODS {
        for fixed in [false, true] {
            let o = if fixed {
                Options::fixed(method, 0.07)
            } else {
                Options::new(method).with_tol(1e-8, 1e-8)
            };
            let mut integ = Integrator::new(o).unwrap();
            let mut log = StepLog {
                ends: Vec::new(),
                stops: &[0.3, 1.7],
            };
            let mut x = [0.0];
            integ
                .integrate(&mut Ramp, 0.0, &mut x, 4.0, &mut log)
                .unwrap();
            for s in [0.3, 1.0, 1.7, 2.5, 4.0] {
                assert!(
                    log.ends.contains(&s),
                    "{method:?} fixed={fixed}: no step ends at {s}"
                );
            }
            let tol = if fixed { 1e-5 } else { 1e-7 };
            assert!(
                (x[0] - ramp_exact(4.0)).abs() < tol,
                "{method:?} fixed={fixed}: {}",
                x[0]
            );
            if fixed {
                // Uniform steps of at most 0.07 between stops.
                let mut prev = 0.0;
                for &e in &log.ends {
                    assert!(e - prev <= 0.07 + 1e-12);
                    prev = e;
                }
            }
        }
    }
    // Tstops from the ready-made observer.
    let mut integ = Integrator::new(Options::new(Method::Rodas4)).unwrap();
    let mut x = [0.0];
    let stats = integ
        .integrate(&mut Ramp, 0.0, &mut x, 4.0, &mut Tstops(&[0.5, 3.0]))
        .unwrap();
    assert!(stats.accepted >= 5);
}

/// A first-order lag x' = (u − x)/τ whose input u is set by a sampled
/// controller (a shift controller in miniature).
struct Lag {
    u: f64,
}

impl System<1> for Lag {
    fn rhs(&self, _t: f64, x: &[f64; 1], dx: &mut [f64; 1]) {
        dx[0] = (self.u - x[0]) / 0.05;
    }
    fn jacobian(&self, _t: f64, _x: &[f64; 1], j: &mut [[f64; 1]; 1]) {
        j[0][0] = -1.0 / 0.05;
    }
}

#[test]
fn control_callback_runs_at_every_control_time_and_may_change_the_system() {
    for method in METHODS {
        for fixed in [false, true] {
            let o = if fixed {
                Options::fixed(method, 0.001)
            } else {
                Options::new(method).with_tol(1e-9, 1e-9)
            };
            let mut integ = Integrator::new(o).unwrap();
            let mut calls = Vec::new();
            // Bang-bang: drive x towards 1 − (it alternates the input).
            let mut ctl = ControlEvery::new(0.1, |t: f64, x: &[f64; 1], sys: &mut Lag| {
                calls.push((t, x[0]));
                sys.u = if x[0] < 0.5 { 1.0 } else { 0.0 };
            });
            let mut sys = Lag { u: 0.0 };
            let mut x = [0.0];
            integ
                .integrate(&mut sys, 0.0, &mut x, 1.0, &mut ctl)
                .unwrap();
            let times: Vec<f64> = calls.iter().map(|c| c.0).collect();
            let expected: Vec<f64> = (0..10).map(|k| k as f64 * 0.1).collect();
            assert_eq!(times, expected, "{method:?} fixed={fixed}");
            // Exact solution of the piecewise-constant input, period by period.
            let mut xe = 0.0;
            for (k, &(_, xk)) in calls.iter().enumerate() {
                let tol = if fixed { 1e-6 } else { 1e-7 };
                assert!(
                    (xk - xe).abs() < tol,
                    "{method:?} fixed={fixed}: call {k}: {xk} vs {xe}"
                );
                let u = if xe < 0.5 { 1.0 } else { 0.0 };
                xe = u + (xe - u) * (-0.1f64 / 0.05).exp();
            }
            assert!((x[0] - xe).abs() < 1e-6);
        }
    }
}

#[test]
fn fixed_step_mode_equals_repeated_single_steps() {
    for method in METHODS {
        let h = 0.01;
        let mut a = Integrator::new(Options::fixed(method, h)).unwrap();
        let mut xa = Manufactured::exact(0.0);
        let stats = a
            .integrate(
                &mut Manufactured { drop_dfdt: false },
                0.0,
                &mut xa,
                1.0,
                &mut (),
            )
            .unwrap();
        assert_eq!(stats.accepted, 100);
        assert_eq!(stats.rejected, 0);
        let mut b = Integrator::new(Options::new(method)).unwrap();
        let mut xb = Manufactured::exact(0.0);
        let sys = Manufactured { drop_dfdt: false };
        let mut worst_err: f64 = 0.0;
        for k in 0..100 {
            let err = b.step_fixed(&sys, k as f64 * h, &mut xb, h).unwrap();
            worst_err = worst_err.max(err);
        }
        assert!((xa[0] - xb[0]).abs() < 1e-14 && (xa[1] - xb[1]).abs() < 1e-14);
        // The error estimate is small for a smooth problem with h = 0.01 and
        // tolerances 1e-6.
        assert!(worst_err < 1.0, "{method:?}: {worst_err}");
        let s: Stats = b.stats();
        assert_eq!(s.accepted, 100);
        assert_eq!(s.jac_evals, 100);
        assert_eq!(s.lu_decomps, 100);
    }
}

#[test]
fn per_component_tolerances_and_estimated_h0() {
    let rtol = 1e-7;
    let scalar = Options::new(Method::Rodas4)
        .with_tol(rtol, 1e-4 * rtol)
        .with_h0(rtol);
    let per = Options::new(Method::Rodas4)
        .with_tol_per_component([rtol; 3], [1e-4 * rtol; 3])
        .with_h0(rtol);
    let (mut ya, mut yb) = (Rober::Y0, Rober::Y0);
    let sa = Integrator::new(scalar)
        .unwrap()
        .integrate(&mut Rober, 0.0, &mut ya, 1e5, &mut ())
        .unwrap();
    let sb = Integrator::new(per)
        .unwrap()
        .integrate(&mut Rober, 0.0, &mut yb, 1e5, &mut ())
        .unwrap();
    assert_eq!(sa, sb);
    assert_eq!(ya, yb);
    // A tighter tolerance on the first component only costs steps.
    let mut rt = [rtol; 3];
    rt[0] = 1e-10;
    let tight = Options::new(Method::Rodas4)
        .with_tol_per_component(rt, [1e-4 * rtol; 3])
        .with_h0(rtol);
    let mut yc = Rober::Y0;
    let sc = Integrator::new(tight)
        .unwrap()
        .integrate(&mut Rober, 0.0, &mut yc, 1e5, &mut ())
        .unwrap();
    assert!(sc.steps > sa.steps);
    // No h0: the estimate works for all problems.
    for method in METHODS {
        let mut integ = Integrator::new(Options::new(method).with_tol(1e-6, 1e-6)).unwrap();
        let mut y = Vdpol::Y0;
        let s = integ
            .integrate(&mut Vdpol, 0.0, &mut y, 2.0, &mut ())
            .unwrap();
        assert!(
            (y[0] - Vdpol::REF[0]).abs() < 1e-4,
            "{method:?}: {y:?} {s:?}"
        );
        assert!(integ.next_step_size().unwrap() > 0.0);
    }
}

#[test]
fn continuing_an_integration_in_pieces() {
    // Integrating [0, 1] then [1, 2] equals one integration with a stop at 1.
    let o = Options::new(Method::Rodas4)
        .with_tol(1e-8, 1e-8)
        .with_h0(1e-8);
    let mut integ = Integrator::new(o).unwrap();
    let mut y = Vdpol::Y0;
    integ
        .integrate(&mut Vdpol, 0.0, &mut y, 1.0, &mut ())
        .unwrap();
    let mut o2 = o;
    o2.h0 = integ.next_step_size();
    integ.set_options(o2).unwrap();
    integ
        .integrate(&mut Vdpol, 1.0, &mut y, 2.0, &mut ())
        .unwrap();
    let mut whole = Integrator::new(o).unwrap();
    let mut y2 = Vdpol::Y0;
    whole
        .integrate(&mut Vdpol, 0.0, &mut y2, 2.0, &mut Tstops(&[1.0]))
        .unwrap();
    assert_eq!(y, y2);
}
