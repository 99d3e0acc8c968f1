//! The run-time-dimension front end `DynIntegrator` against the
//! const-generic `Integrator<N>`: on the stiff test problems (HIRES, ROBER,
//! VDPOL, POLLU) and a non-autonomous one, for all three methods, adaptive
//! (scalar and per-component tolerances, both controllers, h0 given or
//! estimated), fixed-step, single steps, with dense-output samples, a
//! control callback that changes the system, tstops and breakpoints, and on
//! error paths, both give bit-for-bit the same states, samples, step ends,
//! `Stats`, proposed step size and errors. Plus the length-mismatch errors
//! of the run-time front end.
//!
//! Needs the `alloc` feature (see `[[test]]` in Cargo.toml); the workspace
//! enables it through the facade crate.

mod problems;

use orrery_runtime::{
    Controller, DynIntegrator, DynObserver, DynOptions, DynSystem, Error, Integrator, Method,
    Observer, Options, Quantity, SampleEvery, Stats, System,
};
use problems::{Hires, Manufactured, Pollu, Rober, Vdpol};

const METHODS: [Method; 3] = [Method::Rodas4, Method::Rodas5P, Method::Ros34Pw2];

/// A test problem with a gain on f (which the control callback changes; at
/// 1 it is exact) and breakpoints.
#[derive(Clone)]
struct Scaled<P> {
    p: P,
    gain: f64,
    breaks: Vec<f64>,
}

impl<P> Scaled<P> {
    fn new(p: P) -> Self {
        Scaled {
            p,
            gain: 1.0,
            breaks: Vec::new(),
        }
    }
}

impl<P: System<N>, const N: usize> System<N> for Scaled<P> {
    fn rhs(&self, t: f64, x: &[f64; N], dx: &mut [f64; N]) {
        self.p.rhs(t, x, dx);
        dx.iter_mut().for_each(|v| *v *= self.gain);
    }
    fn jacobian(&self, t: f64, x: &[f64; N], jac: &mut [[f64; N]; N]) {
        self.p.jacobian(t, x, jac);
        jac.iter_mut().flatten().for_each(|v| *v *= self.gain);
    }
    fn dfdt(&self, t: f64, x: &[f64; N], ft: &mut [f64; N]) {
        self.p.dfdt(t, x, ft);
        ft.iter_mut().for_each(|v| *v *= self.gain);
    }
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.breaks.iter().copied().find(|&b| b > t)
    }
}

/// A `System<N>` seen as a `DynSystem` (copying through arrays, as a
/// run-time model would use its own storage).
struct AsDyn<S, const N: usize>(S);

impl<S: System<N>, const N: usize> DynSystem for AsDyn<S, N> {
    fn dim(&self) -> usize {
        N
    }
    fn rhs(&self, t: f64, x: &[f64], dx: &mut [f64]) {
        self.0.rhs(t, x.try_into().unwrap(), dx.try_into().unwrap());
    }
    fn jacobian(&self, t: f64, x: &[f64], jac: &mut [f64]) {
        let mut j = [[f64::NAN; N]; N];
        self.0.jacobian(t, x.try_into().unwrap(), &mut j);
        jac.copy_from_slice(j.as_flattened());
    }
    fn dfdt(&self, t: f64, x: &[f64], ft: &mut [f64]) {
        self.0
            .dfdt(t, x.try_into().unwrap(), ft.try_into().unwrap());
    }
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.0.next_breakpoint(t)
    }
}

/// What the observer asks for.
#[derive(Clone, Default)]
struct ObsCfg {
    sample_dt: Option<f64>,
    control_period: Option<f64>,
    tstops: Vec<f64>,
}

/// Records samples, step ends and control calls (as bits); the control
/// callback sets the gain from the call count.
struct Rec {
    cfg: ObsCfg,
    samples: Vec<(u64, Vec<u64>)>,
    steps: Vec<(u64, Vec<u64>)>,
    controls: usize,
}

