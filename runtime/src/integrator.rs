//! The const-generic front end of the Rosenbrock integrator: for systems
//! whose dimension N is a compile-time constant (generated models).
//!
//! The algorithm itself (stages, `rodas.f`'s step-size control, dense
//! output, stops, control callbacks, fixed-step mode) is in
//! [`crate::rosenbrock`], written once over slices and shared with the
//! run-time-dimension front end `DynIntegrator`.
//! `Integrator<N>` owns its work space as arrays (no heap, no allocator:
//! what firmware needs) and lends them to the core; its systems and
//! observers take `[f64; N]` arrays and are adapted to the core's slices
//! here, at no cost beyond a length check per call.

use crate::error::Error;
use crate::observer::{DynObserver, Observer};
use crate::options::Options;
use crate::rosenbrock::{Core, Fixed, Problem, Storage, Work};
use crate::system::System;
use crate::tableau::MAX_STAGES;

/// Counters of an integration.
///
/// Every rejected step is in `steps` and `rejected`; `rodas.f`'s NREJCT
/// leaves out the rejections before the first accepted step, see
/// [`Stats::rodas_nrejct`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Steps computed (accepted + rejected; `rodas.f`'s NSTEP). A singular
    /// iteration matrix is no step.
    pub steps: usize,
    /// Accepted steps (NACCPT).
    pub accepted: usize,
    /// Rejected steps, all of them (= steps − accepted).
    pub rejected: usize,
    /// The rejected steps that came before the first accepted step of an
    /// integration segment (between two stops).
    pub rejected_before_first_accept: usize,
    /// Evaluations of f (NFCN): one with every Jacobian plus s − 1 per
    /// step for an s-stage method, plus those for the initial-step estimate
    /// and Hermite dense output (ROS34PW2), which later steps reuse.
    pub f_evals: usize,
    /// Evaluations of the Jacobian (NJAC); ∂f/∂t is evaluated with each.
    pub jac_evals: usize,
    /// Successful LU decompositions (NDEC).
    pub lu_decomps: usize,
    /// Singular iteration matrices met (each halved h).
    pub singular: usize,
    /// Factorizations along the system's static sparse plan
    /// ([`System::lu_plan`]) that were not accurate enough (a zero pivot,
    /// or a first solve whose backward error exceeded
    /// [`MAX_BACKWARD_ERROR`](crate::sparse::MAX_BACKWARD_ERROR)), so the
    /// dense pivoted LU factored the matrix again (counted once in
    /// `lu_decomps`).
    pub sparse_fallbacks: usize,
}

impl Stats {
    /// Rejected steps counted as `rodas.f` counts NREJCT (only after the
    /// first accepted step).
    pub fn rodas_nrejct(&self) -> usize {
        self.rejected - self.rejected_before_first_accept
    }
}

/// A Rosenbrock integrator for systems of dimension `N`.
///
/// It owns all its work space (a few N×N arrays and N-vectors, on the stack
/// or wherever the integrator lives); nothing allocates. Create it once with
/// [`Integrator::new`] and call [`integrate`](Self::integrate) (adaptive or
/// fixed-step, to t_end, with stops, samples and control callbacks) or
/// [`step_fixed`](Self::step_fixed) (one step, for firmware loops).
///
/// The algorithm is the shared core of [`crate::rosenbrock`]; for a system
/// whose dimension is known only at run time use `DynIntegrator` (feature
/// `alloc`), which gives bit-for-bit the same results.
#[derive(Clone, Debug)]
pub struct Integrator<const N: usize> {
    opts: Options<N>,
    rtol: [f64; N],
    atol: [f64; N],
    stats: Stats,
    h_next: Option<f64>,
    work: ConstWork<N>,
}

impl<const N: usize> Integrator<N> {
    /// An integrator with the given options (checked).
    pub fn new(opts: Options<N>) -> Result<Self, Error> {
        opts.validate()?;
        let (rtol, atol) = opts.tol.expand();
        Ok(Integrator {
            opts,
            rtol,
            atol,
            stats: Stats::default(),
            h_next: None,
            work: ConstWork {
                jac: [[0.0; N]; N],
                lu: [[0.0; N]; N],
                piv: [0; N],
                f0: [0.0; N],
                ft: [0.0; N],
                u: [[0.0; N]; MAX_STAGES],
                ynew: [0.0; N],
                tmp: [0.0; N],
                rhs: [0.0; N],
                y0: [0.0; N],
                dense: [[0.0; N]; 3],
            },
        })
    }

