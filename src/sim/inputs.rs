//! The inputs of the paper's model as time profiles.

use super::profile::Profile;
use orrery_runtime::InputSignals;

/// One profile per model input (throttle, then one commanded pressure per
/// shift element, in the model's input order), in SI units.
#[derive(Clone, Debug)]
pub struct ProfileInputs<const M: usize> {
    /// The profiles.
    pub profiles: [Profile; M],
}

impl<const M: usize> InputSignals<M> for ProfileInputs<M> {
    fn eval(&self, t: f64, u: &mut [f64; M], du_dt: &mut [f64; M]) {
        for (k, p) in self.profiles.iter().enumerate() {
            let (v, d) = p.eval(t);
            u[k] = v;
            du_dt[k] = d;
        }
    }

    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.profiles
            .iter()
            .filter_map(|p| p.next_breakpoint(t))
            .min_by(f64::total_cmp)
    }
}