impl Rec {
    fn new(cfg: &ObsCfg) -> Self {
        Rec {
            cfg: cfg.clone(),
            samples: Vec::new(),
            steps: Vec::new(),
            controls: 0,
        }
    }
    fn sample_time(&self, t0: f64, k: usize) -> Option<f64> {
        self.cfg.sample_dt.map(|dt| t0 + k as f64 * dt)
    }
    fn next_stop(&self, t: f64) -> Option<f64> {
        self.cfg.tstops.iter().copied().find(|&s| s > t)
    }
    fn gain(&mut self) -> f64 {
        self.controls += 1;
        1.0 + 1e-3 * (self.controls % 3) as f64
    }
}

fn bits(t: f64, x: &[f64]) -> (u64, Vec<u64>) {
    (t.to_bits(), x.iter().map(|v| v.to_bits()).collect())
}

impl<P, const N: usize> Observer<Scaled<P>, N> for Rec {
    fn sample_time(&self, t0: f64, k: usize) -> Option<f64> {
        Rec::sample_time(self, t0, k)
    }
    fn on_sample(&mut self, t: f64, x: &[f64; N]) {
        self.samples.push(bits(t, x));
    }
    fn control_period(&self) -> Option<f64> {
        self.cfg.control_period
    }
    fn on_control(&mut self, _t: f64, _x: &[f64; N], sys: &mut Scaled<P>) {
        sys.gain = self.gain();
    }
    fn next_stop(&self, t: f64) -> Option<f64> {
        Rec::next_stop(self, t)
    }
    fn on_step(&mut self, t: f64, x: &[f64; N]) {
        self.steps.push(bits(t, x));
    }
}

impl<P, const N: usize> DynObserver<AsDyn<Scaled<P>, N>> for Rec {
    fn sample_time(&self, t0: f64, k: usize) -> Option<f64> {
        Rec::sample_time(self, t0, k)
    }
    fn on_sample(&mut self, t: f64, x: &[f64]) {
        self.samples.push(bits(t, x));
    }
    fn control_period(&self) -> Option<f64> {
        self.cfg.control_period
    }
    fn on_control(&mut self, _t: f64, _x: &[f64], sys: &mut AsDyn<Scaled<P>, N>) {
        sys.0.gain = self.gain();
    }
    fn next_stop(&self, t: f64) -> Option<f64> {
        Rec::next_stop(self, t)
    }
    fn on_step(&mut self, t: f64, x: &[f64]) {
        self.steps.push(bits(t, x));
    }
}

/// The options of one run, for both front ends.
#[derive(Clone)]
struct Spec {
    method: Method,
    controller: Controller,
    rtol: Vec<f64>,
    atol: Vec<f64>,
    /// Scalar tolerances (rtol[0], atol[0]) or per component.
    per_component: bool,
    h0: Option<f64>,
    hmax: Option<f64>,
    fixed: Option<f64>,
    max_steps: usize,
}

impl Spec {
    fn scalar(method: Method, rtol: f64, atol: f64) -> Self {
        Spec {
            method,
            controller: Controller::Hairer,
            rtol: vec![rtol],
            atol: vec![atol],
            per_component: false,
            h0: Some(rtol),
            hmax: None,
            fixed: None,
            max_steps: 100_000,
        }
    }

    fn to_const<const N: usize>(&self) -> Options<N> {
        let mut o = match self.fixed {
            Some(h) => Options::fixed(self.method, h),
            None => Options::new(self.method),
        };
        o = if self.per_component {
            o.with_tol_per_component(
                self.rtol.clone().try_into().unwrap(),
                self.atol.clone().try_into().unwrap(),
            )
        } else {
            o.with_tol(self.rtol[0], self.atol[0])
        };
        o.controller = self.controller;
        o.h0 = self.h0;
        o.hmax = self.hmax;
        o.with_max_steps(self.max_steps)
    }

