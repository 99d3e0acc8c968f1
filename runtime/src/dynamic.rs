//! The run-time-dimension front end (feature `alloc`): [`DynIntegrator`]
//! and its [`DynOptions`], for systems whose dimension is known only when
//! the program runs — models interpreted from a `.gear` file at run time.
//!
//! It drives the same Rosenbrock core as [`Integrator<N>`](crate::Integrator)
//! (see [`crate::rosenbrock`]), so for the same system, options and
//! observer it takes exactly the same steps and gives bit-for-bit the same
//! states and [`Stats`]. The differences are only where the work space
//! lives (here `Vec`s, sized to [`DynSystem::dim`] at the start of each
//! [`integrate`](DynIntegrator::integrate) or
//! [`step_fixed`](DynIntegrator::step_fixed), never per step) and that
//! lengths are checked at run time: a state or tolerance vector of the
//! wrong length is an [`Error::DimensionMismatch`], not a panic.

use alloc::vec::Vec;

use crate::error::Error;
use crate::integrator::Stats;
use crate::observer::DynObserver;
use crate::options::{Controller, Method};
use crate::rosenbrock::{
    Core, Runtime, Settings, Storage, Work, tolerance_ok, validate_tolerances,
};
use crate::system::DynSystem;
use crate::tableau::MAX_STAGES;

/// Error tolerances of a [`DynOptions`]: for all components or per
/// component (the vectors' length must be the system's dimension).
#[derive(Clone, Debug, PartialEq)]
pub enum DynTolerance {
    /// The same tolerances for every component.
    Scalar {
        /// Relative tolerance (finite, ≥ 0).
        rtol: f64,
        /// Absolute tolerance (finite, > 0).
        atol: f64,
    },
    /// One pair per component.
    PerComponent {
        /// Relative tolerances (finite, ≥ 0).
        rtol: Vec<f64>,
        /// Absolute tolerances (finite, > 0).
        atol: Vec<f64>,
    },
}

impl DynTolerance {
    /// Checks every value (finite, rtol ≥ 0, atol > 0) and that rtol and
    /// atol have the same length; the length against the system's
    /// dimension is checked when integrating.
    pub fn validate(&self) -> Result<(), Error> {
        match self {
            &DynTolerance::Scalar { rtol, atol } => {
                if tolerance_ok(rtol, atol) {
                    Ok(())
                } else {
                    Err(Error::InvalidTolerance {
                        index: 0,
                        rtol,
                        atol,
                    })
                }
            }
            DynTolerance::PerComponent { rtol, atol } => {
                if atol.len() != rtol.len() {
                    return Err(Error::DimensionMismatch {
                        name: "DynOptions::atol",
                        expected: rtol.len(),
                        found: atol.len(),
                    });
                }
                validate_tolerances(rtol, atol)
            }
        }
    }
}

/// Options of a [`DynIntegrator`]: the settings of
/// [`Options`](crate::Options), with the tolerances in a [`DynTolerance`].
/// [`DynOptions::new`] gives the defaults of `rodas.f`; the `with_*`
/// methods change one field each.
#[derive(Clone, Debug, PartialEq)]
pub struct DynOptions {
    /// The method.
    pub method: Method,
    /// The step-size controller (adaptive mode).
    pub controller: Controller,
    /// Error tolerances.
    pub tol: DynTolerance,
    /// Initial step size, see [`Options::h0`](crate::Options::h0).
    pub h0: Option<f64>,
    /// Maximal step size. `None`: t_end − t₀.
    pub hmax: Option<f64>,
    /// Step-size floor, see [`Options::hmin`](crate::Options::hmin).
    pub hmin: f64,
    /// Maximal number of steps (accepted and rejected) of one `integrate`.
    pub max_steps: usize,
    /// Fixed-step mode, see [`Options::fixed_step`](crate::Options::fixed_step).
    pub fixed_step: Option<f64>,
    /// Safety factor of the controllers (rodas.f: 0.9).
    pub safety: f64,
    /// Smallest ratio h_new/h (rodas.f: 0.2).
    pub fac_min: f64,
    /// Largest ratio h_new/h (rodas.f: 6).
    pub fac_max: f64,
    /// Consecutive singular iteration matrices before
    /// [`Error::Singular`] (rodas.f: 5).
    pub max_singular: u32,
}

impl Default for DynOptions {
    fn default() -> Self {
        Self::new(Method::Rodas4)
    }
}

