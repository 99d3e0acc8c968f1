//! Every error kind, provoked, with its Display message.

use orrery_runtime::{
    ControlEvery, Error, Integrator, Method, Options, Quantity, System, Tolerance,
};

/// x' = x², x(0) = 1: blows up at t = 1.
struct BlowUp;

impl System<1> for BlowUp {
    fn rhs(&self, _t: f64, x: &[f64; 1], dx: &mut [f64; 1]) {
        dx[0] = x[0] * x[0];
    }
    fn jacobian(&self, _t: f64, x: &[f64; 1], j: &mut [[f64; 1]; 1]) {
        j[0][0] = 2.0 * x[0];
    }
}

#[test]
fn step_size_below_the_floor() {
    for method in [Method::Rodas4, Method::Rodas5P, Method::Ros34Pw2] {
        let opts = Options::new(method).with_tol(1e-8, 1e-8).with_hmin(1e-6);
        let mut integ = Integrator::new(opts).unwrap();
        let mut x = [1.0];
        let err = integ
            .integrate(&mut BlowUp, 0.0, &mut x, 2.0, &mut ())
            .unwrap_err();
        let Error::StepSizeTooSmall { t, h } = err else {
            panic!("{method:?}: {err:?}");
        };
        assert!(t > 0.99 && t < 1.0, "{t}");
        assert!(h < 1e-6);
        // x holds the last accepted state, near the singularity 1/(1 − t).
        assert!(x[0] > 100.0);
        let msg = err.to_string();
        assert!(msg.contains("step size too small"), "{msg}");
        assert!(
            msg.contains(&format!("{t:e}")) && msg.contains(&format!("{h:e}")),
            "{msg}"
        );
        assert_eq!(err.time(), Some(t));
    }
    // Without a floor, rounding ends it: 0.1·h ≤ |t|·1e-16.
    let mut integ = Integrator::new(Options::new(Method::Rodas4).with_tol(1e-8, 1e-8)).unwrap();
    let mut x = [1.0];
    match integ.integrate(&mut BlowUp, 0.0, &mut x, 2.0, &mut ()) {
        Err(Error::StepSizeTooSmall { t, h }) => assert!(
            0.1 * h <= t * 1e-16 && (t - 1.0).abs() < 1e-3,
            "t {t} h {h} x {x:?}"
        ),
        // Or the state overflows first.
        Err(Error::NonFinite { t, .. }) => assert!((t - 1.0).abs() < 1e-3),
        other => panic!("{other:?}"),
    }
}

/// f is NaN in component 1 after t = 0.5 (say, a table lookup out of range).
struct NanAfter;

impl System<2> for NanAfter {
    fn rhs(&self, t: f64, x: &[f64; 2], dx: &mut [f64; 2]) {
        dx[0] = -x[0];
        dx[1] = if t > 0.5 { f64::NAN } else { -2.0 * x[1] };
    }
    fn jacobian(&self, _t: f64, _x: &[f64; 2], j: &mut [[f64; 2]; 2]) {
        *j = [[-1.0, 0.0], [0.0, -2.0]];
    }
}

