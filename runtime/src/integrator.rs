//! The Rosenbrock integrator: one step, `rodas.f`'s step-size control, and
//! the driver with stops, dense-output samples, control callbacks and a
//! fixed-step mode.
#![allow(clippy::needless_range_loop)]

use crate::error::{Error, Quantity};
use crate::linalg::{lu_factor, lu_solve};
use crate::math::{abs, is_finite, max, min, pow, sqrt};
use crate::observer::Observer;
use crate::options::{Controller, Method, Options};
use crate::system::System;
use crate::tableau::{Dense, MAX_STAGES, RODAS4, RODAS5P, ROS34PW2, Tableau};

/// Unit roundoff as in `rodas.f` (`WORK(1)` default): a step with
/// 0.1·|h| ≤ |t|·UROUND is too small.
const UROUND: f64 = 1e-16;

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
}

impl Stats {
    /// Rejected steps counted as `rodas.f` counts NREJCT (only after the
    /// first accepted step).
    pub fn rodas_nrejct(&self) -> usize {
        self.rejected - self.rejected_before_first_accept
    }
}

/// Why a step attempt failed.
enum Fail {
    /// Zero pivot in this column.
    Singular(usize),
    /// Non-finite value in this component.
    NonFinite(usize, Quantity),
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

fn first_non_finite<const N: usize>(v: &[f64; N]) -> Option<usize> {
    v.iter().position(|&x| !is_finite(x))
}

/// Position in the observer's list of sample times.
struct Cursor {
    t0: f64,
    k: usize,
    next: Option<f64>,
}

impl Cursor {
    fn new<S, O: Observer<S, N>, const N: usize>(obs: &O, t0: f64) -> Self {
        let next = obs.sample_time(t0, 0).filter(|t| !t.is_nan());
        Cursor { t0, k: 0, next }
    }

    fn advance<S, O: Observer<S, N>, const N: usize>(&mut self, obs: &O) {
        self.k += 1;
        self.next = obs.sample_time(self.t0, self.k).filter(|t| !t.is_nan());
    }
}

/// A Rosenbrock integrator for systems of dimension `N`.
///
/// It owns all its work space (a few N×N arrays and N-vectors, on the stack
/// or wherever the integrator lives); nothing allocates. Create it once with
/// [`Integrator::new`] and call [`integrate`](Self::integrate) (adaptive or
/// fixed-step, to t_end, with stops, samples and control callbacks) or
/// [`step_fixed`](Self::step_fixed) (one step, for firmware loops).
#[derive(Clone, Debug)]
pub struct Integrator<const N: usize> {
    opts: Options<N>,
    rtol: [f64; N],
    atol: [f64; N],
    stats: Stats,
    h_next: Option<f64>,
    /// ∂f/∂x at the step start.
    jac: [[f64; N]; N],
    /// LU factors of 1/(hγ)·I − J.
    lu: [[f64; N]; N],
    piv: [usize; N],
    /// f at the step start.
    f0: [f64; N],
    /// Whether `f0` already holds f at the start of the next step.
    f0_valid: bool,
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
            jac: [[0.0; N]; N],
            lu: [[0.0; N]; N],
            piv: [0; N],
            f0: [0.0; N],
            f0_valid: false,
            ft: [0.0; N],
            u: [[0.0; N]; MAX_STAGES],
            ynew: [0.0; N],
            tmp: [0.0; N],
            rhs: [0.0; N],
            y0: [0.0; N],
            dense: [[0.0; N]; 3],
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
        match self.opts.method {
            Method::Rodas4 => self.run(&RODAS4, sys, t0, x, t_end, obs),
            Method::Rodas5P => self.run(&RODAS5P, sys, t0, x, t_end, obs),
            Method::Ros34Pw2 => self.run(&ROS34PW2, sys, t0, x, t_end, obs),
        }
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
        match self.opts.method {
            Method::Rodas4 => self.single_step(&RODAS4, sys, t, x, h),
            Method::Rodas5P => self.single_step(&RODAS5P, sys, t, x, h),
            Method::Ros34Pw2 => self.single_step(&ROS34PW2, sys, t, x, h),
        }
    }

    fn single_step<S: System<N>, const ST: usize>(
        &mut self,
        tab: &Tableau<ST>,
        sys: &S,
        t: f64,
        x: &mut [f64; N],
        h: f64,
    ) -> Result<f64, Error> {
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
        *x = self.ynew;
        Ok(err)
    }

