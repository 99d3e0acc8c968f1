//! The Rosenbrock algorithm, written once over slices.
//!
//! Stages, error norm, the step-size controllers (Hairer's `rodas.f` and
//! PI), dense output, stops (breakpoints, tstops, control times), control
//! callbacks, the fixed-step mode, single steps and every error path live
//! here and nowhere else. Two front ends drive it:
//!
//! * [`Integrator<N>`](crate::Integrator) for generated models, whose
//!   dimension is a compile-time constant: it owns its work space as arrays
//!   (no heap, firmware-friendly) and lends them to the core as slices.
//! * `DynIntegrator` (feature `alloc`) for models whose dimension is known
//!   only at run time (a `.gear` file interpreted at run time): it owns
//!   `Vec`s sized to [`DynSystem::dim`] at the start of each integration.
//!
//! Sharing the core is what makes the two bit-for-bit identical: the same
//! operations in the same order (see `tests/dynamic.rs`), so a model gives
//! the same trajectory whichever way it was built.
//!
//! Speed: the core is generic over a `Dim` and a `Storage`. The
//! const-generic front end passes `Fixed<N>`, whose `n()` is the constant
//! N, so after monomorphisation every loop has a compile-time trip count
//! and every slice (re-sliced to `..n` at the top of each function) a
//! known length; and its `Storage` is one struct of arrays, borrowed afresh
//! in each function, so the optimiser sees the buffers at constant,
//! disjoint offsets and vectorises the stage loops as it did when this
//! code worked on arrays. The run-time front end passes `Runtime` and
//! `Vec`s. Measured (valgrind instruction counts of whole integrations,
//! `benches/integrator.rs`, against the array-only code this replaced):
//! HIRES −1 %, ROBER −1 %, VDPOL +3.5 %, POLLU −5 %.
#![allow(clippy::needless_range_loop)]

use crate::error::{Error, Quantity};
use crate::integrator::Stats;
use crate::linalg::{lu_factor, lu_solve};
use crate::math::{abs, is_finite, max, min, pow, sqrt};
use crate::observer::DynObserver;
use crate::options::{Controller, Method};
use crate::sparse::{self, LuPlan};
use crate::system::DynSystem;
use crate::tableau::{Dense, MAX_STAGES, RODAS4, RODAS5P, ROS34PW2, Tableau};

/// Unit roundoff as in `rodas.f` (`WORK(1)` default): a step with
/// 0.1·|h| ≤ |t|·UROUND is too small.
const UROUND: f64 = 1e-16;

/// The dimension n of the system the core integrates.
pub(crate) trait Dim: Copy {
    /// n.
    fn n(self) -> usize;
}

/// A dimension known at compile time (the front end `Integrator<N>`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Fixed<const N: usize>;

impl<const N: usize> Dim for Fixed<N> {
    #[inline(always)]
    fn n(self) -> usize {
        N
    }
}

/// A dimension known at run time (the front end `DynIntegrator`).
#[derive(Clone, Copy, Debug)]
#[cfg_attr(not(feature = "alloc"), allow(dead_code))]
pub(crate) struct Runtime(pub usize);

impl Dim for Runtime {
    #[inline(always)]
    fn n(self) -> usize {
        self.0
    }
}

/// A Jacobian buffer the core can read as a dense row-major n·n slice.
/// The system writes it in its own shape (`[[f64; N]; N]` for a
/// `System<N>`, a flat slice for a `DynSystem`).
///
/// With a sparse plan the same buffer holds J's values instead, in the
/// plan's entry order in its first `entries.len()` slots (`sparse` module).
pub(crate) trait Flat {
    /// The n·n entries, row-major.
    fn flat(&self) -> &[f64];
    /// The same, mutable.
    fn flat_mut(&mut self) -> &mut [f64];
}

impl Flat for [f64] {
    #[inline(always)]
    fn flat(&self) -> &[f64] {
        self
    }
    #[inline(always)]
    fn flat_mut(&mut self) -> &mut [f64] {
        self
    }
}

impl<const N: usize> Flat for [[f64; N]; N] {
    #[inline(always)]
    fn flat(&self) -> &[f64] {
        self.as_flattened()
    }
    #[inline(always)]
    fn flat_mut(&mut self) -> &mut [f64] {
        self.as_flattened_mut()
    }
}

/// What the core asks of a system: [`DynSystem`] with the Jacobian in the
/// system's own buffer type.
pub(crate) trait Problem {
    /// The Jacobian buffer.
    type Jac: ?Sized + Flat;
    /// The dimension.
    fn dim(&self) -> usize;
    /// f(t, x).
    fn rhs(&self, t: f64, x: &[f64], dx: &mut [f64]);
    /// ∂f/∂x.
    fn jacobian(&self, t: f64, x: &[f64], jac: &mut Self::Jac);
    /// ∂f/∂x's values in the plan's entry order; `false` if the system
    /// has no such function.
    fn jacobian_values(&self, t: f64, x: &[f64], values: &mut [f64]) -> bool;
    /// ∂f/∂t.
    fn dfdt(&self, t: f64, x: &[f64], ft: &mut [f64]);
    /// f, J's values and ∂f/∂t at once; `false` if the system cannot.
    fn rhs_jacobian_dfdt(
        &self,
        t: f64,
        x: &[f64],
        dx: &mut [f64],
        values: &mut [f64],
        ft: &mut [f64],
    ) -> bool;
    /// The first breakpoint strictly after t.
    fn next_breakpoint(&self, t: f64) -> Option<f64>;
    /// The sparse LU plan, if any.
    fn lu_plan(&self) -> Option<LuPlan<'_>>;
}

