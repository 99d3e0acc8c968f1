//! Methods, controllers, tolerances and the options of an [`Integrator`].
//!
//! [`Integrator`]: crate::Integrator

use crate::error::Error;
use crate::rosenbrock::{Settings, tolerance_ok, validate_tolerances};

/// The Rosenbrock method (see [`crate::tableau`] for the coefficients and
/// their sources).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Method {
    /// Hairer–Wanner Rodas4, order 4(3), 6 stages (5 f evaluations a step
    /// plus one per Jacobian), dense output of order 3. The coefficients of
    /// `rodas.f` with `IWORK(2) = 1`.
    #[default]
    Rodas4,
    /// Steinebach's Rodas5P, order 5(4), 8 stages, dense output of order 4.
    Rodas5P,
    /// Rang–Angermann ROS34PW2, order 3(2), 4 stages, a W-method; cubic
    /// Hermite dense output. The cheap one.
    Ros34Pw2,
}

impl Method {
    /// The method's name as printed in tables.
    pub fn name(self) -> &'static str {
        match self {
            Method::Rodas4 => crate::tableau::RODAS4.name,
            Method::Rodas5P => crate::tableau::RODAS5P.name,
            Method::Ros34Pw2 => crate::tableau::ROS34PW2.name,
        }
    }

    /// Classical order of the method.
    pub fn order(self) -> u8 {
        match self {
            Method::Rodas4 => crate::tableau::RODAS4.order,
            Method::Rodas5P => crate::tableau::RODAS5P.order,
            Method::Ros34Pw2 => crate::tableau::ROS34PW2.order,
        }
    }
}

/// Step-size controller of the adaptive mode.
///
/// Both use the error norm of `rodas.f`, err = RMS over i of
/// errᵢ / (atolᵢ + rtolᵢ·max(|y₀ᵢ|, |y₁ᵢ|)), accept a step when err ≤ 1,
/// bound h_new/h to [`Options::fac_min`, `Options::fac_max`] and let no step
/// grow right after a rejection. k = 1/(p̂ + 1) with p̂ the embedded order
/// (k = 1/4 for Rodas4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Controller {
    /// Hairer's `rodas.f` controller: h_new = h/fac with
    /// fac = err^k/safety, combined on acceptance with Gustafsson's
    /// predictive factor (h_acc/h)·(err²/err_acc)^k/safety (the larger
    /// reduction wins), err_acc = max(0.01, err).
    #[default]
    Hairer,
    /// A PI controller (Gustafsson–Lundh–Söderlind): on acceptance
    /// fac = err^(0.7k)·err_prev^(−0.4k)/safety, err_prev = max(1e-4, err);
    /// after a rejection the plain fac = err^k/safety.
    Pi,
}

/// Error tolerances, for all components or per component.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Tolerance<const N: usize> {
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
        rtol: [f64; N],
        /// Absolute tolerances (finite, > 0).
        atol: [f64; N],
    },
}

impl<const N: usize> Tolerance<N> {
    /// Scalar tolerances.
    pub const fn scalar(rtol: f64, atol: f64) -> Self {
        Tolerance::Scalar { rtol, atol }
    }

    /// The tolerances as per-component arrays (rtol, atol).
    pub fn expand(&self) -> ([f64; N], [f64; N]) {
        match *self {
            Tolerance::Scalar { rtol, atol } => ([rtol; N], [atol; N]),
            Tolerance::PerComponent { rtol, atol } => (rtol, atol),
        }
    }

