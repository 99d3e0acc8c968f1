//! Helpers shared by the integration tests.
#![allow(dead_code)]

pub mod gearbox;

use orrery::runtime::model::{Description, InputKind, StateKind};

/// A small deterministic generator (SplitMix64) so test states are
/// reproducible without a dependency.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let u = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
}

/// A random, physically plausible point: state by kind, throttle in [0, 1],
/// pressures up to 22 bar, input rates of either sign.
pub fn random_point<S: AsRef<str>>(
    rng: &mut Rng,
    d: &Description<S>,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let x = d
        .states
        .iter()
        .map(|s| match s.kind {
            StateKind::MemberSpeed => rng.uniform(-200.0, 700.0),
            StateKind::GearSetTwist => rng.uniform(-5e-3, 5e-3),
            StateKind::FrictionState => rng.uniform(-4e-5, 4e-5),
            StateKind::Pressure => rng.uniform(0.0, 22e5),
            StateKind::ShaftTwist => rng.uniform(-0.2, 0.2),
            StateKind::WheelSpeed => rng.uniform(0.0, 120.0),
            StateKind::VehicleSpeed => rng.uniform(0.0, 45.0),
            StateKind::Energy => rng.uniform(0.0, 1e5),
            StateKind::Temperature => rng.uniform(0.0, 150.0),
        })
        .collect();
    let (mut u, mut du) = (Vec::new(), Vec::new());
    for v in d.inputs {
        match v.kind {
            InputKind::Throttle => {
                u.push(rng.uniform(0.0, 1.0));
                du.push(rng.uniform(-1.0, 1.0));
            }
            InputKind::PressureCommand(_) => {
                u.push(rng.uniform(0.0, 22e5));
                du.push(rng.uniform(-1e6, 1e6));
            }
        }
    }
    (x, u, du)
}

/// Asserts that every entry of `model`'s analytic Jacobian at (t, x, u, du)
/// matches central differences (step 1e-6 of each state's magnitude) to 1e-6
/// relative; returns the Jacobian (row-major) for further checks. `what`
/// names the case in the failure message.
pub fn assert_jacobian_matches_central_differences(
    model: &impl orrery::runtime::Model,
    t: f64,
    x: &[f64],
    u: &[f64],
    du: &[f64],
    what: &str,
) -> Vec<f64> {
    let n = x.len();
    let mut jac = vec![0.0; n * n];
    model.jacobian(t, x, u, du, &mut jac);
    for j in 0..n {
        let h = 1e-6 * x[j].abs().max(1e-3);
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[j] += h;
        xm[j] -= h;
        let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
        model.rhs(t, &xp, u, du, &mut fp);
        model.rhs(t, &xm, u, du, &mut fm);
        for i in 0..n {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            let a = jac[i * n + j];
            assert!(
                (fd - a).abs() <= 1e-6 * (1.0 + a.abs().max(fd.abs())),
                "{what}: ∂f{i}/∂x{j}: analytic {a}, central difference {fd}"
            );
        }
    }
    jac
}