    fn run<S: System<N>, O: Observer<S, N>, const ST: usize>(
        &mut self,
        tab: &Tableau<ST>,
        sys: &mut S,
        t0: f64,
        x: &mut [f64; N],
        t_end: f64,
        obs: &mut O,
    ) -> Result<Stats, Error> {
        self.stats = Stats::default();
        self.f0_valid = false;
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
        let hmax = self.opts.hmax.unwrap_or(t_end - t0);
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
            match self.opts.fixed_step {
                Some(hf) => self.segment_fixed(tab, sys, obs, &mut cursor, &mut t, x, tb, hf)?,
                None => {
                    self.segment_adaptive(tab, sys, obs, &mut cursor, &mut t, x, tb, hmax, &mut h)?
                }
            }
        }
        if self.opts.fixed_step.is_none() {
            self.h_next = Some(h);
        }
        Ok(self.stats)
    }

    /// The initial step size: `Options::h0`, or an estimate from f(t0, x0)
    /// (which the first step then reuses).
    fn initial_step<S: System<N>>(&mut self, sys: &S, t0: f64, x: &[f64; N], hmax: f64) -> f64 {
        if let Some(h0) = self.opts.h0 {
            return h0;
        }
        if self.opts.fixed_step.is_some() {
            return 0.0;
        }
        sys.rhs(t0, x, &mut self.f0);
        self.stats.f_evals += 1;
        self.f0_valid = true;
        let (mut d0, mut d1) = (0.0, 0.0);
        for i in 0..N {
            let sk = self.atol[i] + self.rtol[i] * abs(x[i]);
            d0 += (x[i] / sk) * (x[i] / sk);
            d1 += (self.f0[i] / sk) * (self.f0[i] / sk);
        }
        let n = N.max(1) as f64;
        let (d0, d1) = (sqrt(d0 / n), sqrt(d1 / n));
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
        h.is_nan() || h <= 0.0 || 0.1 * abs(h) <= abs(t) * UROUND || h < self.opts.hmin
    }

    /// One segment [t, tb] of the adaptive mode: the control flow of
    /// `ROSCOR` in `rodas.f` (labels 1 and 2).
    #[allow(clippy::too_many_arguments)]
    fn segment_adaptive<S: System<N>, O: Observer<S, N>, const ST: usize>(
        &mut self,
        tab: &Tableau<ST>,
        sys: &S,
        obs: &mut O,
        cursor: &mut Cursor,
        t: &mut f64,
        x: &mut [f64; N],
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
        let fac1 = 1.0 / self.opts.fac_min; // largest h/h_new
        let fac2 = 1.0 / self.opts.fac_max; // smallest h/h_new
        let safe = self.opts.safety;
        let mut reject = false;
        let mut last = false;
        let mut naccpt: usize = 0;
        let mut nsing: u32 = 0;
        let mut hopt = h;
        let mut hacc = 0.0;
        let mut erracc = 0.0;
        // Label 1: a new step.
        loop {
            if self.stats.steps >= self.opts.max_steps {
                return Err(Error::TooManySteps {
                    t: *t,
                    max_steps: self.opts.max_steps,
                });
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
                        if nsing >= self.opts.max_singular {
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
                        if self.stats.steps >= self.opts.max_steps {
                            return Err(Error::TooManySteps {
                                t: *t,
                                max_steps: self.opts.max_steps,
                            });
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
                    match self.opts.controller {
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
                    self.y0 = *x;
                    *x = self.ynew;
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
                    if self.stats.steps >= self.opts.max_steps {
                        return Err(Error::TooManySteps {
                            t: *t,
                            max_steps: self.opts.max_steps,
                        });
                    }
                }
            }
        }
    }

    /// One segment [t, tb] of the fixed-step mode.
    #[allow(clippy::too_many_arguments)]
    fn segment_fixed<S: System<N>, O: Observer<S, N>, const ST: usize>(
        &mut self,
        tab: &Tableau<ST>,
        sys: &S,
        obs: &mut O,
        cursor: &mut Cursor,
        t: &mut f64,
        x: &mut [f64; N],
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
        for i in 0..n {
            if self.stats.steps >= self.opts.max_steps {
                return Err(Error::TooManySteps {
                    t: *t,
                    max_steps: self.opts.max_steps,
                });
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
            self.y0 = *x;
            *x = self.ynew;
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

    /// f, J and ∂f/∂t at the start of a step (f reused when still valid).
    fn eval_start<S: System<N>>(&mut self, sys: &S, t: f64, x: &[f64; N]) -> Result<(), Error> {
        if !self.f0_valid {
            sys.rhs(t, x, &mut self.f0);
            self.stats.f_evals += 1;
        }
        self.f0_valid = false;
        if let Some(index) = first_non_finite(&self.f0) {
            return Err(Error::NonFinite {
                t,
                index,
                quantity: Quantity::Derivative,
            });
        }
        sys.jacobian(t, x, &mut self.jac);
        self.stats.jac_evals += 1;
        if let Some(index) = self
            .jac
            .iter()
            .position(|row| first_non_finite(row).is_some())
        {
            return Err(Error::NonFinite {
                t,
                index,
                quantity: Quantity::Jacobian,
            });
        }
        sys.dfdt(t, x, &mut self.ft);
        if let Some(index) = first_non_finite(&self.ft) {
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
    fn attempt<S: System<N>, const ST: usize>(
        &mut self,
        tab: &Tableau<ST>,
        sys: &S,
        t: f64,
        y: &[f64; N],
        h: f64,
    ) -> Result<f64, Fail> {
        let fac = 1.0 / (h * tab.gamma);
        for i in 0..N {
            for j in 0..N {
                self.lu[i][j] = -self.jac[i][j];
            }
            self.lu[i][i] += fac;
        }
        lu_factor(&mut self.lu, &mut self.piv).map_err(Fail::Singular)?;
        self.stats.lu_decomps += 1;
        for s in 0..ST {
            if s == 0 {
                self.rhs = self.f0;
            } else {
                self.tmp = *y;
                for j in 0..s {
                    let a = tab.a[s][j];
                    if a != 0.0 {
                        for i in 0..N {
                            self.tmp[i] += a * self.u[j][i];
                        }
                    }
                }
                sys.rhs(t + tab.alpha[s] * h, &self.tmp, &mut self.rhs);
                self.stats.f_evals += 1;
                if let Some(i) = first_non_finite(&self.rhs) {
                    return Err(Fail::NonFinite(i, Quantity::Derivative));
                }
            }
            let hd = h * tab.gamma_sum[s];
            if hd != 0.0 {
                for i in 0..N {
                    self.rhs[i] += hd * self.ft[i];
                }
            }
            for j in 0..s {
                let c = tab.c[s][j];
                if c != 0.0 {
                    let hc = c / h;
                    for i in 0..N {
                        self.rhs[i] += hc * self.u[j][i];
                    }
                }
            }
            lu_solve(&self.lu, &self.piv, &mut self.rhs);
            self.u[s] = self.rhs;
        }
        self.ynew = *y;
        self.tmp = [0.0; N];
        for j in 0..ST {
            let (m, e) = (tab.m[j], tab.e[j]);
            for i in 0..N {
                let uj = self.u[j][i];
                if m != 0.0 {
                    self.ynew[i] += m * uj;
                }
                if e != 0.0 {
                    self.tmp[i] += e * uj;
                }
            }
        }
        let mut sum = 0.0;
        for i in 0..N {
            if !is_finite(self.ynew[i]) || !is_finite(self.tmp[i]) {
                return Err(Fail::NonFinite(i, Quantity::State));
            }
            let sk = self.atol[i] + self.rtol[i] * max(abs(y[i]), abs(self.ynew[i]));
            let q = self.tmp[i] / sk;
            sum += q * q;
        }
        Ok(sqrt(sum / N.max(1) as f64))
    }

    /// Delivers the samples in (t_old, t_new] of the step just accepted
    /// (`self.y0` → `x`, step size h) from its dense output.
    #[allow(clippy::too_many_arguments)]
    fn deliver<S: System<N>, O: Observer<S, N>, const ST: usize>(
        &mut self,
        tab: &Tableau<ST>,
        sys: &S,
        obs: &mut O,
        cursor: &mut Cursor,
        t_old: f64,
        h: f64,
        t_new: f64,
        x: &[f64; N],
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
                let th = (ts - t_old) / h;
                let th1 = 1.0 - th;
                for i in 0..N {
                    let k = &self.dense;
                    self.tmp[i] = th1 * self.y0[i]
                        + th * (x[i] + th1 * (k[0][i] + th * (k[1][i] + th * k[2][i])));
                }
                obs.on_sample(ts, &self.tmp);
            }
            cursor.advance(obs);
        }
        Ok(())
    }

    /// The interpolation vectors of the step just accepted.
    fn build_dense<S: System<N>, const ST: usize>(
        &mut self,
        tab: &Tableau<ST>,
        sys: &S,
        h: f64,
        t_new: f64,
        x: &[f64; N],
    ) -> Result<(), Error> {
        match tab.dense {
            Dense::Stages(coef) => {
                for r in 0..3 {
                    self.dense[r] = [0.0; N];
                    for j in 0..ST {
                        let c = coef[r][j];
                        if c != 0.0 {
                            for i in 0..N {
                                self.dense[r][i] += c * self.u[j][i];
                            }
                        }
                    }
                }
            }
            Dense::Hermite => {
                sys.rhs(t_new, x, &mut self.rhs);
                self.stats.f_evals += 1;
                if let Some(index) = first_non_finite(&self.rhs) {
                    return Err(Error::NonFinite {
                        t: t_new,
                        index,
                        quantity: Quantity::Derivative,
                    });
                }
                for i in 0..N {
                    let dy = x[i] - self.y0[i];
                    self.dense[0][i] = h * self.f0[i] - dy;
                    self.dense[1][i] = 2.0 * dy - h * (self.f0[i] + self.rhs[i]);
                    self.dense[2][i] = 0.0;
                }
                // f(t_new, x) starts the next step.
                self.f0 = self.rhs;
                self.f0_valid = true;
            }
        }
        Ok(())
    }
}

fn invalid(name: &'static str, value: f64, requirement: &'static str) -> Error {
    Error::InvalidArgument {
        name,
        value,
        requirement,
    }
}