    /// Checks that every tolerance is finite, rtol ≥ 0 and atol > 0.
    pub fn validate(&self) -> Result<(), Error> {
        match self {
            &Tolerance::Scalar { rtol, atol } => {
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
            Tolerance::PerComponent { rtol, atol } => validate_tolerances(rtol, atol),
        }
    }
}

/// Options of an [`Integrator`](crate::Integrator). All fields are public;
/// [`Options::new`] gives the defaults of `rodas.f` and the `with_*` methods
/// change one field each.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Options<const N: usize> {
    /// The method.
    pub method: Method,
    /// The step-size controller (adaptive mode).
    pub controller: Controller,
    /// Error tolerances.
    pub tol: Tolerance<N>,
    /// Initial step size. `None`: estimated from f(t₀, x₀) as
    /// 0.01·‖x₀‖/‖f(t₀, x₀)‖ in the weighted norm (1e-6 when either norm is
    /// below 1e-5), limited to the maximal step.
    pub h0: Option<f64>,
    /// Maximal step size. `None`: t_end − t₀ (as `rodas.f`).
    pub hmax: Option<f64>,
    /// Step-size floor: a step size below it is [`Error::StepSizeTooSmall`].
    /// Independently of it, h with 0.1·h ≤ |t|·1e-16 is too small.
    pub hmin: f64,
    /// Maximal number of steps (accepted and rejected) of one `integrate`.
    pub max_steps: usize,
    /// Fixed-step mode: `Some(h)` integrates without error control in steps
    /// of at most h (uniform between two stops, so every stop is hit
    /// exactly).
    pub fixed_step: Option<f64>,
    /// Safety factor of the controllers (rodas.f: 0.9).
    pub safety: f64,
    /// Smallest ratio h_new/h (rodas.f: 0.2).
    pub fac_min: f64,
    /// Largest ratio h_new/h (rodas.f: 6).
    pub fac_max: f64,
    /// After this many consecutive singular iteration matrices (each halving
    /// h) the integration fails with [`Error::Singular`] (rodas.f: 5).
    pub max_singular: u32,
}

impl<const N: usize> Default for Options<N> {
    fn default() -> Self {
        Self::new(Method::Rodas4)
    }
}

impl<const N: usize> Options<N> {
    /// The defaults of `rodas.f` for the given method: Hairer's controller,
    /// rtol = atol = 1e-6, h0 estimated, hmax = t_end − t₀, no floor beyond
    /// rounding, 100 000 steps, safety 0.9, 0.2 ≤ h_new/h ≤ 6, 5 singular
    /// matrices in a row.
    pub const fn new(method: Method) -> Self {
        Options {
            method,
            controller: Controller::Hairer,
            tol: Tolerance::Scalar {
                rtol: 1e-6,
                atol: 1e-6,
            },
            h0: None,
            hmax: None,
            hmin: 0.0,
            max_steps: 100_000,
            fixed_step: None,
            safety: 0.9,
            fac_min: 0.2,
            fac_max: 6.0,
            max_singular: 5,
        }
    }

    /// Fixed-step options: `method` in steps of at most `h`, no error
    /// control.
    pub const fn fixed(method: Method, h: f64) -> Self {
        let mut o = Self::new(method);
        o.fixed_step = Some(h);
        o
    }

    /// Sets scalar tolerances.
    pub const fn with_tol(mut self, rtol: f64, atol: f64) -> Self {
        self.tol = Tolerance::Scalar { rtol, atol };
        self
    }

    /// Sets per-component tolerances.
    pub const fn with_tol_per_component(mut self, rtol: [f64; N], atol: [f64; N]) -> Self {
        self.tol = Tolerance::PerComponent { rtol, atol };
        self
    }

    /// Sets the controller.
    pub const fn with_controller(mut self, controller: Controller) -> Self {
        self.controller = controller;
        self
    }

    /// Sets the initial step size.
    pub const fn with_h0(mut self, h0: f64) -> Self {
        self.h0 = Some(h0);
        self
    }

    /// Sets the maximal step size.
    pub const fn with_hmax(mut self, hmax: f64) -> Self {
        self.hmax = Some(hmax);
        self
    }

    /// Sets the step-size floor.
    pub const fn with_hmin(mut self, hmin: f64) -> Self {
        self.hmin = hmin;
        self
    }

    /// Sets the maximal number of steps.
    pub const fn with_max_steps(mut self, max_steps: usize) -> Self {
        self.max_steps = max_steps;
        self
    }

    /// Checks every option.
    pub fn validate(&self) -> Result<(), Error> {
        self.tol.validate()?;
        self.settings(&[], &[]).validate()
    }

    /// The options as the shared core reads them, with these tolerances.
    pub(crate) fn settings<'a>(&self, rtol: &'a [f64], atol: &'a [f64]) -> Settings<'a> {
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

/// The smallest relative or absolute tolerance a front end should accept:
/// below it the round-off of double precision (ε ≈ 2.2e-16, times the stage
/// sums) exceeds the error bound, so step sizes collapse and a run never
/// ends (a scenario with `rtol = 1e-300` took hours for 2 ms; found while
/// fuzzing scenario files). 1e-14 is ~45 ε; runs at 1e-14 still finish.
pub const MIN_TOLERANCE: f64 = 1e-14;