impl<S: DynSystem + ?Sized> Problem for S {
    type Jac = [f64];
    #[inline]
    fn dim(&self) -> usize {
        DynSystem::dim(self)
    }
    #[inline]
    fn rhs(&self, t: f64, x: &[f64], dx: &mut [f64]) {
        DynSystem::rhs(self, t, x, dx)
    }
    #[inline]
    fn jacobian(&self, t: f64, x: &[f64], jac: &mut [f64]) {
        DynSystem::jacobian(self, t, x, jac)
    }
    #[inline]
    fn jacobian_values(&self, t: f64, x: &[f64], values: &mut [f64]) -> bool {
        DynSystem::jacobian_values(self, t, x, values)
    }
    #[inline]
    fn dfdt(&self, t: f64, x: &[f64], ft: &mut [f64]) {
        DynSystem::dfdt(self, t, x, ft)
    }
    #[inline]
    fn rhs_jacobian_dfdt(
        &self,
        t: f64,
        x: &[f64],
        dx: &mut [f64],
        values: &mut [f64],
        ft: &mut [f64],
    ) -> bool {
        DynSystem::rhs_jacobian_dfdt(self, t, x, dx, values, ft)
    }
    #[inline]
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        DynSystem::next_breakpoint(self, t)
    }
    #[inline]
    fn lu_plan(&self) -> Option<LuPlan<'_>> {
        DynSystem::lu_plan(self)
    }
}

/// The options the core reads, independent of how the front end stores
/// its tolerances (already expanded to one pair per component).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Settings<'a> {
    pub method: Method,
    pub controller: Controller,
    pub rtol: &'a [f64],
    pub atol: &'a [f64],
    pub h0: Option<f64>,
    pub hmax: Option<f64>,
    pub hmin: f64,
    pub max_steps: usize,
    pub fixed_step: Option<f64>,
    pub safety: f64,
    pub fac_min: f64,
    pub fac_max: f64,
    pub max_singular: u32,
}

impl Settings<'_> {
    /// Checks every option but the tolerances (the messages name the
    /// `Options` fields, which `DynOptions` shares).
    pub(crate) fn validate(&self) -> Result<(), Error> {
        let bad = |name, value, requirement| {
            Err(Error::InvalidArgument {
                name,
                value,
                requirement,
            })
        };
        if let Some(h0) = self.h0 {
            if !(is_finite(h0) && h0 > 0.0) {
                return bad("Options::h0", h0, "must be finite and > 0");
            }
        }
        if let Some(hmax) = self.hmax {
            if hmax.is_nan() || hmax <= 0.0 {
                return bad("Options::hmax", hmax, "must be > 0");
            }
        }
        if !(is_finite(self.hmin) && self.hmin >= 0.0) {
            return bad("Options::hmin", self.hmin, "must be finite and >= 0");
        }
        if self.max_steps == 0 {
            return bad("Options::max_steps", 0.0, "must be >= 1");
        }
        if let Some(h) = self.fixed_step {
            if !(is_finite(h) && h > 0.0) {
                return bad("Options::fixed_step", h, "must be finite and > 0");
            }
        }
        if !(self.safety > 0.0 && self.safety <= 1.0) {
            return bad("Options::safety", self.safety, "must be in (0, 1]");
        }
        if !(self.fac_min > 0.0 && self.fac_min < 1.0) {
            return bad("Options::fac_min", self.fac_min, "must be in (0, 1)");
        }
        if !(self.fac_max > 1.0 && is_finite(self.fac_max)) {
            return bad("Options::fac_max", self.fac_max, "must be finite and > 1");
        }
        if self.max_singular == 0 {
            return bad("Options::max_singular", 0.0, "must be >= 1");
        }
        Ok(())
    }
}

/// Checks per-component tolerances: finite, rtol ≥ 0, atol > 0; the error
/// names the first bad component.
pub(crate) fn validate_tolerances(rtol: &[f64], atol: &[f64]) -> Result<(), Error> {
    for (i, (&r, &a)) in rtol.iter().zip(atol).enumerate() {
        if !tolerance_ok(r, a) {
            return Err(Error::InvalidTolerance {
                index: i,
                rtol: r,
                atol: a,
            });
        }
    }
    Ok(())
}

/// Whether one tolerance pair is valid.
pub(crate) fn tolerance_ok(rtol: f64, atol: f64) -> bool {
    is_finite(rtol) && is_finite(atol) && rtol >= 0.0 && atol > 0.0
}

/// The work space, lent by a front end: every slice at least as long as
/// stated (the core re-slices to exactly that length).
pub(crate) struct Work<'a, J: ?Sized> {
    /// ∂f/∂x at the step start (n·n).
    pub jac: &'a mut J,
    /// LU factors of 1/(hγ)·I − J (n·n, row-major).
    pub lu: &'a mut [f64],
    /// Pivots (n).
    pub piv: &'a mut [usize],
    /// f at the step start (n).
    pub f0: &'a mut [f64],
    /// ∂f/∂t at the step start (n).
    pub ft: &'a mut [f64],
    /// Stage vectors (MAX_STAGES·n, stage s at s·n..).
    pub u: &'a mut [f64],
    /// The new state of the last attempt (n).
    pub ynew: &'a mut [f64],
    /// Scratch vectors (n each).
    pub tmp: &'a mut [f64],
    pub rhs: &'a mut [f64],
    /// Start state of the last accepted step (n).
    pub y0: &'a mut [f64],
    /// Interpolation vectors of the last accepted step (3·n).
    pub dense: &'a mut [f64],
}

