//! What the driver reports to, and asks of, the caller during an
//! integration: dense-output samples, control callbacks, extra stops.

/// Callbacks of [`Integrator::integrate`](crate::Integrator::integrate).
/// Every method has a default that does nothing, so an implementation only
/// writes what it needs; `()` is the observer that observes nothing.
///
/// * **Samples**: [`sample_time`](Self::sample_time) lists the requested
///   output times; the driver calls [`on_sample`](Self::on_sample) at each of
///   them in [t₀, t_end], from the dense output of the step that covers it
///   (no extra steps). A sample exactly at a step end gets the step's state.
/// * **Control**: with a [`control_period`](Self::control_period) P, steps
///   end exactly at t₀ + kP and [`on_control`](Self::on_control) is called
///   there (k = 0, 1, … with t₀ + kP < t_end) with `&mut` access to the
///   system, before the samples at that time. The integration restarts
///   cleanly after it: a new Jacobian and f, and a fresh controller history,
///   as a new call of `rodas.f` would.
/// * **Stops**: [`next_stop`](Self::next_stop) adds times (tstops) that
///   steps must end on exactly, like [`System::next_breakpoint`].
///
/// [`System::next_breakpoint`]: crate::System::next_breakpoint
pub trait Observer<S, const N: usize> {
    /// The k-th requested sample time (k = 0, 1, …), non-decreasing in k, or
    /// `None` when there are no more. `t0` is the start of the integration.
    /// Times before t₀ are skipped, the first one after t_end ends sampling.
    fn sample_time(&self, t0: f64, k: usize) -> Option<f64> {
        let _ = (t0, k);
        None
    }

    /// The state at a requested sample time.
    fn on_sample(&mut self, t: f64, x: &[f64; N]) {
        let _ = (t, x);
    }

    /// Period of the control callback, if any (finite, > 0).
    fn control_period(&self) -> Option<f64> {
        None
    }

    /// Called at every control time with the state there; may change the
    /// system (its inputs, parameters).
    fn on_control(&mut self, t: f64, x: &[f64; N], sys: &mut S) {
        let _ = (t, x, sys);
    }

    /// The first extra stop strictly after `t`, if any.
    fn next_stop(&self, t: f64) -> Option<f64> {
        let _ = t;
        None
    }

    /// Called after every accepted step with its end time and state.
    fn on_step(&mut self, t: f64, x: &[f64; N]) {
        let _ = (t, x);
    }
}

/// The observer that observes nothing.
impl<S, const N: usize> Observer<S, N> for () {}

/// Callbacks of `DynIntegrator::integrate`, the
/// run-time-dimension front end: the same methods, defaults and semantics
/// as [`Observer`], with states as slices of length
/// [`DynSystem::dim`](crate::DynSystem::dim). Needs no allocator.
///
/// (The shared Rosenbrock core calls its observers through this trait;
/// `Integrator<N>` adapts an [`Observer`] to it.)
pub trait DynObserver<S> {
    /// The k-th requested sample time, see [`Observer::sample_time`].
    fn sample_time(&self, t0: f64, k: usize) -> Option<f64> {
        let _ = (t0, k);
        None
    }

    /// The state at a requested sample time.
    fn on_sample(&mut self, t: f64, x: &[f64]) {
        let _ = (t, x);
    }

    /// Period of the control callback, if any (finite, > 0).
    fn control_period(&self) -> Option<f64> {
        None
    }

    /// Called at every control time with the state there; may change the
    /// system (but not its dimension).
    fn on_control(&mut self, t: f64, x: &[f64], sys: &mut S) {
        let _ = (t, x, sys);
    }

    /// The first extra stop strictly after `t`, if any.
    fn next_stop(&self, t: f64) -> Option<f64> {
        let _ = t;
        None
    }

    /// Called after every accepted step with its end time and state.
    fn on_step(&mut self, t: f64, x: &[f64]) {
        let _ = (t, x);
    }
}

/// The observer that observes nothing.
impl<S> DynObserver<S> for () {}

/// Samples at t₀, t₀ + dt, t₀ + 2dt, … (computed as t₀ + k·dt, so without
/// drift), passed to `sink(t, &x)`.
#[derive(Clone, Copy, Debug)]
pub struct SampleEvery<F> {
    /// The sample interval (finite, > 0; otherwise no samples).
    pub dt: f64,
    /// Receives every sample.
    pub sink: F,
}

