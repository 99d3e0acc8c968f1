//! TEMPORARY stand-in for `orrery_runtime::{DynSystem, DynObserver,
//! DynIntegrator, DynOptions}` (runtime branch, not merged yet): the
//! announced signatures, so the simulator type-checks. Removed on merge.
#![allow(missing_docs, dead_code, unused_variables)]

use orrery_runtime::{Error, Method, Stats};

pub trait DynSystem {
    fn dim(&self) -> usize;
    fn rhs(&self, t: f64, x: &[f64], dx: &mut [f64]);
    fn jacobian(&self, t: f64, x: &[f64], jac: &mut [f64]);
    fn dfdt(&self, t: f64, x: &[f64], ft: &mut [f64]);
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        None
    }
}

pub trait DynObserver<S> {
    fn sample_time(&self, t0: f64, k: usize) -> Option<f64> {
        None
    }
    fn on_sample(&mut self, t: f64, x: &[f64]) {}
    fn control_period(&self) -> Option<f64> {
        None
    }
    fn on_control(&mut self, t: f64, x: &[f64], sys: &mut S) {}
    fn next_stop(&self, t: f64) -> Option<f64> {
        None
    }
    fn on_step(&mut self, t: f64, x: &[f64]) {}
}

pub struct DynOptions;
impl DynOptions {
    pub fn new(method: Method) -> Self {
        DynOptions
    }
    pub fn with_tol_per_component(self, rtol: Vec<f64>, atol: Vec<f64>) -> Self {
        self
    }
    pub fn with_h0(self, h: f64) -> Self {
        self
    }
    pub fn with_max_steps(self, n: usize) -> Self {
        self
    }
}

pub struct DynIntegrator;
impl DynIntegrator {
    pub fn new(opts: DynOptions) -> Result<Self, Error> {
        Ok(DynIntegrator)
    }
    pub fn integrate<S: DynSystem, O: DynObserver<S>>(
        &mut self,
        sys: &mut S,
        t0: f64,
        x: &mut [f64],
        t_end: f64,
        obs: &mut O,
    ) -> Result<Stats, Error> {
        unimplemented!("runtime branch not merged")
    }
}