impl DynOptions {
    /// The defaults of `rodas.f` for the given method, as
    /// [`Options::new`](crate::Options::new).
    pub fn new(method: Method) -> Self {
        let o = crate::Options::<0>::new(method);
        DynOptions {
            method,
            controller: o.controller,
            tol: DynTolerance::Scalar {
                rtol: 1e-6,
                atol: 1e-6,
            },
            h0: o.h0,
            hmax: o.hmax,
            hmin: o.hmin,
            max_steps: o.max_steps,
            fixed_step: o.fixed_step,
            safety: o.safety,
            fac_min: o.fac_min,
            fac_max: o.fac_max,
            max_singular: o.max_singular,
        }
    }

    /// Fixed-step options: `method` in steps of at most `h`, no error
    /// control.
    pub fn fixed(method: Method, h: f64) -> Self {
        let mut o = Self::new(method);
        o.fixed_step = Some(h);
        o
    }

    /// Sets scalar tolerances.
    pub fn with_tol(mut self, rtol: f64, atol: f64) -> Self {
        self.tol = DynTolerance::Scalar { rtol, atol };
        self
    }

    /// Sets per-component tolerances (length: the system's dimension).
    pub fn with_tol_per_component(mut self, rtol: Vec<f64>, atol: Vec<f64>) -> Self {
        self.tol = DynTolerance::PerComponent { rtol, atol };
        self
    }

    /// Sets the controller.
    pub fn with_controller(mut self, controller: Controller) -> Self {
        self.controller = controller;
        self
    }

    /// Sets the initial step size.
    pub fn with_h0(mut self, h0: f64) -> Self {
        self.h0 = Some(h0);
        self
    }

    /// Sets the maximal step size.
    pub fn with_hmax(mut self, hmax: f64) -> Self {
        self.hmax = Some(hmax);
        self
    }

    /// Sets the step-size floor.
    pub fn with_hmin(mut self, hmin: f64) -> Self {
        self.hmin = hmin;
        self
    }

    /// Sets the maximal number of steps.
    pub fn with_max_steps(mut self, max_steps: usize) -> Self {
        self.max_steps = max_steps;
        self
    }

    /// Checks every option (the same checks and messages as
    /// [`Options::validate`](crate::Options::validate)).
    pub fn validate(&self) -> Result<(), Error> {
        self.tol.validate()?;
        self.settings(&[], &[]).validate()
    }

    fn settings<'a>(&self, rtol: &'a [f64], atol: &'a [f64]) -> Settings<'a> {
        Settings {
            method: self.method,
            controller: self.controller,
            rtol,
            atol,
            h0: self.h0,
            hmax: self.hmax,
            hmin: self.hmin,
            max_steps: self.max_steps,
            fixed_step: self.fixed_step,
            safety: self.safety,
            fac_min: self.fac_min,
            fac_max: self.fac_max,
            max_singular: self.max_singular,
        }
    }
}

/// A Rosenbrock integrator for systems whose dimension is known only at
/// run time ([`DynSystem`]).
///
/// The same algorithm, options and results as
/// [`Integrator<N>`](crate::Integrator), see there; the work space is
/// heap-allocated, sized to [`DynSystem::dim`] at the start of every
/// [`integrate`](Self::integrate) and [`step_fixed`](Self::step_fixed)
/// (kept, so a second integration of the same size allocates nothing).
#[derive(Clone, Debug)]
pub struct DynIntegrator {
    opts: DynOptions,
    stats: Stats,
    h_next: Option<f64>,
    /// The tolerances expanded to the dimension.
    rtol: Vec<f64>,
    atol: Vec<f64>,
    work: DynWork,
}

impl DynIntegrator {
    /// An integrator with the given options (checked; the length of
    /// per-component tolerances is checked against the system when
    /// integrating).
    pub fn new(opts: DynOptions) -> Result<Self, Error> {
        opts.validate()?;
        Ok(DynIntegrator {
            opts,
            stats: Stats::default(),
            h_next: None,
            rtol: Vec::new(),
            atol: Vec::new(),
            work: DynWork::default(),
        })
    }

    /// The options.
    pub fn options(&self) -> &DynOptions {
        &self.opts
    }

    /// Replaces the options (checked).
    pub fn set_options(&mut self, opts: DynOptions) -> Result<(), Error> {
        opts.validate()?;
        self.opts = opts;
        Ok(())
    }

    /// Counters since the start of the last [`integrate`](Self::integrate)
    /// (also after it failed), plus those of any
    /// [`step_fixed`](Self::step_fixed) calls since.
    pub fn stats(&self) -> Stats {
        self.stats
    }

    /// Sets the counters to zero.
    pub fn reset_stats(&mut self) {
        self.stats = Stats::default();
    }

    /// The step size the controller proposed at the end of the last
    /// adaptive [`integrate`](Self::integrate): a good `h0` to continue.
    pub fn next_step_size(&self) -> Option<f64> {
        self.h_next
    }