    fn to_dyn(&self) -> DynOptions {
        let mut o = match self.fixed {
            Some(h) => DynOptions::fixed(self.method, h),
            None => DynOptions::new(self.method),
        };
        o = if self.per_component {
            o.with_tol_per_component(self.rtol.clone(), self.atol.clone())
        } else {
            o.with_tol(self.rtol[0], self.atol[0])
        };
        o = o
            .with_controller(self.controller)
            .with_max_steps(self.max_steps);
        if let Some(h0) = self.h0 {
            o = o.with_h0(h0);
        }
        if let Some(hmax) = self.hmax {
            o = o.with_hmax(hmax);
        }
        o
    }
}

/// Runs both front ends on the same problem, options and observer and
/// asserts they agree bit for bit; returns the (common) result.
fn both<P: System<N> + Clone, const N: usize>(
    label: &str,
    sys: Scaled<P>,
    y0: [f64; N],
    t_end: f64,
    spec: &Spec,
    cfg: &ObsCfg,
) -> Result<Stats, Error> {
    let mut cs = sys.clone();
    let mut ci = Integrator::new(spec.to_const::<N>()).unwrap();
    let mut cx = y0;
    let mut co = Rec::new(cfg);
    let cr = ci.integrate(&mut cs, 0.0, &mut cx, t_end, &mut co);

    let mut ds = AsDyn::<_, N>(sys);
    let mut di = DynIntegrator::new(spec.to_dyn()).unwrap();
    let mut dx = y0.to_vec();
    let mut dobs = Rec::new(cfg);
    let dr = di.integrate(&mut ds, 0.0, &mut dx, t_end, &mut dobs);

    assert_eq!(cr, dr, "{label}: results");
    assert_eq!(ci.stats(), di.stats(), "{label}: stats");
    assert_eq!(bits(0.0, &cx), bits(0.0, &dx), "{label}: final state");
    assert_eq!(
        ci.next_step_size().map(f64::to_bits),
        di.next_step_size().map(f64::to_bits),
        "{label}: next step size"
    );
    assert_eq!(co.samples, dobs.samples, "{label}: samples");
    assert_eq!(co.steps, dobs.steps, "{label}: step ends");
    assert_eq!(co.controls, dobs.controls, "{label}: control calls");
    assert_eq!(cs.gain.to_bits(), ds.0.gain.to_bits(), "{label}: gain");
    // The runs are not trivial: every accepted step was observed.
    if let Ok(stats) = cr {
        assert!(stats.accepted > 0, "{label}");
        assert_eq!(co.steps.len(), stats.accepted, "{label}");
        if cfg.sample_dt.is_some() {
            assert!(co.samples.len() > 10, "{label}: {}", co.samples.len());
        }
        if cfg.control_period.is_some() {
            assert!(co.controls >= 3, "{label}: {}", co.controls);
        }
    }
    cr
}

/// Per-component tolerances around (rtol, atol), different in every
/// component.
fn per_component(method: Method, rtol: f64, atol: f64, n: usize) -> Spec {
    let mut s = Spec::scalar(method, rtol, atol);
    s.rtol = (0..n).map(|i| rtol * (1.0 + 0.3 * i as f64)).collect();
    s.atol = (0..n).map(|i| atol * (1.0 + 0.7 * i as f64)).collect();
    s.per_component = true;
    s
}