/// Where a front end keeps its work space. The core asks for the slices
/// afresh at the top of each function (`parts` is inlined): for
/// `Integrator<N>` they are then fields of one struct at constant offsets,
/// which the optimiser can see do not overlap — it vectorises the stage
/// loops as it did when the code worked on arrays. (A struct of slices
/// handed over once hides that: measured, 15–20 % more instructions on
/// HIRES and VDPOL.)
pub(crate) trait Storage {
    /// The Jacobian buffer.
    type Jac: ?Sized + Flat;
    /// The work space as slices.
    fn parts(&mut self) -> Work<'_, Self::Jac>;
}

/// One call of the core: settings, counters and work space of a front
/// end, for one `integrate` or `step_fixed`.
pub(crate) struct Core<'a, D: Dim, W: Storage> {
    pub dim: D,
    pub set: Settings<'a>,
    pub w: &'a mut W,
    /// The counters, by value: kept in the core (not behind a reference
    /// into the front end) the optimiser knows that counting does not
    /// write into the work space, and keeps e.g. the pivots in registers
    /// across the stages. The front end copies them back after the call.
    pub stats: Stats,
    pub h_next: &'a mut Option<f64>,
    /// Whether `f0` already holds f at the start of the next step.
    pub f0_valid: bool,
}

/// Why a step attempt failed.
enum Fail {
    /// Zero pivot in this column.
    Singular(usize),
    /// Non-finite value in this component.
    NonFinite(usize, Quantity),
}

/// Whether a sparse plan has the shape of an n-dimensional system's (the
/// lengths the tape is indexed by; the indices themselves are the
/// planner's, see `LuPlan::is_consistent`).
#[inline]
fn fits(p: &LuPlan<'_>, n: usize) -> bool {
    p.n == n
        && p.slots <= n * n
        && p.entries.len() <= n * n
        && p.diag.len() == n
        && p.order.len() == n
        && p.lower_start.len() == n + 1
        && p.upper_start.len() == n + 1
}

/// The dense pivoted LU of 1/(hγ)·I − J (`fac` = 1/(hγ)) into `lu`: `jac`
/// is the dense Jacobian, or with a `plan` its values (then the matrix is
/// formed from them, bit for bit the one the dense Jacobian gives).
#[inline]
fn dense_factor<D: Dim>(
    dim: D,
    plan: Option<&LuPlan<'_>>,
    jac: &[f64],
    fac: f64,
    lu: &mut [f64],
    piv: &mut [usize],
) -> Result<(), Fail> {
    let n = dim.n();
    match plan {
        Some(p) => sparse::iteration_matrix(p, jac, fac, lu),
        None => {
            for (l, &j) in lu.iter_mut().zip(jac) {
                *l = -j;
            }
            for i in 0..n {
                lu[i * n + i] += fac;
            }
        }
    }
    lu_factor(dim, lu, piv).map_err(Fail::Singular)
}

/// Whether a and b are equal up to rounding (relative 64 ulp).
#[inline]
fn close(a: f64, b: f64) -> bool {
    abs(a - b) <= 64.0 * f64::EPSILON * max(abs(a), abs(b))
}

/// The first time strictly (beyond rounding) after t from a "next
/// breakpoint after" function, skipping those that round to t.
fn next_after(t: f64, mut next: impl FnMut(f64) -> Option<f64>) -> Option<f64> {
    let mut q = t;
    for _ in 0..16 {
        match next(q) {
            Some(s) if is_finite(s) && s > q => {
                if !close(s, t) {
                    return Some(s);
                }
                q = s;
            }
            _ => return None,
        }
    }
    None
}

/// The first non-finite entry of v. Asked of every stage's f and of the
/// Jacobian's values, where the answer is nearly always "none": the test
/// for that is a fold without an early exit, which the optimiser turns
/// into vector compares (a `position` is a compare and a branch per entry:
/// issue 11 counted 1 400 instructions of a nine-speed step's checks);
/// only a failed test looks for the index.
#[inline]
fn first_non_finite(v: &[f64]) -> Option<usize> {
    if v.iter().fold(true, |ok, &x| ok & is_finite(x)) {
        return None;
    }
    v.iter().position(|&x| !is_finite(x))
}

fn invalid(name: &'static str, value: f64, requirement: &'static str) -> Error {
    Error::InvalidArgument {
        name,
        value,
        requirement,
    }
}

/// Position in the observer's list of sample times.
struct Cursor {
    t0: f64,
    k: usize,
    next: Option<f64>,
}

impl Cursor {
    fn new<S, O: DynObserver<S>>(obs: &O, t0: f64) -> Self {
        let next = obs.sample_time(t0, 0).filter(|t| !t.is_nan());
        Cursor { t0, k: 0, next }
    }

    fn advance<S, O: DynObserver<S>>(&mut self, obs: &O) {
        self.k += 1;
        self.next = obs.sample_time(self.t0, self.k).filter(|t| !t.is_nan());
    }
}