    /// Integrates `sys` from (t0, x) to t_end; on return `x` holds x(t_end).
    /// Exactly [`Integrator::integrate`](crate::Integrator::integrate) for a
    /// system of run-time dimension; additionally `x.len()` and
    /// per-component tolerances must have length `sys.dim()`
    /// ([`Error::DimensionMismatch`] otherwise, with the counters reset).
    pub fn integrate<S: DynSystem, O: DynObserver<S>>(
        &mut self,
        sys: &mut S,
        t0: f64,
        x: &mut [f64],
        t_end: f64,
        obs: &mut O,
    ) -> Result<Stats, Error> {
        self.stats = Stats::default();
        let n = sys.dim();
        self.prepare(n, x.len())?;
        let mut core = self.core(n);
        let result = core.integrate(sys, t0, x, t_end, obs);
        self.stats = core.stats;
        result
    }

    /// One step of size h from (t, x) without error control, see
    /// [`Integrator::step_fixed`](crate::Integrator::step_fixed); `x.len()`
    /// must be `sys.dim()`.
    pub fn step_fixed<S: DynSystem>(
        &mut self,
        sys: &S,
        t: f64,
        x: &mut [f64],
        h: f64,
    ) -> Result<f64, Error> {
        let n = sys.dim();
        self.prepare(n, x.len())?;
        let mut core = self.core(n);
        let result = core.step_fixed(sys, t, x, h);
        self.stats = core.stats;
        result
    }

    /// Checks the lengths against the dimension n and sizes the work space
    /// and the expanded tolerances to n.
    fn prepare(&mut self, n: usize, x_len: usize) -> Result<(), Error> {
        if x_len != n {
            return Err(Error::DimensionMismatch {
                name: "x",
                expected: n,
                found: x_len,
            });
        }
        match &self.opts.tol {
            &DynTolerance::Scalar { rtol, atol } => {
                self.rtol.clear();
                self.rtol.resize(n, rtol);
                self.atol.clear();
                self.atol.resize(n, atol);
            }
            DynTolerance::PerComponent { rtol, atol } => {
                for (name, v) in [("DynOptions::rtol", rtol), ("DynOptions::atol", atol)] {
                    if v.len() != n {
                        return Err(Error::DimensionMismatch {
                            name,
                            expected: n,
                            found: v.len(),
                        });
                    }
                }
                self.rtol.clone_from(rtol);
                self.atol.clone_from(atol);
            }
        }
        let nn = n.checked_mul(n).ok_or(Error::DimensionMismatch {
            name: "DynSystem::dim (n * n overflows)",
            expected: 0,
            found: n,
        })?;
        let w = &mut self.work;
        for (v, len) in [
            (&mut w.jac, nn),
            (&mut w.lu, nn),
            (&mut w.f0, n),
            (&mut w.ft, n),
            (&mut w.u, MAX_STAGES * n),
            (&mut w.ynew, n),
            (&mut w.tmp, n),
            (&mut w.rhs, n),
            (&mut w.y0, n),
            (&mut w.dense, 3 * n),
        ] {
            v.resize(len, 0.0);
        }
        w.piv.resize(n, 0);
        Ok(())
    }

    /// The shared core over this integrator's settings and vectors.
    fn core(&mut self, n: usize) -> Core<'_, Runtime, DynWork> {
        Core {
            dim: Runtime(n),
            set: self.opts.settings(&self.rtol, &self.atol),
            w: &mut self.work,
            stats: self.stats,
            h_next: &mut self.h_next,
            f0_valid: false,
        }
    }
}

/// The work space of a `DynIntegrator`, sized to the dimension when an
/// integration starts.
#[derive(Clone, Debug, Default)]
struct DynWork {
    jac: Vec<f64>,
    lu: Vec<f64>,
    piv: Vec<usize>,
    f0: Vec<f64>,
    ft: Vec<f64>,
    u: Vec<f64>,
    ynew: Vec<f64>,
    tmp: Vec<f64>,
    rhs: Vec<f64>,
    y0: Vec<f64>,
    dense: Vec<f64>,
}

impl Storage for DynWork {
    type Jac = [f64];
    #[inline(always)]
    fn parts(&mut self) -> Work<'_, [f64]> {
        Work {
            jac: &mut self.jac,
            lu: &mut self.lu,
            piv: &mut self.piv,
            f0: &mut self.f0,
            ft: &mut self.ft,
            u: &mut self.u,
            ynew: &mut self.ynew,
            tmp: &mut self.tmp,
            rhs: &mut self.rhs,
            y0: &mut self.y0,
            dense: &mut self.dense,
        }
    }
}