/// All scenarios for one problem.
fn scenarios<P: System<N> + Clone, const N: usize>(
    name: &str,
    p: P,
    y0: [f64; N],
    t_end: f64,
    atol_factor: f64,
    fixed: (f64, f64),
) {
    let plain = ObsCfg::default();
    for method in METHODS {
        let label = |what: &str| format!("{name} {method:?} {what}");
        for rtol in [1e-4, 1e-7, 1e-10] {
            // As in rodas_counts: scalar tolerances, h0 = rtol.
            let spec = Spec::scalar(method, rtol, atol_factor * rtol);
            let s = both(
                &label(&format!("scalar {rtol:e}")),
                Scaled::new(p.clone()),
                y0,
                t_end,
                &spec,
                &plain,
            );
            assert!(s.is_ok(), "{s:?}");
        }
        // Per-component tolerances, h0 estimated, PI controller, hmax.
        let mut spec = per_component(method, 1e-6, atol_factor * 1e-6, N);
        spec.h0 = None;
        spec.controller = Controller::Pi;
        spec.hmax = Some(t_end / 3.0);
        let s = both(
            &label("per-component PI"),
            Scaled::new(p.clone()),
            y0,
            t_end,
            &spec,
            &plain,
        );
        assert!(s.is_ok(), "{s:?}");
        // Samples, a control callback that changes f, tstops, breakpoints.
        let mut sys = Scaled::new(p.clone());
        sys.breaks = vec![t_end / 5.0, t_end / 2.5, t_end / 1.7];
        let cfg = ObsCfg {
            sample_dt: Some(t_end / 40.0),
            control_period: Some(t_end / 7.0),
            tstops: vec![t_end / 3.0, t_end / core::f64::consts::SQRT_2],
        };
        let spec = Spec::scalar(method, 1e-6, atol_factor * 1e-6);
        let s = both(&label("observed"), sys.clone(), y0, t_end, &spec, &cfg);
        assert!(s.is_ok(), "{s:?}");
        // The same in fixed-step mode over a shorter interval.
        let (tf, hf) = fixed;
        let mut spec = Spec::scalar(method, 1e-6, atol_factor * 1e-6);
        spec.fixed = Some(hf);
        let cfg = ObsCfg {
            sample_dt: Some(tf / 40.0),
            control_period: Some(tf / 7.0),
            tstops: vec![tf / 3.0],
        };
        let mut sys = Scaled::new(p.clone());
        sys.breaks = vec![tf / 5.0];
        let s = both(&label("fixed observed"), sys, y0, tf, &spec, &cfg);
        assert!(s.is_ok(), "{s:?}");
        let s = both(
            &label("fixed"),
            Scaled::new(p.clone()),
            y0,
            tf,
            &spec,
            &plain,
        );
        assert!(s.is_ok(), "{s:?}");
        // A step budget that runs out: the same error at the same state.
        let mut spec = Spec::scalar(method, 1e-8, atol_factor * 1e-8);
        spec.max_steps = 7;
        let s = both(
            &label("too many steps"),
            Scaled::new(p.clone()),
            y0,
            t_end,
            &spec,
            &plain,
        );
        assert!(
            matches!(s, Err(Error::TooManySteps { max_steps: 7, .. })),
            "{s:?}"
        );

        // Single steps: the same error estimates and states.
        let mut ci =
            Integrator::new(per_component(method, 1e-6, atol_factor * 1e-6, N).to_const::<N>())
                .unwrap();
        let mut di =
            DynIntegrator::new(per_component(method, 1e-6, atol_factor * 1e-6, N).to_dyn())
                .unwrap();
        let (mut cx, mut dx) = (y0, y0.to_vec());
        let ds = AsDyn::<_, N>(p.clone());
        for k in 0..25 {
            let t = k as f64 * hf;
            let ce = ci.step_fixed(&p, t, &mut cx, hf).unwrap();
            let de = di.step_fixed(&ds, t, &mut dx, hf).unwrap();
            assert_eq!(
                ce.to_bits(),
                de.to_bits(),
                "{}: step {k}",
                label("step_fixed")
            );
            assert_eq!(
                bits(t, &cx),
                bits(t, &dx),
                "{}: step {k}",
                label("step_fixed")
            );
        }
        assert_eq!(ci.stats(), di.stats());
        assert_eq!(ci.stats().accepted, 25);
    }
}

#[test]
fn hires_bit_for_bit() {
    scenarios("HIRES", Hires, Hires::Y0, Hires::T_END, 1.0, (5.0, 0.01));
}