impl<D: Dim, W: Storage> Core<'_, D, W> {
    /// Integrates from (t0, x) to t_end (see `Integrator::integrate`).
    pub(crate) fn integrate<S: Problem<Jac = W::Jac>, O: DynObserver<S>>(
        &mut self,
        sys: &mut S,
        t0: f64,
        x: &mut [f64],
        t_end: f64,
        obs: &mut O,
    ) -> Result<Stats, Error> {
        match self.set.method {
            Method::Rodas4 => self.run(&RODAS4, sys, t0, x, t_end, obs),
            Method::Rodas5P => self.run(&RODAS5P, sys, t0, x, t_end, obs),
            Method::Ros34Pw2 => self.run(&ROS34PW2, sys, t0, x, t_end, obs),
        }
    }

    /// One step without error control (see `Integrator::step_fixed`).
    pub(crate) fn step_fixed<S: Problem<Jac = W::Jac>>(
        &mut self,
        sys: &S,
        t: f64,
        x: &mut [f64],
        h: f64,
    ) -> Result<f64, Error> {
        match self.set.method {
            Method::Rodas4 => self.single_step(&RODAS4, sys, t, x, h),
            Method::Rodas5P => self.single_step(&RODAS5P, sys, t, x, h),
            Method::Ros34Pw2 => self.single_step(&ROS34PW2, sys, t, x, h),
        }
    }

    /// The state's length must be the dimension.
    fn check_len(&self, x: &[f64]) -> Result<(), Error> {
        let n = self.dim.n();
        if x.len() != n {
            return Err(Error::DimensionMismatch {
                name: "x",
                expected: n,
                found: x.len(),
            });
        }
        Ok(())
    }

    fn single_step<S: Problem<Jac = W::Jac>, const ST: usize>(
        &mut self,
        tab: &Tableau<ST>,
        sys: &S,
        t: f64,
        x: &mut [f64],
        h: f64,
    ) -> Result<f64, Error> {
        self.check_len(x)?;
        if !is_finite(t) {
            return Err(invalid("t", t, "must be finite"));
        }
        if !(is_finite(h) && h > 0.0) {
            return Err(invalid("h", h, "must be finite and > 0"));
        }
        if let Some(i) = first_non_finite(x) {
            return Err(Error::NonFinite {
                t,
                index: i,
                quantity: Quantity::State,
            });
        }
        self.f0_valid = false;
        self.eval_start(sys, t, x)?;
        let err = self.attempt(tab, sys, t, x, h).map_err(|f| match f {
            Fail::Singular(index) => Error::Singular { t, h, index },
            Fail::NonFinite(index, quantity) => Error::NonFinite { t, index, quantity },
        })?;
        self.stats.steps += 1;
        self.stats.accepted += 1;
        let n = self.dim.n();
        x.copy_from_slice(&self.w.parts().ynew[..n]);
        Ok(err)
    }

    fn run<S: Problem<Jac = W::Jac>, O: DynObserver<S>, const ST: usize>(
        &mut self,
        tab: &Tableau<ST>,
        sys: &mut S,
        t0: f64,
        x: &mut [f64],
        t_end: f64,
        obs: &mut O,
    ) -> Result<Stats, Error> {
        self.stats = Stats::default();
        self.f0_valid = false;
        self.check_len(x)?;
        if !is_finite(t0) {
            return Err(invalid("t0", t0, "must be finite"));
        }
        if !(is_finite(t_end) && t_end >= t0) {
            return Err(invalid("t_end", t_end, "must be finite and >= t0"));
        }
        if let Some(i) = first_non_finite(x) {
            return Err(Error::NonFinite {
                t: t0,
                index: i,
                quantity: Quantity::State,
            });
        }
        let period = obs.control_period();
        if let Some(p) = period {
            if !(is_finite(p) && p > 0.0) {
                return Err(invalid(
                    "Observer::control_period",
                    p,
                    "must be finite and > 0",
                ));
            }
        }
        let hmax = self.set.hmax.unwrap_or(t_end - t0);
        let mut cursor = Cursor::new(obs, t0);
        let mut t = t0;
        let mut kc: usize = 0;
        let mut h = 0.0;
        let mut first = true;
        loop {
            // Control callback at a control time (not at t_end).
            if let Some(p) = period {
                let tc = t0 + kc as f64 * p;
                if tc <= t || close(tc, t) {
                    if t < t_end && !close(t, t_end) {
                        obs.on_control(t, x, sys);
                        self.f0_valid = false;
                        // A run-time system must not change its dimension
                        // under the integrator's feet.
                        let n = self.dim.n();
                        if sys.dim() != n {
                            return Err(Error::DimensionMismatch {
                                name: "DynSystem::dim after on_control",
                                expected: n,
                                found: sys.dim(),
                            });
                        }
                    }
                    kc += 1;
                    let tc = t0 + kc as f64 * p;
                    if tc <= t || close(tc, t) {
                        // A period below rounding at this t: skip ahead.
                        kc = ((t - t0) / p) as usize + 1;
                        while {
                            let tc = t0 + kc as f64 * p;
                            tc <= t || close(tc, t)
                        } {
                            kc += 1;
                        }
                    }
                }
            }
            if first {
                first = false;
                while let Some(ts) = cursor.next {
                    if ts > t0 && !close(ts, t0) {
                        break;
                    }
                    if ts >= t0 || close(ts, t0) {
                        obs.on_sample(ts, x);
                    }
                    cursor.advance(obs);
                }
                h = self.initial_step(sys, t0, x, hmax);
            }
            if t >= t_end {
                break;
            }
            let mut tb = t_end;
            if let Some(p) = period {
                let tc = t0 + kc as f64 * p;
                if tc < tb {
                    tb = tc;
                }
            }
            if let Some(s) = next_after(t, |q| sys.next_breakpoint(q)) {
                if s < tb {
                    tb = s;
                }
            }
            if let Some(s) = next_after(t, |q| obs.next_stop(q)) {
                if s < tb {
                    tb = s;
                }
            }
            if close(tb, t_end) {
                tb = t_end;
            }
            match self.set.fixed_step {
                Some(hf) => self.segment_fixed(tab, sys, obs, &mut cursor, &mut t, x, tb, hf)?,
                None => {
                    self.segment_adaptive(tab, sys, obs, &mut cursor, &mut t, x, tb, hmax, &mut h)?
                }
            }
        }
        if self.set.fixed_step.is_none() {
            *self.h_next = Some(h);
        }
        Ok(self.stats)
    }

    /// The initial step size: `Options::h0`, or an estimate from f(t0, x0)
    /// (which the first step then reuses).
    fn initial_step<S: Problem<Jac = W::Jac>>(
        &mut self,
        sys: &S,
        t0: f64,
        x: &[f64],
        hmax: f64,
    ) -> f64 {
        if let Some(h0) = self.set.h0 {
            return h0;
        }
        if self.set.fixed_step.is_some() {
            return 0.0;
        }
        let n = self.dim.n();
        let (x, f0) = (&x[..n], &mut self.w.parts().f0[..n]);
        let (rtol, atol) = (&self.set.rtol[..n], &self.set.atol[..n]);
        sys.rhs(t0, x, f0);
        self.stats.f_evals += 1;
        self.f0_valid = true;
        let (mut d0, mut d1) = (0.0, 0.0);
        for i in 0..n {
            let sk = atol[i] + rtol[i] * abs(x[i]);
            d0 += (x[i] / sk) * (x[i] / sk);
            d1 += (f0[i] / sk) * (f0[i] / sk);
        }
        let nf = n.max(1) as f64;
        let (d0, d1) = (sqrt(d0 / nf), sqrt(d1 / nf));
        let h = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6
        } else {
            0.01 * d0 / d1
        };
        if is_finite(h) && h > 0.0 {
            min(h, hmax)
        } else {
            1e-6
        }
    }

    /// Whether h is below the floor at t.
    #[inline]
    fn too_small(&self, t: f64, h: f64) -> bool {
        h.is_nan() || h <= 0.0 || 0.1 * abs(h) <= abs(t) * UROUND || h < self.set.hmin
    }

    /// Accepts the attempt: the start state goes to `y0` (dense output),
    /// the new state to `x`.
    #[inline]
    fn accept_state(&mut self, x: &mut [f64]) {
        let n = self.dim.n();
        let w = self.w.parts();
        w.y0[..n].copy_from_slice(x);
        x.copy_from_slice(&w.ynew[..n]);
    }

    /// One segment [t, tb] of the adaptive mode: the control flow of
    /// `ROSCOR` in `rodas.f` (labels 1 and 2).
    #[allow(clippy::too_many_arguments)]
    fn segment_adaptive<S: Problem<Jac = W::Jac>, O: DynObserver<S>, const ST: usize>(
        &mut self,
        tab: &Tableau<ST>,
        sys: &S,
        obs: &mut O,
        cursor: &mut Cursor,
        t: &mut f64,
        x: &mut [f64],
        tb: f64,
        hmax: f64,
        h_io: &mut f64,
    ) -> Result<(), Error> {
        let hmaxn = min(abs(hmax), tb - *t);
        let mut h = *h_io;
        if abs(h) <= 10.0 * UROUND {
            h = 1e-6;
        }
        h = min(abs(h), hmaxn);
        let expo = 1.0 / (tab.embedded_order as f64 + 1.0);
        let fac1 = 1.0 / self.set.fac_min; // largest h/h_new
        let fac2 = 1.0 / self.set.fac_max; // smallest h/h_new
        let safe = self.set.safety;
        let max_steps = self.set.max_steps;
        let mut reject = false;
        let mut last = false;
        let mut naccpt: usize = 0;
        let mut nsing: u32 = 0;
        let mut hopt = h;
        let mut hacc = 0.0;
        let mut erracc = 0.0;
        // Label 1: a new step.
        loop {
            if self.stats.steps >= max_steps {
                return Err(Error::TooManySteps { t: *t, max_steps });
            }
            if self.too_small(*t, h) {
                return Err(Error::StepSizeTooSmall { t: *t, h });
            }
            if last {
                *h_io = hopt;
                return Ok(());
            }
            hopt = h;
            if *t + h * 1.0001 - tb >= 0.0 {
                h = tb - *t;
                last = true;
            }
            self.eval_start(sys, *t, x)?;
            // Label 2: attempts with the same Jacobian.
            loop {
                let err = match self.attempt(tab, sys, *t, x, h) {
                    Ok(err) => err,
                    Err(Fail::Singular(index)) => {
                        self.stats.singular += 1;
                        nsing += 1;
                        if nsing >= self.set.max_singular {
                            return Err(Error::Singular { t: *t, h, index });
                        }
                        h *= 0.5;
                        reject = true;
                        last = false;
                        if self.too_small(*t, h) {
                            return Err(Error::StepSizeTooSmall { t: *t, h });
                        }
                        continue;
                    }
                    Err(Fail::NonFinite(index, quantity)) => {
                        // As an infinite error: reject with the largest
                        // reduction; report only once h reaches the floor.
                        self.stats.steps += 1;
                        self.stats.rejected += 1;
                        if naccpt == 0 {
                            self.stats.rejected_before_first_accept += 1;
                        }
                        h /= fac1;
                        reject = true;
                        last = false;
                        if self.too_small(*t, h) {
                            return Err(Error::NonFinite {
                                t: *t,
                                index,
                                quantity,
                            });
                        }
                        if self.stats.steps >= max_steps {
                            return Err(Error::TooManySteps { t: *t, max_steps });
                        }
                        continue;
                    }
                };
                self.stats.steps += 1;
                let mut fac = max(fac2, min(fac1, pow(err, expo) / safe));
                let mut hnew = h / fac;
                if err <= 1.0 {
                    self.stats.accepted += 1;
                    naccpt += 1;
                    nsing = 0;
                    match self.set.controller {
                        Controller::Hairer => {
                            if naccpt > 1 {
                                let facgus = (hacc / h) * pow(err * err / erracc, expo) / safe;
                                let facgus = max(fac2, min(fac1, facgus));
                                fac = max(fac, facgus);
                                hnew = h / fac;
                            }
                            hacc = h;
                            erracc = max(1.0e-2, err);
                        }
                        Controller::Pi => {
                            if naccpt > 1 {
                                fac = pow(err, 0.7 * expo) / pow(erracc, 0.4 * expo) / safe;
                                fac = max(fac2, min(fac1, fac));
                                hnew = h / fac;
                            }
                            erracc = max(1.0e-4, err);
                        }
                    }
                    self.accept_state(x);
                    let t_old = *t;
                    *t = if last { tb } else { *t + h };
                    self.deliver(tab, sys, obs, cursor, t_old, h, *t, x)?;
                    obs.on_step(*t, x);
                    if abs(hnew) > hmaxn {
                        hnew = hmaxn;
                    }
                    if reject {
                        hnew = min(abs(hnew), abs(h));
                    }
                    reject = false;
                    h = hnew;
                    break;
                } else {
                    reject = true;
                    last = false;
                    h = hnew;
                    self.stats.rejected += 1;
                    if naccpt == 0 {
                        self.stats.rejected_before_first_accept += 1;
                    }
                    // rodas.f goes straight back to label 2; check the floor
                    // and the step budget here too, so that no rejection loop
                    // can run forever.
                    if self.too_small(*t, h) {
                        return Err(Error::StepSizeTooSmall { t: *t, h });
                    }
                    if self.stats.steps >= max_steps {
                        return Err(Error::TooManySteps { t: *t, max_steps });
                    }
                }
            }
        }
    }

    /// One segment [t, tb] of the fixed-step mode.
    #[allow(clippy::too_many_arguments)]
    fn segment_fixed<S: Problem<Jac = W::Jac>, O: DynObserver<S>, const ST: usize>(
        &mut self,
        tab: &Tableau<ST>,
        sys: &S,
        obs: &mut O,
        cursor: &mut Cursor,
        t: &mut f64,
        x: &mut [f64],
        tb: f64,
        hf: f64,
    ) -> Result<(), Error> {
        let ta = *t;
        let len = tb - ta;
        let q = len / hf;
        let mut n = q as usize;
        if (n as f64) < q * (1.0 - 1e-12) || n == 0 {
            n += 1;
        }
        let hs = len / n as f64;
        let max_steps = self.set.max_steps;
        for i in 0..n {
            if self.stats.steps >= max_steps {
                return Err(Error::TooManySteps { t: *t, max_steps });
            }
            self.eval_start(sys, *t, x)?;
            let tt = *t;
            self.attempt(tab, sys, tt, x, hs).map_err(|f| match f {
                Fail::Singular(index) => Error::Singular {
                    t: tt,
                    h: hs,
                    index,
                },
                Fail::NonFinite(index, quantity) => Error::NonFinite {
                    t: tt,
                    index,
                    quantity,
                },
            })?;
            self.stats.steps += 1;
            self.stats.accepted += 1;
            self.accept_state(x);
            *t = if i + 1 == n {
                tb
            } else {
                ta + (i + 1) as f64 * hs
            };
            self.deliver(tab, sys, obs, cursor, tt, hs, *t, x)?;
            obs.on_step(*t, x);
        }
        Ok(())
    }

    /// f, J and ∂f/∂t at the start of a step (f reused when still valid):
    /// with a sparse plan and no valid f, in one fused evaluation if the
    /// system has it (`System::rhs_jacobian_dfdt`), else one by one. The
    /// checks and their order (f, then J, then ∂f/∂t) are the same either way.
    #[inline]
    fn eval_start<S: Problem<Jac = W::Jac>>(
        &mut self,
        sys: &S,
        t: f64,
        x: &[f64],
    ) -> Result<(), Error> {
        let n = self.dim.n();
        let x = &x[..n];
        let w = &mut self.w.parts();
        let plan = sys.lu_plan().filter(|p| fits(p, n));
        let fused = !self.f0_valid
            && plan.as_ref().is_some_and(|p| {
                let values = &mut w.jac.flat_mut()[..p.entries.len()];
                sys.rhs_jacobian_dfdt(t, x, &mut w.f0[..n], values, &mut w.ft[..n])
            });
        if !self.f0_valid {
            if !fused {
                sys.rhs(t, x, &mut w.f0[..n]);
            }
            self.stats.f_evals += 1;
        }
        self.f0_valid = false;
        if let Some(index) = first_non_finite(&w.f0[..n]) {
            return Err(Error::NonFinite {
                t,
                index,
                quantity: Quantity::Derivative,
            });
        }
        // With a plan only its pattern can be non-zero (`System::lu_plan`):
        // the buffer gets J's values in the plan's order, written so by the
        // system or gathered from its dense Jacobian, and only they are
        // checked (120 of 841 for the paper's model).
        let bad = match plan {
            Some(p) => {
                let nnz = p.entries.len();
                if !fused && !sys.jacobian_values(t, x, &mut w.jac.flat_mut()[..nnz]) {
                    sys.jacobian(t, x, w.jac);
                    sparse::gather_in_place(&p, &mut w.jac.flat_mut()[..n * n]);
                }
                let values = &w.jac.flat()[..nnz];
                first_non_finite(values).map(|k| p.entries[k].0 as usize / n)
            }
            None => {
                sys.jacobian(t, x, w.jac);
                let jac = &w.jac.flat()[..n * n];
                (0..n).position(|i| first_non_finite(&jac[i * n..i * n + n]).is_some())
            }
        };
        self.stats.jac_evals += 1;
        if let Some(index) = bad {
            return Err(Error::NonFinite {
                t,
                index,
                quantity: Quantity::Jacobian,
            });
        }
        if !fused {
            sys.dfdt(t, x, &mut w.ft[..n]);
        }
        if let Some(index) = first_non_finite(&w.ft[..n]) {
            return Err(Error::NonFinite {
                t,
                index,
                quantity: Quantity::TimeDerivative,
            });
        }
        Ok(())
    }

    /// One attempt of a step of size h from (t, y) with the Jacobian, f and
    /// ∂f/∂t of `eval_start`: decomposition, stages, new state in `ynew`;
    /// returns the error norm.
    fn attempt<S: Problem<Jac = W::Jac>, const ST: usize>(
        &mut self,
        tab: &Tableau<ST>,
        sys: &S,
        t: f64,
        y: &[f64],
        h: f64,
    ) -> Result<f64, Fail> {
        let n = self.dim.n();
        let w = &mut self.w.parts();
        let y = &y[..n];
        let jac = &w.jac.flat()[..n * n];
        let lu = &mut w.lu[..n * n];
        let piv = &mut w.piv[..n];
        let f0 = &w.f0[..n];
        let ft = &w.ft[..n];
        let tmp = &mut w.tmp[..n];
        let ynew = &mut w.ynew[..n];
        let u = &mut w.u[..MAX_STAGES * n];
        let (rtol, atol) = (&self.set.rtol[..n], &self.set.atol[..n]);

        let fac = 1.0 / (h * tab.gamma);
        // The sparse plan when the system has one that fits (an O(1) check:
        // a plan from the planner or the compiler is consistent), else, or
        // when a static pivot is rejected, the dense pivoted LU.
        let planned = sys.lu_plan().filter(|p| fits(p, n));
        // With a plan `jac` holds J's values (`eval_start`).
        let jac = match &planned {
            Some(p) => &jac[..p.entries.len()],
            None => jac,
        };
        let mut plan = match planned {
            Some(p) => match sparse::factor(&p, jac, fac, lu) {
                Ok(()) => Some(p),
                Err(_) => {
                    self.stats.sparse_fallbacks += 1;
                    None
                }
            },
            None => None,
        };
        if plan.is_none() {
            dense_factor(self.dim, planned.as_ref(), jac, fac, lu, piv)?;
        }
        self.stats.lu_decomps += 1;
        let cpl = &mut w.rhs[..n];
        for s in 0..ST {
            // Stage s is built and solved in place in u[s] (no copy of a
            // right-hand side per stage); the earlier stages are `done`.
            // Its right-hand side is f(t + αₛh, y + Σ aₛⱼuⱼ) + hγₛ·∂f/∂t +
            // Σ (cₛⱼ/h)·uⱼ, added in rodas.f's order: the coupling sum is
            // made in `cpl` in the same pass over each uⱼ as the argument
            // (one read of uⱼ for both sums), and then added to f in one
            // pass with the ∂f/∂t term (issue 11: the stage vectors were a
            // fifth of a nine-speed step's instructions).
            let (done, rest) = u.split_at_mut(s * n);
            let rhs = &mut rest[..n];
            // Stage 0's right-hand side is f0 + hγ₀·∂f/∂t (the pass below).
            if s > 0 {
                tmp.copy_from_slice(y);
                cpl.fill(0.0);
                for j in 0..s {
                    let (a, c) = (tab.a[s][j], tab.c[s][j]);
                    let uj = &done[j * n..j * n + n];
                    let hc = c / h;
                    // A zero coefficient's stage is skipped, not multiplied
                    // (0·∞ would make a NaN of a finite sum).
                    match (a != 0.0, c != 0.0) {
                        (true, true) => {
                            for ((ti, ci), &uji) in tmp.iter_mut().zip(cpl.iter_mut()).zip(uj) {
                                *ti += a * uji;
                                *ci += hc * uji;
                            }
                        }
                        (true, false) => {
                            for (ti, &uji) in tmp.iter_mut().zip(uj) {
                                *ti += a * uji;
                            }
                        }
                        (false, true) => {
                            for (ci, &uji) in cpl.iter_mut().zip(uj) {
                                *ci += hc * uji;
                            }
                        }
                        (false, false) => {}
                    }
                }
                sys.rhs(t + tab.alpha[s] * h, tmp, rhs);
                self.stats.f_evals += 1;
                if let Some(i) = first_non_finite(rhs) {
                    return Err(Fail::NonFinite(i, Quantity::Derivative));
                }
            }
            let hd = h * tab.gamma_sum[s];
            match (s == 0, hd != 0.0) {
                (true, true) => {
                    for ((r, &f0i), &fti) in rhs.iter_mut().zip(f0).zip(ft) {
                        *r = f0i + hd * fti;
                    }
                }
                (true, false) => rhs.copy_from_slice(f0),
                (false, true) => {
                    for ((r, &fti), &ci) in rhs.iter_mut().zip(ft).zip(cpl.iter()) {
                        *r = (*r + hd * fti) + ci;
                    }
                }
                (false, false) => {
                    for (r, &ci) in rhs.iter_mut().zip(cpl.iter()) {
                        *r += ci;
                    }
                }
            }
            match plan {
                Some(p) if s == 0 => {
                    // The first solve with new static-pivot factors is
                    // checked (`sparse` module docs); `tmp` is free at s = 0.
                    tmp.copy_from_slice(rhs);
                    sparse::solve(&p, lu, rhs);
                    let omega = sparse::backward_error(&p, jac, fac, tmp, rhs);
                    if omega.is_nan() || omega > sparse::MAX_BACKWARD_ERROR {
                        self.stats.sparse_fallbacks += 1;
                        plan = None;
                        dense_factor(self.dim, Some(&p), jac, fac, lu, piv)?;
                        rhs.copy_from_slice(tmp);
                        lu_solve(self.dim, lu, piv, rhs);
                    }
                }
                Some(p) => sparse::solve(&p, lu, rhs),
                None => lu_solve(self.dim, lu, piv, rhs),
            }
        }
        // y₁ = y + Σ mⱼuⱼ and err = Σ eⱼuⱼ. In a stiffly accurate method
        // (all three here) m is the last stage's row of a followed by 1, so
        // y₁ is that stage's argument, still in `tmp`, plus its solution:
        // the same terms added in the same order, one pass instead of ST
        // (rodas.f computes it so; `tableaux_are_stiffly_accurate` holds the
        // tableaux to it). An error estimate that is one stage's solution
        // (eⱼ = 1 for one j, 0 for the others: Rodas4's and Rodas5P's last)
        // is read in place. With the tableau a constant both tests fold away.
        let last = ST.saturating_sub(1);
        let reuse = ST > 1 && tab.m[last] == 1.0 && (0..last).all(|j| tab.m[j] == tab.a[last][j]);
        let single =
            (0..ST).find(|&j| tab.e[j] == 1.0 && (0..ST).all(|k| k == j || tab.e[k] == 0.0));
        if reuse {
            let ul = &u[last * n..last * n + n];
            for ((yi, &ti), &ui) in ynew.iter_mut().zip(tmp.iter()).zip(ul) {
                *yi = ti + ui;
            }
        } else {
            ynew.copy_from_slice(y);
            for j in 0..ST {
                let m = tab.m[j];
                if m != 0.0 {
                    for (yi, &uji) in ynew.iter_mut().zip(&u[j * n..j * n + n]) {
                        *yi += m * uji;
                    }
                }
            }
        }
        let err: &[f64] = match single {
            Some(j) => &u[j * n..j * n + n],
            None => {
                tmp.fill(0.0);
                for j in 0..ST {
                    let e = tab.e[j];
                    if e != 0.0 {
                        for (ti, &uji) in tmp.iter_mut().zip(&u[j * n..j * n + n]) {
                            *ti += e * uji;
                        }
                    }
                }
                tmp
            }
        };
        let ynew = &ynew[..n];
        if first_non_finite(ynew).is_some() || first_non_finite(err).is_some() {
            let i = (0..n).find(|&i| !is_finite(ynew[i]) || !is_finite(err[i]));
            return Err(Fail::NonFinite(i.unwrap_or(0), Quantity::State));
        }
        let mut sum = 0.0;
        for i in 0..n {
            let sk = atol[i] + rtol[i] * max(abs(y[i]), abs(ynew[i]));
            let q = err[i] / sk;
            sum += q * q;
        }
        Ok(sqrt(sum / n.max(1) as f64))
    }

    /// Delivers the samples in (t_old, t_new] of the step just accepted
    /// (`y0` → `x`, step size h) from its dense output.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn deliver<S: Problem<Jac = W::Jac>, O: DynObserver<S>, const ST: usize>(
        &mut self,
        tab: &Tableau<ST>,
        sys: &S,
        obs: &mut O,
        cursor: &mut Cursor,
        t_old: f64,
        h: f64,
        t_new: f64,
        x: &[f64],
    ) -> Result<(), Error> {
        let mut built = false;
        while let Some(ts) = cursor.next {
            if ts > t_new && !close(ts, t_new) {
                break;
            }
            if ts >= t_new || close(ts, t_new) {
                obs.on_sample(ts, x);
            } else if ts > t_old {
                if !built {
                    self.build_dense(tab, sys, h, t_new, x)?;
                    built = true;
                }
                let n = self.dim.n();
                let th = (ts - t_old) / h;
                let th1 = 1.0 - th;
                let w = &mut self.w.parts();
                let (x, y0, tmp) = (&x[..n], &w.y0[..n], &mut w.tmp[..n]);
                let (k0, rest) = w.dense[..3 * n].split_at(n);
                let (k1, k2) = rest.split_at(n);
                for i in 0..n {
                    tmp[i] = th1 * y0[i] + th * (x[i] + th1 * (k0[i] + th * (k1[i] + th * k2[i])));
                }
                obs.on_sample(ts, tmp);
            }
            cursor.advance(obs);
        }
        Ok(())
    }

    /// The interpolation vectors of the step just accepted.
    fn build_dense<S: Problem<Jac = W::Jac>, const ST: usize>(
        &mut self,
        tab: &Tableau<ST>,
        sys: &S,
        h: f64,
        t_new: f64,
        x: &[f64],
    ) -> Result<(), Error> {
        let n = self.dim.n();
        let w = &mut self.w.parts();
        let dense = &mut w.dense[..3 * n];
        match tab.dense {
            Dense::Stages(coef) => {
                let u = &w.u[..MAX_STAGES * n];
                for (r, kr) in dense.chunks_exact_mut(n.max(1)).enumerate().take(3) {
                    kr.fill(0.0);
                    for j in 0..ST {
                        let c = coef[r][j];
                        if c != 0.0 {
                            for (k, &uji) in kr.iter_mut().zip(&u[j * n..j * n + n]) {
                                *k += c * uji;
                            }
                        }
                    }
                }
            }
            Dense::Hermite => {
                let (x, y0) = (&x[..n], &w.y0[..n]);
                let (f0, rhs) = (&mut w.f0[..n], &mut w.rhs[..n]);
                sys.rhs(t_new, x, rhs);
                self.stats.f_evals += 1;
                if let Some(index) = first_non_finite(rhs) {
                    return Err(Error::NonFinite {
                        t: t_new,
                        index,
                        quantity: Quantity::Derivative,
                    });
                }
                let (k0, rest) = dense.split_at_mut(n);
                let (k1, k2) = rest.split_at_mut(n);
                for i in 0..n {
                    let dy = x[i] - y0[i];
                    k0[i] = h * f0[i] - dy;
                    k1[i] = 2.0 * dy - h * (f0[i] + rhs[i]);
                    k2[i] = 0.0;
                }
                // f(t_new, x) starts the next step.
                f0.copy_from_slice(rhs);
                self.f0_valid = true;
            }
        }
        Ok(())
    }
}