#[test]
fn non_finite_values() {
    // In the initial state.
    let mut integ = Integrator::new(Options::new(Method::Rodas4)).unwrap();
    let mut x = [1.0, f64::INFINITY];
    let err = integ
        .integrate(&mut NanAfter, 0.0, &mut x, 1.0, &mut ())
        .unwrap_err();
    assert_eq!(
        err,
        Error::NonFinite {
            t: 0.0,
            index: 1,
            quantity: Quantity::State
        }
    );
    assert_eq!(
        err.to_string(),
        "non-finite state x in component 1 at t = 0e0"
    );
    // In f at the start: integrating from t = 0.7.
    let mut x = [1.0, 1.0];
    let err = integ
        .integrate(&mut NanAfter, 0.7, &mut x, 1.0, &mut ())
        .unwrap_err();
    assert_eq!(
        err,
        Error::NonFinite {
            t: 0.7,
            index: 1,
            quantity: Quantity::Derivative
        }
    );
    assert!(
        err.to_string()
            .contains("non-finite derivative f(t, x) in component 1 at t = 7e-1")
    );
    // In the stages of steps that cross t = 0.5: the step size is cut down to
    // the floor first, then the error names the component and the time.
    for method in [Method::Rodas4, Method::Rodas5P, Method::Ros34Pw2] {
        let mut integ = Integrator::new(Options::new(method).with_h0(0.1)).unwrap();
        let mut x = [1.0, 1.0];
        let err = integ
            .integrate(&mut NanAfter, 0.0, &mut x, 1.0, &mut ())
            .unwrap_err();
        let Error::NonFinite { t, index, quantity } = err else {
            panic!("{method:?}: {err:?}");
        };
        assert_eq!((index, quantity), (1, Quantity::Derivative));
        assert!((t - 0.5).abs() < 1e-12, "{method:?}: t = {t}");
        assert_eq!(err.index(), Some(1));
    }
    // In the fixed-step mode at once.
    let mut integ = Integrator::new(Options::fixed(Method::Rodas4, 0.3)).unwrap();
    let mut x = [1.0, 1.0];
    let err = integ
        .integrate(&mut NanAfter, 0.0, &mut x, 1.0, &mut ())
        .unwrap_err();
    assert!(matches!(err, Error::NonFinite { index: 1, .. }), "{err:?}");
}

/// x' = diag(λ)·x with λ = 4, 8, 16, 32, 64: with Rodas4 (γ = 1/4) and
/// h = 1, 1/2, 1/4, … the iteration matrix 4/h·I − J is exactly singular.
struct Resonant<const N: usize>;

impl<const N: usize> System<N> for Resonant<N> {
    fn rhs(&self, _t: f64, x: &[f64; N], dx: &mut [f64; N]) {
        for i in 0..N {
            dx[i] = 4.0 * (1u32 << i) as f64 * x[i];
        }
    }
    fn jacobian(&self, _t: f64, _x: &[f64; N], j: &mut [[f64; N]; N]) {
        *j = [[0.0; N]; N];
        for (i, row) in j.iter_mut().enumerate() {
            row[i] = 4.0 * (1u32 << i) as f64;
        }
    }
}

#[test]
fn singular_iteration_matrix() {
    let opts = Options::new(Method::Rodas4).with_h0(1.0);
    let mut integ = Integrator::new(opts).unwrap();
    let mut x = [1e-3; 5];
    let err = integ
        .integrate(&mut Resonant::<5>, 0.0, &mut x, 10.0, &mut ())
        .unwrap_err();
    // Five singular matrices in a row (h = 1, 1/2, 1/4, 1/8, 1/16); the last
    // one has its zero pivot in column 4.
    assert_eq!(
        err,
        Error::Singular {
            t: 0.0,
            h: 0.0625,
            index: 4
        }
    );
    assert_eq!(integ.stats().singular, 5);
    let msg = err.to_string();
    assert!(
        msg.contains("singular iteration matrix at t = 0e0"),
        "{msg}"
    );
    assert!(msg.contains("zero pivot in column 4"), "{msg}");
    // Two singular matrices are survived by halving h.
    let mut integ2 = Integrator::new(Options::new(Method::Rodas4).with_h0(1.0)).unwrap();
    let mut x = [1e-3; 2];
    let stats = integ2
        .integrate(&mut Resonant::<2>, 0.0, &mut x, 1.0, &mut ())
        .unwrap();
    assert_eq!(stats.singular, 2);
    // The fixed-step mode does not retry.
    let mut integ = Integrator::new(Options::fixed(Method::Rodas4, 1.0)).unwrap();
    let mut x = [1e-3; 2];
    let err = integ
        .integrate(&mut Resonant::<2>, 0.0, &mut x, 1.0, &mut ())
        .unwrap_err();
    assert!(matches!(err, Error::Singular { index: 0, .. }), "{err:?}");
    let err = integ
        .step_fixed(&Resonant::<2>, 0.0, &mut x, 1.0)
        .unwrap_err();
    assert!(matches!(err, Error::Singular { index: 0, .. }), "{err:?}");
}