impl<F> SampleEvery<F> {
    /// Samples every `dt` into `sink`.
    pub fn new(dt: f64, sink: F) -> Self {
        SampleEvery { dt, sink }
    }
}

impl<S, const N: usize, F: FnMut(f64, &[f64; N])> Observer<S, N> for SampleEvery<F> {
    fn sample_time(&self, t0: f64, k: usize) -> Option<f64> {
        if self.dt > 0.0 && crate::math::is_finite(self.dt) {
            Some(t0 + k as f64 * self.dt)
        } else {
            None
        }
    }

    fn on_sample(&mut self, t: f64, x: &[f64; N]) {
        (self.sink)(t, x);
    }
}

impl<S, F: FnMut(f64, &[f64])> DynObserver<S> for SampleEvery<F> {
    fn sample_time(&self, t0: f64, k: usize) -> Option<f64> {
        if self.dt > 0.0 && crate::math::is_finite(self.dt) {
            Some(t0 + k as f64 * self.dt)
        } else {
            None
        }
    }

    fn on_sample(&mut self, t: f64, x: &[f64]) {
        (self.sink)(t, x);
    }
}

/// Samples at the given times (non-decreasing), passed to `sink(t, &x)`.
#[derive(Clone, Copy, Debug)]
pub struct SampleAt<'a, F> {
    /// The sample times.
    pub times: &'a [f64],
    /// Receives every sample.
    pub sink: F,
}

impl<'a, F> SampleAt<'a, F> {
    /// Samples at `times` into `sink`.
    pub fn new(times: &'a [f64], sink: F) -> Self {
        SampleAt { times, sink }
    }
}

impl<S, const N: usize, F: FnMut(f64, &[f64; N])> Observer<S, N> for SampleAt<'_, F> {
    fn sample_time(&self, _t0: f64, k: usize) -> Option<f64> {
        self.times.get(k).copied()
    }

    fn on_sample(&mut self, t: f64, x: &[f64; N]) {
        (self.sink)(t, x);
    }
}

impl<S, F: FnMut(f64, &[f64])> DynObserver<S> for SampleAt<'_, F> {
    fn sample_time(&self, _t0: f64, k: usize) -> Option<f64> {
        self.times.get(k).copied()
    }

    fn on_sample(&mut self, t: f64, x: &[f64]) {
        (self.sink)(t, x);
    }
}

/// A control callback `control(t, &x, &mut sys)` every `period`.
#[derive(Clone, Copy, Debug)]
pub struct ControlEvery<F> {
    /// The control period (finite, > 0).
    pub period: f64,
    /// The controller.
    pub control: F,
}

impl<F> ControlEvery<F> {
    /// Calls `control` every `period`.
    pub fn new(period: f64, control: F) -> Self {
        ControlEvery { period, control }
    }
}

impl<S, const N: usize, F: FnMut(f64, &[f64; N], &mut S)> Observer<S, N> for ControlEvery<F> {
    fn control_period(&self) -> Option<f64> {
        Some(self.period)
    }

    fn on_control(&mut self, t: f64, x: &[f64; N], sys: &mut S) {
        (self.control)(t, x, sys);
    }
}

impl<S, F: FnMut(f64, &[f64], &mut S)> DynObserver<S> for ControlEvery<F> {
    fn control_period(&self) -> Option<f64> {
        Some(self.period)
    }

    fn on_control(&mut self, t: f64, x: &[f64], sys: &mut S) {
        (self.control)(t, x, sys);
    }
}

/// Extra stops at the given times (increasing): steps end exactly there.
#[derive(Clone, Copy, Debug)]
pub struct Tstops<'a>(pub &'a [f64]);

impl<S, const N: usize> Observer<S, N> for Tstops<'_> {
    fn next_stop(&self, t: f64) -> Option<f64> {
        self.0.iter().copied().find(|&s| s > t)
    }
}

impl<S> DynObserver<S> for Tstops<'_> {
    fn next_stop(&self, t: f64) -> Option<f64> {
        self.0.iter().copied().find(|&s| s > t)
    }
}