#[test]
fn rober_bit_for_bit() {
    scenarios("ROBER", Rober, Rober::Y0, Rober::T_END, 1e-4, (0.1, 1e-4));
}

#[test]
fn vdpol_bit_for_bit() {
    scenarios("VDPOL", Vdpol, Vdpol::Y0, Vdpol::T_END, 1.0, (0.5, 1e-3));
}

#[test]
fn pollu_bit_for_bit() {
    scenarios("POLLU", Pollu, Pollu::Y0, Pollu::T_END, 1.0, (1.0, 1e-3));
}

#[test]
fn non_autonomous_bit_for_bit() {
    // ∂f/∂t enters every stage.
    let p = Manufactured { drop_dfdt: false };
    scenarios(
        "Manufactured",
        p,
        Manufactured::exact(0.0),
        3.0,
        1.0,
        (3.0, 0.05),
    );
}

/// x' = x², x(0) = 1: blows up at t = 1.
#[derive(Clone)]
struct BlowUp;

impl System<1> for BlowUp {
    fn rhs(&self, _t: f64, x: &[f64; 1], dx: &mut [f64; 1]) {
        dx[0] = x[0] * x[0];
    }
    fn jacobian(&self, _t: f64, x: &[f64; 1], j: &mut [[f64; 1]; 1]) {
        j[0][0] = 2.0 * x[0];
    }
}

/// f is NaN in component 1 after t = 0.5.
#[derive(Clone)]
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
fn error_paths_bit_for_bit() {
    let plain = ObsCfg::default();
    for method in METHODS {
        let mut spec = Spec::scalar(method, 1e-8, 1e-8);
        spec.h0 = None;
        let r = both("BlowUp", Scaled::new(BlowUp), [1.0], 2.0, &spec, &plain);
        assert!(
            matches!(
                r,
                Err(Error::StepSizeTooSmall { .. } | Error::NonFinite { .. })
            ),
            "{r:?}"
        );
        spec.h0 = Some(0.1);
        let r = both(
            "NanAfter",
            Scaled::new(NanAfter),
            [1.0, 1.0],
            1.0,
            &spec,
            &plain,
        );
        assert!(
            matches!(
                r,
                Err(Error::NonFinite {
                    index: 1,
                    quantity: Quantity::Derivative,
                    ..
                })
            ),
            "{r:?}"
        );
        let r = both(
            "bad t_end",
            Scaled::new(Vdpol),
            Vdpol::Y0,
            -1.0,
            &spec,
            &plain,
        );
        assert!(
            matches!(r, Err(Error::InvalidArgument { name: "t_end", .. })),
            "{r:?}"
        );
    }
}

/// A system of any dimension: x' = −(i + 1)·x (decoupled decay).
struct Decay(usize);

impl DynSystem for Decay {
    fn dim(&self) -> usize {
        self.0
    }
    fn rhs(&self, _t: f64, x: &[f64], dx: &mut [f64]) {
        for (i, (d, v)) in dx.iter_mut().zip(x).enumerate() {
            *d = -((i + 1) as f64) * v;
        }
    }
    fn jacobian(&self, _t: f64, _x: &[f64], jac: &mut [f64]) {
        let n = self.0;
        jac.fill(0.0);
        for i in 0..n {
            jac[i * n + i] = -((i + 1) as f64);
        }
    }
}