    /// The options.
    pub fn options(&self) -> &Options<N> {
        &self.opts
    }

    /// Replaces the options (checked).
    pub fn set_options(&mut self, opts: Options<N>) -> Result<(), Error> {
        opts.validate()?;
        let (rtol, atol) = opts.tol.expand();
        self.opts = opts;
        self.rtol = rtol;
        self.atol = atol;
        Ok(())
    }

    /// Counters since the start of the last [`integrate`](Self::integrate)
    /// (also after it failed), plus those of any [`step_fixed`](Self::step_fixed)
    /// calls since.
    pub fn stats(&self) -> Stats {
        self.stats
    }

    /// Sets the counters to zero.
    pub fn reset_stats(&mut self) {
        self.stats = Stats::default();
    }

    /// The step size the controller proposed at the end of the last
    /// adaptive [`integrate`](Self::integrate) (`rodas.f`'s returned H): a
    /// good `h0` to continue from there.
    pub fn next_step_size(&self) -> Option<f64> {
        self.h_next
    }

    /// Integrates `sys` from (t0, x) to t_end; on return `x` holds x(t_end).
    ///
    /// Steps end exactly on every stop: `t_end`, each
    /// [`System::next_breakpoint`], each [`Observer::next_stop`] and each
    /// control time t0 + k·[`Observer::control_period`]. Between two stops
    /// the integration runs exactly as one call of Hairer's `rodas.f` with
    /// `IWORK(2) = 1` would (same stages, error norm, controller, rejection
    /// and stretching rules), starting with the step size proposed at the
    /// previous stop. Samples requested by the observer come from the dense
    /// output. With [`Options::fixed_step`] the steps between two stops are
    /// uniform, at most the given h, without error control.
    ///
    /// Forward integration only (t_end ≥ t0). On an error `x` holds the last
    /// accepted state and [`stats`](Self::stats) the counters so far.
    pub fn integrate<S: System<N>, O: Observer<S, N>>(
        &mut self,
        sys: &mut S,
        t0: f64,
        x: &mut [f64; N],
        t_end: f64,
        obs: &mut O,
    ) -> Result<Stats, Error> {
        let mut sys = ConstSys::<_, N>(sys);
        let mut core = self.core();
        let result = core.integrate(&mut sys, t0, x, t_end, &mut ConstObs(obs));
        self.stats = core.stats;
        result
    }

    /// One step of size h from (t, x) without error control; on success `x`
    /// holds the new state and the result is the step's error estimate
    /// (`rodas.f`'s weighted RMS norm with the options' tolerances; ≤ 1
    /// means the adaptive mode would have accepted the step).
    ///
    /// Costs one f, one Jacobian, one ∂f/∂t, one LU and s − 1 further f
    /// evaluations. Breakpoints are the caller's business here.
    pub fn step_fixed<S: System<N>>(
        &mut self,
        sys: &S,
        t: f64,
        x: &mut [f64; N],
        h: f64,
    ) -> Result<f64, Error> {
        let mut core = self.core();
        let result = core.step_fixed(&ConstSys::<_, N>(sys), t, x, h);
        self.stats = core.stats;
        result
    }

    /// The shared core over this integrator's settings and arrays.
    fn core(&mut self) -> Core<'_, Fixed<N>, ConstWork<N>> {
        Core {
            dim: Fixed::<N>,
            set: self.opts.settings(&self.rtol, &self.atol),
            w: &mut self.work,
            stats: self.stats,
            h_next: &mut self.h_next,
            f0_valid: false,
        }
    }
}

/// The N-vector behind a slice of the core. The core hands an
/// `Integrator<N>`'s system and observer only slices of length N (the
/// user's `[f64; N]` or the integrator's own arrays), so this never fails.
#[inline(always)]
fn arr<const N: usize>(x: &[f64]) -> &[f64; N] {
    x.try_into()
        .expect("the core passes N-vectors to an Integrator<N>")
}

/// Mutable [`arr`].
#[inline(always)]
fn arr_mut<const N: usize>(x: &mut [f64]) -> &mut [f64; N] {
    x.try_into()
        .expect("the core passes N-vectors to an Integrator<N>")
}

/// A `System<N>` seen by the core (`R` is `&S` or `&mut S`).
struct ConstSys<R, const N: usize>(R);