#[test]
fn too_many_steps() {
    let opts = Options::new(Method::Rodas4)
        .with_tol(1e-8, 1e-8)
        .with_max_steps(10);
    let mut integ = Integrator::new(opts).unwrap();
    let mut x = [1.0];
    let err = integ
        .integrate(&mut BlowUp, 0.0, &mut x, 0.9, &mut ())
        .unwrap_err();
    let Error::TooManySteps { t, max_steps } = err else {
        panic!("{err:?}");
    };
    assert_eq!(max_steps, 10);
    assert!(t > 0.0 && t < 0.9);
    assert_eq!(integ.stats().steps, 10);
    assert!(err.to_string().contains("more than 10 steps"));
}

#[test]
fn invalid_tolerances() {
    let bad = |tol: Tolerance<3>| {
        Integrator::new(Options {
            tol,
            ..Options::new(Method::Rodas4)
        })
        .unwrap_err()
    };
    assert_eq!(
        bad(Tolerance::scalar(-1e-6, 1e-6)),
        Error::InvalidTolerance {
            index: 0,
            rtol: -1e-6,
            atol: 1e-6
        }
    );
    assert!(matches!(
        bad(Tolerance::scalar(1e-6, 0.0)),
        Error::InvalidTolerance { index: 0, .. }
    ));
    let err = bad(Tolerance::PerComponent {
        rtol: [1e-6; 3],
        atol: [1e-6, 1e-6, f64::NAN],
    });
    assert!(
        matches!(err, Error::InvalidTolerance { index: 2, .. }),
        "{err:?}"
    );
    let msg = err.to_string();
    assert!(
        msg.contains("component 2") && msg.contains("atol = NaN"),
        "{msg}"
    );
}

#[test]
fn invalid_arguments() {
    let bad_opt = |o: Options<1>| Integrator::new(o).unwrap_err();
    let e = bad_opt(Options::new(Method::Rodas4).with_h0(-1.0));
    assert!(
        matches!(
            e,
            Error::InvalidArgument {
                name: "Options::h0",
                ..
            }
        ),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "invalid argument Options::h0 = -1e0: must be finite and > 0"
    );
    let e = bad_opt(Options::fixed(Method::Rodas4, 0.0));
    assert!(matches!(
        e,
        Error::InvalidArgument {
            name: "Options::fixed_step",
            ..
        }
    ));
    let e = bad_opt(Options::new(Method::Rodas4).with_max_steps(0));
    assert!(matches!(
        e,
        Error::InvalidArgument {
            name: "Options::max_steps",
            ..
        }
    ));
    let e = bad_opt(Options {
        fac_max: 0.5,
        ..Options::new(Method::Rodas4)
    });
    assert!(matches!(
        e,
        Error::InvalidArgument {
            name: "Options::fac_max",
            ..
        }
    ));

    let mut integ = Integrator::new(Options::<1>::new(Method::Rodas4)).unwrap();
    let mut x = [1.0];
    let e = integ
        .integrate(&mut BlowUp, 1.0, &mut x, 0.5, &mut ())
        .unwrap_err();
    assert!(
        matches!(e, Error::InvalidArgument { name: "t_end", .. }),
        "{e:?}"
    );
    assert!(
        e.to_string()
            .contains("t_end = 5e-1: must be finite and >= t0")
    );
    let e = integ
        .integrate(&mut BlowUp, f64::NAN, &mut x, 0.5, &mut ())
        .unwrap_err();
    assert!(matches!(e, Error::InvalidArgument { name: "t0", .. }));
    let mut ctl = ControlEvery::new(0.0, |_t: f64, _x: &[f64; 1], _s: &mut BlowUp| {});
    let e = integ
        .integrate(&mut BlowUp, 0.0, &mut x, 0.5, &mut ctl)
        .unwrap_err();
    assert!(matches!(
        e,
        Error::InvalidArgument {
            name: "Observer::control_period",
            ..
        }
    ));
    let e = integ
        .step_fixed(&BlowUp, 0.0, &mut x, f64::NAN)
        .unwrap_err();
    assert!(matches!(e, Error::InvalidArgument { name: "h", .. }));
    // None of these touched the state.
    assert_eq!(x, [1.0]);
}