#[test]
fn a_wrong_state_length_is_an_error() {
    let mut integ = DynIntegrator::new(DynOptions::new(Method::Rodas4)).unwrap();
    let mut x = vec![1.0; 3];
    let err = integ
        .integrate(&mut Decay(4), 0.0, &mut x, 1.0, &mut ())
        .unwrap_err();
    assert_eq!(
        err,
        Error::DimensionMismatch {
            name: "x",
            expected: 4,
            found: 3
        }
    );
    assert_eq!(
        err.to_string(),
        "x has length 3, but the system's dimension is 4"
    );
    assert_eq!(integ.stats(), Stats::default());
    assert_eq!(x, vec![1.0; 3], "x untouched");
    let err = integ.step_fixed(&Decay(2), 0.0, &mut x, 0.1).unwrap_err();
    assert_eq!(
        err,
        Error::DimensionMismatch {
            name: "x",
            expected: 2,
            found: 3
        }
    );
    // The integrator is still usable with the right length.
    let stats = integ
        .integrate(&mut Decay(3), 0.0, &mut x, 1.0, &mut ())
        .unwrap();
    assert!(stats.accepted > 0);
    for (i, v) in x.iter().enumerate() {
        let exact = (-((i + 1) as f64)).exp();
        assert!(
            (v - exact).abs() < 1e-5 * exact.max(1e-3),
            "{i}: {v} vs {exact}"
        );
    }
}

#[test]
fn a_wrong_tolerance_length_is_an_error() {
    let opts =
        DynOptions::new(Method::Rodas5P).with_tol_per_component(vec![1e-6; 3], vec![1e-6; 3]);
    let mut integ = DynIntegrator::new(opts).unwrap();
    let mut x = vec![1.0; 5];
    let err = integ
        .integrate(&mut Decay(5), 0.0, &mut x, 1.0, &mut ())
        .unwrap_err();
    assert_eq!(
        err,
        Error::DimensionMismatch {
            name: "DynOptions::rtol",
            expected: 5,
            found: 3
        }
    );
    assert!(err.to_string().contains("DynOptions::rtol has length 3"));
    let err = integ.step_fixed(&Decay(5), 0.0, &mut x, 0.1).unwrap_err();
    assert!(
        matches!(
            err,
            Error::DimensionMismatch {
                expected: 5,
                found: 3,
                ..
            }
        ),
        "{err:?}"
    );
    // With three components it runs.
    let mut x = vec![1.0; 3];
    assert!(
        integ
            .integrate(&mut Decay(3), 0.0, &mut x, 1.0, &mut ())
            .is_ok()
    );
    // rtol and atol of different lengths are refused up front.
    let err = DynIntegrator::new(
        DynOptions::new(Method::Rodas4).with_tol_per_component(vec![1e-6; 3], vec![1e-6; 2]),
    )
    .unwrap_err();
    assert_eq!(
        err,
        Error::DimensionMismatch {
            name: "DynOptions::atol",
            expected: 3,
            found: 2
        }
    );
}

/// A system whose dimension a control callback changes.
struct Shrinking(usize);

impl DynSystem for Shrinking {
    fn dim(&self) -> usize {
        self.0
    }
    fn rhs(&self, t: f64, x: &[f64], dx: &mut [f64]) {
        Decay(self.0).rhs(t, x, dx);
    }
    fn jacobian(&self, t: f64, x: &[f64], jac: &mut [f64]) {
        Decay(self.0).jacobian(t, x, jac);
    }
}

struct Shrink;

impl DynObserver<Shrinking> for Shrink {
    fn control_period(&self) -> Option<f64> {
        Some(0.25)
    }
    fn on_control(&mut self, t: f64, _x: &[f64], sys: &mut Shrinking) {
        if t > 0.4 {
            sys.0 = 1;
        }
    }
}

#[test]
fn a_dimension_change_in_a_control_callback_is_an_error() {
    let mut integ = DynIntegrator::new(DynOptions::new(Method::Rodas4)).unwrap();
    let mut x = vec![1.0; 2];
    let err = integ
        .integrate(&mut Shrinking(2), 0.0, &mut x, 1.0, &mut Shrink)
        .unwrap_err();
    assert_eq!(
        err,
        Error::DimensionMismatch {
            name: "DynSystem::dim after on_control",
            expected: 2,
            found: 1
        }
    );
}