impl<R, const N: usize> Problem for ConstSys<R, N>
where
    R: core::ops::Deref,
    R::Target: System<N>,
{
    type Jac = [[f64; N]; N];
    #[inline(always)]
    fn dim(&self) -> usize {
        N
    }
    #[inline(always)]
    fn rhs(&self, t: f64, x: &[f64], dx: &mut [f64]) {
        self.0.rhs(t, arr(x), arr_mut(dx));
    }
    #[inline(always)]
    fn jacobian(&self, t: f64, x: &[f64], jac: &mut [[f64; N]; N]) {
        self.0.jacobian(t, arr(x), jac);
    }
    #[inline(always)]
    fn jacobian_values(&self, t: f64, x: &[f64], values: &mut [f64]) -> bool {
        self.0.jacobian_values(t, arr(x), values)
    }
    #[inline(always)]
    fn dfdt(&self, t: f64, x: &[f64], ft: &mut [f64]) {
        self.0.dfdt(t, arr(x), arr_mut(ft));
    }
    #[inline(always)]
    fn rhs_jacobian_dfdt(
        &self,
        t: f64,
        x: &[f64],
        dx: &mut [f64],
        values: &mut [f64],
        ft: &mut [f64],
    ) -> bool {
        self.0
            .rhs_jacobian_dfdt(t, arr(x), arr_mut(dx), values, arr_mut(ft))
    }
    #[inline(always)]
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.0.next_breakpoint(t)
    }
    #[inline(always)]
    fn lu_plan(&self) -> Option<crate::sparse::LuPlan<'_>> {
        self.0.lu_plan()
    }
}

/// An `Observer<S, N>` seen by the core.
struct ConstObs<'a, O>(&'a mut O);

impl<S: System<N>, O: Observer<S, N>, const N: usize> DynObserver<ConstSys<&mut S, N>>
    for ConstObs<'_, O>
{
    #[inline(always)]
    fn sample_time(&self, t0: f64, k: usize) -> Option<f64> {
        self.0.sample_time(t0, k)
    }
    #[inline(always)]
    fn on_sample(&mut self, t: f64, x: &[f64]) {
        self.0.on_sample(t, arr(x));
    }
    #[inline(always)]
    fn control_period(&self) -> Option<f64> {
        self.0.control_period()
    }
    #[inline(always)]
    fn on_control(&mut self, t: f64, x: &[f64], sys: &mut ConstSys<&mut S, N>) {
        self.0.on_control(t, arr(x), sys.0);
    }
    #[inline(always)]
    fn next_stop(&self, t: f64) -> Option<f64> {
        self.0.next_stop(t)
    }
    #[inline(always)]
    fn on_step(&mut self, t: f64, x: &[f64]) {
        self.0.on_step(t, arr(x));
    }
}

/// The work space of an `Integrator<N>`: arrays in one struct (see
/// [`Storage`] for why the core borrows them afresh in each function).
#[derive(Clone, Debug)]
struct ConstWork<const N: usize> {
    /// ∂f/∂x at the step start.
    jac: [[f64; N]; N],
    /// LU factors of 1/(hγ)·I − J.
    lu: [[f64; N]; N],
    piv: [usize; N],
    /// f at the step start.
    f0: [f64; N],
    /// ∂f/∂t at the step start.
    ft: [f64; N],
    /// Stage vectors.
    u: [[f64; N]; MAX_STAGES],
    /// The new state of the last attempt.
    ynew: [f64; N],
    /// Scratch vectors.
    tmp: [f64; N],
    rhs: [f64; N],
    /// Dense output of the last accepted step: its start state and the
    /// interpolation vectors.
    y0: [f64; N],
    dense: [[f64; N]; 3],
}

impl<const N: usize> Storage for ConstWork<N> {
    type Jac = [[f64; N]; N];
    #[inline(always)]
    fn parts(&mut self) -> Work<'_, [[f64; N]; N]> {
        Work {
            jac: &mut self.jac,
            lu: self.lu.as_flattened_mut(),
            piv: &mut self.piv,
            f0: &mut self.f0,
            ft: &mut self.ft,
            u: self.u.as_flattened_mut(),
            ynew: &mut self.ynew,
            tmp: &mut self.tmp,
            rhs: &mut self.rhs,
            y0: &mut self.y0,
            dense: self.dense.as_flattened_mut(),
        }
    }
}