#[test]
fn options_are_checked_as_for_integrator() {
    // The same errors and messages as `Options`.
    let pairs: [(DynOptions, Options<2>); 4] = [
        (
            DynOptions::new(Method::Rodas4).with_h0(-1.0),
            Options::new(Method::Rodas4).with_h0(-1.0),
        ),
        (
            DynOptions::new(Method::Rodas4).with_tol(1e-6, 0.0),
            Options::new(Method::Rodas4).with_tol(1e-6, 0.0),
        ),
        (
            DynOptions::fixed(Method::Ros34Pw2, f64::NAN),
            Options::fixed(Method::Ros34Pw2, f64::NAN),
        ),
        (
            DynOptions::new(Method::Rodas4).with_tol_per_component(vec![1e-6, -1.0], vec![1e-6; 2]),
            Options::new(Method::Rodas4).with_tol_per_component([1e-6, -1.0], [1e-6; 2]),
        ),
    ];
    for (d, c) in pairs {
        let de = DynIntegrator::new(d).unwrap_err();
        let ce = Integrator::new(c).unwrap_err();
        assert_eq!(de.to_string(), ce.to_string());
        assert!(matches!(
            de,
            Error::InvalidArgument { .. } | Error::InvalidTolerance { .. }
        ));
    }
    let mut integ = DynIntegrator::new(DynOptions::default()).unwrap();
    assert!(
        integ
            .set_options(DynOptions::new(Method::Rodas4).with_hmax(0.0))
            .is_err()
    );
    assert_eq!(
        integ.options(),
        &DynOptions::default(),
        "kept after a refused set"
    );
    let o = DynOptions::new(Method::Rodas5P).with_hmin(1e-9);
    integ.set_options(o.clone()).unwrap();
    assert_eq!(integ.options(), &o);
}

#[test]
fn one_integrator_serves_systems_of_different_dimensions() {
    // The work space is resized at every start; results equal a fresh
    // integrator's, and stats/next_step_size behave as for Integrator<N>.
    let opts = DynOptions::new(Method::Rodas4).with_tol(1e-8, 1e-8);
    let mut shared = DynIntegrator::new(opts.clone()).unwrap();
    for n in [5, 2, 9, 1] {
        let mut x = vec![1.0; n];
        let s = shared
            .integrate(&mut Decay(n), 0.0, &mut x, 2.0, &mut ())
            .unwrap();
        let mut fresh = DynIntegrator::new(opts.clone()).unwrap();
        let mut y = vec![1.0; n];
        let f = fresh
            .integrate(&mut Decay(n), 0.0, &mut y, 2.0, &mut ())
            .unwrap();
        assert_eq!(s, f, "n = {n}");
        assert_eq!(x, y, "n = {n}");
        assert_eq!(shared.next_step_size(), fresh.next_step_size());
        assert!(shared.next_step_size().is_some());
    }
    shared.reset_stats();
    assert_eq!(shared.stats(), Stats::default());
}

#[test]
fn the_library_observers_work_on_slices() {
    // SampleEvery with a slice sink gives the samples of the array version.
    let mut ci = Integrator::new(Options::new(Method::Rodas4)).unwrap();
    let mut di = DynIntegrator::new(DynOptions::new(Method::Rodas4)).unwrap();
    let (mut cs, mut ds) = (Vec::new(), Vec::new());
    let mut x = Vdpol::Y0;
    ci.integrate(
        &mut Vdpol,
        0.0,
        &mut x,
        2.0,
        &mut SampleEvery::new(0.1, |t: f64, x: &[f64; 2]| cs.push(bits(t, x))),
    )
    .unwrap();
    let mut y = Vdpol::Y0.to_vec();
    di.integrate(
        &mut AsDyn::<_, 2>(Vdpol),
        0.0,
        &mut y,
        2.0,
        &mut SampleEvery::new(0.1, |t: f64, x: &[f64]| ds.push(bits(t, x))),
    )
    .unwrap();
    assert_eq!(cs.len(), 21);
    assert_eq!(cs, ds);
}
